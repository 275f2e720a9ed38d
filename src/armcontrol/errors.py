"""Typed exceptions of armcontrol.

Every validation error is a subclass of a builtin exception, so ``except ValueError`` keeps
working for callers that do not know this package.
"""

from __future__ import annotations

from typing import Any


class ArmControlError(Exception):
    """Base class of all armcontrol errors."""


class InvalidParameterError(ArmControlError, ValueError):
    """A parameter has the wrong shape, sign, type or value.

    The message always names the parameter and says what was expected.
    """


class ModelError(ArmControlError, ValueError):
    """A robot description (DH table, URDF, inertials) is unusable; names the link or joint."""


class ExperimentFileError(ArmControlError, ValueError):
    """An experiment definition file has an unknown or invalid key; names the key and file."""


class SimulationError(ArmControlError, RuntimeError):
    """A closed-loop simulation failed.

    Attributes
    ----------
    time : float
        Simulation time (s) at which the failure was detected.
    joint : int or None
        Index (0-based) of the first offending joint, if one is identifiable.
    result : object
        The :class:`~armcontrol.simulation.SimulationResult` logged up to the failure, so that
        nothing that was computed is lost.
    """

    def __init__(self, message: str, *, time: float, joint: int | None, result: Any) -> None:
        super().__init__(message)
        self.time = time
        self.joint = joint
        self.result = result


class DependencyNotInstalled(ArmControlError, ImportError):
    """An optional dependency is missing; the message says which extra installs it."""


class ResultFileError(ArmControlError, ValueError):
    """A file that is not a saved :class:`~armcontrol.simulation.SimulationResult`; names the
    file and the missing or malformed key."""


class SignalNotLoggedError(ArmControlError, LookupError):
    """A result was asked for a signal its controller did not log; names the logged ones."""


class OutputError(ArmControlError, OSError):
    """A result file or folder cannot be written; the message names the file or folder and why.

    Attributes
    ----------
    path : str or None
        The file or folder.
    before_work : bool
        True when found while checking the output folder, before anything was computed.
    """

    def __init__(self, message: str, *, path: str | None = None, before_work: bool = False) -> None:
        super().__init__(message)
        self.path = path
        self.before_work = before_work


class JointLockError(InvalidParameterError):
    """A joint lock or a tip link that does not fit the robot description.

    Attributes
    ----------
    argument : str
        ``"lock_joints"`` or ``"tip_link"``: which argument is wrong.
    joint : str or None
        The entry of ``lock_joints`` concerned, if one is.
    """

    def __init__(self, message: str, *, argument: str, joint: str | None = None) -> None:
        super().__init__(message)
        self.argument = argument
        self.joint = joint


class ModelWarning(UserWarning):
    """A robot description holds something armcontrol ignores (meshes, joint damping, ...).

    Issued once per file, in one line that says what was ignored and why.
    """


class SizeLimitError(InvalidParameterError):
    """A requested table or fit would exceed a stated size limit.

    Raised before the work starts; the message gives the size (e.g. rules and bytes), the
    limit and the keyword that raises it, and what to change instead.
    """


class InvalidTypeError(ArmControlError, TypeError):
    """An argument has the wrong type: a bool or a string where a number is expected, None
    or another object where a model, plant, controller or reference is expected.

    A wrong value of the right type (a negative gain, a wrong shape) is an
    :class:`InvalidParameterError` (a ValueError); a wrong type is this (a TypeError), as
    Python's own ``float(None)`` is. The message names the argument and the expected type.
    """


class UnknownParameterError(InvalidTypeError):
    """A keyword argument that the callable does not take; names the valid ones and the closest.

    A TypeError, like the one Python itself raises for an unexpected keyword argument.
    """


class ExperimentFileTypeError(ExperimentFileError, TypeError):
    """A key of an experiment file has a value of the wrong type (a string or a boolean where a
    number is expected, a number where a table is expected).

    Still an :class:`ExperimentFileError` (so everything wrong in a file is caught by one
    ``except``), and a TypeError as well; names the key and the file.
    """


class JointLockTypeError(JointLockError, TypeError):
    """``lock_joints`` is not a mapping of joint name to value, or a value is not a number.

    Still a :class:`JointLockError` (with its ``argument`` and ``joint``), and a TypeError.
    """
