"""The tuning procedure: one space-filling search under one effort budget, for any controller.

:func:`tune` takes a controller type, its nominal model, a search space over *all* of its
gains, an effort budget, a plant, a reference and a disturbance, and returns every evaluation
and the winner (a :class:`TuningResult`). The procedure is the same for every controller:

1. **One design.** :func:`space_design` draws ``evaluations`` points of a scrambled Latin
   hypercube (:class:`scipy.stats.qmc.LatinHypercube`, or a scrambled Sobol sequence) in the
   unit cube of the space, seeded by one seed shared by every controller, so two spaces with
   the same number of dimensions get the same unit points. Each dimension is a linear or
   logarithmic range or a list of choices (:func:`point_params`). A space-filling design is
   used rather than a sequential optimiser because an optimiser's refinement follows the
   objective's conditioning: a smooth, well-scaled controller would get more useful
   evaluations out of the same count than a chattering or nearly unstable one, and the
   comparison would then measure the optimiser as much as the controllers.
2. **An optional second stage with the same count for all.** ``refine_evaluations`` more
   points of the same design in a box of ``refine_width`` (in unit coordinates) around the
   first stage's winner (:func:`refine_box`; a list of choices keeps the winner's choice).
3. **One batch per law.** The points of a controller run as one
   :func:`~armcontrol.simulation.simulate_batch` call (``log="metrics"``) of B gain sets on
   the same plant and noise; points whose laws differ in their tables (a fuzzy rule base) or
   layout run as one batch per group (:func:`evaluate_points`). A point the controller rejects
   (e.g. a gain the sample time cannot sustain) or a run that diverges is a failed evaluation
   and uses up its share of the count.
4. **One budget.** A completed point is feasible if its peak |τ| and its torque total
   variation Σ|Δτ| are within the absolute limits of the :class:`Budget`; the feasible point
   with the lowest objective wins (:func:`select_best`). :meth:`TuningResult.binding` says
   which limits the points better than the winner violate (the limits that bind), and
   :meth:`TuningResult.pareto` gives the trade-off of the objective against peak torque.

What the adaptive law amounts to is shown, not assumed: :func:`equivalent_pid` gives the PID
gains of the AIDLC law linearised at S = 0. :func:`match_sliding_gains` gives the λ and A of a
sliding law whose linear part near S = 0 equals a PD: near S = 0 its τ ≈ M̂(q̈_d + λė) + A(ė + λe)
divided by a representative inertia M̂_jj is v = q̈_d + (λ + a/M̂_jj) ė + (λ a/M̂_jj) e.

Derivation of the equivalent PID: with ζ_j(S_j) ≈ ζ_j(0) for |S_j| small against the set
spacing, K_j = θ_jᵀζ_j and θ̇_j = γ_j S_j ζ_j give K̇_j = γ_j c_j S_j + θ_jᵀζ_j'(0) Ṡ_j with
c_j = Σ_i ζ_ji(0)². The second term vanishes while θ_j is symmetric about the centre set
(θ_j(0) = 0 and a symmetric ζ_j(0) keep it so to first order), so
K_j ≈ γ_j c_j ∫S_j dt = γ_j c_j (e_j + λ_j ∫e_j dt) + const. With A S and M̂ q̈_r, dividing
joint j by M̂_jj:

    Kp_eq = (a_j λ_j + γ_j c_j)/M̂_jj,   Kv_eq = λ_j + a_j/M̂_jj,   Ki_eq = γ_j c_j λ_j/M̂_jj.

σ-modification makes the integrator leaky (pole at −γ_j σ); a dead zone removes it for
|S_j| ≤ δ_j; projection caps it. Off-diagonal terms of M̂ are neglected by the division.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_vector
from ..controllers.gains import basis_energy, joint_inertia
from ..errors import InvalidParameterError, InvalidTypeError, SimulationError
from ..models import Manipulator
from .definition import FuzzyRangeSpec, ReferenceSpec, SearchDimension

__all__ = [
    "OBJECTIVES",
    "SAMPLERS",
    "Budget",
    "EquivalentPID",
    "Evaluation",
    "PointRun",
    "TuningResult",
    "auto_ranges",
    "basis_energy",
    "equivalent_pid",
    "evaluate_points",
    "inertia_coupling",
    "match_sliding_gains",
    "point_params",
    "reference_budget",
    "refine_box",
    "representative_inertia",
    "select_best",
    "space_design",
    "stage_designs",
    "tune",
]

#: Space-filling designs :func:`space_design` draws.
SAMPLERS = ("latin-hypercube", "sobol")

#: Objectives a tuning may minimise (totals accumulated by the batch engine).
OBJECTIVES = ("iae", "ise", "itae", "rms_error")


def _built(reference: Any) -> Any:
    """A reference object from a :class:`ReferenceSpec` or a reference object as given."""
    return reference.build() if isinstance(reference, ReferenceSpec) else reference


def _mass_matrices_along(
    model: Manipulator, reference: Any, duration: float, step: float
) -> list[Array]:
    """M̂(q_d(t)) at t = 0, step, ..., duration."""
    t = np.arange(0.0, duration + 0.5 * step, step)
    q_d, _, _ = _built(reference).evaluate(t)
    return [model.mass_matrix(q) for q in q_d]


def representative_inertia(
    model: Manipulator, reference: Any, duration: float, step: float = 0.01
) -> Array:
    """M̂_jj averaged along the trajectory: mean over t in [0, duration] of diag M̂(q_d(t))
    (:func:`armcontrol.controllers.gains.joint_inertia`).

    Parameters
    ----------
    model : Manipulator
        The controller's model.
    reference : ReferenceSpec or Reference
        The trajectory (a file's spec or any object with ``evaluate(t)``).
    duration : float [s]
        Horizon of the average.
    step : float [s]
        Spacing of the averaged instants.

    Returns
    -------
    (n,) array, kg·m²
    """
    return joint_inertia(model, _built(reference), duration=duration, step=step, effective=False)


def auto_ranges(
    fuzzy_ranges: FuzzyRangeSpec, reference: Any, duration: float
) -> tuple[list[list[float]], list[list[float]]]:
    """The "auto" fuzzy rule ranges of q and q̇ for a trajectory (``[fuzzy_ranges]``).

    The range of q_d over [0, duration] widened by ``q_margin`` of its span on each side (at
    least ``q_margin_min_deg``), and of q̇_d widened by ``dq_margin`` of its span (at least
    ``dq_margin_min`` rad/s).

    Parameters
    ----------
    fuzzy_ranges : FuzzyRangeSpec
        The margins.
    reference : ReferenceSpec or Reference
        The trajectory.
    duration : float [s]
        Its horizon.

    Returns
    -------
    q_range, dq_range : lists of n [low, high] pairs (rad, rad/s)
    """
    fr = fuzzy_ranges
    ref = _built(reference)
    t = np.arange(0.0, duration + 0.005, 0.01)
    q, dq, _ = ref.evaluate(t)
    # a move's mean speed (the samples may miss the short ramp of a quick run)
    move_time = getattr(reference, "move_time", getattr(ref, "duration", None))
    if move_time:
        speed = (np.asarray(ref.goal) - np.asarray(ref.start)) / float(move_time)
        dq = np.vstack([dq, speed[None, :], np.zeros((1, q.shape[1]))])

    def widen(lo: Array, hi: Array, frac: float, minimum: float) -> list[list[float]]:
        m = np.maximum(frac * (hi - lo), minimum)
        return [[float(a), float(b)] for a, b in zip(lo - m, hi + m, strict=True)]

    return (
        widen(q.min(axis=0), q.max(axis=0), fr.q_margin, np.deg2rad(fr.q_margin_min_deg)),
        widen(dq.min(axis=0), dq.max(axis=0), fr.dq_margin, fr.dq_margin_min),
    )


def inertia_coupling(
    model: Manipulator, reference: Any, duration: float, step: float = 0.01
) -> Array:
    """(M̂⁻¹)_jj · M̂_jj averaged along the trajectory: 1 for a joint that is not coupled to the
    others; the larger, the coarser the per-joint (diagonal) gain equivalences.

    Parameters
    ----------
    model : Manipulator
        The controller's model.
    reference : ReferenceSpec or Reference
        The trajectory (a file's spec or any object with ``evaluate(t)``).
    duration : float [s]
        Horizon of the average.
    step : float [s]
        Spacing of the averaged instants.

    Returns
    -------
    (n,) array
    """
    masses = _mass_matrices_along(model, reference, duration, step)
    return np.mean([np.diag(np.linalg.inv(m)) * np.diag(m) for m in masses], axis=0)


def match_sliding_gains(
    kp: Sequence[float] | Array, kv: Sequence[float] | Array, inertia: Array
) -> tuple[Array, Array]:
    """λ and A of SMC/AIDLC whose linear part near S = 0 equals the PD (kp, kv).

    Solves kv = λ + a/M̂_jj and kp = λ a/M̂_jj per joint: λ and a/M̂_jj are the roots of
    x² − kv x + kp = 0; λ is the slower one, so the S-loop (rate a/M̂_jj) is at least as fast as
    the sliding surface. Needs kv² >= 4 kp (a PD with real poles).

    Parameters
    ----------
    kp : float or (n,) array [1/s²]
        Stiffness of the PD, in acceleration units.
    kv : float or (n,) array [1/s]
        Damping of the PD, in acceleration units.
    inertia : (n,) array [kg·m²]
        The representative M̂_jj (:func:`representative_inertia`) that turns a/M̂_jj into a.

    Returns
    -------
    lam : (n,) array, 1/s
    a : (n,) array, N·m·s/rad
    """
    n = inertia.shape[0]
    kp_a = np.broadcast_to(np.asarray(kp, dtype=float), (n,))
    kv_a = np.broadcast_to(np.asarray(kv, dtype=float), (n,))
    disc = kv_a**2 / 4 - kp_a
    if np.any(disc < -1e-12):
        raise ValueError(
            f"gains: kv² must be >= 4 kp for a real match of λ and a (kp={kp_a}, kv={kv_a})"
        )
    root = np.sqrt(np.maximum(disc, 0.0))
    lam = kv_a / 2 - root
    rate = kv_a / 2 + root
    return lam, rate * inertia


@dataclass(frozen=True)
class EquivalentPID:
    """The AIDLC law linearised at S = 0, per joint (see the module doc).

    ``kp``, ``kv``, ``ki`` are in acceleration units (1/s², 1/s, 1/s³); ``c`` and ``d`` are the
    basis's Σζ(0)² and Σζ'(0)²; the law also has a proportional gain on S that grows as
    ``gamma * d * ∫S² dt`` (N·m·s/rad), see :func:`equivalent_pid`.

    Attributes
    ----------
    lam : (n,) array [1/s]
        Λ of the sliding surface.
    a : (n,) array [N·m·s/rad]
        A, the linear feedback on S.
    gamma : (n,) array [N·m/rad]
        γ, the adaptation rate.
    inertia : (n,) array [kg·m²]
        The M̂_jj the gains are divided by.
    c, d : (n,) arrays
        Σ_i ζ_ji(0)² and Σ_i ζ_ji'(0)² [1/(rad/s)²] of the basis on S_j.
    kp, kv, ki : (n,) arrays [1/s², 1/s, 1/s³]
        Kp_eq, Kv_eq, Ki_eq.
    """

    lam: Array
    a: Array
    gamma: Array
    inertia: Array
    c: Array
    d: Array
    kp: Array
    kv: Array
    ki: Array

    def as_dict(self) -> dict[str, list[float]]:
        """Every field as a list of floats (for JSON)."""
        return {f.name: [float(x) for x in getattr(self, f.name)] for f in fields(self)}

    def growing_gain(self, integral_s2: Array) -> Array:
        """The second-order gain on S, γ_j d_j ∫S_j² dt (N·m·s/rad), for a run's ∫S² dt.

        Parameters
        ----------
        integral_s2 : (n,) array [(rad/s)²·s]
            ∫S_j² dt of the run, per joint (a run's ``info["integral_S2"]``).
        """
        return self.gamma * self.d * np.asarray(integral_s2, dtype=float)


def equivalent_pid(
    lam: Array, a: Array, gamma: Array, inertia: Array, c: Array, d: Array | None = None
) -> EquivalentPID:
    """Kp_eq = (aλ + γc)/M̂_jj, Kv_eq = λ + a/M̂_jj, Ki_eq = γcλ/M̂_jj.

    To second order the law adds γ_j d_j (∫S_j² dt) S_j: θ_i = γ∫Sζ_i(S) has the part
    γζ_i'(0)∫S² dt, and Σ_i θ_i ζ_i'(0) S then gives a gain on S that only grows (under
    persistent noise, without bound: the parameter drift of the plain law).

    Parameters
    ----------
    lam : (n,) array [1/s]
        Λ of the sliding surface.
    a : (n,) array [N·m·s/rad]
        A, the linear feedback on S.
    gamma : (n,) array [N·m/rad]
        γ_j, the adaptation rate (AIDLC's ``adaptation_rate``).
    inertia : (n,) array [kg·m²]
        The representative M̂_jj (:func:`representative_inertia`).
    c : (n,) array
        c_j = Σ_i ζ_ji(0)² of the basis (:func:`basis_energy`).
    d : (n,) array, optional [1/(rad/s)²]
        d_j = Σ_i ζ_ji'(0)² of the basis, for the growing gain (default 0).

    Returns
    -------
    EquivalentPID
    """
    lam, a, gamma, inertia, c = (np.asarray(x, dtype=float) for x in (lam, a, gamma, inertia, c))
    dd = np.zeros_like(c) if d is None else np.asarray(d, dtype=float)
    return EquivalentPID(
        lam=lam,
        a=a,
        gamma=gamma,
        inertia=inertia,
        c=c,
        d=dd,
        kp=(a * lam + gamma * c) / inertia,
        kv=lam + a / inertia,
        ki=gamma * c * lam / inertia,
    )


# ------------------------------------------------------------------------------------------
# the design
# ------------------------------------------------------------------------------------------


def _round(x: float, digits: int = 4) -> float:
    """x to ``digits`` significant digits (readable tables, same value on every machine)."""
    if x == 0 or not math.isfinite(x):
        return x
    return float(f"{x:.{digits}g}")


def space_design(
    n_dims: int, evaluations: int, seed: int, sampler: str = "latin-hypercube"
) -> Array:
    """``evaluations`` points of a scrambled space-filling design in the unit cube [0, 1)^d.

    Parameters
    ----------
    n_dims : int, >= 1
        Dimensions d of the space.
    evaluations : int, >= 1
        Points.
    seed : int, >= 0
        Seed of the scrambling (same seed, same points).
    sampler : {"latin-hypercube", "sobol"}
        :class:`scipy.stats.qmc.LatinHypercube` (every one-dimensional projection has one
        point in each of ``evaluations`` equal strata, for any count) or
        :class:`scipy.stats.qmc.Sobol` (balanced when ``evaluations`` is a power of 2, which is
        then required).

    Returns
    -------
    (evaluations, n_dims) array
    """
    from scipy.stats import qmc

    d = _count("n_dims", n_dims)
    n = _count("evaluations", evaluations)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidParameterError(f"seed must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    if sampler == "latin-hypercube":
        return np.asarray(qmc.LatinHypercube(d, scramble=True, rng=rng).random(n))
    if sampler == "sobol":
        if n & (n - 1):
            raise InvalidParameterError(
                f"a Sobol design needs a power of 2 of evaluations, got {n}"
            )
        return np.asarray(qmc.Sobol(d, scramble=True, rng=rng).random_base2(int(math.log2(n))))
    raise InvalidParameterError(f"sampler must be one of {list(SAMPLERS)}, got {sampler!r}")


def stage_designs(
    n_dims: int,
    evaluations: int,
    refine_evaluations: int,
    seed: int,
    sampler: str = "latin-hypercube",
) -> tuple[Array, Array | None]:
    """The unit designs of both stages of a tuning (:func:`tune`): ``evaluations`` points of
    :func:`space_design` with ``seed``, and ``refine_evaluations`` points with ``seed + 1``
    (None when there is no second stage), before the second's are mapped into its box.

    A pure function of its arguments: a study draws them in its main process (which loads
    SciPy for its statistics anyway) and passes them to :func:`tune` (``designs``), so that a
    worker process that tunes does not import :mod:`scipy.stats` (about 1 s).

    Parameters
    ----------
    n_dims : int, >= 1
        Dimensions of the search space.
    evaluations : int, >= 1
        Points of the first stage.
    refine_evaluations : int, >= 0
        Points of the second stage (0: none).
    seed : int, >= 0
        Seed of the first stage's design.
    sampler : str
        :data:`SAMPLERS`.

    Returns
    -------
    (evaluations, n_dims) array, and (refine_evaluations, n_dims) array or None
    """
    first = space_design(n_dims, evaluations, seed, sampler)
    if not refine_evaluations:
        return first, None
    return first, space_design(n_dims, refine_evaluations, seed + 1, sampler)


def _given_design(name: str, design: Any, rows: int, n_dims: int) -> Array:
    """A design passed to :func:`tune`, checked: ``rows`` points of the unit cube."""
    u = np.asarray(design, dtype=float)
    if u.shape != (rows, n_dims) or not np.all((u >= 0) & (u < 1)):
        raise InvalidParameterError(
            f"designs: the {name} stage needs {rows} points of [0, 1)^{n_dims}, got an array "
            f"of shape {u.shape}"
        )
    return u


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidParameterError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def _choice_index(dim: SearchDimension, u: float) -> int:
    assert dim.choices is not None
    return min(int(u * len(dim.choices)), len(dim.choices) - 1)


def _value(dim: SearchDimension, u: float, inertia: Array | None) -> Any:
    """The parameter value at the unit coordinate u in [0, 1)."""
    if dim.choices is not None:
        v: Any = dim.choices[_choice_index(dim, u)]
    else:
        assert dim.low is not None and dim.high is not None
        if dim.scale == "log":
            v = math.exp(math.log(dim.low) + u * (math.log(dim.high) - math.log(dim.low)))
        else:
            v = dim.low + u * (dim.high - dim.low)
        v = _round(v)
    if dim.times_inertia:
        if inertia is None:
            raise InvalidParameterError(
                f"search dimension {dim.name!r} has times_inertia: pass the inertia"
            )
        return [_round(float(v) * float(m)) for m in inertia]
    return v


def point_params(
    space: Sequence[SearchDimension], units: Sequence[float] | Array, inertia: Array | None = None
) -> dict[str, Any]:
    """The parameters at one point of the unit cube.

    Parameters
    ----------
    space : sequence of SearchDimension
        The search space.
    units : (d,) array
        Unit coordinates in [0, 1), one per dimension.
    inertia : (n,) array, optional
        Per-joint representative inertia M̂_jj (kg·m²) for dimensions with ``times_inertia``
        (the value drawn in acceleration units times each joint's inertia).

    Returns
    -------
    dict
        Parameter name -> value (4 significant digits; a per-joint list with ``times_inertia``).
    """
    if len(units) != len(space):
        raise InvalidParameterError(f"units must have {len(space)} entries, got {len(units)}")
    return {dim.name: _value(dim, float(u), inertia) for dim, u in zip(space, units, strict=True)}


def refine_box(
    space: Sequence[SearchDimension], center: Sequence[float] | Array, width: float
) -> tuple[Array, Array]:
    """The box of the second stage in unit coordinates: ``width`` wide around ``center`` and
    shifted to lie inside [0, 1] for a range; a list of choices keeps the centre's choice (its
    low and high are that choice's mid-cell coordinate).

    Parameters
    ----------
    space : sequence of SearchDimension
        The search space.
    center : (d,) array
        Unit coordinates of the first stage's winner.
    width : float in (0, 1]
        Width of the box along each range.

    Returns
    -------
    low, high : (d,) arrays
    """
    if isinstance(width, bool) or not isinstance(width, (int, float)):
        raise InvalidTypeError(
            f"width must lie in (0, 1], got {width!r} of type {type(width).__name__}"
        )
    if not 0 < width <= 1:
        raise InvalidParameterError(f"width must lie in (0, 1], got {width!r}")
    center = as_vector("center", center, len(space))
    low, high = np.empty(len(space)), np.empty(len(space))
    for j, (dim, c) in enumerate(zip(space, center, strict=True)):
        if dim.choices is not None:
            k = len(dim.choices)
            low[j] = high[j] = (_choice_index(dim, float(c)) + 0.5) / k
        else:
            lo = min(max(float(c) - width / 2, 0.0), 1.0 - width)
            low[j], high[j] = lo, lo + width
    return low, high


# ------------------------------------------------------------------------------------------
# the budget, the evaluations, the result
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Budget:
    """The control-effort budget of a tuning, in absolute numbers.

    ``peak_torque``: the largest |τ_j| over joints and samples, N·m; ``torque_variation``: the
    torque's total variation Σ_k |τ_{k+1} − τ_k| summed over the joints (chattering), N·m.

    Attributes
    ----------
    peak_torque : float, > 0 [N·m]
        Limit of the peak |τ_j|.
    torque_variation : float, > 0 [N·m]
        Limit of the torque variation Σ|Δτ|.
    """

    peak_torque: float
    torque_variation: float

    def __post_init__(self) -> None:
        for name in ("peak_torque", "torque_variation"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InvalidTypeError(
                    f"{name} must be a number > 0 (N·m), got {v!r} of type {type(v).__name__}"
                )
            if not v > 0:
                raise InvalidParameterError(f"{name} must be a number > 0 (N·m), got {v!r}")
            object.__setattr__(self, name, float(v))

    def violations(self, peak_torque: float, torque_variation: float) -> tuple[str, ...]:
        """Names of the limits a run's effort exceeds (an undefined effort exceeds both).

        Parameters
        ----------
        peak_torque : float [N·m]
            The run's peak |τ_j| (NaN if undefined).
        torque_variation : float [N·m]
            The run's torque variation Σ|Δτ| (NaN if undefined).

        Returns
        -------
        tuple of str
            Some of "peak_torque", "torque_variation", in that order.
        """
        out = []
        if not peak_torque <= self.peak_torque:
            out.append("peak_torque")
        if not torque_variation <= self.torque_variation:
            out.append("torque_variation")
        return tuple(out)

    def admits(self, peak_torque: float, torque_variation: float) -> bool:
        """Whether a run's effort is within both limits.

        Parameters
        ----------
        peak_torque, torque_variation : float [N·m]
            The run's effort, as in :meth:`violations`.
        """
        return not self.violations(peak_torque, torque_variation)

    def as_dict(self) -> dict[str, float]:
        """Both limits (N·m)."""
        return {"peak_torque": self.peak_torque, "torque_variation": self.torque_variation}


@dataclass(frozen=True)
class Evaluation:
    """One point of the search: its parameters, unit coordinates, the stage that drew it (1 or
    2), the objective (inf if the run failed), the control effort and the budget limits it
    violates; ``feasible`` if it completed within the budget.

    Attributes
    ----------
    index : int
        Position among all the evaluations of the tuning (the second stage follows the first).
    params : mapping
        The point's parameters (:func:`point_params`).
    units : tuple of float
        Its unit coordinates in [0, 1), one per dimension.
    objective : float
        The minimised total metric; inf if the run failed.
    completed : bool
        Whether the run reached the end of the horizon.
    feasible : bool
        Completed, with a finite objective and within the budget.
    peak_torque, torque_variation : float [N·m]
        The run's effort (NaN if undefined).
    violations : tuple of str
        The budget limits it exceeds (:meth:`Budget.violations`).
    stage : int
        The stage that drew it (1 or 2).
    message : str or None
        Why the run failed (None if it completed).
    """

    index: int
    params: Mapping[str, Any]
    units: tuple[float, ...]
    objective: float
    completed: bool
    feasible: bool
    peak_torque: float = float("nan")
    torque_variation: float = float("nan")
    violations: tuple[str, ...] = ()
    stage: int = 1
    message: str | None = None


@dataclass(frozen=True)
class TuningResult:
    """The search of one controller: every evaluation and the best one.

    ``budget``: the effort budget (None: none); ``feasible_found``: False if no point met it
    (then the best completed point is used); ``space``: the search space; ``stage_sizes``:
    the evaluations of each stage; ``objective``: the name of the minimised total metric
    (:data:`OBJECTIVES`); ``controller``: the tuned controller's name; ``evaluations``: every
    evaluation, by index; ``best``: the index of the winner.
    """

    controller: str
    evaluations: tuple[Evaluation, ...]
    best: int
    budget: Budget | None
    feasible_found: bool
    space: tuple[SearchDimension, ...] = ()
    stage_sizes: tuple[int, ...] = ()
    objective: str = "iae"

    @property
    def best_evaluation(self) -> Evaluation:
        """The winning evaluation."""
        return self.evaluations[self.best]

    @property
    def best_params(self) -> dict[str, Any]:
        """The winner's parameters."""
        return dict(self.evaluations[self.best].params)

    @property
    def best_objective(self) -> float:
        """The winner's objective."""
        return self.evaluations[self.best].objective

    def at_edge(self) -> list[str]:
        """Tuned parameters whose best value is at the edge of the search: within the outer
        1/N of a range (N the first stage's count), or the first or last of a list of choices
        (so the optimum may lie outside what was searched)."""
        n = self.stage_sizes[0] if self.stage_sizes else len(self.evaluations)
        best = self.evaluations[self.best]
        out = []
        for dim, u in zip(self.space, best.units, strict=True):
            if dim.choices is not None:
                if len(dim.choices) > 1 and best.params[dim.name] in (
                    dim.choices[0],
                    dim.choices[-1],
                ):
                    out.append(dim.name)
            elif u < 1 / n or u >= 1 - 1 / n:
                out.append(dim.name)
        return out

    def binding(self) -> dict[str, int]:
        """For each budget limit, how many completed points with a lower objective than the
        winner's exceed it: a limit with a count > 0 binds (without it a better point would
        have won); all zeros means the winner is the best completed point."""
        out = {"peak_torque": 0, "torque_variation": 0}
        best = self.best_objective
        for e in self.evaluations:
            if e.completed and e.objective < best:
                for v in e.violations:
                    out[v] += 1
        return out

    def pareto(self) -> list[int]:
        """Indices of the completed evaluations on the trade-off front of the objective
        against peak torque: no other point has both a lower peak torque and a lower objective
        (ordered by peak torque)."""
        pts = sorted(
            (e for e in self.evaluations if e.completed and math.isfinite(e.objective)),
            key=lambda e: (e.peak_torque, e.objective, e.index),
        )
        front, low = [], math.inf
        for e in pts:
            if e.objective < low:
                front.append(e.index)
                low = e.objective
        return front


def select_best(
    controller: str,
    evaluations: Sequence[Evaluation],
    budget: Budget | None = None,
    *,
    space: Sequence[SearchDimension] = (),
    stage_sizes: Sequence[int] = (),
    objective: str = "iae",
) -> TuningResult:
    """The feasible evaluation with the lowest objective (the lowest index on a tie).

    If no evaluation is feasible, the completed one with the lowest objective is used and
    ``feasible_found`` is False (the report says so).

    Parameters
    ----------
    controller : str
        Name of the tuned controller.
    evaluations : sequence of Evaluation
        Every evaluation (``index`` is its position once sorted).
    budget : Budget, optional
        The effort budget the evaluations were judged against.
    space : sequence of SearchDimension
        The search space (for :meth:`TuningResult.at_edge`).
    stage_sizes : sequence of int
        Evaluations of each stage.
    objective : str
        Name of the minimised metric.

    Returns
    -------
    TuningResult
    """
    evs = tuple(sorted(evaluations, key=lambda e: e.index))
    pool = [e for e in evs if e.feasible and math.isfinite(e.objective)]
    found = bool(pool)
    if not pool:
        pool = [e for e in evs if e.completed and math.isfinite(e.objective)]
    if not pool:
        raise SimulationError(
            f"tuning of {controller!r}: every evaluation failed "
            f"({evs[0].message if evs else 'no evaluations'})",
            time=0.0,
            joint=None,
            result=None,
        )
    best = min(pool, key=lambda e: (e.objective, e.index))
    return TuningResult(
        controller=controller,
        evaluations=evs,
        best=evs.index(best),
        budget=budget,
        feasible_found=found,
        space=tuple(space),
        stage_sizes=tuple(stage_sizes) or (len(evs),),
        objective=objective,
    )


# ------------------------------------------------------------------------------------------
# running the points
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PointRun:
    """One point's closed-loop run: completed or not (with why) and its total metrics.

    Attributes
    ----------
    completed : bool
        Whether the run reached the end of the horizon.
    totals : mapping of str to float
        Its total metrics (up to the failure for a failed run; empty if it was rejected).
    message : str or None
        Why it failed or was rejected (None if it completed).
    """

    completed: bool
    totals: Mapping[str, float]
    message: str | None = None


def _batch_key(controller: Any) -> tuple[Any, ...]:
    """Controllers with equal keys can share one batch (same law, tables and layout)."""
    return (
        type(controller).__name__,
        controller.parameter_vector().shape,
        controller.state_layout.fields,
        controller.aux_data().tobytes(),
    )


def _with_estimator(
    cls: type, nominal: Manipulator, params: dict[str, Any], fits: dict[Any, Any]
) -> dict[str, Any]:
    """``params`` with the estimator options replaced by a fitted estimator (cached in
    ``fits`` by its kind and options) if the controller takes one as ``estimator``: the
    points that differ only in their gains share one fit."""
    from ..controllers import DecomposedNonlinearEstimator, FuzzyNonlinearEstimator
    from .schema import constructor_parameters

    if "estimator" not in constructor_parameters(cls):
        return params
    kind = params.get("estimator", "grid")
    if not isinstance(kind, str) or kind not in ("grid", "decomposed"):
        return params  # a ready estimator, or a name the constructor will refuse
    est_cls = FuzzyNonlinearEstimator if kind == "grid" else DecomposedNonlinearEstimator
    other = DecomposedNonlinearEstimator if kind == "grid" else FuzzyNonlinearEstimator
    names = set(constructor_parameters(est_cls)) - {"rule_base"}
    if any(k in set(constructor_parameters(other)) - names for k in params):
        return params  # an option of the other kind: the constructor says which
    options = {k: v for k, v in params.items() if k in names}
    key = (kind, *sorted((k, repr(v)) for k, v in options.items()))
    if key not in fits:
        fits[key] = est_cls(nominal, **options).fit()
    rest = {k: v for k, v in params.items() if k not in names and k != "estimator"}
    return {**rest, "estimator": fits[key]}


def evaluate_points(
    controller_type: str,
    nominal: Manipulator,
    points: Sequence[Mapping[str, Any]],
    plant: Any,
    reference: Any,
    *,
    duration: float,
    fixed: Mapping[str, Any] | None = None,
    disturbance: Any = None,
    seed: int = 0,
    sample_time: float = 1e-3,
    substeps: int | None = None,
) -> list[PointRun]:
    """Run every point of one controller on one plant, reference and noise (metrics only).

    The points' controllers are built first (a point the constructor or the sample time
    rejects is a failed run); a controller that takes a fitted ``estimator`` gets one fitted
    :class:`~armcontrol.controllers.FuzzyNonlinearEstimator` per distinct set of estimator
    options (the same rule base as its own fit, built once). Those that can share a batch
    (:func:`_batch_key`: the same tables and layout, only the gains differ) run as one
    :func:`~armcontrol.simulation.simulate_batch` call with ``log="metrics"``, whose numbers
    equal :func:`~armcontrol.simulation.simulate`'s. A controller that is not compiled runs
    with ``simulate``.

    Parameters
    ----------
    controller_type : str
        A name of :data:`armcontrol.controllers.CONTROLLERS`.
    nominal : Manipulator
        The controllers' model.
    points : sequence of dict
        Each point's parameters (on top of ``fixed``).
    plant : Plant
        The true plant.
    reference : Reference
        The trajectory.
    duration : float, s
        Horizon (a whole number of samples).
    fixed : dict, optional
        Parameters every point shares.
    disturbance : Disturbance, optional
        The torque noise; every point sees the same noise (``seed``).
    seed : int
        Noise seed.
    sample_time : float, s
        Control period.
    substeps : int, optional
        RK4 steps per sample (default: what the plant needs).

    Returns
    -------
    list of PointRun
        In the order of ``points``.
    """
    from ..controllers import CONTROLLERS
    from ..controllers.compiled import CompiledController
    from ..metrics import compute_metrics
    from ..simulation import simulate, simulate_batch
    from ..simulation.batch import ONLINE_METRICS

    if controller_type not in CONTROLLERS:
        raise InvalidParameterError(
            f"controller_type must be one of {sorted(CONTROLLERS)}, got {controller_type!r}"
        )
    cls = CONTROLLERS[controller_type]
    base = dict(fixed or {})
    out: list[PointRun | None] = [None] * len(points)
    groups: dict[tuple[Any, ...], list[tuple[int, Any]]] = {}
    fits: dict[tuple[Any, ...], Any] = {}
    for i, p in enumerate(points):
        try:
            ctrl = cls(nominal, **_with_estimator(cls, nominal, {**base, **p}, fits))
            ctrl.check_sample_time(sample_time)
        except InvalidParameterError as exc:
            out[i] = PointRun(False, {}, f"rejected by the controller: {exc}")
            continue
        if isinstance(ctrl, CompiledController):
            groups.setdefault(_batch_key(ctrl), []).append((i, ctrl))
        else:
            groups.setdefault(("python", i), []).append((i, ctrl))
    options: dict[str, Any] = dict(duration=duration, sample_time=sample_time, substeps=substeps)
    for key, members in groups.items():
        if key[0] == "python":
            ((i, ctrl),) = members
            try:
                r = simulate(plant, ctrl, reference, disturbance=disturbance, seed=seed, **options)
            except SimulationError as exc:  # a diverging run: its metrics up to the failure
                res = exc.result
                tot = compute_metrics(res).totals if res is not None and len(res.t) > 2 else {}
                out[i] = PointRun(False, {k: float(v) for k, v in tot.items()}, str(exc))
                continue
            tot = compute_metrics(r).totals
            out[i] = PointRun(True, {k: float(tot[k]) for k in ONLINE_METRICS if k in tot})
            continue
        batch = simulate_batch(
            plant,
            [c for _, c in members],
            reference,
            disturbance=disturbance,
            seeds=seed,
            log="metrics",
            **options,
        )
        done = batch.completed
        for k, (i, _) in enumerate(members):
            totals = {name: float(v[k]) for name, v in batch.metrics.totals.items()}
            reason = batch.failure_reason[k]
            out[i] = PointRun(
                bool(done[k]),
                totals,
                None if done[k] else f"failed at t = {batch.failure_time[k]:.3f} s: {reason}",
            )
    return [r for r in out if r is not None]


def _evaluations(
    runs: Sequence[PointRun],
    points: Sequence[Mapping[str, Any]],
    units: Array,
    objective: str,
    budget: Budget | None,
    stage: int,
    first_index: int,
) -> list[Evaluation]:
    evs = []
    for k, (run, params, u) in enumerate(zip(runs, points, units, strict=True)):
        obj = float(run.totals.get(objective, math.nan))
        peak = float(run.totals.get("peak_torque", math.nan))
        tv = float(run.totals.get("torque_variation", math.nan))
        ok = run.completed and math.isfinite(obj)
        viol = budget.violations(peak, tv) if budget is not None else ()
        evs.append(
            Evaluation(
                index=first_index + k,
                params=dict(params),
                units=tuple(float(x) for x in u),
                objective=obj if ok else math.inf,
                completed=run.completed,
                feasible=ok and not viol,
                peak_torque=peak,
                torque_variation=tv,
                violations=viol,
                stage=stage,
                message=run.message,
            )
        )
    return evs


def reference_budget(
    nominal: Manipulator,
    plant: Any,
    reference: Any,
    *,
    duration: float,
    disturbance: Any = None,
    noise_seed: int = 0,
    sample_time: float = 1e-3,
    substeps: int | None = None,
    bandwidth: float = 20.0,
    peak_factor: float = 2.0,
    variation_factor: float = 5.0,
) -> Budget:
    """The reproduction's effort budget as a rule for any arm and move.

    ``peak_factor`` × the peak |τ| and ``variation_factor`` × the torque variation Σ|Δτ| that
    a reference IDC, critically damped at ``bandwidth`` (kp = ω², kv = 2ω), uses on the
    tuning scenario. On the reproduction's tuning scenario (3-joint PUMA 560, uncertain plant,
    40 % noise) that IDC (kp = 400, kv = 40) uses 115.0 N·m and 1401 N·m, so the rule gives the
    230 N·m and 7000 N·m of ``paper.toml``.

    Parameters
    ----------
    nominal : Manipulator
        The controller's model.
    plant : Plant
        The tuning scenario's plant.
    reference : Reference
        Its trajectory.
    duration : float [s]
        Its horizon.
    disturbance : Disturbance, optional
        Its torque noise.
    noise_seed : int
        The noise's seed.
    sample_time : float [s]
        Control period.
    substeps : int, optional
        RK4 steps per sample.
    bandwidth : float [rad/s]
        ω of the reference IDC.
    peak_factor, variation_factor : float
        The budget's multiples of its peak torque and torque variation.

    Returns
    -------
    Budget
    """
    from ..controllers import InverseDynamicControl, suggest_gains
    from ..simulation import simulate_batch

    gains = suggest_gains("idc", nominal, bandwidth=bandwidth)
    run = simulate_batch(
        plant,
        InverseDynamicControl(nominal, **gains),
        reference,
        duration=duration,
        sample_time=sample_time,
        substeps=substeps,
        disturbance=disturbance,
        seeds=[noise_seed],
        log="metrics",
    )
    if not run.completed[0]:
        raise SimulationError(
            f"the reference IDC (kp = {bandwidth**2:g}, kv = {2 * bandwidth:g}) of the budget "
            f"rule failed on the tuning scenario at t = {run.failure_time[0]:.3f} s: "
            f"{run.failure_reason[0]}",
            time=float(run.failure_time[0]),
            joint=None,
            result=None,
        )
    totals = run.metrics.totals
    return Budget(
        peak_factor * float(totals["peak_torque"][0]),
        variation_factor * float(totals["torque_variation"][0]),
    )


def tune(
    controller_type: str,
    nominal: Manipulator,
    space: Sequence[SearchDimension],
    budget: Budget | None,
    plant: Any,
    reference: Any,
    *,
    duration: float,
    evaluations: int,
    seed: int = 0,
    fixed: Mapping[str, Any] | None = None,
    disturbance: Any = None,
    noise_seed: int = 0,
    sample_time: float = 1e-3,
    substeps: int | None = None,
    objective: str = "iae",
    inertia: ArrayLike | None = None,
    refine_evaluations: int = 0,
    refine_width: float = 0.25,
    sampler: str = "latin-hypercube",
    name: str | None = None,
    designs: tuple[ArrayLike, ArrayLike | None] | None = None,
) -> TuningResult:
    """Tune one controller: a space-filling design over its gains, judged on one scenario
    within one effort budget (see the module docstring).

    Parameters
    ----------
    controller_type : str
        A name of :data:`armcontrol.controllers.CONTROLLERS`.
    nominal : Manipulator
        The controller's model.
    space : sequence of SearchDimension
        The search space (at least one dimension).
    budget : Budget or None
        The effort budget (None: every completed point is feasible).
    plant : Plant
        The true plant of the tuning scenario.
    reference : Reference
        Its trajectory.
    duration : float, s
        Its horizon.
    evaluations : int, >= 1
        Points of the first stage.
    seed : int
        Seed of the design (the same for every controller).
    fixed : dict, optional
        Parameters that are not searched.
    disturbance : Disturbance, optional
        Torque noise of the scenario (the same noise for every point).
    noise_seed : int
        Its seed.
    sample_time : float, s
        Control period.
    substeps : int, optional
        RK4 steps per sample.
    objective : str
        Total metric minimised (:data:`OBJECTIVES`).
    inertia : (n,) array, optional
        M̂_jj for dimensions with ``times_inertia``.
    refine_evaluations : int, >= 0
        Points of the second stage around the first stage's winner (0: no second stage).
    refine_width : float in (0, 1]
        Width of the second stage's box in unit coordinates.
    sampler : str
        :data:`SAMPLERS`.
    name : str, optional
        Name in messages and in the result (default ``controller_type``).
    designs : (first, second), optional
        The stages' unit designs as :func:`stage_designs` draws them for these settings
        (``second`` None without a second stage); default: drawn here.

    Returns
    -------
    TuningResult
    """
    dims = tuple(space)
    if not dims or not all(isinstance(d, SearchDimension) for d in dims):
        raise InvalidParameterError("space must be a non-empty sequence of SearchDimension")
    n1 = _count("evaluations", evaluations)
    if isinstance(refine_evaluations, bool) or not isinstance(refine_evaluations, int):
        raise InvalidTypeError(
            f"refine_evaluations must be an integer >= 0, got {refine_evaluations!r}"
        )
    if refine_evaluations < 0:
        raise InvalidParameterError(
            f"refine_evaluations must be an integer >= 0, got {refine_evaluations!r}"
        )
    if objective not in OBJECTIVES:
        raise InvalidParameterError(
            f"objective must be one of {list(OBJECTIVES)}, got {objective!r}"
        )
    if sampler not in SAMPLERS:
        raise InvalidParameterError(f"sampler must be one of {list(SAMPLERS)}, got {sampler!r}")
    inert = None if inertia is None else np.asarray(inertia, dtype=float)
    label = name or controller_type
    # both stages' designs are checked before any run
    if designs is None:
        u1, unit2 = stage_designs(len(dims), n1, refine_evaluations, seed, sampler)
    else:
        u1 = _given_design("first", designs[0], n1, len(dims))
        unit2 = None
        if refine_evaluations:
            unit2 = _given_design("second", designs[1], refine_evaluations, len(dims))
    if unit2 is not None:
        refine_box(dims, u1[0], refine_width)
    run_options = dict(
        duration=duration,
        fixed=fixed,
        disturbance=disturbance,
        seed=noise_seed,
        sample_time=sample_time,
        substeps=substeps,
    )

    def stage(units: Array, number: int, first: int) -> list[Evaluation]:
        points = [point_params(dims, u, inert) for u in units]
        runs = evaluate_points(controller_type, nominal, points, plant, reference, **run_options)
        return _evaluations(runs, points, units, objective, budget, number, first)

    evs = stage(u1, 1, 0)
    sizes = [n1]
    if unit2 is not None:
        first = select_best(label, evs, budget, space=dims, objective=objective)
        low, high = refine_box(dims, first.best_evaluation.units, refine_width)
        u2 = low + (high - low) * unit2
        evs += stage(u2, 2, n1)
        sizes.append(refine_evaluations)
    return select_best(label, evs, budget, space=dims, stage_sizes=sizes, objective=objective)
