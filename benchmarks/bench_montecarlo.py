"""Speed of the Monte Carlo study: 1000 plants × 10 s × 5 controllers on the local pool, and
the speed-up of a local Dask cluster from 1 to 2 workers.

Run: ``python benchmarks/bench_montecarlo.py [--plants N] [--dask-plants M]`` (about 4
minutes on 2 cores with the defaults). The study is the shipped ``montecarlo/puma560.toml``
(its five controllers and its population of uncertain plants) with the horizon set to 10 s.

It prints

1. the wall time of ``run_study`` for N plants on the embedded local pool (every core), with
   plant-steps per second, beside the same N plants run one ``simulate`` call at a time for a
   sample of them (the reference: a straightforward loop over plants, extrapolated);
2. the wall time of M plants on a Dask ``LocalCluster`` of 1 and of 2 single-threaded worker
   processes (cluster start-up not included), and the speed-up;
3. whether every run gave the same numbers.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace

import numpy as np

from armcontrol.controllers import CONTROLLERS
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.experiments.montecarlo import Executor, load_montecarlo, run_study
from armcontrol.experiments.montecarlo.study import build_plants, noise_std_of
from armcontrol.experiments.runs import param_arrays
from armcontrol.models import load_robot
from armcontrol.simulation import simulate


def sequential_seconds_per_run(defn, samples, count: int) -> float:
    """Mean wall time of one ``simulate`` run per (plant, controller), over ``count`` plants."""
    nominal = load_robot(defn.robot)
    noise = noise_std_of(defn, nominal)
    plants = build_plants(nominal, samples.rows(0, count))
    t0 = time.perf_counter()
    runs = 0
    for i, plant in enumerate(plants):
        for c in defn.controllers.values():
            simulate(
                plant,
                CONTROLLERS[c.type](nominal, **param_arrays(c.params)),
                defn.reference.build(),
                duration=defn.duration,
                sample_time=defn.sample_time,
                disturbance=BandLimitedNoise(noise, defn.disturbance.correlation_time),
                seed=int(samples.seeds[i]),
                log_signals=False,
            )
            runs += 1
    return (time.perf_counter() - t0) / runs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=1000)
    ap.add_argument("--dask-plants", type=int, default=200)
    ap.add_argument("--duration", type=float, default=10.0)
    args = ap.parse_args()
    defn = replace(load_montecarlo(), duration=args.duration)
    n_ctrl = len(defn.controllers)
    steps = round(defn.duration / defn.sample_time)
    with tempfile.TemporaryDirectory() as tmp:
        # warm the workers' compiled code once (not timed)
        run_study(defn, f"{tmp}/warm", jobs=0, count=4)
        t0 = time.perf_counter()
        res = run_study(defn, f"{tmp}/pool", jobs=0, count=args.plants)
        pool_s = time.perf_counter() - t0
        seq = sequential_seconds_per_run(defn, res.samples, 2)
        total_runs = args.plants * n_ctrl
        print(
            f"local pool: {args.plants} plants × {defn.duration:g} s × {n_ctrl} controllers in "
            f"{pool_s:.1f} s ({total_runs * steps / pool_s:.3g} plant-steps/s); "
            f"one simulate() at a time: {seq:.3f} s per run → {seq * total_runs:.0f} s "
            f"(×{seq * total_runs / pool_s:.1f})"
        )
        times = {}
        results = {}
        for workers in (1, 2):
            # one thread per worker, as on a cluster of single-threaded workers, so that the
            # figure is the gain of a second worker and not of a second thread
            ex = Executor.dask(workers=workers, threads=1)
            try:
                run_study(defn, f"{tmp}/dwarm{workers}", executor=ex, count=2 * workers)
                t0 = time.perf_counter()
                results[workers] = run_study(
                    defn,
                    f"{tmp}/dask{workers}",
                    executor=ex,
                    count=args.dask_plants,
                    chunk_size=max(1, args.dask_plants // 8),
                )
                times[workers] = time.perf_counter() - t0
            finally:
                ex.close()
            print(
                f"Dask LocalCluster, {workers} worker(s): {args.dask_plants} plants in {times[workers]:.1f} s"
            )
        print(f"speed-up 1 → 2 workers: ×{times[1] / times[2]:.2f}")
        same = all(
            np.array_equal(results[1].metrics[k][m], results[2].metrics[k][m])
            and np.array_equal(results[1].metrics[k][m], res.metrics[k][m][: args.dask_plants])
            for k in defn.controllers
            for m in res.metrics[k]
        )
        print(f"same numbers on the local pool and on 1 and 2 Dask workers: {same}")


if __name__ == "__main__":
    main()
