"""The controllers: every law built from :class:`~robustpid.PID` loops, in one package.

Standard library only; a law takes its measurements and ``dt`` [s] as arguments and reads no
clock. The simulator's side of a controller (reading a plant's outputs by name, setpoints as
functions of time, the figures of a run) is in :mod:`robustpid.sim`.

- :mod:`~robustpid.controllers.cascades`: :func:`pendulum_cascade` and
  :func:`cartpole_cascade`, :class:`~robustpid.Cascade` factories with their gains derived on
  paper.
- :mod:`~robustpid.controllers.quadrotor`: the multicopter cascade in PX4's layout, one module
  per law: :class:`PositionControl` (50 Hz) -> :class:`AttitudeControl` (250 Hz) ->
  :class:`RateControl` (1 kHz) -> :class:`Mixer`, composed by :class:`QuadrotorCascade`, for a
  vehicle described by :class:`QuadrotorParams` (re-exported from
  :mod:`robustpid.plants.quadrotor`), and the quaternion helpers.
  :mod:`~robustpid.controllers.quadrotor.conventions` converts another simulator's
  quaternions, angular velocities and rotor coefficients to robustpid's.
- :mod:`~robustpid.controllers.waypoints`: :class:`WaypointPath`, a position setpoint with
  its velocity and acceleration feed-forward.
- :mod:`~robustpid.controllers.planar_quadrotor`: :class:`PlanarQuadrotorHover`.
- :mod:`~robustpid.controllers.lqr`: :class:`LQRController`, the pendulum benchmark's state
  feedback.
"""

from robustpid.controllers.cascades import cartpole_cascade, pendulum_cascade
from robustpid.controllers.lqr import LQRController
from robustpid.controllers.planar_quadrotor import PlanarQuadrotorHover
from robustpid.controllers.quadrotor import (
    FAULT_ATTITUDE,
    FAULT_INPUT,
    AttitudeControl,
    AttitudeStatus,
    Mixer,
    MixerStatus,
    PositionControl,
    PositionStatus,
    QuadrotorCascade,
    QuadrotorParams,
    RateControl,
    RateStatus,
    attitude_from_thrust,
    quaternion_multiply,
    rate_gains,
    tilt_of,
    yaw_quaternion,
)
from robustpid.controllers.quadrotor.conventions import (
    RAD_S_PER_RPM,
    RPM_PER_RAD_S,
    body_rates_from_world,
    coefficient_per_rad_s2,
    coefficient_per_rpm2,
    drag_torque_from_rpm,
    quadrotor_params_from_rpm,
    quaternion_from_xyzw,
    quaternion_to_xyzw,
    rad_s_to_rpm,
    rpm_to_rad_s,
    thrust_from_rpm,
    world_rates_from_body,
)
from robustpid.controllers.waypoints import WaypointPath

__all__ = [
    "FAULT_ATTITUDE",
    "FAULT_INPUT",
    "RAD_S_PER_RPM",
    "RPM_PER_RAD_S",
    "AttitudeControl",
    "AttitudeStatus",
    "LQRController",
    "Mixer",
    "MixerStatus",
    "PlanarQuadrotorHover",
    "PositionControl",
    "PositionStatus",
    "QuadrotorCascade",
    "QuadrotorParams",
    "RateControl",
    "RateStatus",
    "WaypointPath",
    "attitude_from_thrust",
    "body_rates_from_world",
    "cartpole_cascade",
    "coefficient_per_rad_s2",
    "coefficient_per_rpm2",
    "drag_torque_from_rpm",
    "pendulum_cascade",
    "quadrotor_params_from_rpm",
    "quaternion_from_xyzw",
    "quaternion_multiply",
    "quaternion_to_xyzw",
    "rad_s_to_rpm",
    "rate_gains",
    "rpm_to_rad_s",
    "thrust_from_rpm",
    "tilt_of",
    "world_rates_from_body",
    "yaw_quaternion",
]
