"""Running a Monte Carlo study: plants in chunks, each chunk one batch of the compiled engine.

The work is the product (controller × chunk of plants). A chunk is plain data
(:class:`Chunk`) sent to a worker — a process of the local pool or a Dask worker — which
rebuilds its plants from their drawn parameters, runs them as one
:func:`~armcontrol.simulation.simulate_batch` call with metrics only, and returns
:class:`ChunkResult` arrays. Plant i has the same parameters and noise seed for every
controller, and a batch member's numbers do not depend on the batch it runs in, so the
results do not depend on the chunk size, the number of workers or the scheduler.

Finished chunks are written at once, atomically (temporary file, then rename), as
``chunk-CONTROLLER-START-STOP.npz`` in the output folder with a fingerprint of the study;
``resume=True`` loads the chunks whose fingerprint matches and runs only the others. The
folder is an armcontrol result folder (:mod:`armcontrol._io`): marked ``INCOMPLETE`` until the
report's manifest is written, refused if it holds another result unless ``replace=True``.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Future, as_completed
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import __version__
from ..._io import MARKER, atomic_open, atomic_write, prepare_folder, remove_unfinished
from ..._types import Array
from ..._validation import as_int
from ...errors import ArmControlError, ExperimentFileError, InvalidParameterError, InvalidTypeError
from ...models import Manipulator, load_robot
from .definition import MonteCarloDefinition, RunSpec
from .sampling import CHANGE_PREFIX, PlantSamples, draw_plants

__all__ = [
    "Chunk",
    "ChunkResult",
    "Executor",
    "ResumeError",
    "StudyResult",
    "run_chunk",
    "run_study",
]

#: Totals kept for every plant (see :data:`armcontrol.simulation.batch.ONLINE_METRICS`).
METRICS = ("iae", "ise", "itae", "rms_error", "overshoot", "peak_torque", "torque_variation")


class ResumeError(ArmControlError, ValueError):
    """An output folder that holds chunks of another study (or none to resume)."""


@dataclass(frozen=True)
class Chunk:
    """One task: plants ``start`` .. ``stop − 1`` under one controller (plain data).

    Attributes
    ----------
    controller : str
        The controller's key in the study ([controllers.KEY]).
    controller_type : str
        A name of :data:`armcontrol.controllers.CONTROLLERS`.
    params : dict
        Its constructor parameters, as plain data.
    robot : str
        The study's robot (a shipped name).
    reference : ReferenceSpec
        The move.
    duration, sample_time : float, s
        Horizon and control period.
    noise_std : tuple of float, N·m, or None
        Per-joint std of the torque noise (:func:`noise_std_of`); None: no noise.
    correlation_time : float, s
        How long each sample of the noise is held (0 without noise).
    start, stop : int
        The chunk's first plant and the one after its last.
    samples : dict
        ``PlantSamples.as_dict()`` of these plants: their drawn values and noise seeds.
    threads : int
        Threads of the compiled batch in the worker (``numba.set_num_threads``); 0 leaves the
        worker's setting. The numbers do not depend on it.
    """

    controller: str
    controller_type: str
    params: dict[str, Any]
    robot: str
    reference: Any  # ReferenceSpec
    duration: float
    sample_time: float
    noise_std: tuple[float, ...] | None
    correlation_time: float
    start: int
    stop: int
    samples: dict[str, Any]  # PlantSamples.as_dict() of these plants
    threads: int = 0

    @property
    def key(self) -> str:
        """``controller/start-stop``."""
        return f"{self.controller}/{self.start:06d}-{self.stop:06d}"


@dataclass
class ChunkResult:
    """Per-plant numbers of one chunk: ``metrics`` name -> (b,) totals (+inf where the plant
    failed before the end), ``iae_joint`` (b, n), and each failure's time (NaN if none),
    joint (−1) and reason ('').

    Attributes
    ----------
    key : str
        The :attr:`Chunk.key` of the chunk.
    metrics : dict of str to (b,) array
        Each total of :data:`METRICS` per plant, +inf where the plant failed.
    iae_joint : (b, n) array [rad·s]
        IAE per plant and joint, +inf where the plant failed.
    failure_time : (b,) array [s]
        When each plant failed; NaN if it did not.
    failure_joint : (b,) int array
        The 0-based joint that failed; −1 if none.
    failure_reason : list of str
        Why each plant failed; '' if it did not.
    """

    key: str
    metrics: dict[str, Array]
    iae_joint: Array
    failure_time: Array
    failure_joint: NDArray[np.int64]
    failure_reason: list[str]

    def save(self, path: Path, fingerprint: str) -> None:
        """Write atomically (:func:`armcontrol._io.atomic_open`).

        Parameters
        ----------
        path : Path
            The ``.npz`` file.
        fingerprint : str
            The study's :func:`fingerprint`, saved with the arrays.
        """
        with atomic_open(path, "wb") as fh:
            arrays: dict[str, Any] = {
                "fingerprint": np.array(fingerprint),
                "key": np.array(self.key),
                "iae_joint": self.iae_joint,
                "failure_time": self.failure_time,
                "failure_joint": self.failure_joint,
                "failure_reason": np.array(self.failure_reason, dtype=str),
            }
            arrays.update({f"metric_{k}": v for k, v in self.metrics.items()})
            np.savez(fh, **arrays)

    @classmethod
    def load(cls, path: Path, fingerprint: str) -> ChunkResult | None:
        """The saved chunk; None if there is none or it is unreadable (a chunk cut short is
        never left: files are renamed into place whole).

        Parameters
        ----------
        path : Path
            The ``.npz`` file.
        fingerprint : str
            The running study's :func:`fingerprint`; the saved one must equal it.

        Raises
        ------
        ResumeError
            The chunk belongs to another study (other settings or armcontrol version).
        """
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["fingerprint"]) != fingerprint:
                    other = True
                else:
                    other = False
                    return cls(
                        key=str(z["key"]),
                        metrics={k[7:]: z[k].copy() for k in z.files if k.startswith("metric_")},
                        iae_joint=z["iae_joint"].copy(),
                        failure_time=z["failure_time"].copy(),
                        failure_joint=z["failure_joint"].copy(),
                        failure_reason=[str(x) for x in z["failure_reason"]],
                    )
        except (OSError, ValueError, KeyError):
            return None
        if other:
            raise ResumeError(
                f"{path}: a chunk of another study (other settings or armcontrol version)"
                ": it cannot be resumed; choose another output folder"
            )
        return None


@lru_cache(maxsize=4)
def _robot(name: str) -> Manipulator:
    return load_robot(name)


def plant_change(samples: PlantSamples, i: int) -> Any:
    """The :class:`~armcontrol.simulation.PlantChange` of plant ``i`` of ``samples`` (from its
    ``change_*`` values), or None when the study's plants do not change.

    Parameters
    ----------
    samples : PlantSamples
        Drawn plants (:func:`~.sampling.draw_plants`).
    i : int
        Row of the plant in ``samples``.
    """
    from ...simulation import PlantChange

    v = samples.values
    if CHANGE_PREFIX + "start" not in v:
        return None
    after: dict[str, Any] = {}
    for name in ("mass_scale", "inertia_scale"):
        if CHANGE_PREFIX + name in v:
            after[name] = v[CHANGE_PREFIX + name][i]
    for name in ("payload_mass", "friction_scale"):
        if CHANGE_PREFIX + name in v:
            after[name] = float(v[CHANGE_PREFIX + name][i, 0])
    ramp = float(v[CHANGE_PREFIX + "ramp"][i, 0]) if CHANGE_PREFIX + "ramp" in v else 0.0
    return PlantChange(float(v[CHANGE_PREFIX + "start"][i, 0]), ramp, **after)


def build_plants(nominal: Manipulator, samples: PlantSamples) -> list[Any]:
    """The plants of drawn parameters (through :func:`armcontrol.simulation.make_plant`): a
    :class:`~armcontrol.simulation.VaryingPlant` each when ``samples`` hold a change."""
    from ...simulation import make_plant

    tool = np.array(nominal.tool_placement.translation)
    v = samples.values
    return [
        make_plant(
            nominal,
            mass_scale=v["mass_scale"][i],
            inertia_scale=v["inertia_scale"][i],
            payload_mass=float(v["payload_mass"][i, 0]),
            payload_com=tool + v["payload_offset"][i],
            friction_scale=float(v["friction_scale"][i, 0]),
            name=f"{nominal.name} (plant {i})",
            change=plant_change(samples, i),
        )
        for i in range(samples.count)
    ]


def check_draws(defn: MonteCarloDefinition, samples: PlantSamples, nominal: Manipulator) -> None:
    """Refuse, before any work, a drawn plant that the engine would refuse in a worker: a
    payload above :data:`~armcontrol.simulation.plant.MAX_PAYLOAD_RATIO` × the arm's mass
    (possible with an unbounded distribution), or a change that begins after the horizon.

    Parameters
    ----------
    defn : MonteCarloDefinition
        The study (its file and horizon name the error).
    samples : PlantSamples
        The drawn plants.
    nominal : Manipulator
        The study's robot (its mass bounds the payload).

    Raises
    ------
    ExperimentFileError
        Naming the file's key and the first plant that breaks the bound.
    """
    from ...simulation.plant import MAX_PAYLOAD_RATIO

    v = samples.values
    heaviest = MAX_PAYLOAD_RATIO * float(np.sum(nominal.link_masses()))
    for key, table in (("payload_mass", "plants"), (CHANGE_PREFIX + "payload_mass", "change")):
        if key in v and np.any(v[key] > heaviest):
            i = int(np.argmax(v[key][:, 0]))
            raise ExperimentFileError(
                f"{defn.source}: key '{table}.payload_mass': plant {i} draws "
                f"{v[key][i, 0]:.4g} kg, more than MAX_PAYLOAD_RATIO × the mass of "
                f"{defn.robot} = {heaviest:.4g} kg (narrow the distribution)"
            )
    start = v.get(CHANGE_PREFIX + "start")
    if start is not None and np.any(start >= defn.duration):
        i = int(np.argmax(start[:, 0]))
        raise ExperimentFileError(
            f"{defn.source}: key 'change.start': plant {i} draws {start[i, 0]:.6g} s, at or "
            f"after the horizon of {defn.duration:g} s (its plant would not change)"
        )


def run_chunk(chunk: Chunk) -> ChunkResult:
    """Worker entry point: run one chunk's plants as one batch, metrics only."""
    from ...controllers import CONTROLLERS
    from ...controllers.compiled import CompiledController
    from ...disturbances import BandLimitedNoise
    from ...simulation import simulate_batch
    from ..runs import param_arrays

    nominal = _robot(chunk.robot)
    raw = chunk.samples
    samples = PlantSamples(
        {k: np.array(x, dtype=float) for k, x in raw["values"].items()},
        np.array(raw["seeds"], dtype=np.int64),
    )
    if chunk.threads:
        from ..tasks import set_compiled_threads

        set_compiled_threads(chunk.threads)
    plants = build_plants(nominal, samples)
    controller = CONTROLLERS[chunk.controller_type](nominal, **param_arrays(chunk.params))
    if not isinstance(controller, CompiledController):
        raise InvalidTypeError(
            f"controller {chunk.controller!r}: the Monte Carlo study runs compiled controllers "
            f"(the batch engine), got {type(controller).__name__}"
        )
    disturbance = None
    if chunk.noise_std is not None:
        disturbance = BandLimitedNoise(np.array(chunk.noise_std), chunk.correlation_time)
    res = simulate_batch(
        plants,
        controller,
        chunk.reference.build(),
        duration=chunk.duration,
        sample_time=chunk.sample_time,
        disturbance=disturbance,
        seeds=[int(s) for s in samples.seeds],
        log="metrics",
        chunk_size=max(1, samples.count),
    )
    done = res.completed
    metrics = {}
    for name in METRICS:
        x = np.asarray(res.metrics.totals[name], dtype=float).copy()
        x[~done] = np.inf  # a failed plant ranks last; it is listed, never dropped
        metrics[name] = x
    iae_joint = np.asarray(res.metrics.per_joint["iae"], dtype=float).copy()
    iae_joint[~done] = np.inf
    return ChunkResult(
        chunk.key,
        metrics,
        iae_joint,
        res.failure_time.copy(),
        res.failure_joint.copy(),
        list(res.failure_reason),
    )


@dataclass
class StudyResult:
    """Everything the report needs: the definition, the plants, and per controller the
    per-plant metrics (N,), joint IAE (N, n) and failures.

    Attributes
    ----------
    definition : MonteCarloDefinition
        The study.
    samples : PlantSamples
        The N drawn plants (parameters and noise seeds).
    noise_std : (n,) array [N·m] or None
        Per-joint std of the torque noise (:func:`noise_std_of`); None: no noise.
    metrics : dict of str to dict of str to (N,) array
        Per controller key, each total of :data:`METRICS` per plant (+inf where it failed).
    iae_joint : dict of str to (N, n) array [rad·s]
        Per controller key, IAE per plant and joint.
    failures : dict of str to list of dict
        Per controller key, each failed plant: ``plant`` (index), ``time`` (s), ``joint``
        (1-based), ``reason``.
    chunks_run : int
        Chunks run by this call.
    chunks_loaded : int
        Chunks loaded from an earlier run (``resume``).
    """

    definition: MonteCarloDefinition
    samples: PlantSamples
    noise_std: Array | None
    metrics: dict[str, dict[str, Array]]
    iae_joint: dict[str, Array]
    failures: dict[str, list[dict[str, Any]]]
    chunks_run: int
    chunks_loaded: int


def fingerprint(defn: MonteCarloDefinition) -> str:
    """A hash of what a plant's numbers depend on: the parsed study (not its comments or
    layout) and the package version. Neither the plant count (plant i is the same plant
    whatever the count) nor the chunk size matters."""
    h = hashlib.sha256()
    h.update(repr(replace(defn, source="", text="", count=0, run=RunSpec())).encode())
    h.update(json.dumps({"version": __version__}).encode())
    return h.hexdigest()[:16]


def plan_chunks(
    defn: MonteCarloDefinition, samples: PlantSamples, noise_std: Array | None, chunk_size: int
) -> list[Chunk]:
    """Every (controller, chunk of plants) task, controllers in file order."""
    out = []
    for key, c in defn.controllers.items():
        for start in range(0, samples.count, chunk_size):
            stop = min(samples.count, start + chunk_size)
            out.append(
                Chunk(
                    controller=key,
                    controller_type=c.type,
                    params=dict(c.params),
                    robot=defn.robot,
                    reference=defn.reference,
                    duration=defn.duration,
                    sample_time=defn.sample_time,
                    noise_std=None if noise_std is None else tuple(float(x) for x in noise_std),
                    correlation_time=0.0
                    if defn.disturbance is None
                    else defn.disturbance.correlation_time,
                    start=start,
                    stop=stop,
                    samples=samples.rows(start, stop).as_dict(),
                )
            )
    return out


#: File name prefix of a finished chunk.
CHUNK_PREFIX = "chunk-"


def _chunk_path(out: Path, chunk: Chunk) -> Path:
    return out / f"{CHUNK_PREFIX}{chunk.controller}-{chunk.start:06d}-{chunk.stop:06d}.npz"


class Executor:
    """Where chunks run: ``submit(fn, item) -> Future`` and an iterator over finished futures.

    ``jobs = 1`` runs in this process; otherwise the local pool of
    :func:`armcontrol.experiments.tasks.start_workers`, or a Dask client (its futures are
    awaited with ``distributed.as_completed``).

    Parameters
    ----------
    submit : callable
        ``submit(fn, item)`` starts ``fn(item)`` and returns its future.
    completed : callable
        ``completed(futures)`` iterates over the futures as they finish.
    close : callable
        ``close(failed)`` releases the workers; ``failed`` stops them at once.
    workers : int
        How many workers run the chunks (kept as ``workers``, for the caller).
    name : str
        Where the chunks run, in words (e.g. "local pool", "Dask (tcp://...)").
    threads : int
        Threads of each chunk's compiled batch (:attr:`Chunk.threads`; 0: the worker's own
        setting).
    """

    def __init__(
        self,
        submit: Callable[[Callable[[Any], Any], Any], Any],
        completed: Callable[[list[Any]], Iterator[Any]],
        close: Callable[[bool], None],
        workers: int,
        name: str,
        threads: int = 0,
    ) -> None:
        self.submit = submit
        self.completed = completed
        self._close = close
        self.workers = workers
        self.name = name
        self.threads = threads

    def close(self, *, failed: bool = False) -> None:
        """Release the workers: after the work submitted, or at once when ``failed``."""
        self._close(failed)

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        self.close(failed=exc_type is not None)

    @classmethod
    def local(cls, jobs: int) -> Executor:
        """The embedded local pool of ``jobs`` workers (0: every core; 1: this process)."""
        from ..tasks import WorkerPool, start_workers, worker_count

        count = worker_count(jobs)
        pool = start_workers(count)

        def submit(fn: Callable[[Any], Any], item: Any) -> Future[Any]:
            return pool.submit(fn, item)

        def close(failed: bool) -> None:
            if failed and isinstance(pool, WorkerPool):
                pool.terminate()  # an error or a signal: the workers stop now
            else:
                pool.shutdown(wait=True)

        # the pool's workers share the cores (tasks.WorkerPool sets their threads)
        return cls(submit, lambda fs: as_completed(fs), close, count, "local pool")

    @classmethod
    def dask(
        cls, scheduler: str | None = None, workers: int = 2, threads: int | None = None
    ) -> Executor:
        """A Dask cluster: the scheduler at ``scheduler``, or a ``LocalCluster`` of
        ``workers`` single-threaded worker processes on this machine.

        Parameters
        ----------
        scheduler : str, optional
            Address of a running scheduler (e.g. ``tcp://10.0.0.5:8786``); None starts a
            local cluster.
        workers : int
            Worker processes of the local cluster.
        threads : int, optional
            Threads of each chunk's compiled batch (:attr:`Chunk.threads`). The default shares
            this machine's cores among a local cluster's workers, and gives one thread on a
            scheduler's workers (one single-threaded worker per core, as docs/montecarlo.md
            describes).
        """
        if threads is not None:
            threads = as_int("threads", threads, minimum=1)
        try:
            from distributed import Client, LocalCluster
            from distributed import as_completed as dask_completed
        except ImportError:
            from ...errors import DependencyNotInstalled

            raise DependencyNotInstalled(
                "running on Dask needs the dask extra: pip install 'armcontrol[dask]'"
            ) from None
        cluster = None
        if scheduler is None:
            if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
                raise InvalidParameterError(f"workers must be an integer >= 1, got {workers!r}")
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
        else:
            client = Client(scheduler)
        count = len(client.scheduler_info().get("workers", {})) or workers
        # A local cluster shares this machine's cores among its workers; on a cluster of one
        # single-threaded worker per core (the documented set-up) each chunk takes one.
        if threads is None:
            threads = max(1, (os.cpu_count() or 1) // workers) if cluster is not None else 1

        def close(failed: bool) -> None:
            if failed:
                client.cancel(list(client.futures.values()), force=True)
            client.close()
            if cluster is not None:
                cluster.close()

        return cls(
            lambda fn, item: client.submit(fn, item, pure=False),
            lambda fs: iter(dask_completed(fs)),
            close,
            count,
            f"Dask ({scheduler or f'local cluster of {workers}'})",
            threads,
        )


def noise_std_of(defn: MonteCarloDefinition, nominal: Manipulator) -> Array | None:
    """Per-joint std of the torque noise: level × RMS of the nominal torque along the move."""
    if defn.disturbance is None or defn.disturbance.level == 0:
        return None
    from ...disturbances import nominal_torque_rms

    rms = nominal_torque_rms(
        nominal, defn.reference.build(), defn.duration, sample_time=defn.sample_time
    )
    return defn.disturbance.level * rms


def run_study(
    defn: MonteCarloDefinition,
    out: str | Path,
    *,
    executor: Executor | None = None,
    jobs: int = 0,
    count: int | None = None,
    chunk_size: int | None = None,
    resume: bool = False,
    replace: bool = False,
    progress: bool = False,
) -> StudyResult:
    """Run every (controller, chunk) of a study, writing each finished chunk at once.

    Parameters
    ----------
    defn : MonteCarloDefinition
        The study (from :func:`load_montecarlo`).
    out : path
        Output folder; each finished chunk is written to it as ``chunk-*.npz``.
    executor : Executor, optional
        Where to run (default: the local pool of ``jobs`` workers, closed at the end).
    jobs : int
        Workers of the default local pool (0: every core).
    count : int, optional
        Number of plants (default the file's ``plants.count``); plant i is the same plant
        whatever the count, so a smaller run is a prefix of a larger one.
    chunk_size : int, optional
        Plants per task (default the file's ``run.chunk_size``).
    resume : bool
        Load the finished chunks of an earlier run of the same study in ``out`` and run only
        the rest (a folder with nothing to resume is started afresh).
    replace : bool
        Replace another result in ``out`` instead of refusing the folder.
    progress : bool
        A progress bar over chunks.

    Returns
    -------
    StudyResult
    """
    n_plants = defn.count if count is None else count
    if isinstance(n_plants, bool) or not isinstance(n_plants, int) or n_plants < 1:
        raise InvalidParameterError(f"count must be an integer >= 1, got {n_plants!r}")
    size = defn.run.chunk_size if chunk_size is None else chunk_size
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise InvalidParameterError(f"chunk_size must be an integer >= 1, got {size!r}")
    out = Path(out)
    nominal = _robot(defn.robot)
    # plant i does not depend on the count: a smaller run is a prefix of a larger one
    samples = draw_plants(
        n_plants,
        nominal.n_joints,
        defn.distributions,
        defn.seed,
        change=None if defn.change is None else defn.change.distributions,
    )
    check_draws(defn, samples, nominal)
    noise = noise_std_of(defn, nominal)
    chunks = plan_chunks(defn, samples, noise, size)
    fp = fingerprint(defn)
    results: dict[str, ChunkResult] = {}
    todo = []
    for c in chunks:  # before the folder is touched: a chunk of another study is refused
        loaded = ChunkResult.load(_chunk_path(out, c), fp) if resume else None
        if loaded is not None:
            results[c.key] = loaded
        else:
            todo.append(c)
    n_loaded = len(results)
    _prepare(out, resume=resume, replace=replace, needed_bytes=_size(defn, n_plants))
    if todo:
        if executor is None:
            with Executor.local(jobs) as ex:
                _run_chunks(ex, todo, results, out, fp, progress)
        else:
            _run_chunks(executor, todo, results, out, fp, progress)
    return _collect(defn, samples, noise, chunks, results, n_loaded)


def _size(defn: MonteCarloDefinition, count: int) -> int:
    """A rough size of the results: chunks and tables (~0.4 kB per plant and controller),
    four figures and the report."""
    return 2**20 + 400 * count * len(defn.controllers) + 4 * 300_000


def _prepare(out: Path, *, resume: bool, replace: bool, needed_bytes: int) -> None:
    """Ready ``out`` before any work: a fresh result folder, or (``resume``) an earlier run's
    folder whose chunks are kept and whose other files (an earlier report) are removed."""
    chunks = [p for p in out.glob(f"{CHUNK_PREFIX}*.npz")] if out.is_dir() else []
    if not (resume and chunks):
        prepare_folder(out, command="montecarlo", replace=replace, needed_bytes=needed_bytes)
        return
    atomic_write(
        out / MARKER,
        f"This folder is being written by `armcontrol montecarlo --resume` (process "
        f"{os.getpid()}).\nWhile this file exists the folder is incomplete.\n",
    )
    remove_unfinished(out)  # a chunk whose write a kill cut short is run again
    for p in out.iterdir():
        if p.is_file() and not p.name.startswith((CHUNK_PREFIX, ".")) and p.name != MARKER:
            p.unlink()


def _run_chunks(
    ex: Executor,
    todo: list[Chunk],
    results: dict[str, ChunkResult],
    out: Path,
    fp: str,
    progress: bool,
) -> None:
    from tqdm import tqdm

    by_key = {c.key: c for c in todo}
    bar = tqdm(total=len(todo), desc="montecarlo", unit="chunk", disable=not progress)
    try:
        futures = [ex.submit(run_chunk, replace(c, threads=ex.threads)) for c in todo]
        for f in ex.completed(futures):
            r: ChunkResult = f.result()
            r.save(_chunk_path(out, by_key[r.key]), fp)
            results[r.key] = r
            bar.update(1)
    finally:
        bar.close()


def _collect(
    defn: MonteCarloDefinition,
    samples: PlantSamples,
    noise: Array | None,
    chunks: list[Chunk],
    results: dict[str, ChunkResult],
    n_loaded: int,
) -> StudyResult:
    metrics: dict[str, dict[str, Array]] = {}
    iae_joint: dict[str, Array] = {}
    failures: dict[str, list[dict[str, Any]]] = {}
    for key in defn.controllers:
        parts = [results[c.key] for c in chunks if c.controller == key]
        starts = [c.start for c in chunks if c.controller == key]
        metrics[key] = {m: np.concatenate([p.metrics[m] for p in parts]) for m in METRICS}
        iae_joint[key] = np.concatenate([p.iae_joint for p in parts])
        failures[key] = [
            {
                "plant": s + i,
                "time": float(p.failure_time[i]),
                "joint": int(p.failure_joint[i]) + 1,
                "reason": p.failure_reason[i],
            }
            for s, p in zip(starts, parts, strict=True)
            for i in range(len(p.failure_reason))
            if p.failure_reason[i]
        ]
    return StudyResult(
        defn, samples, noise, metrics, iae_joint, failures, len(chunks) - n_loaded, n_loaded
    )
