# mypy: disable-error-code="no-untyped-def"
"""The compiled closed loop: B plants × one compiled control law, ZOH + RK4, in one call.

Each member b of a batch runs the same sampled loop as :func:`armcontrol.simulation.simulate`:
at t_k = k T_s the law reads the (optionally noisy) measured state and the reference and
returns τ_k, held over [t_k, t_{k+1}) while the plant

    M_b(q) q̈ + N_b(q, q̇) + F_b(q̇) = τ + τ_dist

is integrated by ``substeps`` classical RK4 steps (the disturbance is constant within a step).
A member whose plant changes during the run (:class:`~armcontrol.simulation.VaryingPlant`)
carries its parameters after the change (``inert1``, ``fric1``) and when it changes
(``change``: first changed sample, start, ramp); from that sample on, each sample's RK4 steps
use the parameters of its instant. A fixed member's first changed sample lies past the end,
so it costs one comparison per sample.
Members are independent — their own plant parameters, friction, noise, gains and state — and
run in parallel over the available cores (``numba.prange``); nothing couples them, so a
member's numbers do not depend on the batch it runs in. A member whose state becomes
non-finite, leaves the absolute bounds or leaves its joint's position range or velocity limit
(each widened by the caller's margin, see :func:`armcontrol.simulation.batch.joint_bounds`), or
whose torque is non-finite, stops at that sample: its status row records the step, the reason,
the time and the joint, its logs keep every completed interval (NaN after) and the other
members go on.

Logging is chosen by the caller: every ``log_every``-th sample (1 = full logs) or none (logs
of length 0), and metrics accumulated online in any case.
"""

from __future__ import annotations

import numba
import numpy as np

from .._borrowed import borrow
from .._jit import njit
from ..controllers.laws import control_law
from ..models.kernels import WORK_COLS
from .integrators import blend_inertials, blend_vector, rk4_plant_step

#: Failure reasons in a status row (column 1).
OK, Q_NOT_FINITE, Q_BOUND, DQ_NOT_FINITE, DQ_BOUND, TAU_NOT_FINITE, Q_LIMIT, DQ_LIMIT = range(8)
REASONS = {
    OK: "",
    Q_NOT_FINITE: "q is not finite",
    Q_BOUND: "q exceeds the position bound",
    DQ_NOT_FINITE: "dq is not finite",
    DQ_BOUND: "dq exceeds the velocity bound",
    TAU_NOT_FINITE: "the controller returned a non-finite torque",
    Q_LIMIT: "q left the joint's position range (widened by limit_margin)",
    DQ_LIMIT: "dq exceeds the joint's velocity limit (widened by limit_margin)",
}

#: Columns of the online metric accumulators, shape (B, n, N_ACC).
ACC_IAE, ACC_ISE, ACC_ITAE, ACC_E2, ACC_EXCESS, ACC_PEAK, ACC_TV, ACC_TAU2 = range(8)
N_ACC = 8


@njit()
def _state_fault(q, dq, qb, vb, lim):
    """(reason, joint) of the first fault of the state: a non-finite value or one out of the
    absolute bounds (q before q̇, joint by joint), else the first joint out of its limits
    ``lim`` (3, n): lowest q, highest q, largest |q̇| (inf: none)."""
    n = q.shape[0]
    for j in range(n):
        if not np.isfinite(q[j]):
            return Q_NOT_FINITE, j
        if abs(q[j]) > qb:
            return Q_BOUND, j
    for j in range(n):
        if not np.isfinite(dq[j]):
            return DQ_NOT_FINITE, j
        if abs(dq[j]) > vb:
            return DQ_BOUND, j
    for j in range(n):
        if q[j] < lim[0, j] or q[j] > lim[1, j]:
            return Q_LIMIT, j
    for j in range(n):
        if abs(dq[j]) > lim[2, j]:
            return DQ_LIMIT, j
    return OK, -1


@njit()
def _accumulate_error(acc, e_prev, e, t_prev, t, t0, first):
    """Trapezoidal IAE, ISE, ITAE over [t_prev, t]; Σe² (for RMS); e_prev then becomes e."""
    n = e.shape[0]
    dt = t - t_prev
    for j in range(n):
        a, b = e_prev[j], e[j]
        if not first:
            acc[j, ACC_IAE] += 0.5 * dt * (abs(a) + abs(b))
            acc[j, ACC_ISE] += 0.5 * dt * (a * a + b * b)
            acc[j, ACC_ITAE] += 0.5 * dt * ((t_prev - t0) * abs(a) + (t - t0) * abs(b))
        acc[j, ACC_E2] += b * b
        e_prev[j] = b


@njit()
def run_member(
    kind, ts, m_sub, n_steps, t_grid, qref, dqref, ddqref, q0, dq0,
    p, aux, s0, kin, nom_inert, g, plant_inert, visc, c_odd, c_even,
    inert1, fric1, change,
    dist, hold, meas, qb, vb, lim, target, direction,
    log_every, log_sig, cwork_size,
    q_log, dq_log, tau_log, dist_log, sig_log, acc_out, s_out, q_out, dq_out, status_out,
):  # fmt: skip
    """Run one member for ``n_steps`` samples (see the module docstring); returns nothing.

    ``status`` (5,) receives [completed intervals, reason, time, joint, error samples in the
    metrics]. ``direction`` is sign(target − q0) per joint (0 for a joint that does not
    move). ``inert1`` (n, 11), ``fric1`` (3, n: viscous, odd, even) and ``change``
    [first changed sample, start, ramp] describe the plant's change (module docstring).
    """
    n = q0.shape[0]
    # accumulators and status are written at every step: private (no false sharing of a
    # cache line with the neighbouring member's row), copied out at the end
    acc = np.zeros_like(acc_out)
    status = np.zeros(status_out.shape[0])
    q = q0.copy()
    dq = dq0.copy()
    s = s0.copy()
    n_sig = sig_log.shape[1]
    # scratch: tau, u, qm, dqm, e, e_prev, tau_prev; s_next; sig; RK4 stages; dynamics; law
    vec = np.zeros((7, n))
    s_next = np.empty_like(s)
    sig = np.zeros(n_sig if log_sig else 0)
    w = np.empty((11, n))
    dwork = np.empty((n, WORK_COLS))
    cwork = np.empty(cwork_size)
    blend = np.empty_like(plant_inert)  # the plant part way through a change
    blend_fric = np.empty((3, n))
    _member_loop(
        kind, ts, m_sub, n_steps, t_grid, qref, dqref, ddqref,
        p, aux, kin, nom_inert, g, plant_inert, visc, c_odd, c_even,
        inert1, fric1, change, blend, blend_fric,
        dist, hold, meas, qb, vb, lim, target, direction, log_every, log_sig,
        q_log, dq_log, tau_log, dist_log, sig_log,
        acc, status, q, dq, s, s_next, vec, sig, w, dwork, cwork,
    )  # fmt: skip
    s_out[:] = s
    q_out[:] = q
    dq_out[:] = dq
    acc_out[:] = acc
    status_out[:] = status


@njit()
def _member_loop(
    kind, ts, m_sub, n_steps, t_grid, qref, dqref, ddqref,
    p, aux, kin, nom_inert, g, plant_inert, visc, c_odd, c_even,
    inert1, fric1, change, blend, blend_fric,
    dist, hold, meas, qb, vb, lim, target, direction, log_every, log_sig,
    q_log, dq_log, tau_log, dist_log, sig_log,
    acc, status, q, dq, s, s_next, vec, sig, w, dwork, cwork,
):  # fmt: skip
    """The sampled loop of :func:`run_member` on borrowed arrays (all owned by the caller)."""
    t_grid, qref, dqref, ddqref = borrow(t_grid), borrow(qref), borrow(dqref), borrow(ddqref)
    p, aux, kin, nom_inert, g = borrow(p), borrow(aux), borrow(kin), borrow(nom_inert), borrow(g)
    plant_inert, visc = borrow(plant_inert), borrow(visc)
    c_odd, c_even, dist, meas = borrow(c_odd), borrow(c_even), borrow(dist), borrow(meas)
    target, direction, lim = borrow(target), borrow(direction), borrow(lim)
    inert1, fric1 = borrow(inert1), borrow(fric1)
    blend, blend_fric = borrow(blend), borrow(blend_fric)
    q_log, dq_log, tau_log = borrow(q_log), borrow(dq_log), borrow(tau_log)
    dist_log, sig_log = borrow(dist_log), borrow(sig_log)
    acc, status, q, dq = borrow(acc), borrow(status), borrow(q), borrow(dq)
    s, s_next, vec, sig = borrow(s), borrow(s_next), borrow(vec), borrow(sig)
    w, dwork, cwork = borrow(w), borrow(dwork), borrow(cwork)
    tau, u, qm, dqm, e, e_prev, tau_prev = vec[0], vec[1], vec[2], vec[3], vec[4], vec[5], vec[6]
    state = s  # the last state is copied back into the caller's s
    n = q.shape[0]
    h = ts / m_sub
    has_meas = meas.shape[0] > 0
    logging = q_log.shape[0] > 0
    if logging:
        q_log[0] = q
        dq_log[0] = dq
    for j in range(n):
        e[j] = qref[0, j] - q[j]
        acc[j, ACC_EXCESS] = direction[j] * (q[j] - target[j])
    _accumulate_error(acc, e_prev, e, 0.0, 0.0, 0.0, True)
    sub = 0
    status[0] = n_steps
    status[1] = OK
    status[2] = np.nan
    status[3] = -1
    status[4] = 1
    # the plant's parameters of the current sample (its own until the change begins)
    k_change, start, ramp = change[0], change[1], change[2]
    cur_inert, cur_visc, cur_odd, cur_even = plant_inert, visc, c_odd, c_even
    changed = False  # the parameters are the "after" ones for good
    for k in range(n_steps):
        t = t_grid[k]
        if k >= k_change and not changed:
            # VaryingPlant.weight(t), the same expression
            weight = 1.0 if ramp == 0.0 else min(1.0, max(0.0, (t - start) / ramp))
            if weight >= 1.0:
                cur_inert, cur_visc, cur_odd, cur_even = inert1, fric1[0], fric1[1], fric1[2]
                changed = True
            elif weight > 0.0:
                blend_inertials(weight, plant_inert, inert1, blend)
                blend_vector(weight, visc, fric1[0], blend_fric[0])
                blend_vector(weight, c_odd, fric1[1], blend_fric[1])
                blend_vector(weight, c_even, fric1[2], blend_fric[2])
                cur_inert = blend
                cur_visc, cur_odd, cur_even = blend_fric[0], blend_fric[1], blend_fric[2]
        if has_meas:
            for j in range(n):
                qm[j] = q[j] + meas[k, 0, j]
                dqm[j] = dq[j] + meas[k, 1, j]
        else:
            qm[:] = q
            dqm[:] = dq
        control_law(
            kind,
            ts,
            t,
            qm,
            dqm,
            qref[k],
            dqref[k],
            ddqref[k],
            p,
            aux,
            s,
            s_next,
            tau,
            sig,
            log_sig,
            kin,
            nom_inert,
            g,
            dwork,
            cwork,
        )
        bad = -1
        for j in range(n):
            if not np.isfinite(tau[j]):
                bad = j
                break
        if bad >= 0:
            status[0], status[1], status[2], status[3] = k, TAU_NOT_FINITE, t, bad
            break
        row = k // log_every
        if logging and k % log_every == 0:
            tau_log[row] = tau
            dist_log[row] = dist[sub // hold]
            if log_sig:
                sig_log[row] = sig
        for j in range(n):
            a = abs(tau[j])
            if a > acc[j, ACC_PEAK]:
                acc[j, ACC_PEAK] = a
            if k > 0:
                acc[j, ACC_TV] += abs(tau[j] - tau_prev[j])
            tau_prev[j] = tau[j]
        for _ in range(m_sub):
            d = dist[sub // hold]
            for j in range(n):
                u[j] = tau[j] + d[j]
            rk4_plant_step(kin, cur_inert, g, cur_visc, cur_odd, cur_even, q, dq, u, h, w, dwork)
            sub += 1
        s, s_next = s_next, s
        t1 = t_grid[k + 1]
        for j in range(n):
            acc[j, ACC_TAU2] += tau[j] * tau[j] * (t1 - t)
        if logging and (k + 1) % log_every == 0:
            q_log[(k + 1) // log_every] = q
            dq_log[(k + 1) // log_every] = dq
        reason, joint = _state_fault(q, dq, qb, vb, lim)
        if reason != OK:
            # the interval and the state that left the bounds are logged, as in simulate()
            status[0], status[1], status[2], status[3] = k + 1, reason, t1, joint
            break
        for j in range(n):
            e[j] = qref[k + 1, j] - q[j]
            x = direction[j] * (q[j] - target[j])
            if x > acc[j, ACC_EXCESS]:
                acc[j, ACC_EXCESS] = x
        _accumulate_error(acc, e_prev, e, t, t1, t_grid[0], False)
        status[4] = k + 2
    state[:] = s


@njit(parallel=True)
def run_batch(
    kind, ts, m_sub, n_steps, t_grid, qref, dqref, ddqref, q0, dq0,
    p, aux, s0, kin, nom_inert, g, plant_inert, visc, c_odd, c_even,
    inert1, fric1, change,
    dist, hold, meas, qb, vb, lim, target, direction,
    log_every, log_sig, cwork_size,
    q_log, dq_log, tau_log, dist_log, sig_log, acc, s_out, q_out, dq_out, status,
):  # fmt: skip
    """:func:`run_member` for every member b in parallel; per-member arrays have a leading B.

    ``p`` has one row (shared gains) or B rows; ``meas`` is (B, N, 2, n) or (B, 0, 2, n);
    ``lim`` (B, 3, n) holds each member's lowest q, highest q and largest |q̇| (inf: none).
    """
    b_total = q0.shape[0]
    shared = p.shape[0] == 1
    for b in numba.prange(b_total):
        row = b - b if shared else b  # b - b keeps the index type of b
        run_member(
            kind, ts, m_sub, n_steps, t_grid, qref, dqref, ddqref, q0[b], dq0[b],
            p[row], aux, s0[b], kin, nom_inert, g, plant_inert[b],
            visc[b], c_odd[b], c_even[b], inert1[b], fric1[b], change[b],
            dist[b], hold, meas[b], qb, vb, lim[b], target, direction,
            log_every, log_sig, cwork_size,
            q_log[b], dq_log[b], tau_log[b], dist_log[b], sig_log[b], acc[b],
            s_out[b], q_out[b], dq_out[b], status[b],
        )  # fmt: skip


@njit()
def time_law(kind, ts, t, q, dq, qd, dqd, ddqd, p, aux, s, kin, inert, g, cwork_size, calls):
    """Call the law ``calls`` times on the same inputs (for timing it from outside)."""
    n = q.shape[0]
    tau = np.empty(n)
    s_next = np.empty_like(s)
    sig = np.empty(0)
    dwork = np.empty((n, WORK_COLS))
    cwork = np.empty(cwork_size)
    total = 0.0
    for _ in range(calls):
        control_law(
            kind,
            ts,
            t,
            q,
            dq,
            qd,
            dqd,
            ddqd,
            p,
            aux,
            s,
            s_next,
            tau,
            sig,
            False,
            kin,
            inert,
            g,
            dwork,
            cwork,
        )
        total += tau[0]
    return total
