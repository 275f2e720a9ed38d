"""Suggested gains: the pole placement each controller's rule states, checked on closed loops
whose error dynamics are known in closed form."""

from __future__ import annotations

import importlib.metadata
import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import armcontrol as ac
from armcontrol.controllers import joint_inertia, make_controller, suggest_gains
from armcontrol.controllers.gains import DEFAULT_BANDWIDTH, basis_energy, neutral_configuration
from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.experiments.tuning import equivalent_pid
from armcontrol.models import DHLink, LinkInertial, from_dh
from armcontrol.references import Ramp, Sinusoid
from armcontrol.simulation import Plant, simulate


def _pendulum() -> ac.models.Manipulator:
    """One revolute joint about a vertical axis: M = const (0.05 + 2·0.3²), C = G = 0."""
    return from_dh(
        [DHLink(d=0.0, a=0.3, alpha=0.0)],
        [LinkInertial(2.0, (0.0, 0.0, 0.0), (0.01, 0.05, 0.05))],
        gravity=(0.0, 0.0, -9.81),
        name="pendulum",
    )


def _error_response(name: str, e0: float, **params: float) -> tuple[np.ndarray, np.ndarray]:
    """e(t) = q_d − q of ``name`` on the exact pendulum holding q_d = 0 from q(0) = −e0."""
    arm = _pendulum()
    ctrl = make_controller(name, arm, **params)
    hold = Ramp([0.0], [0.0], duration=1.0)
    res = simulate(Plant(arm), ctrl, hold, duration=1.0, sample_time=1e-4, q0=[-e0], dq0=[0.0])
    return res.t, res.q_ref[:, 0] - res.q[:, 0]


def test_the_rules_are_the_stated_pole_placements() -> None:
    arm = ac.models.puma560_3dof()
    w = 17.0
    idc = suggest_gains("idc", arm, bandwidth=w)
    np.testing.assert_allclose(idc["kp"], w**2)
    np.testing.assert_allclose(idc["kv"], 2 * w)
    pid = suggest_gains("idc", arm, bandwidth=w, integral=True)
    # s³ + kv s² + kp s + ki = (s + w)³
    for gains in zip(pid["kv"], pid["kp"], pid["ki"], strict=True):
        np.testing.assert_allclose(np.roots([1.0, *gains]), [-w, -w, -w], atol=1e-3 * w)
    m = joint_inertia(arm)
    smc = suggest_gains("smc", arm, bandwidth=w, boundary_layer=0.5)
    np.testing.assert_allclose(smc["lam"], w)
    np.testing.assert_allclose((smc["a"] + smc["k"] / 0.5) / m, 2 * w)
    aidlc = suggest_gains("aidlc", arm, bandwidth=w, n_sets=5, s_range=2.0)
    c, d = basis_energy(5, 0.5, [2.0] * 3)
    eq = equivalent_pid(aidlc["lam"], aidlc["a"], aidlc["adaptation_rate"], m, c, d)
    np.testing.assert_allclose(eq.kp, 3 * w**2)
    np.testing.assert_allclose(eq.kv, 3 * w)
    np.testing.assert_allclose(eq.ki, w**3)


def test_the_idc_pd_error_is_critically_damped() -> None:
    w, e0 = 12.0, 1e-3
    gains = suggest_gains("idc", _pendulum(), bandwidth=w)
    t, e = _error_response("idc", e0, kp=float(gains["kp"][0]), kv=float(gains["kv"][0]))
    np.testing.assert_allclose(e, e0 * (1 + w * t) * np.exp(-w * t), atol=5e-3 * e0)


def test_the_smc_error_has_its_poles_at_w_and_2w_inside_the_layer() -> None:
    w, e0 = 12.0, 1e-3
    g = suggest_gains("smc", _pendulum(), bandwidth=w)
    t, e = _error_response("smc", e0, **{k: float(v[0]) for k, v in g.items()})
    np.testing.assert_allclose(e, e0 * (2 * np.exp(-w * t) - np.exp(-2 * w * t)), atol=5e-3 * e0)


def test_the_aidlc_error_has_a_triple_pole() -> None:
    """Linearised at S = 0 (|S| ≤ 0.012 rad/s ≪ s_range = 1) the law is the PID with
    (s + w)³; from e(0) = e0, ė(0) = 0 and ë(0) = −(a/M̂)λ e0 = −2w²e0 its error is
    e0 (1 + wt − w²t²/2) e^(−wt)."""
    w, e0 = 12.0, 1e-3
    g = suggest_gains("aidlc", _pendulum(), bandwidth=w)
    t, e = _error_response("aidlc", e0, **{k: float(v[0]) for k, v in g.items()})
    expected = e0 * (1 + w * t - 0.5 * (w * t) ** 2) * np.exp(-w * t)
    np.testing.assert_allclose(e, expected, atol=1e-2 * e0)


def test_the_defaults_are_the_suggestion_at_the_neutral_configuration() -> None:
    for arm in (ac.models.puma560_3dof(), ac.models.two_link_arm()):
        smc = make_controller("smc", arm)
        aidlc = make_controller("aidlc", arm)
        ref_smc = suggest_gains("smc", arm, bandwidth=DEFAULT_BANDWIDTH)
        ref_aidlc = suggest_gains("aidlc", arm, bandwidth=DEFAULT_BANDWIDTH)
        np.testing.assert_array_equal(smc.a, ref_smc["a"])
        np.testing.assert_array_equal(smc.k, ref_smc["k"])
        np.testing.assert_array_equal(aidlc.a, ref_aidlc["a"])
        np.testing.assert_array_equal(aidlc.adaptation_rate, ref_aidlc["adaptation_rate"])
        m = 1.0 / np.diag(np.linalg.inv(arm.mass_matrix(np.zeros(arm.n_joints))))
        np.testing.assert_allclose(smc.a, DEFAULT_BANDWIDTH * m)
    # a given gain is kept; only the missing one is filled
    arm = ac.models.puma560_3dof()
    assert make_controller("aidlc", arm, a=5.0).a.tolist() == [5.0] * 3


def test_joint_inertia_follows_any_reference_object() -> None:
    arm = ac.models.puma560_3dof()
    ramp = Ramp([0.0, 0.0, 0.0], [0.6, 0.5, -0.4], duration=2.0)
    t = np.arange(0.0, 2.0 + 0.005, 0.01)
    q_d = ramp.evaluate(t)[0]
    diagonal = np.mean([np.diag(arm.mass_matrix(q)) for q in q_d], axis=0)
    by_hand = np.mean([1 / np.diag(np.linalg.inv(arm.mass_matrix(q))) for q in q_d], axis=0)
    np.testing.assert_allclose(joint_inertia(arm, ramp), by_hand, rtol=1e-14)
    np.testing.assert_allclose(joint_inertia(arm, ramp, effective=False), diagonal, rtol=1e-14)
    # coupling only lowers the inertia a joint's torque sees (M⁻¹_jj >= 1/M_jj for M > 0)
    assert np.all(by_hand <= diagonal)
    # a reference without an end time needs a horizon (a sinusoid: one period by default)
    wave = Sinusoid([0.0, 0.0, 0.0], [0.2, 0.2, 0.2], frequency=0.5)
    period = joint_inertia(arm, wave)
    np.testing.assert_allclose(period, joint_inertia(arm, wave, duration=2.0), rtol=1e-14)
    gains = suggest_gains("aidlc", arm, ramp, bandwidth=10.0)
    np.testing.assert_allclose(gains["a"], 20.0 * by_hand)


def test_the_neutral_configuration_respects_the_limits() -> None:
    arm = ac.models.puma560_3dof()
    assert neutral_configuration(arm).tolist() == [0.0, 0.0, 0.0]
    shifted = ac.models.Manipulator(
        arm.pinocchio_model, joint_limits=[[0.5, 1.5], [-1.0, 1.0], [-2.0, -1.0]]
    )
    assert neutral_configuration(shifted).tolist() == [1.0, 0.0, -1.5]


@pytest.mark.parametrize(
    ("call", "exc", "needle"),
    [
        (lambda m: suggest_gains("aidcl", m), InvalidParameterError, "did you mean 'aidlc'"),
        (lambda m: suggest_gains("smc", m, bandwidth=0.0), InvalidParameterError, "bandwidth"),
        (lambda m: suggest_gains("smc", m, bandwidth=True), InvalidTypeError, "bandwidth"),
        (lambda m: suggest_gains("smc", None), InvalidTypeError, "model"),
        (lambda m: suggest_gains("aidlc", m, integral=True), InvalidParameterError, "'idc'"),
        (lambda m: suggest_gains("smc", m, object()), InvalidParameterError, "evaluate"),
        (
            lambda m: suggest_gains("smc", m, inertia=[1.0, -1.0, 1.0]),
            InvalidParameterError,
            "inertia",
        ),
    ],
)
def test_bad_requests_name_the_argument(call, exc, needle) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(exc, match=needle):
        call(ac.models.puma560_3dof())


# --------------------------------------------------------------------------------------------
# the budget rule, gains files and `armcontrol tune`
# --------------------------------------------------------------------------------------------


def test_the_budget_rule_gives_the_reproductions_budget() -> None:
    """The rule that `tune` applies to any arm, on the reproduction's own tuning scenario,
    gives the absolute limits written in paper.toml (230 N·m, 7000 N·m)."""
    from armcontrol.experiments import load_experiment
    from armcontrol.experiments.runs import build_plant
    from armcontrol.experiments.tuning import reference_budget

    defn = load_experiment()
    scen = defn.tuning.scenario
    assert scen.reference is not None and scen.duration is not None and scen.seed is not None
    nominal = ac.models.puma560_3dof()
    reference = scen.reference.build()
    noise = ac.disturbances.BandLimitedNoise.relative_to_nominal(
        nominal,
        reference,
        scen.duration,
        level=defn.disturbance.level,
        correlation_time=defn.disturbance.correlation_time,
    )
    budget = reference_budget(
        nominal,
        build_plant(defn.robot, defn.plants[scen.plant]),
        reference,
        duration=scen.duration,
        disturbance=noise,
        noise_seed=scen.seed,
    )
    effort = defn.tuning.effort
    assert effort is not None
    assert budget.peak_torque == pytest.approx(effort.peak_torque, rel=2e-3)
    assert budget.torque_variation == pytest.approx(effort.torque_variation, rel=2e-3)


def test_a_gains_file_round_trips(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from armcontrol.experiments.gainfile import read_gains, write_gains

    params = {
        "lam": np.array([12.5, 3.0]),
        "n_sets": 5,
        "base": "none",
        "q_range": [[-0.1, 0.2], [0.0, 1e-7]],
        "theta_bound": float("inf"),
    }
    path = write_gains(
        tmp_path / "g.toml",
        "aidlc",
        params,
        info={"robot": "x", "tuning": {"best": 0.5}},
        comment="two\nlines",
    )
    text = path.read_text()
    assert text.startswith('# two\n# lines\ncontroller = "aidlc"')
    back = read_gains(path)
    assert back.controller == "aidlc"
    assert back.params == {**params, "lam": [12.5, 3.0]}
    assert back.info == {"robot": "x", "tuning": {"best": 0.5}}


@pytest.mark.parametrize(
    ("text", "exc", "needle"),
    [
        ("controller = 3\n[params]\n", "ExperimentFileTypeError", "key 'controller'"),
        ('controller = "pid"\n[params]\n', "ExperimentFileError", "expected one of"),
        ('controller = "idc"\nparams = 1\n', "ExperimentFileTypeError", "key 'params'"),
        ("controller = \n", "ExperimentFileError", "not a valid TOML"),
    ],
)
def test_a_bad_gains_file_is_named(tmp_path, text: str, exc: str, needle: str) -> None:  # type: ignore[no-untyped-def]
    from armcontrol import errors
    from armcontrol.experiments.gainfile import read_gains

    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(getattr(errors, exc), match=needle) as info:
        read_gains(path)
    assert str(path) in str(info.value)


def test_experiment_files_take_a_gains_file(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A Monte Carlo file's controller takes its parameters from a gains file (relative to the
    experiment file); its own ``params`` override them; a file of another controller is
    refused naming the key."""
    from armcontrol.errors import ExperimentFileError
    from armcontrol.experiments.gainfile import write_gains
    from armcontrol.experiments.montecarlo import load_montecarlo, montecarlo_experiment_path

    write_gains(tmp_path / "smc.toml", "smc", {"lam": [7.0, 7.0, 7.0], "switching": "sgn"})
    text = montecarlo_experiment_path().read_text()
    marker = 'gains = "gains/smc.toml"\n'
    assert marker in text
    path = tmp_path / "mc.toml"
    path.write_text(text.replace(marker, 'gains = "smc.toml"\nparams = { lam = 20.0 }\n', 1))
    shutil.copytree(montecarlo_experiment_path().parent / "gains", tmp_path / "gains")
    smc = load_montecarlo(path).controllers["smc"]
    assert smc.params["switching"] == "sgn"
    assert smc.params["lam"] == 20.0  # the experiment file's own params win
    write_gains(tmp_path / "smc.toml", "idc", {"kp": 1.0})
    with pytest.raises(ExperimentFileError, match=r"controllers\.smc\.gains.*'idc'"):
        load_montecarlo(path)


def _example_robot(rel: str) -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))) / rel
    if not path.is_file():
        pytest.skip(f"example-robot-data has no {rel}")
    return path


#: The README's kind of move on two arms written by others: robot options, move options.
MOVES = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", [], ["--goal", "0.5"]),
    "panda": (
        "panda_description/urdf/panda.urdf",
        ["--lock", "panda_finger_joint1=0", "--lock", "panda_finger_joint2=0"],
        ["--start", "0,0,0,-2,0,1,0", "--goal", "0.5,0.5,0.5,-1.5,0.5,1.5,0.5"],
    ),
}


#: The case that needs the default procedure (96 + 32 points on the 5 s run): IDC's PD on the
#: Panda has no integral action against the 20 % gravity error, and its best point of 48 + 16
#: on 3 s settles only at 4.98 s (of 96 + 32 on 3 s: at 4.48 s).
EVALUATIONS = {("panda", "idc"): (96, 32, 5.0)}


@pytest.mark.parametrize("arm", sorted(MOVES))
@pytest.mark.parametrize("controller", ["idc", "idc_pid", "smc", "fidlc", "aidlc"])
def test_tuned_gains_settle_the_move_on_real_arms(
    tmp_path: Path, arm: str, controller: str
) -> None:
    """`armcontrol tune` (48 + 16 evaluations, a third of the default, on a 3 s horizon) then
    `armcontrol simulate --gains` on the uncertain plant (masses and inertias ×1.2, 1 kg
    payload, 40 % noise) with another noise seed: every controller settles within 1 s of the
    end of the 2 s move, to the 2 % band of the 0.5 rad move."""
    from armcontrol import cli

    rel, robot_options, move = MOVES[arm]
    robot = ["--robot", str(_example_robot(rel)), *robot_options, *move]
    gains = tmp_path / "gains.toml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ac.errors.ModelWarning)
        first, second, horizon = EVALUATIONS.get((arm, controller), (48, 16, 3.0))
        tuned = ["--evaluations", str(first), "--refine-evaluations", str(second)]
        tuned += ["--duration", str(horizon)]
        assert (
            cli.main(["tune", *robot, "--controller", controller, *tuned, "--out", str(gains)]) == 0
        )
        uncertain = ["--mass-scale", "1.2", "--inertia-scale", "1.2", "--payload", "1"]
        out = tmp_path / "run"
        run = [*robot, "--gains", str(gains), *uncertain, "--disturbance", "0.4", "--seed", "1"]
        assert cli.main(["simulate", *run, "--out", str(out), "--no-progress"]) == 0
    total = json.loads((out / "metrics.json").read_text())["total"]
    assert total["settling_time"] is not None and total["settling_time"] < 3.0, total
    assert abs(total["steady_state_error"]) < 0.02 * 0.5


def test_the_tuned_gains_give_the_tunings_number_in_simulate(tmp_path: Path) -> None:
    """The winner's objective recorded in the gains file is what `simulate --gains` measures
    on the same scenario and seed (the tuning's batch run and the single run agree)."""
    from armcontrol import cli
    from armcontrol.experiments.gainfile import read_gains

    robot = ["--robot", "puma560-3dof", "--goal", "0.4", "--duration", "3", "--seed", "5"]
    uncertain = ["--mass-scale", "1.2", "--inertia-scale", "1.2", "--payload", "1"]
    gains = tmp_path / "aidlc.toml"
    tuned = ["--evaluations", "6", "--refine-evaluations", "2"]
    assert cli.main(["tune", *robot, "--controller", "aidlc", *tuned, "--out", str(gains)]) == 0
    out = tmp_path / "run"
    run = [*robot, *uncertain, "--disturbance", "0.4", "--gains", str(gains)]
    assert cli.main(["simulate", *run, "--out", str(out), "--no-progress"]) == 0
    measured = json.loads((out / "metrics.json").read_text())["total"]["iae"]
    assert measured == pytest.approx(read_gains(gains).info["tuning"]["best"], rel=1e-9)
    # and simulate's own gains for the same move are the suggestion along it
    assert cli.main(["simulate", *robot, "--controller", "smc", "--bandwidth", "15",
                     "--out", str(tmp_path / "smc"), "--no-progress"]) == 0  # fmt: skip
    used = json.loads((tmp_path / "smc" / "settings.json").read_text())["controller_parameters"]
    reference = Ramp([0.0] * 3, [0.4] * 3, duration=2.0)
    want = suggest_gains("smc", ac.models.puma560_3dof(), reference, bandwidth=15, duration=3)
    for key, value in want.items():
        np.testing.assert_allclose(used[key], value, rtol=1e-12)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--controller", "aidcl"], "did you mean 'aidlc'"),
        (["--controller", "aidlc", "-p", "lam=3"], "-p lam: it is searched"),
        (["--controller", "idc", "-p", "kpp=3"], "idc has no parameter 'kpp'"),
        (["--controller", "idc", "--settings", "nope.toml"], "--settings"),
    ],
)
def test_tune_refuses_bad_requests_before_work(
    tmp_path: Path, argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from armcontrol import cli

    assert cli.main(["tune", *argv, "--out", str(tmp_path / "g.toml")]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "g.toml").exists()


def test_tune_does_not_overwrite_a_gains_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from armcontrol import cli

    path = tmp_path / "g.toml"
    path.write_text("mine")
    assert cli.main(["tune", "--controller", "idc", "--out", str(path)]) == 2
    assert "--replace" in capsys.readouterr().err and path.read_text() == "mine"


@pytest.mark.parametrize("key", ["idc", "idc_pid", "fidlc", "smc", "aidlc"])
def test_the_monte_carlo_gains_are_the_reproductions_tuned_winners(key: str) -> None:
    """Each shipped gains file of the Monte Carlo studies, run on the reproduction's tuning
    scenario (the "auto" rule ranges resolved for that scenario's move, as in the tuning),
    gives the best objective and effort that its [tuning] table records."""
    from armcontrol.experiments import load_experiment, validate_experiment
    from armcontrol.experiments.definition import AUTO_RANGE_PARAMETERS
    from armcontrol.experiments.gainfile import read_gains
    from armcontrol.experiments.montecarlo import montecarlo_experiment_path
    from armcontrol.experiments.piltan2011.plan import _Planner, make_design
    from armcontrol.experiments.runs import execute

    gains = read_gains(montecarlo_experiment_path().parent / "gains" / f"{key}.toml")
    defn = load_experiment()
    assert gains.controller == defn.controllers[key].type
    nominal = validate_experiment(defn)
    planner = _Planner(defn, make_design(defn, nominal), nominal, 1.0, Path("."))
    tuned = {k: v for k, v in gains.params.items() if k not in AUTO_RANGE_PARAMETERS}
    task = planner.task("check", key, {}, defn.tuning.scenario, tuned=tuned)
    run = execute(task)
    record = gains.info["tuning"]
    assert run.completed
    assert run.metrics["total"]["iae"] == pytest.approx(record["best"], rel=1e-9)
    assert run.metrics["total"]["peak_torque"] == pytest.approx(record["peak_torque"], rel=1e-9)
