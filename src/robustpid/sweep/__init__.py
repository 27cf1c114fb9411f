"""Monte-Carlo robustness and gain sweeps of a rig's benchmark controllers (``robustpid sweep``).

A sweep runs the benchmark's episodes (:mod:`robustpid.bench.pendulum`) many times over: rig
fields drawn per episode (:mod:`robustpid.sweep.spec`), controller settings over a grid, on a
local process pool or a Dask cluster (:mod:`robustpid.sweep.engine`), and reports the
distribution of each metric, the failure share and where in the varied fields the falls are
(:mod:`robustpid.sweep.report`). It is deterministic for a seed whatever the backend and the
chunking. Needs numpy and scipy (``robustpid[bench]``); the Dask backend ``robustpid[cluster]``.

This package's top level loads no third-party module (the command line reads :data:`PLANTS`).
"""

__all__ = ["PLANTS"]

#: The rigs (names of :data:`robustpid.sim.rigs.RIGS`) that have a sweep engine.
PLANTS: tuple[str, ...] = ("pendulum",)
