"""The gains file: a controller's parameters as TOML, written by ``armcontrol tune`` and read
by ``armcontrol simulate --gains``, by experiment files (``gains = "FILE"`` in a
``[controllers.NAME]`` table) and by Python (:func:`read_gains`).

The file::

    controller = "aidlc"                  # a name of armcontrol.controllers.CONTROLLERS
    robot = "ur5"                         # what the gains were made for (information)

    [params]                              # constructor parameters: numbers, per-joint lists,
    lam = [12.0, 12.0, 12.0]              # strings, nested lists (ranges)
    ...

    [tuning]                              # how they were found (information, not read back)
    ...

Only ``controller`` and ``[params]`` are read back; every other key is kept for the reader of
the file. The parameters are checked against the controller's constructor when the
controller is built, with the file named in the message.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .._io import atomic_write
from ..controllers import CONTROLLERS
from ..errors import ExperimentFileError, ExperimentFileTypeError

__all__ = ["GainsFile", "read_gains", "write_gains"]


class GainsFile:
    """What a gains file holds: the controller's registry name, its parameters and the
    information tables (``robot``, ``[tuning]``, ...).

    Parameters
    ----------
    controller : str
        A name of :data:`armcontrol.controllers.CONTROLLERS` (the file's ``controller``).
    params : mapping
        The constructor parameters (the file's ``[params]``), kept as a dict.
    info : mapping
        Every other top-level key and table of the file, kept as a dict.
    """

    def __init__(self, controller: str, params: Mapping[str, Any], info: Mapping[str, Any]):
        self.controller = controller
        self.params = dict(params)
        self.info = dict(info)

    def __repr__(self) -> str:
        return f"GainsFile({self.controller!r}, params={sorted(self.params)})"


def _toml_value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if hasattr(value, "tolist"):  # NumPy arrays and scalars
        return _toml_value(value.tolist(), where)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v, where) for v in value) + "]"
    if isinstance(value, Mapping):
        items = ", ".join(f"{k} = {_toml_value(v, f'{where}.{k}')}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    raise ExperimentFileTypeError(
        f"{where}: a gains file holds numbers, strings and lists, got {type(value).__name__}"
    )


def write_gains(
    path: str | os.PathLike[str],
    controller: str,
    params: Mapping[str, Any],
    *,
    info: Mapping[str, Any] | None = None,
    comment: str = "",
) -> Path:
    """Write a gains file atomically.

    Parameters
    ----------
    path : path-like
        The file (``.toml``).
    controller : str
        A name of :data:`armcontrol.controllers.CONTROLLERS`.
    params : dict
        Constructor parameters (NumPy arrays become lists).
    info : dict, optional
        Top-level keys and tables kept as information (e.g. ``robot``, ``tuning``).
    comment : str
        Lines written at the top as ``#`` comments.

    Returns
    -------
    Path
    """
    if controller not in CONTROLLERS:
        raise ExperimentFileError(
            f"controller must be one of {sorted(CONTROLLERS)}, got {controller!r}"
        )
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    lines.append(f"controller = {_toml_value(controller, 'controller')}")
    tables = {}
    for key, value in (info or {}).items():
        if isinstance(value, Mapping):
            tables[key] = value
        else:
            lines.append(f"{key} = {_toml_value(value, key)}")
    for name, table in (("params", params), *tables.items()):
        lines.append("")
        lines.append(f"[{name}]")
        for key, value in table.items():
            lines.append(f"{key} = {_toml_value(value, f'{name}.{key}')}")
    out = Path(path)
    atomic_write(out, "\n".join(lines) + "\n")
    return out


def read_gains(path: str | os.PathLike[str]) -> GainsFile:
    """Read a gains file (see the module docstring).

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    GainsFile

    Raises
    ------
    ExperimentFileError
        For an unreadable file, invalid TOML, or a missing or invalid ``controller`` or
        ``[params]``; the message names the file and the key.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ExperimentFileError(f"{p}: cannot read the gains file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ExperimentFileError(f"{p}: not a valid TOML gains file: {exc}") from None
    controller = data.get("controller")
    if not isinstance(controller, str):
        raise ExperimentFileTypeError(
            f"{p}: key 'controller': expected a controller name (string), got {controller!r}"
        )
    if controller not in CONTROLLERS:
        raise ExperimentFileError(
            f"{p}: key 'controller': expected one of {sorted(CONTROLLERS)}, got {controller!r}"
        )
    params = data.get("params")
    if not isinstance(params, dict):
        raise ExperimentFileTypeError(
            f"{p}: key 'params': expected a table of the controller's parameters"
        )
    info = {k: v for k, v in data.items() if k not in ("controller", "params")}
    return GainsFile(controller, params, info)
