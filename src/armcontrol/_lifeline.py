"""A worker process's tie to the process that started it, so that it never outlives it.

:class:`armcontrol.experiments.tasks.WorkerPool` starts its workers with the environment
variable ``ARMCONTROL_WORKER_OF`` set to its own process id. Importing this module (the first
thing ``import armcontrol`` does, before NumPy, Numba or Pinocchio, which a new 'spawn' worker
spends seconds importing) ties such a worker to that parent at once:

- SIGINT is ignored: Ctrl-C, which a terminal sends to the whole process group, is the
  parent's to handle, once;
- on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` asks the kernel to kill the worker when the
  parent ends, however it ends (SIGKILL included) and whatever the worker is doing (a
  compiled call that holds the GIL included);
- if the parent has already ended, the worker exits now.

:func:`watch_parent` adds the portable part, started by the pool's initializer in every
worker: a thread that waits on the parent's sentinel (a pipe the parent holds open on POSIX,
its process handle on Windows) and ends the worker when it fires, between compiled calls.

Only standard-library modules are imported here.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

__all__ = ["ENV", "tie_to_parent", "watch_parent"]

#: Set by the pool, for the processes it spawns, to its own process id.
ENV = "ARMCONTROL_WORKER_OF"

#: Linux's prctl option: the signal a process gets when its parent ends.
_PR_SET_PDEATHSIG = 1

_tied: set[int] = set()


def _death_signal() -> bool:
    """Ask the Linux kernel to SIGKILL this process when its parent ends; False elsewhere."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return bool(libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False


def tie_to_parent(parent_pid: int, *, death_signal: bool) -> None:
    """Tie this process to its parent ``parent_pid`` (once; later calls do nothing).

    Parameters
    ----------
    parent_pid : int
        The process that started this one.
    death_signal : bool
        Also ask the Linux kernel for SIGKILL when the parent ends. The kernel ties that to
        the parent *thread* that spawned this process, so it is asked only when the parent's
        main thread (which lives as long as the process) spawned it.
    """
    if parent_pid in _tied:
        return
    _tied.add(parent_pid)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if death_signal:
        _death_signal()
    if os.getppid() != parent_pid:  # it ended before the death signal was asked for
        os._exit(1)


def _watch(parent_pid: int) -> None:
    import multiprocessing

    parent = multiprocessing.parent_process()
    if parent is not None and parent.sentinel is not None:
        from multiprocessing.connection import wait

        wait([parent.sentinel])
    else:  # not started by multiprocessing: poll
        while os.getppid() == parent_pid:
            time.sleep(0.25)
    os._exit(1)


def watch_parent(parent_pid: int) -> None:
    """Start a daemon thread that ends this process as soon as ``parent_pid`` has ended.

    Parameters
    ----------
    parent_pid : int
        The process that started this one.
    """
    threading.Thread(target=_watch, args=(parent_pid,), daemon=True, name="parent-watch").start()


def _from_environment() -> None:
    value = os.environ.pop(ENV, None)  # popped: not inherited by this worker's own children
    if value is not None and value.isdigit():
        tie_to_parent(int(value), death_signal=True)


_from_environment()
