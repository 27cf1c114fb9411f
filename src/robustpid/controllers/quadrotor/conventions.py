r"""Conversions from other simulators' conventions to robustpid's (standard library only).

robustpid's conventions are those of :mod:`robustpid.plants.quadrotor`:

- attitude: a unit quaternion **scalar first**, ``(w, x, y, z)``, rotating body vectors into the
  world, ``v_world = R(q) v_body``;
- angular velocity: **body rates** ``(wx, wy, wz)`` [rad/s], what a gyro measures;
- rotors: speeds in **rad/s**; thrust ``F = kf w^2`` [N] and drag torque ``km w^2`` [N m] with
  ``kf`` [N/(rad/s)^2] and ``km`` [N m/(rad/s)^2] (:class:`~robustpid.plants.QuadrotorParams`
  keeps ``kf`` and ``torque_ratio = km / kf`` [m]).

Other tools often differ on each point. PyBullet (``getBasePositionAndOrientation``), ROS
messages and SciPy's ``Rotation.as_quat`` give quaternions scalar last, ``(x, y, z, w)``
(MuJoCo's are scalar first, as here); PyBullet's ``getBaseVelocity`` gives the angular velocity
in the world frame; drone simulators often state ``kf`` and ``km`` per RPM^2 and take rotor
commands in RPM. The functions below convert each of these, both ways.

Two kinds of value, two rules:

- **samples** (a quaternion, a rate, a speed: one per tick): a value of the wrong kind or
  length is an error (``TypeError``, ``ValueError``, naming the argument), but a non-finite
  value is passed on (NaN in, NaN out; an attitude that is zero or not finite gives NaN rates),
  so that one bad sample reaches :class:`~robustpid.controllers.QuadrotorCascade`, which counts
  it and holds its command, instead of raising in the middle of a control loop;
- **parameters** (``kf``, ``km``, a speed limit): checked in full, a ``ValueError`` for NaN,
  infinity, zero or a negative value.

Frames are not converted: check that the other tool's world is z-up (ENU here) and its body
frame x forward, y left, z up (FLU), and that its rotor order and spins match the diagram in
:mod:`robustpid.plants.quadrotor`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from robustpid import _validate
from robustpid._validate import positive, real
from robustpid.plants.quadrotor import QuadrotorParams

__all__ = [
    "RAD_S_PER_RPM",
    "RPM_PER_RAD_S",
    "body_rates_from_world",
    "coefficient_per_rad_s2",
    "coefficient_per_rpm2",
    "drag_torque_from_rpm",
    "quadrotor_params_from_rpm",
    "quaternion_from_xyzw",
    "quaternion_to_xyzw",
    "rad_s_to_rpm",
    "rpm_to_rad_s",
    "thrust_from_rpm",
    "world_rates_from_body",
]

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

#: One revolution per minute in rad/s: ``2 pi / 60``.
RAD_S_PER_RPM = math.pi / 30.0
#: One rad/s in revolutions per minute: ``60 / (2 pi)``.
RPM_PER_RAD_S = 30.0 / math.pi

_NAN = math.nan


def _numbers(name: str, value: object, size: int) -> list[float]:
    # a sequence of ``size`` real numbers (NaN and inf included: a sample is passed on)
    return [real(f"{name}[{i}]", v) for i, v in enumerate(_validate.sequence(name, value, size))]


# ---------------------------------------------------------------------------- quaternions


def quaternion_from_xyzw(quaternion: Sequence[float]) -> Quat:
    """A scalar-last quaternion ``(x, y, z, w)`` as robustpid's scalar-first ``(w, x, y, z)``.

    Only the order changes (no normalisation, no change of sign).

    Parameters
    ----------
    quaternion : sequence of 4 float
        ``(x, y, z, w)``, as PyBullet, ROS and SciPy give it.

    Returns
    -------
    (float, float, float, float)
        ``(w, x, y, z)``.

    Examples
    --------
    A yaw of 90 degrees (the body x axis pointing north), as PyBullet gives it:

    >>> s = math.sqrt(0.5)
    >>> quaternion_from_xyzw((0.0, 0.0, s, s)) == (s, 0.0, 0.0, s)
    True
    """
    x, y, z, w = _numbers("quaternion", quaternion, 4)
    return (w, x, y, z)


def quaternion_to_xyzw(quaternion: Sequence[float]) -> Quat:
    """A scalar-first ``(w, x, y, z)`` quaternion (robustpid's) as scalar-last ``(x, y, z, w)``.

    The inverse of :func:`quaternion_from_xyzw` (only the order changes).

    Parameters
    ----------
    quaternion : sequence of 4 float
        ``(w, x, y, z)``.

    Returns
    -------
    (float, float, float, float)
        ``(x, y, z, w)``.
    """
    w, x, y, z = _numbers("quaternion", quaternion, 4)
    return (x, y, z, w)


# ------------------------------------------------------------------------ angular velocity


def _rotation(attitude: Sequence[float]) -> list[list[float]] | None:
    # R(q / |q|), rows; None for a quaternion that is zero or not finite
    qw, qx, qy, qz = _numbers("attitude", attitude, 4)
    n2 = qw * qw + qx * qx + qy * qy + qz * qz
    if not 0.0 < n2 < math.inf:
        return None
    s = 2.0 / n2
    return [
        [1.0 - s * (qy * qy + qz * qz), s * (qx * qy - qw * qz), s * (qx * qz + qw * qy)],
        [s * (qx * qy + qw * qz), 1.0 - s * (qx * qx + qz * qz), s * (qy * qz - qw * qx)],
        [s * (qx * qz - qw * qy), s * (qy * qz + qw * qx), 1.0 - s * (qx * qx + qy * qy)],
    ]


def body_rates_from_world(angular_velocity: Sequence[float], attitude: Sequence[float]) -> Vec3:
    """Body rates (what a gyro measures) from an angular velocity in the world frame.

    ``omega_body = R(q)^T omega_world``, with ``R(q)`` the body-to-world rotation of the
    attitude (normalised here).

    Parameters
    ----------
    angular_velocity : sequence of 3 float
        In the world frame [rad/s] (e.g. PyBullet's ``getBaseVelocity(...)[1]``).
    attitude : sequence of 4 float
        Scalar first ``(w, x, y, z)``, body to world (convert a scalar-last one with
        :func:`quaternion_from_xyzw` first).

    Returns
    -------
    (float, float, float)
        ``(wx, wy, wz)`` about the body axes [rad/s]; NaN for an attitude that is zero or not
        finite.

    Examples
    --------
    Yawed 90 degrees (body x north, body y west), turning about the world's east axis: that is
    about the body's ``-y``:

    >>> s = math.sqrt(0.5)
    >>> [round(v, 12) for v in body_rates_from_world((1.0, 0.0, 0.0), (s, 0.0, 0.0, s))]
    [0.0, -1.0, 0.0]
    """
    wx, wy, wz = _numbers("angular_velocity", angular_velocity, 3)
    r = _rotation(attitude)
    if r is None:
        return (_NAN, _NAN, _NAN)
    return (
        r[0][0] * wx + r[1][0] * wy + r[2][0] * wz,
        r[0][1] * wx + r[1][1] * wy + r[2][1] * wz,
        r[0][2] * wx + r[1][2] * wy + r[2][2] * wz,
    )


def world_rates_from_body(body_rates: Sequence[float], attitude: Sequence[float]) -> Vec3:
    """The angular velocity in the world frame from body rates: ``R(q) omega_body``.

    The inverse of :func:`body_rates_from_world`.

    Parameters
    ----------
    body_rates : sequence of 3 float
        About the body axes [rad/s].
    attitude : sequence of 4 float
        Scalar first ``(w, x, y, z)``, body to world (normalised here).

    Returns
    -------
    (float, float, float)
        In the world frame [rad/s]; NaN for an attitude that is zero or not finite.
    """
    wx, wy, wz = _numbers("body_rates", body_rates, 3)
    r = _rotation(attitude)
    if r is None:
        return (_NAN, _NAN, _NAN)
    return (
        r[0][0] * wx + r[0][1] * wy + r[0][2] * wz,
        r[1][0] * wx + r[1][1] * wy + r[1][2] * wz,
        r[2][0] * wx + r[2][1] * wy + r[2][2] * wz,
    )


# ------------------------------------------------------------------------- rotor speeds


def rpm_to_rad_s(rpm: float) -> float:
    """A rotor speed in revolutions per minute as rad/s (``rpm * 2 pi / 60``).

    Parameters
    ----------
    rpm : float
        Rotor speed [rev/min].
    """
    return real("rpm", rpm) * RAD_S_PER_RPM


def rad_s_to_rpm(omega: float) -> float:
    """A rotor speed in rad/s as revolutions per minute (``omega * 60 / (2 pi)``).

    For :class:`~robustpid.controllers.QuadrotorCascade`'s commands to a simulator that takes RPM:
    ``[rad_s_to_rpm(w) for w in cascade.update(...)]``.

    Parameters
    ----------
    omega : float
        Rotor speed [rad/s].
    """
    return real("omega", omega) * RPM_PER_RAD_S


def coefficient_per_rad_s2(per_rpm2: float) -> float:
    """A rotor coefficient per RPM^2 (``kf`` [N/RPM^2] or ``km`` [N m/RPM^2]) per (rad/s)^2.

    ``F = c_rpm rpm^2 = c_rpm (60 / (2 pi))^2 w^2``, so ``c = c_rpm (30 / pi)^2``
    (about 91.19 times larger).

    Parameters
    ----------
    per_rpm2 : float
        The coefficient per RPM^2, finite and > 0.

    Examples
    --------
    A Crazyflie-like ``kf = 3.16e-10`` N/RPM^2 is 2.8816e-8 N/(rad/s)^2:

    >>> round(coefficient_per_rad_s2(3.16e-10), 12)
    2.8816e-08
    """
    return positive("per_rpm2", per_rpm2) * (RPM_PER_RAD_S * RPM_PER_RAD_S)


def coefficient_per_rpm2(per_rad_s2: float) -> float:
    """A rotor coefficient per (rad/s)^2 per RPM^2: the inverse of :func:`coefficient_per_rad_s2`.

    Parameters
    ----------
    per_rad_s2 : float
        The coefficient per (rad/s)^2 (``kf`` [N/(rad/s)^2], ``km`` [N m/(rad/s)^2]), finite
        and > 0.
    """
    return positive("per_rad_s2", per_rad_s2) * (RAD_S_PER_RPM * RAD_S_PER_RPM)


def _rpm(rpm: float) -> float:
    v = real("rpm", rpm)
    if v < 0.0:
        raise ValueError(f"rpm must be >= 0 (a rotor spins one way), got {v!r}")
    return v


def thrust_from_rpm(rpm: float, kf_per_rpm2: float) -> float:
    """A rotor's thrust ``kf rpm^2`` [N] from its speed [RPM] and ``kf`` [N/RPM^2].

    Parameters
    ----------
    rpm : float
        Rotor speed [RPM], >= 0 (NaN is passed on).
    kf_per_rpm2 : float
        Thrust coefficient [N/RPM^2], finite and > 0.

    Examples
    --------
    >>> round(thrust_from_rpm(15000.0, 3.16e-10), 9)  # 3.16e-10 * 15000^2
    0.0711
    """
    v = _rpm(rpm)
    return positive("kf_per_rpm2", kf_per_rpm2) * v * v


def drag_torque_from_rpm(rpm: float, km_per_rpm2: float) -> float:
    """A rotor's drag torque ``km rpm^2`` [N m] (about its axis, against its spin).

    Parameters
    ----------
    rpm : float
        Rotor speed [RPM], >= 0 (NaN is passed on).
    km_per_rpm2 : float
        Drag-torque coefficient [N m/RPM^2], finite and > 0.
    """
    v = _rpm(rpm)
    return positive("km_per_rpm2", km_per_rpm2) * v * v


_FROM_RPM = ("kf", "torque_ratio", "omega_max")


def quadrotor_params_from_rpm(
    kf_per_rpm2: float, km_per_rpm2: float, max_rpm: float, **fields: Any
) -> QuadrotorParams:
    """:class:`~robustpid.plants.QuadrotorParams` from rotor coefficients stated per RPM^2.

    ``kf = kf_rpm (30 / pi)^2``, ``torque_ratio = km_rpm / kf_rpm`` (the factor cancels) and
    ``omega_max = max_rpm pi / 30``; every other field is given by name (the Crazyflie 2.x's
    by default).

    Parameters
    ----------
    kf_per_rpm2 : float
        Thrust coefficient [N/RPM^2], finite and > 0.
    km_per_rpm2 : float
        Drag-torque coefficient [N m/RPM^2], finite and > 0.
    max_rpm : float
        Rotor speed limit [RPM], finite and > 0.
    **fields
        Other :class:`~robustpid.plants.QuadrotorParams` fields (``mass``, ``arm``,
        ``ixx``, ``motor_tau``, ...); not ``kf``, ``torque_ratio`` or ``omega_max``.

    Examples
    --------
    >>> p = quadrotor_params_from_rpm(3.16e-10, 7.94e-12, 30000.0, motor_tau=0.0)
    >>> round(p.kf, 12), round(p.omega_max, 4), round(p.torque_ratio, 9)
    (2.8816e-08, 3141.5927, 0.025126582)
    """
    kf = coefficient_per_rad_s2(kf_per_rpm2)
    km = positive("km_per_rpm2", km_per_rpm2)
    top = positive("max_rpm", max_rpm)
    known = {f.name for f in dataclasses.fields(QuadrotorParams)}
    for name in fields:
        if name in _FROM_RPM:
            raise TypeError(f"{name} is derived from the RPM coefficients: do not give it too")
        if name not in known:
            allowed = ", ".join(sorted(known - set(_FROM_RPM)))
            raise TypeError(f"QuadrotorParams has no field {name!r} (allowed: {allowed})")
    return QuadrotorParams(
        kf=kf,
        torque_ratio=km / positive("kf_per_rpm2", kf_per_rpm2),
        omega_max=top * RAD_S_PER_RPM,
        **fields,
    )
