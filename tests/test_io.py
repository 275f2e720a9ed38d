"""Output you can trust: files written atomically, folders marked incomplete until the end,
never two runs' files mixed, and an unusable output folder refused before any work.

Real failures, not mocks: a write that the kernel refuses (RLIMIT_FSIZE, the same EFBIG/ENOSPC
path as a full disk), a read-only folder (chmod, with the file-permission override dropped
when the tests run as root), and the real free space of the disk.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from armcontrol import cli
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

SIMULATE = [
    "simulate",
    "--robot",
    "two-link",
    "--duration",
    "0.2",
    "--move-time",
    "0.1",
    "--no-progress",
]


def _run_cli(args: list[str], **kwargs: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "armcontrol.cli", *args],
        capture_output=True,
        text=True,
        check=False,
        **kwargs,  # type: ignore[call-overload]
    )


def _limit_file_size(limit: int) -> None:
    """In the child: writes past ``limit`` bytes fail with EFBIG instead of killing it."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def _without_permission_override() -> None:
    """In a child of root: drop the capabilities that ignore file permissions."""
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        for cap in (1, 2, 3):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER
            if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
                raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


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
        Plant(model), InverseDynamicControl(model), Ramp([0, 0], [0.1, 0.1], 0.1), duration=0.1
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


def test_a_folder_is_marked_incomplete_until_its_manifest_is_written(tmp_path: Path) -> None:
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
    with pytest.raises(OutputError, match=r"already holds .*sensitivity\.csv.*--replace") as info:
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
    with pytest.raises(OutputError, match=r"need about .* and its disk has .* free") as info:
        check_folder(tmp_path, replace=False, needed_bytes=10 * free + 10**12)
    assert info.value.before_work
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------------
# the commands
# ------------------------------------------------------------------------------------------


def test_simulate_refuses_an_earlier_result_and_replace_removes_its_files(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert cli.main([*SIMULATE, "--out", str(out), "--plot"]) == 0
    assert (out / "tracking.png").is_file() and not (out / MARKER).exists()
    before = (out / "run.npz").read_bytes()
    assert cli.main([*SIMULATE, "--out", str(out)]) == 2
    assert (out / "run.npz").read_bytes() == before and (out / "tracking.png").is_file()
    assert cli.main([*SIMULATE, "--out", str(out), "--replace", "--seed", "3"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["manifest.json", "metrics.json", "run.npz", "settings.json"]  # no figures
    listed = [e["name"] for e in json.loads((out / MANIFEST).read_text())["files"]]
    assert listed == ["metrics.json", "run.npz", "settings.json"]
    assert json.loads((out / "settings.json").read_text())["seed"] == 3


def test_simulate_checks_the_free_space_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "huge"
    # 1e12 samples: the check must come before the run, which would never end
    assert cli.main([*SIMULATE[:3], "--duration", "1e9", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "need about" in err and "TB" in err
    assert list(out.iterdir()) == []


def test_a_failed_write_names_the_file_and_leaves_the_folder_marked(tmp_path: Path) -> None:
    out = tmp_path / "run"
    # run.npz of 2 s on the two-link arm is about 250 kB: past the limit; the JSON files are not
    proc = _run_cli(
        [*SIMULATE[:3], "--duration", "2", "--out", str(out), "--no-progress"],
        preexec_fn=lambda: _limit_file_size(100_000),
    )
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == [f"armcontrol simulate: error: cannot write {out / 'run.npz'}: File too large"]
    assert sorted(p.name for p in out.iterdir()) == [MARKER]  # no truncated file, no temporary


@pytest.fixture
def read_only_folder() -> Iterator[Path]:
    """A folder that its owner cannot write (outside pytest's 0700 base; removed after)."""
    with tempfile.TemporaryDirectory() as base:
        folder = Path(base) / "read-only"
        folder.mkdir()
        folder.chmod(0o555)
        try:
            yield folder
        finally:
            folder.chmod(0o755)


@pytest.mark.parametrize("command", ["simulate", "reproduce"])
def test_an_unwritable_out_is_refused_before_any_work(read_only_folder: Path, command: str) -> None:
    args = SIMULATE if command == "simulate" else ["reproduce", "--jobs", "1", "--no-progress"]
    proc = _run_cli(
        [*args, "--out", str(read_only_folder)], preexec_fn=_without_permission_override
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"armcontrol {command}: error: --out: output folder {read_only_folder}: cannot be "
        "written: Permission denied"
    ]
    assert list(read_only_folder.iterdir()) == []


def test_reproduce_checks_its_folder_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert cli.main([*SIMULATE, "--out", str(out)]) == 0  # another command's result
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    reproduce = ["reproduce", "--out", str(out), "--jobs", "1", "--no-progress"]
    assert cli.main(reproduce) == 2
    assert "already holds" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # --replace reaches the folder check: a folder that is not a result is still refused
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    assert cli.main([*reproduce[:2], str(mine), *reproduce[3:], "--replace"]) == 2
    assert "not an armcontrol result" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
