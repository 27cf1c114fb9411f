"""Simulated loops to tune: a plant, one measurement, one command and their operating point.

:class:`LoopSpec` says what an experiment needs (the plant, the signals, the operating point,
the actuator and sensors, the experiment sizes and a linear model for the report);
:func:`model_loop` builds one from a :class:`~robustpid.tuning.models.Model` (the dead time
as sensor latency), :func:`plant_loop` for the named plants. :func:`run_pid` closes the loop
with gains; :func:`step_test` runs an open-loop bump test.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustpid.pid import PID
from robustpid.plants.base import Plant, linearize
from robustpid.plants.linear import LinearPlant
from robustpid.sim.core import Controller, PIDLoop, SimResult, Simulator
from robustpid.sim.parts import Actuator, Disturbance, Sensor, StepDisturbance
from robustpid.sim.rigs import (
    ALTITUDE,
    DC_MOTOR,
    PENDULUM,
    RIGS,
    AltitudeRig,
    DCMotorRig,
    PendulumRig,
    loop_key,
)
from robustpid.tuning.models import Model, PIDGains

__all__ = [
    "LOOPS",
    "LinearPlant",
    "LoopSpec",
    "OpenLoopStep",
    "StepData",
    "linear_model",
    "model_loop",
    "plant_loop",
    "run_pid",
    "step_test",
]


@dataclass
class LoopSpec:
    """One loop of a simulated plant, as a tuning experiment sees it.

    Attributes
    ----------
    name : str
        Label.
    plant : callable
        ``() -> Plant``, a fresh plant.
    measurement, command : str
        The plant output regulated and the input driven.
    x0 : list of float
        Initial state: at rest at the operating point.
    u0, y0 : float
        Command and measurement at the operating point [input, output units].
    rate_hz, physics_hz : float
        Controller and physics rates [Hz].
    actuator : callable or None
        ``() -> Actuator`` for the command (``None``: ideal).
    sensors : callable or None
        ``() -> {output: Sensor}``.
    noise_std : float
        The measurement's noise standard deviation [output units] (sets the relay's
        hysteresis).
    rate_output : str or None
        An output to use as the PID's measured derivative (e.g. a gyro).
    load_channel : str or None
        Disturbance channel for load steps; ``load_size`` [its units].
    step_size : float
        Setpoint step for closed-loop trials [output units].
    bump : float
        Open-loop step of the command for the step test [input units].
    relay_amplitude : float
        Relay ``d`` for the relay experiment [input units].
    safe_deviation : float
        Stop experiments beyond this distance from ``y0`` [output units].
    output_limits : (float, float) or None
        The PID's command limits [input units].
    derivative_cutoff_hz : float or None
        The PID's derivative filter [Hz].
    duration : float
        Length of a closed-loop trial [s].
    model : Model or None
        Linear model (command -> measurement) for the robustness report.
    reverse : bool
        Whether the loop is reverse acting.

    load_size : float
        Size of a load step on ``load_channel`` [its units].
    notes : list of str
        What the loop's numbers are based on, for the report.
    """

    name: str
    plant: Callable[[], Plant]
    measurement: str
    command: str
    x0: list[float]
    u0: float = 0.0
    y0: float = 0.0
    rate_hz: float = 1000.0
    physics_hz: float = 1000.0
    actuator: Callable[[], Actuator] | None = None
    sensors: Callable[[], dict[str, Sensor]] | None = None
    noise_std: float = 0.0
    rate_output: str | None = None
    load_channel: str | None = None
    load_size: float = 0.0
    step_size: float = 1.0
    bump: float = 1.0
    relay_amplitude: float = 1.0
    safe_deviation: float = math.inf
    output_limits: tuple[float | None, float | None] = (None, None)
    derivative_cutoff_hz: float | None = None
    duration: float = 10.0
    model: Model | None = None
    reverse: bool = False
    notes: list[str] = field(default_factory=list)

    def simulator(
        self,
        controllers: Sequence[Controller],
        *,
        seed: int = 0,
        disturbances: Sequence[Disturbance] = (),
    ) -> Simulator:
        """The plant with these controllers, its actuator and sensors.

        Parameters
        ----------
        controllers : sequence of Controller
            The controllers to run.
        seed : int
            Seed of the run's random draws.
        disturbances : sequence of Disturbance
            Disturbances of the run.
        """
        acts = {self.command: self.actuator()} if self.actuator is not None else {}
        return Simulator(
            self.plant(),
            controllers,
            physics_hz=self.physics_hz,
            actuators=acts,
            sensors=self.sensors() if self.sensors is not None else {},
            disturbances=disturbances,
            seed=seed,
        )


def model_loop(
    model: Model,
    *,
    rate_hz: float = 1000.0,
    noise_std: float = 0.0,
    step_size: float = 1.0,
    bump: float = 1.0,
    relay_amplitude: float = 1.0,
    duration: float | None = None,
    output_limits: tuple[float | None, float | None] = (None, None),
) -> LoopSpec:
    """A loop on a :class:`LinearPlant` of ``model``, its delay as sensor latency.

    The delay is ``round(L rate_hz)`` controller samples (exact when ``L`` is a whole number of
    samples); ``noise_std`` [output units] is white noise on the measurement.

    Parameters
    ----------
    model : Model
        The process, command -> measurement.
    rate_hz : float
        Controller rate [Hz] (also the physics rate).
    noise_std : float
        Measurement noise standard deviation [output units].
    step_size : float
        Setpoint step for closed-loop trials [output units].
    bump : float
        Open-loop step of the command for the step test [input units].
    relay_amplitude : float
        Relay ``d`` for the relay experiment [input units].
    duration : float or None
        Length of a closed-loop trial [s]; ``None``: chosen from the model's time scale.
    output_limits : (float or None, float or None)
        The PID's command limits [input units].
    """
    samples = round(model.delay * rate_hz)
    if abs(samples - model.delay * rate_hz) > 1e-6:
        raise ValueError("the delay must be a whole number of controller samples")

    def sensors() -> dict[str, Sensor]:
        return {"y": Sensor(noise_std=noise_std, delay_samples=samples)}

    plant = LinearPlant(model)
    scale = max(abs(c) for c in model.den)
    horizon = duration if duration is not None else 20.0 * (1.0 + model.delay) * max(1.0, scale)
    return LoopSpec(
        name=model.name,
        plant=lambda: LinearPlant(model),
        measurement="y",
        command="u",
        x0=[0.0] * len(plant.state_names),
        rate_hz=rate_hz,
        physics_hz=rate_hz,
        sensors=sensors,
        noise_std=noise_std,
        load_channel="load",
        load_size=step_size / model.static_gain if not model.integrating else step_size,
        step_size=step_size,
        bump=bump,
        relay_amplitude=relay_amplitude,
        output_limits=output_limits,
        duration=horizon,
        model=model,
    )


class OpenLoopStep:
    """A bump test as a :class:`robustpid.sim.Controller`: ``u0``, then ``u0 + size`` from ``at``.

    Parameters
    ----------
    command : str
        The plant input.
    u0, size : float
        Operating command and the step [input units].
    at : float
        Step time [s].
    rate_hz : float
        Tick rate [Hz].
    """

    record_names: tuple[str, ...] = ("command",)

    def __init__(
        self, command: str, u0: float, size: float, at: float, rate_hz: float = 1000.0
    ) -> None:
        self.command, self.u0, self.size, self.at = command, u0, size, at
        self.rate_hz = float(rate_hz)
        self.name = "bump"
        self._iu = 0
        self._u = u0

    def bind(self, plant: Plant) -> None:
        """Find the input.

        Parameters
        ----------
        plant : Plant
            The plant the simulator runs.
        """
        self._iu = plant.index("input", self.command)

    def reset(self) -> None:
        """Nothing to reset."""

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """Hold the command, step it at ``at``.

        Parameters
        ----------
        t : float
            Time of the tick [s].
        dt : float
            Time since the previous tick [s].
        y : sequence of float
            Measured outputs, in the plant's ``output_names`` order.
        u : list of float
            Commands, in the plant's ``input_names`` order; the controller writes those it owns.
        """
        self._u = self.u0 + (self.size if t >= self.at - 1e-12 else 0.0)
        u[self._iu] = self._u

    def record(self) -> Sequence[float]:
        """The command."""
        return (self._u,)


@dataclass
class StepData:
    """A bump test: time [s], command [input units], measurement [output units]."""

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray


def step_test(
    spec: LoopSpec,
    size: float | None = None,
    *,
    duration: float | None = None,
    pre: float | None = None,
    seed: int = 0,
) -> StepData:
    """Open-loop bump test of ``size`` [input units] (default ``spec.bump``) after ``pre`` [s].

    Only for processes that are stable (or integrating) in open loop.

    Parameters
    ----------
    spec : LoopSpec
        The loop.
    size : float or None
        The command step [input units]; ``None``: ``spec.bump``.
    duration : float or None
        Record after the step [s]; ``None``: ``spec.duration``.
    pre : float or None
        Record before the step [s]; ``None``: a tenth of ``duration``.
    seed : int
        Seed of the run's random draws (sensor noise).
    """
    size = spec.bump if size is None else size
    horizon = spec.duration if duration is None else duration
    before = 0.1 * horizon if pre is None else pre
    ctrl = OpenLoopStep(spec.command, spec.u0, size, before, spec.rate_hz)
    sim = spec.simulator([ctrl], seed=seed)
    res = sim.run(before + horizon, spec.x0, [spec.u0])
    return StepData(res.t, res.command(spec.command), res.output(spec.measurement))


class _ReverseAware(PIDLoop):
    # a PIDLoop that negates the signals for reverse-acting loops
    def __init__(self, *args: Any, reverse: bool = False, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self._sign = -1.0 if reverse else 1.0

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        s = self._sign
        if s > 0:
            super().step(t, dt, y, u)
            return
        sp, m = self.setpoint(t), y[self._iy]
        rate = None if self._ir is None else -y[self._ir]
        ff = None if self.feedforward is None else self.feedforward(t)
        u[self._iu] = self.pid.update(-sp, -m, dt, rate, ff)
        self._last = (sp, m)


def run_pid(
    spec: LoopSpec,
    gains: PIDGains,
    *,
    duration: float | None = None,
    step_at: float = 0.0,
    load_at: float | None = None,
    seed: int = 0,
    **pid_options: Any,
) -> SimResult:
    """Close ``spec`` with ``gains``: a setpoint step of ``spec.step_size`` at ``step_at`` [s].

    The PID gets the loop's limits, derivative filter and rate output, and ``u0`` as
    feed-forward; a load step of ``spec.load_size`` comes at ``load_at`` [s] if given.
    Recorded under ``"loop.*"``. A loop that blows up is not an error: the run stops where the
    plant's state turned non-finite and the result is marked ``diverged``.

    Parameters
    ----------
    spec : LoopSpec
        The loop.
    gains : PIDGains
        The PID's gains.
    duration : float or None
        Simulated time [s]; ``None``: ``spec.duration``.
    step_at : float
        Time of the setpoint step [s].
    load_at : float or None
        Time of the load step [s]; ``None``: no load step.
    seed : int
        Seed of the run's random draws (sensor noise).
    **pid_options
        Further :class:`robustpid.PID` keywords; they override the loop's.
    """
    horizon = spec.duration if duration is None else duration
    options: dict[str, Any] = {
        "output_limits": spec.output_limits,
        "derivative_cutoff_hz": spec.derivative_cutoff_hz,
        "feedforward": spec.u0,
    }
    options.update(pid_options)
    pid = PID(gains.kp, gains.ki, gains.kd, **options)
    y0, step = spec.y0, spec.step_size

    def setpoint(t: float) -> float:
        return y0 + (step if t >= step_at else 0.0)

    loop = _ReverseAware(
        pid,
        spec.measurement,
        spec.command,
        setpoint,
        spec.rate_hz,
        rate_output=spec.rate_output,
        name="loop",
        reverse=spec.reverse,
    )
    dist: list[Disturbance] = []
    if load_at is not None and spec.load_channel is not None:
        dist.append(StepDisturbance(spec.load_channel, spec.load_size, start=load_at))
    sim = spec.simulator([loop], seed=seed, disturbances=dist)
    # a trial gain may make the loop blow up: that is a result to judge, not an error
    return sim.run(horizon, spec.x0, [spec.u0], on_divergence="stop")


def linear_model(
    plant: Plant,
    x0: Sequence[float],
    u0: Sequence[float],
    command: str,
    output: str,
    *,
    lag_s: float | None = None,
    delay: float = 0.0,
) -> Model:
    """Transfer function ``output / command`` of ``plant`` linearised at ``(x0, u0)``.

    The outputs must be states (picked by name); ``lag_s`` [s] adds an actuator's first-order
    lag, ``delay`` [s] a dead time (e.g. half a controller period for the zero-order hold).
    Uses :func:`robustpid.plants.linearize` and python-control's ``ss2tf``.

    Parameters
    ----------
    plant : Plant
        The plant.
    x0 : sequence of float
        Operating state [state units].
    u0 : sequence of float
        Operating inputs [input units].
    command : str
        The input driven.
    output : str
        The state measured.
    lag_s : float or None
        Time constant of an actuator lag in series [s]; ``None``: none.
    delay : float
        Dead time [s].
    """
    import control

    a, b = linearize(plant, x0, u0)
    j = plant.index("input", command)
    i = plant.index("state", output)
    c = np.zeros((1, len(x0)))
    c[0, i] = 1.0
    sys = control.ss(np.array(a), np.array(b)[:, j : j + 1], c, np.zeros((1, 1)))
    tf = control.minreal(control.ss2tf(sys), tol=1e-9, verbose=False)
    num = np.squeeze(tf.num[0][0])
    den = np.squeeze(tf.den[0][0])
    num = np.where(np.abs(num) < 1e-12 * np.max(np.abs(num)), 0.0, num)
    den = np.where(np.abs(den) < 1e-12 * np.max(np.abs(den)), 0.0, den)
    model = Model(tuple(np.atleast_1d(num)), tuple(np.atleast_1d(den)), delay, plant.name)
    if lag_s is not None:
        model = model.series(Model((1.0,), (lag_s, 1.0), 0.0, "lag"))
        model = Model(model.num, model.den, model.delay, plant.name)
    return model


def _rig_loop(
    rig: PendulumRig | AltitudeRig | DCMotorRig,
    loop: str,
    x0: list[float],
    *,
    u0: float = 0.0,
    lag_s: float | None = None,
    **experiment: Any,
) -> LoopSpec:
    # a rig's loop as an experiment sees it: the rig's plant, signals, rates, actuator and the
    # sensors of what the loop reads, its model linearised at (x0, u0) with the actuator's lag
    # and half a controller period of dead time (the zero-order hold); the experiment's sizes
    # come from the caller
    lp = rig.loop(loop)
    model = linear_model(rig.plant(), x0, [u0], lp.command, lp.measurement, lag_s=lag_s,
                         delay=0.5 / rig.control_hz)  # fmt: skip
    return LoopSpec(
        name=loop_key(rig.name, loop),
        plant=rig.plant,
        measurement=lp.measurement,
        command=lp.command,
        x0=x0,
        u0=u0,
        rate_hz=rig.control_hz,
        physics_hz=rig.physics_hz,
        actuator=lambda: rig.actuators()[lp.command],
        sensors=lambda: rig.sensors(lp.outputs),
        rate_output=lp.rate_output,
        model=model,
        **experiment,
    )


def _pendulum() -> LoopSpec:
    rig = PENDULUM
    p = rig.params
    return _rig_loop(
        rig,
        "angle",
        [0.0, 0.0],
        lag_s=rig.motor_lag_s,
        noise_std=rig.encoder_resolution,
        load_channel="torque",
        load_size=0.2,
        step_size=math.radians(rig.setpoint_deg),
        bump=0.0,
        relay_amplitude=0.0,
        safe_deviation=math.radians(30.0),
        output_limits=(-rig.torque_limit, rig.torque_limit),
        duration=3.0,
        notes=[
            f"open-loop unstable: a pole at +{math.sqrt(p.gravity / p.length):.2f} rad/s; "
            "relay and bump tests are unsafe (it falls between two relay switches)"
        ],
    )


def _altitude() -> LoopSpec:
    rig = ALTITUDE
    p = rig.params
    hover = p.hover_thrust
    return _rig_loop(
        rig,
        "height",
        [1.0, 0.0],
        u0=hover,
        lag_s=p.motor_tau,
        y0=1.0,
        noise_std=rig.range_noise,
        load_channel="force",
        load_size=-0.01 * hover,
        step_size=0.5,
        bump=0.02 * hover,
        relay_amplitude=0.05 * hover,
        safe_deviation=2.0,
        output_limits=(0.0, p.thrust_max),
        duration=20.0,
    )


def _dc_motor_speed() -> LoopSpec:
    rig = DC_MOTOR
    v = rig.voltage_limit
    return _rig_loop(
        rig,
        "speed",
        [0.0, 0.0],
        noise_std=rig.speed_noise,
        load_channel="load_torque",
        load_size=0.05,
        step_size=10.0,
        bump=3.0,
        relay_amplitude=3.0,
        safe_deviation=40.0,
        output_limits=(-v, v),
        duration=0.4,
        notes=[
            f"speed loop; a {rig.output_counts:.0f}-count encoder's speed estimate as "
            f"{rig.speed_noise:g} rad/s noise"
        ],
    )


def _dc_motor_position() -> LoopSpec:
    rig = DC_MOTOR
    v = rig.voltage_limit
    return _rig_loop(
        rig,
        "position",
        [0.0, 0.0],
        noise_std=rig.angle_resolution,
        load_channel="load_torque",
        load_size=0.05,
        step_size=0.3,
        bump=1.0,
        relay_amplitude=2.0,
        safe_deviation=1.0,
        output_limits=(-v, v),
        derivative_cutoff_hz=rig.position_cutoff_hz,
        duration=0.6,
    )


# the experiment on each loop of each rig (tests/test_rigs.py: exactly the rigs' loops)
_EXPERIMENTS: dict[tuple[str, str], Callable[[], LoopSpec]] = {
    (PENDULUM.name, "angle"): _pendulum,
    (ALTITUDE.name, "height"): _altitude,
    (DC_MOTOR.name, "speed"): _dc_motor_speed,
    (DC_MOTOR.name, "position"): _dc_motor_position,
}

#: The named loops of :func:`plant_loop`: every loop of :data:`robustpid.sim.rigs.RIGS`, by
#: :func:`robustpid.sim.rigs.loop_key` (the rig's name for its first loop, ``dc_motor`` and
#: ``dc_motor_position`` for the DC motor's speed and position loops).
LOOPS: dict[str, Callable[[], LoopSpec]] = {
    loop_key(name, lp.name): _EXPERIMENTS[(name, lp.name)]
    for name, rig in RIGS.items()
    for lp in rig.loops
}


def plant_loop(name: str) -> LoopSpec:
    """The loop to tune on a named plant (see :data:`LOOPS`).

    ``pendulum``: angle -> torque, the benchmark rig (encoder, gyro as the derivative, +-1 N m
    with a 5 ms lag, 1 kHz). ``altitude``: height -> thrust about hover at 1 m (100 Hz, range
    sensor with 5 mm noise, the vertical speed as the derivative). ``dc_motor``: output speed ->
    voltage (1 kHz, +-12 V). ``dc_motor_position``: output angle -> voltage (the default setup's
    loop). The linear models add half a controller period of dead time for the zero-order hold.

    Parameters
    ----------
    name : str
        One of :data:`LOOPS`.
    """
    try:
        return LOOPS[name]()
    except KeyError:
        raise ValueError(f"unknown loop {name!r}; choose from {tuple(LOOPS)}") from None
