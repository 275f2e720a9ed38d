# mypy: disable-error-code="no-untyped-def"
"""The control laws of the paper, each written once as a compiled function (method.md C1–C4).

Every law has the signature described in :mod:`armcontrol.controllers.compiled`::

    law(ts, t, q, dq, qd, dqd, ddqd, p, aux, s, s_next, tau, sig, log,
        kin, inert, g, dwork, cwork)

and writes τ into ``tau``, the next state into ``s_next`` and, when ``log``, its signals into
``sig``; ``s`` is never written. The parameter classes (:class:`InverseDynamicControl`, ...)
pack ``p`` and ``aux`` and document each layout. :func:`control_law` dispatches on the law
identifier so that one compiled closed loop runs any of them; :func:`control_batch` runs one
sample of a law for a batch of states. Conventions: e = q_d − q, S = ė + Λe,
q̇_r = q̇_d + Λe, q̈_r = q̈_d + Λė (method.md, "Conventions").

Dynamics of the nominal model come from :mod:`armcontrol.models.kernels` (the same
algorithms as Pinocchio's, compiled): M̂ a = rnea(q, 0, a) without gravity, and the
Slotine–Li term M̂ q̈_r + Ĉ(q, q̇) q̇_r + Ĝ with Pinocchio's (Christoffel) Coriolis matrix.
"""

from __future__ import annotations

import numpy as np

from .._borrowed import borrow
from .._jit import njit
from ..fuzzy.kernels import grid_eval, normalized_basis, sum_eval
from ..models.kernels import WORK_COLS, rnea, slotine_li

#: Law identifiers of :func:`control_law`.
IDC, SMC, FIDLC, AIDLC = 0, 1, 2, 3

#: AIDLC's N̂_base codes (see :data:`armcontrol.controllers.aidlc.BASES`).
BASE_FUZZY, BASE_MODEL, BASE_GRAVITY, BASE_NONE = 0, 1, 2, 3


@njit()
def _sliding(lam, q, dq, qd, dqd, ddqd, S, dq_r, ddq_r):
    """S = ė + Λe, q̇_r = q̇_d + Λe, q̈_r = q̈_d + Λė (eq 18, 51)."""
    for j in range(q.shape[0]):
        e = qd[j] - q[j]
        de = dqd[j] - dq[j]
        lam_e = lam[j] * e
        S[j] = de + lam_e
        dq_r[j] = dqd[j] + lam_e
        ddq_r[j] = ddqd[j] + lam[j] * de


@njit()
def idc_law(
    ts, t, q, dq, qd, dqd, ddqd, p, aux, s, s_next, tau, sig, log, kin, inert, g, dwork, cwork
):
    """C1: τ = M̂ v + N̂, v = q̈_d + K_v ė + K_p e (+ K_i I), I_{k+1} = I_k + T_s e_k (eq 12–13).

    p = [kp (n), kv (n), ki (n), PID flag]; s = [I (n)]; sig = [e (n)]. τ_k uses I_{k+1}
    (the integral including e_k).
    """
    n = q.shape[0]
    pid = p[3 * n] != 0.0
    v = cwork[:n]
    for j in range(n):
        e = qd[j] - q[j]
        vj = ddqd[j] + p[n + j] * (dqd[j] - dq[j]) + p[j] * e
        if pid:
            integral = s[j] + ts * e
            s_next[j] = integral
            vj = vj + p[2 * n + j] * integral
        else:
            s_next[j] = s[j]
        v[j] = vj
        if log:
            sig[j] = e
    rnea(kin, inert, g, q, dq, v, True, dwork, tau)


@njit()
def smc_law(
    ts, t, q, dq, qd, dqd, ddqd, p, aux, s, s_next, tau, sig, log, kin, inert, g, dwork, cwork
):
    """C2: τ = M̂ q̈_r + Ĉ q̇_r + Ĝ + A S + K sat(S/Φ) (or K sgn(S)) (eq 21, 28).

    p = [Λ (n), A (n), K (n), Φ (n), sgn flag]; no state; sig = [S (n)].
    """
    n = q.shape[0]
    S, dq_r, ddq_r = cwork[:n], cwork[n : 2 * n], cwork[2 * n : 3 * n]
    _sliding(p[:n], q, dq, qd, dqd, ddqd, S, dq_r, ddq_r)
    slotine_li(kin, inert, g, q, dq, dq_r, ddq_r, dwork, tau)
    sgn = p[4 * n] != 0.0
    for j in range(n):
        k = p[2 * n + j]
        if sgn:
            sw = k * np.sign(S[j])
        else:
            sw = k * min(max(S[j] / p[3 * n + j], -1.0), 1.0)
        tau[j] = tau[j] + p[n + j] * S[j] + sw
        if log:
            sig[j] = S[j]


@njit()
def fidlc_law(
    ts, t, q, dq, qd, dqd, ddqd, p, aux, s, s_next, tau, sig, log, kin, inert, g, dwork, cwork
):
    """C3: τ = M̂(q) [q̈_d + K_v ė + K_p e] + N̂_F(q, q̇) (eq 30–43).

    p = [kp (n), kv (n)]; aux = the estimator's rule base of N̂_F over x = (q, q̇) in the sum
    layout of :func:`armcontrol.fuzzy.kernels.sum_eval` (one full grid, or the terms of the
    decomposed estimator); no state; sig = [N̂_F (n)].
    """
    n = q.shape[0]
    v, zero, x, nhat = cwork[:n], cwork[n : 2 * n], cwork[2 * n : 4 * n], cwork[4 * n : 5 * n]
    for j in range(n):
        v[j] = ddqd[j] + p[n + j] * (dqd[j] - dq[j]) + p[j] * (qd[j] - q[j])
        zero[j] = 0.0
        x[j] = q[j]
        x[n + j] = dq[j]
    rnea(kin, inert, g, q, zero, v, False, dwork, tau)  # M̂ v
    sum_eval(aux, x, nhat, cwork[5 * n :])
    for j in range(n):
        tau[j] = tau[j] + nhat[j]
        if log:
            sig[j] = nhat[j]


@njit()
def aidlc_law(
    ts, t, q, dq, qd, dqd, ddqd, p, aux, s, s_next, tau, sig, log, kin, inert, g, dwork, cwork
):
    """C4: τ = M̂ q̈_r + N̂_base + A S + K(S), K_j = θ_jᵀ ζ_j(S_j), θ̇_j = γ_j S_j ζ_j (eq 44–64).

    p = [M, bounded, has θ*, base code, σ, Λ (n), A (n), γ (n), centres (n·M), widths (n·M),
    θ bound (n), dead zone (n), θ* (n·M)]; s = θ (n·M, row j = joint j);
    sig = [S (n), θ_k (n·M), K (n), V (1)]. τ_k uses θ_k; then θ_{k+1} = θ_k + T_s θ̇_k with
    σ-modification, dead zone and projection as configured.
    """
    n = q.shape[0]
    m = int(p[0])
    bounded, has_star, base, sigma = p[1] != 0.0, p[2] != 0.0, int(p[3]), p[4]
    o_lam, o_a, o_gam = 5, 5 + n, 5 + 2 * n
    o_c = 5 + 3 * n
    o_w = o_c + n * m
    o_bound = o_w + n * m
    o_dead = o_bound + n
    o_star = o_dead + n
    S, dq_r, ddq_r = cwork[:n], cwork[n : 2 * n], cwork[2 * n : 3 * n]
    zero, K = cwork[3 * n : 4 * n], cwork[4 * n : 5 * n]
    zeta = cwork[5 * n : 5 * n + n * m]
    rest = cwork[5 * n + n * m :]
    _sliding(p[o_lam : o_lam + n], q, dq, qd, dqd, ddqd, S, dq_r, ddq_r)
    for j in range(n):
        zero[j] = 0.0
        zj = zeta[j * m : (j + 1) * m]
        normalized_basis(
            S[j], p[o_c + j * m : o_c + (j + 1) * m], p[o_w + j * m : o_w + (j + 1) * m], zj
        )
        acc = 0.0
        for i in range(m):
            acc += s[j * m + i] * zj[i]
        K[j] = acc
    if base == BASE_MODEL:
        slotine_li(kin, inert, g, q, dq, dq_r, ddq_r, dwork, tau)
    elif base == BASE_GRAVITY:
        rnea(kin, inert, g, q, zero, ddq_r, True, dwork, tau)
    else:
        rnea(kin, inert, g, q, zero, ddq_r, False, dwork, tau)
        if base == BASE_FUZZY:
            x, nhat = rest[: 2 * n], rest[2 * n : 3 * n]
            for j in range(n):
                x[j] = q[j]
                x[n + j] = dq[j]
            grid_eval(aux, x, nhat, rest[3 * n :])
            for j in range(n):
                tau[j] = tau[j] + nhat[j]
    for j in range(n):
        tau[j] = tau[j] + p[o_a + j] * S[j] + K[j]
    if log:
        ms = rest[:n]
        rnea(kin, inert, g, q, zero, S, False, dwork, ms)  # M̂ S
        v_s = 0.0
        for j in range(n):
            v_s += S[j] * ms[j]
        v_theta = 0.0
        for j in range(n):
            acc = 0.0
            for i in range(m):
                phi = s[j * m + i] - (p[o_star + j * m + i] if has_star else 0.0)
                acc += phi * phi
            v_theta += acc / (2.0 * p[o_gam + j])
        for j in range(n):
            sig[j] = S[j]
            sig[n + n * m + j] = K[j]
        for i in range(n * m):
            sig[n + i] = s[i]
        sig[2 * n + n * m] = 0.5 * v_s + v_theta
    for j in range(n):
        dead = p[o_dead + j]
        adapting = abs(S[j]) > dead or dead == 0.0
        gam = p[o_gam + j]
        for i in range(m):
            th = s[j * m + i]
            if adapting:
                rate = S[j] * zeta[j * m + i]
                if sigma > 0.0:
                    rate = rate - sigma * th
                th = th + ts * (gam * rate)
            if bounded:
                th = min(max(th, -p[o_bound + j]), p[o_bound + j])
            s_next[j * m + i] = th


@njit()
def control_law(
    kind, ts, t, q, dq, qd, dqd, ddqd, p, aux, s, s_next, tau, sig, log, kin, inert, g, dwork, cwork
):
    """Run law ``kind`` (:data:`IDC`, :data:`SMC`, :data:`FIDLC`, :data:`AIDLC`) for one sample.

    The arrays are borrowed for the call (see :mod:`armcontrol._borrowed`): the law and the
    dynamics it calls then count no references.
    """
    q, dq, qd, dqd, ddqd = borrow(q), borrow(dq), borrow(qd), borrow(dqd), borrow(ddqd)
    p, aux, s, s_next, tau, sig = (
        borrow(p),
        borrow(aux),
        borrow(s),
        borrow(s_next),
        borrow(tau),
        borrow(sig),
    )
    kin, inert, g, dwork, cwork = (
        borrow(kin),
        borrow(inert),
        borrow(g),
        borrow(dwork),
        borrow(cwork),
    )
    if kind == IDC:
        idc_law(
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
            log,
            kin,
            inert,
            g,
            dwork,
            cwork,
        )
    elif kind == SMC:
        smc_law(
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
            log,
            kin,
            inert,
            g,
            dwork,
            cwork,
        )
    elif kind == FIDLC:
        fidlc_law(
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
            log,
            kin,
            inert,
            g,
            dwork,
            cwork,
        )
    elif kind == AIDLC:
        aidlc_law(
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
            log,
            kin,
            inert,
            g,
            dwork,
            cwork,
        )
    else:
        raise ValueError("unknown control law")


@njit()
def control_batch(
    kind, ts, t, q, dq, qd, dqd, ddqd, p, aux, s, s_next, tau, sig, log, kin, inert, g, cwork_size
):
    """One sample of law ``kind`` for B states: rows of q, ..., s, tau, sig; p (1 or B rows)."""
    b = q.shape[0]
    n = q.shape[1]
    dwork = np.empty((n, WORK_COLS))
    cwork = np.empty(cwork_size)
    shared = p.shape[0] == 1
    for i in range(b):
        pi = p[0] if shared else p[i]
        control_law(
            kind,
            ts,
            t,
            q[i],
            dq[i],
            qd[i],
            dqd[i],
            ddqd[i],
            pi,
            aux,
            s[i],
            s_next[i],
            tau[i],
            sig[i],
            log,
            kin,
            inert,
            g,
            dwork,
            cwork,
        )


@njit()
def control_one(
    kind, ts, t, q, dq, qd, dqd, ddqd, p, aux, s, s_next, tau, sig, log, kin, inert, g, dwork, cwork
):
    """One sample of law ``kind`` for one state, after checking the inputs are finite.

    Returns −1, or the index (0–4) of the first of q, dq, q_d, dq_d, ddq_d that is not
    finite (then nothing is written). Checking here costs nothing next to the call itself.
    """
    n = q.shape[0]
    for i, x in enumerate((q, dq, qd, dqd, ddqd)):
        for j in range(n):
            if not np.isfinite(x[j]):
                return i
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
        log,
        kin,
        inert,
        g,
        dwork,
        cwork,
    )
    return -1
