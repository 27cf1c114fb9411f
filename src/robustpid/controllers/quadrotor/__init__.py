r"""The multicopter cascade: position -> velocity -> attitude -> body rate -> mixer.

Four small laws in the PX4 layout, one module each (each a class with setters,
``update(..., dt)``, read-only properties of its last outputs and a ``status`` getter), and
:class:`QuadrotorCascade` (:mod:`~robustpid.controllers.quadrotor.cascade`), which runs them at
their own rates from one call per 1 kHz tick:

============================  ========  ============================================================
law                           rate      in -> out
============================  ========  ============================================================
:class:`PositionControl`      50 Hz     position setpoint [m] -> velocity setpoint [m/s] (P,
                                        limited) -> acceleration [m/s^2] (PID per axis) -> thrust
                                        vector [N] (hover feed-forward, tilt and thrust limits)
:class:`AttitudeControl`      250 Hz    attitude setpoint (quaternion) -> body-rate setpoint
                                        [rad/s] (tilt-prioritised quaternion error, limited)
:class:`RateControl`          1 kHz     body-rate setpoint [rad/s], gyro -> body torques [N m]
:class:`Mixer`                1 kHz     collective [N] and torques [N m] -> rotor speeds [rad/s]
                                        (desaturation: roll/pitch before collective, yaw first
                                        to go) and per-axis saturation flags
============================  ========  ============================================================

Frames are those of :mod:`robustpid.plants.quadrotor`: world ENU, body FLU, quaternions scalar
first rotating body vectors into the world, rotors M1..M4 of the Crazyflie 2.x X frame.
:mod:`~robustpid.controllers.quadrotor.conventions` converts other simulators' quaternions
(scalar last), world-frame angular velocities and per-RPM^2 rotor coefficients.

Saturation passes outwards. The mixer reports, per axis (collective, roll, pitch, yaw) and
direction, what it could not deliver; the rate integrators do not wind that way
(:meth:`robustpid.PID.set_saturation`); a rate loop that is saturated (its own limit or the
mixer's) marks the attitude as saturated, and then the horizontal velocity integrators do not
grow in the direction they push; a collective the mixer had to cut (or the thrust limit) stops
the vertical velocity integrator that way.

Default gains and how they were found
-------------------------------------
All placed on the Crazyflie 2.x linearised at hover (:class:`~robustpid.plants.QuadrotorParams`:
``Ixx = 16.6e-6``, ``Izz = 29.3e-6`` kg m^2, rotor lag ``tau_m = 0.03`` s), level by level from
the inside out, so that each closed loop is at least 5 times faster than the one around it
(-3 dB bandwidths of the setpoint-to-output closed loops, computed with python-control on the
linear models below, including a 1 ms computation delay, the 100 Hz D filter and, for the
position level, a 10 ms delay for its 50 Hz hold):

- **Rate** (per axis ``J s (tau_m s + 1)`` from torque command to rate; :func:`rate_gains`):
  P on the error and D on the gyro are a state feedback of this second-order plant, which
  puts the closed loop's poles at ``w_n``, ``zeta``: ``kp = J tau_m w_n^2``,
  ``kd = J (2 zeta w_n tau_m - 1)``; ``ki = 5 kp`` trims. Roll and pitch ``w_n = 70`` rad/s,
  yaw ``40`` rad/s, ``zeta = 0.7``: roll ``kp = 2.44e-3`` N m s/rad, ``ki = 1.22e-2`` N m/rad,
  ``kd = 3.2e-5`` N m s^2/rad. Because D acts on the measurement, a rate-setpoint step gives
  no kick. Closed-loop bandwidth 79 rad/s (yaw 45), phase margin 59 deg. A rotor without
  lag (``motor_tau = 0``: a simulator that applies the commanded speed at once) or one fast
  enough to neglect gets ``kd = 0`` and ``kp = J w (1 - w tau_m)``, ``J w`` without lag (see
  :func:`rate_gains`).
- **Attitude**: P gains 10 (roll, pitch) and 4 (yaw) rad/s per rad; with the rate loop inside
  the tilt loop's bandwidth is 14.3 rad/s: **5.5 times** below the rate loop's (yaw 4.7 rad/s,
  9.5 times).
- **Position / velocity** (one level, run together at 50 Hz as PX4's pair: P on position giving
  the velocity setpoint, PI on velocity giving the acceleration, flown as a tilt ``a / g``):
  horizontal ``kp = 1.25`` 1/s, ``kv = 3.2`` 1/s, ``ki_v = 0.8`` 1/s^2 (on ``s^2`` the pair
  alone gives ``w_n = 2`` rad/s, ``zeta = 0.8``); with the attitude loop inside the closed
  loop's bandwidth is 2.33 rad/s: **6.1 times** below the attitude's. Vertical (the collective
  reaches the motors through the rotor lag only, 33 rad/s): ``kp = 2``, ``kv = 5``,
  ``ki_v = 2``, bandwidth 3.4 rad/s.

``tests/test_quadrotor_control.py`` recomputes these bandwidths with python-control and checks
the ratios, and measures each level on the nonlinear simulator.

The modules, one per law as PX4 lays them out: :mod:`~robustpid.controllers.quadrotor.quaternion`
(the quaternion helpers), :mod:`~robustpid.controllers.quadrotor.position`,
:mod:`~robustpid.controllers.quadrotor.attitude`, :mod:`~robustpid.controllers.quadrotor.rate`,
:mod:`~robustpid.controllers.quadrotor.mixer` and :mod:`~robustpid.controllers.quadrotor.cascade`;
every name is exported here and from :mod:`robustpid.controllers`.

Standard library only; time enters as ``dt`` [s].
"""

from robustpid.controllers.quadrotor._common import FAULT_ATTITUDE, FAULT_INPUT
from robustpid.controllers.quadrotor.attitude import AttitudeControl, AttitudeStatus
from robustpid.controllers.quadrotor.cascade import QuadrotorCascade
from robustpid.controllers.quadrotor.mixer import Mixer, MixerStatus
from robustpid.controllers.quadrotor.position import PositionControl, PositionStatus
from robustpid.controllers.quadrotor.quaternion import (
    attitude_from_thrust,
    quaternion_multiply,
    tilt_of,
    yaw_quaternion,
)
from robustpid.controllers.quadrotor.rate import RateControl, RateStatus, rate_gains
from robustpid.plants.quadrotor import QuadrotorParams

__all__ = [
    "FAULT_ATTITUDE",
    "FAULT_INPUT",
    "AttitudeControl",
    "AttitudeStatus",
    "Mixer",
    "MixerStatus",
    "PositionControl",
    "PositionStatus",
    "QuadrotorCascade",
    "QuadrotorParams",
    "RateControl",
    "RateStatus",
    "attitude_from_thrust",
    "quaternion_multiply",
    "rate_gains",
    "tilt_of",
    "yaw_quaternion",
]
