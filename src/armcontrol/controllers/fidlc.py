"""C3 — Fuzzy estimator inverse dynamic like control, FIDLC (eq 30–43, Fig. 4).

Two fuzzy estimators of the nominal N̂(q, q̇) = Ĉ(q, q̇) q̇ + Ĝ(q), both fitted by ``fit()``
from the nominal model only:

:class:`FuzzyNonlinearEstimator` (``estimator="grid"``, the paper's)
    One zero-order TSK system over the 2n inputs (q, q̇) with the full grid of m^(2n) rules.
    Its size grows exponentially with the joints: 5^12 ≈ 2.4·10⁸ rules on a 6-joint arm.
:class:`DecomposedNonlinearEstimator` (``estimator="decomposed"``)
    A sum of small triangular rule bases, one per input and one per selected pair of inputs
    (the truncated ANOVA of N̂, :func:`armcontrol.fuzzy.fit_anova`): 2n·m + K·m² rules with
    K = ``pairs_per_joint``·n pairs, linear in the joints.

The size of either (rules, the bytes of its consequents, the evaluations of N̂ its fit needs
and the fit's working memory) is known from its options alone; a fit that would need more
than :data:`MAX_ESTIMATOR_BYTES` (1 GiB, raised with ``max_bytes``) is refused when the
estimator is built, before anything is allocated, with what to change.
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar, cast

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import (
    as_float_array,
    as_fraction,
    as_gain,
    as_int,
    as_positive,
    one_of,
)
from ..errors import InvalidParameterError, InvalidTypeError, SizeLimitError
from ..fuzzy import (
    AdditiveRuleBase,
    FitSize,
    GridRuleBase,
    anova_fit_size,
    fit_anova,
    fit_grid,
    grid_fit_size,
)
from ..fuzzy.kernels import pack_sum, sum_scratch_size, sum_seconds_per_call
from ..models import Manipulator
from ..models.kernels import ChainDynamics
from .base import ControllerFacts, Layout
from .compiled import CompiledController
from .laws import FIDLC

#: Largest memory (bytes) an estimator's fit may need, unless raised with ``max_bytes``:
#: 1 GiB. The full grid of 5 sets per input on a 6-joint arm would need 10.9 GiB.
MAX_ESTIMATOR_BYTES = 1 << 30

#: Kinds of estimator FIDLC builds (its ``estimator`` option).
ESTIMATORS = ("grid", "decomposed")

_GIB = float(1 << 30)
_SPARSE_ENTRY = 12  # bytes of one CSR entry (float64 value, int32 column index)


def _ranges(name: str, value: ArrayLike | None, default: Array, n: int) -> Array:
    arr = default if value is None else as_float_array(name, value, copy=True)
    if arr.shape != (n, 2) or not np.all(np.isfinite(arr)) or not np.all(arr[:, 0] < arr[:, 1]):
        raise InvalidParameterError(
            f"{name} must be an ({n}, 2) array of finite [low, high] with low < high, got {arr}"
        )
    return arr


def _gib(nbytes: float) -> str:
    return f"{nbytes / _GIB:.3g} GiB"


class _NominalEstimator:
    """What both estimators share: the model, the ranges, the size check and the error."""

    #: The ``estimator`` option of FIDLC that builds this kind.
    kind: ClassVar[str] = ""

    def __init__(
        self,
        model: Manipulator,
        q_range: ArrayLike | None,
        dq_range: ArrayLike | None,
        seed: int,
        max_bytes: int,
    ) -> None:
        if not isinstance(model, Manipulator):
            raise InvalidTypeError(f"model must be a Manipulator, got {type(model).__name__}")
        n = model.n_joints
        self.model = model
        self.seed = as_int("seed", seed, minimum=0)
        self.max_bytes = as_int("max_bytes", max_bytes)
        self.q_range = _ranges("q_range", q_range, model.joint_limits, n)
        vel = np.column_stack([-model.velocity_limits, model.velocity_limits])
        self.dq_range = _ranges("dq_range", dq_range, vel, n)
        self.rule_base_: GridRuleBase | AdditiveRuleBase | None = None
        self._dynamics: ChainDynamics | None = None

    # -- size ------------------------------------------------------------------------------
    def size(self) -> FitSize:
        """Rules, table bytes, evaluations of N̂ and working memory of :meth:`fit`, from the
        options alone (nothing is allocated)."""
        raise NotImplementedError

    def _advice(self) -> str:
        """What to change when the fit is too large."""
        raise NotImplementedError

    def _check_size(self) -> None:
        size = self.size()
        if size.total_bytes > self.max_bytes:
            raise SizeLimitError(
                f"{type(self).__name__}: {self._describe(size)}; that is over the limit of "
                f"{_gib(self.max_bytes)} (max_bytes={self.max_bytes}). {self._advice()}"
            )

    def _describe(self, size: FitSize) -> str:
        return (
            f"{size.n_rules:,} rules × {size.n_outputs} outputs need {_gib(size.table_bytes)} "
            f"for the consequents and {_gib(size.total_bytes)} in all to fit, evaluating N̂ "
            f"at {size.evaluations:,} states"
        )

    # -- the fitted rule base ----------------------------------------------------------------
    def fit(self) -> _NominalEstimator:
        """Build the rule base from the nominal model; returns self."""
        raise NotImplementedError

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` has built the rule base."""
        return self.rule_base_ is not None

    @property
    def rule_base(self) -> GridRuleBase | AdditiveRuleBase:
        """The fitted rule base (``rule_base_``); raises if the estimator is not fitted."""
        if self.rule_base_ is None:
            raise InvalidParameterError("the estimator is not fitted: call fit() first")
        return self.rule_base_

    @property
    def n_rules(self) -> int:
        """Number of rules (known before fitting)."""
        if self.rule_base_ is None:
            return self.size().n_rules
        return self.rule_base_.n_rules

    def pack(self) -> Array:
        """The fitted rule base in the layout the FIDLC law evaluates
        (:func:`armcontrol.fuzzy.kernels.pack_sum`)."""
        return pack_sum(self.rule_base)

    # -- the nominal model -------------------------------------------------------------------
    def _bounds(self) -> tuple[Array, Array]:
        low = np.concatenate([self.q_range[:, 0], self.dq_range[:, 0]])
        high = np.concatenate([self.q_range[:, 1], self.dq_range[:, 1]])
        return low, high

    def _nominal(self, x: Array) -> Array:
        """N̂(q, q̇) at each row of x = (q, q̇), shape (B, n) (compiled, in parallel)."""
        n = self.model.n_joints
        if self._dynamics is None:  # packed once: a fit calls this for every part
            self._dynamics = ChainDynamics.from_model(self.model)
        return self._dynamics.nonlinear_effects(x[:, :n], x[:, n:])

    def sample_states(self, n_samples: int, seed: int) -> Array:
        """``n_samples`` uniform random states x = (q, q̇) in the ranges, shape (n_samples, 2n),
        drawn with ``seed``."""
        rng = np.random.default_rng(seed)
        low, high = self._bounds()
        return rng.uniform(low, high, size=(n_samples, low.shape[0]))

    def __call__(self, q: Array, dq: Array) -> Array:
        """N̂_F(q, q̇), shape (n,), N·m."""
        return np.asarray(self.rule_base(np.concatenate((q, dq))))

    def approximation_error(self, n_samples: int = 1000, seed: int = 12345) -> dict[str, float]:
        """Error of N̂_F against the nominal N̂ on ``n_samples`` held-out random states in the
        ranges (drawn with ``seed``).

        Returns max and RMS absolute error (N·m), the RMS of N̂ itself, their ratio, and the
        mean cost (s) of one evaluation by the compiled kernel the control law uses
        (:func:`armcontrol.fuzzy.kernels.sum_eval`, timed inside compiled code).
        """
        x = self.sample_states(n_samples, seed)
        y = self._nominal(x)
        f = np.asarray(self.rule_base(x))
        err = f - y
        per_call = sum_seconds_per_call(self.pack(), x[0])
        rms = float(np.sqrt(np.mean(err**2)))
        ref = float(np.sqrt(np.mean(y**2)))
        return {
            "max_abs": float(np.max(np.abs(err))),
            "rms": rms,
            "rms_of_N": ref,
            "relative_rms": rms / ref if ref > 0 else float("nan"),
            "seconds_per_call": per_call,
        }


class FuzzyNonlinearEstimator(_NominalEstimator):
    """N̂_F(q, q̇): a zero-order TSK estimate of the nonlinear part N̂ = Ĉ q̇ + Ĝ (eq 44–47).

    The constructor stores and checks the options; :meth:`fit` builds the rule base
    (``rule_base_``, a fitted attribute). Default fit (method.md C3, Wang's
    universal-approximator recipe): inputs
    x = (q, q̇) of all joints, ``sets_per_input`` Gaussian sets spread evenly over each input's
    range, the full grid of m^(2n) rules, and consequents θ^l = N̂(centre of rule l) from the
    nominal model. With ``refine=True`` the consequents are then refined by damped least
    squares on random states in the ranges (LSQR on a sparse design matrix: entries below 1e-10
    are dropped, since the dense matrix would not fit in memory for thousands of rules).

    The grid's size is checked when the estimator is built: if the consequents (m^(2n) × n
    floats) and the fit's working memory exceed ``max_bytes``, :class:`SizeLimitError`
    is raised at once, naming the rule count, the memory and what to change. With
    ``refine=True`` the sparse design matrix is counted as it is built and refused when it
    would pass the same limit.

    Parameters
    ----------
    model : Manipulator
        Nominal model providing N̂ (the "expert knowledge").
    sets_per_input : int, >= 2
        m, Gaussian sets per input.
    q_range : (n, 2) array, optional [rad]
        Universe of discourse of q; default the model's joint limits.
    dq_range : (n, 2) array, optional [rad/s]
        Universe of discourse of q̇; default ± the model's velocity limits.
    overlap : float in (0, 1) [dimensionless]
        Membership at which neighbouring sets cross.
    refine : bool
        Least-squares refinement of the consequents.
    n_samples : int
        Number of random states for the refinement.
    seed : int, >= 0
        Seed of the refinement samples.
    damping : float, > 0 [dimensionless]
        Tikhonov damping of the refinement: it minimises ‖A(θ₀ + δ) − N̂‖² + damping²‖δ‖², so
        rules that the samples barely fire stay near the model's values θ₀. Refinement needs
        ``n_samples`` well above the rule count: on the two-link arm (q, q̇ ∈ [−1, 1]) with
        4 samples per rule it lowers the held-out RMS error by 45 % (m = 5) to 18 % (m = 9),
        while the maximum error, at the corners of the ranges, can grow.
    rule_base : GridRuleBase, optional
        A user's rule base over the 2n inputs (q, q̇) with n outputs; replaces the fit (the
        estimator is fitted at once).
    max_bytes : int, optional
        Memory limit of the fit (bytes), default :data:`MAX_ESTIMATOR_BYTES` (1 GiB).

    Raises
    ------
    SizeLimitError
        If the fit would need more than ``max_bytes``.
    """

    kind = "grid"

    def __init__(
        self,
        model: Manipulator,
        sets_per_input: int = 5,
        *,
        q_range: ArrayLike | None = None,
        dq_range: ArrayLike | None = None,
        overlap: float = 0.5,
        refine: bool = False,
        n_samples: int = 4000,
        seed: int = 0,
        damping: float = 0.2,
        rule_base: GridRuleBase | None = None,
        max_bytes: int = MAX_ESTIMATOR_BYTES,
    ) -> None:
        super().__init__(model, q_range, dq_range, seed, max_bytes)
        n = model.n_joints
        self.n_samples = as_int("n_samples", n_samples)
        self.damping = as_positive("damping", damping)
        self.overlap = as_fraction("overlap", overlap)
        self.refined = bool(refine)
        if rule_base is not None:
            if not isinstance(rule_base, GridRuleBase):
                raise InvalidTypeError(
                    f"rule_base must be a GridRuleBase, got {type(rule_base).__name__}"
                )
            if rule_base.n_inputs != 2 * n or rule_base.output_shape != (n,):
                raise InvalidParameterError(
                    f"rule_base must have {2 * n} inputs (q, q̇) and {n} outputs, got "
                    f"{rule_base.n_inputs} inputs and output shape {rule_base.output_shape}"
                )
            self.rule_base_ = rule_base
            self.sets_per_input = int(rule_base.grid_shape[0])
            return
        self.sets_per_input = as_int("sets_per_input", sets_per_input, minimum=2)
        self._check_size()

    def size(self) -> FitSize:
        """Size of the full grid and its fit (and of the refinement's samples, if asked)."""
        n = self.model.n_joints
        grid = grid_fit_size(self.sets_per_input, 2 * n, n)
        if not self.refined:
            return grid
        # the refinement: its samples and their N̂, one dense chunk of firing strengths, and
        # the refined consequents and their read-only copy (two more tables); its sparse
        # design matrix is counted as it is built, see _refine
        work = (
            self.n_samples * 3 * n * 8
            + self._refine_chunk(grid.n_rules) * grid.n_rules * 8
            + 2 * grid.table_bytes
        )
        return FitSize(
            grid.n_rules,
            n,
            grid.evaluations + self.n_samples,
            max(grid.work_bytes, work),
        )

    def _advice(self) -> str:
        n = self.model.n_joints
        m = self.sets_per_input
        fits = [
            k
            for k in range(m - 1, 1, -1)
            if grid_fit_size(k, 2 * n, n).total_bytes <= self.max_bytes
        ]
        fewer = (
            f"fewer sets_per_input (at most {fits[0]}: {fits[0]}^{2 * n} = "
            f"{fits[0] ** (2 * n):,} rules)"
            if fits
            else f"fewer sets_per_input (even 2 per input is {2 ** (2 * n):,} rules here)"
        )
        dec = anova_fit_size(m, 2 * n, n, max_pairs=_DEFAULT_PAIRS_PER_JOINT * n)
        return (
            f"Use {fewer}, fewer inputs (a model with fewer joints, e.g. some locked), "
            f"estimator='decomposed' ({dec.n_rules:,} rules with {m} sets per input, "
            f"{dec.total_bytes / 2**20:.3g} MiB to fit), or a larger max_bytes."
        )

    def fit(self) -> FuzzyNonlinearEstimator:
        """Build the rule base from the nominal model (and refine it if asked); returns self.

        Checks the size first (:class:`SizeLimitError` if it is over ``max_bytes``); the
        consequents are evaluated in chunks straight into the table.
        """
        if self.rule_base_ is not None:
            return self
        self._check_size()
        low, high = self._bounds()
        n = self.model.n_joints
        grid = fit_grid(self._nominal, low, high, self.sets_per_input, n, overlap=self.overlap)
        if self.refined:  # a refused refinement leaves the estimator unfitted
            grid = self._refine(grid, self.n_samples, self.seed)
        self.rule_base_ = grid
        return self

    @property
    def rule_base(self) -> GridRuleBase:
        """The fitted rule base (``rule_base_``); raises if the estimator is not fitted."""
        return cast(GridRuleBase, super().rule_base)

    @staticmethod
    def _refine_chunk(n_rules: int) -> int:
        # samples per dense block of firing strengths: 256, fewer for large grids (<= 32 MiB)
        return max(1, min(256, (1 << 22) // n_rules))

    def _refine(self, rb: GridRuleBase, n_samples: int, seed: int) -> GridRuleBase:
        """Damped least squares on random states; the design matrix is kept sparse.

        Gaussian firing strengths fall off fast, so each sample fires few rules noticeably;
        entries below 1e-10 are dropped (their share of any output is below 1e-10 of θ). The
        kept entries are counted as the blocks are built: the matrix (and its copy when the
        blocks are stacked) must fit in what ``max_bytes`` leaves beside the table.
        """
        from scipy import sparse  # only this option needs it; kept off the import path
        from scipy.sparse.linalg import lsqr

        x = self.sample_states(n_samples, seed)
        y = self._nominal(x)
        size = self.size()
        budget = self.max_bytes - size.table_bytes - size.work_bytes
        chunk = self._refine_chunk(rb.n_rules)
        blocks = []
        entries = 0
        for i in range(0, n_samples, chunk):
            z = rb.firing_strengths(x[i : i + chunk])
            z[z < 1e-10] = 0.0
            block = sparse.csr_matrix(z)
            entries += block.nnz
            if 2 * entries * _SPARSE_ENTRY > budget:
                raise SizeLimitError(
                    f"{type(self).__name__}: the refinement's design matrix has more than "
                    f"{entries:,} entries after {i + z.shape[0]} of {n_samples} samples "
                    f"({_gib(2 * entries * _SPARSE_ENTRY)} with its copy), over what "
                    f"max_bytes={self.max_bytes} leaves beside the table. Use fewer "
                    "n_samples or sets_per_input, refine=False, or a larger max_bytes."
                )
            blocks.append(block)
        design = sparse.vstack(blocks).tocsr()
        theta0 = rb.theta.reshape(rb.n_rules, -1)
        theta = theta0.copy()
        for j in range(theta0.shape[1]):
            resid = y[:, j] - design @ theta0[:, j]
            delta = lsqr(design, resid, damp=self.damping, atol=1e-10, btol=1e-10, iter_lim=500)[0]
            theta[:, j] += delta
        return rb.with_consequents(theta.reshape(rb.theta.shape))


_DEFAULT_PAIRS_PER_JOINT = 4
_DEFAULT_COMPLETIONS = 64


class DecomposedNonlinearEstimator(_NominalEstimator):
    """N̂_F(q, q̇) as a sum of small fuzzy rule bases, linear in the joints.

    With x = (q, q̇) (p = 2n inputs),

        N̂_F(x) = Σ_i f_i(x_i) + Σ_{(i,k) ∈ P} f_ik(x_i, x_k),

    each f a zero-order TSK rule base of triangular sets (a Ruspini partition: the
    multilinear interpolation of its consequents) with ``sets_per_input`` sets per input,
    so 2n·m + K·m² rules; together they are one TSK system whose rules name one or two
    inputs (:meth:`armcontrol.fuzzy.AdditiveRuleBase.to_rule_base`). :meth:`fit` tabulates
    the truncated ANOVA of the nominal N̂ at the sets' centres
    (:func:`armcontrol.fuzzy.fit_anova`): f_i and f_ik are the means of N̂ over
    ``completions`` random states of the other inputs, less the lower-order parts. The
    K = ``pairs_per_joint``·n pairs P are the pairs of inputs whose part of N̂ is largest
    (relative to each joint's variance of N̂); all pairs are screened.

    Why this structure: N̂ = Ĝ(q) + Σ_kl c_kl(q) q̇_k q̇_l is exactly a sum of parts of one and
    two velocities where the configuration dependence is weak, and gravity's dependence on
    the configuration is dominated by single joints and neighbouring pairs. The estimate is
    exact at every grid node for any N̂ made of such parts, and the error elsewhere is the
    interpolation error and the neglected three-input interactions (e.g. c_kl(q) q̇_k q̇_l).

    Parameters
    ----------
    model : Manipulator
        Nominal model providing N̂.
    sets_per_input : int, >= 2
        m, triangular sets (nodes) per input.
    q_range, dq_range : (n, 2) arrays, optional
        Universe of discourse of q (rad) and q̇ (rad/s); default the model's joint limits and
        ± its velocity limits. Outside it the estimate is held at its edge values.
    pairs_per_joint : int, >= 0
        Pairs kept per joint, K = pairs_per_joint·n (at most all n(2n − 1) pairs); 0 gives a
        purely additive estimate, 2n − 1 or more keeps every pair.
    completions : int, >= 1
        Random states the parts are averaged over.
    seed : int, >= 0
        Seed of the completions.
    max_bytes : int, optional
        Memory limit of the fit (bytes), default :data:`MAX_ESTIMATOR_BYTES` (1 GiB).

    Raises
    ------
    SizeLimitError
        If the fit would need more than ``max_bytes``.
    """

    kind = "decomposed"

    def __init__(
        self,
        model: Manipulator,
        sets_per_input: int = 5,
        *,
        q_range: ArrayLike | None = None,
        dq_range: ArrayLike | None = None,
        pairs_per_joint: int = _DEFAULT_PAIRS_PER_JOINT,
        completions: int = _DEFAULT_COMPLETIONS,
        seed: int = 0,
        max_bytes: int = MAX_ESTIMATOR_BYTES,
    ) -> None:
        super().__init__(model, q_range, dq_range, seed, max_bytes)
        self.sets_per_input = as_int("sets_per_input", sets_per_input, minimum=2)
        self.pairs_per_joint = as_int("pairs_per_joint", pairs_per_joint, minimum=0)
        self.completions = as_int("completions", completions)
        self.pairs_: tuple[tuple[int, int], ...] | None = None
        self.pair_importance_: dict[tuple[int, int], float] | None = None
        self._check_size()

    @property
    def max_pairs(self) -> int:
        """K, the number of pairs kept."""
        n = self.model.n_joints
        return min(self.pairs_per_joint * n, n * (2 * n - 1))

    def size(self) -> FitSize:
        """Size of the decomposed rule base and its fit."""
        n = self.model.n_joints
        return anova_fit_size(
            self.sets_per_input,
            2 * n,
            n,
            max_pairs=self.max_pairs,
            completions=self.completions,
        )

    def _advice(self) -> str:
        return "Use fewer sets_per_input, pairs_per_joint or completions, or a larger max_bytes."

    def fit(self) -> DecomposedNonlinearEstimator:
        """Tabulate the parts of N̂ from the nominal model; returns self.

        Sets ``rule_base_`` (an :class:`~armcontrol.fuzzy.AdditiveRuleBase`), ``pairs_`` (the
        pairs kept, as input indices: q_j is j, q̇_j is n + j) and ``pair_importance_``.
        """
        if self.rule_base_ is not None:
            return self
        self._check_size()
        low, high = self._bounds()
        result = fit_anova(
            self._nominal,
            low,
            high,
            self.sets_per_input,
            self.model.n_joints,
            max_pairs=self.max_pairs,
            completions=self.completions,
            seed=self.seed,
        )
        self.rule_base_ = result.rule_base
        self.pairs_ = result.pairs
        self.pair_importance_ = result.importance
        return self

    def input_name(self, index: int) -> str:
        """Name of input ``index`` of x = (q, q̇): ``"q1"`` … ``"qn"``, ``"dq1"`` … ``"dqn"``."""
        n = self.model.n_joints
        i = as_int("index", index, minimum=0)
        if i >= 2 * n:
            raise InvalidParameterError(f"index must be < {2 * n}, got {index}")
        return f"q{i + 1}" if i < n else f"dq{i - n + 1}"


#: Either estimator.
NonlinearEstimator = FuzzyNonlinearEstimator | DecomposedNonlinearEstimator

#: Constructor options of :class:`FuzzyInverseDynamicControl` that configure its estimator.
_ESTIMATOR_OPTIONS = (
    "sets_per_input",
    "q_range",
    "dq_range",
    "overlap",
    "n_samples",
    "seed",
    "damping",
    "pairs_per_joint",
    "completions",
    "max_bytes",
)


class FuzzyInverseDynamicControl(CompiledController):
    """FIDLC: inverse dynamic control with a fuzzy estimate of N̂ (method.md C3).

        τ = M̂(q) [q̈_d + K_v ė + K_p e] + N̂_F(q, q̇)

    Parameters
    ----------
    model : Manipulator
        Nominal model (M̂, and N̂ for the rule construction).
    kp : float or (n,) array, > 0 [1/s²]
        Proportional gain of the error dynamics, as in IDC.
    kv : float or (n,) array, > 0 [1/s]
        Derivative gain of the error dynamics, as in IDC.
    estimator : "grid", "decomposed", or an estimator, optional
        ``"grid"`` (default, the paper's): a :class:`FuzzyNonlinearEstimator` over the full
        grid of m^(2n) rules; ``"decomposed"``: a :class:`DecomposedNonlinearEstimator`
        (2n·m + K·m² rules, for arms with more than three joints); or a ready estimator of
        either kind (fitted here if it is not).
    sets_per_input, q_range, dq_range, seed, max_bytes
        Passed to :class:`FuzzyNonlinearEstimator` (or to the decomposed estimator).
    overlap, refine, n_samples, damping
        Passed to :class:`FuzzyNonlinearEstimator` (``overlap`` None: its default 0.5);
        ``refine`` and ``overlap`` are refused with ``estimator="decomposed"``.
    pairs_per_joint, completions
        Passed to :class:`DecomposedNonlinearEstimator` (None: its defaults, 4 and 64);
        refused with ``estimator="grid"``.

    Notes
    -----
    The law is :func:`armcontrol.controllers.laws.fidlc_law`; N̂_F is evaluated there from the
    packed rule base (:func:`armcontrol.fuzzy.kernels.sum_eval`), whichever the estimator.
    """

    name = "fidlc"
    kind = FIDLC
    step_seconds = 12e-6

    def __init__(
        self,
        model: Manipulator,
        kp: float | ArrayLike = 100.0,
        kv: float | ArrayLike = 20.0,
        *,
        estimator: str | FuzzyNonlinearEstimator | DecomposedNonlinearEstimator = "grid",
        sets_per_input: int = 5,
        q_range: ArrayLike | None = None,
        dq_range: ArrayLike | None = None,
        overlap: float | None = None,
        refine: bool = False,
        n_samples: int = 4000,
        seed: int = 0,
        damping: float = 0.2,
        pairs_per_joint: int | None = None,
        completions: int | None = None,
        max_bytes: int = MAX_ESTIMATOR_BYTES,
    ) -> None:
        super().__init__(model)
        n = self.n_joints
        self.kp = as_gain("kp", kp, n)
        self.kv = as_gain("kv", kv, n)
        if isinstance(estimator, str):
            kind = one_of("estimator", estimator, ESTIMATORS)
            built: NonlinearEstimator
            if kind == "grid":
                decomposed_only = {"pairs_per_joint": pairs_per_joint, "completions": completions}
                for name, value in decomposed_only.items():
                    if value is not None:
                        raise InvalidParameterError(
                            f"{name} applies to estimator='decomposed', got {name}={value!r} "
                            "with estimator='grid'"
                        )
                built = FuzzyNonlinearEstimator(
                    model,
                    sets_per_input,
                    q_range=q_range,
                    dq_range=dq_range,
                    overlap=0.5 if overlap is None else overlap,
                    refine=refine,
                    n_samples=n_samples,
                    seed=seed,
                    damping=damping,
                    max_bytes=max_bytes,
                )
            else:
                if refine or overlap is not None:
                    raise InvalidParameterError(
                        "refine and overlap apply to estimator='grid' (the decomposed estimator "
                        f"has triangular sets and no refinement), got refine={refine!r}, "
                        f"overlap={overlap!r}"
                    )
                built = DecomposedNonlinearEstimator(
                    model,
                    sets_per_input,
                    q_range=q_range,
                    dq_range=dq_range,
                    pairs_per_joint=(
                        _DEFAULT_PAIRS_PER_JOINT if pairs_per_joint is None else pairs_per_joint
                    ),
                    completions=_DEFAULT_COMPLETIONS if completions is None else completions,
                    seed=seed,
                    max_bytes=max_bytes,
                )
            estimator = built
        elif not isinstance(estimator, (FuzzyNonlinearEstimator, DecomposedNonlinearEstimator)):
            raise InvalidTypeError(
                "estimator must be 'grid', 'decomposed', a FuzzyNonlinearEstimator or a "
                f"DecomposedNonlinearEstimator, got {estimator!r}"
            )
        elif estimator.model.n_joints != n:
            raise InvalidParameterError(
                f"estimator must be for a {n}-joint model, got {estimator.model.n_joints} joints"
            )
        self.estimator: NonlinearEstimator = estimator.fit()  # a no-op for a fitted estimator
        self._p = np.concatenate([self.kp, self.kv])
        self._aux = estimator.pack()
        self._cwork_size = 5 * n + sum_scratch_size(self._aux)
        self._signal_layout = Layout((("nonlinear_estimate", (n,)),))

    @property
    def n_rules(self) -> int:
        """Rule count of the fuzzy estimator."""
        return self.estimator.n_rules

    def facts(self) -> ControllerFacts:
        return ControllerFacts(
            n_rules=self.n_rules,
            estimator=self.estimator,
            signal_units={"nonlinear_estimate": "N·m"},
        )

    def _parameter(self, name: str) -> Any:
        # the rule-base options live on the fitted estimator; an option the estimator does not
        # have (one of the other kind's) is reported as the constructor's default
        if name == "estimator":
            return self.estimator.kind
        if name == "refine":
            return getattr(self.estimator, "refined", False)
        if name in _ESTIMATOR_OPTIONS:
            default = inspect.signature(type(self).__init__).parameters[name].default
            return getattr(self.estimator, name, default)
        return super()._parameter(name)
