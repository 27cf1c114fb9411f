"""Simulated plants with honest physics; each documents its equations and parameter sources.

Plants know nothing of controllers: ``derivatives(t, x, u, w)`` and ``outputs(t, x, u)`` are
all a simulator needs. Plain floats, standard library only.
"""

from robustpid.plants.altitude import Altitude, AltitudeParams
from robustpid.plants.base import Plant, linearize, rk4_step
from robustpid.plants.cartpole import CartPole, CartPoleParams
from robustpid.plants.check import check_plant
from robustpid.plants.dc_motor import DCMotor, DCMotorParams
from robustpid.plants.linear import LinearPlant
from robustpid.plants.pendulum import Pendulum, PendulumParams
from robustpid.plants.planar_quadrotor import PlanarQuadrotor, PlanarQuadrotorParams
from robustpid.plants.quadrotor import Quadrotor, QuadrotorParams
from robustpid.plants.vibration import GyroVibration

__all__ = [
    "Altitude",
    "AltitudeParams",
    "CartPole",
    "CartPoleParams",
    "DCMotor",
    "DCMotorParams",
    "GyroVibration",
    "LinearPlant",
    "Pendulum",
    "PendulumParams",
    "PlanarQuadrotor",
    "PlanarQuadrotorParams",
    "Plant",
    "Quadrotor",
    "QuadrotorParams",
    "check_plant",
    "linearize",
    "rk4_step",
]
