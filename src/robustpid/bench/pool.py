"""The worker-process pool of the benchmarks and sweeps: no worker outlives its command.

:func:`worker_pool` is a :class:`~concurrent.futures.ProcessPoolExecutor` whose workers leave
Ctrl-C to the parent and die on SIGTERM, and on Linux also when the parent dies without stopping
them (SIGKILL). On any exception in the ``with`` block, ``KeyboardInterrupt`` included, the queued
tasks are cancelled and every worker is ended (SIGTERM, then SIGKILL after
:data:`STOP_GRACE_S`) before it propagates. The pendulum benchmark
(:func:`robustpid.bench.pendulum.run_benchmark`) and ``robustpid sweep``'s process backend
(:mod:`robustpid.sweep`) both run their episodes in it.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from types import FrameType
from typing import Any

__all__ = ["STOP_GRACE_S", "signals_held", "stop_workers", "worker_pool"]

#: prctl(2) option: the signal a process receives when its parent dies.
_PR_SET_PDEATHSIG = 1

#: How long stopped workers get to exit after SIGTERM before they are killed [s].
STOP_GRACE_S = 0.5
_REAP_S = 5.0  # [s] the longest wait for a killed worker to be reaped
_REAP_POLL_S = 0.05  # [s] how often the children are looked at again while reaping


def _worker_init(parent: int | None) -> None:
    # A worker leaves Ctrl-C to the parent (a terminal sends SIGINT to the whole process group:
    # the parent cancels the queue and stops the workers) and dies at once on SIGTERM, whatever
    # handlers it inherited from the parent through fork.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # On Linux it also gets SIGTERM when the parent dies without stopping it (SIGKILL, a crash).
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):  # pragma: no cover - no C library to ask
            return
        if parent is not None and os.getppid() != parent:  # it died before prctl: nobody waits
            os._exit(1)


@contextmanager
def signals_held() -> Iterator[None]:
    """While inside, SIGINT and SIGTERM wait; they are raised again when the block is done.

    Stopping workers must not itself be interrupted, or they would outlive the process. Outside
    the main thread, nothing is held.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        held.append(signum)

    old = {num: signal.signal(num, hold) for num in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for num, handler in old.items():
            signal.signal(num, handler)
        if held:
            signal.raise_signal(held[0])


def stop_workers(pool: ProcessPoolExecutor, older: set[Any]) -> None:
    """Cancel the queued tasks and end every worker process now (SIGTERM, then SIGKILL).

    Parameters
    ----------
    pool : ProcessPoolExecutor
        The pool to stop.
    older : set
        The child processes that existed before the pool; every other child is one of its
        workers, also one the executor started where this did not look (a full test run once
        left one that ``pool._processes`` did not list).
    """
    with signals_held():
        # the processes, before shutdown() forgets them (Python 3.14 has terminate_workers())
        processes = list((getattr(pool, "_processes", None) or {}).values())
        for proc in processes:
            if proc.is_alive():
                proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        deadline = time.monotonic() + STOP_GRACE_S
        for proc in processes:
            proc.join(max(0.0, deadline - time.monotonic()))
        # Until no child of the pool is left: the executor's own thread reaps workers too, and a
        # worker it started, or reaped half-way, while this looked shows up only on a later look.
        reap_by = time.monotonic() + _REAP_S
        while True:
            left = [p for p in multiprocessing.active_children() if p not in older]
            left += [p for p in processes if p.is_alive() and p not in left]
            if not left or time.monotonic() > reap_by:
                break
            for proc in left:
                if proc.is_alive():
                    proc.kill()  # cannot be ignored: the wait is only for the kernel to reap it
            for proc in left:
                proc.join(min(_REAP_POLL_S, max(0.0, reap_by - time.monotonic())))


@contextmanager
def worker_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A process pool of ``workers`` processes that no worker outlives.

    On leaving the block normally the pool is shut down (its tasks done); on any exception,
    ``KeyboardInterrupt`` included, :func:`stop_workers` cancels the queue and ends every
    worker before the exception propagates.

    Parameters
    ----------
    workers : int
        The number of worker processes.
    """
    context = multiprocessing.get_context()
    # the workers' parent: this process, except under forkserver (then the server, which ends
    # with this process and so passes the parent-death signal on)
    parent = None if context.get_start_method() == "forkserver" else os.getpid()
    older = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_worker_init, initargs=(parent,)
    )
    try:
        yield pool
    except BaseException:
        stop_workers(pool, older)
        raise
    pool.shutdown()
