"""The sweep's engine: episodes in chunks, on a local process pool or a Dask cluster.

A chunk is one controller's consecutive run of (grid point, episode) pairs. It runs through
``robustpid.batch.pendulum.run_episodes`` (the batched simulator, all episodes of the chunk at
once) when that module is importable, else through the scalar
:func:`robustpid.bench.pendulum.run_episode` per episode; the two give the same results. Results
come back in the order of the tasks whatever the backend, so a sweep is deterministic for a seed.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

from robustpid import _validate
from robustpid.bench.pendulum import CONTROLLERS, GAIN_NAMES, RIG, run_episode
from robustpid.bench.pool import signals_held, worker_pool
from robustpid.sim.rigs import PendulumRig
from robustpid.sweep.spec import (
    MAX_EPISODES,
    Grid,
    Vary,
    bench_index,
    draw,
    grid_points,
    make_rig,
)

__all__ = [
    "BACKENDS",
    "Chunk",
    "Task",
    "batch_engine",
    "make_tasks",
    "run_chunk",
    "run_tasks",
]

#: ``--backend``: a local process pool (the default) or Dask distributed.
BACKENDS = ("processes", "dask")


@dataclass(frozen=True)
class Task:
    """One episode of a sweep.

    Attributes
    ----------
    controller : str
        The benchmark controller.
    episode : int
        The episode's number in the sweep.
    index : int
        The benchmark episode run (its schedule and noise seed).
    point : int
        The grid point's number (0 without a grid).
    values : dict
        The varied rig fields.
    gains : dict
        The controller settings of the grid point (empty: the design).
    """

    controller: str
    episode: int
    index: int
    point: int
    values: dict[str, float] = field(default_factory=dict)
    gains: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Chunk:
    """Episodes of one controller run together.

    Attributes
    ----------
    rig : PendulumRig
        The rig's design (each task's values replace its fields).
    episode_s : float
        The episodes' length [s].
    tasks : tuple of Task
        The episodes, all of one controller.
    """

    rig: PendulumRig
    episode_s: float
    tasks: tuple[Task, ...]


def batch_engine() -> Callable[..., list[dict[str, Any]]] | None:
    """The batched simulator's ``run_episodes`` if it is importable, else ``None``.

    ``robustpid.batch.pendulum.run_episodes``, looked up at each call (it may be installed
    later, or on the workers only).
    """
    try:
        module = importlib.import_module("robustpid.batch.pendulum")
    except ImportError:
        return None
    engine = getattr(module, "run_episodes", None)
    return engine if callable(engine) else None


def run_chunk(chunk: Chunk) -> list[dict[str, Any]]:
    """The metrics of each of the chunk's episodes, in order.

    As :func:`robustpid.bench.pendulum.run_episode` gives them, through :func:`batch_engine`
    when it has one.

    Parameters
    ----------
    chunk : Chunk
        The episodes.
    """
    if not chunk.tasks:
        return []
    controller = chunk.tasks[0].controller
    rigs = [make_rig(chunk.rig, t.values, chunk.episode_s) for t in chunk.tasks]
    gains = [t.gains or None for t in chunk.tasks]
    indices = [t.index for t in chunk.tasks]
    engine = batch_engine()
    if engine is not None:
        return list(engine(controller, rigs, indices, gains))
    return [run_episode(controller, i, r, g) for i, r, g in zip(indices, rigs, gains, strict=True)]


def _chunks(
    tasks: Sequence[Task], size: int, rig: PendulumRig, episode_s: float
) -> Iterator[Chunk]:
    start = 0
    while start < len(tasks):
        stop = start + 1
        while (
            stop < len(tasks)
            and stop - start < size
            and tasks[stop].controller == tasks[start].controller
        ):
            stop += 1
        yield Chunk(rig, episode_s, tuple(tasks[start:stop]))
        start = stop


def _on_processes(
    chunks: list[Chunk], workers: int, done: Callable[[int, list[dict[str, Any]]], None]
) -> None:
    if workers == 1:  # no pool: the same function in this process
        for i, chunk in enumerate(chunks):
            done(i, run_chunk(chunk))
        return
    with worker_pool(workers) as pool:
        futures: list[Future[list[dict[str, Any]]]] = [pool.submit(run_chunk, c) for c in chunks]
        for i, fut in enumerate(futures):
            done(i, fut.result())


def _on_dask(
    chunks: list[Chunk],
    workers: int,
    scheduler: str | None,
    done: Callable[[int, list[dict[str, Any]]], None],
) -> None:
    import logging

    from distributed import Client, LocalCluster, as_completed

    older = set(multiprocessing.active_children())
    cluster = None
    # a signal while the cluster starts (about 2 s) waits until it has started: one arriving
    # half-way would leave a cluster that can neither run nor be closed
    with signals_held():
        if scheduler is None:
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # no fixed port: another cluster may hold 8787
                silence_logs=logging.ERROR,
            )
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout="10s")
    try:
        futures = client.map(run_chunk, chunks, pure=False)
        where = {fut.key: i for i, fut in enumerate(futures)}
        for fut in as_completed(futures):
            done(where[fut.key], fut.result())
    except BaseException:
        # Ctrl-C or a failure: a local cluster's workers (this process's children) end now, as
        # the process pool's do; a remote cluster's tasks are cancelled by closing the client
        with signals_held():
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            for proc in multiprocessing.active_children():
                if proc not in older:
                    proc.terminate()
            with contextlib.suppress(Exception):
                client.close(timeout=1)
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close(timeout=1)
        raise
    client.close()
    if cluster is not None:
        cluster.close()


def run_tasks(
    tasks: Sequence[Task],
    *,
    rig: PendulumRig = RIG,
    episode_s: float | None = None,
    backend: str = "processes",
    jobs: int | None = None,
    chunk: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``tasks`` and return each one's metrics, in the order of ``tasks``.

    Parameters
    ----------
    tasks : sequence of Task
        The episodes.
    rig : PendulumRig
        The rig's design.
    episode_s : float or None
        The episodes' length [s] (default: the rig's).
    backend : str
        One of :data:`BACKENDS`.
    jobs : int or None
        Worker processes of the process pool or of the local Dask cluster (default: one per
        core); ignored with ``scheduler``.
    chunk : int or None
        Episodes per chunk (default: the tasks spread over four chunks per worker, at most 500
        per chunk).
    scheduler : str or None
        The address of a running Dask scheduler (``backend="dask"`` only); ``None`` starts a
        local cluster of ``jobs`` worker processes.
    progress : callable or None
        Called with ``(episodes done, episodes in all)`` as chunks finish.

    Every chunk runs the same function on the same inputs whatever the backend, and the
    results are put back in the order of the tasks, so the output depends on the tasks alone.
    """
    _validate.choice("backend", backend, BACKENDS)
    if scheduler is not None and backend != "dask":
        raise ValueError("scheduler applies to the dask backend only")
    workers = _validate.integer("jobs", jobs, minimum=1) if jobs is not None else None
    workers = workers or os.cpu_count() or 1
    length = rig.episode_s if episode_s is None else _validate.positive("episode_s", episode_s)
    if chunk is None:
        size = max(1, min(500, math.ceil(len(tasks) / (4 * workers))))
    else:
        size = _validate.integer("chunk", chunk, minimum=1)
    chunks = list(_chunks(tasks, size, rig, length))
    out: list[list[dict[str, Any]] | None] = [None] * len(chunks)
    finished = 0

    def done(i: int, result: list[dict[str, Any]]) -> None:
        nonlocal finished
        out[i] = result
        finished += len(result)
        if progress is not None:
            progress(finished, len(tasks))

    if backend == "dask":
        _on_dask(chunks, workers, scheduler, done)
    else:
        _on_processes(chunks, workers, done)
    return [record for part in out for record in (part or [])]


def make_tasks(
    controllers: Sequence[str],
    episodes: int,
    seed: int,
    varies: Sequence[Vary] = (),
    grids: Sequence[Grid] = (),
) -> list[Task]:
    """The sweep's episodes: per controller, per grid point, episodes 0 to ``episodes - 1``.

    Every controller and grid point runs the same episodes (the same draw of the varied fields,
    schedule and noise), so their results compare episode by episode.

    Parameters
    ----------
    controllers : sequence of str
        Benchmark controllers (:data:`robustpid.bench.pendulum.CONTROLLERS`).
    episodes : int
        Episodes per controller and grid point (1 to :data:`~robustpid.sweep.spec.MAX_EPISODES`).
    seed : int
        The sweep's seed (>= 0).
    varies : sequence of Vary
        The rig fields drawn per episode.
    grids : sequence of Grid
        The controller settings swept (each a setting of every controller in ``controllers``).
    """
    episodes = _validate.integer("episodes", episodes, minimum=1)
    if episodes > MAX_EPISODES:
        raise ValueError(f"episodes must be <= {MAX_EPISODES}, got {episodes}")
    seed = _validate.integer("seed", seed, minimum=0)
    for c in controllers:
        _validate.choice("controllers[i]", c, CONTROLLERS)
        lacking = [g.name for g in grids if g.name not in GAIN_NAMES[c]]
        if lacking:
            raise ValueError(
                f"the {c} controller has no setting {', '.join(lacking)}; its settings: "
                f"{', '.join(GAIN_NAMES[c]) or 'none'}"
            )
    draws = [draw(varies, seed, e) for e in range(episodes)]
    points = grid_points(grids)
    return [
        Task(c, e, bench_index(seed, e), p, draws[e], gains)
        for c in controllers
        for p, gains in enumerate(points)
        for e in range(episodes)
    ]
