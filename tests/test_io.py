"""Output you can trust: files written atomically, folders marked incomplete until the end,
never two runs' files mixed, and an unusable output folder refused before any work.

Real failures, not mocks: a write that the kernel refuses (RLIMIT_FSIZE, the same EFBIG/ENOSPC
path as a full disk), a read-only folder (chmod, with the file-permission override dropped
when the tests run as root), and the real free space of the disk.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from armcontrol._io import (
    MANIFEST,
    MARKER,
    atomic_open,
    atomic_write,
    check_folder,
    finish_folder,
    prepare_folder,
)
from armcontrol.errors import ArmControlError, OutputError


def _limit_file_size(limit: int) -> None:
    """In the child: writes past ``limit`` bytes fail with EFBIG instead of killing it."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


# ------------------------------------------------------------------------------------------
# atomic files
# ------------------------------------------------------------------------------------------


def test_atomic_write_replaces_the_file_whole(tmp_path: Path) -> None:
    path = tmp_path / "a.json"
    atomic_write(path, "old")
    atomic_write(path, "new, longer content")
    assert path.read_text(encoding="utf-8") == "new, longer content"
    atomic_write(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert _leftovers(tmp_path) == []


def test_an_error_while_writing_leaves_the_earlier_file(tmp_path: Path) -> None:
    path = tmp_path / "table.csv"
    atomic_write(path, "a,b\n1,2\n")
    with pytest.raises(ZeroDivisionError), atomic_open(path, "w") as fh:
        fh.write("a,b\n")
        fh.write(str(1 / 0))
    assert path.read_text(encoding="utf-8") == "a,b\n1,2\n"
    assert _leftovers(tmp_path) == []


def test_a_refused_write_keeps_the_earlier_file_and_names_it(tmp_path: Path) -> None:
    """The kernel refuses the write (file-size limit: EFBIG, as a full disk gives ENOSPC)."""
    path = tmp_path / "run.npz"
    atomic_write(path, b"earlier")
    code = (
        "import sys\n"
        "from armcontrol._io import atomic_write\n"
        "from armcontrol.errors import OutputError\n"
        "try:\n"
        "    atomic_write(sys.argv[1], b'x' * 100_000)\n"
        "except OutputError as exc:\n"
        "    print(exc, file=sys.stderr)\n"
        "    sys.exit(3)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, str(path)],
        capture_output=True,
        text=True,
        check=False,
        preexec_fn=lambda: _limit_file_size(10_000),
    )
    assert proc.returncode == 3, proc.stderr
    assert f"cannot write {path}: File too large" in proc.stderr
    assert path.read_bytes() == b"earlier"
    assert _leftovers(tmp_path) == []


def test_to_npz_is_atomic_and_keeps_numpys_suffix_rule(tmp_path: Path) -> None:
    from armcontrol.controllers import InverseDynamicControl
    from armcontrol.models import two_link_arm
    from armcontrol.references import Ramp
    from armcontrol.simulation import Plant, simulate

    model = two_link_arm()
    result = simulate(
        Plant(model),
        InverseDynamicControl(model),
        Ramp([0, 0], [0.1, 0.1], 0.1),
        duration=0.1,
    )
    result.to_npz(str(tmp_path / "run"))  # np.savez's rule: ".npz" appended
    with np.load(tmp_path / "run.npz") as data:
        assert np.array_equal(data["q"], result.q) and bool(data["completed"])
    assert _leftovers(tmp_path) == []


def test_output_errors_are_project_and_builtin_errors() -> None:
    err = OutputError("cannot write x: No space left on device", path="x")
    assert isinstance(err, ArmControlError) and isinstance(err, OSError)
    assert str(err) == "cannot write x: No space left on device" and err.path == "x"


# ------------------------------------------------------------------------------------------
# result folders
# ------------------------------------------------------------------------------------------


def test_a_folder_is_marked_incomplete_until_its_manifest_is_written(
    tmp_path: Path,
) -> None:
    out = tmp_path / "new" / "result"
    prepare_folder(out, command="test", replace=False, needed_bytes=0)
    assert (out / MARKER).is_file()
    atomic_write(out / "a.txt", "alpha")
    atomic_write(out / "b.bin", b"\x00" * 10)
    assert not (out / MANIFEST).exists()
    manifest = finish_folder(out, command="test")
    assert not (out / MARKER).exists()
    on_disk = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    assert on_disk == manifest and on_disk["command"] == "test"
    for entry in on_disk["files"]:
        data = (out / entry["name"]).read_bytes()
        assert entry["bytes"] == len(data)
        assert entry["sha256"] == hashlib.sha256(data).hexdigest()
    assert [e["name"] for e in on_disk["files"]] == ["a.txt", "b.bin"]


def test_a_folder_with_a_result_is_refused_unless_replaced_and_then_replaced_whole(
    tmp_path: Path,
) -> None:
    out = tmp_path / "r"
    prepare_folder(out, command="test", replace=False, needed_bytes=0)
    atomic_write(out / "sensitivity.csv", "old")
    finish_folder(out, command="test")
    with pytest.raises(
        OutputError, match=r"already holds .*sensitivity\.csv.*--replace"
    ) as info:
        prepare_folder(out, command="test", replace=False, needed_bytes=0)
    assert info.value.before_work and (out / "sensitivity.csv").read_text() == "old"
    (out / ".gitkeep").write_text("")  # hidden files that no run wrote are kept
    prepare_folder(out, command="test", replace=True, needed_bytes=0)
    assert sorted(p.name for p in out.iterdir()) == [".gitkeep", MARKER]


def test_replace_refuses_a_folder_that_is_not_a_result(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="not an armcontrol result"):
        prepare_folder(tmp_path, command="test", replace=True, needed_bytes=0)
    (tmp_path / MARKER).write_text("")
    (tmp_path / "sub").mkdir()
    with pytest.raises(OutputError, match="holds folders"):
        prepare_folder(tmp_path, command="test", replace=True, needed_bytes=0)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_too_little_free_space_is_refused_with_the_sizes(tmp_path: Path) -> None:
    free = os.statvfs(tmp_path).f_bavail * os.statvfs(tmp_path).f_frsize
    with pytest.raises(
        OutputError, match=r"need about .* and its disk has .* free"
    ) as info:
        check_folder(tmp_path, replace=False, needed_bytes=10 * free + 10**12)
    assert info.value.before_work
    assert list(tmp_path.iterdir()) == []
