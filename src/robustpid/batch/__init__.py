"""Many controllers at once, in numpy arrays: the batch layer (above the simulator).

:class:`BatchPID` runs N copies of :class:`robustpid.PID`'s law, one per row, with the same
options, the same anti-windup and the same fault policy per row; each row returns what a scalar
``PID`` with that row's settings returns for that row's inputs.
"""

from robustpid.batch.pid import BatchPID, BatchPIDComponents

__all__ = ["BatchPID", "BatchPIDComponents"]
