"""The controller interface shared by every control law: an explicit-state discrete system.

A control law is a function

    (parameters, state_k, t_k, q_k, q̇_k, q_d, q̇_d, q̈_d; T_s) -> (τ_k, state_{k+1}, signals_k)

called once per sample; τ_k is held until the next sample. Parameters are fixed when the
controller is built; the state (integrals, adapted parameters) is a plain float array with a
named :class:`Layout`, so it can be created (:meth:`Controller.initial_state`), inspected
(:meth:`Controller.unpack_state`), set, copied and restarted. Arrays may carry a leading batch
axis ``(..., n)``: the compiled laws run a whole batch in one call.

The object API around the same law keeps one state for a user's own loop::

    ctrl.reset(sample_time=1e-3)
    while running:
        tau = ctrl(t, q, dq, *reference.evaluate(t))

:func:`armcontrol.simulation.simulate` uses :meth:`Controller.initial_state` and
:meth:`Controller.step` and never touches the object's own state.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import ArrayLike

from .._names import did_you_mean
from .._types import Array
from .._validation import as_positive, as_scalar, as_vector, check_numbers, check_type
from ..errors import InvalidParameterError, UnknownParameterError
from ..models import Manipulator


@dataclass(frozen=True)
class Layout:
    """Named blocks of a flat float vector: ``((name, shape), ...)`` in order.

    Used for a controller's state, parameters and logged signals, so that compiled code sees
    one flat array and Python sees named arrays.
    """

    fields: tuple[tuple[str, tuple[int, ...]], ...]

    @functools.cached_property
    def size(self) -> int:
        """Length of the flat vector."""
        return sum(int(np.prod(shape)) for _, shape in self.fields)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.fields)

    def slices(self) -> dict[str, tuple[slice, tuple[int, ...]]]:
        """Name -> (slice of the flat vector, shape)."""
        out, start = {}, 0
        for name, shape in self.fields:
            size = int(np.prod(shape))
            out[name] = (slice(start, start + size), shape)
            start += size
        return out

    def unpack(self, flat: Array) -> dict[str, Array]:
        """Named copies from ``flat`` of shape (..., size); each has shape (..., *shape)."""
        lead = flat.shape[:-1]
        return {
            name: np.array(flat[..., sl].reshape((*lead, *shape)))
            for name, (sl, shape) in self.slices().items()
        }

    def pack(self, values: Mapping[str, ArrayLike], what: str = "state") -> Array:
        """The flat vector from named arrays (every name of the layout, nothing else)."""
        if set(values) != set(self.names):
            raise InvalidParameterError(
                f"{what} must have exactly the keys {list(self.names)}, got {sorted(values)}"
            )
        parts = []
        for name, (_, shape) in self.slices().items():
            check_numbers(f"{what}[{name!r}]", values[name])
            arr = np.asarray(values[name], dtype=float)
            if arr.shape[arr.ndim - len(shape) :] != shape:
                raise InvalidParameterError(
                    f"{what}[{name!r}] must have shape {shape}, got {arr.shape}"
                )
            if not np.all(np.isfinite(arr)):
                raise InvalidParameterError(f"{what}[{name!r}] must be finite")
            lead = arr.shape[: arr.ndim - len(shape)]
            parts.append(arr.reshape(*lead, -1))
        if not parts:
            return np.zeros(0)
        lead = np.broadcast_shapes(*(p.shape[:-1] for p in parts))
        return np.concatenate([np.broadcast_to(p, (*lead, p.shape[-1])) for p in parts], axis=-1)


EMPTY = Layout(())

_NOT_PLAIN: Any = object()


def _plain(value: Any) -> Any:
    """``value`` as JSON-friendly data, or ``_NOT_PLAIN``."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        items = {str(k): _plain(v) for k, v in value.items()}
        return _NOT_PLAIN if any(v is _NOT_PLAIN for v in items.values()) else items
    if isinstance(value, (list, tuple)):
        seq = [_plain(v) for v in value]
        return _NOT_PLAIN if any(v is _NOT_PLAIN for v in seq) else seq
    return _NOT_PLAIN


class NonlinearEstimate(Protocol):
    """A fitted approximation of the nominal N̂(q, q̇) that a law uses (e.g. a fuzzy one)."""

    @property
    def n_rules(self) -> int: ...

    def approximation_error(self, n_samples: int = ..., seed: int = ...) -> dict[str, float]: ...


@dataclass(frozen=True)
class ControllerFacts:
    """What a report may show about a controller, declared by the controller itself.

    Attributes
    ----------
    n_rules : int or None
        Fuzzy rules the law evaluates at each sample (None: not a fuzzy law).
    estimator : NonlinearEstimate or None
        The fitted approximation of N̂ the law uses, if any (its error can be reported).
    signal_units : mapping of str to str
        Unit of each signal the law logs (name of :attr:`signal_layout` → unit).
    """

    n_rules: int | None = None
    estimator: NonlinearEstimate | None = None
    signal_units: Mapping[str, str] = dataclasses.field(default_factory=dict)


class Controller(ABC):
    """Base class of all controllers.

    A subclass implements :meth:`step` (the explicit-state law) and, if it has state,
    :attr:`state_layout` and :meth:`initial_state`. The paper's controllers are
    :class:`~armcontrol.controllers.compiled.CompiledController` subclasses whose law is one
    compiled function.

    Parameters
    ----------
    model : Manipulator
        The controller's nominal model (M̂, Ĉ, Ĝ). Never the plant's true parameters.
    """

    #: Registry name (e.g. "idc").
    name: ClassVar[str] = "controller"
    #: Rough cost of one sample of the closed loop with this law (law + RK4 step on a 3-joint
    #: arm), s; only orders the tasks of an experiment.
    step_seconds: ClassVar[float] = 10e-6

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "__init__" in cls.__dict__:
            cls.__init__ = _checked_keywords(cls.__dict__["__init__"])  # type: ignore[method-assign]

    def __init__(self, model: Manipulator) -> None:
        check_type("model", model, Manipulator, "a Manipulator")
        self.model = model
        self.sample_time: float | None = None
        self.logging = False
        self._state: Array = np.zeros(0)
        self._signals: dict[str, Array] = {}

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.model.n_joints

    def facts(self) -> ControllerFacts:
        """What a report may show about this controller (none by default)."""
        return ControllerFacts()

    @classmethod
    def estimated_step_seconds(cls, params: Mapping[str, Any]) -> float:
        """Rough cost of one closed-loop sample with these constructor ``params``, s."""
        return cls.step_seconds

    # -- the explicit-state law ------------------------------------------------------------
    @property
    def state_layout(self) -> Layout:
        """Names and shapes of the flat state vector (empty for a static law)."""
        return EMPTY

    def check_sample_time(self, sample_time: float) -> float:
        """Check ``sample_time`` (and whatever the law needs of it); return it as a float."""
        return as_positive("sample_time", sample_time)

    def initial_state(self, sample_time: float) -> Array:
        """The state at the start of a run, shape (state_layout.size,).

        Runs the law's checks against the ``sample_time`` (s) first (e.g. feedback gains the sampled
        loop cannot sustain), so a bad configuration fails before any work.
        """
        self.check_sample_time(sample_time)
        return np.zeros(self.state_layout.size)

    def unpack_state(self, state: Array) -> dict[str, Array]:
        """Named copies of a flat state (any leading batch shape)."""
        return self.state_layout.unpack(np.asarray(state, dtype=float))

    @abstractmethod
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
        """One sample of the law: (τ_k, state_{k+1}, signals_k).

        At time ``t`` with measured ``q``, ``dq`` and the reference ``q_d``, ``dq_d``,
        ``ddq_d`` (rad, rad/s, rad/s²), the sample time ``sample_time`` (s) and the flat
        ``state``, which is not modified. Arrays are float (n,) (or (..., n) for laws that batch);
        ``signals`` is empty unless ``log``. No argument checks: this is the fast path.
        """

    def parameters(self) -> dict[str, Any]:
        """The constructor's parameters and their values, JSON-friendly (for a run's settings).

        Read from the constructor's signature (every parameter but ``model``) and the
        attribute of the same name, or :meth:`_parameter` for a value kept elsewhere; a
        parameter whose value is not plain data (a fitted estimator object) is left out.
        """
        out: dict[str, Any] = {}
        for name in inspect.signature(type(self).__init__).parameters:
            if name in ("self", "model"):
                continue
            value = _plain(self._parameter(name))
            if value is not _NOT_PLAIN:
                out[name] = value
        return out

    def _parameter(self, name: str) -> Any:
        """The value of constructor parameter ``name`` (default: the attribute of that name)."""
        return getattr(self, name, _NOT_PLAIN)

    # -- the object API: one state held for a user's own loop ----------------------------------
    def reset(self, sample_time: float, *, log: bool = False) -> None:
        """Set the sample time T_s = ``sample_time`` (s), restart the state, and choose whether to
        ``log`` the law's signals."""
        self._state = self.initial_state(sample_time)
        self.sample_time = float(sample_time)
        self.logging = bool(log)
        self._signals = {}

    @property
    def state(self) -> dict[str, Array]:
        """A named copy of the held state (empty for a static law)."""
        return self.unpack_state(self._state)

    @property
    def state_vector(self) -> Array:
        """A copy of the held flat state."""
        return self._state.copy()

    def set_state(self, state: Mapping[str, ArrayLike] | ArrayLike) -> None:
        """Replace the held state by named arrays or a flat vector (checked, copied)."""
        layout = self.state_layout
        if isinstance(state, Mapping):
            flat = layout.pack(state)
        else:
            # a static law's state is empty: anything else given for it is an error too
            flat = as_vector("state", state, layout.size or None)
        if flat.shape != (layout.size,):
            raise InvalidParameterError(
                f"state must have shape ({layout.size},), got shape {flat.shape}"
            )
        self._state = np.array(flat, dtype=float)

    @property
    def signals(self) -> dict[str, Array]:
        """Signals logged at the last call (only while ``logging`` is True)."""
        return self._signals

    def __call__(
        self,
        t: float,
        q: ArrayLike,
        dq: ArrayLike,
        q_d: ArrayLike,
        dq_d: ArrayLike,
        ddq_d: ArrayLike,
    ) -> Array:
        """Validate the inputs, advance the held state by one sample and return τ."""
        if self.sample_time is None:
            raise InvalidParameterError(
                "sample_time is not set: call reset(sample_time) before the first call"
            )
        n = self.n_joints
        names = ("q", "dq", "q_d", "dq_d", "ddq_d")
        args = [
            as_vector(name, x, n) for name, x in zip(names, (q, dq, q_d, dq_d, ddq_d), strict=True)
        ]
        tau, self._state, signals = self.step(
            self._state, as_scalar("t", t), *args, sample_time=self.sample_time, log=self.logging
        )
        if self.logging:
            self._signals = signals
        return tau


class StaticController(Controller):
    """A law without state, written as a plain torque function (for a user's own controller).

    Implement :meth:`torque`; :meth:`step` passes the state through unchanged.
    """

    @abstractmethod
    def torque(self, t: float, q: Array, dq: Array, q_d: Array, dq_d: Array, ddq_d: Array) -> Array:
        """τ, shape (n,), N·m, for float (n,) arrays."""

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
        return self.torque(t, q, dq, q_d, dq_d, ddq_d), state, {}


def _checked_keywords(init: Any) -> Any:
    """``init`` wrapped so that an unknown keyword argument names the valid parameters and the
    closest one (Python's own TypeError names only the bad one); the signature is kept."""
    params = inspect.signature(init).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return init
    owner = init.__qualname__.rsplit(".", 1)[0]
    valid = [
        name
        for name, p in params.items()
        if name not in ("self", "model") and p.kind is not inspect.Parameter.POSITIONAL_ONLY
    ]

    @functools.wraps(init)
    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        unknown = [k for k in kwargs if k not in params]
        if unknown:
            k = unknown[0]
            raise UnknownParameterError(
                f"{owner}() got an unexpected keyword argument {k!r}; valid parameters: "
                f"{', '.join(valid) or '(none)'}{did_you_mean(k, valid)}"
            )
        init(self, *args, **kwargs)

    return __init__
