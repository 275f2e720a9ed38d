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
from armcontrol.controllers import AdaptiveFuzzySlidingControl
from armcontrol.errors import DependencyNotInstalled, ExperimentFileError
from armcontrol.experiments import (
    load_experiment,
    paper_experiment_path,
    run_experiment,
    run_experiment_file,
)
from armcontrol.experiments.definition import ControllerSpec, ReferenceSpec, SearchDimension
from armcontrol.experiments.tuning import (
    basis_energy,
    equivalent_pid,
    latin_hypercube,
    match_sliding_gains,
)
from armcontrol.models import puma560_3dof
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
    # every tuned controller has a search space; the budget is one number for all
    assert all(
        c.tune for k, c in d.controllers.items() if k in ("idc_pid", "fidlc", "smc", "aidlc")
    )
    assert d.tuning.evaluations >= 4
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
    (_replace("kp = 400.0", "kp = -400.0"), "gains.kp", "> 0"),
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
            'params = { base = "gravity", n_sets = 7, overlap = 0.5 }',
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
    (
        _replace('[tuning.effort]\nreference = "idc"', '[tuning.effort]\nreference = "pid"'),
        "tuning.effort.reference",
        "pid",
    ),
    (_replace("tie = 0.05", "tie = 0.05\nties = 1"), "base_study.ties", "unknown key"),
    (_replace("kv = 40.0", "kv = 10.0"), "gains.kv", "kv²"),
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


def test_latin_hypercube_uses_every_stratum_once_and_is_seeded() -> None:
    spec = ControllerSpec(
        key="smc",
        type="smc",
        label="SMC",
        tune=(
            SearchDimension("k", 1.0, 1000.0, "log", times_inertia=True),
            SearchDimension("boundary_layer", 0.01, 1.0, "linear"),
            SearchDimension("switching", choices=("sat", "sgn")),
        ),
    )
    inertia = np.array([2.0, 1.0, 0.5])
    pts = latin_hypercube(spec, 8, 3, inertia)
    assert len(pts) == 8
    for name in ("k", "boundary_layer"):
        strata = sorted(int(u[name] * 8) for _, u in pts)
        assert strata == list(range(8))
    for params, _ in pts:
        k = np.array(params["k"])
        np.testing.assert_allclose(k / inertia, k[0] / inertia[0], rtol=1e-3)
        assert 0.01 <= params["boundary_layer"] <= 1.0
        assert params["switching"] in ("sat", "sgn")
    assert latin_hypercube(spec, 8, 3, inertia) == pts
    assert latin_hypercube(spec, 8, 4, inertia) != pts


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
    budgets = {t["budget"] for t in res["tuning"].values()}
    assert budgets == {load_experiment().tuning.evaluations}  # one budget for every controller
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


# -- the claims, recomputed from the numbers -------------------------------------------------


def _recompute_claims(res: dict[str, Any]) -> dict[str, bool]:
    """The report's claim rules, written again from the paper and the JSON numbers."""
    st = res["claim_settings"]
    f, tol, zero = st["ratio_factor"], st["rise_time_tolerance"], st["zero_overshoot"]
    role = res["roles"]

    def v(s: str, who: str, m: str) -> float:
        run = res["main"][s][role[who]]
        x = run["total"].get(m) if run["completed"] else None
        return math.nan if x is None else float(x)

    def within(r: float, paper: float) -> bool:
        return paper / f <= r <= paper * f

    out: dict[str, bool] = {}
    for plant, c, n in res["pairs"]:
        oi_c, oa_c, oi_n, oa_n = (
            v(c, "idc", "overshoot"),
            v(c, "aidlc", "overshoot"),
            v(n, "idc", "overshoot"),
            v(n, "aidlc", "overshoot"),
        )
        out[f"overshoot_clean@{plant}"] = oi_c > oa_c
        out[f"overshoot_noise@{plant}"] = oi_n > oa_n
        out[f"aidlc_no_overshoot@{plant}"] = oa_c <= zero and oa_n <= zero
        out[f"idc_overshoot_grows@{plant}"] = oi_n > oi_c
        ri, ra = v(c, "idc", "rise_time"), v(c, "aidlc", "rise_time")
        out[f"same_rise_time@{plant}"] = abs(ra - ri) <= tol * ri
        for cond, s, paper in (("clean", c, 1e-4 / 1.8e-3), ("noise", n, 1.3e-4 / 0.012)):
            ei, ea = v(s, "idc", "rms_error"), v(s, "aidlc", "rms_error")
            out[f"rms_{cond}@{plant}"] = ea < ei
            out[f"rms_ratio_{cond}@{plant}"] = within(ea / ei, paper)
        out[f"noise_hurts_idc_more@{plant}"] = v(n, "idc", "rms_error") / v(
            c, "idc", "rms_error"
        ) > v(n, "aidlc", "rms_error") / v(c, "aidlc", "rms_error")
        for cond, s in (("clean", c), ("noise", n)):
            ii, iff, ia = v(s, "idc", "iae"), v(s, "fidlc", "iae"), v(s, "aidlc", "iae")
            out[f"iae_order_{cond}@{plant}"] = ia < iff < ii
            out[f"iae_ratio_aidlc_{cond}@{plant}"] = within(ia / ii, 202 / 490.1)
            out[f"iae_ratio_fidlc_{cond}@{plant}"] = within(iff / ii, 411 / 490.1)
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
    adv = res["claim_settings"]["advantage"]
    role = res["roles"]
    for f in res["findings"]:
        other = f["id"].split("@")[0].removeprefix("aidlc_beats_")
        s = f["group"]
        ia = res["main"][s][role["aidlc"]]["total"]["iae"]
        io = res["main"][s][role[other]]["total"]["iae"]
        assert f["holds"] == (ia is not None and io is not None and ia <= (1 - adv) * io)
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
    text = (PAPER_TEXT[:start] + PAPER_TEXT[end:]).replace("evaluations = 12", "evaluations = 2")
    path = _write(tmp_path, text, name="mine.toml")
    d = load_experiment(path)
    assert d.base_study is None and d.sensitivity is None and d.drift is None
    out = tmp_path / "out"
    repro = run_experiment_file(path, out=out, jobs=1, duration_scale=0.02, progress=False)
    res = json.loads((out / "results.json").read_text())
    assert res["sensitivity"] is None and res["drift"] is None and res["base_study"] is None
    assert {t["budget"] for t in res["tuning"].values()} == {2}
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
    trimmed = (PAPER_TEXT[:start] + PAPER_TEXT[end:]).replace("evaluations = 12", "evaluations = 4")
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
