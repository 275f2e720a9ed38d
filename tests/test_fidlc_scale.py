"""FIDLC on arms with many joints: the estimator's size checked before anything is allocated,
and the decomposed estimator (a sum of small triangular rule bases) that grows linearly with
the joints.

Independent truths: the closed-form N(q, q̇) of a cart with a pendulum (checked against
Pinocchio here), whose N is a sum of parts of one and two inputs, so the decomposition is
exact at its grid nodes; the error dynamics of computed torque on the nominal plant, which
bound FIDLC's tracking error by its estimation error; and tracemalloc, which sees every NumPy
allocation, for "refused before anything is allocated".
"""

from __future__ import annotations

import functools
import importlib.metadata
import itertools
import pathlib
import time
import tracemalloc

import numpy as np
import pytest

from armcontrol.controllers import (
    CONTROLLERS,
    DecomposedNonlinearEstimator,
    FuzzyInverseDynamicControl,
    FuzzyNonlinearEstimator,
    InverseDynamicControl,
)
from armcontrol.controllers.fidlc import MAX_ESTIMATOR_BYTES
from armcontrol.errors import InvalidParameterError, SizeLimitError
from armcontrol.fuzzy import AdditiveRuleBase
from armcontrol.models import Manipulator, puma560_3dof, two_link_arm
from armcontrol.models.urdf import from_urdf
from armcontrol.references import Quintic
from armcontrol.simulation import Plant, simulate

GIB = 2.0**30


@functools.cache
def ur5() -> Manipulator:
    """The UR5 of example-robot-data, loaded from its installed URDF by the public loader."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    path = pathlib.Path(
        str(
            dist.locate_file(
                "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
            )
        )
    )
    if not path.is_file():
        pytest.skip("example-robot-data has no ur5_robot.urdf")
    return from_urdf(path)


@functools.cache
def puma3() -> Manipulator:
    return puma560_3dof()


def allocated_peak(build) -> tuple[int, float, BaseException | None]:  # type: ignore[no-untyped-def]
    """Peak bytes allocated (as tracemalloc sees them) and seconds while calling ``build``,
    and the exception it raised."""
    tracemalloc.start()
    t0 = time.perf_counter()
    error: BaseException | None = None
    try:
        build()
    except BaseException as exc:
        error = exc
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak, seconds, error


# -------------------------------------------------------------------------------------------
# 1. size before allocation
# -------------------------------------------------------------------------------------------


def test_default_fidlc_on_the_ur5_is_refused_with_its_rule_count_and_memory() -> None:
    """5 sets on 12 inputs: 5^12 = 244 140 625 rules × 6 outputs × 8 bytes = 10.9 GiB."""
    model = ur5()
    peak, seconds, error = allocated_peak(lambda: FuzzyInverseDynamicControl(model))
    assert isinstance(error, SizeLimitError) and isinstance(error, ValueError)
    msg = str(error)
    rules = 5**12
    assert f"{rules:,} rules × 6 outputs" in msg
    assert f"{rules * 6 * 8 / GIB:.3g} GiB" in msg  # 10.9 GiB of consequents
    assert "max_bytes" in msg and "estimator='decomposed'" in msg and "sets_per_input" in msg
    assert peak < 2**20 and seconds < 0.5  # nothing of the grid was allocated or evaluated


def test_large_sets_per_input_on_the_puma_is_refused_before_any_allocation() -> None:
    """40 sets on 6 inputs is 4.1·10⁹ rules (92 GiB); it used to fail with MemoryError."""
    model = puma3()
    peak, seconds, error = allocated_peak(
        lambda: FuzzyInverseDynamicControl(model, sets_per_input=40)
    )
    assert isinstance(error, SizeLimitError)
    assert f"{40**6:,} rules" in str(error)
    assert peak < 2**20 and seconds < 0.5
    # the estimator on its own refuses the same, and so does AIDLC's fuzzy N̂_base
    with pytest.raises(SizeLimitError, match="4,096,000,000 rules"):
        FuzzyNonlinearEstimator(model, 40)
    with pytest.raises(SizeLimitError, match="4,096,000,000 rules"):
        CONTROLLERS["aidlc"](model, base="fuzzy", estimator_options={"sets_per_input": 40})


def test_the_size_is_the_memory_the_fit_takes_and_max_bytes_moves_the_limit() -> None:
    """The stated size is an upper bound of what the fit allocates, and at least the table;
    a limit below it refuses, the default accepts."""
    model = puma3()
    FuzzyNonlinearEstimator(model, 2).fit()  # the compiled dynamics' first call, not counted
    est = FuzzyNonlinearEstimator(model, 7, q_range=[[-1, 1]] * 3, dq_range=[[-1, 1]] * 3)
    size = est.size()
    assert size.n_rules == 7**6 and size.table_bytes == 7**6 * 3 * 8
    assert size.evaluations == 7**6
    peak, _, error = allocated_peak(est.fit)
    assert error is None and est.fitted
    assert size.table_bytes <= peak <= size.total_bytes
    with pytest.raises(SizeLimitError, match=f"max_bytes={size.total_bytes - 1}"):
        FuzzyNonlinearEstimator(model, 7, max_bytes=size.total_bytes - 1)
    assert FuzzyNonlinearEstimator(model, 7, max_bytes=size.total_bytes).size() == size
    assert MAX_ESTIMATOR_BYTES == 2**30


def test_the_refinement_is_refused_when_its_design_matrix_would_pass_the_limit() -> None:
    """Its sparse design cannot be sized beforehand: its entries are counted as it is built."""
    model = puma3()
    ranges = {"q_range": [[-1, 1]] * 3, "dq_range": [[-1, 1]] * 3}
    est = FuzzyNonlinearEstimator(model, 4, refine=True, **ranges, max_bytes=20 * 2**20)
    assert est.size().total_bytes < 20 * 2**20  # accepted when built
    with pytest.raises(SizeLimitError, match="design matrix has more than"):
        est.fit()
    assert not est.fitted
    assert FuzzyNonlinearEstimator(model, 4, refine=True, n_samples=300, **ranges).fit().fitted


def test_the_decomposed_estimator_checks_its_size_too() -> None:
    model = ur5()
    est = DecomposedNonlinearEstimator(model)
    size = est.size()
    assert size.n_rules == est.n_rules == 12 * 5 + 24 * 25  # 2n·m singles + K·m² pairs
    with pytest.raises(SizeLimitError, match=f"{size.n_rules:,} rules × 6 outputs"):
        DecomposedNonlinearEstimator(model, max_bytes=size.total_bytes - 1)
    with pytest.raises(SizeLimitError, match="pairs_per_joint"):
        FuzzyInverseDynamicControl(model, estimator="decomposed", max_bytes=10_000)


def test_the_decomposed_rule_count_grows_linearly_with_the_joints() -> None:
    """2n·m + K·m² with K = pairs_per_joint·n (at most every pair): against m^(2n)."""
    m, per_joint = 5, 2
    for model in (two_link_arm(), puma3(), ur5()):
        n = model.n_joints
        est = DecomposedNonlinearEstimator(model, m, pairs_per_joint=per_joint)
        assert est.n_rules == 2 * n * m + per_joint * n * m * m
    assert DecomposedNonlinearEstimator(ur5(), m, pairs_per_joint=11).max_pairs == 66  # all
    assert DecomposedNonlinearEstimator(ur5(), m, pairs_per_joint=0).n_rules == 60


# -------------------------------------------------------------------------------------------
# 2. the decomposed estimator
# -------------------------------------------------------------------------------------------

M_CART, M_POLE, L_POLE, I_POLE, G = 2.0, 0.7, 0.4, 0.02, 9.81

CART_POLE = f"""<?xml version="1.0"?>
<robot name="cart_pole">
  <link name="base"/>
  <link name="cart">
    <inertial><origin xyz="0 0 0"/><mass value="{M_CART}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="pole">
    <inertial><origin xyz="0 0 {-L_POLE}"/><mass value="{M_POLE}"/>
      <inertia ixx="{I_POLE}" ixy="0" ixz="0" iyy="{I_POLE}" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="2"/>
  </joint>
  <joint name="swing" type="revolute">
    <parent link="cart"/><child link="pole"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="100" velocity="3"/>
  </joint>
</robot>
"""


def cart_pole_n(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Closed form, from the Lagrangian with the pole's centre of mass at
    (q1 − l sin q2, 0, −l cos q2): N1 = m l sin(q2) q̇2², N2 = m g l sin(q2). A part of the
    pair (q2, q̇2) and a part of q2 alone: the decomposition represents it exactly."""
    s = np.sin(q[..., 1])
    return np.stack([M_POLE * L_POLE * s * dq[..., 1] ** 2, M_POLE * G * L_POLE * s], axis=-1)


def test_decomposed_estimate_equals_the_closed_form_at_every_grid_node() -> None:
    model = from_urdf(CART_POLE)
    rng = np.random.default_rng(4)
    q = rng.uniform(-1, 1, (50, 2))
    dq = rng.uniform(-2, 2, (50, 2))
    want = cart_pole_n(q, dq)
    got = np.array([model.nonlinear_effects(a, b) for a, b in zip(q, dq, strict=True)])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)  # the closed form is right

    q_range, dq_range = [[-0.8, 0.6], [-1.2, 1.0]], [[-1.5, 1.5], [-2.0, 2.5]]
    est = DecomposedNonlinearEstimator(
        model, 5, q_range=q_range, dq_range=dq_range, pairs_per_joint=1, completions=7, seed=3
    ).fit()
    # the one pair that carries a part of N is found first (input 1 = q2, input 3 = q̇2)
    assert est.pairs_ is not None and est.pairs_[0] == (1, 3)
    assert isinstance(est.rule_base, AdditiveRuleBase)
    nodes = [np.linspace(lo, hi, 5) for lo, hi in (*q_range, *dq_range)]
    x = np.array(list(itertools.product(*nodes)))  # all 625 nodes of the full grid
    want = cart_pole_n(x[:, :2], x[:, 2:])
    scale = np.abs(want).max()
    np.testing.assert_allclose(est.rule_base(x), want, rtol=0, atol=1e-12 * scale)
    # ... and the compiled law's estimate, which is what FIDLC adds to M̂ v
    ctrl = FuzzyInverseDynamicControl(model, estimator=est)
    zero = np.zeros(2)
    _, _, sig = ctrl.step(
        np.zeros(0), 0.0, x[:, :2], x[:, 2:], zero, zero, zero, sample_time=1e-3, log=True
    )
    np.testing.assert_allclose(sig["nonlinear_estimate"], want, rtol=0, atol=1e-12 * scale)
    # between the nodes it interpolates: close, not exact
    xr = est.sample_states(500, seed=9)
    err = est.rule_base(xr) - cart_pole_n(xr[:, :2], xr[:, 2:])
    assert 1e-6 * scale < np.abs(err).max() < 0.05 * scale


def test_fidlc_with_the_decomposed_estimator_moves_the_ur5() -> None:
    """A 1 s quintic move of all six joints on the nominal UR5, 1 kHz.

    Bounds: (i) the run stays inside the estimator's ranges, so its estimation error along
    the run is at most the estimator's worst error over those ranges, estimated by its
    held-out maximum over 2000 random states (measured 0.93 N·m; along the run 0.15 N·m);
    (ii) on the nominal plant the error obeys ë + K_v ė + K_p e = −w, w = M⁻¹(N̂_F − N), whose
    impulse response with K_p = 100, K_v = 20 is t·e^{−10t} ≥ 0 with integral 1/K_p, so
    |e_j| ≤ sup|w_j| / K_p,j plus IDC's own sampling error (measured e_max ≈ 0.7-0.8 of it).
    """
    model = ur5()
    start = np.array([0.0, -1.2, 1.4, -1.8, -1.57, 0.0])
    goal = start + np.array([0.4, -0.3, 0.3, 0.3, -0.3, 0.4])
    ref = Quintic(start, goal, duration=1.0)
    q_range = np.column_stack([np.minimum(start, goal) - 0.2, np.maximum(start, goal) + 0.2])
    dq_range = np.array([[-1.0, 1.0]] * 6)
    ctrl = FuzzyInverseDynamicControl(
        model, estimator="decomposed", q_range=q_range, dq_range=dq_range
    )
    assert ctrl.n_rules == 660
    held_out = ctrl.estimator.approximation_error(n_samples=2000)
    assert held_out["relative_rms"] < 0.02  # measured 0.72 %

    res = simulate(Plant(model), ctrl, ref, duration=1.3)
    idc = simulate(Plant(model), InverseDynamicControl(model), ref, duration=1.3)
    q, dq = res.q[:-1], res.dq[:-1]
    assert np.all((q >= q_range[:, 0]) & (q <= q_range[:, 1]))
    assert np.all(np.abs(dq) <= dq_range[:, 1])
    n_true = np.array([model.nonlinear_effects(a, b) for a, b in zip(q, dq, strict=True)])
    est_err = res.signals["nonlinear_estimate"] - n_true
    assert np.abs(est_err).max() <= held_out["max_abs"]
    w = np.array(
        [np.linalg.solve(model.mass_matrix(a), e) for a, e in zip(q, est_err, strict=True)]
    )
    e_idc = np.abs(idc.error).max(axis=0)
    bound = np.abs(w).max(axis=0) / ctrl.kp + e_idc
    assert np.all(np.abs(res.error).max(axis=0) <= bound)
    assert np.abs(res.error[-1]).max() < 2e-3  # settled at the goal within 0.1°


def test_fidlc_options_of_the_other_estimator_are_refused() -> None:
    model = two_link_arm()
    with pytest.raises(InvalidParameterError, match="refine and overlap"):
        FuzzyInverseDynamicControl(model, estimator="decomposed", refine=True)
    with pytest.raises(InvalidParameterError, match="refine and overlap"):
        FuzzyInverseDynamicControl(model, estimator="decomposed", overlap=0.4)
    with pytest.raises(InvalidParameterError, match="pairs_per_joint applies"):
        FuzzyInverseDynamicControl(model, pairs_per_joint=2)
    with pytest.raises(InvalidParameterError, match="estimator"):
        FuzzyInverseDynamicControl(model, estimator="sparse")
    with pytest.raises(InvalidParameterError, match="2-joint model"):
        FuzzyInverseDynamicControl(model, estimator=DecomposedNonlinearEstimator(puma3(), 2))
    with pytest.raises(InvalidParameterError, match="pairs_per_joint"):
        DecomposedNonlinearEstimator(model, pairs_per_joint=-1)
    with pytest.raises(InvalidParameterError, match="completions"):
        DecomposedNonlinearEstimator(model, completions=0)


def test_fidlc_with_the_decomposed_estimator_reports_parameters_that_rebuild_it() -> None:
    model = puma3()
    ctrl = FuzzyInverseDynamicControl(
        model, estimator="decomposed", sets_per_input=3, pairs_per_joint=2, completions=16
    )
    params = ctrl.parameters()
    assert params["estimator"] == "decomposed" and params["pairs_per_joint"] == 2
    again = CONTROLLERS["fidlc"](model, **params)
    np.testing.assert_array_equal(again.aux_data(), ctrl.aux_data())
    assert again.parameters() == params


def test_the_size_advice_names_the_largest_grid_that_fits_and_the_decomposed_size() -> None:
    """40 sets on the 3-joint PUMA's 6 inputs: 40⁶ = 4 096 000 000 rules × 3 outputs × 8 B =
    91.6 GiB. The advice names the largest m whose grid fits in 1 GiB (18: 18⁶ = 34 012 224
    rules; 19 does not fit) and the decomposed base: 6 one-input bases of 40 sets and
    4 pairs per joint of 40² rules, 6·40 + 12·1600 = 19 440 rules."""
    from armcontrol.fuzzy import grid_fit_size

    assert grid_fit_size(18, 6, 3).total_bytes <= 2**30 < grid_fit_size(19, 6, 3).total_bytes
    with pytest.raises(SizeLimitError) as info:
        FuzzyNonlinearEstimator(puma3(), 40)
    assert str(info.value) == (
        "FuzzyNonlinearEstimator: 4,096,000,000 rules × 3 outputs need 91.6 GiB for the "
        "consequents and 91.6 GiB in all to fit, evaluating N̂ at 4,096,000,000 states; that "
        "is over the limit of 1 GiB (max_bytes=1073741824). Use fewer sets_per_input (at most "
        "18: 18^6 = 34,012,224 rules), fewer inputs (a model with fewer joints, e.g. some "
        "locked), estimator='decomposed' (19,440 rules with 40 sets per input, 8.25 MiB to "
        "fit), or a larger max_bytes."
    )
    # when not even 2 sets per input fit, the advice says so
    with pytest.raises(SizeLimitError) as info:
        FuzzyNonlinearEstimator(puma3(), 5, max_bytes=1000)
    assert "fewer sets_per_input (even 2 per input is 64 rules here)" in str(info.value)
