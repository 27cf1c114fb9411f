"""Ready-made closed loops: each plant with its default sensors, actuators and PID controller.

``simulate("pendulum", seconds=10)`` is the one short call; :func:`default_simulator` returns the
:class:`~robustpid.sim.Simulator` to adjust first. The gains are placed on each plant's
linearisation (stated per setup) and are meant as sane starting points, not optimal ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from robustpid import _validate
from robustpid.controllers import cartpole_cascade
from robustpid.pid import PID
from robustpid.sim.core import CascadeLoop, PIDLoop, SimResult, Simulator
from robustpid.sim.parts import RandomKicks, SetpointLike, _setpoint, steps
from robustpid.sim.rigs import (
    ALTITUDE,
    CARTPOLE,
    DC_MOTOR,
    PENDULUM,
    PLANAR_QUADROTOR,
    QUADROTOR,
    RIGS,
)
from robustpid.sim.vehicle_setups import _planar_quadrotor, _quadrotor

__all__ = ["PLANTS", "default_simulator", "simulate", "steps"]


def _pendulum(seed: int, setpoint: SetpointLike | None) -> tuple[Simulator, list[float]]:
    # The benchmark rig with its angle PID (PendulumRig.setup_gains: w_n = 15 rad/s,
    # zeta = 0.7, a small integral) and the gyro's rate as the derivative; random pushes.
    rig = PENDULUM
    loop = rig.loop("angle")
    limit = rig.torque_limit
    pid = PID(*rig.setup_gains(), output_limits=(-limit, limit), derivative_cutoff_hz=80.0)
    sp = setpoint if setpoint is not None else steps((0, 0.0), (2, math.radians(5)), (4, 0.0))
    ctrl = PIDLoop(
        pid,
        loop.measurement,
        loop.command,
        sp,
        rate_hz=rig.control_hz,
        rate_output=loop.rate_output,
        name=loop.name,
    )
    pushes = RandomKicks("omega", rig.push_rad_s, rig.push_interval_s, start=1.0)
    sim = rig.simulator([ctrl], outputs=loop.outputs, disturbances=[pushes], seed=seed)
    return sim, [math.radians(5.0), 0.0]


def _cartpole(seed: int, setpoint: SetpointLike | None) -> tuple[Simulator, list[float]]:
    # The cascade of robustpid.controllers.cartpole_cascade (position -> pole angle -> force,
    # gains, signs and rates explained there) moves the cart 1 m at t = 1 s while the pole
    # stays up.
    sp = setpoint if setpoint is not None else steps((0, 0.0), (1, 1.0))
    loop = CascadeLoop(
        cartpole_cascade(),
        ["x", "theta"],
        "force",
        sp,
        rates=["x_dot", "theta_dot"],
        name="cart",
    )
    return CARTPOLE.simulator([loop], seed=seed), [0.0, 0.0, 0.0, 0.0]


def _dc_motor(seed: int, setpoint: SetpointLike | None) -> tuple[Simulator, list[float]]:
    # The output position loop (DCMotorRig.position_gains); the PID limits its slew to
    # 2000 V/s.
    rig = DC_MOTOR
    loop = rig.loop("position")
    v = rig.voltage_limit
    pid = PID(
        *rig.position_gains(), output_limits=(-v, v), output_rate_limit=2000.0,
        derivative_cutoff_hz=rig.position_cutoff_hz,
    )  # fmt: skip
    sp = setpoint if setpoint is not None else steps((0, 0.0), (0.1, 1.0), (0.6, -1.0))
    ctrl = PIDLoop(pid, loop.measurement, loop.command, sp, rate_hz=rig.control_hz, name=loop.name)
    return rig.simulator([ctrl], outputs=loop.outputs, seed=seed), [0.0, 0.0]


def _altitude(seed: int, setpoint: SetpointLike | None) -> tuple[Simulator, list[float]]:
    # The demo's height PID (AltitudeRig.setup_gains), hover thrust as feed-forward, the
    # vertical speed (an estimator's) as the derivative; the rig's range sensor.
    rig = ALTITUDE
    loop = rig.loop("height")
    p = rig.params
    pid = PID(
        *rig.setup_gains(),
        output_limits=(0.0, p.thrust_max),
        feedforward=p.hover_thrust,
        output_rate_limit=5.0,
    )
    sp = setpoint if setpoint is not None else steps((0, 1.0), (5, 1.5))
    ctrl = PIDLoop(
        pid,
        loop.measurement,
        loop.command,
        sp,
        rate_hz=rig.control_hz,
        rate_output=loop.rate_output,
        name=loop.name,
    )
    return rig.simulator([ctrl], outputs=loop.outputs, seed=seed), [0.0, 0.0]


# the default closed loop of each rig (tests/test_rigs.py: one for every rig of RIGS)
_SETUPS: dict[str, Callable[[int, SetpointLike | None], tuple[Simulator, list[float]]]] = {
    ALTITUDE.name: _altitude,
    PENDULUM.name: _pendulum,
    CARTPOLE.name: _cartpole,
    DC_MOTOR.name: _dc_motor,
    PLANAR_QUADROTOR.name: _planar_quadrotor,
    QUADROTOR.name: _quadrotor,
}

#: Names accepted by :func:`simulate` and ``robustpid sim``: the rigs of
#: :data:`robustpid.sim.rigs.RIGS`, in its order.
PLANTS: tuple[str, ...] = tuple(RIGS)


def default_simulator(
    plant: str, *, seed: int = 0, setpoint: SetpointLike | None = None
) -> tuple[Simulator, list[float]]:
    """The default closed loop of ``plant`` and its initial state.

    Parameters
    ----------
    plant : str
        One of :data:`PLANTS`.
    seed : int
        Seed of the run's random draws, an integer >= 0.
    setpoint : float, callable or None
        The setup's main setpoint (a finite number or a function of time [s]); ``None`` for
        the setup's own schedule.

    Returns
    -------
    (Simulator, list of float)
        The closed loop and its initial state.
    """
    if not isinstance(plant, str) or plant not in _SETUPS:
        raise ValueError(f"unknown plant {plant!r}; choose from {PLANTS}")
    seed = _validate.integer("seed", seed, minimum=0)
    if setpoint is not None:
        setpoint = _setpoint("setpoint", setpoint)
    return _SETUPS[plant](seed, setpoint)


def simulate(
    plant: str,
    seconds: float = 10.0,
    *,
    seed: int = 0,
    setpoint: SetpointLike | None = None,
    on_divergence: str = "raise",
) -> SimResult:
    """Run ``plant``'s default closed loop for ``seconds`` [s] (finite, >= 0).

    ``seed`` and ``setpoint`` are those of :func:`default_simulator`, ``on_divergence`` that of
    :meth:`Simulator.run`.

    Parameters
    ----------
    plant : str
        Name of the setup (a key of :data:`PLANTS`).
    seconds : float
        Simulated duration [s].
    seed : int
        Seed of the run's random draws, an integer >= 0.
    setpoint : float, callable or None
        The setup's main setpoint (a number or a function of time [s]); ``None``: the setup's own.
    on_divergence : {"raise", "stop"}
        What to do when the state turns non-finite (see :meth:`Simulator.run`).
    """
    seconds = _validate.nonnegative("seconds", seconds)
    sim, x0 = default_simulator(plant, seed=seed, setpoint=setpoint)
    return sim.run(seconds, x0, on_divergence=on_divergence)
