"""Gain scheduling: a PID's gains as a table over a scheduling variable.

A :class:`GainSchedule` maps a scheduling variable (throttle, airspeed, battery voltage, the
thrust an actuator still gives per command, an operating point) to the gains ``kp``, ``ki``,
``kd`` (and optionally the setpoint weight), interpolated linearly between breakpoints. Attach
it with ``PID(..., schedule=GainSchedule(...))`` and give the variable with each update,
``pid.update(setpoint, measurement, dt, schedule_value=x)``: the controller takes the gains at
``x`` without a bump (the integral is re-seeded as on any retune, see
:attr:`robustpid.PID.tunings`).

Standard library only.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from robustpid import _validate

__all__ = ["GainSchedule"]

#: The share of the table's span by which the variable may leave it and still be clamped to
#: its edge (the default of ``GainSchedule(tolerance=None)``).
DEFAULT_TOLERANCE_SHARE = 0.1

_Gains = tuple[float, float, float, float | None]


def _column(name: str, values: object, n: int, default: float | None) -> tuple[float, ...] | None:
    # a gain column: a number for every breakpoint (a single number: the same at each), finite
    # and >= 0; None: ``default`` at each (None: no column)
    if values is None:
        return None if default is None else (default,) * n
    if isinstance(values, str | bytes) or not isinstance(values, Sequence):
        return (_validate.nonnegative(name, values),) * n
    if len(values) != n:
        raise ValueError(
            f"{name} has {len(values)} values for {n} breakpoints: give one per breakpoint"
        )
    return tuple(_validate.nonnegative(f"{name}[{i}]", v) for i, v in enumerate(values))


@dataclass(frozen=True)
class GainSchedule:
    """Gains interpolated over a scheduling variable.

    Parameters
    ----------
    breakpoints : sequence of float
        The values of the scheduling variable where the gains are given [the variable's units],
        at least two, finite and strictly increasing.
    kp, ki, kd : float or sequence of float
        The gains at each breakpoint (one per breakpoint), finite and >= 0; a single number is
        the same at every breakpoint. ``ki`` and ``kd`` default to 0.
    setpoint_weight : float or sequence of float or None
        The setpoint weight ``b`` at each breakpoint, finite and >= 0, or ``None`` (default):
        the controller's own weight is kept.
    tolerance : float or None
        How far [the variable's units] the variable may leave the table's range and still be
        clamped to its nearest edge (no fault). Beyond it the value is taken as a bad reading:
        the controller holds its last gains and counts a fault
        (``robustpid.pid.FAULT_SCHEDULE_RANGE``). ``None`` (default): 10 % of the table's span.
        ``math.inf``: every finite value is clamped.

    Notes
    -----
    Between breakpoints each gain is interpolated linearly, so the gains are continuous in the
    variable; outside the table they stay at the edge's values (the variable is clamped). A
    non-finite value holds the last gains and counts a fault
    (``robustpid.pid.FAULT_SCHEDULE``), as does one beyond the tolerance: in both cases the
    command is still computed, with the held gains. The controller runs with the gains it was
    built with until the first ``schedule_value``; assigning its gains by hand lasts until the
    next one.

    Examples
    --------
    >>> s = GainSchedule([0.5, 1.0], kp=[2.0, 1.0], ki=[1.0, 0.5])
    >>> s.gains_at(0.75)
    (1.5, 0.75, 0.0, None)
    >>> s.gains_at(0.45)  # clamped to the table
    (2.0, 1.0, 0.0, None)
    """

    # (each is stored as a tuple of floats, checked; the tolerance as a float)
    breakpoints: Sequence[float]
    kp: Sequence[float] | float = field(kw_only=True)
    ki: Sequence[float] | float | None = field(default=None, kw_only=True)
    kd: Sequence[float] | float | None = field(default=None, kw_only=True)
    setpoint_weight: Sequence[float] | float | None = field(default=None, kw_only=True)
    tolerance: float | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        points = self.breakpoints
        if isinstance(points, str | bytes) or not isinstance(points, Sequence):
            raise TypeError(f"breakpoints must be a sequence of numbers, got {points!r}")
        xs = tuple(_validate.finite(f"breakpoints[{i}]", x) for i, x in enumerate(points))
        if len(xs) < 2:
            raise ValueError(f"breakpoints needs at least two values, got {len(xs)}")
        for i in range(1, len(xs)):
            if not xs[i] > xs[i - 1]:
                raise ValueError(
                    f"breakpoints must be strictly increasing: breakpoints[{i}] = {xs[i]!r} "
                    f"follows {xs[i - 1]!r}"
                )
        n = len(xs)
        set_ = object.__setattr__
        set_(self, "breakpoints", xs)
        set_(self, "kp", _column("kp", self.kp, n, 0.0))
        set_(self, "ki", _column("ki", self.ki, n, 0.0))
        set_(self, "kd", _column("kd", self.kd, n, 0.0))
        set_(self, "setpoint_weight", _column("setpoint_weight", self.setpoint_weight, n, None))
        tol = self.tolerance
        if tol is None:
            tol = DEFAULT_TOLERANCE_SHARE * (xs[-1] - xs[0])
        elif tol != math.inf:
            tol = _validate.nonnegative("tolerance", tol)
        set_(self, "tolerance", float(tol))

    @property
    def range(self) -> tuple[float, float]:
        """The table's first and last breakpoints [the variable's units]."""
        return (self.breakpoints[0], self.breakpoints[-1])

    def gains_at(self, value: float) -> _Gains:
        """The gains ``(kp, ki, kd, setpoint_weight)`` at ``value``, clamped to the table.

        ``setpoint_weight`` is ``None`` when the table has none.

        Parameters
        ----------
        value : float
            The scheduling variable, finite [the variable's units].

        Raises
        ------
        ValueError
            If ``value`` is not finite (a controller holds its gains instead, see
            :meth:`lookup`).
        """
        x = _validate.finite("value", value)
        return self._interpolated(x)

    def lookup(self, value: float) -> _Gains | None:
        """The gains at ``value`` (clamped to the table within the tolerance), or ``None``.

        ``None`` for a value that is not finite or lies beyond the range by more than
        :attr:`tolerance`: a bad reading, for which a controller holds its last gains.

        Parameters
        ----------
        value : float
            The scheduling variable [the variable's units].
        """
        xs = self.breakpoints
        tol: float = self.tolerance  # type: ignore[assignment]  # (a float once checked)
        if not (xs[0] - tol <= value <= xs[-1] + tol):  # (NaN fails both)
            return None
        return self._interpolated(value)

    def _interpolated(self, x: float) -> _Gains:
        xs = self.breakpoints
        kp: tuple[float, ...] = self.kp  # type: ignore[assignment]  # (tuples once checked)
        ki: tuple[float, ...] = self.ki  # type: ignore[assignment]
        kd: tuple[float, ...] = self.kd  # type: ignore[assignment]
        b: tuple[float, ...] | None = self.setpoint_weight  # type: ignore[assignment]
        if x <= xs[0]:
            return (kp[0], ki[0], kd[0], None if b is None else b[0])
        if x >= xs[-1]:
            return (kp[-1], ki[-1], kd[-1], None if b is None else b[-1])
        j = bisect.bisect_right(xs, x)
        i = j - 1
        w = (x - xs[i]) / (xs[j] - xs[i])
        return (
            kp[i] + w * (kp[j] - kp[i]),
            ki[i] + w * (ki[j] - ki[i]),
            kd[i] + w * (kd[j] - kd[i]),
            None if b is None else b[i] + w * (b[j] - b[i]),
        )
