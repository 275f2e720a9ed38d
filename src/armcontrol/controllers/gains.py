"""Gains that fit the arm: every controller's gains from one closed-loop bandwidth.

The laws' torque-level gains (SMC's and AIDLC's ``a``, SMC's ``k``, AIDLC's
``adaptation_rate``) act through each joint's inertia, so one number cannot suit a PUMA
shoulder (M̂_jj ≈ 2.5 kg·m²) and a UR5 wrist (≈ 0.01 kg·m²). Here each is set from a chosen
bandwidth ω (rad/s) and each joint's effective inertia M̂_jj = 1/(M̂⁻¹)_jj (what joint j's
torque moves with the other joints free, :func:`joint_inertia`), so that the law linearised
about the reference, one joint at a time, has its poles at −ω:

========================  ========================================  ========================
controller                gains                                     linearised error
========================  ========================================  ========================
IDC, FIDLC                kp = ω², kv = 2ω                          (s + ω)²
IDC with ``integral``     kp = 3ω², kv = 3ω, ki = ω³                (s + ω)³
SMC                       λ = ω, a = ω M̂_jj, k = ω Φ_j M̂_jj         (s + ω)(s + 2ω) inside Φ
AIDLC                     λ = ω, a = 2ω M̂_jj, γ = ω² M̂_jj / c_j     (s + ω)³
========================  ========================================  ========================

SMC inside its boundary layer Φ is the PD τ/M̂_jj ≈ q̈_r + ((a + k/Φ)/M̂_jj) S: the surface
S = ė + λe at −λ and S itself at −(a + k/Φ)/M̂_jj = −2ω. AIDLC linearised at S = 0 is the PID
K_j ≈ γ_j c_j ∫S_j dt with c_j = Σ_i ζ_ji(0)² (:func:`basis_energy`): its S-loop
s² + (a/M̂_jj) s + γ_j c_j/M̂_jj with the surface's (s + λ) gives (s + ω)³ — the equivalent
PID of :func:`armcontrol.experiments.tuning.equivalent_pid` is Kp = 3ω², Kv = 3ω, Ki = ω³,
the IDC-PID with a triple pole.

M̂_jj is averaged along the reference when one is given, else taken at the model's neutral
configuration; the latter is what the constructors use for a
torque-level gain left at its default (``None``), with ω = :data:`DEFAULT_BANDWIDTH`.
The rule places poles of a linearisation; it is a starting point that settles the usual
moves, not an optimum: :func:`armcontrol.experiments.tuning.tune` searches every gain under
an effort budget.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_float_array, as_positive, check_type
from ..errors import InvalidParameterError
from ..fuzzy import evenly_spaced_gaussians, normalized_gaussian_basis
from ..models import Manipulator

__all__ = [
    "DEFAULT_BANDWIDTH",
    "basis_energy",
    "joint_inertia",
    "neutral_configuration",
    "suggest_gains",
]

#: ω (rad/s) of the constructors' defaults: IDC's kp = 100, kv = 20 is (s + 10)².
DEFAULT_BANDWIDTH = 10.0


def neutral_configuration(model: Manipulator) -> Array:
    """The model's neutral configuration (all joints at 0), each joint moved to the middle of
    its position limits when 0 lies outside them.

    Returns
    -------
    (n,) array, rad
    """
    check_type("model", model, Manipulator, "a Manipulator")
    q = np.zeros(model.n_joints)
    low, high = model.joint_limits[:, 0], model.joint_limits[:, 1]
    outside = (low > 0.0) | (high < 0.0)
    q[outside] = 0.5 * (low[outside] + high[outside])
    return q


def _horizon(reference: Any, duration: float | None) -> float:
    if duration is not None:
        return as_positive("duration", duration)
    end = getattr(reference, "end_time", None)
    if end is not None and end > 0:
        return float(end)
    frequency = np.asarray(getattr(reference, "frequency", 0.0), dtype=float)
    if frequency.size and np.all(frequency > 0):
        return 1.0 / float(np.min(frequency))  # one period of the slowest joint
    raise InvalidParameterError(
        f"duration is needed for a {type(reference).__name__}, which has no end time: "
        "give the horizon to average the joint inertia over (s)"
    )


def joint_inertia(
    model: Manipulator,
    reference: Any = None,
    *,
    duration: float | None = None,
    step: float = 0.01,
    effective: bool = True,
) -> Array:
    """Each joint's inertia as its own torque sees it: 1/(M̂⁻¹)_jj, or the diagonal M̂_jj.

    1/(M̂⁻¹)_jj (``effective=True``) is the inertia of joint j with the other joints free, the
    gain of q̈_j ≈ (M̂⁻¹)_jj τ_j that a per-joint (SISO) design sees; M̂_jj is that of joint j
    with the others held. They differ where the joints are coupled: on the 3-joint PUMA by
    under 30 %, on a 7-joint Panda's wrist by a factor of about a hundred. Torque gains scaled
    by 1/(M̂⁻¹)_jj keep M̂⁻¹A's eigenvalues within n times the per-joint rate; scaled by M̂_jj
    they grow with the coupling (and the sampled loop's bound T_s λ_max(M̂⁻¹A) < 2 fails).

    Parameters
    ----------
    model : Manipulator
        The controller's model.
    reference : Reference, optional
        Any object with ``evaluate(t) -> (q_d, q̇_d, q̈_d)``: the inertia at q_d(t) is averaged
        over t = 0, step, ..., duration. None: at :func:`neutral_configuration`.
    duration : float, optional [s]
        Horizon of the average (default: the reference's ``end_time``, one period of a
        periodic one).
    step : float, > 0 [s]
        Spacing of the averaged instants.
    effective : bool
        1/(M̂⁻¹)_jj (default) or M̂_jj.

    Returns
    -------
    (n,) array, kg·m²
    """
    check_type("model", model, Manipulator, "a Manipulator")

    def inertia(q: Array) -> Array:
        m = model.mass_matrix(q)
        return 1.0 / np.diag(np.linalg.inv(m)) if effective else np.diag(m).copy()

    if reference is None:
        return inertia(neutral_configuration(model))
    if not callable(getattr(reference, "evaluate", None)):
        raise InvalidParameterError(
            "reference must have evaluate(t) -> (q_d, dq_d, ddq_d), e.g. a "
            f"armcontrol.references.Ramp, got {type(reference).__name__}"
        )
    horizon = _horizon(reference, duration)
    dt = as_positive("step", step)
    t = np.arange(0.0, horizon + 0.5 * dt, dt)
    q_d, _, _ = reference.evaluate(t)
    q_d = np.asarray(q_d, dtype=float)
    if q_d.ndim != 2 or q_d.shape[1] != model.n_joints:
        raise InvalidParameterError(
            f"reference has {q_d.shape[-1]} joints, the model {model.n_joints}"
        )
    return np.mean([inertia(q) for q in q_d], axis=0)


def basis_energy(
    n_sets: int, overlap: float, s_range: float | Sequence[float] | Array
) -> tuple[Array, Array]:
    """c_j = Σ_i ζ_ji(0)² and d_j = Σ_i ζ_ji'(0)² of AIDLC's normalised basis on S_j.

    Parameters
    ----------
    n_sets : int, >= 2
        Gaussian sets per joint.
    overlap : float in (0, 1)
        Membership at which neighbouring sets cross.
    s_range : float or (n,) array, > 0 [rad/s]
        Half-width of the interval of S_j the sets cover.

    Returns
    -------
    c, d : (n,) arrays (n = number of entries of ``s_range``); ``c`` does not depend on the
        range's width, ``d`` scales as 1/s_range² (1/(rad/s)²).
    """
    ranges = np.atleast_1d(as_float_array("s_range", s_range))
    if ranges.ndim != 1 or not np.all(np.isfinite(ranges) & (ranges > 0)):
        raise InvalidParameterError(
            f"s_range must be a number or a 1-D array of finite numbers > 0, got {s_range!r}"
        )
    c = np.empty(ranges.shape[0])
    d = np.empty(ranges.shape[0])
    for j, r in enumerate(ranges):
        centers, widths = (
            np.asarray(x, dtype=float) for x in evenly_spaced_gaussians(-r, r, n_sets, overlap)
        )
        mu = np.exp(-(((0.0 - centers) / widths) ** 2))
        dmu = -2.0 * (0.0 - centers) / widths**2 * mu
        total, dtotal = mu.sum(), dmu.sum()
        zeta = normalized_gaussian_basis(np.zeros(1), centers[None, :], widths[None, :])[0]
        dzeta = (dmu * total - mu * dtotal) / total**2
        c[j] = float(np.sum(zeta**2))
        d[j] = float(np.sum(dzeta**2))
    return c, d


def _vector(name: str, value: ArrayLike, n: int) -> Array:
    given = as_float_array(name, value)
    if given.shape not in ((), (n,)):
        raise InvalidParameterError(
            f"{name} must be a scalar or have shape ({n},), got shape {given.shape}"
        )
    arr = np.broadcast_to(given, (n,)).copy()
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise InvalidParameterError(f"{name} must be > 0 per joint, got {arr.tolist()}")
    return arr


def suggest_gains(
    controller: str,
    model: Manipulator,
    reference: Any = None,
    *,
    bandwidth: float = DEFAULT_BANDWIDTH,
    duration: float | None = None,
    integral: bool = False,
    inertia: ArrayLike | None = None,
    boundary_layer: float | ArrayLike = 0.2,
    n_sets: int = 7,
    overlap: float = 0.5,
    s_range: float | ArrayLike = 1.0,
) -> dict[str, Array]:
    """The gains of ``controller`` that place its linearised poles at −``bandwidth``.

    See the module docstring for the rule of each controller.

    Parameters
    ----------
    controller : "idc", "smc", "fidlc" or "aidlc"
        A name of :data:`armcontrol.controllers.CONTROLLERS`.
    model : Manipulator
        The controller's nominal model.
    reference : Reference, optional
        The move the gains are for (any object with ``evaluate(t)``): M̂_jj is averaged along
        it; None: M̂_jj at the neutral configuration.
    bandwidth : float, > 0 [rad/s]
        ω. Keep ω·T_s small (≤ 0.1 at the sample time T_s) for the sampled loop.
    duration : float, optional [s]
        Horizon of the average along ``reference`` (default: its end time).
    integral : bool
        For ``"idc"``: the PID (ki > 0) with a triple pole instead of the PD.
    inertia : (n,) array, optional [kg·m²]
        M̂_jj to use instead of computing it.
    boundary_layer : float or (n,) array, > 0 [rad/s]
        SMC's Φ (the suggested ``k`` is proportional to it).
    n_sets, overlap, s_range : int, float, float or (n,) array [—, —, rad/s]
        AIDLC's basis on S (the suggested γ divides by its c_j).

    Returns
    -------
    dict of str to (n,) array
        Constructor parameters: ``kp``, ``kv`` (and ``ki``) for IDC and FIDLC; ``lam``,
        ``a``, ``k`` for SMC; ``lam``, ``a``, ``adaptation_rate`` for AIDLC.
    """
    check_type("model", model, Manipulator, "a Manipulator")
    w = as_positive("bandwidth", bandwidth)
    n = model.n_joints
    if controller not in ("idc", "smc", "fidlc", "aidlc"):
        from .._names import did_you_mean

        raise InvalidParameterError(
            f"controller must be one of 'idc', 'smc', 'fidlc', 'aidlc', got {controller!r}"
            + did_you_mean(str(controller), ("idc", "smc", "fidlc", "aidlc"))
        )
    if integral and controller != "idc":
        raise InvalidParameterError(f"integral applies to 'idc' only, not {controller!r}")
    ones = np.ones(n)
    if controller in ("idc", "fidlc"):
        if integral:
            return {"kp": 3 * w**2 * ones, "kv": 3 * w * ones, "ki": w**3 * ones}
        return {"kp": w**2 * ones, "kv": 2 * w * ones}
    m = (
        joint_inertia(model, reference, duration=duration)
        if inertia is None
        else _vector("inertia", inertia, n)
    )
    if controller == "smc":
        phi = _vector("boundary_layer", boundary_layer, n)
        return {"lam": w * ones, "a": w * m, "k": w * phi * m}
    c, _ = basis_energy(n_sets, overlap, _vector("s_range", s_range, n))
    return {"lam": w * ones, "a": 2 * w * m, "adaptation_rate": w**2 * m / c}
