"""Speed of the closed loop, one arm and thousands, each figure beside a reference of the same run.

Run: ``python benchmarks/bench_simulation.py [--quick]`` (about 3 minutes; ``--quick`` runs
100 plants instead of 1000 and skips the cold-start runs). The scenario is the 3-joint PUMA
560 on an uncertain plant (masses and inertias ×1.2 for the single run, drawn per plant for the
batches; 1 kg payload; the PUMA joint friction) with the 40 % band-limited torque noise, a
ramp to (0.6, 0.5, −0.4) rad in 2 s, 10 s at 1 kHz with RK4.

It prints

1. one 10 s AIDLC run: ``simulate`` against real time, and its cost per 1 ms sample against
   calling Pinocchio's ``crba`` + ``rnea`` + 4 × ``aba`` from Python for the same step;
2. B = 1, 10, 100, 1000 plants × 10 s in one ``simulate_batch`` call (metrics only) for AIDLC,
   IDC, SMC and FIDLC (729 rules): plant-steps per second against the sequential loop of
   ``simulate``, and the peak memory of the process;
3. one controller call from Python: the object API (``ctrl(t, q, ...)``, checked) against the
   explicit-state ``step`` and the law alone inside compiled code;
4. the whole-process time of ``armcontrol simulate`` against ``python -c "import numpy,
   pinocchio"``, and beside it the least that any compiled code costs a new process (import
   Numba, set up its CPU target, load one cached function), medians of 5 run in turn.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from armcontrol.controllers import make_controller
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.models import Manipulator, puma560_3dof, puma560_friction
from armcontrol.references import Ramp
from armcontrol.simulation import Plant, simulate, simulate_batch
from armcontrol.simulation.simulator import law_seconds_per_call

DURATION = 10.0
TS = 1e-3
STEPS = int(round(DURATION / TS))
GOAL = [0.6, 0.5, -0.4]
#: Controller settings of the batch runs (FIDLC: 3 sets per input, 3^6 = 729 rules).
CONTROLLERS: dict[str, dict[str, Any]] = {
    "aidlc": {},
    "idc": {},
    "smc": {},
    "fidlc": {
        "sets_per_input": 3,
        "q_range": [[-0.2, 0.8], [-0.2, 0.7], [-0.6, 0.2]],
        "dq_range": [[-1.0, 1.0]] * 3,
    },
}


def median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def uncertain_plants(nominal: Manipulator, count: int, seed: int = 0) -> list[Plant]:
    """Plants with masses and inertias ×U(0.8, 1.4) per link, payload U(0, 2) kg, friction
    ×U(0.5, 1)."""
    rng = np.random.default_rng(seed)
    friction = puma560_friction(3)
    return [
        Plant(
            nominal.perturbed(
                mass_scale=rng.uniform(0.8, 1.4, 3),
                inertia_scale=rng.uniform(0.8, 1.4, 3),
                payload_mass=rng.uniform(0.0, 2.0),
            ),
            friction.scaled(rng.uniform(0.5, 1.0)),
        )
        for _ in range(count)
    ]


def single_run(nominal: Manipulator, reference: Ramp, noise: BandLimitedNoise) -> None:
    plant = Plant(nominal.perturbed(mass_scale=1.2, inertia_scale=1.2, payload_mass=1.0),
                  puma560_friction(3))  # fmt: skip
    ctrl = make_controller("aidlc", nominal)

    def run() -> object:
        return simulate(plant, ctrl, reference, duration=DURATION, disturbance=noise, seed=1)

    run()  # loads the compiled code
    t_sim = median_time(run, 5)
    # the reference: Pinocchio's own calls for one sample (controller crba + rnea, 4 × aba)
    m, d = plant.model.pinocchio_model, plant.model.pinocchio_model.createData()
    q, v, a = np.array([0.1, 0.2, -0.3]), np.array([0.3, -0.2, 0.1]), np.ones(3)

    def pinocchio_step() -> None:
        pin.crba(m, d, q)
        pin.rnea(m, d, q, v, a)
        for _ in range(4):
            pin.aba(m, d, q, v, a)

    n_ref = 20000
    t0 = time.perf_counter()
    for _ in range(n_ref):
        pinocchio_step()
    t_ref = (time.perf_counter() - t0) / n_ref
    print("1. one run: 10 s of the 3-joint PUMA 560, AIDLC, uncertain plant, friction, 40 % noise")
    print(
        f"   simulate                          {t_sim:7.3f} s   {DURATION / t_sim:6.0f}x real time"
    )
    print(f"   per 1 ms sample                   {t_sim / STEPS * 1e6:7.2f} us (whole run)")
    print(f"   Pinocchio crba + rnea + 4 x aba   {t_ref * 1e6:7.2f} us from Python, same step")


def batches(
    nominal: Manipulator, reference: Ramp, noise: BandLimitedNoise, sizes: list[int]
) -> None:
    print("\n2. B plants x 10 s in one simulate_batch call (log='metrics'), plant-steps/s")
    print(
        "   controller  "
        + "".join(f"{'B=' + str(b):>12}" for b in sizes)
        + "   sequential simulate"
    )
    plants = uncertain_plants(nominal, max(sizes))
    for name, options in CONTROLLERS.items():
        ctrl = make_controller(name, nominal, **options)
        simulate_batch(plants[:2], ctrl, reference, duration=0.01, disturbance=noise, log="metrics")
        rates = []
        for b in sizes:
            t0 = time.perf_counter()
            res = simulate_batch(
                plants[:b], ctrl, reference, duration=DURATION, disturbance=noise,
                seeds=list(range(b)), log="metrics",
            )  # fmt: skip
            dt = time.perf_counter() - t0
            assert res.completed.all(), res.failures()[:3]
            rates.append(b * STEPS / dt)
        t_seq = median_time(
            lambda c=ctrl: simulate(plants[0], c, reference, duration=DURATION, disturbance=noise),
            3,
        )
        cells = "".join(f"{r:12.3g}" for r in rates)
        print(f"   {name:<11} {cells}   {STEPS / t_seq:10.3g}   ({max(sizes)} plants: "
              f"{max(sizes) * STEPS / rates[-1]:.1f} s)")  # fmt: skip
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(f"   peak memory of this process: {peak:.2f} GiB")


def call_costs(nominal: Manipulator, reference: Ramp) -> None:
    print("\n3. one controller call from Python (3-joint PUMA)")
    print("   controller   ctrl(...) checked   step()   law in compiled code")
    q = nominal.poses["ready"] + 0.01
    dq = np.full(3, 0.1)
    q_d, dq_d, ddq_d = (np.asarray(x, dtype=float) for x in reference.evaluate(0.5))
    for name, options in CONTROLLERS.items():
        ctrl = make_controller(name, nominal, **options)
        ctrl.reset(TS)
        state = ctrl.initial_state(TS)
        ctrl(0.5, q, dq, q_d, dq_d, ddq_d)
        n = 20000
        t0 = time.perf_counter()
        for _ in range(n):
            ctrl(0.5, q, dq, q_d, dq_d, ddq_d)
        t_call = (time.perf_counter() - t0) / n
        t0 = time.perf_counter()
        for _ in range(n):
            ctrl.step(state, 0.5, q, dq, q_d, dq_d, ddq_d, sample_time=TS)
        t_step = (time.perf_counter() - t0) / n
        t_law = law_seconds_per_call(ctrl, TS, q, dq, reference, budget=0.05)  # type: ignore[arg-type]
        print(f"   {name:<11} {t_call * 1e6:10.2f} us {t_step * 1e6:12.2f} us {t_law * 1e6:11.2f} us"
              f"   (ctrl/step = {t_call / t_step:.2f})")  # fmt: skip


#: The least any compiled code costs a new process: import Numba, set up its CPU target and
#: load one function from its on-disk cache (and exit as ``armcontrol`` does, see
#: :func:`armcontrol.cli.console_main`).
NUMBA_FLOOR = """
import gc, numpy, pinocchio, numba

@numba.njit(cache=True)
def one(x):
    return x + 1.0

one(1.0)
gc.freeze()
"""


def cold_start() -> None:
    exe = [sys.executable, "-m", "armcontrol.cli"]
    sim = [*exe, "simulate", "--robot", "puma560-3dof", "--controller", "aidlc",
           "--duration", "10", "--out", "/tmp/armcontrol-bench", "--replace", "--no-progress"]  # fmt: skip
    base = [sys.executable, "-c", "import numpy, pinocchio"]
    # as on a user's machine, where the package's bytecode is cached after the first import
    # (with PYTHONDONTWRITEBYTECODE set, every run would compile its source again)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}

    def wall(cmd: list[str]) -> float:
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        floor = [sys.executable, str(Path(tmp) / "numba_floor.py")]
        Path(floor[1]).write_text(NUMBA_FLOOR)
        for cmd in (sim, floor):
            wall(cmd)  # compiled code cached on disk
        times: dict[str, list[float]] = {"sim": [], "floor": [], "base": []}
        for _ in range(5):  # in turn, so that a drift of the machine's speed hits all three
            for key, cmd in (("sim", sim), ("floor", floor), ("base", base)):
                times[key].append(wall(cmd))
    t_sim, t_floor, t_base = (statistics.median(times[k]) for k in ("sim", "floor", "base"))
    print("\n4. whole process (median of 5, run in turn)")
    rows = (
        ("armcontrol simulate (10 s AIDLC, no figures)", t_sim),
        ("Numba: import, set up, one cached function", t_floor),
        ("python -c 'import numpy, pinocchio'", t_base),
    )
    for label, t in rows:
        print(f"   {label:<46}{t:6.2f} s   ratio {t / t_base:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 plants, no cold start")
    args = parser.parse_args()
    nominal = puma560_3dof()
    reference = Ramp([0.0, 0.0, 0.0], GOAL, duration=2.0)
    noise = BandLimitedNoise.relative_to_nominal(nominal, reference, DURATION, level=0.4)
    single_run(nominal, reference, noise)
    batches(nominal, reference, noise, [1, 10, 100] if args.quick else [1, 10, 100, 1000])
    call_costs(nominal, reference)
    if not args.quick:
        cold_start()


if __name__ == "__main__":
    main()
