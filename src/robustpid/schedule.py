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
# one segment of the table, between breakpoints i and i + 1: (x_i, x_{i+1} - x_i, then for
# each of kp, ki, kd, setpoint_weight its value at x_i and its change to x_{i+1}; without a
# weight column the weight's value is None, its change 0)
_Segment = tuple[float, float, float, float, float, float, float, float, float | None, float]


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
    next one. The table is precomputed when it is made, so a lookup is one bisection and four
    multiply-adds (a controller does it inline at each tick whose value changed).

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
    # what lookup reads, precomputed once (see _precomputed)
    _table: tuple[float, float, tuple[float, ...], tuple[_Segment, ...], _Gains, _Gains] = field(
        init=False, repr=False, compare=False
    )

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
        set_(self, "_table", self._precomputed())

    def _precomputed(
        self,
    ) -> tuple[float, float, tuple[float, ...], tuple[_Segment, ...], _Gains, _Gains]:
        # (lowest accepted value, highest, the breakpoints, the segments, the gains at the
        # first and at the last breakpoint). The differences are those the interpolation
        # ``g[i] + (x - x[i]) / (x[i+1] - x[i]) * (g[i+1] - g[i])`` forms, in its order: a
        # lookup gives the same floats as that formula computed whole at each call.
        xs: tuple[float, ...] = self.breakpoints  # type: ignore[assignment]  # (checked)
        kp: tuple[float, ...] = self.kp  # type: ignore[assignment]
        ki: tuple[float, ...] = self.ki  # type: ignore[assignment]
        kd: tuple[float, ...] = self.kd  # type: ignore[assignment]
        b: tuple[float, ...] | None = self.setpoint_weight  # type: ignore[assignment]
        tol: float = self.tolerance  # type: ignore[assignment]
        segments = tuple(
            (
                xs[i],
                xs[i + 1] - xs[i],
                kp[i],
                kp[i + 1] - kp[i],
                ki[i],
                ki[i + 1] - ki[i],
                kd[i],
                kd[i + 1] - kd[i],
                None if b is None else b[i],
                0.0 if b is None else b[i + 1] - b[i],
            )
            for i in range(len(xs) - 1)
        )
        first = (kp[0], ki[0], kd[0], None if b is None else b[0])
        last = (kp[-1], ki[-1], kd[-1], None if b is None else b[-1])
        return (xs[0] - tol, xs[-1] + tol, xs, segments, first, last)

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
        xs: tuple[float, ...] = self.breakpoints  # type: ignore[assignment]  # (checked)
        gains = self.lookup(min(max(x, xs[0]), xs[-1]))
        assert gains is not None  # (a value inside the table)
        return gains

    def lookup(self, value: float) -> _Gains | None:
        """The gains at ``value`` (clamped to the table within the tolerance), or ``None``.

        ``None`` for a value that is not finite or lies beyond the range by more than
        :attr:`tolerance`: a bad reading, for which a controller holds its last gains.

        Parameters
        ----------
        value : float
            The scheduling variable [the variable's units].
        """
        # (called at every tick whose value changed: no validation, one bisection)
        low, high, xs, segments, first, last = self._table
        if not (low <= value <= high):  # (NaN fails both)
            return None
        if value <= xs[0]:
            return first
        if value >= xs[-1]:
            return last
        x0, width, kp, dkp, ki, dki, kd, dkd, b, db = segments[bisect.bisect_right(xs, value) - 1]
        w = (value - x0) / width
        return (kp + w * dkp, ki + w * dki, kd + w * dkd, None if b is None else b + w * db)
