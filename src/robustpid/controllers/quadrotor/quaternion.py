"""Quaternion helpers of the quadrotor's laws: products, tilt, heading, attitude from thrust.

Quaternions are scalar first, ``(w, x, y, z)``, rotating body vectors into the world (the
frames of :mod:`robustpid.plants.quadrotor`). Standard library only; no function here raises
for a non-finite sample (NaN in, NaN out).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from robustpid.controllers.quadrotor._common import _EPS, Quat, Vec3

__all__ = ["attitude_from_thrust", "quaternion_multiply", "tilt_of", "yaw_quaternion"]


def quaternion_multiply(a: Sequence[float], b: Sequence[float]) -> Quat:
    """Hamilton product ``a (x) b`` of scalar-first quaternions.

    Parameters
    ----------
    a, b : sequence of 4 float
        The factors ``(w, x, y, z)``; ``a`` is applied after ``b``.
    """
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _body_z(q: Sequence[float]) -> Vec3:
    # third column of R(q): the body z axis (thrust direction) in the world
    qw, qx, qy, qz = q
    return (2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy))


def tilt_of(q: Sequence[float]) -> float:
    """Angle between the body ``z`` axis and the world's vertical [rad], in ``[0, pi]``.

    Parameters
    ----------
    q : sequence of 4 float
        Unit attitude quaternion ``(w, x, y, z)``, body to world.
    """
    c = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])
    return math.acos(-1.0 if c < -1.0 else 1.0 if c > 1.0 else c)


def yaw_quaternion(yaw: float) -> Quat:
    """The rotation by ``yaw`` [rad] about the world ``z`` axis (NaN for a non-finite yaw).

    Parameters
    ----------
    yaw : float
        Heading [rad].
    """
    if yaw - yaw:  # NaN or infinite: math.cos would raise for an infinity
        return (math.nan, 0.0, 0.0, math.nan)
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


def _from_matrix(
    r00: float,
    r01: float,
    r02: float,
    r10: float,
    r11: float,
    r12: float,
    r20: float,
    r21: float,
    r22: float,
) -> Quat:
    # unit quaternion of a rotation matrix (rows r0., r1., r2.), from its largest component
    trace = r00 + r11 + r22
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        return (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    if r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        return ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    if r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        return ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
    return ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)


def attitude_from_thrust(thrust: Sequence[float], yaw: float) -> Quat:
    """The attitude whose body ``z`` points along ``thrust`` and whose heading is ``yaw``.

    Parameters
    ----------
    thrust : (float, float, float)
        Desired thrust vector in the world frame [N] (any positive scale).
    yaw : float
        Heading [rad]: the body ``x`` axis lies in the vertical plane through
        ``(cos yaw, sin yaw, 0)``.

    Returns
    -------
    (float, float, float, float)
        Scalar-first unit quaternion. A vanishing thrust gives a level attitude; a
        non-finite thrust or yaw gives NaN (it never raises).
    """
    fx, fy, fz = thrust
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    if n < _EPS:
        zx, zy, zz = 0.0, 0.0, 1.0
    else:
        zx, zy, zz = fx / n, fy / n, fz / n
    # as PX4: x_d = y_c x z_d with y_c = (-sin, cos, 0) the heading's left, so the body x axis
    # stays in the heading's vertical plane; y_d = z_d x x_d
    if yaw - yaw:  # NaN or infinite: math.cos would raise for an infinity
        return (math.nan, math.nan, math.nan, math.nan)
    cx, cy = math.cos(yaw), math.sin(yaw)
    xx, xy, xz = cx * zz, cy * zz, -cy * zy - cx * zx
    nx = math.sqrt(xx * xx + xy * xy + xz * xz)
    if nx < _EPS:  # thrust horizontal: any x_d orthogonal to it will do
        xx, xy, xz, nx = 0.0, 0.0, 1.0, 1.0
    xx, xy, xz = xx / nx, xy / nx, xz / nx
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    return _from_matrix(xx, yx, zx, xy, yy, zy, xz, yz, zz)
