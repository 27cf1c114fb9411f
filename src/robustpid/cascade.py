"""Cascaded, multi-rate control: a chain of PID loops, outer slow, inner fast.

Each level's output is the next level's setpoint, held between the outer level's ticks; every
intermediate command is bounded by that level's ``output_limits`` (max velocity, max tilt, max
rate); and saturation passes outwards: while a level below cannot deliver more in the direction
an outer level pushes, the outer integrator does not wind that way.

Standard library only; time enters as ``dt``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from robustpid.pid import PID

__all__ = ["Cascade", "Level"]


class Level:
    """One loop of a cascade.

    Parameters
    ----------
    name : str
        For logs (``"angle"``, ``"rate"``).
    pid : PID
        Its controller; its ``output_limits`` bound this level's command (the next level's
        setpoint) [the next level's units].
    rate_hz : float
        Tick rate [Hz]; the fastest level's rate must be a whole multiple of it.
    reverse : bool
        Reverse acting: the command must move against the measurement (a cart must run under a
        falling pole, so its position loop asks for a tilt of the opposite sign). The PID then
        sees the negated setpoint, measurement and rate.

    Attributes
    ----------
    setpoint, measurement, output : float
        The last tick's values (before negation for a reverse level).
    ticks : int
        How many times it has run.
    """

    __slots__ = (
        "_blocked",
        "_divider",
        "_dt_sum",
        "measurement",
        "name",
        "output",
        "pid",
        "rate_hz",
        "reverse",
        "setpoint",
        "ticks",
    )

    def __init__(self, name: str, pid: PID, rate_hz: float, *, reverse: bool = False) -> None:
        if not isinstance(pid, PID):
            raise TypeError(f"level {name!r}: pid must be a robustpid.PID")
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ValueError(f"level {name!r}: rate_hz must be finite and > 0")
        self.name = name
        self.pid = pid
        self.rate_hz = float(rate_hz)
        self.reverse = bool(reverse)
        self._divider = 1
        self._clear()

    def _clear(self) -> None:
        # the level's own state, as new (its PID is reset by its owner)
        self._blocked = 0
        self._dt_sum = 0.0
        self.setpoint = self.measurement = 0.0
        self.output = self.pid.last_output
        self.ticks = 0

    @property
    def divider(self) -> int:
        """Fast ticks per tick of this level."""
        return self._divider

    def __repr__(self) -> str:
        return f"Level({self.name!r}, rate_hz={self.rate_hz:g}, reverse={self.reverse})"


class Cascade:
    """A chain of loops, outermost first, run by one call per tick of the fastest level.

    Parameters
    ----------
    levels : sequence of Level
        Outermost first; the last level's output is the command to the actuator. The
        fastest rate (normally the innermost's) must be a whole multiple of every other rate.

    Examples
    --------
    An angle loop at 250 Hz feeding a rate loop at 1 kHz that drives a torque:

    >>> from robustpid import PID
    >>> angle = Level("angle", PID(8.0, output_limits=(-6.0, 6.0)), 250.0)
    >>> rate = Level("rate", PID(0.3, 2.0, output_limits=(-1.0, 1.0)), 1000.0)
    >>> c = Cascade([angle, rate])
    >>> torque = c.update(0.1, [0.0, 0.0], dt=0.001)   # measurements: angle, rate
    """

    __slots__ = ("_count", "_downstream", "_dt_fast", "levels", "rate_hz")

    def __init__(self, levels: Sequence[Level]) -> None:
        levels = list(levels)
        if not levels:
            raise ValueError("a cascade needs at least one level")
        if len({id(lv.pid) for lv in levels}) != len(levels):
            raise ValueError("each level needs its own PID")
        fastest = max(lv.rate_hz for lv in levels)
        for lv in levels:
            ratio = fastest / lv.rate_hz
            divider = round(ratio)
            if abs(ratio - divider) > 1e-9 * ratio:
                raise ValueError(
                    f"level {lv.name!r} at {lv.rate_hz:g} Hz: the fastest rate {fastest:g} Hz "
                    "must be a whole multiple of every level's rate"
                )
            lv._divider = divider
        self.levels = levels
        self.rate_hz = fastest
        self._dt_fast = 1.0 / fastest
        self._count = 0
        self._downstream = 0

    def reset(self) -> None:
        """Reset every level's PID and the tick counter."""
        for lv in self.levels:
            lv.pid.reset()
            lv._clear()
        self._count = 0
        self._downstream = 0

    def set_saturation(self, direction: int) -> None:
        """Report that the actuator below the innermost level is saturated (+1, -1 or 0).

        It reaches every level through the same outward propagation as a level's own
        saturation (e.g. a mixer at full thrust stops the rate, attitude and position
        integrators from winding that way).
        """
        if direction not in (-1, 0, 1):
            raise ValueError(f"direction must be -1, 0 or 1, got {direction!r}")
        self._downstream = int(direction)

    def update(
        self,
        setpoint: float,
        measurements: Sequence[float],
        rates: Sequence[float | None] | None = None,
        dt: float | None = None,
    ) -> float:
        """Run one tick of the fastest level, and every slower level that is due.

        Parameters
        ----------
        setpoint : float
            The outermost level's target.
        measurements : sequence of float
            One measurement per level, outermost first.
        rates : sequence of float or None, optional
            Per level, a measured rate of its measurement for its D term (e.g. the gyro for
            an angle level), or ``None`` to difference.
        dt : float or None
            Time since the previous tick [s]; ``None`` uses the nominal fast period. A slower
            level integrates the sum of the ``dt`` since its own last tick.

        Returns
        -------
        float
            The innermost level's command.
        """
        levels = self.levels
        if len(measurements) != len(levels):
            raise ValueError(f"need {len(levels)} measurements, got {len(measurements)}")
        step = self._dt_fast if dt is None else dt
        count = self._count
        self._count = count + 1
        # 1. each due level, outer to inner, with the latest setpoint from above
        sp = setpoint
        for i, lv in enumerate(levels):
            lv._dt_sum += step
            if count % lv._divider == 0:
                m = measurements[i]
                r = None if rates is None else rates[i]
                pid = lv.pid
                if lv.reverse:
                    out = pid.update(-sp, -m, lv._dt_sum, None if r is None else -r)
                else:
                    out = pid.update(sp, m, lv._dt_sum, r)
                lv.setpoint, lv.measurement, lv.output = sp, m, out
                lv._dt_sum = 0.0
                lv.ticks += 1
            sp = lv.output
        # 2. saturation passes outwards: a level that cannot move its command in direction d
        # cannot follow its setpoint that way (for a reverse level: the other way), so the
        # level above must not wind in that direction
        blocked = self._downstream
        for lv in reversed(levels):
            pid = lv.pid
            if blocked != lv._blocked:  # report changes only: most ticks nothing changes
                lv._blocked = blocked
                pid.set_saturation(blocked)
            own = pid.saturation
            direction = own if own else blocked
            blocked = -direction if lv.reverse else direction
        return sp

    @property
    def command(self) -> float:
        """The innermost level's last command."""
        return self.levels[-1].output

    def record_names(self) -> tuple[str, ...]:
        """Names of :meth:`record`'s values: per level setpoint, measurement, output, P, I, D."""
        signals = ("setpoint", "measurement", "output", "p", "i", "d", "saturated")
        return tuple(f"{lv.name}.{s}" for lv in self.levels for s in signals)

    def record(self) -> tuple[float, ...]:
        """Every level's last values, in :meth:`record_names` order."""
        out: list[float] = []
        for lv in self.levels:
            c = lv.pid.components
            out += [lv.setpoint, lv.measurement, lv.output, c.p, c.i, c.d, float(c.saturated)]
        return tuple(out)

    def __repr__(self) -> str:
        return f"Cascade({self.levels!r})"
