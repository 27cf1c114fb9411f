"""The quadrotors' closed loops in the simulator and the 6-DOF scenarios.

The 6-DOF quadrotor flies the full cascade of :mod:`robustpid.controllers.quadrotor` (position
50 Hz -> attitude 250 Hz -> body rate 1 kHz -> mixer) through :class:`QuadrotorCascadeLoop`;
:func:`quadrotor_scenario` builds the demonstrations (``steps``, ``square``,
``tilt-recovery``). The planar quadrotor flies the small hand-written stack of
:class:`~robustpid.PID` loops of :class:`~robustpid.controllers.PlanarQuadrotorHover` through
:class:`PlanarQuadrotorHoverLoop`. Its setups are ``"planar_quadrotor"`` and ``"quadrotor"`` of
:mod:`robustpid.sim.setups`: ``simulate("quadrotor", 10)`` takes off from the ground and hovers
at 1 m in a gust.

The loops here are the simulator's side of the controllers: they read the plant's outputs by
name, evaluate the setpoints as functions of time, write the commands and compute each run's
figures. The laws and their gains are in :mod:`robustpid.controllers`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from robustpid import _validate
from robustpid.analysis.response import tracking_error
from robustpid.controllers import PlanarQuadrotorHover, QuadrotorCascade, WaypointPath
from robustpid.plants.base import Plant
from robustpid.plants.planar_quadrotor import PlanarQuadrotor
from robustpid.plants.quadrotor import Quadrotor
from robustpid.sim.core import SimResult, Simulator, as_function
from robustpid.sim.parts import (
    Actuator,
    Gust,
    Sensor,
    SetpointLike,
    _is_sequence,
    _signal,
    steps,
)
from robustpid.sim.rigs import QUADROTOR

__all__ = [
    "SCENARIOS",
    "PlanarQuadrotorHoverLoop",
    "QuadrotorCascadeLoop",
    "quadrotor_scenario",
    "square_path",
]

_INNER_HZ = 500.0


def _as_function(
    value: SetpointLike | None, default: float, name: str = "setpoint"
) -> Callable[[float], float]:
    return as_function(default if value is None else value, name)


def tilt_angles(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    """:func:`robustpid.controllers.tilt_of` over arrays: the body z axis from the vertical [rad].

    Parameters
    ----------
    qx, qy : numpy.ndarray
        The x and y components of unit attitude quaternions (scalar first, body to world).
    """
    return np.arccos(np.clip(1.0 - 2.0 * (qx**2 + qy**2), -1.0, 1.0))


def _position_metrics(
    result: SimResult, name: str, axes: Sequence[str], tilt: np.ndarray, motors: np.ndarray
) -> dict[str, Any]:
    """The vehicle figures of a run from its signals: position errors, tilt, saturation."""
    pos = tracking_error(
        np.column_stack([result.signals[f"{name}.{ax}_sp"] - result.state(ax) for ax in axes])
    )
    z = result.state("z")
    airborne = np.flatnonzero(z > 0.05)
    landed_again = bool(airborne.size and np.any(z[airborne[0] :] <= 0.0))
    return {
        "rms_position_error_m": pos.rms,
        "max_position_error_m": pos.max_abs,
        "final_position_error_m": pos.final_abs,
        "max_tilt_deg": float(np.degrees(np.max(np.abs(tilt)))),
        "motor_saturation_share": float(np.mean(motors != 0)),
        "crashed": bool(landed_again or np.any(np.abs(tilt) > math.pi / 2)),
    }


class PlanarQuadrotorHoverLoop:
    """The :class:`~robustpid.controllers.PlanarQuadrotorHover` law as a simulator controller.

    Ticks at ``rate_hz`` (the pitch loop's rate; the law runs its position loops at 100 Hz);
    reads ``x``, ``z``, ``theta``, ``vx``, ``vz`` and ``omega`` from the plant's outputs (as the
    sensors give them) and writes the two rotor thrusts.

    Parameters
    ----------
    plant : PlanarQuadrotor
        The vehicle (for its parameters).
    altitude : float or callable
        Height setpoint [m], constant or a function of time [s].
    x_setpoint : float or callable
        Horizontal setpoint [m].
    rate_hz : float
        Pitch-loop rate [Hz]; the position loops run at 100 Hz (every ``rate_hz / 100`` ticks).
    name : str
        Prefix of the recorded signals.

    Setpoints are finite numbers or callables of one argument, ``rate_hz`` finite and > 0.
    """

    def __init__(
        self,
        plant: PlanarQuadrotor,
        altitude: SetpointLike = 1.0,
        x_setpoint: SetpointLike = 0.0,
        rate_hz: float = _INNER_HZ,
        name: str = "hover",
    ) -> None:
        if not isinstance(plant, PlanarQuadrotor):
            raise TypeError(f"plant must be a PlanarQuadrotor, got {plant!r}")
        self.params = plant.params
        self.rate_hz = _validate.positive("rate_hz", rate_hz)
        self.name = _signal("name", name)
        self.z_setpoint = _as_function(altitude, 1.0, "altitude")
        self.x_setpoint = _as_function(x_setpoint, 0.0, "x_setpoint")
        self.hover = PlanarQuadrotorHover(plant.params)
        self.record_names = self.hover.record_names
        self._ix = self._iz = self._ith = self._ivx = self._ivz = self._iom = 0
        self._iu1 = 0
        self._iu2 = 1
        self.reset()

    def bind(self, plant: Plant) -> None:
        """Find the signals."""
        self._ix, self._iz = plant.index("output", "x"), plant.index("output", "z")
        self._ith = plant.index("output", "theta")
        self._ivx, self._ivz = plant.index("output", "vx"), plant.index("output", "vz")
        self._iom = plant.index("output", "omega")
        self._iu1, self._iu2 = plant.index("input", "thrust1"), plant.index("input", "thrust2")

    def reset(self) -> None:
        """Reset every loop."""
        self.hover.reset()

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One pitch-loop tick; the position loops when due."""
        u[self._iu1], u[self._iu2] = self.hover.update(
            t,
            dt,
            self.x_setpoint(t),
            self.z_setpoint(t),
            y[self._ix],
            y[self._iz],
            y[self._ith],
            y[self._ivx],
            y[self._ivz],
            y[self._iom],
        )

    def record(self) -> Sequence[float]:
        """Setpoints, the collective [N], the torque [N m], the mixer's saturation flag."""
        return self.hover.record()

    def metrics(self, result: SimResult) -> dict[str, Any]:
        """Position errors [m], the largest pitch [deg], the mixer's saturation share, a crash."""
        return _position_metrics(
            result,
            self.name,
            ("x", "z"),
            result.state("theta"),
            result.signals[f"{self.name}.saturated"],
        )


def _planar_quadrotor(seed: int, setpoint: SetpointLike | None) -> tuple[Simulator, list[float]]:
    # Tedrake's vehicle takes off from the ground to hover at 1 m (or `setpoint`), held in x
    # against a gust (filtered noise, 0.1 N rms from 3 s). Rotors: 0 .. m g each with a 20 ms
    # lag; motion capture with 2 mm noise, a gyro with 0.01 rad/s noise.
    plant = PlanarQuadrotor()
    p = plant.params
    ctrl = PlanarQuadrotorHoverLoop(plant, altitude=1.0 if setpoint is None else setpoint)
    rotor = (0.0, p.thrust_max)
    sim = Simulator(
        plant,
        [ctrl],
        physics_hz=1000.0,
        actuators={
            "thrust1": Actuator(limits=rotor, lag_s=p.motor_tau),
            "thrust2": Actuator(limits=rotor, lag_s=p.motor_tau),
        },
        sensors={
            "x": Sensor(noise_std=0.002),
            "z": Sensor(noise_std=0.002),
            "omega": Sensor(noise_std=0.01),
        },
        disturbances=[Gust("force_x", sigma=0.1, tau=1.0, start=3.0)],
        seed=seed,
    )
    return sim, plant.initial_state()


# a position setpoint: t -> (position, velocity feed-forward or None[, acceleration feed-forward])
PositionSetpoint = Callable[[float], tuple[Any, ...]]


class QuadrotorCascadeLoop:
    """The full :class:`~robustpid.controllers.QuadrotorCascade` as a simulator controller.

    Ticks at the rate loop's 1 kHz; reads position, velocity, quaternion and gyro from the
    plant's outputs (as the sensors give them) and writes the four rotor-speed commands.

    Parameters
    ----------
    plant : Quadrotor
        The vehicle (its parameters size the cascade).
    setpoint : callable or (float, float, float)
        Position setpoint [m]: a constant, or a function of time [s] returning
        ``(position, velocity_feedforward or None)`` (e.g. a :class:`WaypointPath`).
    yaw : float or callable
        Heading setpoint [rad], constant or a function of time.
    cascade : QuadrotorCascade or None
        The controller; ``None`` builds the default for ``plant``.
    name : str
        Prefix of the recorded signals.

    Raises
    ------
    TypeError, ValueError
        For a ``plant`` that is not a :class:`~robustpid.plants.Quadrotor`, a constant
        ``setpoint`` that is not three finite numbers, a ``yaw`` that is neither a finite number
        nor a callable of one argument, a ``cascade`` that is not a ``QuadrotorCascade``.
    """

    def __init__(
        self,
        plant: Quadrotor,
        setpoint: PositionSetpoint | Sequence[float] = (0.0, 0.0, 1.0),
        yaw: SetpointLike = 0.0,
        cascade: QuadrotorCascade | None = None,
        name: str = "quad",
    ) -> None:
        if not isinstance(plant, Quadrotor):
            raise TypeError(f"plant must be a Quadrotor, got {plant!r}")
        if cascade is not None and not isinstance(cascade, QuadrotorCascade):
            raise TypeError(f"cascade must be a QuadrotorCascade or None, got {cascade!r}")
        self.plant = plant
        self.params = plant.params
        self.cascade = cascade or QuadrotorCascade(plant.params)
        self.rate_hz = self.cascade.rate_hz
        self.name = _signal("name", name)
        if callable(setpoint):
            self.setpoint: PositionSetpoint = _validate.unary_callable("setpoint", setpoint)
        else:
            if not _is_sequence(setpoint) or len(setpoint) != 3:
                raise TypeError(
                    f"setpoint must be (x, y, z) or a function of time, got {setpoint!r}"
                )
            sx, sy, sz = (_validate.finite(f"setpoint[{j}]", setpoint[j]) for j in range(3))
            fixed = (sx, sy, sz)
            self.setpoint = lambda t: (fixed, None)
        self.yaw = _as_function(yaw, 0.0, "yaw")
        self.record_names = ("x_sp", "y_sp", "z_sp", "yaw_sp", *self.cascade.record_names)
        self._pos, self._vel = slice(0, 3), slice(3, 6)
        self._att, self._gyro = slice(6, 10), slice(13, 16)
        self._iu: tuple[int, ...] = (0, 1, 2, 3)
        self.reset()

    def bind(self, plant: Plant) -> None:
        """Find the signals (each of position, velocity, quaternion, gyro in a row)."""
        groups = (("x", "y", "z"), ("vx", "vy", "vz"), ("qw", "qx", "qy", "qz"), ("wx", "wy", "wz"))
        slices = []
        for names in groups:
            first = plant.index("output", names[0])
            if [plant.index("output", n) for n in names] != list(range(first, first + len(names))):
                raise ValueError(f"outputs {names} must be consecutive")
            slices.append(slice(first, first + len(names)))
        self._pos, self._vel, self._att, self._gyro = slices
        self._iu = tuple(plant.index("input", f"omega{i}_cmd") for i in range(1, 5))

    def reset(self) -> None:
        """Reset the cascade."""
        self.cascade.reset()
        self._sp: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
        self._airborne = False
        self._crashed = False

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One rate-loop tick (the slower laws when due)."""
        # latch a crash at every tick (a ground strike lasts a millisecond or two, shorter
        # than the recording period): back on the ground after flying, or upside down
        z = y[self._pos.start + 2]
        if z > 0.05:
            self._airborne = True
        elif self._airborne and z <= 0.005:
            self._crashed = True
        qx, qy = y[self._att.start + 1], y[self._att.start + 2]
        if qx * qx + qy * qy > 0.5:  # 1 - 2 (qx^2 + qy^2) < 0: the body z axis points down
            self._crashed = True
        sp = self.setpoint(t)
        pos, vel_ff = sp[0], sp[1]
        acc_ff = sp[2] if len(sp) > 2 else None
        yaw = self.yaw(t)
        w = self.cascade.update(
            pos, yaw, y[self._pos], y[self._vel], y[self._att], y[self._gyro], dt, vel_ff, acc_ff
        )
        iu = self._iu
        u[iu[0]], u[iu[1]], u[iu[2]], u[iu[3]] = w
        self._sp = (pos[0], pos[1], pos[2], yaw)

    def record(self) -> Sequence[float]:
        """The setpoint, then every level's values (see ``record_names``)."""
        return (*self._sp, *self.cascade.record())

    def metrics(self, result: SimResult) -> dict[str, Any]:
        """The figures of a run.

        ``rms_position_error_m``, ``max_position_error_m``, ``final_position_error_m``: the
        distance [m] between the position and its setpoint; ``max_tilt_deg``: the largest angle
        between the body ``z`` axis and the vertical [deg]; ``motor_saturation_share``: the
        share of recorded ticks with at least one rotor command at 0 or at ``omega_max``;
        ``crashed``: the vehicle touched the ground after being airborne, or tilted past 90 deg,
        at any controller tick (latched while running) or recorded sample.
        """
        qx, qy = result.state("qx"), result.state("qy")
        tilt = tilt_angles(qx, qy)
        cmd = result.u
        top = self.params.omega_max
        at_limit = np.any((cmd <= 0.0) | (cmd >= top * (1.0 - 1e-9)), axis=1)
        out = _position_metrics(result, self.name, ("x", "y", "z"), tilt, at_limit)
        out["crashed"] = bool(out["crashed"] or self._crashed)
        return out


def _quadrotor_sensors() -> dict[str, Sensor]:
    # motion capture with 1 mm noise, a gyro with 0.005 rad/s noise (velocity and attitude
    # from an estimator, taken as exact)
    return {
        "x": Sensor(noise_std=0.001),
        "y": Sensor(noise_std=0.001),
        "z": Sensor(noise_std=0.001),
        "wx": Sensor(noise_std=0.005),
        "wy": Sensor(noise_std=0.005),
        "wz": Sensor(noise_std=0.005),
    }


def _gusts(plant: Quadrotor, sigma: float, start: float) -> list[Gust]:
    # horizontal wind of `sigma` [m/s] rms, 2 s correlation, in x and y, as a force through the
    # rotor-induced drag at hover (K_xy * 4 * omega_hover = 6.8e-3 N s/m)
    if sigma <= 0.0:
        return []
    p = plant.params
    drag = p.drag_xy * 4 * p.hover_rotor_speed
    return [
        Gust("force_x", sigma=sigma, tau=2.0, gain=drag, start=start),
        Gust("force_y", sigma=sigma, tau=2.0, gain=drag, start=start),
    ]


#: Recording rate of the quadrotor setups [Hz]: the attitude loop's. Recording every 1 kHz tick
#: costs a fifth of the throughput (47x instead of 58x real time on a 2-core virtual machine).
QUADROTOR_RECORD_HZ = 250.0


def _quadrotor_simulator(
    ctrl: QuadrotorCascadeLoop,
    seed: int,
    gust_sigma: float,
    gust_start: float,
    record_hz: float = QUADROTOR_RECORD_HZ,
) -> Simulator:
    return Simulator(
        ctrl.plant,
        [ctrl],
        physics_hz=1000.0,
        sensors=_quadrotor_sensors(),
        disturbances=_gusts(ctrl.plant, gust_sigma, gust_start),
        seed=seed,
        record_hz=record_hz,
    )


def _quadrotor(seed: int, setpoint: SetpointLike | None) -> tuple[Simulator, list[float]]:
    # The Crazyflie takes off from the ground to hover at (0, 0, 1 m) (or the altitude
    # `setpoint`) under the full cascade. From 3 s a horizontal gust of 1 m/s rms. Saturation
    # and lag of the rotors are in the plant.
    plant = Quadrotor()
    z_sp = _as_function(setpoint, 1.0)
    ctrl = QuadrotorCascadeLoop(plant, lambda t: ((0.0, 0.0, z_sp(t)), None))
    return _quadrotor_simulator(ctrl, seed, 1.0, 3.0), plant.initial_state()


#: Names accepted by :func:`quadrotor_scenario` (the quadrotor rig's, :mod:`robustpid.sim.rigs`).
SCENARIOS: tuple[str, ...] = QUADROTOR.scenarios

#: The square's corners [m]: 1 m sides at 1 m height.
SQUARE = ((0.0, 0.0, 1.0), (1.0, 0.0, 1.0), (1.0, 1.0, 1.0), (0.0, 1.0, 1.0), (0.0, 0.0, 1.0))


def square_path() -> WaypointPath:
    """The ``square`` scenario's path: :data:`SQUARE`, 2 s at each corner, from 1 s.

    Legs at up to 0.5 m/s, accelerating and braking at 1 m/s^2.
    """
    return WaypointPath(SQUARE, speed=0.5, acceleration=1.0, dwell=2.0, start=1.0)


def quadrotor_scenario(
    name: str,
    seed: int = 0,
    *,
    gust_sigma: float | None = None,
    record_hz: float = QUADROTOR_RECORD_HZ,
) -> tuple[Simulator, list[float], float]:
    """A 6-DOF demonstration of the cascade: the simulator, the initial state and its length.

    All start in hover at ``(0, 0, 1)`` m, facing east, the rotors at hover speed:

    - ``"steps"``: 1 m setpoint steps in ``x`` (at 1 s), ``y`` (7 s) and ``z`` (13 s); 19 s,
      no wind;
    - ``"square"``: :func:`square_path` (1 m sides at 0.5 m/s, 2 s at each corner) in a
      horizontal gust of 1 m/s rms (2 s correlation) from the start; 19 s;
    - ``"tilt-recovery"``: released at 30 deg of tilt (rolled and pitched, the front-right
      rotor low) with 1 rad/s of roll rate, to hold its position; 4 s.

    Parameters
    ----------
    name : str
        One of :data:`SCENARIOS`.
    seed : int
        Seed of the sensor noise and the gust.
    gust_sigma : float or None
        Overrides the scenario's gust [m/s rms] (the benchmark's conditions).
    record_hz : float
        Recording rate [Hz], a divisor of 1000 (1000 records every command).

    Returns
    -------
    (Simulator, list of float, float)
        The closed loop, ``x0`` and the duration [s].
    """
    if not isinstance(name, str) or name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; choose from {SCENARIOS}")
    seed = _validate.integer("seed", seed, minimum=0)
    if gust_sigma is not None:
        gust_sigma = _validate.nonnegative("gust_sigma", gust_sigma)
    record_hz = _validate.positive("record_hz", record_hz)
    plant = Quadrotor()
    x0 = plant.hover_state(1.0)
    if name == "steps":
        sp_x = steps((0, 0.0), (1, 1.0))
        sp_y = steps((0, 0.0), (7, 1.0))
        sp_z = steps((0, 1.0), (13, 2.0))
        ctrl = QuadrotorCascadeLoop(plant, lambda t: ((sp_x(t), sp_y(t), sp_z(t)), None))
        sigma, seconds = 0.0, 19.0
    elif name == "square":
        path = square_path()
        ctrl = QuadrotorCascadeLoop(plant, path)
        sigma, seconds = 1.0, path.end + 2.0
    elif name == "tilt-recovery":
        # 30 deg about the horizontal axis (1, 1, 0) / sqrt(2)
        half = 0.5 * math.radians(30.0)
        s = math.sin(half) / math.sqrt(2.0)
        x0[6:10] = [math.cos(half), s, s, 0.0]
        x0[10] = 1.0
        ctrl = QuadrotorCascadeLoop(plant, (0.0, 0.0, 1.0))
        sigma, seconds = 0.0, 4.0
    else:
        raise ValueError(f"unknown scenario {name!r}; choose from {SCENARIOS}")
    if gust_sigma is not None:
        sigma = gust_sigma
    return _quadrotor_simulator(ctrl, seed, sigma, 0.0, record_hz), x0, seconds
