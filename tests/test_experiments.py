"""Tests of armcontrol.experiments: the shipped definition, key validation, the fair-tuning
helpers, and a shortened reproduction run end to end (twice, to check that the same seed gives
the same numbers with one worker and with two), whose claims are recomputed from its JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from armcontrol.cli import main as cli_main
from armcontrol.controllers import AdaptiveFuzzySlidingControl, make_controller
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.errors import DependencyNotInstalled, ExperimentFileError, InvalidParameterError
from armcontrol.experiments import (
    load_experiment,
    paper_experiment_path,
    run_experiment,
    run_experiment_file,
)
from armcontrol.experiments.definition import ReferenceSpec, SearchDimension
from armcontrol.experiments.statistics import paired_comparison
from armcontrol.experiments.tuning import (
    Budget,
    Evaluation,
    basis_energy,
    equivalent_pid,
    evaluate_points,
    match_sliding_gains,
    point_params,
    refine_box,
    select_best,
    space_design,
    stage_designs,
    tune,
)
from armcontrol.metrics import compute_metrics
from armcontrol.models import puma560_3dof, two_link_arm
from armcontrol.references import REFERENCES, Quintic, Ramp, Sinusoid, Step
from armcontrol.simulation import Plant, simulate

PAPER_TEXT = paper_experiment_path().read_text(encoding="utf-8")

#: Horizons of the shortened reproduction (main 0.25 s, drift 3 s): every stage runs.
QUICK = 0.05

FIGURES = (
    "fig6_tracking",
    "fig7_tracking_disturbance",
    "fig8_error_disturbance",
    "torque_disturbance",
    "aidlc_theta_lyapunov",
    "error_pid_comparison",
    "tuning_tradeoff",
    "sensitivity",
    "drift_theta",
)
TABLES = (
    "report.md",
    "results.json",
    "metrics.csv",
    "table1_rms.csv",
    "table2_iae.csv",
    "table3_overshoot_rise.csv",
    "claims.csv",
    "tuning.csv",
    "seeds.csv",
    "sensitivity.csv",
    "drift.csv",
    "base_study.csv",
    "experiment.toml",
)


# ------------------------------------------------------------------------------------------
# the definition
# ------------------------------------------------------------------------------------------


def test_shipped_definition_loads_and_validates() -> None:
    d = load_experiment()
    assert d.robot == "puma560-3dof"
    assert [s.name for s in d.scenarios] == [
        "nominal",
        "nominal+noise",
        "uncertain",
        "uncertain+noise",
    ]
    assert {c.type for c in d.controllers.values()} == {"idc", "fidlc", "smc", "aidlc"}
    assert d.disturbance.level == pytest.approx(0.4)
    # every compared controller has all of its gains searched; one count and budget for all
    gains = {
        "idc": {"kp", "kv"},
        "idc_pid": {"kp", "kv", "ki"},
        "fidlc": {"kp", "kv", "sets_per_input", "overlap"},
        "smc": {"lam", "a", "k", "boundary_layer"},
        "aidlc": {"lam", "a", "adaptation_rate", "s_range"},
    }
    for key, names in gains.items():
        assert {dim.name for dim in d.controllers[key].tune} == names, key
        assert d.controllers[key].shared == "none"
    assert d.tuning.evaluations >= 4
    assert d.tuning.effort is not None and d.tuning.effort.peak_torque > 0
    assert not d.kp  # no shared gains
    assert d.tuning.scenario.reference is not None
    assert d.tuning.scenario.reference != d.reference  # tuning is not on a test trajectory
    assert d.tuning.scenario.seed != d.seed


def _write(tmp_path: Path, text: str, name: str = "exp.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _replace(old: str, new: str) -> str:
    assert old in PAPER_TEXT, old
    return PAPER_TEXT.replace(old, new, 1)


BAD_FILES = [
    # (file text, the key the message must name, a word the message must hold)
    (PAPER_TEXT + "\n[unknwon]\nx = 1\n", "unknwon", "unknown key"),
    (_replace("sample_time = 0.001", "sample_tme = 0.001"), "experiment.sample_t", "sample_tme"),
    (_replace("substeps = 1 ", "substepz = 1 "), "experiment.substepz", "unknown key"),
    (
        _replace('params = { switching = "sat" }', 'params = { swiching = "sat" }'),
        "controllers.smc.params.swiching",
        "switching",
    ),
    (
        _replace("ki = { low = 10.0", "kii = { low = 10.0"),
        "controllers.idc_pid.tune.kii",
        "unknown parameter",
    ),
    (
        _replace('params = { switching = "sat" }', 'params = { switching = "tanh" }'),
        "controllers.smc.params",
        "switching",
    ),
    (_replace("seed = 2011 ", 'seed = "2011" '), "experiment.seed", "integer"),
    (
        _replace("peak_torque = 230.0", "peak_torque = -230.0"),
        "tuning.effort.peak_torque",
        "> 0",
    ),
    (
        _replace("torque_variation = 7000.0", "torque_variaton = 7000.0"),
        "tuning.effort.torque_variaton",
        "torque_variation",
    ),
    (_replace("refine_width = 0.25", "refine_width = 1.5"), "tuning.refine_width", "(0, 1]"),
    (
        _replace('sampler = "latin-hypercube"', 'sampler = "sobol"').replace(
            "evaluations = 96", "evaluations = 24"
        ),
        "tuning.evaluations",
        "power of 2",
    ),
    (
        _replace('label = "IDC"\n', 'label = "IDC"\nshared = "pd"\n'),
        "controllers.idc.shared",
        "[gains]",
    ),
    (_replace("margin = 0.05 ", "margin = 1.5 "), "claims.margin", "(0, 1)"),
    (
        _replace(
            'plant = "uncertain"\ndisturbance = false', 'plant = "uncertian"\ndisturbance = false'
        ),
        "scenarios[2].plant",
        "uncertian",
    ),
    (
        _replace("sigma = { sigma = 0.001 }", "sigma = { sigmaa = 0.001 }"),
        "drift.variants.sigma.sigmaa",
        "sigma",
    ),
    (
        _replace(
            'params = { base = "none", n_sets = 7, overlap = 0.5 }',
            'params = { base = "fuzzy", n_sets = 7, estimator_options = { sets = 3 } }',
        ),
        "controllers.aidlc.params.estimator_options.sets",
        "FuzzyNonlinearEstimator",
    ),
    (
        _replace("goal_deg = [45.0, 60.0, -60.0]", "goal_deg = [45.0, -60.0, -60.0]"),
        "reference.goal_deg",
        "joint limits",
    ),
    (
        _replace(
            'figure_controllers = ["idc", "fidlc", "smc", "aidlc"]',
            'figure_controllers = ["idc", "fdlc"]',
        ),
        "report.figure_controllers",
        "fdlc",
    ),
    (_replace("tie = 0.05", "tie = 0.05\nties = 1"), "base_study.ties", "unknown key"),
    (
        _replace("[[scenarios]]", "[gains]\nkp = 400.0\nkv = 10.0\n\n[[scenarios]]")
        .replace(
            '[controllers.smc]\ntype = "smc"', '[controllers.smc]\ntype = "smc"\nshared = "sliding"'
        )
        .replace(
            'lam = { low = 2.0, high = 300.0, scale = "log" }                    # λ, 1/s\na = { low = 2.0, high = 700.0, scale = "log", times_inertia = true }    # a/M̂_jj, 1/s -> N·m·s/rad\nk =',
            "k =",
        ),
        "gains.kv",
        "kv²",
    ),
    (
        _replace(
            "start_deg = [0.0, 0.0, 0.0]\ngoal_deg = [45.0",
            "start_deg = [0.0, 0.0]\ngoal_deg = [45.0",
        ),
        "reference.goal_deg",
        "entries",
    ),
]


@pytest.mark.parametrize(("text", "key", "word"), BAD_FILES, ids=[b[1] for b in BAD_FILES])
def test_wrong_or_unknown_key_names_key_and_file(
    tmp_path: Path, text: str, key: str, word: str
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ExperimentFileError) as info:
        load_experiment(path)
    msg = str(info.value)
    assert str(path) in msg
    assert key in msg
    assert word in msg
    assert isinstance(info.value, ValueError)


def test_error_comes_before_anything_runs(tmp_path: Path) -> None:
    path = _write(tmp_path, _replace("move_time = 2.0", "move_tim = 2.0"))
    out = tmp_path / "out"
    with pytest.raises(ExperimentFileError, match="move_tim"):
        run_experiment_file(path, out=out, jobs=1, duration_scale=QUICK, progress=False)
    assert not out.exists()


def test_cli_reports_a_bad_file_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, PAPER_TEXT + "\n[extra]\n")
    code = cli_main(["reproduce", str(path), "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert "extra" in err and str(path) in err and "Traceback" not in err


def test_invalid_toml_and_suffix(tmp_path: Path) -> None:
    with pytest.raises(ExperimentFileError, match="not valid TOML"):
        load_experiment(_write(tmp_path, "[experiment\n"))
    with pytest.raises(ExperimentFileError, match=r"\.toml"):
        load_experiment(_write(tmp_path, "x", name="exp.json"))


def test_yaml_needs_pyyaml(tmp_path: Path) -> None:
    try:
        import yaml  # type: ignore[import-untyped]  # noqa: F401
    except ImportError:
        with pytest.raises(DependencyNotInstalled, match="PyYAML"):
            load_experiment(_write(tmp_path, "experiment: {}\n", name="exp.yaml"))
    else:
        pytest.skip("PyYAML is installed")


# ------------------------------------------------------------------------------------------
# fair tuning helpers
# ------------------------------------------------------------------------------------------


def test_matched_sliding_gains_reproduce_the_pd() -> None:
    inertia = np.array([2.0, 3.0, 0.5])
    for kp, kv in ((400.0, 40.0), (100.0, 30.0)):
        lam, a = match_sliding_gains([kp] * 3, [kv] * 3, inertia)
        np.testing.assert_allclose(lam + a / inertia, kv)
        np.testing.assert_allclose(lam * a / inertia, kp)
        assert np.all(lam <= a / inertia + 1e-12)  # λ is the slower root
    with pytest.raises(ValueError, match="kv"):
        match_sliding_gains([400.0] * 3, [10.0] * 3, inertia)


SPACE = (
    SearchDimension("k", 1.0, 1000.0, "log", times_inertia=True),
    SearchDimension("boundary_layer", 0.01, 1.0, "linear"),
    SearchDimension("switching", choices=("sat", "sgn")),
)


@pytest.mark.parametrize("n", [7, 16])
def test_latin_hypercube_design_uses_every_stratum_once_and_is_seeded(n: int) -> None:
    u = space_design(3, n, seed=3)
    assert u.shape == (n, 3)
    for j in range(3):  # the defining property of a Latin hypercube
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    np.testing.assert_array_equal(space_design(3, n, seed=3), u)
    assert not np.array_equal(space_design(3, n, seed=4), u)


def test_sobol_design_is_balanced_and_needs_a_power_of_two() -> None:
    u = space_design(2, 16, seed=1, sampler="sobol")
    for j in range(2):  # a scrambled Sobol net: each half and quarter holds its share
        assert np.bincount(np.floor(u[:, j] * 4).astype(int), minlength=4).tolist() == [4] * 4
    with pytest.raises(InvalidParameterError, match="power of 2"):
        space_design(2, 12, seed=1, sampler="sobol")
    with pytest.raises(InvalidParameterError, match="sampler"):
        space_design(2, 8, seed=1, sampler="grid")


def test_point_params_map_the_unit_cube() -> None:
    inertia = np.array([2.0, 1.0, 0.5])
    lo = point_params(SPACE, [0.0, 0.0, 0.0], inertia)
    assert lo["k"] == [2.0, 1.0, 0.5] and lo["boundary_layer"] == 0.01
    assert lo["switching"] == "sat"
    mid = point_params(SPACE, [0.5, 0.5, 0.75], inertia)
    np.testing.assert_allclose(mid["k"], math.sqrt(1000.0) * inertia, rtol=1e-3)  # log midpoint
    assert mid["boundary_layer"] == pytest.approx(0.505)
    assert mid["switching"] == "sgn"
    with pytest.raises(InvalidParameterError, match="inertia"):
        point_params(SPACE, [0.5, 0.5, 0.5])


def test_refine_box_stays_in_the_cube_and_keeps_a_choice() -> None:
    low, high = refine_box(SPACE, [0.95, 0.5, 0.8], 0.25)
    np.testing.assert_allclose(low, [0.75, 0.375, 0.75])
    np.testing.assert_allclose(high, [1.0, 0.625, 0.75])
    assert point_params(SPACE, low, np.ones(3))["switching"] == "sgn"


def _ev(i: int, objective: float, peak: float, tv: float, budget: Budget) -> Evaluation:
    viol = budget.violations(peak, tv)
    return Evaluation(i, {"x": i}, (0.5,), objective, True, not viol, peak, tv, viol)


def test_select_best_takes_the_lowest_feasible_objective_and_reports_what_binds() -> None:
    budget = Budget(peak_torque=100.0, torque_variation=1000.0)
    evs = [
        _ev(0, 5.0, 50.0, 500.0, budget),
        _ev(1, 1.0, 150.0, 500.0, budget),  # better, but over the peak limit
        _ev(2, 2.0, 90.0, 1500.0, budget),  # better, but over the variation limit
        _ev(3, 3.0, 80.0, 900.0, budget),  # the best within the budget
        _ev(4, 9.0, 20.0, 100.0, budget),
    ]
    r = select_best("c", evs, budget, space=(SearchDimension("x", 0.0, 1.0),))
    assert r.best == 3 and r.best_objective == 3.0 and r.feasible_found
    assert r.binding() == {"peak_torque": 1, "torque_variation": 1}
    # the trade-off front of IAE against peak torque, in order of peak torque
    assert r.pareto() == [4, 0, 3, 2, 1]
    assert budget.violations(101.0, 1001.0) == ("peak_torque", "torque_variation")
    assert budget.violations(math.nan, 0.0) == ("peak_torque",)
    none = select_best("c", [_ev(0, 2.0, 500.0, 0.0, budget), _ev(1, 1.0, 600.0, 0.0, budget)])
    assert not none.feasible_found and none.best == 1  # the best completed point, flagged
    with pytest.raises(InvalidParameterError, match="peak_torque"):
        Budget(peak_torque=0.0, torque_variation=1.0)


def _two_link_case() -> tuple[Any, Any, Any, Any]:
    nominal = two_link_arm()
    plant = Plant(nominal.perturbed(mass_scale=1.3))
    ref = Ramp(np.zeros(2), np.array([0.6, -0.4]), duration=0.3)
    noise = BandLimitedNoise(np.array([0.5, 0.2]), 0.01)
    return nominal, plant, ref, noise


def test_batched_points_equal_their_single_runs() -> None:
    """Every point's totals are those of simulate() + compute_metrics() of the same
    controller, whether it shares a batch (IDC gain sets, FIDLC points of one rule base) or
    not (another rule base); a point the controller rejects is a failed run."""
    nominal, plant, ref, noise = _two_link_case()
    opts = dict(duration=0.4, disturbance=noise, seed=5)
    cases = {
        "idc": [{"kp": 100.0, "kv": 20.0}, {"kp": 900.0, "kv": 60.0, "ki": 50.0}],
        "fidlc": [
            {"kp": 100.0, "kv": 20.0, "sets_per_input": 2},
            {"kp": 400.0, "kv": 40.0, "sets_per_input": 3},
            {"kp": 900.0, "kv": 40.0, "sets_per_input": 2},
        ],
    }
    for ctype, points in cases.items():
        runs = evaluate_points(ctype, nominal, points, plant, ref, **opts)
        for p, run in zip(points, runs, strict=True):
            single = simulate(
                plant, make_controller(ctype, nominal, **p), ref, log_signals=False, **opts
            )
            want = compute_metrics(single).totals
            assert run.completed
            for name in ("iae", "peak_torque", "torque_variation", "rms_error"):
                assert run.totals[name] == pytest.approx(want[name], rel=1e-12, abs=0), name
    bad = evaluate_points("smc", nominal, [{"a": 1e6}], plant, ref, **opts)
    assert not bad[0].completed and "rejected" in (bad[0].message or "")


def test_tune_takes_the_best_point_within_the_budget() -> None:
    """On a small IDC search the winner is, by independent runs of every point, the point
    with the lowest IAE among those within the budget; a budget that binds on peak torque (or
    on the variation) moves the winner away from the unconstrained best."""
    nominal, plant, ref, noise = _two_link_case()
    space = (SearchDimension("kp", 10.0, 1e4, "log"), SearchDimension("kv", 2.0, 200.0, "log"))
    opts = dict(duration=0.4, evaluations=10, seed=2, disturbance=noise, noise_seed=5)
    free = tune("idc", nominal, space, None, plant, ref, **opts)
    evs = free.evaluations
    iae = []
    for e in evs:  # every point again, one simulate() at a time
        r = simulate(
            plant,
            make_controller("idc", nominal, **e.params),
            ref,
            duration=0.4,
            disturbance=noise,
            seed=5,
            log_signals=False,
        )
        m = compute_metrics(r).totals
        iae.append(m["iae"])
        assert e.peak_torque == pytest.approx(m["peak_torque"], rel=1e-12)
    assert free.best == int(np.argmin(iae))  # the minimum, not the maximum
    best = evs[free.best]
    for limit, name in (
        (0.9 * best.peak_torque, "peak_torque"),
        (0.9 * best.torque_variation, "torque_variation"),
    ):
        budget = Budget(
            peak_torque=limit if name == "peak_torque" else math.inf,
            torque_variation=limit if name == "torque_variation" else math.inf,
        )
        r = tune("idc", nominal, space, budget, plant, ref, **opts)
        ok = [i for i, e in enumerate(evs) if getattr(e, name) <= limit]
        assert r.best == min(ok, key=lambda i: iae[i]), name
        assert getattr(r.best_evaluation, name) <= limit
        assert r.binding()[name] >= 1
    refined = tune("idc", nominal, space, None, plant, ref, refine_evaluations=4, **opts)
    assert [e.stage for e in refined.evaluations] == [1] * 10 + [2] * 4
    assert refined.best_objective <= free.best_objective


def test_designs_drawn_elsewhere_give_the_same_tuning() -> None:
    """A study's main process draws the stages' designs (stage_designs) and the worker tunes
    with them: the same evaluations as designs drawn by tune itself; a design of the wrong
    shape is refused before any run."""
    nominal, plant, ref, noise = _two_link_case()
    space = (SearchDimension("kp", 10.0, 1e4, "log"), SearchDimension("kv", 2.0, 200.0, "log"))
    opts = dict(duration=0.2, evaluations=6, seed=2, disturbance=noise, noise_seed=5)
    here = tune("idc", nominal, space, None, plant, ref, refine_evaluations=3, **opts)
    designs = stage_designs(2, 6, 3, seed=2)
    given = tune(
        "idc", nominal, space, None, plant, ref, refine_evaluations=3, designs=designs, **opts
    )
    assert given.evaluations == here.evaluations and given.best == here.best
    assert stage_designs(2, 6, 0, seed=2)[1] is None
    with pytest.raises(InvalidParameterError, match="second stage needs 3 points"):
        tune(
            "idc",
            nominal,
            space,
            None,
            plant,
            ref,
            refine_evaluations=3,
            designs=(designs[0], designs[1][:2]),
            **opts,
        )


def test_adaptive_law_near_zero_is_the_integral_of_s() -> None:
    """K_j(t) ≈ γ_j c_j ∫S_j dt while |S| is small against the set spacing (the step of the
    equivalent-PID derivation that the controller actually takes)."""
    nominal = puma560_3dof()
    gamma = np.array([200.0, 300.0, 50.0])
    ctrl = AdaptiveFuzzySlidingControl(
        nominal, 20.0, [40.0, 50.0, 8.0], gamma, s_range=1.0, base="model"
    )
    plant = Plant(nominal.perturbed(mass_scale=1.05, payload_mass=0.05))
    ref = Ramp(np.zeros(3), np.deg2rad([0.5, 0.5, -0.5]), duration=1.0)
    r = simulate(plant, ctrl, ref, duration=1.5)
    S, K = r.signals["sliding_surface"], r.signals["compensation"]
    assert np.max(np.abs(S)) < 0.05  # small against the set spacing 1/3 rad/s
    c, d = basis_energy(7, 0.5, [1.0] * 3)
    integral = np.vstack([np.zeros((1, 3)), np.cumsum(S, axis=0)[:-1]]) * r.sample_time
    predicted = gamma * c * integral
    err = np.max(np.abs(K - predicted), axis=0) / np.max(np.abs(predicted), axis=0)
    assert np.all(err < 0.02), err
    eq = equivalent_pid(
        np.full(3, 20.0), np.array([40.0, 50.0, 8.0]), gamma, np.array([2.0, 2.5, 0.4]), c, d
    )
    np.testing.assert_allclose(eq.kv, 20.0 + np.array([40.0, 50.0, 8.0]) / [2.0, 2.5, 0.4])
    np.testing.assert_allclose(eq.ki, gamma * c * 20.0 / [2.0, 2.5, 0.4])
    np.testing.assert_allclose(
        eq.kp, (np.array([40.0, 50.0, 8.0]) * 20 + gamma * c) / [2.0, 2.5, 0.4]
    )


def test_reference_scaling_keeps_the_start() -> None:
    r = ReferenceSpec((10.0, 0.0, 0.0), (30.0, 40.0, -20.0), 2.0)
    assert r.scaled(2.0).goal_deg == (50.0, 80.0, -40.0)
    assert r.scaled(2.0).start_deg == r.start_deg


# ------------------------------------------------------------------------------------------
# the shortened reproduction, end to end
# ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def quick_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The shipped experiment with short horizons, once on two workers, once in-process."""
    d = load_experiment()
    a = tmp_path_factory.mktemp("repro_jobs2")
    b = tmp_path_factory.mktemp("repro_jobs1")
    run_experiment(d, out=a, jobs=2, duration_scale=QUICK, progress=False)
    run_experiment(d, out=b, jobs=1, duration_scale=QUICK, progress=False)
    return a, b


def test_reproduction_writes_every_figure_and_table(quick_runs: tuple[Path, Path]) -> None:
    out, _ = quick_runs
    for name in FIGURES:
        png = out / f"{name}.png"
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    for name in TABLES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    md = (out / "report.md").read_text(encoding="utf-8")
    for name in FIGURES:
        assert f"]({name}.png)" in md  # embedded by relative link
    for heading in (
        "Table 1",
        "Table 2",
        "Overshoot and rise time",
        "Assumptions",
        "Tuning",
        "Sensitivity",
        "Parameter drift",
        "N̂_base",
        "advantage comes from",
    ):
        assert heading in md
    assert "Quick check" in md  # a scaled run says so
    res = json.loads((out / "results.json").read_text())
    assert res["duration_scale"] == QUICK
    assert set(res["main"]) == {"nominal", "nominal+noise", "uncertain", "uncertain+noise"}
    assert all(len(runs) == 6 for runs in res["main"].values())
    tun = load_experiment().tuning
    budgets = {tuple(t["stages"]) for t in res["tuning"].values()}
    assert budgets == {(tun.evaluations, tun.refine_evaluations)}  # one count for all
    for t in res["tuning"].values():  # the winner is the best point within the budget
        ok = [e for e in t["evaluations"] if e["feasible"]]
        assert t["best_objective"] == min(e["objective"] for e in ok)
        assert t["best_peak_torque"] <= t["limits"]["peak_torque"]
        assert t["best_torque_variation"] <= t["limits"]["torque_variation"]
    # every noisy scenario over its seeds; the first seed's run is the scenario's one run
    n_seeds = load_experiment().claims.noise_seeds
    assert set(res["seeds"]) == {"nominal+noise", "uncertain+noise"}
    for s, row in res["seeds"].items():
        for k, b in row.items():
            assert b["seeds"] == [res["experiment"]["seed"] + i for i in range(n_seeds)]
            one = res["main"][s][k]["total"]
            for m in ("iae", "rms_error", "overshoot", "peak_torque"):
                assert b["total"][m][0] == pytest.approx(one[m], rel=1e-12, abs=0), (s, k, m)
            assert len(set(b["total"]["iae"])) == n_seeds  # each seed its own noise
    # the paper's numbers are printed beside the measured ones
    t2 = (out / "table2_iae.csv").read_text()
    assert "490.1" in t2 and "411" in t2 and "202" in t2


def _strip_timing(x: Any) -> Any:
    timing = {"runtime_s", "wall_time", "controller_time_mean", "controller_time", "jobs"}
    if isinstance(x, dict):
        return {k: _strip_timing(v) for k, v in x.items() if k not in timing}
    if isinstance(x, list):
        return [_strip_timing(v) for v in x]
    return x


def test_a_finished_reproduction_folder_is_complete(quick_runs: tuple[Path, Path]) -> None:
    """No INCOMPLETE marker; manifest.json lists every file, with its size and SHA-256."""
    import hashlib

    for out in quick_runs:
        assert not (out / "INCOMPLETE").exists()
        manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
        listed = {e["name"]: e for e in manifest["files"]}
        on_disk = {p.name for p in out.iterdir()} - {"manifest.json"}
        assert set(listed) == on_disk >= {f"{n}.png" for n in FIGURES} | set(TABLES)
        for name, entry in listed.items():
            data = (out / name).read_bytes()
            assert entry["bytes"] == len(data)
            assert entry["sha256"] == hashlib.sha256(data).hexdigest()


def test_same_seed_same_numbers_with_one_or_two_workers(quick_runs: tuple[Path, Path]) -> None:
    a, b = (json.loads((p / "results.json").read_text()) for p in quick_runs)
    ra, rb = _strip_timing(a), _strip_timing(b)
    assert ra["main"] == rb["main"]
    assert ra["tuning"] == rb["tuning"]
    assert ra["claims"] == rb["claims"]
    assert ra == rb
    assert (quick_runs[0] / "metrics.csv").read_text().count("\n") > 100


def test_the_report_opens_with_its_bottom_line(quick_runs: tuple[Path, Path]) -> None:
    """The first paragraph after the title is a short bottom line whose numbers are those of
    results.json (recomputed here from the per-seed numbers)."""
    out, _ = quick_runs
    md = (out / "report.md").read_text(encoding="utf-8")
    res = json.loads((out / "results.json").read_text())
    blocks = [b.strip() for b in md.split("\n\n") if b.strip()]
    assert blocks[0].startswith("# ")
    first = blocks[1]
    assert first.startswith("**Bottom line.**")
    assert md.index(first) < md.index("\n## ") < md.index("| ")  # before every section, table
    assert len(first) < 900
    counted = [c for c in res["claims"] if not c.get("construction")]
    held = sum(bool(c["holds"]) for c in counted)
    assert f"{held} of the paper's {len(counted)} claims" in first
    assert "Quick check" in first  # a scaled run says so where the reader starts
    for scen, text in res["ranking"].items():
        lead = text.split(" < ")[0].replace(" ≈ ", " and ")
        assert lead in first and scen in first, (scen, lead)
    st = res["claim_settings"]
    for s in res["main"]:
        a, b = _values(res, s, "aidlc", "iae"), _values(res, s, "idc", "iae")
        ratio = (
            a[0] / b[0]
            if a.size == 1
            else paired_comparison(
                a, b, confidence=st["confidence"], margin=st["margin"]
            ).median_ratio.estimate
        )
        assert f"{ratio:.2g}" in first, (s, ratio)


def test_timing_columns_give_the_median_and_spread_of_repeats(
    quick_runs: tuple[Path, Path],
) -> None:
    from armcontrol.experiments.runs import TIMING_REPEATS

    out, _ = quick_runs
    res = json.loads((out / "results.json").read_text())
    md = (out / "report.md").read_text(encoding="utf-8")
    assert f"time/call [µs], median [min–max] of {TIMING_REPEATS} |" in md
    section = md[md.index("## All metrics") : md.index("## Tuning")]
    for s, runs in res["main"].items():
        for e in runs.values():
            t = e["controller_time"]
            assert len(t["repeats"]) == TIMING_REPEATS and min(t["repeats"]) > 0
            assert t["min"] <= t["median"] <= t["max"]
            assert t["median"] == pytest.approx(float(np.median(t["repeats"])))
            cell = f"| {t['median'] * 1e6:.3g} [{t['min'] * 1e6:.3g}–{t['max'] * 1e6:.3g}] |"
            assert cell in section, (s, e["label"], cell)
    bs = res["base_study"]
    k = TIMING_REPEATS * len(bs["scenarios"])  # the repeats of every scenario's run
    assert f"time/call [µs], median [min–max] of {k} |" in md
    assert all(len(r["controller_time"]["repeats"]) == k for r in bs["rows"])


# -- the claims, recomputed from the numbers -------------------------------------------------


def _values(res: dict[str, Any], s: str, who: str, m: str) -> np.ndarray:
    """A metric over the noise seeds of a noisy scenario, else its one run (+inf: failed)."""
    key = res["roles"][who]
    batch = res["seeds"].get(s, {}).get(key)
    if batch is not None:
        return np.array(
            [
                x if ok else math.inf
                for x, ok in zip(batch["total"][m], batch["completed"], strict=True)
            ],
            dtype=float,
        )
    run = res["main"][s][key]
    if not run["completed"]:
        return np.array([math.inf])
    x = run["total"].get(m)
    return np.array([math.nan if x is None else float(x)])


def _lower(a: np.ndarray, b: np.ndarray, st: dict[str, Any]) -> bool:
    """A lower than B: by the margin in one run (no spread), by the paired comparison over
    seeds (beyond the noise and the margin)."""
    if np.isnan(a).any() or np.isnan(b).any():
        return False
    if a.size == 1:
        if math.isinf(a[0]) and math.isinf(b[0]):
            return False
        ratio = a[0] / b[0] if b[0] > 0 else (math.inf if a[0] > 0 else 1.0)
        return bool(ratio < 1 / (1 + st["margin"]))
    pc = paired_comparison(a, b, confidence=st["confidence"], margin=st["margin"])
    return pc.verdict == "A lower"


def _matches(a: np.ndarray, b: np.ndarray, paper: float, st: dict[str, Any]) -> bool:
    """A/B within the factor of the paper's ratio (over seeds: the median ratio's interval)."""
    f = st["ratio_factor"]
    if np.isnan(a).any() or np.isnan(b).any():
        return False
    if a.size == 1:
        return bool(paper / f <= a[0] / b[0] <= paper * f)
    mr = paired_comparison(a, b, confidence=st["confidence"], margin=st["margin"]).median_ratio
    return bool(paper / f <= mr.low and mr.high <= paper * f)


def _recompute_claims(res: dict[str, Any]) -> dict[str, bool]:
    """The report's claim rules, written again from the paper and the JSON numbers."""
    st = res["claim_settings"]
    tol, zero = st["rise_time_tolerance"], st["zero_overshoot"]

    def v(s: str, who: str, m: str) -> np.ndarray:
        return _values(res, s, who, m)

    out: dict[str, bool] = {}
    for plant, c, n in res["pairs"]:
        for cond, s in (("clean", c), ("noise", n)):
            out[f"overshoot_{cond}@{plant}"] = _lower(
                v(s, "aidlc", "overshoot"), v(s, "idc", "overshoot"), st
            )
        oa_c, oa_n = v(c, "aidlc", "overshoot"), v(n, "aidlc", "overshoot")
        out[f"aidlc_no_overshoot@{plant}"] = bool((oa_c <= zero).all() and (oa_n <= zero).all())
        oi_n = v(n, "idc", "overshoot")
        out[f"idc_overshoot_grows@{plant}"] = _lower(
            np.full(oi_n.shape, v(c, "idc", "overshoot")[0]), oi_n, st
        )
        ri, ra = v(c, "idc", "rise_time")[0], v(c, "aidlc", "rise_time")[0]
        out[f"same_rise_time@{plant}"] = bool(abs(ra - ri) <= tol * ri)
        for cond, s, paper in (("clean", c, 1e-4 / 1.8e-3), ("noise", n, 1.3e-4 / 0.012)):
            ei, ea = v(s, "idc", "rms_error"), v(s, "aidlc", "rms_error")
            out[f"rms_{cond}@{plant}"] = _lower(ea, ei, st)
            out[f"rms_ratio_{cond}@{plant}"] = _matches(ea, ei, paper, st)
        gi = v(n, "idc", "rms_error") / v(c, "idc", "rms_error")[0]
        ga = v(n, "aidlc", "rms_error") / v(c, "aidlc", "rms_error")[0]
        out[f"noise_hurts_idc_more@{plant}"] = _lower(ga, gi, st)
        for cond, s in (("clean", c), ("noise", n)):
            ii, iff, ia = v(s, "idc", "iae"), v(s, "fidlc", "iae"), v(s, "aidlc", "iae")
            out[f"iae_order_{cond}@{plant}"] = _lower(ia, iff, st) and _lower(iff, ii, st)
            out[f"iae_ratio_aidlc_{cond}@{plant}"] = _matches(ia, ii, 202 / 490.1, st)
            out[f"iae_ratio_fidlc_{cond}@{plant}"] = _matches(iff, ii, 411 / 490.1, st)
    return out


def _report_verdicts(md: str) -> dict[str, str]:
    verdicts = {}
    for line in md.splitlines():
        if line.startswith("| `"):
            cid = line.split("`")[1]
            for word in ("does not hold", "undecided", "holds"):
                if f"**{word}**" in line:
                    verdicts[cid] = word
                    break
    return verdicts


def test_claims_follow_from_the_numbers(quick_runs: tuple[Path, Path]) -> None:
    out, _ = quick_runs
    res = json.loads((out / "results.json").read_text())
    expected = _recompute_claims(res)
    claims = {c["id"]: c for c in res["claims"]}
    assert set(claims) == set(expected)
    verdicts = _report_verdicts((out / "report.md").read_text(encoding="utf-8"))
    for cid, holds in expected.items():
        assert claims[cid]["holds"] == holds, cid
        word = "holds" if holds else ("does not hold" if claims[cid]["determined"] else "undecided")
        assert verdicts[cid] == word, cid
    with (out / "claims.csv").open() as fh:
        rows = {line.split(",")[0]: line.rstrip().split(",")[-1] for line in fh.readlines()[1:]}
    for cid, holds in expected.items():
        assert rows[cid] == str(holds), cid


def test_findings_and_base_choice_follow_from_the_numbers(quick_runs: tuple[Path, Path]) -> None:
    out, _ = quick_runs
    res = json.loads((out / "results.json").read_text())
    st = res["claim_settings"]
    for f in res["findings"]:
        other = f["id"].split("@")[0].removeprefix("aidlc_beats_")
        s = f["group"]
        want = _lower(_values(res, s, "aidlc", "iae"), _values(res, s, other, "iae"), st)
        assert f["holds"] == want, f["id"]
    bs = res["base_study"]
    sums = {r["base"]: r["iae_sum"] for r in bs["rows"]}
    lowest = min(sums.values())
    tied = [b for b, x in sums.items() if x <= (1 + bs["tie"]) * lowest]
    order = ["none", "gravity", "model", "fuzzy"]
    assert bs["chosen"] == min(tied, key=order.index)
    md = (out / "report.md").read_text(encoding="utf-8")
    assert f"chosen: `{bs['chosen']}`" in md


def test_a_copied_and_trimmed_definition_runs(tmp_path: Path) -> None:
    """A user's copy without the optional studies, with a smaller budget, runs end to end."""
    start = PAPER_TEXT.index("# AIDLC's inverse-dynamic-like part")
    end = PAPER_TEXT.index("# How the paper's claims are judged")
    text = (
        (PAPER_TEXT[:start] + PAPER_TEXT[end:])
        .replace("evaluations = 96", "evaluations = 2")
        .replace("refine_evaluations = 32", "refine_evaluations = 1")
        .replace("noise_seeds = 20", "noise_seeds = 3")
    )
    path = _write(tmp_path, text, name="mine.toml")
    d = load_experiment(path)
    assert d.base_study is None and d.sensitivity is None and d.drift is None
    out = tmp_path / "out"
    repro = run_experiment_file(path, out=out, jobs=1, duration_scale=0.02, progress=False)
    res = json.loads((out / "results.json").read_text())
    assert res["sensitivity"] is None and res["drift"] is None and res["base_study"] is None
    assert {t["budget"] for t in res["tuning"].values()} == {3}
    assert {len(b["seeds"]) for row in res["seeds"].values() for b in row.values()} == {3}
    assert (out / "fig8_error_disturbance.png").is_file()
    assert not (out / "drift_theta.png").exists()
    assert (out / "experiment.toml").read_text() == text
    assert repro.report["claims"] == res["claims"]


def test_a_urdf_robot_in_an_experiment_file(tmp_path: Path) -> None:
    """robot = a .urdf path, relative to the experiment file: it loads to the same model as the
    shipped name, and the run's numbers are those of the shipped robot."""
    import shutil

    from armcontrol.models import shipped_urdf

    shutil.copy(shipped_urdf("puma560_3dof"), tmp_path / "arm.urdf")
    start = PAPER_TEXT.index("# AIDLC's inverse-dynamic-like part")
    end = PAPER_TEXT.index("# How the paper's claims are judged")
    trimmed = (
        (PAPER_TEXT[:start] + PAPER_TEXT[end:])
        .replace("evaluations = 96", "evaluations = 4")
        .replace("refine_evaluations = 32", "refine_evaluations = 0")
        .replace("noise_seeds = 20", "noise_seeds = 2")
    )
    # URDF models carry no PUMA friction data: the plants must be friction-free.
    trimmed = trimmed.replace("friction_scale = 0.5", "friction_scale = 0.0")
    by_name = _write(tmp_path, trimmed, name="by_name.toml")
    by_path = _write(
        tmp_path, trimmed.replace('robot = "puma560-3dof"', 'robot = "arm.urdf"'), "by_path.toml"
    )
    d = load_experiment(by_path)
    assert d.robot == str((tmp_path / "arm.urdf").resolve())
    outs = []
    for path in (by_name, by_path):
        out = tmp_path / path.stem
        run_experiment_file(path, out=out, jobs=1, duration_scale=0.02, progress=False)
        outs.append(json.loads((out / "results.json").read_text()))
    a, b = (
        {(s, c): v["total"]["iae"] for s, row in r["main"].items() for c, v in row.items()}
        for r in outs
    )
    assert a.keys() == b.keys()
    assert a == pytest.approx(b, rel=1e-9)

    missing = _write(
        tmp_path, trimmed.replace('robot = "puma560-3dof"', 'robot = "nope.urdf"'), "missing.toml"
    )
    with pytest.raises(ExperimentFileError, match=r"missing\.toml.*experiment\.robot.*not found"):
        load_experiment(missing)


@pytest.mark.parametrize("kind", sorted(REFERENCES))
def test_experiment_files_accept_every_reference_kind_the_cli_does(
    tmp_path: Path, kind: str
) -> None:
    text = _replace("blend = 0.0 ", f'type = "{kind}"\nfrequency = 0.25\nblend = 0.0 ')
    spec = load_experiment(_write(tmp_path, text)).reference
    ref = spec.build()
    assert isinstance(ref, REFERENCES[kind])
    # built independently from the classes, with the file's numbers (degrees in the file)
    start, goal = np.deg2rad([0.0, 0.0, 0.0]), np.deg2rad([45.0, 60.0, -60.0])
    direct = {
        "ramp": lambda: Ramp(start, goal, duration=2.0),
        "step": lambda: Step(start, goal),
        "quintic": lambda: Quintic(start, goal, duration=2.0),
        "sinusoid": lambda: Sinusoid(start, goal - start, np.full(3, 0.25)),
    }[kind]()
    t = np.linspace(0.0, 5.0, 101)
    for a, b in zip(ref.evaluate(t), direct.evaluate(t), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)


def test_an_unknown_reference_kind_is_named_with_the_choices(tmp_path: Path) -> None:
    text = _replace("blend = 0.0 ", 'type = "spline"\nblend = 0.0 ')
    with pytest.raises(ExperimentFileError, match=r"reference\.type.*quintic"):
        load_experiment(_write(tmp_path, text))
