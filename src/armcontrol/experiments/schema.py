"""The schema layer of every study's file: reading a TOML (or YAML) file, its tables with key
checks, and the converters of their values.

A study's parser walks its file with a :class:`Table` per table: :meth:`Table.get` reads a key
through a converter (:func:`number`, :func:`positive`, :func:`one_of`, ...), every key read is
remembered, and :meth:`Table.finish` rejects the rest. A converter raises a plain
``TypeError`` (wrong type) or ``ValueError`` (wrong value) with what was expected; the table
turns it into an :class:`~armcontrol.errors.ExperimentFileTypeError` or
:class:`~armcontrol.errors.ExperimentFileError` that names the file and the dotted key
(``file.toml: key 'controllers.aidlc.tune.gamma.high': must be > low (1), got 0.5``), with the
close misspelling of a missing or unknown key. The checks that need several keys, the robot
or the controllers are the study's own; :func:`file_error` gives their errors the same form.
"""

from __future__ import annotations

import difflib
import inspect
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import DependencyNotInstalled, ExperimentFileError, ExperimentFileTypeError

__all__ = [
    "Table",
    "boolean",
    "bounded_integer",
    "choices",
    "constructor_parameters",
    "file_error",
    "fraction",
    "gain_vector",
    "integer",
    "nonneg",
    "number",
    "numbers",
    "one_of",
    "plain",
    "positive",
    "positives",
    "read_file",
    "string",
    "strings",
    "suggest",
    "type_error",
    "unit_width",
]

#: A converter: the file's value in, the checked value out; raises TypeError or ValueError.
Converter = Callable[[Any], Any]

_MISSING: Any = object()


# ------------------------------------------------------------------------------------------
# errors
# ------------------------------------------------------------------------------------------


def file_error(
    source: str, key: str, message: str, *, wrong_type: bool = False
) -> ExperimentFileError:
    """The error of key ``key`` of file ``source``: ``"{source}: key '{key}': {message}"``.

    Parameters
    ----------
    source : str
        The file's name (or ``"<memory>"``).
    key : str
        The dotted key (``"scenarios[0].plant"``).
    message : str
        What is wrong and what was expected.
    wrong_type : bool
        The value has the wrong type: return an
        :class:`~armcontrol.errors.ExperimentFileTypeError` (also a TypeError).
    """
    cls = ExperimentFileTypeError if wrong_type else ExperimentFileError
    return cls(f"{source}: key '{key}': {message}")


def type_error(exc: ExperimentFileError) -> ExperimentFileTypeError:
    """The same error, as the subclass that is also a TypeError.

    Parameters
    ----------
    exc : ExperimentFileError
        An error of a key whose value turns out to have the wrong type.
    """
    return ExperimentFileTypeError(str(exc))


def suggest(name: str, known: Sequence[str]) -> str:
    """The hint of an unknown name: the close match among ``known``, if any, and all of them.

    Parameters
    ----------
    name : str
        The name the file has.
    known : sequence of str
        The names allowed where it is.

    Returns
    -------
    str
        ``" (did you mean 'x'?); allowed here: a, b, x"``, to append to a message.
    """
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    allowed = ", ".join(known)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"{hint}; allowed here: {allowed}" if allowed else hint


# ------------------------------------------------------------------------------------------
# reading tables with key checks
# ------------------------------------------------------------------------------------------


class Table:
    """A table of the file; every key read is remembered and :meth:`finish` rejects the rest.

    Parameters
    ----------
    data : mapping
        The table's keys and values, as parsed; anything else is refused as a wrong type.
    path : str
        The table's dotted key in the file (``""`` for the top level, ``"tuning.scenario"``,
        ``"scenarios[2]"``).
    source : str
        The file's name, which every error starts with.

    Attributes
    ----------
    path : str
        As given.
    source : str
        As given.
    data : dict
        The table's keys and values (a copy).
    """

    def __init__(self, data: Any, path: str, source: str) -> None:
        self.path = path
        self.source = source
        if not isinstance(data, Mapping):
            raise self.error_at(
                path, f"must be a table, got {type(data).__name__}", wrong_type=True
            )
        self.data: dict[str, Any] = dict(data)
        self._used: set[str] = set()

    def key(self, name: str) -> str:
        """The dotted key of ``name`` in this table.

        Parameters
        ----------
        name : str
            A key of the table.
        """
        return f"{self.path}.{name}" if self.path else name

    def error_at(
        self, dotted: str, message: str, *, wrong_type: bool = False
    ) -> ExperimentFileError:
        """The error of any key of the file (see :func:`file_error`).

        Parameters
        ----------
        dotted : str
            The full dotted key.
        message : str
            What is wrong and what was expected.
        wrong_type : bool
            Return the TypeError subclass.
        """
        return file_error(self.source, dotted, message, wrong_type=wrong_type)

    def error(self, name: str, message: str, *, wrong_type: bool = False) -> ExperimentFileError:
        """The error of key ``name`` of this table.

        Parameters
        ----------
        name : str
            A key of the table.
        message : str
            What is wrong and what was expected.
        wrong_type : bool
            Return the TypeError subclass.
        """
        return self.error_at(self.key(name), message, wrong_type=wrong_type)

    def has(self, name: str) -> bool:
        """Whether the table has key ``name`` (it is not marked as read).

        Parameters
        ----------
        name : str
            A key.
        """
        return name in self.data

    def get(self, name: str, conv: Converter, default: Any = _MISSING) -> Any:
        """The value of key ``name``, through ``conv``; ``default`` if absent.

        Parameters
        ----------
        name : str
            The key.
        conv : callable
            The converter (one of this module's, or a study's own); its TypeError or
            ValueError becomes the file's error naming the key.
        default : any, optional
            The value when the key is absent (not converted); without it the key is required.

        Raises
        ------
        ExperimentFileError
            The key is missing (with a close misspelling the table has) or its value is
            invalid; an :class:`~armcontrol.errors.ExperimentFileTypeError` for a wrong type.
        """
        self._used.add(name)
        if name not in self.data:
            if default is _MISSING:
                raise self.error(name, "is required" + self._misspelt(name))
            return default
        try:
            return conv(self.data[name])
        except ExperimentFileError:
            raise
        except (TypeError, ValueError) as exc:
            raise self.error(name, str(exc), wrong_type=isinstance(exc, TypeError)) from None

    def _misspelt(self, name: str) -> str:
        """A hint naming a present key that looks like a misspelling of ``name``."""
        close = difflib.get_close_matches(
            name, [k for k in self.data if k not in self._used], n=1, cutoff=0.6
        )
        return f" (the table has '{self.key(close[0])}': misspelt?)" if close else ""

    def table(self, name: str) -> Table:
        """The sub-table ``name`` (``[path.name]``), which must be present.

        Parameters
        ----------
        name : str
            The key.
        """
        table = self.optional_table(name)
        if table is None:
            raise self.error(name, "is required (a table)" + self._misspelt(name))
        return table

    def optional_table(self, name: str) -> Table | None:
        """The sub-table ``name`` (``[path.name]``), or None when it is absent.

        Parameters
        ----------
        name : str
            The key.
        """
        self._used.add(name)
        if name not in self.data:
            return None
        return Table(self.data[name], self.key(name), self.source)

    def tables(self, name: str) -> list[Table]:
        """The array of tables ``[[name]]``, at least one.

        Parameters
        ----------
        name : str
            The key.
        """
        self._used.add(name)
        raw = self.data.get(name)
        if not isinstance(raw, list) or not raw:
            raise self.error(
                name,
                "is required (an array of tables, [[" + self.key(name) + "]])",
                wrong_type=name in self.data and not isinstance(raw, list),
            )
        return [Table(item, f"{self.key(name)}[{i}]", self.source) for i, item in enumerate(raw)]

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        """The value of key ``name`` as parsed, unchecked; ``default`` if absent.

        Parameters
        ----------
        name : str
            The key.
        default : any, optional
            The value when the key is absent; without it the key is required.
        """
        self._used.add(name)
        if name not in self.data:
            if default is _MISSING:
                raise self.error(name, "is required")
            return default
        return self.data[name]

    def finish(self) -> None:
        """Refuse the first key (in sorted order) that was never read, with the close match
        among those that were."""
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            name = unknown[0]
            raise self.error(name, "unknown key" + suggest(name, sorted(self._used)))


# ------------------------------------------------------------------------------------------
# converters: each takes the file's value and returns the checked one, or raises TypeError
# (wrong type) or ValueError (wrong value) saying what was expected
# ------------------------------------------------------------------------------------------


def number(value: Any) -> float:
    """A finite number (an int or a float, not a bool), as a float.

    Parameters
    ----------
    value : any
        The file's value.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"must be finite, got {value!r}")
    return x


def positive(value: Any) -> float:
    """A finite number > 0.

    Parameters
    ----------
    value : any
        The file's value.
    """
    x = number(value)
    if x <= 0:
        raise ValueError(f"must be > 0, got {value!r}")
    return x


def nonneg(value: Any) -> float:
    """A finite number >= 0.

    Parameters
    ----------
    value : any
        The file's value.
    """
    x = number(value)
    if x < 0:
        raise ValueError(f"must be >= 0, got {value!r}")
    return x


def fraction(value: Any) -> float:
    """A number in the open interval (0, 1).

    Parameters
    ----------
    value : any
        The file's value.
    """
    x = number(value)
    if not 0 < x < 1:
        raise ValueError(f"must lie in (0, 1), got {value!r}")
    return x


def unit_width(value: Any) -> float:
    """A number in (0, 1] (a width in unit coordinates).

    Parameters
    ----------
    value : any
        The file's value.
    """
    x = number(value)
    if not 0 < x <= 1:
        raise ValueError(f"must lie in (0, 1], got {value!r}")
    return x


def integer(minimum: int) -> Converter:
    """The converter of an integer (not a bool) >= ``minimum``.

    Parameters
    ----------
    minimum : int
        The smallest value allowed.
    """

    def conv(value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"must be an integer, got {value!r}")
        if value < minimum:
            raise ValueError(f"must be an integer >= {minimum}, got {value!r}")
        return int(value)

    return conv


def bounded_integer(low: int, high: int) -> Converter:
    """The converter of an integer in ``low``..``high`` (both included).

    Parameters
    ----------
    low, high : int
        The smallest and the largest value allowed.
    """
    base = integer(low)

    def conv(value: Any) -> int:
        x = int(base(value))
        if x > high:
            raise ValueError(f"must be an integer <= {high}, got {value!r}")
        return x

    return conv


def boolean(value: Any) -> bool:
    """``true`` or ``false``.

    Parameters
    ----------
    value : any
        The file's value.
    """
    if not isinstance(value, bool):
        raise TypeError(f"must be true or false, got {value!r}")
    return value


def string(value: Any) -> str:
    """A non-empty string.

    Parameters
    ----------
    value : any
        The file's value.
    """
    if not isinstance(value, str) or not value:
        raise TypeError(f"must be a non-empty string, got {value!r}")
    return value


def one_of(allowed: Sequence[str]) -> Converter:
    """The converter of one of the strings ``allowed``.

    Parameters
    ----------
    allowed : sequence of str
        The values allowed, in the order the error lists them.
    """

    def conv(value: Any) -> str:
        if value not in allowed:
            raise ValueError(f"must be one of {list(allowed)}, got {value!r}")
        return str(value)

    return conv


def numbers(value: Any) -> tuple[float, ...]:
    """A non-empty list of finite numbers.

    Parameters
    ----------
    value : any
        The file's value.
    """
    if not isinstance(value, list) or not value:
        raise TypeError(f"must be a non-empty list of numbers, got {value!r}")
    return tuple(number(v) for v in value)


def positives(value: Any) -> tuple[float, ...]:
    """A non-empty list of numbers > 0.

    Parameters
    ----------
    value : any
        The file's value.
    """
    out = numbers(value)
    if any(v <= 0 for v in out):
        raise ValueError(f"must all be > 0, got {value!r}")
    return out


def gain_vector(value: Any) -> tuple[float, ...]:
    """A number > 0 or a list of them (broadcast to the joints by the study's checks).

    Parameters
    ----------
    value : any
        The file's value.
    """
    if isinstance(value, list):
        return positives(value)
    return (positive(value),)


def strings(value: Any) -> tuple[str, ...]:
    """A non-empty list of non-empty strings.

    Parameters
    ----------
    value : any
        The file's value.
    """
    if not isinstance(value, list) or not value:
        raise TypeError(f"must be a non-empty list of strings, got {value!r}")
    return tuple(string(v) for v in value)


def choices(value: Any) -> tuple[Any, ...]:
    """A non-empty list of any values (as plain data, see :func:`plain`).

    Parameters
    ----------
    value : any
        The file's value.
    """
    if not isinstance(value, list) or not value:
        raise TypeError(f"must be a non-empty list, got {value!r}")
    return tuple(plain(v) for v in value)


def plain(value: Any) -> Any:
    """A TOML (or YAML) value as plain Python data: tables as dicts, arrays as lists.

    Parameters
    ----------
    value : any
        The file's value.
    """
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [plain(v) for v in value]
    return value


# ------------------------------------------------------------------------------------------
# files and constructors
# ------------------------------------------------------------------------------------------


def read_file(path: Path) -> tuple[dict[str, Any], str]:
    """Read a study's file: ``.toml``, or ``.yaml``/``.yml`` when PyYAML is installed.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    data : dict
        The parsed document (its top level is a table).
    text : str
        The file's text (kept with the results, and to fingerprint finished work).

    Raises
    ------
    ExperimentFileError
        The file cannot be read, is not valid TOML/YAML, or has another suffix.
    DependencyNotInstalled
        A YAML file without PyYAML.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ExperimentFileError(f"{path}: cannot read the experiment file: {exc}") from None
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        try:
            import yaml  # type: ignore[import-untyped]
        except ImportError:
            raise DependencyNotInstalled(
                f"{path}: reading a YAML experiment needs PyYAML (pip install pyyaml); "
                "or write the experiment in TOML"
            ) from None
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ExperimentFileError(f"{path}: not valid YAML: {exc}") from None
        if not isinstance(data, dict):
            raise ExperimentFileTypeError(f"{path}: the top level must be a mapping")
        return data, text
    if suffix != ".toml":
        raise ExperimentFileError(f"{path}: experiment files are .toml (or .yaml with PyYAML)")
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise ExperimentFileError(f"{path}: not valid TOML: {exc}") from None


def constructor_parameters(cls: type) -> list[str]:
    """Keyword parameters of a controller's (or estimator's) constructor, without ``model``
    (read with :func:`inspect.signature`), to check a file's parameter names against.

    Parameters
    ----------
    cls : type
        A controller class of :data:`~armcontrol.controllers.CONTROLLERS`, or an estimator.
    """
    sig = inspect.signature(cls.__init__)  # type: ignore[misc]
    return [
        name
        for name, p in sig.parameters.items()
        if name not in ("self", "model")
        and p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    ]
