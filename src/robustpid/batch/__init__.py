"""Many controllers at once, in numpy arrays: the batch layer (above the simulator).

:class:`BatchPID` runs N copies of :class:`robustpid.PID`'s law, one per row, with the same
options, the same anti-windup and the same fault policy per row; each row returns what a scalar
``PID`` with that row's settings returns for that row's inputs. The batched plants
(:class:`BatchPendulum`, :class:`BatchCartPole`, :class:`BatchAltitude`,
:class:`BatchDCMotor`) step N plants with a column of parameters each, every column equal to the
scalar plant's RK4 step. :func:`simulate_batch` runs N episodes of a rig's default closed loop
(altitude, DC motor, cart-pole) at once with per-episode seeds and parameters, each equal to its
scalar run. :mod:`robustpid.batch.pendulum` runs whole benchmark episodes of the
pendulum rig together (it belongs to the benchmark layer, so it is not imported here).
"""

from robustpid.batch.pid import BatchPID, BatchPIDComponents
from robustpid.batch.plants import BatchAltitude, BatchCartPole, BatchDCMotor, BatchPendulum
from robustpid.batch.sim import (
    BATCH_RIGS,
    BatchCascadeLoop,
    BatchLevel,
    BatchPIDLoop,
    BatchResult,
    BatchSimulator,
    simulate_batch,
)

__all__ = [
    "BATCH_RIGS",
    "BatchAltitude",
    "BatchCartPole",
    "BatchCascadeLoop",
    "BatchDCMotor",
    "BatchLevel",
    "BatchPID",
    "BatchPIDComponents",
    "BatchPIDLoop",
    "BatchPendulum",
    "BatchResult",
    "BatchSimulator",
    "simulate_batch",
]
