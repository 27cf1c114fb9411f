"""The multi-rate closed-loop simulator and its controller interface.

One or more controllers, each at its own rate (an integer divisor of the physics rate), run
against a plant integrated with RK4 at the physics rate; commands are held between controller
ticks. Every signal is recorded and returned as numpy arrays. Runs are deterministic for a seed.
"""

from __future__ import annotations

import math
import time
from array import array
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from robustpid.pid import PID
from robustpid.plants.base import Plant
from robustpid.sim.parts import Actuator, Disturbance, Sensor, SetpointLike

__all__ = [
    "CascadeLoop",
    "Controller",
    "PIDLoop",
    "SimResult",
    "Simulator",
    "metrics_of",
    "result_metrics",
]


@runtime_checkable
class Controller(Protocol):
    """What the simulator asks of a controller.

    ``bind`` resolves signal names against the plant once; ``step`` runs one tick: it reads the
    measured outputs ``y`` (in the plant's ``output_names`` order) and writes the commands it owns
    into ``u`` (in ``input_names`` order). ``record`` returns the values named by
    ``record_names`` for the log.
    """

    rate_hz: float
    name: str
    record_names: tuple[str, ...]

    def bind(self, plant: Plant) -> None:
        """Resolve names against ``plant``."""

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One tick at time ``t`` [s], ``dt`` [s] after the previous one."""

    def record(self) -> Sequence[float]:
        """The values of ``record_names`` after the last tick."""


def as_function(value: SetpointLike) -> Callable[[float], float]:
    """A setpoint as a function of time: ``value`` itself if callable, else a constant."""
    if callable(value):
        return value
    v = float(value)
    return lambda t: v


class PIDLoop:
    """A :class:`~robustpid.PID` closing one loop: measured output -> command.

    Parameters
    ----------
    pid : PID
        The controller.
    measurement : str
        The plant output it regulates.
    command : str
        The plant input it drives.
    setpoint : float or callable
        The target, constant or a function of time [s].
    rate_hz : float
        Tick rate [Hz].
    rate_output : str or None
        A plant output used as ``measurement_rate`` (e.g. a gyro for an angle loop).
    feedforward : float, callable or None
        Per-call feed-forward, constant or a function of time; ``None`` uses the PID's own.
    name : str
        Prefix of this loop's recorded signals.
    """

    record_names: tuple[str, ...] = (
        "setpoint",
        "measurement",
        "command",
        "p",
        "i",
        "d",
        "ff",
        "saturated",
    )

    def __init__(
        self,
        pid: PID,
        measurement: str,
        command: str,
        setpoint: SetpointLike = 0.0,
        rate_hz: float = 1000.0,
        rate_output: str | None = None,
        feedforward: SetpointLike | None = None,
        name: str = "pid",
    ) -> None:
        self.pid = pid
        self.measurement, self.command, self.rate_output = measurement, command, rate_output
        self.setpoint = as_function(setpoint)
        self.feedforward = None if feedforward is None else as_function(feedforward)
        self.rate_hz = float(rate_hz)
        self.name = name
        self._iy = self._iu = 0
        self._ir: int | None = None
        self._last = (0.0, 0.0)

    def bind(self, plant: Plant) -> None:
        """Find the signals."""
        self._iy = plant.index("output", self.measurement)
        self._iu = plant.index("input", self.command)
        self._ir = None if self.rate_output is None else plant.index("output", self.rate_output)

    def reset(self) -> None:
        """Reset the PID."""
        self.pid.reset()

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One PID update."""
        sp = self.setpoint(t)
        m = y[self._iy]
        rate = None if self._ir is None else y[self._ir]
        ff = None if self.feedforward is None else self.feedforward(t)
        u[self._iu] = self.pid.update(sp, m, dt, rate, ff)
        self._last = (sp, m)

    def record(self) -> Sequence[float]:
        """Setpoint, measurement, command and the PID's components."""
        c = self.pid.components
        return (self._last[0], self._last[1], c.output, c.p, c.i, c.d, c.feedforward, c.saturated)


class CascadeLoop:
    """A :class:`~robustpid.Cascade` closing a chain of loops on one plant input.

    Parameters
    ----------
    cascade : Cascade
        The chain, outermost first; the simulator ticks this at ``cascade.rate_hz`` (the
        fastest level's rate) and the cascade runs its slower levels itself.
    measurements : sequence of str
        The plant output each level regulates, outermost first.
    command : str
        The plant input the innermost level drives.
    setpoint : float or callable
        The outermost target, constant or a function of time [s].
    rates : sequence of str or None
        Per level, an output used as that level's measured rate, or ``None``.
    name : str
        Prefix of the recorded signals (``"<name>.<level>.<signal>"``).
    """

    def __init__(
        self,
        cascade: Any,
        measurements: Sequence[str],
        command: str,
        setpoint: SetpointLike = 0.0,
        rates: Sequence[str | None] | None = None,
        name: str = "cascade",
    ) -> None:
        if len(measurements) != len(cascade.levels):
            raise ValueError("one measurement per cascade level")
        if rates is not None and len(rates) != len(cascade.levels):
            raise ValueError("one rate (or None) per cascade level")
        self.cascade = cascade
        self.measurements = list(measurements)
        self.rates = None if rates is None else list(rates)
        self.command = command
        self.setpoint = as_function(setpoint)
        self.name = name
        self.rate_hz = float(cascade.rate_hz)
        self.record_names = ("setpoint", *cascade.record_names())
        self._iy: list[int] = []
        self._ir: list[int | None] | None = None
        self._iu = 0
        self._sp = 0.0

    def bind(self, plant: Plant) -> None:
        """Find the signals."""
        self._iy = [plant.index("output", m) for m in self.measurements]
        self._ir = (
            None
            if self.rates is None
            else [None if r is None else plant.index("output", r) for r in self.rates]
        )
        self._iu = plant.index("input", self.command)

    def reset(self) -> None:
        """Reset every level."""
        self.cascade.reset()

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One tick of the fastest level."""
        sp = self._sp = self.setpoint(t)
        ms = [y[i] for i in self._iy]
        rs = None if self._ir is None else [None if i is None else y[i] for i in self._ir]
        u[self._iu] = self.cascade.update(sp, ms, rs, dt)

    def record(self) -> Sequence[float]:
        """The outer setpoint, then every level's values."""
        return (self._sp, *self.cascade.record())

    def metrics(self, result: SimResult) -> dict[str, float]:
        """Tracking of the outermost level, and each level's peak and saturation share."""
        sig = result.signals
        outer = self.cascade.levels[0].name
        err = sig[f"{self.name}.setpoint"] - sig[f"{self.name}.{outer}.measurement"]
        out = {f"{self.name}.{k}": v for k, v in _tracking(err).items()}
        for lv in self.cascade.levels:
            key = f"{self.name}.{lv.name}"
            out[f"{key}.max_abs_measurement"] = float(np.max(np.abs(sig[f"{key}.measurement"])))
            out[f"{key}.saturated_share"] = float(np.mean(sig[f"{key}.saturated"] != 0))
        return out


@dataclass
class SimResult:
    """Everything a run recorded, one row per record tick.

    Attributes
    ----------
    t : numpy.ndarray
        Time [s], shape (N,).
    x : numpy.ndarray
        True state, (N, n), columns ``state_names``.
    y : numpy.ndarray
        Measured outputs as the controllers saw them, (N, m), columns ``output_names``.
    u : numpy.ndarray
        Commands, (N, k), columns ``input_names``.
    u_applied : numpy.ndarray
        Actuator outputs, (N, k).
    signals : dict of str to numpy.ndarray
        Each controller's recorded signals, as ``"<name>.<signal>"``.
    """

    plant: str
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    u_applied: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    wall_s: float = 0.0
    physics_hz: float = 0.0

    def state(self, name: str) -> np.ndarray:
        """The column of state ``name``."""
        return self.x[:, self.state_names.index(name)]

    def output(self, name: str) -> np.ndarray:
        """The column of measured output ``name``."""
        return self.y[:, self.output_names.index(name)]

    def command(self, name: str) -> np.ndarray:
        """The column of command ``name``."""
        return self.u[:, self.input_names.index(name)]

    @property
    def simulated_s(self) -> float:
        """Simulated duration [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else math.inf


def _divisor(physics_hz: float, rate_hz: float, what: str) -> int:
    ratio = physics_hz / rate_hz
    every = round(ratio)
    if every < 1 or abs(ratio - every) > 1e-9 * ratio:
        raise ValueError(
            f"{what} rate {rate_hz:g} Hz must divide the physics rate {physics_hz:g} Hz "
            "by a whole number"
        )
    return every


class Simulator:
    """Run controllers against a plant.

    Parameters
    ----------
    plant : Plant
        The physics.
    controllers : sequence of Controller
        Each at its own ``rate_hz``, a whole divisor of ``physics_hz``. Controllers due at the
        same physics step tick in the order given (put an outer loop before its inner loop).
    physics_hz : float
        RK4 rate [Hz] (default 1000).
    actuators : mapping of str to Actuator
        Per plant input; an input without one passes unchanged.
    sensors : mapping of str to Sensor
        Per plant output; an output without one is read exactly.
    disturbances : sequence of Disturbance
        The world's actions.
    seed : int
        Seed of every random draw of a run (sensor noise, gusts, random kicks).
    record_hz : float or None
        Recording rate; default the fastest controller's rate.
    """

    def __init__(
        self,
        plant: Plant,
        controllers: Sequence[Controller],
        *,
        physics_hz: float = 1000.0,
        actuators: Mapping[str, Actuator] | None = None,
        sensors: Mapping[str, Sensor] | None = None,
        disturbances: Sequence[Disturbance] = (),
        seed: int = 0,
        record_hz: float | None = None,
    ) -> None:
        if not physics_hz > 0:
            raise ValueError("physics_hz must be > 0")
        self.plant = plant
        self.controllers = list(controllers)
        self.physics_hz = float(physics_hz)
        self.actuators = dict(actuators or {})
        self.sensors = dict(sensors or {})
        self.disturbances = list(disturbances)
        self.seed = seed
        for name in self.actuators:
            plant.index("input", name)
        for name in self.sensors:
            plant.index("output", name)
        self._every = [
            _divisor(self.physics_hz, c.rate_hz, f"controller {c.name!r}") for c in self.controllers
        ]
        fastest = max((c.rate_hz for c in self.controllers), default=self.physics_hz)
        self.record_hz = float(record_hz or fastest)
        self._record_every = _divisor(self.physics_hz, self.record_hz, "record")
        for c in self.controllers:
            c.bind(plant)

    def run(
        self,
        seconds: float,
        x0: Sequence[float] | None = None,
        u0: Sequence[float] | None = None,
    ) -> SimResult:
        """Simulate ``seconds`` [s] from state ``x0`` (default the plant's initial state).

        ``u0`` are the commands and actuator outputs before the first controller tick (default
        zero). Returns a :class:`SimResult`.
        """
        plant = self.plant
        h = 1.0 / self.physics_hz
        n_steps = round(seconds * self.physics_hz)
        rng = np.random.default_rng(self.seed)
        x = list(plant.initial_state() if x0 is None else x0)
        if len(x) != len(plant.state_names):
            raise ValueError(f"x0 needs {len(plant.state_names)} values {plant.state_names}")
        n_in, n_dist = len(plant.input_names), len(plant.disturbance_names)
        u = list(u0) if u0 is not None else [0.0] * n_in
        # per-input actuator (None: pass through); per-output sensor
        acts = [self.actuators.get(name) for name in plant.input_names]
        for i, a in enumerate(acts):
            if a is not None:
                a.reset(u[i])
        sens = [self.sensors.get(name) for name in plant.output_names]
        fastest_every = min(self._every, default=1)
        n_reads = n_steps // fastest_every + 2
        for s in sens:
            if s is not None:
                s.reset(rng, n_reads)
        for d in self.disturbances:
            d.reset(rng, plant, h, n_steps)
        for c in self.controllers:
            c.reset()
        controllers = list(zip(self.controllers, self._every, strict=True))
        disturbances = self.disturbances
        record_every = self._record_every
        ua = [a.value if a is not None else u[i] for i, a in enumerate(acts)]
        w = [0.0] * n_dist
        y = plant.outputs(0.0, x, ua)

        # recording into flat arrays of doubles: cheap appends, one numpy view at the end
        rec_t = array("d")
        rec_x, rec_y, rec_u, rec_ua = array("d"), array("d"), array("d"), array("d")
        rec_sig = [array("d") for _ in self.controllers]
        last_tick = [-math.inf] * len(controllers)

        step = plant.step
        post = plant.post_step if type(plant).post_step is not Plant.post_step else None
        outputs = plant.outputs
        active_sensors = [(i, s) for i, s in enumerate(sens) if s is not None]
        active_acts = [(i, a) for i, a in enumerate(acts) if a is not None]
        passive_inputs = [i for i, a in enumerate(acts) if a is None]
        ticks = [(ctrl, every, j) for j, (ctrl, every) in enumerate(controllers)]
        constraints = [d for d in disturbances if type(d).after_step is not Disturbance.after_step]
        wall0 = time.perf_counter()
        for k in range(n_steps + 1):
            t = k * h
            ticked = False
            for ctrl, every, j in ticks:
                if k % every == 0:
                    if not ticked:
                        y = outputs(t, x, ua)
                        for i, s in active_sensors:
                            y[i] = s.read(t, y[i])
                        ticked = True
                    lt = last_tick[j]
                    dt = t - lt if lt > -math.inf else every * h
                    last_tick[j] = t
                    ctrl.step(t, dt, y, u)
            if k % record_every == 0:
                # y: the measurements as the controllers last saw them
                rec_t.append(t)
                rec_x.extend(x)
                rec_y.extend(y)
                rec_u.extend(u)
                rec_ua.extend(ua)
                for ctrl, _, j in ticks:
                    rec_sig[j].extend(ctrl.record())
            if k == n_steps:
                break
            for i, a in active_acts:
                ua[i] = a.apply(u[i], h)
            for i in passive_inputs:
                ua[i] = u[i]
            if disturbances:
                for i in range(n_dist):
                    w[i] = 0.0
                for d in disturbances:
                    d.apply(t, x, w)
            step(t, x, ua, w, h)
            if post is not None:
                post(x)
            for d in constraints:
                d.after_step(t, x)
        wall = time.perf_counter() - wall0

        n = len(rec_t)

        def mat(a: array[float], cols: int) -> np.ndarray:
            return np.frombuffer(a, dtype=float).reshape(n, cols).copy()

        signals: dict[str, np.ndarray] = {}
        for j, ctrl in enumerate(self.controllers):
            block = mat(rec_sig[j], len(ctrl.record_names))
            for col, sig in enumerate(ctrl.record_names):
                signals[f"{ctrl.name}.{sig}"] = block[:, col]
        return SimResult(
            plant=plant.name,
            state_names=tuple(plant.state_names),
            output_names=tuple(plant.output_names),
            input_names=tuple(plant.input_names),
            t=np.frombuffer(rec_t, dtype=float).copy(),
            x=mat(rec_x, len(plant.state_names)),
            y=mat(rec_y, len(plant.output_names)),
            u=mat(rec_u, n_in),
            u_applied=mat(rec_ua, n_in),
            signals=signals,
            wall_s=wall,
            physics_hz=self.physics_hz,
        )


def metrics_of(result: SimResult, loop: str = "pid") -> dict[str, Any]:
    """Tracking figures of one PID loop of a run: RMS, max and final error, saturation share."""
    sp = result.signals[f"{loop}.setpoint"]
    m = result.signals[f"{loop}.measurement"]
    sat = result.signals[f"{loop}.saturated"]
    return {**_tracking(sp - m), "saturated_share": float(np.mean(sat != 0))}


def _tracking(err: np.ndarray) -> dict[str, float]:
    # RMS, largest and final absolute error of a tracking error signal
    return {
        "rms_error": float(np.sqrt(np.mean(err**2))),
        "max_abs_error": float(np.max(np.abs(err))),
        "final_abs_error": float(abs(err[-1])),
    }


def result_metrics(sim: Simulator, result: SimResult) -> dict[str, Any]:
    """Figures of a run, from each controller's own ``metrics(result)`` where it has one.

    Other controllers contribute the tracking figures of their recorded loop (see
    :func:`metrics_of`), prefixed by the loop's name.
    """
    out: dict[str, Any] = {}
    for ctrl in sim.controllers:
        own = getattr(ctrl, "metrics", None)
        if callable(own):
            out.update(own(result))
        elif f"{ctrl.name}.setpoint" in result.signals:
            for key, value in metrics_of(result, ctrl.name).items():
                out[f"{ctrl.name}.{key}"] = value
    return out
