"""The generic task graph of experiments: checked before any work, same values on any pool."""

from __future__ import annotations

import operator
import os
from collections.abc import Mapping
from typing import Any

import pytest

from armcontrol.errors import ArmControlError
from armcontrol.experiments.tasks import (
    Task,
    TaskGraphError,
    WorkerLostError,
    WorkerPool,
    critical_paths,
    run_tasks,
    start_workers,
)


def _square(x: int) -> int:
    return x * x


def _graph(ran: list[str] | None = None) -> dict[str, Task]:
    """a, b → squares; total = a + b (local); c = total² waits on total."""

    def item(key: str, value: int) -> Any:
        def build(values: Mapping[str, Any]) -> int:
            if ran is not None:
                ran.append(key)
            return value

        return build

    return {
        "a": Task("a", (), item("a", 3), cost=1.0),
        "b": Task("b", (), item("b", 4), cost=5.0),
        "total": Task("total", ("a", "b"), lambda v: v["a"] + v["b"], local=True),
        "c": Task("c", ("total",), lambda v: v["total"], cost=2.0),
    }


def test_values_in_this_process() -> None:
    pool = start_workers(1)
    values = run_tasks(_graph(), _square, pool, 1)
    assert values == {"a": 9, "b": 16, "total": 25, "c": 625}


def test_a_real_pool_of_two_workers_gives_the_same_values() -> None:
    pool = start_workers(2)
    try:
        values = run_tasks(_graph(), _square, pool, 2)
    finally:
        pool.shutdown(wait=True)
    assert values == run_tasks(_graph(), _square, start_workers(1), 1)


def _compiled_threads(_: object) -> int:
    import numba

    return int(numba.get_num_threads())


def test_the_workers_share_the_cores_for_compiled_code() -> None:
    # each of the pool's workers gives its compiled batches its share of the cores, so that
    # two workers do not run four threads on two cores
    import numba

    pool = start_workers(2)
    try:
        threads = [pool.submit(_compiled_threads, i).result() for i in range(4)]
    finally:
        pool.shutdown(wait=True)
    cap = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    assert threads == [min(cap, max(1, (os.cpu_count() or 1) // 2))] * 4


def test_a_cycle_is_refused_before_any_task_is_built() -> None:
    ran: list[str] = []
    tasks = _graph(ran)
    tasks["a"] = Task("a", ("c",), lambda v: 1)
    with pytest.raises(TaskGraphError, match="cycle") as info:
        run_tasks(tasks, _square, start_workers(1), 1)
    assert ran == []
    assert all(k in str(info.value) for k in ("a", "total", "c"))
    assert isinstance(info.value, ArmControlError) and isinstance(info.value, ValueError)


def test_an_unknown_dependency_is_refused_and_named() -> None:
    tasks = _graph()
    tasks["c"] = Task("c", ("total", "missing"), lambda v: 0)
    with pytest.raises(TaskGraphError, match=r"'c' depends on unknown task.*missing"):
        run_tasks(tasks, _square, start_workers(1), 1)


def test_critical_path_is_the_longest_chain_of_costs() -> None:
    cp = critical_paths(_graph())
    assert cp == {"c": 2.0, "total": 2.0, "a": 3.0, "b": 7.0}


def test_ready_tasks_start_longest_critical_path_first() -> None:
    started: list[str] = []
    tasks = {
        k: Task(k, (), lambda v, k=k: started.append(k) or 0, cost=c)
        for k, c in [("short", 1.0), ("long", 9.0), ("mid", 4.0)]
    }
    run_tasks(tasks, operator.pos, start_workers(1), 1)
    assert started == ["long", "mid", "short"]


def test_a_worker_that_dies_is_named_in_one_error() -> None:
    """A worker that ends in the middle of a task (here it exits; killed or out of memory in
    practice) fails the run with the task named, not a BrokenProcessPool traceback."""
    tasks = {"doomed": Task("doomed", (), lambda v: 3, cost=1.0)}
    with WorkerPool(2) as pool, pytest.raises(WorkerLostError, match="'doomed'") as info:
        run_tasks(tasks, os._exit, pool, 2)
    assert isinstance(info.value, ArmControlError) and isinstance(info.value, RuntimeError)
