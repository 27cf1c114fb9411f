"""The vertical axis of a quadrotor: thrust against gravity, with a real velocity state."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from robustpid.plants.base import Plant, _check_fields, _check_params

__all__ = ["Altitude", "AltitudeParams"]


@dataclass(frozen=True)
class AltitudeParams:
    """Vertical-axis parameters of a Crazyflie 2.x.

    Mass 0.027 kg and total thrust 0 .. 0.639 N (four motors at full PWM) from J. Förster,
    "System Identification of the Crazyflie 2.0 Nano Quadrocopter" (ETH Zürich, 2015); the
    vertical drag 7.7e-3 kg/s derived from Förster's rotor-drag coefficient at hover. The thrust
    limits and the motor lag (0.03 s, the UTIAS drone-models value, not identified) belong to the
    actuator: :func:`robustpid.sim.default_simulator` uses them.

    Checked at construction: ``mass`` and ``thrust_max`` finite and > 0; ``gravity``,
    ``drag`` and ``motor_tau`` finite and >= 0 (``motor_tau = 0``: no lag).

    Attributes
    ----------
    mass : float
        Vehicle mass [kg].
    gravity : float
        Gravitational acceleration [m/s^2].
    drag : float
        Linear vertical drag coefficient [kg/s].
    thrust_max : float
        Total thrust at full command, for the actuator [N].
    motor_tau : float
        First-order lag of the thrust, for the actuator [s]; 0: no lag.
    """

    mass: float = 0.027  # [kg]
    gravity: float = 9.81  # [m/s^2]
    drag: float = 7.7e-3  # [kg/s] linear vertical drag
    thrust_max: float = 0.639  # [N]
    motor_tau: float = 0.03  # [s]

    def __post_init__(self) -> None:
        _check_fields(
            self,
            positive=("mass", "thrust_max"),
            nonnegative=("gravity", "drag", "motor_tau"),
        )

    @property
    def hover_thrust(self) -> float:
        """``m g`` [N]."""
        return self.mass * self.gravity


class Altitude(Plant):
    r"""Point mass on a vertical line pushed by thrust: ``m \ddot z = T - m g - c \dot z + F_d``.

    State ``z`` [m] (height above the ground) and ``vz`` [m/s]; input ``thrust`` [N]; disturbance
    ``force`` [N] (e.g. a downdraft). The ground is an inelastic contact at ``z = 0``. Outputs:
    ``z`` (a range sensor) and ``vz``.

    Parameters
    ----------
    params : AltitudeParams, optional
        The physical parameters (default: a Crazyflie 2.x, ``AltitudeParams()``).
    """

    name = "altitude"
    state_names = ("z", "vz")
    input_names = ("thrust",)
    disturbance_names = ("force",)
    output_names = ("z", "vz")

    def __init__(self, params: AltitudeParams | None = None) -> None:
        self.params = p = AltitudeParams() if params is None else params
        _check_params(p, AltitudeParams, "Altitude")

    def derivatives(
        self, t: float, x: Sequence[float], u: Sequence[float], w: Sequence[float]
    ) -> list[float]:
        """``[vz, az]``."""
        p = self.params
        return [x[1], (u[0] + w[0] - p.drag * x[1]) / p.mass - p.gravity]

    def post_step(self, x: list[float]) -> None:
        """The ground: no height below zero, no velocity into it."""
        if x[0] < 0.0:
            x[0] = 0.0
            if x[1] < 0.0:
                x[1] = 0.0

    def outputs(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        """``[z, vz]``."""
        return [x[0], x[1]]
