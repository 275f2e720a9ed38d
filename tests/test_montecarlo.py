"""Tests of the Monte Carlo study: the file's checks, the draws, chunking, resume, failures,
the local pool against a real Dask cluster, and the report."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from armcontrol._io import MANIFEST, MARKER
from armcontrol.cli import main
from armcontrol.controllers import CONTROLLERS
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.errors import ExperimentFileError, InvalidParameterError, OutputError
from armcontrol.experiments.montecarlo import (
    Distribution,
    Executor,
    ResumeError,
    draw_plants,
    load_montecarlo,
    montecarlo_experiment_path,
    parse_montecarlo,
    run_study,
    write_report,
)
from armcontrol.experiments.montecarlo.study import build_plants, noise_std_of
from armcontrol.models import load_robot
from armcontrol.simulation import simulate

SMALL = """
[experiment]
name = "small study"
robot = "puma560-3dof"
duration = 0.4
sample_time = 0.001
seed = 5

[reference]
start_deg = [0.0, 0.0, 0.0]
goal_deg = [10.0, 15.0, -15.0]
move_time = 0.3

[disturbance]
level = 0.4
correlation_time = 0.01

[plants]
count = 7
[plants.mass_scale]
distribution = "uniform"
low = 0.8
high = 1.4
per_link = true
[plants.payload_mass]
distribution = "uniform"
low = 0.0
high = 2.0
[plants.friction_scale]
distribution = "uniform"
low = 0.0
high = 1.0

[controllers.idc]
type = "idc"
params = { kp = 400.0, kv = 40.0 }

[controllers.aidlc]
type = "aidlc"
params = { lam = 20.0, a = [45.0, 53.0, 7.0], adaptation_rate = [2000.0, 2400.0, 330.0] }

[run]
chunk_size = 3
"""


def _file(tmp_path: Path, text: str = SMALL, name: str = "mc.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any, Path]:
    out = tmp_path_factory.mktemp("mc")
    defn = load_montecarlo(_file(out, name="small.toml"))
    res = run_study(defn, out / "run", jobs=1)
    return defn, res, out


def test_shipped_study_loads_and_is_paired() -> None:
    d = load_montecarlo()
    assert d.count == 1000 and len(d.controllers) == 5
    assert montecarlo_experiment_path().is_file()
    assert {"mass_scale", "inertia_scale", "payload_mass", "friction_scale"} <= set(d.distributions)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        (
            "low = 0.8\nhigh = 1.4\nper_link",
            "low = 0.8\nhigh = 1.4\nper_lnk",
            "plants.mass_scale.per_lnk",
        ),
        (
            'distribution = "uniform"\nlow = 0.8',
            'distribution = "gamma"\nlow = 0.8',
            "plants.mass_scale.distribution",
        ),
        (
            'distribution = "uniform"\nlow = 0.8\nhigh = 1.4',
            'distribution = "normal"\nmean = 1.0\nstd = 0.3',
            "plants.mass_scale.distribution",
        ),
        ("duration = 0.4", "duration = 0.40025", "experiment.duration"),
        ("move_time = 0.3", "move_time = 3.0", "reference.move_time"),
        ("kp = 400.0, kv", "kpp = 400.0, kv", "controllers.idc.params.kpp"),
        ("count = 7", "count = true", "plants.count"),
        ("level = 0.4", "level = 1e6", "disturbance.level"),
        ("chunk_size = 3", "chunk_size = 0", "run.chunk_size"),
    ],
)
def test_bad_keys_are_named(tmp_path: Path, old: str, new: str, key: str) -> None:
    assert old in SMALL
    with pytest.raises(ExperimentFileError, match=key.replace(".", r"\.")):
        load_montecarlo(_file(tmp_path, SMALL.replace(old, new, 1)))


def test_friction_only_on_the_puma(tmp_path: Path) -> None:
    text = SMALL.replace('robot = "puma560-3dof"', 'robot = "two-link"')
    text = text.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0]").replace(
        "[10.0, 15.0, -15.0]", "[10.0, 15.0]"
    )
    text = text.replace(
        "a = [45.0, 53.0, 7.0], adaptation_rate = [2000.0, 2400.0, 330.0]", "a = 5.0"
    )
    with pytest.raises(ExperimentFileError, match=r"plants\.friction_scale"):
        load_montecarlo(_file(tmp_path, text))


def test_draws_follow_their_distributions_and_streams() -> None:
    dists = {
        "mass_scale": Distribution("uniform", {"low": 0.8, "high": 1.2}, independent=True),
        "inertia_scale": Distribution("lognormal", {"median": 1.1, "sigma": 0.2}),
    }
    s = draw_plants(4000, 3, dists, seed=1)
    m = s.values["mass_scale"]
    assert m.min() >= 0.8 and m.max() <= 1.2
    assert abs(m.mean() - 1.0) < 0.01 and abs(m.std() - 0.4 / np.sqrt(12)) < 0.01
    assert np.corrcoef(m[:, 0], m[:, 1])[0, 1] < 0.05  # per link: independent
    j = s.values["inertia_scale"]
    assert np.all(j[:, 0] == j[:, 2])  # shared by all links
    assert abs(np.median(j[:, 0]) - 1.1) < 0.02 and abs(np.log(j[:, 0]).std() - 0.2) < 0.01
    assert np.all(s.values["payload_mass"] == 0)  # no distribution: the default
    # adding a distribution changes no other quantity's draws, nor the noise seeds
    more = draw_plants(
        4000, 3, {**dists, "payload_mass": Distribution("constant", {"value": 1.0})}, 1
    )
    assert np.array_equal(more.values["mass_scale"], m) and np.array_equal(more.seeds, s.seeds)
    assert np.array_equal(draw_plants(4000, 3, dists, 1).values["mass_scale"], m)  # same seed
    few = draw_plants(10, 3, dists, 1)  # plant i does not depend on the count
    for name, v in few.values.items():
        assert np.array_equal(v, s.values[name][:10]), name
    assert np.array_equal(few.seeds, s.seeds[:10])
    with pytest.raises(InvalidParameterError, match="payload_mass"):
        draw_plants(3, 3, {"payload_mass": Distribution("normal", {"mean": 0.1, "std": 1.0})}, 0)
    with pytest.raises(InvalidParameterError, match="unknown uncertain quantity"):
        draw_plants(3, 3, {"mass": Distribution("constant", {"value": 1.0})}, 0)


def test_a_plant_equals_its_separate_simulation(small: tuple[Any, Any, Path]) -> None:
    """Member i of the study is simulate() of plant i with its seed, for every controller."""
    defn, res, _ = small
    nominal = load_robot(defn.robot)
    noise = noise_std_of(defn, nominal)
    for i in (0, 5):
        (plant,) = build_plants(nominal, res.samples.rows(i, i + 1))
        for key, c in defn.controllers.items():
            r = simulate(
                plant,
                CONTROLLERS[c.type](nominal, **c.params),
                defn.reference.build(),
                duration=defn.duration,
                disturbance=BandLimitedNoise(noise, defn.disturbance.correlation_time),
                seed=int(res.samples.seeds[i]),
            )
            err = np.abs(r.error)
            iae = float(np.sum(np.trapezoid(err, r.t, axis=0)))
            assert res.metrics[key]["iae"][i] == pytest.approx(iae, rel=1e-12)


def test_results_do_not_depend_on_chunks_or_workers(small: tuple[Any, Any, Path]) -> None:
    defn, res, out = small
    other = run_study(defn, out / "chunks7", jobs=2, chunk_size=7)
    for key in defn.controllers:
        for m, v in res.metrics[key].items():
            assert np.array_equal(v, other.metrics[key][m]), (key, m)
    # a prefix of the population: the first plants are the same plants
    prefix = run_study(defn, out / "prefix", jobs=1, count=4)
    assert np.array_equal(prefix.metrics["idc"]["iae"], res.metrics["idc"]["iae"][:4])


def test_dask_local_cluster_gives_the_local_pools_numbers(small: tuple[Any, Any, Path]) -> None:
    pytest.importorskip("distributed")
    defn, res, out = small
    ex = Executor.dask(workers=2)
    try:
        assert ex.workers == 2
        dres = run_study(defn, out / "dask", executor=ex, chunk_size=2)
    finally:
        ex.close()
    for key in defn.controllers:
        for m, v in res.metrics[key].items():
            assert np.array_equal(v, dres.metrics[key][m]), (key, m)


def test_dask_threads_are_checked_before_a_cluster_starts() -> None:
    pytest.importorskip("distributed")
    with pytest.raises(InvalidParameterError, match="threads"):
        Executor.dask(workers=1, threads=0)


def test_resume_runs_only_what_is_missing(small: tuple[Any, Any, Path]) -> None:
    defn, res, out = small
    run = out / "resume"
    run_study(defn, run, jobs=1)
    chunks = sorted(run.glob("chunk-*.npz"))
    assert len(chunks) == 2 * 3  # 2 controllers x ceil(7 / 3)
    assert (run / MARKER).exists()  # no report yet: incomplete
    for p in chunks[::2]:
        p.unlink()  # as if the run had been interrupted
    with pytest.raises(OutputError, match="already holds"):
        run_study(defn, run, jobs=1)  # refuses to mix without --resume
    again = run_study(defn, run, jobs=1, resume=True)
    assert again.chunks_loaded == 3 and again.chunks_run == 3
    for key in defn.controllers:
        assert np.array_equal(again.metrics[key]["iae"], res.metrics[key]["iae"])
    # another study's chunks are not taken for this one
    other = parse_montecarlo(tomllib.loads(SMALL.replace("seed = 5", "seed = 6")), "x", "x")
    with pytest.raises(ResumeError, match="another study"):
        run_study(other, run, jobs=1, resume=True)
    assert not [p for p in run.iterdir() if p.name.endswith(".tmp")]  # no partial file left
    # the report completes the folder; --replace starts afresh and removes the old chunks
    write_report(again, run, figures=False)
    assert not (run / MARKER).exists() and (run / MANIFEST).exists()
    small_run = run_study(defn, run, jobs=1, count=2, replace=True)
    assert len(list(run.glob("chunk-*.npz"))) == 2 and small_run.chunks_loaded == 0


def test_a_diverging_plant_is_counted_and_listed(tmp_path: Path) -> None:
    # kv T_s = 5: the sampled loop of IDC is unstable, so every plant diverges under it
    text = SMALL.replace("kp = 400.0, kv = 40.0", "kp = 1000.0, kv = 5000.0")
    defn = load_montecarlo(_file(tmp_path, text))
    res = run_study(defn, tmp_path / "run", jobs=1, count=4)
    assert len(res.failures["idc"]) == 4 and not res.failures["aidlc"]
    assert np.all(np.isinf(res.metrics["idc"]["iae"]))
    f = res.failures["idc"][0]
    assert 0 < f["time"] < defn.duration and 1 <= f["joint"] <= 3 and f["reason"]
    summary = write_report(res, tmp_path / "run", figures=False)
    assert summary["statistics"]["idc"]["iae"]["failures"] == 4
    assert summary["statistics"]["idc"]["failure_rate"]["estimate"] == 1.0
    (cmp,) = summary["comparisons"]
    assert cmp["verdict"] == "AIDLC lower" and cmp["p_a_better"]["estimate"] == 0.0
    md = (tmp_path / "run" / "report.md").read_text(encoding="utf-8")
    assert "plant 3: at t =" in md
    rows = (tmp_path / "run" / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 * 2 and any(",inf," in r for r in rows)


def test_report_and_cli(small: tuple[Any, Any, Path], capsys: pytest.CaptureFixture[str]) -> None:
    _, res, out = small
    path = out / "small.toml"
    cli_out = out / "cli"
    assert (
        main(["montecarlo", str(path), "--out", str(cli_out), "--jobs", "1", "--no-progress"]) == 0
    )
    printed = capsys.readouterr().out
    assert printed.startswith("**Bottom line** (7 uncertain plants")
    md = (cli_out / "report.md").read_text(encoding="utf-8")
    assert md.splitlines()[2].startswith("**Bottom line**")  # the first lines say it
    for fig in ("distribution", "cdf", "sensitivity", "worst"):
        assert (cli_out / f"{fig}.png").read_bytes()[:4] == b"\x89PNG"
        assert f"]({fig}.png)" in md
    summary = json.loads((cli_out / "summary.json").read_text())
    assert summary["plants"] == 7
    med = summary["statistics"]["aidlc"]["iae"]["median"]
    assert med["estimate"] == pytest.approx(float(np.median(res.metrics["aidlc"]["iae"])))
    assert med["low"] <= med["estimate"] <= med["high"]
    plants = (cli_out / "plants.csv").read_text().splitlines()
    assert plants[0].startswith("plant,noise_seed,mass_scale_1,mass_scale_2,mass_scale_3")
    assert len(plants) == 8
    # bad combinations are usage errors, before any work
    assert main(["montecarlo", str(path), "--scheduler", "tcp://x:1", "--dask-workers", "2"]) == 2
    assert main(["montecarlo", str(out / "missing.toml")]) == 2
