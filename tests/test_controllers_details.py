"""Controllers in detail: the object API of a user's own law, keyword checks of classes defined
at run time, documented defaults of IDC and SMC, and the FIDLC estimators' options, sizes,
error messages and approximation report, each against a hand calculation, Pinocchio or the
documented rule.
"""

from __future__ import annotations

import inspect
import re
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.controllers import (
    InverseDynamicControl,
    SlidingModeControl,
    make_controller,
)
from armcontrol.controllers.base import Controller, Layout, StaticController
from armcontrol.errors import (
    InvalidParameterError,
    UnknownParameterError,
)
from armcontrol.models import Manipulator, two_link_arm

RANGE = [[-1.0, 1.0], [-1.0, 1.0]]  # q and q̇ ranges of the two-link estimators here


@pytest.fixture(scope="module")
def arm() -> Manipulator:
    return two_link_arm()


def exactly(message: str) -> str:
    """A ``match`` pattern for the whole message."""
    return f"^{re.escape(message)}$"


def nle(model: Manipulator, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """N(q, q̇) = C q̇ + G by Pinocchio."""
    pm = model.pinocchio_model
    return pin.nonLinearEffects(pm, pm.createData(), q, dq)


def mass(model: Manipulator, q: np.ndarray) -> np.ndarray:
    pm = model.pinocchio_model
    m = pin.crba(pm, pm.createData(), q)
    return np.triu(m) + np.triu(m, 1).T


# -------------------------------------------------------------------------------------------
# base: Layout, set_state, the object API and the keyword check
# -------------------------------------------------------------------------------------------


def test_layout_packs_integer_arrays_as_floats() -> None:
    # the flat state is a float vector even when every value given is an integer
    flat = Layout((("a", (2,)), ("b", (1,)))).pack({"a": [1, 2], "b": [3]})
    assert flat.dtype == np.float64 and flat.tolist() == [1.0, 2.0, 3.0]


def test_set_state_broadcasts_a_scalar_but_a_static_law_refuses_one(arm: Manipulator) -> None:
    # like every vector argument, a scalar fills the whole state; a static law has none
    ctrl = make_controller("aidlc", arm)
    ctrl.reset(1e-3)
    ctrl.set_state(0.5)
    np.testing.assert_array_equal(ctrl.state_vector, np.full(14, 0.5))

    class Zero(StaticController):
        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return np.zeros(2)

    static = Zero(arm)
    with pytest.raises(
        InvalidParameterError, match=exactly("state must have shape (n,), got shape ()")
    ):
        static.set_state(1.0)


class _Integrator(Controller):
    """A law with state: I_{k+1} = I_k + T_s e_k, τ = I_{k+1}; logs e when asked."""

    @property
    def state_layout(self) -> Layout:
        return Layout((("integral", (2,)),))

    def step(
        self,
        state: Any,
        t: float,
        q: Any,
        dq: Any,
        q_d: Any,
        dq_d: Any,
        ddq_d: Any,
        *,
        sample_time: float,
        log: bool = False,
    ) -> Any:
        nxt = state + sample_time * (q_d - q)
        return nxt.copy(), nxt, ({"error": q_d - q} if log else {})


def test_the_object_api_passes_the_sample_time_and_the_log_switch_to_step(
    arm: Manipulator,
) -> None:
    ctrl = _Integrator(arm)
    ctrl.reset(0.002, log=True)
    z = np.zeros(2)
    tau = ctrl(0.0, [0.1, -0.2], z, [0.4, 0.3], z, z)
    np.testing.assert_allclose(tau, 0.002 * np.array([0.3, 0.5]), rtol=1e-15)
    np.testing.assert_allclose(ctrl.state["integral"], tau, rtol=0)
    assert list(ctrl.signals) == ["error"]
    np.testing.assert_allclose(ctrl.signals["error"], [0.3, 0.5], rtol=1e-15)
    ctrl.reset(0.002)  # without logging nothing is kept
    ctrl(0.0, z, z, z, z, z)
    assert ctrl.signals == {}


def test_static_law_signals_are_an_empty_mapping_while_logging(arm: Manipulator) -> None:
    class Zero(StaticController):
        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return np.zeros(2)

    ctrl = Zero(arm)
    ctrl.reset(1e-3, log=True)
    z = np.zeros(2)
    np.testing.assert_array_equal(ctrl(0.0, z, z, z, z, z), z)
    assert ctrl.signals == {}


def test_a_class_defined_at_run_time_checks_its_keywords_by_its_qualified_name(
    arm: Manipulator,
) -> None:
    class Local(StaticController):
        def __init__(self, model: Manipulator, gain: float = 1.0, *, width: float = 2.0) -> None:
            super().__init__(model)
            self.gain, self.width = gain, width

        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return self.gain * (q_d - q)

    owner = "test_a_class_defined_at_run_time_checks_its_keywords_by_its_qualified_name.<locals>"
    with pytest.raises(UnknownParameterError) as info:
        Local(arm, wdth=1.0)  # type: ignore[call-arg]
    assert str(info.value) == (
        f"{owner}.Local() got an unexpected keyword argument 'wdth'; valid parameters: gain, "
        "width; did you mean 'width'?"
    )
    ok = Local(model=arm, gain=4.0, width=5.0)  # valid keywords reach __init__
    assert (ok.model, ok.gain, ok.width) == (arm, 4.0, 5.0)
    assert list(inspect.signature(Local).parameters) == ["model", "gain", "width"]

    class Positional(StaticController):
        # parameters before "/" cannot be given by keyword, so they are not listed
        def __init__(self, model: Manipulator, scale: float = 1.0, /, gain: float = 1.0) -> None:
            super().__init__(model)
            self.scale, self.gain = scale, gain

        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return np.zeros(2)

    with pytest.raises(UnknownParameterError) as info:
        Positional(arm, 2.0, gian=1.0)  # type: ignore[call-arg]
    assert str(info.value) == (
        f"{owner}.Positional() got an unexpected keyword argument 'gian'; valid parameters: "
        "gain; did you mean 'gain'?"
    )

    class Open(StaticController):
        # a constructor with **options takes any keyword: it is left as it is
        def __init__(self, model: Manipulator, **options: float) -> None:
            super().__init__(model)
            self.options = options

        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return np.zeros(2)

    assert Open(arm, anything=1.0).options == {"anything": 1.0}


# -------------------------------------------------------------------------------------------
# IDC and SMC
# -------------------------------------------------------------------------------------------


def test_idc_defaults_are_the_documented_gains(arm: Manipulator) -> None:
    # docs/gains.md: IDC's defaults kp = 100, kv = 20 (the rule at ω = 10); ki = 0 is PD
    ctrl = InverseDynamicControl(arm)
    assert ctrl.kp.tolist() == [100.0, 100.0] and ctrl.kv.tolist() == [20.0, 20.0]
    assert ctrl.ki.tolist() == [0.0, 0.0]
    assert ctrl.facts().signal_units == {"error": "rad"}


def test_idc_integral_gain_below_one_enters_the_torque(arm: Manipulator) -> None:
    # τ = rnea(q, q̇, v), v = q̈_d + K_v ė + K_p e + K_i I, I_1 = T_s e_0 (eq 12-13)
    ts, kp, kv, ki = 1e-3, 80.0, 15.0, 0.5
    ctrl = InverseDynamicControl(arm, kp=kp, kv=kv, ki=ki)
    ctrl.reset(ts)
    q, dq = np.array([0.3, -0.4]), np.array([0.2, 0.1])
    q_d, dq_d, ddq_d = np.array([0.5, 0.1]), np.array([-0.1, 0.3]), np.array([0.7, -0.2])
    tau = ctrl(0.0, q, dq, q_d, dq_d, ddq_d)
    e = q_d - q
    v = ddq_d + kv * (dq_d - dq) + kp * e + ki * ts * e
    pm = arm.pinocchio_model
    want = pin.rnea(pm, pm.createData(), q, dq, v)
    np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ctrl.state["error_integral"], ts * e, rtol=1e-15)


def test_smc_defaults_are_the_documented_rule_for_its_boundary_layer(arm: Manipulator) -> None:
    # docs/gains.md: λ = ω, a = ω M̂_jj, k = ω Φ_j M̂_jj with ω = 10 rad/s and
    # M̂_jj = 1/(M̂⁻¹)_jj at the neutral configuration (q = 0 lies inside the limits here)
    assert np.all(arm.joint_limits[:, 0] < 0) and np.all(arm.joint_limits[:, 1] > 0)
    m_jj = 1.0 / np.diag(np.linalg.inv(mass(arm, np.zeros(2))))
    ctrl = SlidingModeControl(arm, boundary_layer=0.5)
    np.testing.assert_allclose(ctrl.lam, [10.0, 10.0], rtol=0)
    np.testing.assert_allclose(ctrl.a, 10.0 * m_jj, rtol=1e-12)
    np.testing.assert_allclose(ctrl.k, 10.0 * 0.5 * m_jj, rtol=1e-12)
