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

The workers are a :class:`~concurrent.futures.ProcessPoolExecutor` in the 'spawn' context
(no state inherited by forking a process that runs compiled, multi-threaded code), started by
:func:`start_workers` and warmed up at once (:func:`warm_up`) so that their start overlaps
with whatever the main process does next. ``jobs = 1`` runs everything in this process.
"""

from __future__ import annotations

import graphlib
import heapq
import multiprocessing
import os
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

from .._validation import as_int
from ..errors import ArmControlError

__all__ = [
    "Task",
    "TaskGraphError",
    "Workers",
    "check_tasks",
    "critical_paths",
    "run_tasks",
    "start_workers",
    "warm_up",
    "worker_count",
]


class TaskGraphError(ArmControlError, ValueError):
    """A task graph that cannot run: an unknown dependency or a cycle."""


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


Workers = ProcessPoolExecutor | _Inline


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
    warming up at once (:func:`warm_up`) while the caller goes on."""
    count = worker_count(jobs)
    if count == 1:
        return _Inline()
    pool = ProcessPoolExecutor(max_workers=count, mp_context=multiprocessing.get_context("spawn"))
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

    try:
        in_flight: dict[Future[Any], str] = {}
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
                values[key] = f.result()
                sorter.done(key)
            take_ready()
    finally:
        bar.close()
    return values
