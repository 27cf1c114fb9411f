"""The position level: position P -> velocity PID -> thrust vector, after PX4's ``PositionControl``.

It runs at 50 Hz in :class:`~robustpid.controllers.QuadrotorCascade`; its gains are derived in
:mod:`robustpid.controllers.quadrotor`. Standard library only; time enters as ``dt`` [s].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from robustpid._validate import finite, flag, integer, nonnegative, positive
from robustpid._validate import limits as _limits
from robustpid.controllers.quadrotor._common import Vec3, _clamp, _triple
from robustpid.controllers.quadrotor.quaternion import _body_z
from robustpid.pid import PID

__all__ = ["PositionControl", "PositionStatus"]


class PositionStatus(NamedTuple):
    """What :class:`PositionControl` computed last.

    Attributes
    ----------
    velocity_setpoint : (float, float, float)
        After the velocity limits [m/s].
    acceleration_setpoint : (float, float, float)
        The velocity PIDs' outputs [m/s^2].
    thrust_vector : (float, float, float)
        After tilt and thrust limits, world frame [N].
    saturation : (int, int, int)
        Per world axis, +1 / -1 if the thrust vector's limits or the level below cut the
        command that way (the velocity integrators did not wind that way), else 0.
    """

    velocity_setpoint: Vec3
    acceleration_setpoint: Vec3
    thrust_vector: Vec3
    saturation: tuple[int, int, int]


class PositionControl:
    """Position P -> velocity PID -> thrust vector, after PX4's ``PositionControl``.

    ``v_sp = Kp (p_sp - p) + v_ff``, limited to ``max_velocity_xy`` (norm of the horizontal
    part) and ``[-max_velocity_down, max_velocity_up]``; ``a_sp = PID_v(v_sp, v)`` per axis;
    ``F = m (a_sp + g e3)`` (the hover thrust ``m g`` as feed-forward), its vertical part kept
    within ``thrust_limits``, its tilt within ``max_tilt`` and its norm below the maximum
    thrust by shortening the horizontal part (altitude before position, as PX4). The
    collective for the current attitude is ``F . b_z`` (:meth:`collective`): for the commanded
    tilt this is ``m (g + a_z) / cos(tilt)``, the tilt compensation.

    Parameters
    ----------
    mass : float
        [kg], finite and > 0.
    gravity : float
        [m/s^2], finite and > 0.
    position_gain_xy, position_gain_z : float
        ``Kp`` [1/s], finite and >= 0.
    velocity_gains_xy, velocity_gains_z : (float, float, float)
        ``(kp, ki, kd)`` of the velocity PIDs: [1/s], [1/s^2], [-] (D on the measured velocity),
        each finite and >= 0.
    max_velocity_xy, max_velocity_up, max_velocity_down : float
        Velocity limits [m/s], each finite and > 0.
    max_acceleration_xy : float
        Limit of each horizontal velocity PID's output [m/s^2], finite and > 0.
    max_tilt : float
        Largest tilt of the thrust vector [rad], in ``(0, pi/2)``.
    thrust_limits : (float, float)
        ``(min, max)`` collective [N]: ``0 <= min < m g < max`` (the vehicle must be able to
        hover, climb and descend).

    Raises
    ------
    TypeError, ValueError
        For a value of the wrong kind or out of its range, naming the parameter.
    """

    def __init__(
        self,
        mass: float = 0.027,
        gravity: float = 9.81,
        *,
        position_gain_xy: float = 1.25,
        position_gain_z: float = 2.0,
        velocity_gains_xy: tuple[float, float, float] = (3.2, 0.8, 0.0),
        velocity_gains_z: tuple[float, float, float] = (5.0, 2.0, 0.0),
        max_velocity_xy: float = 1.5,
        max_velocity_up: float = 1.0,
        max_velocity_down: float = 0.8,
        max_acceleration_xy: float = 6.0,
        max_tilt: float = math.radians(35.0),
        thrust_limits: tuple[float, float] = (0.064, 0.575),
    ) -> None:
        # -- parameters
        self.mass = positive("mass", mass)
        self.gravity = positive("gravity", gravity)
        self.position_gain_xy = nonnegative("position_gain_xy", position_gain_xy)  # [1/s]
        self.position_gain_z = nonnegative("position_gain_z", position_gain_z)  # [1/s]
        gains_xy = _triple("velocity_gains_xy", velocity_gains_xy, nonnegative)
        gains_z = _triple("velocity_gains_z", velocity_gains_z, nonnegative)
        # -- limits
        self.max_velocity_xy = positive("max_velocity_xy", max_velocity_xy)  # [m/s]
        self.max_velocity_up = positive("max_velocity_up", max_velocity_up)  # [m/s]
        self.max_velocity_down = positive("max_velocity_down", max_velocity_down)  # [m/s]
        self.set_max_tilt(max_tilt)
        a_xy = positive("max_acceleration_xy", max_acceleration_xy)  # [m/s^2]
        # -- the velocity PIDs [m/s] -> [m/s^2]
        self.vx_pid = PID(*gains_xy, output_limits=(-a_xy, a_xy))
        self.vy_pid = PID(*gains_xy, output_limits=(-a_xy, a_xy))
        self.vz_pid = PID(*gains_z)
        self.set_thrust_limits(thrust_limits)  # and the vertical acceleration limits from them
        self.reset()

    # -- setters
    def set_max_tilt(self, max_tilt: float) -> None:
        """Largest tilt of the thrust vector [rad], in ``(0, pi/2)``.

        Parameters
        ----------
        max_tilt : float
            The tilt limit [rad].
        """
        tilt = finite("max_tilt", max_tilt)
        if not 0.0 < tilt < 0.5 * math.pi:
            raise ValueError(f"max_tilt must be in (0, pi/2) rad, got {tilt!r}")
        self.max_tilt = tilt
        self._tan_tilt = math.tan(tilt)

    def set_thrust_limits(self, limits: tuple[float, float]) -> None:
        """``(min, max)`` collective thrust [N], ``0 <= min < m g < max``.

        The weight ``m g`` must lie strictly inside: a vehicle that cannot exceed its weight
        cannot climb, and one that cannot go below it cannot descend.

        Parameters
        ----------
        limits : (float, float)
            Smallest and largest collective thrust [N].
        """
        lo_, hi_ = _limits("thrust_limits", limits, finite_bounds=True)
        if lo_ is None or hi_ is None:
            raise ValueError(f"thrust_limits needs both bounds, got {limits!r}")
        lo, hi = lo_, hi_
        if lo < 0.0:
            raise ValueError(f"thrust_limits: min must be >= 0 N, got {lo!r}")
        weight = self.mass * self.gravity
        if not lo < weight < hi:
            raise ValueError(
                f"thrust_limits {limits!r} must contain the weight m g = {weight:.6g} N "
                f"(mass={self.mass!r} kg, gravity={self.gravity!r} m/s^2) "
                "strictly (min < m g < max), else the vehicle cannot hover, climb and descend"
            )
        self.thrust_limits = (lo, hi)
        g = self.gravity
        self.vz_pid.output_limits = (lo / self.mass - g, hi / self.mass - g)

    def set_saturation(self, horizontal: bool, vertical: int) -> None:
        """Report the saturation of the levels below.

        ``horizontal`` (a bool): the tilt cannot follow (attitude or rate loop saturated);
        ``vertical`` (+1, -1, 0): the collective could not be delivered that way (the mixer
        cut it). Held until changed; used by the next :meth:`update`.

        Parameters
        ----------
        horizontal : bool
            Whether the tilt cannot follow.
        vertical : int
            +1: no more collective thrust; -1: no less; 0: none.
        """
        if horizontal.__class__ is not bool:
            horizontal = flag("horizontal", horizontal)
        if not (vertical.__class__ is int and -1 <= vertical <= 1):
            vertical = integer("vertical", vertical, minimum=-1, maximum=1)
        self._below_xy = horizontal
        self._below_z = vertical

    def reset(self) -> None:
        """Clear the PIDs, the saturation reports and the outputs."""
        for pid in (self.vx_pid, self.vy_pid, self.vz_pid):
            pid.reset()
        self._below_xy = False
        self._below_z = 0
        self._sat = (0, 0, 0)
        self._v_sp: Vec3 = (0.0, 0.0, 0.0)
        self._a_sp: Vec3 = (0.0, 0.0, 0.0)
        self.thrust_vector: Vec3 = (0.0, 0.0, self.mass * self.gravity)

    def update(
        self,
        position_setpoint: Sequence[float],
        position: Sequence[float],
        velocity: Sequence[float],
        dt: float,
        velocity_feedforward: Sequence[float] | None = None,
        acceleration_feedforward: Sequence[float] | None = None,
    ) -> Vec3:
        """One step: the thrust vector [N] (world frame) for the position setpoint [m].

        Parameters
        ----------
        position_setpoint, position : (float, float, float)
            [m], world ENU.
        velocity : (float, float, float)
            Measured velocity [m/s].
        dt : float
            Time since the last update [s].
        velocity_feedforward : (float, float, float) or None
            Added to the velocity setpoint before its limits [m/s] (a trajectory's velocity).
        acceleration_feedforward : (float, float, float) or None
            Added to the velocity loops' output inside their limits [m/s^2] (a trajectory's
            acceleration: the setpoint's braking is then followed, not lagged).
        """
        kxy, kz = self.position_gain_xy, self.position_gain_z
        vx_sp = kxy * (position_setpoint[0] - position[0])
        vy_sp = kxy * (position_setpoint[1] - position[1])
        vz_sp = kz * (position_setpoint[2] - position[2])
        if velocity_feedforward is not None:
            vx_sp += velocity_feedforward[0]
            vy_sp += velocity_feedforward[1]
            vz_sp += velocity_feedforward[2]
        vh = math.sqrt(vx_sp * vx_sp + vy_sp * vy_sp)
        if vh > self.max_velocity_xy:
            s = self.max_velocity_xy / vh
            vx_sp, vy_sp = vx_sp * s, vy_sp * s
        vz_sp = _clamp(vz_sp, -self.max_velocity_down, self.max_velocity_up)

        # accelerations; the integrators do not wind where the last step was cut
        sx, sy, sz = self._sat
        if self._below_xy:
            ox, oy = self.vx_pid.last_output, self.vy_pid.last_output
            sx = sx or (1 if ox > 0 else -1 if ox < 0 else 0)
            sy = sy or (1 if oy > 0 else -1 if oy < 0 else 0)
        sz = sz or self._below_z
        self.vx_pid.set_saturation(sx)
        self.vy_pid.set_saturation(sy)
        self.vz_pid.set_saturation(sz)
        if acceleration_feedforward is None:
            ax = self.vx_pid.update(vx_sp, velocity[0], dt)
            ay = self.vy_pid.update(vy_sp, velocity[1], dt)
            az = self.vz_pid.update(vz_sp, velocity[2], dt)
        else:
            fx, fy, fz_ff = acceleration_feedforward
            ax = self.vx_pid.update(vx_sp, velocity[0], dt, None, fx)
            ay = self.vy_pid.update(vy_sp, velocity[1], dt, None, fy)
            az = self.vz_pid.update(vz_sp, velocity[2], dt, None, fz_ff)

        # thrust vector: hover feed-forward, vertical within the thrust limits, then the tilt,
        # then the norm (by shortening the horizontal part: altitude first)
        m = self.mass
        lo, hi = self.thrust_limits
        fz = m * (az + self.gravity)
        sat_z = 0
        if fz >= hi:
            fz, sat_z = hi, 1
        elif fz <= lo:
            fz, sat_z = lo, -1
        fx, fy = m * ax, m * ay
        fh = math.sqrt(fx * fx + fy * fy)
        fh_max = fz * self._tan_tilt
        room = math.sqrt(max(hi * hi - fz * fz, 0.0))
        if room < fh_max:
            fh_max = room
        sat_x = sat_y = 0
        if fh > fh_max:
            s = fh_max / fh
            sat_x = 1 if fx > 0 else -1 if fx < 0 else 0
            sat_y = 1 if fy > 0 else -1 if fy < 0 else 0
            fx, fy = fx * s, fy * s
        self._sat = (sat_x, sat_y, sat_z)
        self._v_sp = (vx_sp, vy_sp, vz_sp)
        self._a_sp = (ax, ay, az)
        self.thrust_vector = (fx, fy, fz)
        return self.thrust_vector

    def collective(self, attitude: Sequence[float]) -> float:
        """The thrust vector projected on the body ``z`` of ``attitude`` [N], at least 0.

        Parameters
        ----------
        attitude : sequence of 4 float
            Measured attitude, a scalar-first unit quaternion, body to world.
        """
        bx, by, bz = _body_z(attitude)
        fx, fy, fz = self.thrust_vector
        c = fx * bx + fy * by + fz * bz
        return c if c > 0.0 else 0.0

    @property
    def velocity_setpoint(self) -> Vec3:
        """The last step's velocity setpoint, after the velocity limits [m/s] (read-only)."""
        return self._v_sp

    @property
    def acceleration_setpoint(self) -> Vec3:
        """The last step's velocity-PID outputs [m/s^2] (read-only)."""
        return self._a_sp

    @property
    def saturation(self) -> tuple[int, int, int]:
        """Per world axis, +1 / -1 where the last step's thrust vector was cut that way, else 0."""
        return self._sat

    @property
    def status(self) -> PositionStatus:
        """The last step's setpoints, thrust vector and saturation flags."""
        return PositionStatus(self._v_sp, self._a_sp, self.thrust_vector, self._sat)
