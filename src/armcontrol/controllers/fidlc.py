"""C3 — Fuzzy estimator inverse dynamic like control, FIDLC (eq 30–43, Fig. 4)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_fraction, as_gain, as_int, as_positive, check_numbers, check_type
from ..errors import InvalidParameterError
from ..fuzzy import GridRuleBase
from ..fuzzy.kernels import grid_scratch_size, grid_seconds_per_call, pack_grid
from ..models import Manipulator
from ..models.kernels import ChainDynamics
from .base import ControllerFacts, Layout
from .compiled import CompiledController
from .laws import FIDLC


def _ranges(name: str, value: ArrayLike | None, default: Array, n: int) -> Array:
    if value is not None:
        check_numbers(name, value)
    arr = default if value is None else np.array(value, dtype=float)
    if arr.shape != (n, 2) or not np.all(np.isfinite(arr)) or not np.all(arr[:, 0] < arr[:, 1]):
        raise InvalidParameterError(
            f"{name} must be an ({n}, 2) array of finite [low, high] with low < high, got {arr}"
        )
    return arr


class FuzzyNonlinearEstimator:
    """N̂_F(q, q̇): a zero-order TSK estimate of the nonlinear part N̂ = Ĉ q̇ + Ĝ (eq 44–47).

    The constructor stores and checks the options; :meth:`fit` builds the rule base
    (``rule_base_``, a fitted attribute). Default fit (method.md C3, Wang's
    universal-approximator recipe): inputs
    x = (q, q̇) of all joints, ``sets_per_input`` Gaussian sets spread evenly over each input's
    range, the full grid of m^(2n) rules, and consequents θ^l = N̂(centre of rule l) from the
    nominal model. With ``refine=True`` the consequents are then refined by damped least
    squares on random states in the ranges (LSQR on a sparse design matrix: entries below 1e-10
    are dropped, since the dense matrix would not fit in memory for thousands of rules).

    Parameters
    ----------
    model : Manipulator
        Nominal model providing N̂ (the "expert knowledge").
    sets_per_input : int, >= 2
        m, Gaussian sets per input.
    q_range, dq_range : (n, 2) arrays, optional
        Universe of discourse of q (rad) and q̇ (rad/s); default the model's joint limits and
        ± its velocity limits.
    overlap : float in (0, 1)
        Membership at which neighbouring sets cross.
    refine : bool
        Least-squares refinement of the consequents.
    n_samples : int
        Number of random states for the refinement.
    seed : int, >= 0
        Seed of the refinement samples.
    damping : float, > 0
        Tikhonov damping of the refinement: it minimises ‖A(θ₀ + δ) − N̂‖² + damping²‖δ‖², so
        rules that the samples barely fire stay near the model's values θ₀. Refinement needs
        ``n_samples`` well above the rule count: on the two-link arm (q, q̇ ∈ [−1, 1]) with
        4 samples per rule it lowers the held-out RMS error by 45 % (m = 5) to 18 % (m = 9),
        while the maximum error, at the corners of the ranges, can grow.
    rule_base : GridRuleBase, optional
        A user's rule base over the 2n inputs (q, q̇) with n outputs; replaces the fit (the
        estimator is fitted at once).
    """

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
    ) -> None:
        n = model.n_joints
        self.n_samples = as_int("n_samples", n_samples)
        self.seed = as_int("seed", seed, minimum=0)
        self.damping = as_positive("damping", damping)
        self.overlap = as_fraction("overlap", overlap)
        self.refined = bool(refine)
        self.model = model
        self.q_range = _ranges("q_range", q_range, model.joint_limits, n)
        vel = np.column_stack([-model.velocity_limits, model.velocity_limits])
        self.dq_range = _ranges("dq_range", dq_range, vel, n)
        if rule_base is not None:
            if not isinstance(rule_base, GridRuleBase):
                raise InvalidParameterError(
                    f"rule_base must be a GridRuleBase, got {type(rule_base).__name__}"
                )
            if rule_base.n_inputs != 2 * n or rule_base.output_shape != (n,):
                raise InvalidParameterError(
                    f"rule_base must have {2 * n} inputs (q, q̇) and {n} outputs, got "
                    f"{rule_base.n_inputs} inputs and output shape {rule_base.output_shape}"
                )
            self.rule_base_: GridRuleBase | None = rule_base
            self.sets_per_input = int(rule_base.grid_shape[0])
            return
        self.sets_per_input = as_int("sets_per_input", sets_per_input, minimum=2)
        self.rule_base_ = None

    def fit(self) -> FuzzyNonlinearEstimator:
        """Build the rule base from the nominal model (and refine it if asked); returns self."""
        if self.rule_base_ is not None:
            return self
        low = np.concatenate([self.q_range[:, 0], self.dq_range[:, 0]])
        high = np.concatenate([self.q_range[:, 1], self.dq_range[:, 1]])
        grid = GridRuleBase.evenly_spaced(low, high, self.sets_per_input, overlap=self.overlap)
        self.rule_base_ = grid.with_consequents(self._nominal(grid.rule_centers()))
        if self.refined:
            self.rule_base_ = self._refine(self.n_samples, self.seed)
        return self

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` has built the rule base."""
        return self.rule_base_ is not None

    @property
    def rule_base(self) -> GridRuleBase:
        """The fitted rule base (``rule_base_``); raises if the estimator is not fitted."""
        if self.rule_base_ is None:
            raise InvalidParameterError("the estimator is not fitted: call fit() first")
        return self.rule_base_

    @property
    def n_rules(self) -> int:
        """Number of rules m^(2n) (known before fitting)."""
        if self.rule_base_ is None:
            return int(self.sets_per_input ** (2 * self.model.n_joints))
        return self.rule_base_.n_rules

    def _nominal(self, x: Array) -> Array:
        """N̂(q, q̇) at each row of x = (q, q̇), shape (B, n) (compiled, in parallel)."""
        n = self.model.n_joints
        return ChainDynamics.from_model(self.model).nonlinear_effects(x[:, :n], x[:, n:])

    def sample_states(self, n_samples: int, seed: int) -> Array:
        """``n_samples`` uniform random states x = (q, q̇) in the ranges, shape (n_samples, 2n),
        drawn with ``seed``."""
        rng = np.random.default_rng(seed)
        low = np.concatenate([self.q_range[:, 0], self.dq_range[:, 0]])
        high = np.concatenate([self.q_range[:, 1], self.dq_range[:, 1]])
        return rng.uniform(low, high, size=(n_samples, low.shape[0]))

    def _refine(self, n_samples: int, seed: int, chunk: int = 256) -> GridRuleBase:
        """Damped least squares on random states; the design matrix is kept sparse.

        Gaussian firing strengths fall off fast, so each sample fires few rules noticeably;
        entries below 1e-10 are dropped (their share of any output is below 1e-10 of θ).
        """
        from scipy import sparse  # only this option needs it; kept off the import path
        from scipy.sparse.linalg import lsqr

        x = self.sample_states(n_samples, seed)
        y = self._nominal(x)
        rb = self.rule_base
        blocks = []
        for i in range(0, n_samples, chunk):
            z = rb.firing_strengths(x[i : i + chunk])
            z[z < 1e-10] = 0.0
            blocks.append(sparse.csr_matrix(z))
        design = sparse.vstack(blocks).tocsr()
        theta0 = rb.theta.reshape(rb.n_rules, -1)
        theta = theta0.copy()
        for j in range(theta0.shape[1]):
            resid = y[:, j] - design @ theta0[:, j]
            delta = lsqr(design, resid, damp=self.damping, atol=1e-10, btol=1e-10, iter_lim=500)[0]
            theta[:, j] += delta
        return rb.with_consequents(theta.reshape(rb.theta.shape))

    def __call__(self, q: Array, dq: Array) -> Array:
        """N̂_F(q, q̇), shape (n,), N·m."""
        return np.asarray(self.rule_base(np.concatenate((q, dq))))

    def approximation_error(self, n_samples: int = 1000, seed: int = 12345) -> dict[str, float]:
        """Error of N̂_F against the nominal N̂ on ``n_samples`` held-out random states in the
        ranges (drawn with ``seed``).

        Returns max and RMS absolute error (N·m), the RMS of N̂ itself, their ratio, and the
        mean cost (s) of one evaluation by the compiled kernel the control law uses
        (:func:`armcontrol.fuzzy.kernels.grid_eval`, timed inside compiled code).
        """
        x = self.sample_states(n_samples, seed)
        y = self._nominal(x)
        f = np.asarray(self.rule_base(x))
        err = f - y
        per_call = grid_seconds_per_call(pack_grid(self.rule_base), x[0])
        rms = float(np.sqrt(np.mean(err**2)))
        ref = float(np.sqrt(np.mean(y**2)))
        return {
            "max_abs": float(np.max(np.abs(err))),
            "rms": rms,
            "rms_of_N": ref,
            "relative_rms": rms / ref if ref > 0 else float("nan"),
            "seconds_per_call": per_call,
        }


#: Constructor options of :class:`FuzzyInverseDynamicControl` that configure its estimator.
_ESTIMATOR_OPTIONS = (
    "sets_per_input",
    "q_range",
    "dq_range",
    "overlap",
    "n_samples",
    "seed",
    "damping",
)


class FuzzyInverseDynamicControl(CompiledController):
    """FIDLC: inverse dynamic control with a fuzzy estimate of N̂ (method.md C3).

        τ = M̂(q) [q̈_d + K_v ė + K_p e] + N̂_F(q, q̇)

    Parameters
    ----------
    model : Manipulator
        Nominal model (M̂, and N̂ for the default rule construction).
    kp, kv : float or (n,) array, > 0
        The same error-dynamics gains as IDC.
    estimator : FuzzyNonlinearEstimator, optional
        A ready estimator; otherwise one is built from the remaining arguments.
    sets_per_input, q_range, dq_range, overlap, refine, n_samples, seed, damping
        Passed to :class:`FuzzyNonlinearEstimator`.

    The law is :func:`armcontrol.controllers.laws.fidlc_law`; N̂_F is evaluated there from the
    packed rule base (:func:`armcontrol.fuzzy.kernels.grid_eval`).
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
        estimator: FuzzyNonlinearEstimator | None = None,
        sets_per_input: int = 5,
        q_range: ArrayLike | None = None,
        dq_range: ArrayLike | None = None,
        overlap: float = 0.5,
        refine: bool = False,
        n_samples: int = 4000,
        seed: int = 0,
        damping: float = 0.2,
    ) -> None:
        super().__init__(model)
        n = self.n_joints
        self.kp = as_gain("kp", kp, n)
        self.kv = as_gain("kv", kv, n)
        if estimator is None:
            estimator = FuzzyNonlinearEstimator(
                model,
                sets_per_input,
                q_range=q_range,
                dq_range=dq_range,
                overlap=overlap,
                refine=refine,
                n_samples=n_samples,
                seed=seed,
                damping=damping,
            )
        else:
            check_type("estimator", estimator, FuzzyNonlinearEstimator, "a FuzzyNonlinearEstimator")
        self.estimator = estimator.fit()  # a no-op for a fitted estimator
        self._p = np.concatenate([self.kp, self.kv])
        self._aux = pack_grid(estimator.rule_base)
        self._cwork_size = 5 * n + grid_scratch_size(self._aux)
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
        # the rule-base options live on the fitted estimator
        if name == "refine":
            return self.estimator.refined
        if name in _ESTIMATOR_OPTIONS:
            return getattr(self.estimator, name)
        return super()._parameter(name)
