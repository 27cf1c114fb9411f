"""The rate level: per-axis body-rate PIDs on the gyro, after PX4's ``RateControl``.

It runs at 1 kHz in :class:`~robustpid.controllers.QuadrotorCascade`; :func:`rate_gains` places
its gains (derived in :mod:`robustpid.controllers.quadrotor`). Standard library only; time enters
as ``dt`` [s].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from robustpid._validate import integer, nonnegative, positive
from robustpid.controllers.quadrotor._common import Vec3, _triple
from robustpid.pid import PID
from robustpid.plants.quadrotor import QuadrotorParams

__all__ = ["RateControl", "RateStatus", "rate_gains"]

#: the rotor's closed-loop pole must be this many times faster than the rate loop's bandwidth
#: for :func:`rate_gains` to neglect the lag (the separation asked of every loop pair here)
_LAG_SEPARATION = 5.0


def rate_gains(
    inertia: float,
    motor_tau: float,
    bandwidth: float,
    zeta: float = 0.7,
    integral_ratio: float = 5.0,
) -> tuple[float, float, float]:
    """Rate-loop PID gains placing the poles of ``J s (tau_m s + 1)`` at ``bandwidth``, ``zeta``.

    With P on the rate error and D on the measured rate the closed loop from setpoint to rate
    has the characteristic polynomial ``J tau_m s^2 + (J + kd) s + kp``, and there are two
    cases:

    - **The pair** (``2 zeta w tau_m >= 1``, the Crazyflie's case): ``kp = J tau_m w^2`` and
      ``kd = J (2 zeta w tau_m - 1)`` give ``w^2 / (s^2 + 2 zeta w s + w^2)``.
    - **A fast rotor** (``w tau_m <= 1/6``, e.g. a lag-free simulated rotor, ``tau_m = 0``):
      the lag is neglected in the band that matters. ``kd = 0`` and
      ``kp = J w (1 - w tau_m)`` put one closed-loop pole exactly at ``-w``; the other, the
      rotor's, is at ``-(1/tau_m - w)``, at least 5 times faster (the separation asked of
      every loop pair in this cascade). As ``tau_m -> 0`` the gains tend continuously to
      ``kp = J w``, ``kd = 0``: the P law that makes the lag-free plant ``1 / (J s)`` the
      first-order loop ``w / (s + w)``. ``zeta`` does not apply (the poles are real).

    Between the two (``1/6 < w tau_m < 1 / (2 zeta)``) neither holds its promise (the pair
    would need ``kd < 0``; the rotor is too slow to neglect): a ``ValueError`` says which
    bandwidths suit the lag. ``ki = integral_ratio * kp`` adds a slow trim in both cases.

    Parameters
    ----------
    inertia : float
        About the axis [kg m^2], finite and > 0.
    motor_tau : float
        Rotor lag [s], finite and >= 0 (``0``: no lag).
    bandwidth : float
        ``w`` [rad/s], finite and > 0: at least ``1 / (2 zeta tau_m)`` (the pair) or at most
        ``1 / (6 tau_m)`` (a fast rotor).
    zeta : float
        Damping ratio of the pair, finite and > 0.
    integral_ratio : float
        ``ki / kp`` [1/s], finite and >= 0.

    Returns
    -------
    (float, float, float)
        ``(kp [N m s/rad], ki [N m/rad], kd [N m s^2/rad])``.

    Raises
    ------
    TypeError, ValueError
        For an argument of the wrong kind or out of range, a bandwidth that suits neither
        case, or gains that overflow.
    """
    j = positive("inertia", inertia)
    tau = nonnegative("motor_tau", motor_tau)
    w = positive("bandwidth", bandwidth)
    z = positive("zeta", zeta)
    ratio = nonnegative("integral_ratio", integral_ratio)
    if 2.0 * z * w * tau >= 1.0:  # the pair
        kp = j * tau * w * w
        kd = j * (2.0 * z * w * tau - 1.0)
    elif (1.0 + _LAG_SEPARATION) * w * tau <= 1.0:  # a fast rotor
        kp = j * w * (1.0 - w * tau)
        kd = 0.0
    else:
        raise ValueError(
            f"bandwidth {w:g} rad/s does not suit a rotor lag of {tau:g} s: too low to place "
            f"the pair (kd would be negative; needs >= 1/(2 zeta motor_tau) = "
            f"{1.0 / (2.0 * z * tau):.4g} rad/s) and too high to neglect the lag (needs <= "
            f"1/({1.0 + _LAG_SEPARATION:g} motor_tau) = {1.0 / ((1.0 + _LAG_SEPARATION) * tau):.4g}"
            " rad/s)"
        )
    ki = ratio * kp
    if not (math.isfinite(kp) and math.isfinite(ki) and math.isfinite(kd)):
        raise ValueError(
            f"rate gains overflow for inertia {j:g}, motor_tau {tau:g}, bandwidth {w:g}, "
            f"zeta {z:g}, integral_ratio {ratio:g}: ({kp!r}, {ki!r}, {kd!r})"
        )
    return (kp, ki, kd)


def _default_rate_gains(
    p: QuadrotorParams,
) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
    # roll, pitch and yaw rate gains for 70, 70 and 40 rad/s of rate bandwidth
    return (
        rate_gains(p.ixx, p.motor_tau, 70.0),
        rate_gains(p.iyy, p.motor_tau, 70.0),
        rate_gains(p.izz, p.motor_tau, 40.0),
    )


_ROLL_GAINS, _PITCH_GAINS, _YAW_GAINS = _default_rate_gains(QuadrotorParams())


class RateStatus(NamedTuple):
    """What :class:`RateControl` computed last.

    Attributes
    ----------
    rate_setpoint, rate : (float, float, float)
        Body rates [rad/s].
    torque : (float, float, float)
        Commanded torques [N m].
    p, i, d : (float, float, float)
        The PID terms per axis [N m].
    saturation : (int, int, int)
        Per axis, +1 / -1 where the PID's own limit or the mixer (as reported) held it.
    """

    rate_setpoint: Vec3
    rate: Vec3
    torque: Vec3
    p: Vec3
    i: Vec3
    d: Vec3
    saturation: tuple[int, int, int]


class RateControl:
    """Per-axis body-rate PIDs on the gyro, after PX4's ``RateControl``.

    D acts on the measured rate (no kick from a rate-setpoint step), low-passed; the integrals
    use clamp anti-windup against the torque limits and do not wind in a direction the mixer
    reports saturated (:meth:`set_saturation`, every tick).

    Parameters
    ----------
    gains_roll, gains_pitch, gains_yaw : (float, float, float)
        ``(kp, ki, kd)``: [N m s/rad], [N m/rad], [N m s^2/rad], each finite and >= 0.
    torque_limits : (float, float, float)
        Largest ``|torque|`` per axis [N m], each finite and > 0.
    derivative_cutoff_hz : float or None
        Low-pass on D [Hz] (``None``: unfiltered), as :class:`~robustpid.PID`'s.
    """

    def __init__(
        self,
        gains_roll: tuple[float, float, float] = _ROLL_GAINS,
        gains_pitch: tuple[float, float, float] = _PITCH_GAINS,
        gains_yaw: tuple[float, float, float] = _YAW_GAINS,
        torque_limits: tuple[float, float, float] = (0.0104, 0.0104, 0.0019),
        derivative_cutoff_hz: float = 100.0,
    ) -> None:
        gains = (
            _triple("gains_roll", gains_roll, nonnegative),
            _triple("gains_pitch", gains_pitch, nonnegative),
            _triple("gains_yaw", gains_yaw, nonnegative),
        )
        lims = _triple("torque_limits", torque_limits, positive)
        self.pids = tuple(
            PID(*g, output_limits=(-lim, lim), derivative_cutoff_hz=derivative_cutoff_hz)
            for g, lim in zip(gains, lims, strict=True)
        )
        self.torque_limits = lims
        self.reset()

    def set_saturation(self, roll: int, pitch: int, yaw: int) -> None:
        """The mixer's saturation per axis (+1: cannot give more torque, -1: less, 0).

        Parameters
        ----------
        roll, pitch, yaw : int
            Saturation about each body axis: +1, -1 or 0.
        """
        if not (
            roll.__class__ is int
            and pitch.__class__ is int
            and yaw.__class__ is int
            and -1 <= roll <= 1
            and -1 <= pitch <= 1
            and -1 <= yaw <= 1
        ):  # called on every change of the mixer's flags: the full check only off that path
            roll = integer("roll", roll, minimum=-1, maximum=1)
            pitch = integer("pitch", pitch, minimum=-1, maximum=1)
            yaw = integer("yaw", yaw, minimum=-1, maximum=1)
        flags = self._mixer_sat
        for k, s in enumerate((roll, pitch, yaw)):
            if s != flags[k]:
                flags[k] = s
                self.pids[k].set_saturation(s)

    def reset(self) -> None:
        """Clear the PIDs and the saturation reports."""
        for pid in self.pids:
            pid.reset()  # it clears the saturation reports too
        self._mixer_sat = [0, 0, 0]
        self._sp: Sequence[float] = (0.0, 0.0, 0.0)
        self._rate: Sequence[float] = (0.0, 0.0, 0.0)
        self._torque: Vec3 = (0.0, 0.0, 0.0)

    def update(self, rate_setpoint: Sequence[float], gyro: Sequence[float], dt: float) -> Vec3:
        """Torques [N m] for the body-rate setpoint [rad/s] and the gyro [rad/s], ``dt`` [s].

        Parameters
        ----------
        rate_setpoint : sequence of 3 float
            Body-rate setpoint [rad/s].
        gyro : sequence of 3 float
            Measured body rates [rad/s].
        dt : float
            Time since the previous update [s].
        """
        px, py, pz = self.pids
        torque = (
            px.update(rate_setpoint[0], gyro[0], dt),
            py.update(rate_setpoint[1], gyro[1], dt),
            pz.update(rate_setpoint[2], gyro[2], dt),
        )
        self._sp = rate_setpoint
        self._rate = gyro
        self._torque = torque
        return torque

    def saturated(self) -> bool:
        """Whether roll or pitch is held by a limit (own or the mixer's)."""
        f = self._mixer_sat
        return bool(f[0] or f[1] or self.pids[0].saturation or self.pids[1].saturation)

    @property
    def rate_setpoint(self) -> Sequence[float]:
        """The last update's body-rate setpoint [rad/s], as it was passed in (read-only)."""
        return self._sp

    @property
    def torque(self) -> Vec3:
        """The last update's torque commands [N m] (read-only)."""
        return self._torque

    @property
    def status(self) -> RateStatus:
        """The last step's rates, torques, PID terms and saturation flags."""
        cs = [pid.components for pid in self.pids]
        sat = tuple(c.saturated or m for c, m in zip(cs, self._mixer_sat, strict=True))
        sp, g = self._sp, self._rate
        return RateStatus(
            (sp[0], sp[1], sp[2]),
            (g[0], g[1], g[2]),
            self._torque,
            (cs[0].p, cs[1].p, cs[2].p),
            (cs[0].i, cs[1].i, cs[2].i),
            (cs[0].d, cs[1].d, cs[2].d),
            (sat[0], sat[1], sat[2]),
        )
