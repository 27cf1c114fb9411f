"""The simulator's telemetry hook: its PID and cascade loops recorded at their own rates.

:meth:`Simulator.run(..., recorder=...) <robustpid.sim.Simulator.run>` replaces, for that run
only, each :class:`~robustpid.sim.PIDLoop` and :class:`~robustpid.sim.CascadeLoop` in its tick
list by a wrapper whose ``step`` runs the loop's and then records it (the simulated time, the
``dt`` the loop was given, its setpoint and measurement, and its PID's terms and flags); a
cascade's levels are recorded each as its own loop, ``<loop name>.<level name>``, on the ticks
it runs. Without a recorder the tick list is the loops themselves: the run costs nothing more.
Other controllers are run as they are and not recorded.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from robustpid.cascade import Cascade
from robustpid.sim.core import CascadeLoop, PIDLoop
from robustpid.telemetry import CascadeChannel, LoopChannel, Recorder

__all__ = ["recorded_ticks"]


class _RecordedPIDLoop:
    # a PIDLoop's step, then its tick recorded; record() is the loop's own
    __slots__ = ("_channel", "_loop", "_step", "record")

    def __init__(self, loop: PIDLoop, channel: LoopChannel) -> None:
        self._loop = loop
        self._step = loop.step
        self._channel = channel
        self.record = loop.record

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        self._step(t, dt, y, u)
        sp, m = self._loop._last
        self._channel.record(t, sp, m, dt)


class _RecordedCascadeLoop:
    # a CascadeLoop's step, then the levels that ran recorded
    __slots__ = ("_channel", "_step", "record")

    def __init__(self, loop: CascadeLoop, channel: CascadeChannel) -> None:
        self._step = loop.step
        self._channel = channel
        self.record = loop.record

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        self._step(t, dt, y, u)
        self._channel.record(t, dt)


def recorded_ticks(
    ticks: list[tuple[Any, int, int]], recorder: Recorder
) -> list[tuple[Any, int, int]]:
    """The simulator's ``(controller, every, index)`` tick list with its loops recorded.

    Parameters
    ----------
    ticks : list of (controller, int, int)
        The run's tick list.
    recorder : Recorder
        Where the ticks go; each loop is declared on it here, before the first tick.

    Raises
    ------
    TypeError
        If ``recorder`` is not a :class:`~robustpid.telemetry.Recorder`.
    ValueError
        If it is closed, or a loop's name is not a telemetry loop name.
    """
    if not isinstance(recorder, Recorder):
        raise TypeError(
            f"recorder must be a robustpid.telemetry.Recorder or None, got {recorder!r} "
            f"({type(recorder).__name__})"
        )
    if recorder.closed:
        raise ValueError(f"recorder {recorder!r} is closed")
    out: list[tuple[Any, int, int]] = []
    for ctrl, every, j in ticks:
        if isinstance(ctrl, PIDLoop):
            ctrl = _RecordedPIDLoop(ctrl, recorder.loop(ctrl.name, ctrl.pid))
        elif isinstance(ctrl, CascadeLoop) and isinstance(ctrl.cascade, Cascade):
            ctrl = _RecordedCascadeLoop(ctrl, recorder.cascade(ctrl.cascade, ctrl.name))
        out.append((ctrl, every, j))
    return out
