"""Speed of the closed loop: 10 s of the 3-joint PUMA 560 under IDC at 1 kHz with RK4.

Run: ``python benchmarks/bench_simulation.py``. Compares, in the same run,

* the package's simulator against a straightforward NumPy loop with the same physics
  (the same Pinocchio ``aba`` calls, the arithmetic written as NumPy expressions);
* where the simulator's time goes (controller calls, plant integration, loop and logging);
* the cost of one call of each controller against Pinocchio's own ``crba`` + ``rnea`` calls.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from armcontrol.controllers import make_controller
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.models import puma560_3dof, puma560_friction
from armcontrol.references import Ramp
from armcontrol.simulation import Plant, simulate

DURATION = 10.0
TS = 1e-3


def scenario() -> tuple[Plant, object, Ramp, BandLimitedNoise]:
    nominal = puma560_3dof()
    plant = Plant(nominal.perturbed(mass_scale=1.2, payload_mass=1.0), puma560_friction(3))
    reference = Ramp([0.0, 0.0, 0.0], [0.6, 0.5, -0.4], duration=2.0)
    noise = BandLimitedNoise.relative_to_nominal(nominal, reference, DURATION, level=0.4)
    return plant, make_controller("idc", nominal, kp=100.0, kv=20.0), reference, noise


def straightforward_loop(  # type: ignore[no-untyped-def]
    plant: Plant, controller, reference: Ramp, noise_held: np.ndarray, hold_time: float
) -> float:
    """The same closed loop written plainly with NumPy; returns the final q[0] as a check."""
    model = plant.model.pinocchio_model
    data = model.createData()
    fr = plant.friction
    assert fr is not None

    def accel(q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> np.ndarray:
        friction = (
            fr.viscous * dq
            + np.where(dq > 0, fr.coulomb_positive, 0.0)
            + np.where(dq < 0, fr.coulomb_negative, 0.0)
        )
        return pin.aba(model, data, q, dq, u - friction)

    n_steps = int(round(DURATION / TS))
    hold = int(round(hold_time / TS))
    t_grid = np.arange(n_steps + 1) * TS
    q_ref, dq_ref, ddq_ref = reference.evaluate(t_grid)
    q, dq = q_ref[0].copy(), dq_ref[0].copy()
    controller.reset(TS)
    log = np.empty((n_steps + 1, 3))
    for k in range(n_steps):
        tau = controller.compute(t_grid[k], q, dq, q_ref[k], dq_ref[k], ddq_ref[k])
        u = tau + noise_held[k // hold]
        a1 = accel(q, dq, u)
        a2 = accel(q + 0.5 * TS * dq, dq + 0.5 * TS * a1, u)
        a3 = accel(q + 0.5 * TS * (dq + 0.5 * TS * a1), dq + 0.5 * TS * a2, u)
        a4 = accel(q + TS * (dq + 0.5 * TS * a2), dq + TS * a3, u)
        v2, v3, v4 = dq + 0.5 * TS * a1, dq + 0.5 * TS * a2, dq + TS * a3
        q = q + TS / 6.0 * (dq + 2 * v2 + 2 * v3 + v4)
        dq = dq + TS / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        log[k + 1] = q
    return float(q[0])


def best_of(fn, repeats: int = 3) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def per_call(fn, n: int = 20000) -> float:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def main() -> None:
    plant, controller, reference, noise = scenario()
    simulate(plant, controller, reference, duration=0.01, disturbance=noise)  # JIT warm-up
    result = simulate(plant, controller, reference, duration=DURATION, disturbance=noise, seed=1)
    t_sim = best_of(
        lambda: simulate(plant, controller, reference, duration=DURATION, disturbance=noise, seed=1)
    )
    held = noise.samples(DURATION, np.random.default_rng(1))
    t_plain = best_of(
        lambda: straightforward_loop(plant, controller, reference, held, noise.correlation_time),
        repeats=1,
    )

    integrator = plant.make_integrator()
    q, dq, u = np.full(3, 0.1), np.full(3, 0.2), np.ones(3)
    t_rk4 = per_call(lambda: integrator.step(q, dq, u, TS), 10000)
    t_ctrl = float(np.mean(result.controller_time))
    n = int(round(DURATION / TS))

    print("10 s of 3-joint PUMA 560, IDC, 1 kHz, RK4, uncertain plant with friction and noise")
    print(f"  armcontrol.simulate        {t_sim:6.3f} s   {DURATION / t_sim:5.1f}x real time")
    print(f"  straightforward NumPy loop {t_plain:6.3f} s   {DURATION / t_plain:5.1f}x real time")
    print("  where the simulator's time goes (per 1 ms sample):")
    print(
        f"    controller call          {t_ctrl * 1e6:6.2f} us  ({100 * t_ctrl * n / t_sim:4.1f} %)"
    )
    print(f"    RK4 step (4 x aba)       {t_rk4 * 1e6:6.2f} us  ({100 * t_rk4 * n / t_sim:4.1f} %)")
    rest = t_sim / n - t_ctrl - t_rk4
    print(f"    loop, logging, checks    {rest * 1e6:6.2f} us  ({100 * rest * n / t_sim:4.1f} %)")

    nominal = puma560_3dof()
    m, d = nominal.pinocchio_model, nominal.pinocchio_model.createData()
    x = np.array([0.1, 0.2, -0.3])
    v = np.array([0.3, -0.2, 0.1])
    t_aba = per_call(lambda: pin.aba(m, d, x, v, v))
    t_pin = per_call(lambda: (pin.crba(m, d, x), pin.rnea(m, d, x, v, v)))
    print("\none controller call vs Pinocchio's own calls (3-joint PUMA):")
    print(f"  pin.crba + pin.rnea        {t_pin * 1e6:6.2f} us")
    print(f"  pin.aba                    {t_aba * 1e6:6.2f} us")
    options = {
        "idc": {},
        "smc": {},
        "fidlc": {
            "sets_per_input": 5,
            "q_range": [[-0.2, 0.8], [-0.2, 0.7], [-0.6, 0.2]],
            "dq_range": [[-1.0, 1.0]] * 3,
        },
        "aidlc": {},
    }
    for name, params in options.items():
        c = make_controller(name, nominal, **params)
        c.reset(TS)
        extra = f"  ({c.n_rules} rules)" if hasattr(c, "n_rules") else ""
        cost = per_call(lambda c=c: c.compute(0.0, x, v, x, v, v), 5000)
        print(f"  {name:<26} {cost * 1e6:6.2f} us  = {cost / t_pin:4.1f}x crba+rnea{extra}")


if __name__ == "__main__":
    main()
