"""Plants that change during a run, in the two file formats: the reproduction's
``[plants.NAME.change]`` and the Monte Carlo study's ``[change]``.

Each key round-trips from the file to the plant that is run (compared with the plant the
Python API builds from the same numbers), a bad key or value is refused with the project's
named error and the dotted key, and the Monte Carlo draws of a change keep the study's
invariants: their own streams, plant i independent of the plant count, every member of a
chunk equal to a separate ``simulate`` run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from armcontrol.cli import main as cli_main
from armcontrol.controllers import CONTROLLERS
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.errors import ExperimentFileError, ExperimentFileTypeError
from armcontrol.experiments import load_experiment, paper_experiment_path
from armcontrol.experiments.montecarlo import (
    Distribution,
    draw_plants,
    load_montecarlo,
    montecarlo_experiment_path,
    run_study,
)
from armcontrol.experiments.montecarlo.study import build_plants, check_draws, noise_std_of
from armcontrol.experiments.runs import build_plant
from armcontrol.models import load_robot
from armcontrol.simulation import PlantChange, VaryingPlant, make_plant, simulate

PAPER_TEXT = paper_experiment_path().read_text(encoding="utf-8")

PICKUP = """
[plants.pickup]
mass_scale = 1.1
friction_scale = 0.5
[plants.pickup.change]
start = 2.5
payload_mass = 1.5

[plants.drift]
[plants.drift.change]
start = 0.0
ramp = 5.0
mass_scale = 1.3
inertia_scale = 1.2

[plants.rub]
friction_scale = 0.5
[plants.rub.change]
start = 1.0
friction_scale = 1.0
"""


def _paper(extra: str = PICKUP, scenario: str = "") -> str:
    """The shipped file with more plants (inserted before its first scenario)."""
    text = PAPER_TEXT.replace("[[scenarios]]", extra + scenario + "\n[[scenarios]]", 1)
    assert text != PAPER_TEXT
    return text


def _write(tmp_path: Path, text: str, name: str = "exp.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _same_plant(a: Any, b: Any) -> None:
    """Two built-in plants with the same masses, inertias, payload and friction."""
    for pa, pb in ((a.before, b.before), (a.after, b.after)):
        np.testing.assert_array_equal(pa.model.link_masses(), pb.model.link_masses())
        for ia, ib in zip(
            pa.model.pinocchio_model.inertias, pb.model.pinocchio_model.inertias, strict=True
        ):
            np.testing.assert_array_equal(ia.toDynamicParameters(), ib.toDynamicParameters())
        assert (pa.friction is None) == (pb.friction is None)
        if pa.friction is not None:
            np.testing.assert_array_equal(pa.friction.viscous, pb.friction.viscous)
            np.testing.assert_array_equal(
                pa.friction.coulomb_positive, pb.friction.coulomb_positive
            )
    assert (a.start, a.ramp) == (b.start, b.ramp)


# --------------------------------------------------------------------------------------------
# the reproduction's file: [plants.NAME.change]
# --------------------------------------------------------------------------------------------


def test_plant_changes_round_trip_from_the_file_to_the_plant(tmp_path: Path) -> None:
    d = load_experiment(_write(tmp_path, _paper()))
    assert d.plants["pickup"].change == PlantChange(2.5, payload_mass=1.5)
    assert d.plants["drift"].change == PlantChange(0.0, ramp=5.0, mass_scale=1.3, inertia_scale=1.2)
    assert d.plants["rub"].change == PlantChange(1.0, friction_scale=1.0)
    assert d.plants["uncertain"].change is None  # the shipped plants do not change
    nominal = load_robot(d.robot)
    api = {
        "pickup": make_plant(
            nominal, mass_scale=1.1, friction_scale=0.5, change=PlantChange(2.5, payload_mass=1.5)
        ),
        "drift": make_plant(
            nominal, change=PlantChange(0.0, ramp=5.0, mass_scale=1.3, inertia_scale=1.2)
        ),
        "rub": make_plant(nominal, friction_scale=0.5, change=PlantChange(1.0, friction_scale=1.0)),
    }
    for name, expected in api.items():
        plant = build_plant(d.robot, d.plants[name])
        assert isinstance(plant, VaryingPlant)
        _same_plant(plant, expected)
    pick = build_plant(d.robot, d.plants["pickup"])
    extra = pick.after.model.link_masses() - pick.before.model.link_masses()
    np.testing.assert_allclose(extra, [0.0, 0.0, 1.5], atol=1e-12)  # the payload, on link 3


def test_a_scenario_on_a_changing_plant_runs_through_the_study_workers(tmp_path: Path) -> None:
    """The worker's run of a scenario on the pick-up plant is the Python API's run."""
    from armcontrol.experiments.records import RunTask
    from armcontrol.experiments.runs import execute

    d = load_experiment(_write(tmp_path, _paper()))
    ref = d.reference.build()
    task = RunTask(
        key="pickup",
        label="IDC",
        controller_type="idc",
        params={"kp": 400.0, "kv": 40.0},
        robot=d.robot,
        plant=d.plants["pickup"],
        reference=d.reference,
        duration=3.0,
        sample_time=d.sample_time,
        substeps=d.substeps,
        noise_std=None,
        correlation_time=d.disturbance.correlation_time,
        seed=0,
        keep="none",
    )
    out = execute(task)
    nominal = load_robot(d.robot)
    plant = make_plant(
        nominal, mass_scale=1.1, friction_scale=0.5, change=PlantChange(2.5, payload_mass=1.5)
    )
    res = simulate(plant, CONTROLLERS["idc"](nominal, kp=400.0, kv=40.0), ref, duration=3.0)
    err = np.abs(res.error)
    assert out.completed  # type: ignore[union-attr]
    assert out.metrics["total"]["iae"] == pytest.approx(  # type: ignore[union-attr]
        float(np.sum(np.trapezoid(err, res.t, axis=0))), rel=1e-12
    )


USE_PICKUP = '\n[[scenarios]]\nname = "picked"\nplant = "pickup"\ndisturbance = false\n'

BAD_CHANGES = [
    # (in PICKUP: old, new; a scenario to add; the key the message names, a word it holds;
    # whether it is a wrong type)
    ("payload_mass = 1.5\n", "", "", "plants.pickup.change", "must set at least one", False),
    ("start = 2.5", "ramp = 0.0", "", "plants.pickup.change.start", "is required", False),
    ("start = 2.5", "strat = 2.5", "", "plants.pickup.change.start", "misspelt", False),
    ("start = 2.5", "start = -1.0", "", "plants.pickup.change.start", "must be >= 0", False),
    ("start = 2.5", 'start = "2.5"', "", "plants.pickup.change.start", "a number", True),
    ("payload_mass = 1.5", "payload_mas = 1.5", "", "plants.pickup.change.payload_mas",
     "unknown key", False),
    ("payload_mass = 1.5", "payload_mass = 1e4", "", "plants.pickup.change.payload_mass",
     "MAX_PAYLOAD_RATIO", False),
    ("mass_scale = 1.3", "mass_scale = 0.0", "", "plants.drift.change.mass_scale", "> 0", False),
    ("ramp = 5.0", "ramp = -5.0", "", "plants.drift.change.ramp", "must be >= 0", False),
    ("start = 2.5", "start = 7.0", USE_PICKUP, "plants.pickup.change.start",
     "would not happen", False),
    ("start = 2.5", "start = 4.9995", USE_PICKUP, "plants.pickup.change.start",
     "would not happen", False),
]  # fmt: skip


@pytest.mark.parametrize(
    ("old", "new", "scenario", "key", "word", "wrong_type"),
    BAD_CHANGES,
    ids=[f"{b[3]}-{i}" for i, b in enumerate(BAD_CHANGES)],
)
def test_bad_plant_changes_are_named_with_the_dotted_key(
    tmp_path: Path, old: str, new: str, scenario: str, key: str, word: str, wrong_type: bool
) -> None:
    assert old in PICKUP
    path = _write(tmp_path, _paper(PICKUP.replace(old, new, 1), scenario))
    with pytest.raises(ExperimentFileError) as info:
        load_experiment(path)
    msg = str(info.value)
    assert f"key '{key}'" in msg and word in msg and str(path) in msg, msg
    assert isinstance(info.value, ExperimentFileTypeError) == wrong_type
    assert isinstance(info.value, TypeError if wrong_type else ValueError)


def test_a_change_on_the_last_sample_happens_and_is_accepted(tmp_path: Path) -> None:
    """The last sample instant of a 5 s run at 1 ms is 4.999 s: a change there is run."""
    text = _paper(PICKUP.replace("start = 2.5", "start = 4.999", 1), USE_PICKUP)
    d = load_experiment(_write(tmp_path, text))
    assert d.plants["pickup"].change == PlantChange(4.999, payload_mass=1.5)


def test_a_change_of_friction_needs_the_puma(tmp_path: Path) -> None:
    """A lock of the 6-joint PUMA: its joints are not those of the published friction."""
    text = PAPER_TEXT.replace('robot = "puma560-3dof"', 'robot = "puma560"', 1).replace(
        "[plants.nominal]",
        "[experiment.lock]\njoint4 = 0.0\njoint5 = 0.0\njoint6 = 0.0\n\n[plants.nominal]",
        1,
    )
    text = text.replace("friction_scale = 0.5", "friction_scale = 0.0", 1)
    assert text.count("puma560") >= 1
    rub = "[plants.rub]\n[plants.rub.change]\nstart = 1.0\nfriction_scale = 1.0\n"
    text = text.replace("[[scenarios]]", rub + "\n[[scenarios]]", 1)
    path = _write(tmp_path, text)
    with pytest.raises(ExperimentFileError, match=r"key 'plants\.rub\.change\.friction_scale'"):
        load_experiment(path)


# --------------------------------------------------------------------------------------------
# the Monte Carlo file: [change]
# --------------------------------------------------------------------------------------------

SMALL = """
[experiment]
name = "small pick-up study"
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
count = 4
[plants.mass_scale]
distribution = "uniform"
low = 0.8
high = 1.4
per_link = true
[plants.friction_scale]
distribution = "uniform"
low = 0.0
high = 1.0

[change]
ramp = 0.0
[change.start]
distribution = "uniform"
low = 0.1
high = 0.3
[change.payload_mass]
distribution = "lognormal"
median = 1.0
sigma = 0.5

[controllers.aidlc]
type = "aidlc"
params = { lam = 20.0, a = [45.0, 53.0, 7.0], adaptation_rate = [2000.0, 2400.0, 330.0] }

[run]
chunk_size = 3
"""


def test_the_shipped_pick_up_study_loads() -> None:
    path = montecarlo_experiment_path().with_name("puma560-pickup.toml")
    d = load_montecarlo(path)
    assert d.count == 1000 and len(d.controllers) == 5 and "payload_mass" not in d.distributions
    assert d.change is not None
    c = d.change.distributions
    assert c["start"] == Distribution("uniform", {"low": 1.0, "high": 3.0})
    assert c["ramp"] == Distribution("constant", {"value": 0.0})
    assert c["payload_mass"] == Distribution("lognormal", {"median": 1.0, "sigma": 0.5})


def test_change_draws_round_trip_and_keep_the_streams(tmp_path: Path) -> None:
    d = load_montecarlo(_write(tmp_path, SMALL, "mc.toml"))
    assert d.change is not None
    change = d.change.distributions
    assert set(change) == {"start", "ramp", "payload_mass"}
    big = draw_plants(4000, 3, d.distributions, d.seed, change=change)
    start, mass = big.values["change_start"][:, 0], big.values["change_payload_mass"][:, 0]
    assert start.min() >= 0.1 and start.max() <= 0.3
    assert abs(start.mean() - 0.2) < 0.003 and abs(start.std() - 0.2 / np.sqrt(12)) < 0.002
    assert abs(np.median(mass) - 1.0) < 0.03 and abs(np.log(mass).std() - 0.5) < 0.015
    assert np.all(big.values["change_ramp"] == 0.0)
    # plant i does not depend on the count; the change's streams leave every other draw,
    # and the noise seeds, as they were without it
    few = draw_plants(4, 3, d.distributions, d.seed, change=change)
    for name, v in few.values.items():
        assert np.array_equal(v, big.values[name][:4]), name
    plain = draw_plants(4000, 3, d.distributions, d.seed)
    for name, v in plain.values.items():
        assert np.array_equal(v, big.values[name]), name
    assert np.array_equal(plain.seeds, big.seeds)
    # ... and one change quantity more leaves the others' draws too
    more = draw_plants(
        4000,
        3,
        d.distributions,
        d.seed,
        change={**change, "friction_scale": Distribution("constant", {"value": 1.0})},
    )
    assert np.array_equal(more.values["change_start"], big.values["change_start"])
    assert np.array_equal(more.values["change_payload_mass"], mass[:, None])
    # the plants that are run: a pick-up of plant i's drawn mass at its drawn time
    nominal = load_robot(d.robot)
    plants = build_plants(nominal, few)
    for i, plant in enumerate(plants):
        assert isinstance(plant, VaryingPlant)
        assert plant.start == few.values["change_start"][i, 0] and plant.ramp == 0.0
        extra = plant.after.model.link_masses() - plant.before.model.link_masses()
        np.testing.assert_allclose(extra, [0, 0, few.values["change_payload_mass"][i, 0]])
        assert plant.after.friction is not None and plant.before.friction is not None
        np.testing.assert_array_equal(plant.after.friction.viscous, plant.before.friction.viscous)


def test_a_changing_plant_of_the_study_equals_its_separate_simulation(tmp_path: Path) -> None:
    """Each plant of a chunk (one batch) is simulate() of its plant with its seed; the report
    and the CLI state the change."""
    path = _write(tmp_path, SMALL, "mc.toml")
    d = load_montecarlo(path)
    res = run_study(d, tmp_path / "run", jobs=1)
    nominal = load_robot(d.robot)
    noise = noise_std_of(d, nominal)
    assert d.disturbance is not None and noise is not None
    for i in range(res.samples.count):
        (plant,) = build_plants(nominal, res.samples.rows(i, i + 1))
        for key, c in d.controllers.items():
            r = simulate(
                plant,
                CONTROLLERS[c.type](nominal, **c.params),
                d.reference.build(),
                duration=d.duration,
                disturbance=BandLimitedNoise(noise, d.disturbance.correlation_time),
                seed=int(res.samples.seeds[i]),
            )
            iae = float(np.sum(np.trapezoid(np.abs(r.error), r.t, axis=0)))
            assert res.metrics[key]["iae"][i] == pytest.approx(iae, rel=1e-12)
            fixed = simulate(
                plant.before,
                CONTROLLERS[c.type](nominal, **c.params),
                d.reference.build(),
                duration=d.duration,
                disturbance=BandLimitedNoise(noise, d.disturbance.correlation_time),
                seed=int(res.samples.seeds[i]),
            )
            assert not np.array_equal(fixed.q, r.q)  # the pick-up acted
    out = tmp_path / "cli"
    code = cli_main(
        ["montecarlo", str(path), "--out", str(out), "--jobs", "1", "--plants", "2",
         "--no-figures", "--no-progress"]
    )  # fmt: skip
    assert code == 0
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "Every plant changes during the run" in report and "payload_mass lognormal" in report
    header = (out / "plants.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "change_start" in header and "change_payload_mass" in header


def _mc_error(tmp_path: Path, text: str) -> ExperimentFileError:
    with pytest.raises(ExperimentFileError) as info:
        load_montecarlo(_write(tmp_path, text, "bad.toml"))
    return info.value


@pytest.mark.parametrize(
    ("old", "new", "key", "word"),
    [
        ("ramp = 0.0\n", "ramp = 0.0\nrmap = 1.0\n", "change.rmap", "did you mean 'ramp'"),
        ("ramp = 0.0", "ramp = -1.0", "change.ramp", "must be >= 0"),
        ("low = 0.1\nhigh = 0.3", "low = 0.1\nhigh = 0.5", "change.start", "horizon of 0.4 s"),
        (
            'distribution = "uniform"\nlow = 0.1\nhigh = 0.3',
            'distribution = "lognormal"\nmedian = 0.2\nsigma = 0.1',
            "change.start",
            "use a uniform",
        ),
        (
            'distribution = "uniform"\nlow = 0.1\nhigh = 0.3',
            'distribution = "uniform"\nlow = -0.1\nhigh = 0.3',
            "change.start.distribution",
            "must be >= 0",
        ),
        (
            "[change.start]\n",
            "[change.strat]\n",
            "change.start",
            "is required",
        ),
        (
            "median = 1.0\nsigma = 0.5\n\n[controllers",
            'median = 1.0\nsigma = 0.5\n[change.payload_offset]\ndistribution = "constant"\n'
            "value = 0.0\n\n[controllers",
            "change.payload_offset",
            "unknown key",
        ),
        (
            '[change.payload_mass]\ndistribution = "lognormal"',
            '[change.payload_mass]\ndistribution = "normal"\nmean = 0.5\nstd = 0.5\n[change.x]\n',
            "change.payload_mass.distribution",
            "must be >= 0",
        ),
        (
            '[change.payload_mass]\ndistribution = "lognormal"\nmedian = 1.0\nsigma = 0.5\n',
            "",
            "change",
            "must set at least one of mass_scale",
        ),
        (
            '[change.payload_mass]\ndistribution = "lognormal"\nmedian = 1.0\nsigma = 0.5\n',
            '[change.payload_mass]\ndistribution = "uniform"\nlow = 0.0\nhigh = 1e4\n',
            "change.payload_mass",
            "MAX_PAYLOAD_RATIO",
        ),
    ],
)
def test_bad_monte_carlo_changes_are_named(
    tmp_path: Path, old: str, new: str, key: str, word: str
) -> None:
    assert old in SMALL, old
    err = _mc_error(tmp_path, SMALL.replace(old, new, 1))
    assert f"key '{key}'" in str(err) and word in str(err), str(err)
    assert isinstance(err, ValueError)


def test_a_changed_quantity_must_be_a_distribution_table(tmp_path: Path) -> None:
    text = SMALL.replace(
        '[change.payload_mass]\ndistribution = "lognormal"\nmedian = 1.0\nsigma = 0.5\n', ""
    ).replace("ramp = 0.0\n", "ramp = 0.0\npayload_mass = 2.0\n")
    err = _mc_error(tmp_path, text)
    assert isinstance(err, ExperimentFileTypeError) and isinstance(err, TypeError)
    assert "key 'change.payload_mass'" in str(err) and 'distribution = "constant"' in str(err)


def test_a_change_of_friction_in_the_study_needs_the_puma(tmp_path: Path) -> None:
    text = SMALL.replace('robot = "puma560-3dof"', 'robot = "two-link"')
    text = text.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0]").replace(
        "[10.0, 15.0, -15.0]", "[10.0, 15.0]"
    )
    text = text.replace(
        "a = [45.0, 53.0, 7.0], adaptation_rate = [2000.0, 2400.0, 330.0]", "a = 5.0"
    )
    text = text.replace(
        '[plants.friction_scale]\ndistribution = "uniform"\nlow = 0.0\nhigh = 1.0\n', ""
    ).replace(
        "[change.start]",
        '[change.friction_scale]\ndistribution = "constant"\nvalue = 1.0\n[change.start]',
    )
    err = _mc_error(tmp_path, text)
    assert "key 'change.friction_scale'" in str(err)


def test_an_unbounded_draw_is_checked_before_any_work(tmp_path: Path) -> None:
    """A log-normal payload has no upper end: a draw above MAX_PAYLOAD_RATIO × the arm's mass
    is refused, naming the plant, before any chunk runs (and before the folder is made)."""
    text = SMALL.replace("median = 1.0\nsigma = 0.5", "median = 1.0\nsigma = 4.0")
    d = load_montecarlo(_write(tmp_path, text, "mc.toml"))
    out = tmp_path / "never"
    assert d.change is not None
    samples = draw_plants(50, 3, d.distributions, d.seed, change=d.change.distributions)
    with pytest.raises(ExperimentFileError, match=r"key 'change\.payload_mass': plant \d+"):
        check_draws(d, samples, load_robot(d.robot))
    with pytest.raises(ExperimentFileError, match=r"change\.payload_mass"):
        run_study(d, out, jobs=1, count=50)
    assert not out.exists()
