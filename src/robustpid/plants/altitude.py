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

    Checked at construction: ``mass``, ``thrust_max`` and ``sag_time`` finite and > 0;
    ``gravity``, ``drag`` and ``motor_tau`` finite and >= 0 (``motor_tau = 0``: no lag);
    ``battery_sag`` in ``[0, 1)``.

    **Battery sag.** As a LiPo battery discharges its voltage falls, and the motors give less
    thrust for the same command. ``battery_sag`` is the share of the thrust per command lost by
    the end of the discharge, reached linearly over ``sag_time`` from the start (the flight's
    clock, ``t = 0``) and kept after it: the thrust delivered is ``thrust_fraction(t)`` times
    the command. (At a fixed command a motor's speed goes roughly with the voltage and its
    thrust with the speed squared, so a 1-cell battery falling from 4.2 to 3.5 V costs about
    ``1 - (3.5 / 4.2)^2 = 31 %``.) Default 0: no sag, the plant as without it, to the bit.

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
    battery_sag : float
        The share of the thrust per command lost at the end of the discharge, in ``[0, 1)``.
    sag_time : float
        The time over which the thrust per command falls by ``battery_sag`` [s].
    """

    mass: float = 0.027  # [kg]
    gravity: float = 9.81  # [m/s^2]
    drag: float = 7.7e-3  # [kg/s] linear vertical drag
    thrust_max: float = 0.639  # [N]
    motor_tau: float = 0.03  # [s]
    battery_sag: float = 0.0  # share of the thrust per command lost by the end
    sag_time: float = 300.0  # [s]

    def __post_init__(self) -> None:
        _check_fields(
            self,
            positive=("mass", "thrust_max", "sag_time"),
            nonnegative=("gravity", "drag", "motor_tau", "battery_sag"),
        )
        if not self.battery_sag < 1.0:
            raise ValueError(
                f"AltitudeParams.battery_sag must be in [0, 1), got {self.battery_sag!r} (1 "
                "would leave no thrust)"
            )

    def thrust_fraction(self, t: float) -> float:
        """The thrust delivered per unit of command at time ``t`` (1 without sag).

        Parameters
        ----------
        t : float
            Time since the start of the discharge [s].
        """
        if self.battery_sag == 0.0:
            return 1.0
        share = min(max(t / self.sag_time, 0.0), 1.0)
        return 1.0 - self.battery_sag * share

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
        if p.battery_sag:
            thrust = u[0] * p.thrust_fraction(t)
            return [x[1], (thrust + w[0] - p.drag * x[1]) / p.mass - p.gravity]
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
