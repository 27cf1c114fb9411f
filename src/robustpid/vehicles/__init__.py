"""The quadrotor controllers under their earlier name: a re-export of robustpid.controllers.

Every controller lives in :mod:`robustpid.controllers`, the multicopter cascade in
:mod:`robustpid.controllers.quadrotor` (one module per law) with its conversions from other
simulators' conventions in :mod:`robustpid.controllers.quadrotor.conventions`. This module
exports the same objects under the names it has always had, so that code written as
``from robustpid.vehicles import QuadrotorCascade`` keeps working; new code imports from
:mod:`robustpid.controllers`. It holds no code of its own.
"""

from robustpid.controllers import (
    RAD_S_PER_RPM,
    RPM_PER_RAD_S,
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
    body_rates_from_world,
    coefficient_per_rad_s2,
    coefficient_per_rpm2,
    drag_torque_from_rpm,
    quadrotor_params_from_rpm,
    quaternion_from_xyzw,
    quaternion_multiply,
    quaternion_to_xyzw,
    rad_s_to_rpm,
    rate_gains,
    rpm_to_rad_s,
    thrust_from_rpm,
    tilt_of,
    world_rates_from_body,
    yaw_quaternion,
)

__all__ = [
    "RAD_S_PER_RPM",
    "RPM_PER_RAD_S",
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
    "body_rates_from_world",
    "coefficient_per_rad_s2",
    "coefficient_per_rpm2",
    "drag_torque_from_rpm",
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
