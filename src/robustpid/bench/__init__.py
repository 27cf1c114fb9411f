"""Control-quality benchmarks: the pendulum architecture table, altitude windup, quadrotor.

Needs numpy and scipy, and matplotlib for the plots: ``pip install 'robustpid[bench]'`` (which
also brings tqdm, for the progress bar); ``robustpid bench`` runs them. Each benchmark runs on a
rig of :data:`robustpid.sim.rigs.RIGS` (the rig with an episode schedule) and is named after it.
"""

from robustpid.sim.rigs import ALTITUDE, PENDULUM, QUADROTOR

__all__ = ["TARGETS"]

#: The benchmarks of ``robustpid bench TARGET``, each the name of its rig; the first is the
#: default. (:mod:`robustpid.bench.pendulum`, :mod:`~robustpid.bench.altitude`,
#: :mod:`~robustpid.bench.quadrotor`.)
TARGETS: tuple[str, ...] = (PENDULUM.name, ALTITUDE.name, QUADROTOR.name)
