"""Worker processes never outlive the command, however it ends, and Ctrl-C or SIGTERM end it
with one line.

Every test starts a real command in a new session with a tag in its environment, which every
descendant inherits; the processes left are found by that tag in /proc, so that a worker
re-parented to init after its parent died is found too.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from armcontrol._io import MARKER
from armcontrol.experiments.tasks import WorkerPool

pytestmark = pytest.mark.skipif(
    not Path("/proc/self/environ").exists(), reason="finds processes through /proc"
)

TAG = "ARMCONTROL_TEST_PROCESS_TAG"
#: How long the processes may take to end after their command has ended (s).
GRACE = 5.0
#: How long a command may take to start its workers on a busy machine (s).
START = 180.0


def _tagged(tag: str) -> list[int]:
    """Processes alive (not zombies) whose environment holds ``TAG=tag``."""
    needle = f"{TAG}={tag}".encode()
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as fh:
                environ = fh.read().split(b"\0")
            with open(f"/proc/{entry}/stat") as fh:
                state = fh.read().rsplit(")", 1)[1].split()[0]
        except OSError:  # ended meanwhile
            continue
        if needle in environ and state not in ("Z", "X"):
            found.append(int(entry))
    return found


def _wait(condition: Callable[[], bool], timeout: float) -> float:
    """Seconds until ``condition()`` held; fails after ``timeout``."""
    t0 = time.monotonic()
    while not condition():
        if time.monotonic() - t0 > timeout:
            pytest.fail(f"not within {timeout:g} s")
        time.sleep(0.05)
    return time.monotonic() - t0


@pytest.fixture
def tag() -> Iterator[str]:
    """A fresh tag; whatever still carries it at the end is killed (it was started here)."""
    value = uuid.uuid4().hex
    yield value
    for pid in _tagged(value):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _start(tag: str, args: list[str], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, *args],
        cwd=cwd,
        env={**os.environ, TAG: tag},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a command typed in a terminal
    )


def _end(proc: subprocess.Popen[str], tag: str) -> tuple[int, str, float]:
    """Wait for the command; returns its exit status, its stderr and how long its
    descendants took to end after it did."""
    code = proc.wait(timeout=60)
    lag = _wait(lambda: not _tagged(tag), GRACE)
    assert proc.stderr is not None
    return code, proc.stderr.read(), lag


@pytest.mark.parametrize(
    ("how", "status", "words"),
    [
        ("ctrl-c", 130, "interrupted by SIGINT"),
        ("SIGTERM", 143, "stopped by SIGTERM"),
        ("SIGKILL", -signal.SIGKILL, None),
    ],
)
def test_reproduce_leaves_no_process_behind(
    tmp_path: Path, tag: str, how: str, status: int, words: str | None
) -> None:
    out = tmp_path / "out"
    proc = _start(
        tag,
        ["-m", "armcontrol.cli", "reproduce", "--out", str(out), "--jobs", "2", "--no-progress"],
        tmp_path,
    )
    # the runs have started: the folder is marked, the 2 workers and the resource tracker live
    _wait(lambda: (out / MARKER).exists() and len(_tagged(tag)) >= 4, START)
    time.sleep(1.0)
    if how == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)  # a terminal sends it to the whole group
    else:
        os.kill(proc.pid, getattr(signal, how))  # as `timeout`, a scheduler or `docker stop`
    code, err, _ = _end(proc, tag)
    assert code == status, err
    if words is not None:
        assert err.strip().splitlines() == [
            f"armcontrol reproduce: {words}; {out} is incomplete (marked {MARKER})"
        ]
    assert (out / MARKER).exists() and not (out / "report.md").exists()


MONTECARLO = """
[experiment]
name = "long enough to be interrupted"
robot = "puma560-3dof"
duration = 2.0
seed = 3
[reference]
start_deg = [0.0, 0.0, 0.0]
goal_deg = [10.0, 10.0, -10.0]
move_time = 1.0
[plants]
count = 400
[plants.mass_scale]
distribution = "uniform"
low = 0.8
high = 1.2
[controllers.idc]
type = "idc"
[controllers.smc]
type = "smc"
[run]
chunk_size = 4
"""


@pytest.mark.parametrize(
    ("how", "status"), [("ctrl-c", 130), ("SIGTERM", 143), ("SIGKILL", -signal.SIGKILL)]
)
def test_montecarlo_leaves_no_process_behind_and_resumes(
    tmp_path: Path, tag: str, how: str, status: int
) -> None:
    from armcontrol.experiments.montecarlo import load_montecarlo, run_study

    study = tmp_path / "mc.toml"
    study.write_text(MONTECARLO, encoding="utf-8")
    out = tmp_path / "out"
    args = ["-m", "armcontrol.cli", "montecarlo", str(study), "--out", str(out), "--jobs", "2"]
    proc = _start(tag, [*args, "--no-progress", "--no-figures"], tmp_path)
    # chunks are being written: the folder is marked and the workers live
    _wait(lambda: len(list(out.glob("chunk-*.npz"))) >= 2 and len(_tagged(tag)) >= 3, START)
    if how == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.kill(proc.pid, getattr(signal, how))
    code, err, _ = _end(proc, tag)
    assert code == status, err
    assert (out / MARKER).exists() and not (out / "report.md").exists()
    unfinished = [p for p in out.iterdir() if p.name.endswith(".tmp")]
    # no chunk file is half-written: every one loads whole
    for chunk in out.glob("chunk-*.npz"):
        with np.load(chunk) as data:
            assert all(data[k].size >= 0 for k in data.files)
    if how != "SIGKILL":
        assert not unfinished  # the write in progress was cleaned up
        return
    # a kill in the middle of a write leaves at most its hidden temporary file
    assert all(p.name.startswith(".") for p in unfinished)
    # resuming gives the numbers of an uninterrupted run, without redoing finished chunks
    defn = load_montecarlo(study)
    kept = len(list(out.glob("chunk-*.npz")))
    resumed = run_study(defn, out, jobs=1, count=40, chunk_size=4, resume=True)
    fresh = run_study(defn, tmp_path / "fresh", jobs=1, count=40, chunk_size=4)
    assert resumed.chunks_loaded >= min(kept, 1)
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]  # resume removed them
    for key in defn.controllers:
        for m, v in fresh.metrics[key].items():
            assert np.array_equal(v, resumed.metrics[key][m]), (key, m)


SLOW_START = """
import sys, time
import armcontrol  # first thing: a worker ties itself to its parent
from armcontrol.experiments.tasks import start_workers

if __name__ == "__main__":
    pool = start_workers(2)
    print("started", flush=True)
    time.sleep(120)
else:  # a worker importing this file as its main module: a start-up that takes minutes
    time.sleep(120)
"""


def test_workers_die_with_their_parent_while_they_start(tmp_path: Path, tag: str) -> None:
    """Killed while its workers are still importing (before the pool's initializer could run
    in them), the parent leaves none behind."""
    script = tmp_path / "slow_start.py"
    script.write_text(SLOW_START, encoding="utf-8")
    proc = _start(tag, [str(script)], tmp_path)
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "started"
    _wait(lambda: len(_tagged(tag)) >= 4, START)
    time.sleep(1.0)
    os.kill(proc.pid, signal.SIGKILL)
    code, _, _ = _end(proc, tag)
    assert code == -signal.SIGKILL


WATCHDOG_ONLY = """
import os, threading, time
from armcontrol.experiments.tasks import WorkerPool

def nap(i):
    os.write(1, b"napping\\n")  # one write: the two workers' lines cannot interleave
    time.sleep(120)

def start(made):
    made["pool"] = WorkerPool(2)
    made["futures"] = [made["pool"].submit(nap, i) for i in range(2)]  # spawned here

if __name__ == "__main__":
    # spawned by a thread that then ends: no Linux death signal, the watchdog alone acts
    made = {}
    t = threading.Thread(target=start, args=(made,))
    t.start()
    t.join()
    time.sleep(120)
"""


def test_the_watchdog_alone_ends_the_workers(tmp_path: Path, tag: str) -> None:
    script = tmp_path / "watchdog_only.py"
    script.write_text(WATCHDOG_ONLY, encoding="utf-8")
    proc = _start(tag, [str(script)], tmp_path)
    assert proc.stdout is not None
    # both workers run a task after the thread that started them has ended
    assert [proc.stdout.readline().strip() for _ in range(2)] == ["napping"] * 2
    os.kill(proc.pid, signal.SIGKILL)
    code, _, _ = _end(proc, tag)
    assert code == -signal.SIGKILL


def _touch_and_nap(path: str) -> None:
    Path(path).touch()
    time.sleep(120)


def test_an_error_in_the_pool_block_stops_running_workers_at_once(tmp_path: Path) -> None:
    import multiprocessing

    flags = [tmp_path / f"running-{i}" for i in range(2)]
    with pytest.raises(RuntimeError, match="stop"), WorkerPool(2) as pool:
        futures = [pool.submit(_touch_and_nap, str(f)) for f in flags]
        _wait(lambda: all(f.exists() for f in flags), START)  # both tasks are running
        t0 = time.monotonic()
        raise RuntimeError("stop")
    assert time.monotonic() - t0 < GRACE  # not after the 120 s tasks
    assert not multiprocessing.active_children()
    assert all(f.done() for f in futures)


def _nap(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_a_released_pool_finishes_its_work_and_the_block_waits_for_its_workers() -> None:
    import multiprocessing

    with WorkerPool(2) as pool:
        futures = [pool.submit(_nap, 0.5) for _ in range(2)]
        pool.release()  # no more work: the workers end once theirs is done
        with pytest.raises(RuntimeError):
            pool.submit(_nap, 0.0)
    assert [f.result() for f in futures] == [0.5, 0.5]
    assert not multiprocessing.active_children()


def test_an_error_after_release_still_stops_running_workers_at_once(tmp_path: Path) -> None:
    import multiprocessing

    flags = [tmp_path / f"running-{i}" for i in range(2)]
    with pytest.raises(RuntimeError, match="stop"), WorkerPool(2) as pool:
        futures = [pool.submit(_touch_and_nap, str(f)) for f in flags]
        _wait(lambda: all(f.exists() for f in flags), START)
        pool.release()
        t0 = time.monotonic()
        raise RuntimeError("stop")
    assert time.monotonic() - t0 < GRACE
    assert not multiprocessing.active_children()
    assert all(f.done() for f in futures)
