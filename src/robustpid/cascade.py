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

from robustpid import _validate
from robustpid._law import FAULT_DT, FAULT_NONE
from robustpid._validate import flag, integer, positive, real
from robustpid.pid import PID
from robustpid.schedule import GainSchedule

__all__ = ["Cascade", "Level"]

_INF = math.inf


def bad_interval(dt: object) -> bool:
    """Whether ``dt`` cannot be a tick's interval.

    True for what is not a real number (a bool is not one), NaN, inf and ``<= 0``. Never
    raises: a bad ``dt`` at run time is a fault of its tick, not an error.
    """
    cls = dt.__class__
    if cls is float or cls is int:  # the common case, without the general check's cost
        return not 0.0 < dt < _INF  # type: ignore[operator]
    try:
        v = real("dt", dt)
    except TypeError:
        return True
    return not 0.0 < v < _INF


class Level:
    """One loop of a cascade.

    Parameters
    ----------
    name : str
        For logs (``"angle"``, ``"rate"``); not empty, and unique within a cascade.
    pid : PID
        Its controller; its ``output_limits`` bound this level's command (the next level's
        setpoint) [the next level's units].
    rate_hz : float
        Tick rate [Hz], finite and > 0; the fastest level's rate must be a whole multiple of it.
    reverse : bool
        Reverse acting: the command must move against the measurement (a cart must run under a
        falling pole, so its position loop asks for a tilt of the opposite sign). The PID then
        sees the negated setpoint, measurement and rate (the same command as a level whose PID
        has ``direction="reverse"``; give one or the other, not both).
    schedule : GainSchedule or None
        A gain schedule for the level's PID (see ``PID(schedule=...)``): the cascade's
        ``update(..., schedule_value=x)`` then gives ``x`` to it at each of the level's ticks.
        The level installs it on its PID (which must not have one of its own already); a PID
        built with a schedule is scheduled the same way without it. ``None`` (default): the
        PID's own (none, mostly).

    ``name``, ``pid``, ``rate_hz``, ``reverse`` and ``schedule`` are read-only: the cascade
    derives its timing from them when it is built.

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
        "_in_cascade",
        "_name",
        "_pid",
        "_rate_hz",
        "_reverse",
        "_scheduled",
        "measurement",
        "output",
        "setpoint",
        "ticks",
    )

    def __init__(
        self,
        name: str,
        pid: PID,
        rate_hz: float,
        *,
        reverse: bool = False,
        schedule: GainSchedule | None = None,
    ) -> None:
        _validate.name("level name", name)
        if not isinstance(pid, PID):
            raise TypeError(
                f"level {name!r}: pid must be a robustpid.PID, got {pid!r} ({type(pid).__name__})"
            )
        self._rate_hz = positive(f"level {name!r}: rate_hz", rate_hz)
        self._reverse = flag(f"level {name!r}: reverse", reverse)
        if schedule is not None:
            if not isinstance(schedule, GainSchedule):
                raise TypeError(
                    f"level {name!r}: schedule must be a robustpid.GainSchedule or None, got "
                    f"{schedule!r}"
                )
            if pid.schedule is not None:
                raise ValueError(
                    f"level {name!r}: its PID has a schedule already: give the schedule to the "
                    "level or to its PID, not to both"
                )
            pid._configure(schedule=schedule)
        self._scheduled = pid.schedule is not None
        self._name = name
        self._pid = pid
        self._divider = 1
        self._in_cascade = False
        self._clear()

    @property
    def name(self) -> str:
        """For logs and :meth:`Cascade.record_names`."""
        return self._name

    @property
    def pid(self) -> PID:
        """The level's controller."""
        return self._pid

    @property
    def rate_hz(self) -> float:
        """Tick rate [Hz]."""
        return self._rate_hz

    @property
    def reverse(self) -> bool:
        """Whether the level is reverse acting."""
        return self._reverse

    @property
    def schedule(self) -> GainSchedule | None:
        """The gain schedule of the level's PID, or ``None``."""
        return self._pid.schedule

    def _clear(self) -> None:
        # the level's own state, as new (its PID is reset by its owner)
        self._blocked = 0
        self._dt_sum = 0.0
        self.setpoint = self.measurement = 0.0
        self.output = self._pid.last_output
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
        Each level needs its own PID and its own name, and belongs to one cascade only (the
        cascade sets its schedule).

    Attributes
    ----------
    fault_count : int
        Ticks refused by the cascade itself: a ``dt`` that is not a finite number > 0. Such a
        tick runs no level, adds nothing to any level's interval and returns the previous
        command. (A bad measurement is a fault of the level that sees it, counted by its PID.)
    last_fault : str
        The cause of the last refused tick (``""`` if none).

    Examples
    --------
    An angle loop at 250 Hz feeding a rate loop at 1 kHz that drives a torque:

    >>> from robustpid import PID
    >>> angle = Level("angle", PID(8.0, output_limits=(-6.0, 6.0)), 250.0)
    >>> rate = Level("rate", PID(0.3, 2.0, output_limits=(-1.0, 1.0)), 1000.0)
    >>> c = Cascade([angle, rate])
    >>> torque = c.update(0.1, [0.0, 0.0], dt=0.001)   # measurements: angle, rate
    """

    __slots__ = (
        "_count",
        "_downstream",
        "_dt_fast",
        "fault_count",
        "last_fault",
        "levels",
        "rate_hz",
    )

    def __init__(self, levels: Sequence[Level]) -> None:
        if isinstance(levels, (str, bytes)) or not hasattr(levels, "__iter__"):
            raise TypeError(
                f"levels must be a sequence of Level, got {levels!r} ({type(levels).__name__})"
            )
        levels = list(levels)
        if not levels:
            raise ValueError("a cascade needs at least one level")
        for i, lv in enumerate(levels):
            if not isinstance(lv, Level):
                raise TypeError(
                    f"levels[{i}] must be a robustpid.Level, got {lv!r} ({type(lv).__name__})"
                )
        if len({id(lv.pid) for lv in levels}) != len(levels):
            raise ValueError("each level needs its own PID")
        names = [lv.name for lv in levels]
        for name in names:
            if names.count(name) > 1:
                raise ValueError(f"level names must be unique, {name!r} is used twice")
        for lv in levels:
            if lv._in_cascade:
                raise ValueError(
                    f"level {lv.name!r} already belongs to a cascade (which set its schedule): "
                    "build a new Level"
                )
        fastest = max(lv.rate_hz for lv in levels)
        dividers = []
        for lv in levels:
            dividers.append(
                _validate.divider(f"level {lv.name!r} rate_hz", lv.rate_hz, "the fastest", fastest)
            )
        for lv, divider in zip(levels, dividers, strict=True):
            lv._divider = divider
            lv._in_cascade = True
        self.levels = levels
        self.rate_hz = fastest
        self._dt_fast = 1.0 / fastest
        self._count = 0
        self._downstream = 0
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def reset(self) -> None:
        """Reset every level's PID, the tick counter and the fault counter."""
        for lv in self.levels:
            lv.pid.reset()
            lv._clear()
        self._count = 0
        self._downstream = 0
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def set_saturation(self, direction: int) -> None:
        """Report that the actuator below the innermost level is saturated (+1, -1 or 0).

        It reaches every level through the same outward propagation as a level's own
        saturation (e.g. a mixer at full thrust stops the rate, attitude and position
        integrators from winding that way).

        Parameters
        ----------
        direction : int
            +1: the actuator cannot give more; -1: it cannot give less; 0: not saturated.
        """
        if not (direction.__class__ is int and -1 <= direction <= 1):
            direction = integer("direction", direction, minimum=-1, maximum=1)
        self._downstream = direction

    def update(
        self,
        setpoint: float,
        measurements: Sequence[float],
        rates: Sequence[float | None] | None = None,
        dt: float | None = None,
        *,
        schedule_value: float | Sequence[float | None] | None = None,
    ) -> float:
        """Run one tick of the fastest level, and every slower level that is due.

        Parameters
        ----------
        setpoint : float
            The outermost level's target.
        measurements : sequence of float
            One measurement per level, outermost first.
        rates : sequence of float or None, optional
            Per level (one entry per level), a measured rate of its measurement for its D term
            (e.g. the gyro for an angle level), or ``None`` to difference.
        dt : float or None
            Time since the previous tick [s]; ``None`` uses the nominal fast period. A slower
            level integrates the sum of the ``dt`` since its own last tick.
        schedule_value : float or sequence of (float or None) or None
            The scheduling variable for the levels with a gain schedule (see :class:`Level`),
            given to each at its tick: one number for all of them, or one entry per level
            (``None`` where a level's gains stay; an entry for a level without a schedule is
            ignored). ``None`` (default): every level keeps its gains.

        Returns
        -------
        float
            The innermost level's command.

        Raises
        ------
        ValueError
            If ``measurements`` or ``rates`` does not have one entry per level.

        Notes
        -----
        A ``dt`` that is not a finite number > 0 (NaN, inf, zero, negative, a bool) makes the
        tick a fault: no level runs, no level's interval grows, the previous command is
        returned, and :attr:`fault_count` counts it. The next good tick goes on as if the bad
        one had not been called.
        """
        levels = self.levels
        n = len(levels)
        try:
            n_m = len(measurements)
            n_r = n if rates is None else len(rates)
        except TypeError:
            raise TypeError(
                "measurements and rates must be sequences (one entry per level), got "
                f"{measurements!r} and {rates!r}"
            ) from None
        if n_m != n:
            raise ValueError(f"measurements needs one value per level ({n}), got {n_m}")
        if n_r != n:
            raise ValueError(f"rates needs one entry (a rate or None) per level ({n}), got {n_r}")
        per_level = False
        if schedule_value is not None and not isinstance(schedule_value, int | float):
            try:
                n_s = len(schedule_value)
            except TypeError:
                raise TypeError(
                    "schedule_value must be a number or a sequence (one entry per level), got "
                    f"{schedule_value!r}"
                ) from None
            if n_s != n:
                raise ValueError(
                    f"schedule_value needs one entry (a number or None) per level ({n}), got {n_s}"
                )
            per_level = True
        if dt is None:
            step = self._dt_fast
        elif dt.__class__ is float and 0.0 < dt < _INF:  # the common case, at no call's cost
            step = dt
        elif bad_interval(dt):
            self.fault_count += 1
            self.last_fault = FAULT_DT
            return levels[-1].output
        else:
            step = float(dt)
        count = self._count
        self._count = count + 1
        # 1. each due level, outer to inner, with the latest setpoint from above
        sp = setpoint
        for i, lv in enumerate(levels):
            lv._dt_sum += step
            if count % lv._divider == 0:
                m = measurements[i]
                r = None if rates is None else rates[i]
                pid = lv._pid
                x: float | None = None
                if schedule_value is not None and lv._scheduled:
                    x = schedule_value[i] if per_level else schedule_value  # type: ignore[index,assignment]
                if x is not None:
                    if lv._reverse:
                        out = pid.update(
                            -sp, -m, lv._dt_sum, None if r is None else -r, schedule_value=x
                        )
                    else:
                        out = pid.update(sp, m, lv._dt_sum, r, schedule_value=x)
                elif lv._reverse:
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
            pid = lv._pid
            if blocked != lv._blocked:  # report changes only: most ticks nothing changes
                lv._blocked = blocked
                pid.set_saturation(blocked)
            own = pid.saturation
            direction = own if own else blocked
            blocked = -direction if lv._reverse else direction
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
        """Every level's values, in :meth:`record_names` order."""
        out: list[float] = []
        for lv in self.levels:
            c = lv.pid.components
            out += [lv.setpoint, lv.measurement, lv.output, c.p, c.i, c.d, float(c.saturated)]
        return tuple(out)

    def __repr__(self) -> str:
        return f"Cascade({self.levels!r})"
