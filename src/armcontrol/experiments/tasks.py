"""The task graph of an experiment and its execution on worker processes.

A study turns its definition into :class:`Task` objects: a key, the keys it depends on, and a
``build`` function that makes its work item from the finished values of its dependencies.
:func:`run_tasks` checks the whole graph first (an unknown dependency or a cycle is refused
before any work, with the tasks named), then runs it on a pool of workers: a ready task whose
``local`` flag is set is built and finished in this process (cheap glue: picking the best
tuning point), every other task's item is sent to the ``worker`` function in a worker
process, longest critical path first (``cost`` is each task's estimated seconds). The values
do not depend on the number of workers or on the order of completion, since each task sees
only the values of its own dependencies.

The workers are a :class:`WorkerPool`, a :class:`~concurrent.futures.ProcessPoolExecutor` in
the 'spawn' context (no state inherited by forking a process that runs compiled,
multi-threaded code), started by :func:`start_workers` and warmed up at once
(:func:`warm_up`) so that their start overlaps with whatever the main process does next.
``jobs = 1`` runs everything in this process.

Workers never outlive the main process, however it ends:

- it stops them itself when it leaves the pool's ``with`` block with an error, Ctrl-C or a
  signal turned into an exception (:meth:`WorkerPool.terminate`: killed at once, not after
  their current run);
- when it dies without cleaning up (SIGKILL, a crash), each worker notices by itself. On Linux
  the kernel kills it (``prctl(PR_SET_PDEATHSIG, SIGKILL)``), even in the middle of a
  compiled call that holds the GIL; the worker asks for that as it starts, before the seconds
  it spends importing NumPy and Numba (:mod:`armcontrol._lifeline`, through an environment
  variable set while the pool spawns). Everywhere, a watchdog thread waits on the parent's
  sentinel (a pipe the parent holds open, or its process handle on Windows) and ends the
  worker when it fires, between compiled calls. A pool started from another thread than the
  main one relies on the watchdog alone (the kernel ties the death signal to the spawning
  thread, which may end first);
- workers ignore SIGINT, so that Ctrl-C (sent to the whole process group by a terminal) is
  handled once, by the main process, without a traceback per worker.

Once no more work will come, :meth:`WorkerPool.release` lets the workers end while the main
process goes on (a study writes its report meanwhile); a worker shut down by its pool ends at
once, without tearing its interpreter down.

multiprocessing's resource tracker, which the 'spawn' context starts beside the workers, exits
by itself once the main process and every worker have closed their end of its pipe.
"""

from __future__ import annotations

import atexit
import graphlib
import heapq
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from .. import _lifeline
from .._validation import as_int
from ..errors import ArmControlError

__all__ = [
    "Task",
    "TaskGraphError",
    "WorkerLostError",
    "WorkerPool",
    "Workers",
    "check_tasks",
    "critical_paths",
    "run_tasks",
    "set_compiled_threads",
    "start_workers",
    "warm_up",
    "worker_count",
]


class TaskGraphError(ArmControlError, ValueError):
    """A task graph that cannot run: an unknown dependency or a cycle."""


class WorkerLostError(ArmControlError, RuntimeError):
    """A worker process ended while it ran a task (it was killed, or ran out of memory)."""


@dataclass
class Task:
    """One node of the graph.

    Attributes
    ----------
    key : str
        Unique name (the values of finished tasks are looked up by it).
    deps : tuple of str
        Keys of the tasks whose values ``build`` needs.
    build : callable
        ``build(values)`` → the work item (sent to the worker) or, for a ``local`` task, the
        task's value itself.
    cost : float
        Estimated seconds of work (orders the ready tasks); 0 for local tasks.
    local : bool
        Finished in the main process, without a worker.
    """

    key: str
    deps: tuple[str, ...]
    build: Callable[[Mapping[str, Any]], Any]
    cost: float = 0.0
    local: bool = False


def check_tasks(tasks: Mapping[str, Task]) -> graphlib.TopologicalSorter[str]:
    """The graph's sorter, prepared; raises :class:`TaskGraphError` before any work.

    Parameters
    ----------
    tasks : mapping of str to Task
        The graph: each task by its key.

    Returns
    -------
    graphlib.TopologicalSorter
        Prepared (``prepare()`` called), ready for ``get_ready()`` / ``done()``.

    Raises
    ------
    TaskGraphError
        A dependency on a key that is not a task, or a cycle (named, in order).
    """
    for key, task in tasks.items():
        missing = [d for d in task.deps if d not in tasks]
        if missing:
            raise TaskGraphError(f"task {key!r} depends on unknown task(s) {missing}")
    sorter = graphlib.TopologicalSorter({k: t.deps for k, t in tasks.items()})
    try:
        sorter.prepare()
    except graphlib.CycleError as exc:
        cycle = " -> ".join(exc.args[1])
        raise TaskGraphError(f"the task graph has a cycle: {cycle}") from None
    return sorter


def critical_paths(tasks: Mapping[str, Task]) -> dict[str, float]:
    """For each task, its cost plus the longest chain of costs of the tasks that wait on it."""
    children: dict[str, list[str]] = {k: [] for k in tasks}
    for key, task in tasks.items():
        for d in task.deps:
            children[d].append(key)
    order = list(graphlib.TopologicalSorter({k: t.deps for k, t in tasks.items()}).static_order())
    path: dict[str, float] = {}
    for key in reversed(order):
        path[key] = tasks[key].cost + max((path[c] for c in children[key]), default=0.0)
    return path


class _Inline:
    """jobs = 1: run in this process."""

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future[Any]:
        f: Future[Any] = Future()
        f.set_result(fn(*args))
        return f

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        pass

    def release(self) -> None:
        pass

    def terminate(self) -> None:
        pass

    def __enter__(self) -> _Inline:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def _worker_init(parent_pid: int, main_thread: bool, threads: int) -> None:
    """First call in every worker (most of it already done when ``import armcontrol`` ran):
    tie it to its parent, give its compiled batches ``threads`` threads, so that the pool's
    workers together use the cores once, and let it end at once when the pool shuts it down
    (:func:`_end_now`)."""
    _lifeline.tie_to_parent(parent_pid, death_signal=main_thread)
    _lifeline.watch_parent(parent_pid)
    set_compiled_threads(threads)  # the worker runs its tasks in this thread
    atexit.register(_end_now)


def _end_now() -> None:
    """A worker's exit handler, run when the pool has shut it down (registered after those of
    the modules it imported as it started, it runs first): every task's files are closed and
    its results sent, so it ends at once instead of tearing the interpreter down, which takes
    it about half a second of CPU once Numba's compiled code and Matplotlib are loaded."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def set_compiled_threads(threads: int) -> None:
    """Run the compiled batches started from the calling thread on ``threads`` threads (at most
    Numba's ``NUMBA_NUM_THREADS``); Numba keeps the count per calling thread."""
    import numba

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]


@contextmanager
def _spawning(main_thread: bool) -> Iterator[None]:
    """While this thread spawns workers: SIGINT ignored and ``ARMCONTROL_WORKER_OF`` set, both
    inherited by the new processes, so that they ignore Ctrl-C and are tied to this process
    from their first import of armcontrol on (:mod:`armcontrol._lifeline`), not only once the
    pool's initializer runs, seconds later."""
    if not main_thread:  # signals can be set only from the main thread; see WorkerPool
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ[_lifeline.ENV] = str(os.getpid())
    try:
        yield
    finally:
        os.environ.pop(_lifeline.ENV, None)
        signal.signal(signal.SIGINT, previous)


class WorkerPool(ProcessPoolExecutor):
    """'spawn' worker processes that never outlive this process (see the module's text).

    Use it as a context manager: leaving the block normally shuts the pool down after the
    work submitted and waits for the workers to end; leaving it with an exception (an error,
    Ctrl-C, a signal) stops the workers at once (:meth:`terminate`). :meth:`release`, once no
    more work will come, lets the workers end while the block goes on.

    Parameters
    ----------
    count : int
        Number of worker processes.
    """

    def __init__(self, count: int) -> None:
        # The Linux death signal is tied to the thread that spawns a worker; only the main
        # thread lives as long as the process, so from another thread only the watchdog acts.
        self._main_thread = threading.current_thread() is threading.main_thread()
        super().__init__(
            max_workers=count,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_init,
            initargs=(os.getpid(), self._main_thread, max(1, (os.cpu_count() or 1) // count)),
        )
        # the workers and the thread that ends them, kept past shutdown(wait=False), which
        # forgets them
        self._workers: list[multiprocessing.process.BaseProcess] = []
        self._manager: threading.Thread | None = None

    def _keep(self) -> None:
        self._workers += [p for p in (self._processes or {}).values() if p not in self._workers]
        self._manager = getattr(self, "_executor_manager_thread", None) or self._manager

    def release(self) -> None:
        """Take no more work and let each worker end once its work is done, without waiting:
        they end while this process goes on; leaving the ``with`` block waits for them, or
        stops them after an error."""
        self._keep()
        self.shutdown(wait=False)

    def terminate(self) -> None:
        """Stop every worker now (work in progress is dropped) and release the pool."""
        self._keep()
        self.shutdown(wait=False, cancel_futures=True)
        for p in self._workers:
            p.kill()
        for p in self._workers:
            p.join(timeout=5)
        if self._manager is not None:
            self._manager.join(timeout=5)

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self._keep()
            self.shutdown(wait=True)
            if self._manager is not None:  # after release(): it ends the workers, then itself
                self._manager.join()
        else:
            self.terminate()


Workers = WorkerPool | _Inline


def worker_count(jobs: int) -> int:
    """The number of workers for ``jobs`` (0 = every core), checked."""
    jobs = as_int("jobs", jobs, minimum=0)  # 0: every core
    return jobs or os.cpu_count() or 1


def warm_up() -> None:
    """Load what the tasks need into a new worker: the compiled loop (from Numba's cache) and
    Matplotlib's figure machinery."""
    import matplotlib.figure  # noqa: F401
    import numpy as np

    from ..controllers import InverseDynamicControl
    from ..models import two_link_arm
    from ..references import Ramp
    from ..simulation import Plant, simulate

    model = two_link_arm()
    reference = Ramp(np.zeros(2), np.full(2, 0.1), duration=0.01)
    simulate(Plant(model), InverseDynamicControl(model), reference, duration=0.005)


def start_workers(jobs: int) -> Workers:
    """The worker pool of a run (``jobs`` = 1: this process, 0: every core), each worker
    warming up at once (:func:`warm_up`) while the caller goes on.

    Use the pool as a context manager (``with start_workers(jobs) as pool:``), so that an
    error or an interruption stops the workers at once.

    Parameters
    ----------
    jobs : int
        Worker processes (0 = every core, 1 = run in this process).
    """
    count = worker_count(jobs)
    if count == 1:
        return _Inline()
    pool = WorkerPool(count)
    with _spawning(pool._main_thread):  # each submit spawns one worker now, in this thread
        for _ in range(count):
            pool.submit(warm_up)
    return pool


def run_tasks(
    tasks: Mapping[str, Task],
    worker: Callable[[Any], Any],
    pool: Workers,
    jobs: int,
    *,
    progress: bool = False,
    label: str = "tasks",
) -> dict[str, Any]:
    """Run every task of the graph; returns each task's value by key.

    Parameters
    ----------
    tasks : mapping of key to Task
        The graph (checked first by :func:`check_tasks`).
    worker : callable
        A module-level function (so that it can be sent to a worker process): the value of a
        non-local task is ``worker(item)``.
    pool : Workers
        From :func:`start_workers`; not shut down here.
    jobs : int
        Tasks in flight at once (the number of workers).
    progress : bool
        A progress bar over the non-local tasks, labelled ``label``.
    """
    from tqdm import tqdm

    sorter = check_tasks(tasks)
    priority = critical_paths(tasks)
    order = {k: i for i, k in enumerate(tasks)}
    values: dict[str, Any] = {}
    ready: list[tuple[float, int, str]] = []
    bar = tqdm(
        total=sum(not t.local for t in tasks.values()),
        desc=label,
        unit="run",
        disable=not progress,
        dynamic_ncols=True,
    )

    def take_ready() -> None:
        # local tasks finish at once and may release others: repeat until none is left
        while True:
            local = False
            for key in sorter.get_ready():
                if tasks[key].local:
                    values[key] = tasks[key].build(values)
                    sorter.done(key)
                    local = True
                else:
                    heapq.heappush(ready, (-priority[key], order[key], key))
            if not local:
                return

    in_flight: dict[Future[Any], str] = {}
    try:
        take_ready()
        while ready or in_flight:
            while ready and len(in_flight) < jobs:
                _, _, key = heapq.heappop(ready)
                in_flight[pool.submit(worker, tasks[key].build(values))] = key
            done, _ = wait(list(in_flight), return_when=FIRST_COMPLETED)
            for f in sorted(done, key=lambda f: order[in_flight[f]]):
                key = in_flight.pop(f)
                bar.set_postfix_str(key, refresh=False)
                bar.update(1)
                try:
                    values[key] = f.result()
                except BrokenProcessPool:
                    raise WorkerLostError(
                        f"a worker process ended abruptly while it ran task {key!r} (killed, "
                        "or out of memory?)"
                    ) from None
                sorter.done(key)
            take_ready()
    except BaseException:
        for f in in_flight:  # what has not started will never be needed
            f.cancel()
        raise
    finally:
        bar.close()
    return values
