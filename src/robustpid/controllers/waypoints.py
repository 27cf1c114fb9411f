"""Setpoints that move: a waypoint path with a trapezoidal speed profile.

:class:`WaypointPath` gives a position setpoint, with its velocity and acceleration as the
position loop's feed-forward (:meth:`~robustpid.controllers.QuadrotorCascade.update` takes
both). Standard library only.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

from robustpid import _validate

__all__ = ["WaypointPath"]


def _is_sequence(value: object) -> bool:
    # a sized, indexable collection that is not a string (a list, a tuple, a numpy array)
    return (
        not isinstance(value, (str, bytes))
        and hasattr(value, "__len__")
        and hasattr(value, "__getitem__")
    )


class WaypointPath:
    """A position setpoint that flies straight between waypoints with a trapezoidal speed.

    From ``start`` [s] the setpoint leaves each waypoint for the next, accelerating at
    ``acceleration`` [m/s^2] up to ``speed`` [m/s] and braking to stop on the waypoint (a short
    leg never reaches the cruise speed); its velocity is offered to the position loop as
    feed-forward. It dwells at each reached waypoint for ``dwell`` [s]; before ``start`` and
    after the last waypoint it holds.

    Parameters
    ----------
    waypoints : sequence of (float, float, float)
        Positions [m], world ENU; the first is where the path starts.
    speed : float
        Cruise speed along each leg [m/s].
    acceleration : float
        Acceleration and braking [m/s^2].
    dwell : float
        Hold at each reached waypoint [s].
    start : float
        Departure from the first waypoint [s].

    Attributes
    ----------
    arrivals : list of float
        When the setpoint stops on each waypoint after the first [s].
    end : float
        The end of the last dwell [s].

    Raises
    ------
    TypeError, ValueError
        Unless there is at least one waypoint, each of three finite coordinates, ``speed`` and
        ``acceleration`` are finite and > 0, ``dwell`` finite and >= 0, ``start`` finite.
    """

    def __init__(
        self,
        waypoints: Sequence[Sequence[float]],
        speed: float = 0.5,
        acceleration: float = 1.0,
        dwell: float = 2.0,
        start: float = 1.0,
    ) -> None:
        if not _is_sequence(waypoints):
            raise TypeError(f"waypoints must be a sequence of (x, y, z), got {waypoints!r}")
        if not waypoints:
            raise ValueError("waypoints: need at least one")
        pts = []
        for i, p in enumerate(waypoints):
            if not _is_sequence(p) or len(p) != 3:
                raise TypeError(f"waypoints[{i}] must be (x, y, z), got {p!r}")
            x, y, z = (_validate.finite(f"waypoints[{i}][{j}]", p[j]) for j in range(3))
            pts.append((x, y, z))
        speed = _validate.positive("speed", speed)
        acceleration = _validate.positive("acceleration", acceleration)
        dwell = _validate.nonnegative("dwell", dwell)
        start = _validate.finite("start", start)
        self.waypoints = pts
        self.speed, self.acceleration = speed, acceleration
        # legs: (t0, duration, cruise speed, from, unit direction, length)
        self._legs: list[tuple[float, float, float, tuple[float, ...], tuple[float, ...], float]]
        self._legs = []
        self.arrivals: list[float] = []
        t = float(start)
        acc = self.acceleration
        for a, b in itertools.pairwise(pts):
            length = math.dist(a, b)
            if length == 0.0:
                continue
            v = min(self.speed, math.sqrt(acc * length))  # triangular if too short to cruise
            duration = length / v + v / acc
            unit = tuple((bi - ai) / length for ai, bi in zip(a, b, strict=True))
            self._legs.append((t, duration, v, a, unit, length))
            t += duration
            self.arrivals.append(t)
            t += dwell
        self.end = t

    def _along(self, tau: float, duration: float, v: float) -> tuple[float, float, float]:
        # distance [m], speed [m/s] and acceleration [m/s^2] at tau [s] into a leg
        acc = self.acceleration
        ta = v / acc
        if tau < ta:
            return 0.5 * acc * tau * tau, acc * tau, acc
        if tau < duration - ta:
            return 0.5 * v * ta + v * (tau - ta), v, 0.0
        rest = duration - tau
        return v * (duration - ta) - 0.5 * acc * rest * rest, acc * rest, -acc

    def __call__(
        self, t: float
    ) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
        """Setpoint ``(position [m], velocity [m/s], acceleration [m/s^2])`` at ``t`` [s]."""
        zero = (0.0, 0.0, 0.0)
        for t0, duration, v, a, u, length in self._legs:
            if t < t0:
                return a, zero, zero  # type: ignore[return-value]
            if t < t0 + duration:
                d, speed, accel = self._along(t - t0, duration, v)
                d = min(d, length)
                pos = (a[0] + u[0] * d, a[1] + u[1] * d, a[2] + u[2] * d)
                vel = (u[0] * speed, u[1] * speed, u[2] * speed)
                return pos, vel, (u[0] * accel, u[1] * accel, u[2] * accel)
        last = self.waypoints[-1]
        return last, zero, zero
