"""The fair tuning procedure: shared gains, their matching across structures, one search.

Three rules make the comparison fair (docs/reproduction.md, "Gains"):

1. **Shared gains are shared.** IDC, IDC-PID and FIDLC use the same K_p, K_v. SMC and AIDLC
   use the same Λ and A, *matched* to that PD: near S = 0 their linear part
   τ ≈ M̂(q̈_d + λė) + A(ė + λe) divided by a representative inertia M̂_jj is
   v = q̈_d + (λ + a/M̂_jj) ė + (λ a/M̂_jj) e, so :func:`match_sliding_gains` solves
   k_v = λ + a/M̂_jj, k_p = λ a/M̂_jj (λ the slower root of x² − k_v x + k_p, a/M̂_jj the
   faster; both equal √k_p for a critically damped PD).
2. **Gains of a controller's own come from one procedure with one budget.** For every controller
   with a search space, :func:`latin_hypercube` draws the same number N of points (a
   Latin-hypercube random search, seeded per controller), each is run on the tuning scenario
   (not a test scenario) and :func:`select_best` keeps the lowest total IAE.
3. **What the adaptive law amounts to is shown, not assumed.** :func:`equivalent_pid` gives the
   PID gains of the AIDLC law linearised at S = 0, and the comparison runs an IDC-PID with them.

Derivation checked for (3): with ζ_j(S_j) ≈ ζ_j(0) for |S_j| small against the set spacing,
K_j = θ_jᵀζ_j and θ̇_j = γ_j S_j ζ_j give K̇_j = γ_j c_j S_j + θ_jᵀζ_j'(0) Ṡ_j with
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
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .._types import Array
from ..fuzzy import evenly_spaced_gaussians, normalized_gaussian_basis
from ..models import Manipulator
from .definition import ControllerSpec, ReferenceSpec, SearchDimension

__all__ = [
    "EquivalentPID",
    "Evaluation",
    "TuningResult",
    "basis_energy",
    "equivalent_pid",
    "inertia_coupling",
    "latin_hypercube",
    "match_sliding_gains",
    "representative_inertia",
    "select_best",
    "within_budget",
]


def _mass_matrices_along(
    model: Manipulator, reference: ReferenceSpec, duration: float, step: float
) -> list[Array]:
    """M̂(q_d(t)) at t = 0, step, ..., duration."""
    t = np.arange(0.0, duration + 0.5 * step, step)
    q_d, _, _ = reference.build().evaluate(t)
    return [model.mass_matrix(q) for q in q_d]


def representative_inertia(
    model: Manipulator, reference: ReferenceSpec, duration: float, step: float = 0.01
) -> Array:
    """M̂_jj averaged along the trajectory: mean over t in [0, duration] of diag M̂(q_d(t)).

    Returns
    -------
    (n,) array, kg·m²
    """
    return np.mean(
        [np.diag(m) for m in _mass_matrices_along(model, reference, duration, step)], axis=0
    )


def inertia_coupling(
    model: Manipulator, reference: ReferenceSpec, duration: float, step: float = 0.01
) -> Array:
    """(M̂⁻¹)_jj · M̂_jj averaged along the trajectory: 1 for a joint that is not coupled to the
    others; the larger, the coarser the per-joint (diagonal) gain equivalences.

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


def basis_energy(
    n_sets: int, overlap: float, s_range: float | Sequence[float] | Array
) -> tuple[Array, Array]:
    """c_j = Σ_i ζ_ji(0)² and d_j = Σ_i ζ_ji'(0)² of AIDLC's normalised basis on S_j.

    ``c`` does not depend on the range's width; ``d`` scales as 1/s_range² (1/(rad/s)²).

    Returns
    -------
    c, d : (n,) arrays (n = number of entries of ``s_range``)
    """
    ranges = np.atleast_1d(np.asarray(s_range, dtype=float))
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


@dataclass(frozen=True)
class EquivalentPID:
    """The AIDLC law linearised at S = 0, per joint (see the module doc).

    ``kp``, ``kv``, ``ki`` are in acceleration units (1/s², 1/s, 1/s³); ``c`` and ``d`` are the
    basis's Σζ(0)² and Σζ'(0)²; the law also has a proportional gain on S that grows as
    ``gamma * d * ∫S² dt`` (N·m·s/rad), see :func:`equivalent_pid`.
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
        """The second-order gain on S, γ_j d_j ∫S_j² dt (N·m·s/rad), for a run's ∫S² dt."""
        return self.gamma * self.d * np.asarray(integral_s2, dtype=float)


def equivalent_pid(
    lam: Array, a: Array, gamma: Array, inertia: Array, c: Array, d: Array | None = None
) -> EquivalentPID:
    """Kp_eq = (aλ + γc)/M̂_jj, Kv_eq = λ + a/M̂_jj, Ki_eq = γcλ/M̂_jj.

    To second order the law adds γ_j d_j (∫S_j² dt) S_j: θ_i = γ∫Sζ_i(S) has the part
    γζ_i'(0)∫S² dt, and Σ_i θ_i ζ_i'(0) S then gives a gain on S that only grows (under
    persistent noise, without bound: the parameter drift of the plain law).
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
# the search
# ------------------------------------------------------------------------------------------


def _round(x: float, digits: int = 4) -> float:
    """x to ``digits`` significant digits (readable tables, same value on every machine)."""
    if x == 0 or not math.isfinite(x):
        return x
    return float(f"{x:.{digits}g}")


def _value(dim: SearchDimension, u: float, inertia: Array) -> Any:
    """The parameter value at the unit coordinate u in [0, 1)."""
    if dim.choices is not None:
        v: Any = dim.choices[min(int(u * len(dim.choices)), len(dim.choices) - 1)]
    else:
        assert dim.low is not None and dim.high is not None
        if dim.scale == "log":
            v = math.exp(math.log(dim.low) + u * (math.log(dim.high) - math.log(dim.low)))
        else:
            v = dim.low + u * (dim.high - dim.low)
        v = _round(v)
    if dim.times_inertia:
        return [_round(float(v) * float(m)) for m in inertia]
    return v


def latin_hypercube(
    spec: ControllerSpec, evaluations: int, seed: int, inertia: Array
) -> list[tuple[dict[str, Any], dict[str, float]]]:
    """``evaluations`` points of a Latin hypercube over the controller's search space.

    Each dimension is cut into ``evaluations`` equal strata of the unit interval (mapped
    linearly, logarithmically or onto the list of choices); each stratum is used once, in an
    independent random order per dimension, at a random place inside it. The generator is
    seeded by (``seed``, controller key), so every controller has its own reproducible draw.

    Returns
    -------
    list of (params, units)
        ``params``: parameter name -> value (a per-joint list where ``times_inertia``);
        ``units``: parameter name -> its coordinate in [0, 1).
    """
    ss = np.random.SeedSequence([seed, zlib.crc32(spec.key.encode())])
    rng = np.random.default_rng(ss)
    units = {
        dim.name: (rng.permutation(evaluations) + rng.random(evaluations)) / evaluations
        for dim in spec.tune
    }
    points = []
    for i in range(evaluations):
        u = {name: float(col[i]) for name, col in units.items()}
        points.append(({dim.name: _value(dim, u[dim.name], inertia) for dim in spec.tune}, u))
    return points


@dataclass(frozen=True)
class Evaluation:
    """One point of the search: its parameters, unit coordinates, objective (inf if the run
    failed) and control effort; ``feasible`` if it completed within the effort budget."""

    index: int
    params: Mapping[str, Any]
    units: Mapping[str, float]
    objective: float
    completed: bool
    feasible: bool
    peak_torque: float = float("nan")
    torque_variation: float = float("nan")
    message: str | None = None


@dataclass(frozen=True)
class TuningResult:
    """The search of one controller: every evaluation and the best one.

    ``limits``: the effort budget (``peak_torque``, ``torque_variation``, N·m) or empty;
    ``feasible_found``: False if no point met it (then the best completed point is used).
    """

    controller: str
    evaluations: tuple[Evaluation, ...]
    best: int
    limits: Mapping[str, float]
    feasible_found: bool

    @property
    def best_params(self) -> dict[str, Any]:
        return dict(self.evaluations[self.best].params)

    @property
    def best_objective(self) -> float:
        return self.evaluations[self.best].objective

    def at_edge(self, spec: ControllerSpec) -> list[str]:
        """Tuned parameters whose best value is at the edge of the search: in the lowest or
        highest stratum of a range, or the first or last of a list of choices (so the optimum
        may lie outside what was searched)."""
        n = len(self.evaluations)
        best = self.evaluations[self.best]
        out = []
        for dim in spec.tune:
            if dim.choices is not None:
                if best.params[dim.name] in (dim.choices[0], dim.choices[-1]):
                    out.append(dim.name)
            elif best.units[dim.name] < 1 / n or best.units[dim.name] >= 1 - 1 / n:
                out.append(dim.name)
        return out


def within_budget(peak_torque: float, torque_variation: float, limits: Mapping[str, float]) -> bool:
    """Whether a run's effort is within the budget (an empty budget admits everything)."""
    if not limits:
        return True
    return bool(
        peak_torque <= limits["peak_torque"] and torque_variation <= limits["torque_variation"]
    )


def select_best(
    controller: str, evaluations: Sequence[Evaluation], limits: Mapping[str, float] | None = None
) -> TuningResult:
    """The feasible evaluation with the lowest objective (the first one on a tie).

    If no evaluation is feasible, the completed one with the lowest objective is used and
    ``feasible_found`` is False (the report says so).
    """
    evs = tuple(sorted(evaluations, key=lambda e: e.index))
    pool = [e for e in evs if e.feasible and math.isfinite(e.objective)]
    found = bool(pool)
    if not pool:
        pool = [e for e in evs if math.isfinite(e.objective)]
    if not pool:
        raise RuntimeError(
            f"tuning of {controller!r}: every evaluation failed "
            f"({evs[0].message if evs else 'no evaluations'})"
        )
    best = min(pool, key=lambda e: (e.objective, e.index))
    return TuningResult(
        controller=controller,
        evaluations=evs,
        best=evs.index(best),
        limits=dict(limits or {}),
        feasible_found=found,
    )
