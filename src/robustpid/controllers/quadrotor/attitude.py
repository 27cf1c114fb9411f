"""The attitude level: tilt-prioritised quaternion P control, after PX4's ``AttitudeControl``.

It runs at 250 Hz in :class:`~robustpid.controllers.QuadrotorCascade`; its gains are derived in
:mod:`robustpid.controllers.quadrotor`. Standard library only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from robustpid._law import FAULT_NONE
from robustpid._validate import finite, nonnegative, positive
from robustpid.controllers.quadrotor._common import (
    FAULT_ATTITUDE,
    FAULT_INPUT,
    Quat,
    Vec3,
    _clamp,
    _triple,
    _vector,
)

__all__ = ["AttitudeControl", "AttitudeStatus"]


class AttitudeStatus(NamedTuple):
    """What :class:`AttitudeControl` computed last.

    Attributes
    ----------
    attitude_setpoint : (float, float, float, float)
        The full attitude setpoint (scalar-first quaternion).
    error : (float, float, float)
        The tilt-prioritised attitude error, body frame [rad] (about the rotation vector).
    rate_setpoint : (float, float, float)
        After the rate limits [rad/s].
    saturated : (bool, bool, bool)
        Per body axis, whether the rate limit cut the setpoint.
    """

    attitude_setpoint: Quat
    error: Vec3
    rate_setpoint: Vec3
    saturated: tuple[bool, bool, bool]


class AttitudeControl:
    """Tilt-prioritised quaternion attitude P controller, after PX4's ``AttitudeControl``.

    The error follows Brescianini, Hehn and D'Andrea (2013) as PX4 uses it: first the shortest
    rotation that brings the body ``z`` axis onto the desired one (the reduced attitude: right
    tilt, current heading), then the remaining rotation about ``z``, its angle scaled by
    ``yaw_weight`` (so a large yaw error never delays the tilt); the error vector is
    ``2 sign(q_e,w) vec(q_e)`` of ``q_e = q^-1 q_d'``, which takes the short way round (the yaw
    error is wrapped into ``(-pi, pi]``). ``rate_sp = K o e`` (the yaw gain divided by the
    weight, so small yaw errors see ``K_z``), plus the yaw-rate feed-forward, clamped to
    ``max_rates``.

    Parameters
    ----------
    gains : (float, float, float)
        ``K`` for roll, pitch, yaw [rad/s per rad], each finite and >= 0.
    max_rates : (float, float, float)
        Rate-setpoint limits [rad/s], each finite and > 0.
    yaw_weight : float
        In ``(0, 1]``: the share of the yaw error corrected together with the tilt.

    Attributes
    ----------
    fault_count : int
        Updates whose attitude was not finite: each returned the previous rate setpoint and
        changed nothing.
    last_fault : str
        The cause of the last one (``""`` if none).
    """

    def __init__(
        self,
        gains: tuple[float, float, float] = (10.0, 10.0, 4.0),
        max_rates: tuple[float, float, float] = (
            math.radians(220.0),
            math.radians(220.0),
            math.radians(120.0),
        ),
        yaw_weight: float = 0.4,
    ) -> None:
        self.set_yaw_weight(yaw_weight)
        self.set_gains(gains)
        self.set_max_rates(max_rates)
        self.reset()

    # -- setters
    def set_yaw_weight(self, yaw_weight: float) -> None:
        """Share of the yaw error corrected with the tilt, in ``(0, 1]``.

        Parameters
        ----------
        yaw_weight : float
            The share [-].
        """
        weight = finite("yaw_weight", yaw_weight)
        if not 0.0 < weight <= 1.0:
            raise ValueError(f"yaw_weight must be in (0, 1], got {weight!r}")
        self.yaw_weight = weight
        if hasattr(self, "gains"):
            self.set_gains(self.gains)

    def set_gains(self, gains: tuple[float, float, float]) -> None:
        """``K`` for roll, pitch, yaw [rad/s per rad], each finite and >= 0.

        Parameters
        ----------
        gains : (float, float, float)
            Roll, pitch and yaw gains [rad/s per rad].
        """
        kx, ky, kz = _triple("gains", gains, nonnegative)
        self.gains = (kx, ky, kz)
        self._kz = kz / self.yaw_weight

    def set_max_rates(self, max_rates: tuple[float, float, float]) -> None:
        """Rate-setpoint limits [rad/s], each finite and > 0.

        Parameters
        ----------
        max_rates : (float, float, float)
            Roll, pitch and yaw rate limits [rad/s].
        """
        self.max_rates = _triple("max_rates", max_rates, positive)

    def set_attitude_setpoint(
        self, attitude: Sequence[float], yaw_rate_feedforward: float = 0.0
    ) -> None:
        """The desired attitude (scalar-first quaternion, normalised here) and yaw rate [rad/s].

        Parameters
        ----------
        attitude : sequence of 4 float
            Desired attitude, a scalar-first quaternion, body to world.
        yaw_rate_feedforward : float
            Yaw rate added to the rate setpoint [rad/s].

        Raises
        ------
        TypeError, ValueError
            For a quaternion that is not 4 finite numbers, or is zero (no rotation), or a
            yaw rate that is not a finite number.
        """
        qw, qx, qy, qz = (
            finite(f"attitude[{i}]", v) for i, v in enumerate(_vector("attitude", attitude, 4))
        )
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not 0.0 < n < math.inf:
            raise ValueError(f"attitude setpoint must be a non-zero finite quaternion, got {n!r}")
        ff = finite("yaw_rate_feedforward", yaw_rate_feedforward)
        self._q_sp: Quat = (qw / n, qx / n, qy / n, qz / n)
        self._yaw_ff = ff

    def reset(self) -> None:
        """Level, zero outputs."""
        self._q_sp = (1.0, 0.0, 0.0, 0.0)
        self._yaw_ff = 0.0
        self._err: Vec3 = (0.0, 0.0, 0.0)
        self._rate_sp: Vec3 = (0.0, 0.0, 0.0)
        self._sat = (False, False, False)
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def error(self, attitude: Sequence[float]) -> Vec3:
        """The tilt-prioritised error [rad] (body frame) of ``attitude`` to the setpoint.

        Computed in the body frame: with ``q_f = q^-1 q_d`` and ``d`` its ``z`` axis (the
        desired thrust direction seen from the body), the reduced rotation is
        ``q_r = (1 + d_z, -d_y, d_x, 0)`` normalised (the shortest arc from ``e3`` to ``d``,
        the same rotation as the world-frame arc between the two ``z`` axes), the yaw part is
        ``q_r^-1 q_f``, and ``q_e = q_r (x) yaw part scaled by the weight``.

        Parameters
        ----------
        attitude : sequence of 4 float
            Measured attitude, a scalar-first unit quaternion, body to world.
        """
        aw, ax, ay, az = attitude
        bw, bx, by, bz = self._q_sp
        # q_f = conj(q) (x) q_d
        fw = aw * bw + ax * bx + ay * by + az * bz
        fx = aw * bx - ax * bw - ay * bz + az * by
        fy = aw * by + ax * bz - ay * bw - az * bx
        fz = aw * bz - ax * by + ay * bx - az * bw
        # the desired z axis in the body frame: third column of R(q_f)
        dx = 2.0 * (fx * fz + fw * fy)
        dy = 2.0 * (fy * fz - fw * fx)
        dz = 1.0 - 2.0 * (fx * fx + fy * fy)
        rw = 1.0 + dz
        if rw < 1e-6:  # upside down relative to the setpoint: no unique shortest arc
            s = 2.0 if fw >= 0.0 else -2.0
            return (s * fx, s * fy, s * fz)
        n = math.sqrt(rw * rw + dx * dx + dy * dy)
        rw, rx, ry = rw / n, -dy / n, dx / n
        # the yaw part conj(q_r) (x) q_f, a rotation about z: keep its w and z, canonical
        mw = rw * fw + rx * fx + ry * fy
        mz = rw * fz - rx * fy + ry * fx
        if mw < 0.0:
            mw, mz = -mw, -mz
        yw = self.yaw_weight
        if yw < 1.0:
            mw = 1.0 if mw > 1.0 else mw
            mz = -1.0 if mz < -1.0 else 1.0 if mz > 1.0 else mz
            mw, mz = math.cos(yw * math.acos(mw)), math.sin(yw * math.asin(mz))
        # q_e = q_r (x) (mw, 0, 0, mz); error = 2 sign(w) vec
        ew = rw * mw
        s = 2.0 if ew >= 0.0 else -2.0
        return (s * (rx * mw + ry * mz), s * (ry * mw - rx * mz), s * (rw * mz))

    def update(self, attitude: Sequence[float], dt: float = 0.0) -> Vec3:
        """The body-rate setpoint [rad/s] for the measured ``attitude``.

        A P law: ``dt`` [s] is accepted for the common interface and unused. A non-finite
        ``attitude`` returns the previous rate setpoint, changes nothing and is counted in
        :attr:`fault_count`.

        Parameters
        ----------
        attitude : sequence of 4 float
            Measured attitude, a scalar-first unit quaternion, body to world.
        dt : float
            Time since the previous update [s] (unused).
        """
        qw, qx, qy, qz = attitude[0], attitude[1], attitude[2], attitude[3]
        n2 = qw * qw + qx * qx + qy * qy + qz * qz
        if not 0.5 < n2 < 2.0 and n2 - n2 == 0.0:  # finite, but not a unit quaternion
            self.fault_count += 1  # (NaN and inf are counted below, as before)
            self.last_fault = FAULT_ATTITUDE
            return self._rate_sp
        err = self.error(attitude)
        ex, ey, ez = err
        kx, ky, _ = self.gains
        rx, ry, rz = self.max_rates
        wx, wy, wz = kx * ex, ky * ey, self._kz * ez + self._yaw_ff
        check = wx + wy + wz
        if check - check:  # NaN for a NaN or infinite attitude
            self.fault_count += 1
            self.last_fault = FAULT_INPUT
            return self._rate_sp
        self._err = err
        sat = (abs(wx) > rx, abs(wy) > ry, abs(wz) > rz)
        self._rate_sp = (_clamp(wx, -rx, rx), _clamp(wy, -ry, ry), _clamp(wz, -rz, rz))
        self._sat = sat
        return self._rate_sp

    @property
    def attitude_setpoint(self) -> Quat:
        """The attitude setpoint, a normalised scalar-first quaternion (read-only)."""
        return self._q_sp

    @property
    def rate_setpoint(self) -> Vec3:
        """The last rate setpoint, after the rate limits [rad/s] (read-only)."""
        return self._rate_sp

    @property
    def saturated(self) -> tuple[bool, bool, bool]:
        """Per body axis, whether the rate limit cut the last rate setpoint (read-only)."""
        return self._sat

    @property
    def status(self) -> AttitudeStatus:
        """The last step's setpoint, error, rate setpoint and rate-limit flags."""
        return AttitudeStatus(self._q_sp, self._err, self._rate_sp, self._sat)
