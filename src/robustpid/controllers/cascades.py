"""Cascaded controllers for the pendulum and the cart-pole, with their gains derived on paper.

Standard library only: each factory returns a :class:`~robustpid.Cascade` built from
:class:`~robustpid.PID` levels. The quadrotor's cascade is in
:mod:`robustpid.controllers.quadrotor`.
"""

from __future__ import annotations

import math

from robustpid.cascade import Cascade, Level
from robustpid.pid import PID

__all__ = ["cartpole_cascade", "pendulum_cascade"]


def pendulum_cascade(
    *,
    inertia: float = 0.045,
    torque_limit: float = 1.0,
    rate_bandwidth: float = 80.0,
    angle_bandwidth: float = 10.0,
    max_rate: float = 10.0,
    rate_hz: float = 1000.0,
    angle_hz: float = 1000.0,
) -> Cascade:
    r"""Pivot pendulum: angle loop -> rate loop (on the gyro) -> torque.

    The rate loop is a PI on the measured rate: with ``I \dot\omega = \tau + m g l \theta`` its
    P gain ``k_r = I w_r`` closes the rate loop at ``w_r`` [rad/s], and its integral (``10 k_r``)
    takes over gravity's torque at an angle, so the angle settles without offset. The angle loop
    is a P gain ``k_a = w_a`` commanding a rate, limited to ``max_rate``: the two together are the
    PD ``tau = k_r k_a (theta_sp - theta) - k_r omega`` on the linearisation, whose poles for
    the defaults (80 and 10 rad/s, ``I = 0.045``) are at -11.1 and -68.9 rad/s. Closed, the rate
    loop's bandwidth (83.5 rad/s) is 6.8 times the angle loop's (12.3 rad/s): the frequency
    separation a cascade needs (computed with python-control in the tests). The angle bandwidth
    is 10 rad/s, not 12: in the pendulum benchmark at 12 the catch after the obstacle lets go
    touches both torque limits within a second in one episode of fifty (an "oscillation
    incident"), at 10 in none, for 0.03 s more stabilization time.

    While an obstacle holds the pendulum, the rate loop saturates and its integral stops (clamp);
    the saturation passes to the angle level, so neither winds.

    Parameters
    ----------
    inertia : float
        ``m l^2`` [kg m^2].
    torque_limit : float
        Motor torque limit [N m].
    rate_bandwidth, angle_bandwidth : float
        ``w_r`` and ``w_a`` [rad/s].
    max_rate : float
        Limit of the rate setpoint [rad/s].
    rate_hz, angle_hz : float
        Loop rates [Hz].
    """
    k_r = inertia * rate_bandwidth
    angle = Level("angle", PID(angle_bandwidth, output_limits=(-max_rate, max_rate)), angle_hz)
    rate = Level(
        "rate",
        PID(
            k_r,
            10.0 * k_r,
            output_limits=(-torque_limit, torque_limit),
            derivative_cutoff_hz=None,
        ),
        rate_hz,
    )
    return Cascade([angle, rate])


def cartpole_cascade(
    *,
    force_limit: float = 10.0,
    max_tilt: float = math.radians(11.5),
    position_hz: float = 50.0,
    pole_hz: float = 200.0,
) -> Cascade:
    r"""Cart-pole: cart position -> pole angle -> force.

    **Signs.** A balanced pole leaning towards +x needs the cart to accelerate towards +x, so
    the position level is *direct*: a positive position error asks for a positive tilt
    ``theta_sp = k_x (x_sp - x) - k_v \dot x``. But to tilt the pole further towards +x the cart
    must first move towards -x, so the pole level is *reverse* acting:
    ``F = k_t (theta - theta_sp) + k_d \dot\theta``. The cart therefore starts every move by
    backing away (the plant is non-minimum phase: ``x/F`` has a zero in the right half plane near
    ``sqrt(3 g / (4 l))`` = 3.8 rad/s).

    **Gains.** The pole level (``k_t = 100`` N/rad, ``k_d = 10`` N s/rad) places the linearised
    pole at ``w_n`` = 11.4 rad/s, damping 0.64. Seen from the position level, a held tilt
    accelerates the cart by about 13.5 ``theta_sp`` m/s^2, so ``k_x = 0.05`` rad/m and
    ``k_v = 0.1`` rad s/m put the position loop near 0.8 rad/s: well below both the pole loop
    and the right-half-plane zero, which is what limits it (gains several times higher, found
    by simulation, oscillate or diverge). The tilt command is limited to ``max_tilt``.

    Parameters
    ----------
    force_limit : float
        Force limit [N] (the classic 10 N).
    max_tilt : float
        Limit of the tilt setpoint [rad].
    position_hz, pole_hz : float
        Loop rates [Hz].
    """
    position = Level(
        "position", PID(0.05, 0.0, 0.1, output_limits=(-max_tilt, max_tilt)), position_hz
    )
    pole = Level(
        "pole",
        PID(100.0, 0.0, 10.0, output_limits=(-force_limit, force_limit)),
        pole_hz,
        reverse=True,
    )
    return Cascade([position, pole])
