"""Controllers whose law is one compiled function (the paper's IDC, SMC, FIDLC and AIDLC).

Every compiled law has the same signature, so that a compiled closed loop (and the batch
runner) can call any of them through :func:`armcontrol.controllers.laws.control_law`::

    law(ts, t, q, dq, q_d, dq_d, ddq_d,       # sample time, time, measured state, reference
        p, aux, s, s_next,                    # parameters, shared tables, state in and out
        tau, sig, log,                        # outputs: torque, signals (if log)
        kin, inert, gravity, dwork, cwork)    # nominal model (packed) and scratch

``p`` is the controller's flat parameter vector (one row per batch member when gain sets
differ), ``aux`` its shared constant tables (a fuzzy rule base), ``s``/``s_next`` the flat
state; ``kin``/``inert``/``gravity`` the nominal model packed by
:mod:`armcontrol.models.kernels`. A :class:`CompiledController` holds these arrays and runs
the law for one state or a batch of them from Python; nothing is computed twice.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_scalar, as_vector
from ..errors import InvalidParameterError, InvalidTypeError
from ..models import Manipulator
from ..models.kernels import WORK_COLS, ChainDynamics
from .base import Controller, Layout
from .laws import control_batch, control_one


class CompiledController(Controller):
    """A controller whose law is a compiled function of flat arrays (see the module docstring).

    Subclasses set :attr:`kind`, and in ``__init__`` the parameter vector ``self._p``, the
    tables ``self._aux``, the layouts and the scratch size ``self._cwork_size``.
    """

    kind: ClassVar[int] = -1

    def __init__(self, model: Manipulator) -> None:
        super().__init__(model)
        # the nominal model in the packed form of the compiled dynamics
        dynamics = ChainDynamics.from_model(model)
        self._kin = dynamics.kin
        self._inert = dynamics.inert[0]
        self._gravity = dynamics.gravity
        self._p: Array = np.zeros(0)
        self._aux: Array = np.zeros(0)
        self._state_layout: Layout = Layout(())
        self._signal_layout: Layout = Layout(())
        self._cwork_size = 8 * model.n_joints
        self._dwork = np.empty((model.n_joints, WORK_COLS))
        self._cwork = np.empty(0)

    # -- what a compiled loop needs --------------------------------------------------------
    @property
    def state_layout(self) -> Layout:
        return self._state_layout

    @property
    def signal_layout(self) -> Layout:
        """Names and shapes of the flat signal vector written when logging."""
        return self._signal_layout

    def parameter_vector(self) -> Array:
        """The flat parameter vector ``p`` of the law (a copy)."""
        return self._p.copy()

    def aux_data(self) -> Array:
        """The law's shared constant tables (a copy; empty if none)."""
        return self._aux.copy()

    @property
    def cwork_size(self) -> int:
        """Scratch floats the law needs besides the dynamics scratch."""
        return self._cwork_size

    def nominal_arrays(self) -> tuple[Array, Array, Array]:
        """The packed nominal model (kinematics, inertials, gravity) the law computes with."""
        return self._kin, self._inert, self._gravity

    # -- the law from Python ---------------------------------------------------------------
    def step(
        self,
        state: Array,
        t: float,
        q: Array,
        dq: Array,
        q_d: Array,
        dq_d: Array,
        ddq_d: Array,
        *,
        sample_time: float,
        log: bool = False,
    ) -> tuple[Array, Array, dict[str, Array]]:
        """One sample of the law for one state (n,) or a batch (..., n) of them.

        ``state`` has shape (state_size,) or (..., state_size); the reference may be (n,)
        (shared) or batched like q.
        """
        n = self.n_joints
        # contiguous float arrays: the compiled law has one signature (a strided view would
        # ask Numba for another)
        flat = np.ascontiguousarray
        q = flat(q, dtype=float)
        if q.ndim == 1 and np.ndim(state) == 1 and np.ndim(q_d) == 1:
            bad, tau1, s1, sig1 = self._one(
                flat(state, dtype=float),
                float(t),
                q,
                flat(dq, dtype=float),
                flat(q_d, dtype=float),
                flat(dq_d, dtype=float),
                flat(ddq_d, dtype=float),
                float(sample_time),
                bool(log),
            )
            if bad >= 0:
                raise InvalidParameterError(f"{_INPUTS[bad]} must be finite")
            return tau1, s1, self._signal_layout.unpack(sig1) if log else {}
        lead = q.shape[:-1]
        b = int(np.prod(lead)) if lead else 1
        size = self._state_layout.size
        s_in = np.ascontiguousarray(np.broadcast_to(state, (*lead, size)).reshape(b, size))

        def rows(x: Array) -> Array:
            return np.ascontiguousarray(
                np.broadcast_to(np.asarray(x, dtype=float), (*lead, n)).reshape(b, n)
            )

        tau = np.empty((b, n))
        s_out = np.empty((b, size))
        sig = np.empty((b, self._signal_layout.size if log else 0))
        control_batch(
            self.kind,
            float(sample_time),
            float(t),
            rows(q),
            rows(dq),
            rows(q_d),
            rows(dq_d),
            rows(ddq_d),
            self._p[None, :],
            self._aux,
            s_in,
            s_out,
            tau,
            sig,
            bool(log),
            self._kin,
            self._inert,
            self._gravity,
            self._cwork_size,
        )
        signals = self._signal_layout.unpack(sig.reshape(*lead, -1)) if log else {}
        return tau.reshape(*lead, n), s_out.reshape(*lead, size), signals

    def _one(
        self,
        state: Array,
        t: float,
        q: Array,
        dq: Array,
        q_d: Array,
        dq_d: Array,
        ddq_d: Array,
        sample_time: float,
        log: bool,
    ) -> tuple[int, Array, Array, Array]:
        """The law for one state: (bad input index or −1, τ, next state, signals)."""
        if self._cwork.shape[0] != self._cwork_size:
            self._cwork = np.empty(self._cwork_size)
        tau = np.empty(self.n_joints)
        s_next = np.empty(state.shape[0])
        sig = np.empty(self._signal_layout.size if log else 0)
        bad = control_one(
            self.kind,
            sample_time,
            t,
            q,
            dq,
            q_d,
            dq_d,
            ddq_d,
            self._p,
            self._aux,
            state,
            s_next,
            tau,
            sig,
            log,
            self._kin,
            self._inert,
            self._gravity,
            self._dwork,
            self._cwork,
        )
        return bad, tau, s_next, sig

    def __call__(
        self,
        t: float,
        q: ArrayLike,
        dq: ArrayLike,
        q_d: ArrayLike,
        dq_d: ArrayLike,
        ddq_d: ArrayLike,
    ) -> Array:
        """Check the inputs, advance the held state by one sample and return τ.

        Shapes are checked here and finiteness inside the compiled call, so the checks cost
        little next to the law itself.
        """
        if self.sample_time is None:
            raise InvalidParameterError(
                "sample_time is not set: call reset(sample_time) before the first call"
            )
        n = self.n_joints
        args = [
            x if type(x) is np.ndarray and x.shape == (n,) and x.dtype == np.float64
            else as_vector(name, x, n)
            for name, x in zip(_INPUTS, (q, dq, q_d, dq_d, ddq_d), strict=True)
        ]  # fmt: skip
        q, dq, q_d, dq_d, ddq_d = args
        # a finite Python float needs no conversion; anything else is checked (and named)
        t = t if type(t) is float and math.isfinite(t) else as_scalar("t", t)
        bad, tau, s_next, sig = self._one(
            self._state, t, q, dq, q_d, dq_d, ddq_d, self.sample_time, self.logging
        )
        if bad >= 0:
            raise InvalidParameterError(f"{_INPUTS[bad]} must be finite, got {args[bad]}")
        self._state = s_next
        if self.logging:
            self._signals = self._signal_layout.unpack(sig)
        return tau


#: Names of the law's measured and reference inputs, in call order.
_INPUTS = ("q", "dq", "q_d", "dq_d", "ddq_d")


def batch_parameters(controllers: list[CompiledController]) -> tuple[Array, Array]:
    """Stack the parameter vectors of controllers that can share one batch; return (P, aux).

    Members must be of one type on models with the same nominal dynamics and have the same
    tables and layouts (only gains may differ).
    """
    if not controllers:
        raise InvalidParameterError("controllers must not be empty")
    first = controllers[0]
    for c in controllers:
        if not isinstance(c, CompiledController):
            raise InvalidTypeError(
                f"controllers of a batch must be compiled controllers, got {type(c).__name__}"
            )
        if type(c) is not type(first):
            raise InvalidParameterError(
                f"controllers of a batch must be of one type, got {type(first).__name__} "
                f"and {type(c).__name__}"
            )
        same = (
            c._p.shape == first._p.shape
            and c._state_layout == first._state_layout
            and np.array_equal(c._aux, first._aux)
            and np.array_equal(c._inert, first._inert)
            and np.array_equal(c._kin, first._kin)
        )
        if not same:
            raise InvalidParameterError(
                "controllers of a batch may differ only in their gains: same nominal model, "
                "rule base and state layout"
            )
    return np.stack([c._p for c in controllers]), first._aux
