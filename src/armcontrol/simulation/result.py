"""The record of one closed-loop run: its arrays, named signals, a table, a file and figures."""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._io import atomic_open
from .._types import Array
from ..errors import (
    DependencyNotInstalled,
    InvalidParameterError,
    ResultFileError,
    SignalNotLoggedError,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..controllers import Controller
    from ..references import Reference

#: The arrays of a result, in file order, with their units and whether they have one row per
#: sample instant (N + 1 rows) or per control interval (N rows).
_ARRAYS: tuple[tuple[str, str, bool], ...] = (
    ("q", "rad", True),
    ("dq", "rad/s", True),
    ("q_ref", "rad", True),
    ("dq_ref", "rad/s", True),
    ("ddq_ref", "rad/s²", True),
    ("tau", "N·m", False),
    ("disturbance", "N·m", False),
    ("controller_time", "s", False),
)

#: Signals with a named accessor: signal name -> (accessor, symbol, unit).
NAMED_SIGNALS: dict[str, tuple[str, str, str]] = {
    "theta": ("adaptive_parameters", "θ", "N·m"),
    "sliding_surface": ("sliding_surface", "S", "rad/s"),
    "lyapunov": ("lyapunov", "V", "J"),
}

#: Figures :meth:`SimulationResult.plot` draws.
PLOT_KINDS = ("overview", "tracking", "error", "torque", "signals")


def run_info(
    controller: Controller,
    reference: Reference,
    plant: Any = None,
    disturbance: Any = None,
) -> dict[str, Any]:
    """What a result records about its run, as plain data (it titles and labels the figures).

    Parameters
    ----------
    controller : Controller
        The law; gives its name, parameters, nominal robot and signal units.
    reference : Reference
        The desired trajectory; its kind is recorded.
    plant : PlantLike, optional
        The plant; the name of its model is recorded if it has one (for a
        :class:`~armcontrol.simulation.VaryingPlant`, the model before the change, and the
        change as ``plant_change``).
    disturbance : object, optional
        The torque disturbance; its type is recorded.
    """
    from ..references import REFERENCES
    from .plant import VaryingPlant

    varying = isinstance(plant, VaryingPlant)
    model = plant.before.model if varying else getattr(plant, "model", None)
    kind = next((k for k, c in REFERENCES.items() if type(reference) is c), None)
    return {
        "controller": controller.name,
        "controller_parameters": controller.parameters(),
        "robot": controller.model.name,
        "plant": getattr(model, "name", None) if plant is not None else None,
        "plant_change": plant.describe() if varying else None,
        "reference": kind or type(reference).__name__,
        "disturbance": None if disturbance is None else type(disturbance).__name__,
        "signal_units": {str(k): str(v) for k, v in controller.facts().signal_units.items()},
    }


def _column(name: str, index: tuple[int, ...], unit: str) -> str:
    """Column name of one component: ``q_1 [rad]``, ``theta_2_5 [N·m]``, ``lyapunov [J]``."""
    text = name + "".join(f"_{i + 1}" for i in index)
    return f"{text} [{unit}]" if unit else text


def _plain_json(value: Any) -> Any:
    """JSON for what ``info`` may hold besides plain data: NumPy arrays and scalars."""
    if isinstance(value, (np.ndarray, np.generic)):
        return value.tolist()
    if isinstance(value, (set, tuple)):
        return list(value)
    return repr(value)


@dataclass
class SimulationResult:
    """Time-major log of a sampled closed-loop simulation.

    With N control intervals of length ``sample_time`` there are N + 1 sample instants
    ``t[k] = k * sample_time``. States and the reference are logged at every instant; the
    torque ``tau[k]`` is the value the controller computed at ``t[k]`` and held (zero-order
    hold) over ``[t[k], t[k + 1])``, so interval quantities have N rows.

    Attributes
    ----------
    t : (N + 1,) array, s
    q, dq : (N + 1, n) arrays, rad and rad/s -- true plant state.
    q_ref, dq_ref, ddq_ref : (N + 1, n) arrays -- reference q_d, q̇_d, q̈_d.
    tau : (N, n) array, N·m -- controller torque, held over each interval.
    disturbance : (N, n) array, N·m -- external torque disturbance at the start of each interval
        (it is piecewise constant on a grid of its own correlation time, a multiple of the
        integration step).
    controller_time : (N,) array, s -- wall-clock time of each controller call.
    signals : dict of name -> (N, ...) array -- whatever the controller chose to log at each call
        (e.g. ``"sliding_surface"``, ``"theta"``, ``"lyapunov"``).
    sample_time : float, s
    info : dict -- the settings of the run, JSON-serialisable: ``controller``,
        ``controller_parameters``, ``robot`` (the controller's nominal model), ``plant``,
        ``reference`` (its kind), ``disturbance`` (its type), ``signal_units``, ``seed``,
        ``substeps`` (see :func:`run_info`), and an optional ``scenario`` (free text, e.g.
        "uncertain plant + noise") that figure titles show.
    completed : bool -- False if the run stopped early (see :class:`SimulationError`).
    controller_state : dict -- the controller's internal state at the end of the run.
    """

    t: Array
    q: Array
    dq: Array
    q_ref: Array
    dq_ref: Array
    ddq_ref: Array
    tau: Array
    disturbance: Array
    controller_time: Array
    signals: dict[str, Array] = field(default_factory=dict)
    sample_time: float = 1e-3
    info: dict[str, Any] = field(default_factory=dict)
    completed: bool = True
    controller_state: dict[str, Array] = field(default_factory=dict)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.q.shape[1])

    @property
    def error(self) -> Array:
        """Tracking error e = q_d − q, shape (N + 1, n), rad."""
        return self.q_ref - self.q

    @property
    def error_rate(self) -> Array:
        """ė = q̇_d − q̇, shape (N + 1, n), rad/s."""
        return self.dq_ref - self.dq

    @property
    def t_control(self) -> Array:
        """Instants of the controller calls, shape (N,), s."""
        return self.t[:-1]

    @property
    def scenario(self) -> str:
        """The run's scenario in words ("" if ``info`` names none): ``info["scenario"]``, or
        its reference, plant (when not the robot) and disturbance."""
        info = self.info
        if info.get("scenario"):
            return str(info["scenario"])
        parts = []
        if info.get("reference"):
            parts.append(f"{info['reference']} reference")
        if info.get("plant") and info.get("plant") != info.get("robot"):
            parts.append(f"plant {info['plant']}")
        if info.get("disturbance"):
            parts.append(f"{info['disturbance']} disturbance")
        return ", ".join(parts)

    @property
    def title(self) -> str:
        """Controller, robot and scenario of the run, for figure titles (read from ``info``)."""
        info = self.info
        controller = str(info.get("controller") or "run").upper()
        head = f"{controller} on {info['robot']}" if info.get("robot") else controller
        return f"{head}: {self.scenario}" if self.scenario else head

    # -- named signals -----------------------------------------------------------------------
    def signal(self, name: str) -> Array:
        """The logged signal ``name``, shape (N, ...), one row per control interval.

        Raises
        ------
        SignalNotLoggedError
            If the controller did not log it (the message names the signals it did log).
        """
        if name in self.signals:
            return self.signals[name]
        controller = self.info.get("controller", "the controller")
        logged = ", ".join(sorted(self.signals)) or "none"
        hint = "" if self.signals else " (was the run made with log_signals=False?)"
        raise SignalNotLoggedError(
            f"signal {name!r} was not logged: {controller!r} logged {logged}{hint}"
        )

    def signal_unit(self, name: str) -> str:
        """The unit of signal ``name``: the one its controller declared (``info``), else the one
        of its named accessor, else ``""``."""
        units = self.info.get("signal_units") or {}
        if name in units:
            return str(units[name])
        return NAMED_SIGNALS[name][2] if name in NAMED_SIGNALS else ""

    @property
    def adaptive_parameters(self) -> Array:
        """θ(t): the adapted fuzzy consequents, shape (N, n, M), N·m (signal ``"theta"``).

        ``adaptive_parameters[k, j]`` are joint j's M consequents used at ``t_control[k]``.
        Raises :class:`~armcontrol.errors.SignalNotLoggedError` if the law has none (only
        adaptive laws such as AIDLC log θ).
        """
        return self.signal("theta")

    @property
    def sliding_surface(self) -> Array:
        """S(t) = ė + Λe at each controller call, shape (N, n), rad/s (signal
        ``"sliding_surface"``; logged by the sliding-mode laws)."""
        return self.signal("sliding_surface")

    @property
    def lyapunov(self) -> Array:
        """V(t), the law's Lyapunov function at each controller call, shape (N,), J (signal
        ``"lyapunov"``; logged by AIDLC)."""
        return self.signal("lyapunov")

    # -- a table -----------------------------------------------------------------------------
    def to_pandas(self, form: str = "wide") -> pd.DataFrame:
        """The log as a pandas DataFrame (pandas is optional: ``pip install 'armcontrol[pandas]'``).

        Parameters
        ----------
        form : {"wide", "long"}
            ``"wide"``: one row per sample instant, indexed by ``t [s]``, one column per
            component with its unit in the name (``q_1 [rad]``, ``tau_1 [N·m]``,
            ``theta_2_5 [N·m]``, ``lyapunov [J]``; joints and sets count from 1). Interval
            quantities (τ, disturbance, controller time, signals: N rows) are NaN in the last
            row, the instant that has no interval after it. ``"long"``: one row per value,
            with columns ``t [s]``, ``variable`` (``q_1``), ``unit`` and ``value``, without that
            padding.

        Returns
        -------
        pandas.DataFrame
            ``attrs["units"]`` maps each variable to its unit and ``attrs["info"]`` is ``info``.
        """
        if form not in ("wide", "long"):
            raise InvalidParameterError(f"form must be 'wide' or 'long', got {form!r}")
        try:
            import pandas as pd
        except ImportError as exc:
            raise DependencyNotInstalled(
                "SimulationResult.to_pandas needs pandas: pip install 'armcontrol[pandas]'"
            ) from exc
        rows = self.t.shape[0]
        blocks: list[tuple[str, str, Array]] = [(n, u, getattr(self, n)) for n, u, _ in _ARRAYS]
        taken = {"t", *(n for n, _, _ in _ARRAYS)}
        blocks += [
            (f"signal_{k}" if k in taken else k, self.signal_unit(k), v)
            for k, v in self.signals.items()
        ]
        columns: dict[str, Array] = {}
        units: dict[str, str] = {}
        lengths: dict[str, int] = {}
        for name, unit, arr in blocks:
            flat = arr.reshape(arr.shape[0], -1)
            shape = arr.shape[1:]
            for c, index in enumerate(np.ndindex(*shape) if shape else [()]):
                col = np.full(rows, np.nan)
                col[: flat.shape[0]] = flat[:, c]
                variable = _column(name, index, "")
                columns[variable] = col
                units[variable] = unit
                lengths[variable] = flat.shape[0]
        t_name = "t [s]"
        if form == "wide":
            frame = pd.DataFrame(
                {_column(k, (), units[k]): v for k, v in columns.items()},
                index=pd.Index(self.t, name=t_name),
            )
        else:
            parts = []
            for variable, col in columns.items():
                m = lengths[variable]
                parts.append(
                    pd.DataFrame(
                        {
                            t_name: self.t[:m],
                            "variable": variable,
                            "unit": units[variable],
                            "value": col[:m],
                        }
                    )
                )
            frame = pd.concat(parts, ignore_index=True)
        frame.attrs["units"] = units
        frame.attrs["info"] = dict(self.info)
        return frame

    # -- figures -----------------------------------------------------------------------------
    def plot(self, kind: str = "overview") -> Figure:
        """A Matplotlib figure of the run, titled with its controller, robot and scenario.

        In a Jupyter notebook the returned figure shows inline when it is the cell's last
        expression (``result.plot()``); elsewhere save it with ``fig.savefig("run.png")``.
        Matplotlib is imported only here (:mod:`armcontrol.plotting`).

        Parameters
        ----------
        kind : {"overview", "tracking", "error", "torque", "signals"}
            ``"overview"``: one row per joint with columns q and q_d, e, τ and each signal the
            controller logged per joint (S, θ with its M consequents in the joint's panel, ...),
            and the scalar signals (V) in a last row. The others are the single figures of
            :mod:`armcontrol.plotting` (``"signals"``: the logged signals alone).
        """
        if kind not in PLOT_KINDS:
            raise InvalidParameterError(f"kind must be one of {list(PLOT_KINDS)}, got {kind!r}")
        from .. import plotting  # Matplotlib only when a figure is asked for

        plotting.show_inline_in_notebooks()
        draws: dict[str, Callable[[SimulationResult], Figure]] = {
            "overview": plotting.plot_overview,
            "tracking": plotting.plot_tracking,
            "error": plotting.plot_error,
            "torque": plotting.plot_torque,
            "signals": plotting.plot_signals,
        }
        return draws[kind](self)

    def to_npz(self, path: str) -> None:
        """Write every array (and the signals, prefixed ``signal_``; the controller's final
        state, prefixed ``state_``; ``info`` as JSON text under ``info``) to the NPZ file
        ``path`` (``.npz`` is appended if missing, as :func:`numpy.savez` does).

        The file is written atomically (a temporary file beside it, then renamed): an error,
        a full disk or a kill leaves the earlier file, never a truncated one. Raises
        :class:`~armcontrol.errors.OutputError` naming ``path`` if it cannot be written.
        """
        arrays = {
            name: getattr(self, name)
            for name in (
                "t",
                "q",
                "dq",
                "q_ref",
                "dq_ref",
                "ddq_ref",
                "tau",
                "disturbance",
                "controller_time",
            )
        }
        arrays.update({f"signal_{k}": v for k, v in self.signals.items()})
        arrays.update({f"state_{k}": np.asarray(v) for k, v in self.controller_state.items()})
        # plain text, so the file loads without pickle; arrays in info become lists
        arrays["info"] = np.array(json.dumps(self.info, default=_plain_json))
        # uncompressed: zlib took longer than the 10 s run itself; the logs are a few MB
        target = str(path) if str(path).endswith(".npz") else f"{path}.npz"  # as np.savez does
        with atomic_open(target, "wb") as fh:
            np.savez(fh, sample_time=self.sample_time, completed=self.completed, **arrays)

    @classmethod
    def from_npz(cls, path: str | Path) -> SimulationResult:
        """The result saved by :meth:`to_npz` in the file ``path``, array for array.

        What the file holds comes back exactly (every array, the signals, the controller's
        final state, ``sample_time`` and ``completed``); ``info`` comes back as the JSON it was
        written as (NumPy arrays in it as lists), so titles and units survive the round trip.
        A file written before ``info`` and the state were saved loads with them empty.

        Raises
        ------
        ResultFileError
            If the file is not such a file (names the file and the missing, unknown or
            malformed key). A missing file raises FileNotFoundError.
        """
        where = str(path)
        try:
            data = np.load(path, allow_pickle=False)
        except (ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise ResultFileError(f"{where}: not an NPZ file of a result ({exc})") from exc
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ResultFileError(f"{where}: a single .npy array, not an NPZ file of a result")
        with data:
            arrays = {k: data[k] for k in data.files}
        names = ("t", *(n for n, _, _ in _ARRAYS), "sample_time", "completed")
        missing = [k for k in names if k not in arrays]
        if missing:
            raise ResultFileError(
                f"{where}: not a saved result: missing key(s) {missing} (has {sorted(arrays)})"
            )
        extra = ("signal_", "state_")
        unknown = [k for k in arrays if k not in (*names, "info") and not k.startswith(extra)]
        if unknown:
            raise ResultFileError(f"{where}: unknown key(s) {unknown} in a saved result")

        def bad(key: str, expected: str) -> ResultFileError:
            got = arrays[key]
            return ResultFileError(
                f"{where}: key {key!r} must be {expected}, got {got.dtype} of shape {got.shape}"
            )

        t = arrays["t"]
        if t.ndim != 1 or t.shape[0] < 1 or t.dtype.kind != "f":
            raise bad("t", "a float array of shape (N + 1,)")
        if arrays["q"].ndim != 2:
            raise bad("q", "a float array of shape (N + 1, n)")
        rows, n = t.shape[0], arrays["q"].shape[1]
        for name, _, per_instant in _ARRAYS:
            arr = arrays[name]
            want = (rows if per_instant else rows - 1,) + (
                (n,) if name != "controller_time" else ()
            )
            if arr.shape != want or arr.dtype.kind != "f":
                raise bad(name, f"a float array of shape {want}")
        signals = {k[len("signal_") :]: v for k, v in arrays.items() if k.startswith("signal_")}
        for key, arr in signals.items():
            if arr.ndim < 1 or arr.shape[0] != rows - 1:
                raise bad(f"signal_{key}", f"an array with {rows - 1} rows")
        if arrays["sample_time"].shape != () or arrays["sample_time"].dtype.kind != "f":
            raise bad("sample_time", "a float scalar")
        if arrays["completed"].shape != () or arrays["completed"].dtype.kind != "b":
            raise bad("completed", "a boolean scalar")
        info: dict[str, Any] = {}
        if "info" in arrays:
            if arrays["info"].shape != () or arrays["info"].dtype.kind != "U":
                raise bad("info", "a JSON text scalar")
            try:
                info = json.loads(str(arrays["info"]))
            except json.JSONDecodeError as exc:
                raise ResultFileError(f"{where}: key 'info' is not valid JSON ({exc})") from exc
            if not isinstance(info, dict):
                raise bad("info", "a JSON object")
        state = {k[len("state_") :]: v for k, v in arrays.items() if k.startswith("state_")}
        return cls(
            t=t,
            q=arrays["q"],
            dq=arrays["dq"],
            q_ref=arrays["q_ref"],
            dq_ref=arrays["dq_ref"],
            ddq_ref=arrays["ddq_ref"],
            tau=arrays["tau"],
            disturbance=arrays["disturbance"],
            controller_time=arrays["controller_time"],
            signals=signals,
            sample_time=float(arrays["sample_time"]),
            completed=bool(arrays["completed"]),
            info=info,
            controller_state=state,
        )
