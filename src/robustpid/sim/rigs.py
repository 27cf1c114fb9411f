"""The rigs: the numbers of each physical set-up, kept once, below the simulator's users.

A rig is a plant's parameters with the hardware around it: its actuators and sensors, the
physics and control rates, the loops a PID closes on it (which output it measures, which input
it drives) and the designs of the gains its users start from. :data:`RIGS` names every rig the
simulator knows. The default closed loops (:mod:`robustpid.sim.setups`: rig + default
controller), the tuning experiments (:mod:`robustpid.tuning.loops`: rig + experiment), the
benchmarks (:mod:`robustpid.bench`: rig + episode schedule) and the command line's choices all
read these records; none restates a number or a name of them.

The vehicles (``planar_quadrotor``, ``quadrotor``) are named here with their plant and their
scenarios; their motors, sensors and loop rates are written once, beside their cascades, in
:mod:`robustpid.sim.vehicle_setups`.

The module loads no third-party package (the command line builds its choices from it); the
simulator itself is imported when :meth:`SimulatedRig.simulator` is called.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, ClassVar

from robustpid.plants import (
    Altitude,
    AltitudeParams,
    CartPole,
    CartPoleParams,
    DCMotor,
    DCMotorParams,
    Pendulum,
    PendulumParams,
    PlanarQuadrotor,
    Quadrotor,
)
from robustpid.plants.base import Plant
from robustpid.sim.parts import Actuator, Sensor

if TYPE_CHECKING:
    from robustpid.sim.core import Controller, Simulator
    from robustpid.sim.parts import Disturbance

__all__ = [
    "ALTITUDE",
    "CARTPOLE",
    "DC_MOTOR",
    "PENDULUM",
    "PLANAR_QUADROTOR",
    "QUADROTOR",
    "RIG",
    "RIGS",
    "AltitudeRig",
    "CartPoleRig",
    "DCMotorRig",
    "Loop",
    "NamedRig",
    "PendulumRig",
    "PlanarQuadrotorRig",
    "PolePlacement",
    "QuadrotorRig",
    "Rig",
    "SimulatedRig",
    "loop_key",
]


@dataclass(frozen=True)
class Loop:
    """One loop a single PID closes on a rig: the output it regulates, the input it drives.

    Attributes
    ----------
    name : str
        The loop's name (``"angle"``, ``"height"``, ``"speed"``, ``"position"``).
    measurement : str
        The plant output regulated.
    command : str
        The plant input driven.
    signals : str
        What the loop regulates and drives, with units (``"angle [rad] -> torque [N m]"``).
    rate_output : str or None
        The output that measures the regulated output's rate (a gyro, an estimator's vertical
        speed), fed to the PID's derivative by the default loop and the tuning experiments;
        ``None``: the PID differentiates the measurement.
    """

    name: str
    measurement: str
    command: str
    signals: str
    rate_output: str | None = None

    @property
    def outputs(self) -> tuple[str, ...]:
        """The outputs the loop reads: the measurement, and the rate output if any."""
        if self.rate_output is None:
            return (self.measurement,)
        return (self.measurement, self.rate_output)


def loop_key(rig: str, loop: str) -> str:
    """The name of a rig's loop among all rigs' loops: the rig's name for its first loop.

    ``loop_key("dc_motor", "speed")`` is ``"dc_motor"``, ``loop_key("dc_motor", "position")``
    is ``"dc_motor_position"`` (the keys of :data:`robustpid.tuning.loops.LOOPS`).

    Parameters
    ----------
    rig : str
        A name of :data:`RIGS`.
    loop : str
        One of that rig's loops.
    """
    loops = RIGS[rig].loop_names
    if loop not in loops:
        raise ValueError(f"{rig} has no loop {loop!r}; choose from {loops}")
    return rig if loop == loops[0] else f"{rig}_{loop}"


@dataclass(frozen=True)
class PolePlacement:
    """A PD pole placement with a slow integral: the design of a rig's default PID.

    The PD part puts the linearised closed loop's poles at ``wn`` with damping ``zeta``; the
    integral is ``ki = kp wn / integral_factor`` (an integral time of ``integral_factor``
    closed-loop time constants: it trims offsets without moving the PD poles much).

    Attributes
    ----------
    wn : float
        Natural frequency of the PD poles [rad/s].
    zeta : float
        Their damping ratio.
    integral_factor : float
        ``ki = kp wn / integral_factor``.
    """

    wn: float
    zeta: float
    integral_factor: float = 10.0


class NamedRig:
    """What every rig in :data:`RIGS` says: its name, its plant, its loops and its scenarios.

    Subclasses set the class attributes ``name``, ``loops`` (the loops one PID closes alone,
    the first the default) and ``scenarios`` (named demonstrations of the rig's default setup).
    """

    name: ClassVar[str]
    loops: ClassVar[tuple[Loop, ...]] = ()
    scenarios: ClassVar[tuple[str, ...]] = ()

    def plant(self) -> Plant:
        """A fresh plant with the rig's parameters."""
        raise NotImplementedError

    @property
    def loop_names(self) -> tuple[str, ...]:
        """The names of :attr:`loops`, the default first."""
        return tuple(lp.name for lp in self.loops)

    def loop(self, name: str) -> Loop:
        """The loop called ``name``.

        Parameters
        ----------
        name : str
            One of :attr:`loop_names`.
        """
        for lp in self.loops:
            if lp.name == name:
                return lp
        raise ValueError(f"{self.name} has no loop {name!r}; choose from {self.loop_names}")


class SimulatedRig(NamedRig):
    """A rig whose hardware is in its record: actuators, sensors and the physics rate.

    Subclasses are frozen dataclasses with a ``physics_hz`` field and define
    :meth:`actuators` and :meth:`sensors`.
    """

    physics_hz: float

    def actuators(self) -> dict[str, Actuator]:
        """Fresh actuators of the rig, by plant input."""
        raise NotImplementedError

    def sensors(self, outputs: Sequence[str] | None = None) -> dict[str, Sensor]:
        """Fresh sensors of the rig, by plant output.

        Parameters
        ----------
        outputs : sequence of str or None
            The outputs measured: the rig's sensors of those (an output without one is read
            ideally); ``None``: all of them.
        """
        every = self._sensors()
        if outputs is None:
            return every
        return {name: s for name, s in every.items() if name in outputs}

    def _sensors(self) -> dict[str, Sensor]:
        raise NotImplementedError

    def simulator(
        self,
        controllers: Sequence[Controller],
        *,
        outputs: Sequence[str] | None = None,
        disturbances: Sequence[Disturbance] = (),
        seed: int = 0,
        record_hz: float | None = None,
    ) -> Simulator:
        """The rig's plant, actuators and sensors at its physics rate, with ``controllers``.

        Parameters
        ----------
        controllers : sequence of Controller
            The controllers to run.
        outputs : sequence of str or None
            The outputs read through the rig's sensors (see :meth:`sensors`); ``()`` reads
            every output ideally.
        disturbances : sequence of Disturbance
            Disturbances of the run.
        seed : int
            Seed of the run's random draws.
        record_hz : float or None
            Recording rate [Hz] (see :class:`robustpid.sim.Simulator`).
        """
        from robustpid.sim.core import Simulator

        return Simulator(
            self.plant(),
            controllers,
            physics_hz=self.physics_hz,
            actuators=self.actuators(),
            sensors=self.sensors(outputs),
            disturbances=disturbances,
            seed=seed,
            record_hz=record_hz,
        )


@dataclass(frozen=True)
class PendulumRig(SimulatedRig):
    """The pendulum benchmark rig's numbers.

    A torque-driven inverted pendulum on a pivot (point mass on a light rod, viscous friction), a
    motor with a torque limit and a first-order lag, an encoder, a gyro with noise and bias, the
    physics and control rates, and the schedule of a benchmark episode (its length, the start
    angle, setpoint steps, pushes and the obstacle hold; see :mod:`robustpid.bench.pendulum`).

    Attributes
    ----------
    mass, length, friction : float
        The pendulum: point mass [kg], rod length [m], viscous friction at the pivot
        [N m s/rad].
    torque_limit : float
        The motor's torque limit [N m].
    motor_lag_s : float
        The motor's first-order lag [s].
    encoder_counts : int
        Encoder counts per revolution.
    gyro_noise, gyro_bias : float
        The gyro's noise standard deviation and bias [rad/s].
    physics_hz, control_hz : float
        Physics and control rates [Hz].
    episode_s : float
        A benchmark episode's length [s].
    start_angle_deg : float
        An episode starts at a uniform angle within +-this [deg].
    setpoint_deg : float
        Setpoint steps go between 0 and +-this [deg].
    step_interval_s, push_interval_s : (float, float)
        Range of the time between two setpoint steps, two pushes [s].
    push_rad_s : (float, float)
        Range of a push's size [rad/s].
    hold_deg, hold_s : float
        The obstacle holds the pendulum at this angle [deg] for this long [s].
    fall_deg : float
        Beyond this angle the pendulum has fallen [deg].
    """

    name: ClassVar[str] = "pendulum"
    loops: ClassVar[tuple[Loop, ...]] = (
        Loop("angle", "theta", "torque", "angle [rad] -> torque [N m]", rate_output="omega"),
    )
    #: The angle PID's design on the linearisation ``I s^2 + kd s + (kp - m g l)``.
    design: ClassVar[PolePlacement] = PolePlacement(wn=15.0, zeta=0.7)
    #: The default simulation's integral gain [N m/(rad s)] (see :meth:`setup_gains`).
    setup_ki: ClassVar[float] = 5.0

    mass: float = 0.5  # [kg]
    length: float = 0.30  # [m]
    friction: float = 0.01  # [N m s/rad]
    torque_limit: float = 1.0  # [N m]
    motor_lag_s: float = 0.005  # [s]
    encoder_counts: int = 4096  # per revolution
    gyro_noise: float = 0.05  # [rad/s] standard deviation
    gyro_bias: float = 0.01  # [rad/s]
    physics_hz: float = 2000.0
    control_hz: float = 1000.0
    episode_s: float = 30.0
    start_angle_deg: float = 10.0  # the start is uniform within +-this
    setpoint_deg: float = 5.0  # steps between 0 and +-this
    step_interval_s: tuple[float, float] = (4.0, 7.0)
    push_rad_s: tuple[float, float] = (1.5, 3.0)
    push_interval_s: tuple[float, float] = (3.0, 5.0)
    hold_deg: float = 12.0
    hold_s: float = 2.0
    fall_deg: float = 60.0

    @property
    def params(self) -> PendulumParams:
        """The plant's parameters."""
        return PendulumParams(mass=self.mass, length=self.length, friction=self.friction)

    @property
    def stiffness(self) -> float:
        """The destabilising gravity torque per radian about upright, ``m g l`` [N m/rad]."""
        p = self.params
        return p.mass * p.gravity * p.length

    @property
    def encoder_resolution(self) -> float:
        """One encoder count [rad]."""
        return 2 * math.pi / self.encoder_counts

    @property
    def physical_push_limit(self) -> float:
        """The largest kick from upright any controller can stop with the torque limit [rad/s]."""
        return Pendulum(self.params).max_recoverable_kick(self.torque_limit)

    def plant(self) -> Pendulum:
        """A fresh pendulum with the rig's parameters."""
        return Pendulum(self.params)

    def actuators(self) -> dict[str, Actuator]:
        """The torque motor: saturated at the torque limit, with its lag."""
        limit = self.torque_limit
        return {"torque": Actuator(limits=(-limit, limit), lag_s=self.motor_lag_s)}

    def _sensors(self) -> dict[str, Sensor]:
        return {
            "theta": Sensor(resolution=self.encoder_resolution),
            "omega": Sensor(noise_std=self.gyro_noise, bias=self.gyro_bias),
        }

    def _pd(self, ki: float | None) -> tuple[float, float, float]:
        # kp = I wn^2 + m g l, kd = 2 zeta wn I (the operations of
        # robustpid.tuning.rules.pole_placement_unstable_second_order, so bit-identical)
        d = self.design
        inertia = self.params.inertia
        kp = inertia * d.wn * d.wn + self.stiffness
        return kp, kp * d.wn / d.integral_factor if ki is None else ki, 2 * d.zeta * d.wn * inertia

    def pid_gains(self) -> tuple[float, float, float]:
        """The angle PID of the benchmark and of ``robustpid tune pendulum``: ``(kp, ki, kd)``.

        :attr:`design`: PD poles at 15 rad/s with damping 0.7 on the linearised rig
        ``I theta'' = m g l theta + tau`` (``kp = I wn^2 + m g l``, ``kd = 2 zeta wn I``) and
        ``ki = kp wn / 10``. Equal, bit for bit, to
        :func:`robustpid.tuning.rules.pole_placement_unstable_second_order` with these numbers.
        """
        return self._pd(None)

    def setup_gains(self) -> tuple[float, float, float]:
        """The default simulation's angle PID (``robustpid sim pendulum``): ``(kp, ki, kd)``.

        The PD part of :meth:`pid_gains` with the smaller integral :attr:`setup_ki` (an
        integral time of 2.3 s instead of 0.67 s). The default loop is a short demonstration of
        steps and pushes, where the slower integral overshoots less: 0.8 instead of 1.2 degrees
        after its 5 degree step (seed 0); the benchmark keeps its own design, which its table
        and ``tune pendulum`` report.
        """
        return self._pd(self.setup_ki)


@dataclass(frozen=True)
class AltitudeRig(SimulatedRig):
    """The vertical axis of a Crazyflie 2.x: thrust motors, a range sensor, a 100 Hz loop.

    Attributes
    ----------
    params : AltitudeParams
        The plant; its ``thrust_max`` and ``motor_tau`` are the motors' limit [N] and lag [s].
    physics_hz, control_hz : float
        Physics and control rates [Hz].
    range_noise : float
        The range sensor's noise standard deviation [m].
    """

    name: ClassVar[str] = "altitude"
    loops: ClassVar[tuple[Loop, ...]] = (
        Loop("height", "z", "thrust", "height [m] -> thrust [N], about hover", rate_output="vz"),
    )
    #: The height PID's design on ``m s^2``: PD poles at 4 rad/s, damping 0.8.
    design: ClassVar[PolePlacement] = PolePlacement(wn=4.0, zeta=0.8)
    #: The default simulation's integral gain [N/(m s)] (see :meth:`setup_gains`).
    setup_ki: ClassVar[float] = 0.08

    params: AltitudeParams = field(default_factory=AltitudeParams)
    physics_hz: float = 1000.0
    control_hz: float = 100.0
    range_noise: float = 0.005  # [m]

    def plant(self) -> Altitude:
        """A fresh vertical axis with the rig's parameters."""
        return Altitude(self.params)

    def actuators(self) -> dict[str, Actuator]:
        """The motors' total thrust: 0 .. ``thrust_max``, with the motor lag."""
        p = self.params
        return {"thrust": Actuator(limits=(0.0, p.thrust_max), lag_s=p.motor_tau)}

    def _sensors(self) -> dict[str, Sensor]:
        return {"z": Sensor(noise_std=self.range_noise)}

    def _pd(self, ki: float | None) -> tuple[float, float, float]:
        # kp = m wn^2, kd = 2 zeta wn m (the operations of
        # robustpid.tuning.rules.pole_placement_double_integrator without drag: bit-identical)
        d = self.design
        m = self.params.mass
        kp = m * d.wn * d.wn
        return kp, kp * d.wn / d.integral_factor if ki is None else ki, 2.0 * d.zeta * d.wn * m

    def pid_gains(self) -> tuple[float, float, float]:
        """The height PID of the altitude benchmark and ``robustpid tune altitude``.

        :attr:`design` on ``m s^2`` (the drag left out): ``kp = m wn^2``, ``kd = 2 zeta wn m``,
        ``ki = kp wn / 10``; ``(kp, ki, kd)``, equal bit for bit to
        :func:`robustpid.tuning.rules.pole_placement_double_integrator` with these numbers.
        """
        return self._pd(None)

    def setup_gains(self) -> tuple[float, float, float]:
        """The default simulation's height PID (the demo's numbers): ``(kp, ki, kd)``.

        The PD part of :meth:`pid_gains` with the smaller integral :attr:`setup_ki` (an integral
        time of 5.4 s instead of 2.5 s): with hover thrust as feed-forward the integral only
        trims, and the slower one overshoots less (the default loop's take-off to 1 m: 6.7
        instead of 13 cm; its 0.5 m step: 6.1 instead of 8.3 cm). The benchmark and
        ``tune altitude`` keep the design's ``ki = kp wn / 10``.
        """
        return self._pd(self.setup_ki)


@dataclass(frozen=True)
class DCMotorRig(SimulatedRig):
    """A geared DC motor on a +-12 V driver with a quadrature encoder on the motor shaft.

    Attributes
    ----------
    params : DCMotorParams
        The motor, gearbox and load.
    voltage_limit : float
        The driver's output, +-this [V].
    encoder_counts : int
        Encoder counts per motor revolution (the output sees ``encoder_counts * gear_ratio``).
    speed_noise : float
        Noise standard deviation of the output-speed estimate from the encoder [rad/s].
    physics_hz, control_hz : float
        Physics and control rates [Hz].
    position_cutoff_hz : float
        The position PID's derivative filter [Hz] (it differentiates encoder counts).
    """

    name: ClassVar[str] = "dc_motor"
    loops: ClassVar[tuple[Loop, ...]] = (
        Loop("speed", "speed", "voltage", "output speed [rad/s] -> voltage [V]"),
        Loop("position", "angle", "voltage", "output angle [rad] -> voltage [V]"),
    )

    params: DCMotorParams = field(default_factory=DCMotorParams)
    voltage_limit: float = 12.0  # [V]
    encoder_counts: int = 48  # per motor revolution
    speed_noise: float = 0.05  # [rad/s]
    physics_hz: float = 1000.0
    control_hz: float = 1000.0
    position_cutoff_hz: float = 100.0

    @property
    def output_counts(self) -> float:
        """Encoder counts per output revolution."""
        return self.encoder_counts * self.params.gear_ratio

    @property
    def angle_resolution(self) -> float:
        """One encoder count at the output [rad]."""
        return 2 * math.pi / self.output_counts

    def plant(self) -> DCMotor:
        """A fresh motor with the rig's parameters."""
        return DCMotor(self.params)

    def actuators(self) -> dict[str, Actuator]:
        """The driver: +-``voltage_limit``."""
        v = self.voltage_limit
        return {"voltage": Actuator(limits=(-v, v))}

    def _sensors(self) -> dict[str, Sensor]:
        return {
            "angle": Sensor(resolution=self.angle_resolution),
            "speed": Sensor(noise_std=self.speed_noise),
        }

    def position_gains(self) -> tuple[float, float, float]:
        """The default simulation's position PID, ``(kp, ki, kd)`` = (20 V/rad, 5, 0.3 V s/rad).

        The output speed per volt ``K/(b R + K^2)/N`` is 3.58 rad/s/V with ``tau = 22 ms``;
        ``kp`` and ``kd`` put the position loop at ``w_n = 57`` rad/s, ``zeta = 0.8``, with a
        small integral.
        """
        return 20.0, 5.0, 0.3


@dataclass(frozen=True)
class CartPoleRig(SimulatedRig):
    """A cart-pole on a force-limited drive with a linear encoder and a pole encoder.

    Its loops are a cascade (:func:`robustpid.controllers.cartpole_cascade`, with its rates):
    no single PID holds the pole and places the cart, so it offers no :attr:`loops`.

    Attributes
    ----------
    params : CartPoleParams
        The cart and pole.
    force_limit : float
        The drive's force, +-this [N].
    position_resolution : float
        The linear encoder's step [m].
    encoder_counts : int
        The pole encoder's counts per revolution.
    physics_hz : float
        Physics rate [Hz].
    """

    name: ClassVar[str] = "cartpole"

    params: CartPoleParams = field(default_factory=CartPoleParams)
    force_limit: float = 10.0  # [N]
    position_resolution: float = 1e-4  # [m] a 0.1 mm linear encoder
    encoder_counts: int = 4096  # per revolution
    physics_hz: float = 1000.0

    def plant(self) -> CartPole:
        """A fresh cart-pole with the rig's parameters."""
        return CartPole(self.params)

    def actuators(self) -> dict[str, Actuator]:
        """The drive: +-``force_limit``."""
        f = self.force_limit
        return {"force": Actuator(limits=(-f, f))}

    def _sensors(self) -> dict[str, Sensor]:
        return {
            "x": Sensor(resolution=self.position_resolution),
            "theta": Sensor(resolution=2 * math.pi / self.encoder_counts),
        }


class PlanarQuadrotorRig(NamedRig):
    """The planar quadrotor (its hardware: :mod:`robustpid.sim.vehicle_setups`)."""

    name: ClassVar[str] = "planar_quadrotor"

    def plant(self) -> PlanarQuadrotor:
        """A fresh planar quadrotor."""
        return PlanarQuadrotor()


class QuadrotorRig(NamedRig):
    """The quadrotor and its demonstrations (its hardware: :mod:`robustpid.sim.vehicle_setups`).

    :attr:`scenarios`: 1 m steps, a square path in a gust, a recovery from a 30 degree tilt
    (:func:`robustpid.sim.vehicle_setups.quadrotor_scenario`).
    """

    name: ClassVar[str] = "quadrotor"
    scenarios: ClassVar[tuple[str, ...]] = ("steps", "square", "tilt-recovery")

    def plant(self) -> Quadrotor:
        """A fresh quadrotor."""
        return Quadrotor()


PENDULUM = PendulumRig()
ALTITUDE = AltitudeRig()
DC_MOTOR = DCMotorRig()
CARTPOLE = CartPoleRig()
PLANAR_QUADROTOR = PlanarQuadrotorRig()
QUADROTOR = QuadrotorRig()

#: Every rig by name, in the order ``robustpid sim --list`` names them.
RIGS: Mapping[str, NamedRig] = MappingProxyType(
    {rig.name: rig for rig in (ALTITUDE, PENDULUM, CARTPOLE, DC_MOTOR, PLANAR_QUADROTOR, QUADROTOR)}
)

#: The pendulum rig, under the name the benchmark uses (:data:`PENDULUM`).
RIG = PENDULUM
Rig = PendulumRig
