"""What the quadrotor's laws share: vector types, fault causes and the checks of their inputs."""

from __future__ import annotations

import math
from collections.abc import Callable

from robustpid import _validate
from robustpid._validate import nonnegative, positive
from robustpid.plants.quadrotor import QuadrotorParams

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

_EPS = 1e-9
_INF = math.inf
_NO_SATURATION = (0, 0, 0, 0)

#: :attr:`QuadrotorCascade.last_fault` (and the laws'): a non-finite input sample
FAULT_INPUT = "non-finite setpoint, estimate, attitude, gyro or feed-forward"
#: :attr:`last_fault` for a measured attitude that is not a unit quaternion (norm^2 outside
#: (0.5, 2)): a zero or badly scaled quaternion from a failed estimator.
FAULT_ATTITUDE = "attitude is not a unit quaternion"


def _vector(name: str, value: object, size: int) -> list[object]:
    # a sequence of ``size`` values (checked one by one by the caller)
    return _validate.sequence(name, value, size)


def _triple(name: str, value: object, check: Callable[[str, object], float]) -> Vec3:
    a, b, c = (check(f"{name}[{i}]", v) for i, v in enumerate(_vector(name, value, 3)))
    return (a, b, c)


def _params(value: object) -> QuadrotorParams:
    # the vehicle, with the values the controller divides by or takes roots of
    if value is None:
        return QuadrotorParams()
    if not isinstance(value, QuadrotorParams):
        raise TypeError(
            f"params must be a QuadrotorParams or None, got {value!r} ({type(value).__name__})"
        )
    for name in ("mass", "gravity", "ixx", "iyy", "izz", "arm", "kf", "torque_ratio", "omega_max"):
        positive(f"params.{name}", getattr(value, name))
    nonnegative("params.motor_tau", value.motor_tau)
    return value


def _law(name: str, value: object, cls: type) -> None:
    if value is not None and not isinstance(value, cls):
        raise TypeError(
            f"{name} must be a {cls.__name__} or None, got {value!r} ({type(value).__name__})"
        )


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v
