"""Writing results: every file atomically, and output folders that say whether they are complete.

Every file the package writes goes through :func:`atomic_open` (or :func:`atomic_write`): the
bytes go to a temporary file in the same folder, which is flushed to the disk and then renamed
over the target with :func:`os.replace`. A reader, a crash, a full disk or a killed process
therefore sees the previous file or the new one, never a truncated one. A failed write removes
its temporary file and raises :class:`~armcontrol.errors.OutputError` naming the target.

An output folder (``armcontrol simulate`` and ``reproduce``) has a life of its own:

- :func:`check_folder`, before any work, creates it, proves it writable, refuses one that
  holds another result unless asked to replace it, and checks that its disk has room for a
  rough estimate of the results;
- :func:`prepare_folder`, just before the first file, checks again, writes the marker file
  ``INCOMPLETE`` and then removes the earlier result's files (never anything else);
- the run writes its files;
- :func:`finish_folder` writes ``manifest.json`` (every file with its size and SHA-256) and
  only then removes the marker. A folder holding ``INCOMPLETE`` is therefore one whose run is
  still going, was interrupted or failed; a folder with a manifest and no marker is complete.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO, Any
from xml.sax.saxutils import escape

from .errors import InvalidParameterError, OutputError

__all__ = [
    "MANIFEST",
    "MARKER",
    "atomic_open",
    "atomic_write",
    "check_folder",
    "finish_folder",
    "format_size",
    "prepare_folder",
]

#: Present while a folder's run is going or after it was interrupted or failed.
MARKER = "INCOMPLETE"
#: Written last: the files of a complete result.
MANIFEST = "manifest.json"

# ".<name>.<8 hex digits>.tmp": hidden, and recognisable as a write that never finished
_TEMPORARY = re.compile(r"^\..+\.[0-9a-f]{8}\.tmp$")
# files that only a result of this package holds (older versions wrote no manifest)
_RESULT_FILES = (MARKER, MANIFEST, "run.npz", "results.json")


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


@contextmanager
def atomic_open(
    path: str | os.PathLike[str],
    mode: str = "w",
    *,
    encoding: str | None = "utf-8",
    newline: str | None = None,
) -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that it appears whole or not at all.

    Yields a file object on a temporary file beside ``path``; when the ``with`` block ends
    without an error the file is flushed to the disk and renamed to ``path`` (replacing any
    earlier file). On an error the temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : path
        The file to write.
    mode : {"w", "wb"}
        Text or binary.
    encoding : str or None
        Text encoding (ignored for ``"wb"``).
    newline : str or None
        As for :func:`open` (``""`` for the :mod:`csv` module).

    Raises
    ------
    OutputError
        The file cannot be written (permission, full disk, ...); names ``path``.
    """
    if mode not in ("w", "wb"):
        raise InvalidParameterError(f"mode must be 'w' or 'wb', got {mode!r}")
    target = Path(path)
    while True:
        tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp")
        try:
            # O_EXCL: never someone else's file; 0o666 so the umask applies as for any file
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputError(f"cannot write {target}: {_reason(exc)}", path=str(target)) from exc
    try:
        binary = mode == "wb"
        with os.fdopen(
            fd,
            mode,
            encoding=None if binary else encoding,
            newline=None if binary else newline,
        ) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"cannot write {target}: {_reason(exc)}", path=str(target)) from exc
        raise


def atomic_write(
    path: str | os.PathLike[str], data: str | bytes, *, encoding: str = "utf-8"
) -> None:
    """Write ``data`` (text or bytes) to ``path`` atomically (see :func:`atomic_open`).

    Parameters
    ----------
    path : path
        The file to write.
    data : str or bytes
        Its whole content.
    encoding : str
        Encoding of text ``data``.
    """
    if isinstance(data, bytes):
        with atomic_open(path, "wb") as fh:
            fh.write(data)
    else:
        with atomic_open(path, "w", encoding=encoding) as fh:
            fh.write(data)


def remove_unfinished(folder: str | os.PathLike[str]) -> list[str]:
    """Remove the temporary files of writes that never finished in ``folder`` (left only by a
    process killed with SIGKILL, or a power cut, in the middle of a write) and return their
    names. The files they would have replaced are whole: either the earlier version or none.

    Parameters
    ----------
    folder : path
        The folder.
    """
    removed = []
    for e in os.scandir(folder):
        if e.is_file(follow_symlinks=False) and _TEMPORARY.match(e.name):
            os.unlink(e.path)
            removed.append(e.name)
    return removed


def xml_attribute(text: str) -> str:
    """``text`` as the value of a double-quoted XML attribute (``&``, ``<``, ``>`` and ``"``
    escaped), so that any model or joint name gives well-formed URDF and MJCF."""
    return escape(str(text), {'"': "&quot;"})


def format_size(n_bytes: float) -> str:
    """``n_bytes`` as a short human-readable size (``"2.6 MB"``).

    Parameters
    ----------
    n_bytes : float
        A number of bytes.
    """
    value, unit = float(n_bytes), "B"
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(value) < 1000 or unit == "TB":
            break
        value /= 1000
    return f"{value:.0f} B" if unit == "B" else f"{value:.1f} {unit}"


def _names(names: list[str], limit: int = 4) -> str:
    shown = ", ".join(sorted(names)[:limit])
    return shown + (f", … ({len(names)} entries)" if len(names) > limit else "")


def _refusal(folder: Path, message: str) -> OutputError:
    return OutputError(f"output folder {folder}: {message}", path=str(folder), before_work=True)


def check_folder(
    path: str | os.PathLike[str], *, replace: bool, needed_bytes: int
) -> list[os.DirEntry[str]]:
    """Check, before any work, that ``path`` can receive one run's results; returns the files
    of the earlier result that :func:`prepare_folder` will remove (empty without one).

    Creates the folder (and its parents) if missing and proves it writable with a probe file.
    A folder that already holds entries is refused, unless ``replace``; then it must hold only
    the files of an earlier result (its ``manifest.json`` or ``INCOMPLETE`` marker, or an
    older version's ``run.npz`` or ``results.json``), no folders. Hidden files that are not
    unfinished writes (``.gitkeep``) are neither counted nor removed. Last, its disk must have
    ``needed_bytes`` free, counting what removing the earlier result frees.

    Parameters
    ----------
    path : path
        The output folder.
    replace : bool
        Replace an earlier result in the folder instead of refusing it.
    needed_bytes : int
        A rough estimate of the size of the results.

    Raises
    ------
    OutputError
        With ``before_work`` set: the folder cannot be created or written, holds another result
        (or, with ``replace``, something that is not one), or its disk is too full.
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise _refusal(folder, "is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        entries = list(os.scandir(folder))
    except OSError as exc:
        raise _refusal(folder, f"cannot be created or read: {_reason(exc)}") from exc
    held = [e for e in entries if not e.name.startswith(".") or _TEMPORARY.match(e.name)]
    folders = [e.name for e in held if e.is_dir(follow_symlinks=False)]
    files = [e for e in held if not e.is_dir(follow_symlinks=False)]
    if held and not replace:
        raise _refusal(
            folder,
            f"already holds {_names([e.name for e in held])}; results of two runs are never "
            "mixed: replace them (--replace; replace=True in Python) or choose another folder",
        )
    if folders:
        raise _refusal(
            folder,
            f"holds folders ({_names(folders)}), so it is not one run's result; not replacing it",
        )
    if files and not any(e.name in _RESULT_FILES for e in files):
        raise _refusal(
            folder,
            f"holds {_names([e.name for e in files])}, which is not an armcontrol result (no "
            "manifest.json, INCOMPLETE, run.npz or results.json); not replacing it",
        )
    probe = folder / f".write-probe.{secrets.token_hex(4)}.tmp"
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        os.unlink(probe)
    except OSError as exc:
        raise _refusal(folder, f"cannot be written: {_reason(exc)}") from exc
    freed = 0
    for e in files:
        with suppress(OSError):
            freed += e.stat(follow_symlinks=False).st_size
    try:
        free = shutil.disk_usage(folder).free + freed
    except OSError as exc:
        raise _refusal(folder, f"cannot read its disk's free space: {_reason(exc)}") from exc
    if free < needed_bytes:
        raise _refusal(
            folder,
            f"the results need about {format_size(needed_bytes)} and its disk has "
            f"{format_size(free)} free",
        )
    return files


def prepare_folder(
    path: str | os.PathLike[str], *, command: str, replace: bool, needed_bytes: int
) -> Path:
    """Make ``path`` ready to receive one run's results; returns it.

    Runs :func:`check_folder`, then writes the marker ``INCOMPLETE`` and only then removes the
    files of the earlier result (with ``replace``), so that nothing of an earlier run is mixed
    into the new one and an interruption from here on leaves the marker.

    Parameters
    ----------
    path : path
        The output folder.
    command : str
        What writes it (named in the marker and the manifest), e.g. ``"reproduce"``.
    replace : bool
        Replace an earlier result in the folder instead of refusing it.
    needed_bytes : int
        A rough estimate of the size of the results.

    Raises
    ------
    OutputError
        As :func:`check_folder`, or the marker cannot be written or an earlier file removed.
    """
    folder = Path(path)
    files = check_folder(folder, replace=replace, needed_bytes=needed_bytes)
    started = time.strftime("%Y-%m-%d %H:%M:%S %z")
    try:
        atomic_write(
            folder / MARKER,
            f"This folder is being written by `armcontrol {command}` (process {os.getpid()}, "
            f"started {started}).\nWhile this file exists the folder is incomplete: the run is "
            "still going, or it was interrupted or failed.\n",
        )
    except OutputError as exc:
        cause = exc.__cause__
        why = _reason(cause) if isinstance(cause, OSError) else str(exc)
        raise _refusal(folder, f"cannot be written: {why}") from exc
    for e in files:
        if e.name == MARKER:
            continue
        try:
            os.unlink(e.path)
        except OSError as exc:
            raise _refusal(
                folder, f"cannot remove {e.name} of the earlier result: {_reason(exc)}"
            ) from exc
    return folder


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def finish_folder(path: str | os.PathLike[str], *, command: str) -> dict[str, Any]:
    """Mark the folder complete: write ``manifest.json``, then remove ``INCOMPLETE``.

    The manifest lists every file of the folder (every one was written by this run, since
    :func:`prepare_folder` left it empty) with its size in bytes and SHA-256.

    Parameters
    ----------
    path : path
        The folder given to :func:`prepare_folder`.
    command : str
        What wrote it.

    Returns
    -------
    dict
        The manifest.
    """
    from . import __version__

    folder = Path(path)
    names = sorted(
        e.name
        for e in os.scandir(folder)
        if e.is_file(follow_symlinks=False)
        and not e.name.startswith(".")
        and e.name not in (MARKER, MANIFEST)
    )
    manifest = {
        "armcontrol": __version__,
        "command": command,
        "files": [
            {"name": n, "bytes": (folder / n).stat().st_size, "sha256": _sha256(folder / n)}
            for n in names
        ],
    }
    atomic_write(folder / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    try:
        os.unlink(folder / MARKER)
    except FileNotFoundError:
        pass
    except OSError as exc:
        raise OutputError(
            f"cannot remove {folder / MARKER}: {_reason(exc)}", path=str(folder / MARKER)
        ) from exc
    return manifest
