"""The multi-rate closed-loop simulator and its controller interface.

One or more controllers, each at its own rate (an integer divisor of the physics rate), run
against a plant integrated with RK4 at the physics rate; commands are held between controller
ticks. Every signal is recorded and returned as numpy arrays. Runs are deterministic for a seed.

Every setting is checked when it is given (a ``TypeError`` or ``ValueError`` naming it). A run
whose plant state turns NaN or infinite stops at the first controller tick or recorded row that
sees it, with :class:`SimulationDivergedError`, or returns the run so far marked ``diverged``
(``run(..., on_divergence="stop")``); :func:`result_metrics` then gives ``None`` figures and the
reason, never NaN.
"""

from __future__ import annotations

import math
import time
from array import array
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from robustpid import _validate
from robustpid.analysis.response import tracking_error
from robustpid.pid import PID
from robustpid.plants.base import Plant, finite_values
from robustpid.sim.parts import (
    Actuator,
    Disturbance,
    Sensor,
    SetpointLike,
    _is_sequence,
    _setpoint,
    _signal,
)

if TYPE_CHECKING:
    from robustpid.telemetry import Recorder

__all__ = [
    "CascadeLoop",
    "Controller",
    "PIDLoop",
    "SimResult",
    "SimulationDivergedError",
    "Simulator",
    "metrics_of",
    "result_metrics",
]

#: Most physics steps of one run: beyond, the wall time is hours and the recording gigabytes.
MAX_STEPS = 10**9

#: What :meth:`Simulator.run` does when the plant's state turns NaN or infinite.
ON_DIVERGENCE: tuple[str, ...] = ("raise", "stop")


class SimulationDivergedError(ValueError):
    """The plant's state turned NaN or infinite during :meth:`Simulator.run`.

    Raised (with ``on_divergence="raise"``, the default) at the first controller tick or
    recorded row whose state is not finite, or when the plant's step fails with an arithmetic
    error (``math.sin(inf)``, an overflow: chained as the cause); the message names the
    simulated time, the non-finite state components (or the state the step failed from) and
    the commands applied.

    Parameters
    ----------
    message : str
        The error message.
    t, names, state, result
        Kept as the attributes of the same names (below).

    Attributes
    ----------
    t : float
        Simulated time [s] at which the state was found non-finite.
    names : tuple of str
        The non-finite state components (empty when the step failed from a finite state).
    state : list of float
        The whole state at ``t``.
    result : SimResult
        The run up to ``t`` (every row finite), marked ``diverged``.
    """

    def __init__(
        self, message: str, t: float, names: tuple[str, ...], state: list[float], result: SimResult
    ) -> None:
        super().__init__(message)
        self.t = t
        self.names = names
        self.state = state
        self.result = result

    def __reduce__(self) -> tuple[Any, ...]:
        # picklable with its attributes (a process pool sends it back to the parent)
        return (type(self), (str(self), self.t, self.names, self.state, self.result))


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
        """Resolve names against ``plant``.

        Parameters
        ----------
        plant : Plant
            The plant the simulator runs.
        """

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One tick at time ``t`` [s], ``dt`` [s] after the previous one.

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

    def record(self) -> Sequence[float]:
        """The values of ``record_names`` after the last tick."""


def as_function(value: SetpointLike, name: str = "setpoint") -> Callable[[float], float]:
    """A setpoint as a function of time: ``value`` itself if callable, else a constant.

    ``value`` is a finite number or a callable of one argument; ``TypeError`` or ``ValueError``
    (naming ``name``) otherwise.
    """
    checked = _setpoint(name, value)
    if callable(checked):
        return checked
    v = checked
    return lambda t: v


def _optional_signal(name: str, value: object) -> str | None:
    return None if value is None else _signal(name, value)


def _controller_rate(name: str, value: object) -> float:
    return _validate.positive(f"{name} rate_hz", value)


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

    Raises
    ------
    TypeError, ValueError
        For a ``pid`` that is not a :class:`~robustpid.PID`, a signal name that is not a
        non-empty string, a setpoint or feed-forward that is neither a finite number nor a
        callable of one argument, or a ``rate_hz`` that is not finite and > 0.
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
        if not isinstance(pid, PID):
            raise TypeError(f"pid must be a PID, got {pid!r} ({type(pid).__name__})")
        self.pid = pid
        self.measurement = _signal("measurement", measurement)
        self.command = _signal("command", command)
        self.rate_output = _optional_signal("rate_output", rate_output)
        self.setpoint = as_function(setpoint)
        self.feedforward = None if feedforward is None else as_function(feedforward, "feedforward")
        self.rate_hz = _controller_rate("PIDLoop", rate_hz)
        self.name = _signal("name", name)
        self._iy = self._iu = 0
        self._ir: int | None = None
        self._last = (0.0, 0.0)

    def bind(self, plant: Plant) -> None:
        """Find the signals.

        Parameters
        ----------
        plant : Plant
            The plant the simulator runs.
        """
        self._iy = plant.index("output", self.measurement)
        self._iu = plant.index("input", self.command)
        self._ir = None if self.rate_output is None else plant.index("output", self.rate_output)

    def reset(self) -> None:
        """Reset the PID."""
        self.pid.reset()

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One PID update.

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

    Raises
    ------
    TypeError, ValueError
        For a ``cascade`` without levels, ``measurements`` or ``rates`` that are not one signal
        name (or, for a rate, ``None``) per level, or a bad setpoint or name.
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
        levels = getattr(cascade, "levels", None)
        if not isinstance(levels, (list, tuple)) or not levels:
            raise TypeError(f"cascade must be a Cascade (with levels), got {cascade!r}")
        n = len(levels)
        if not _is_sequence(measurements):
            raise TypeError(
                f"measurements must be a sequence of {n} output names, got {measurements!r}"
            )
        if len(measurements) != n:
            raise ValueError(f"one measurement per cascade level: {n} levels, got {measurements!r}")
        if rates is not None:
            if not _is_sequence(rates):
                raise TypeError(
                    f"rates must be a sequence of {n} output names or None, got {rates!r}"
                )
            if len(rates) != n:
                raise ValueError(f"one rate (or None) per cascade level: {n} levels, got {rates!r}")
        self.cascade = cascade
        self.measurements = [_signal(f"measurements[{i}]", m) for i, m in enumerate(measurements)]
        self.rates = (
            None
            if rates is None
            else [_optional_signal(f"rates[{i}]", r) for i, r in enumerate(rates)]
        )
        self.command = _signal("command", command)
        self.setpoint = as_function(setpoint)
        self.name = _signal("name", name)
        self.rate_hz = _controller_rate("cascade", cascade.rate_hz)
        self.record_names = ("setpoint", *cascade.record_names())
        self._iy: list[int] = []
        self._ir: list[int | None] | None = None
        self._iu = 0
        self._sp = 0.0

    def bind(self, plant: Plant) -> None:
        """Find the signals.

        Parameters
        ----------
        plant : Plant
            The plant the simulator runs.
        """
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
        """One tick of the fastest level.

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
        sp = self._sp = self.setpoint(t)
        ms = [y[i] for i in self._iy]
        rs = None if self._ir is None else [None if i is None else y[i] for i in self._ir]
        u[self._iu] = self.cascade.update(sp, ms, rs, dt)

    def record(self) -> Sequence[float]:
        """The outer setpoint, then every level's values."""
        return (self._sp, *self.cascade.record())

    def metrics(self, result: SimResult) -> dict[str, float]:
        """Tracking of the outermost level, and each level's peak and saturation share.

        Parameters
        ----------
        result : SimResult
            The run.
        """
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

    Parameters
    ----------
    plant : str
        Name of the plant that ran.
    state_names, output_names, input_names : tuple of str
        Names of the columns of ``x``, ``y`` and ``u`` (and ``u_applied``).
    t, x, y, u, u_applied, signals, diverged_at, divergence
        The recorded run: see Attributes.
    wall_s : float
        Wall-clock time the run took [s].
    physics_hz : float
        Rate of the physics steps [Hz].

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
    diverged_at : float or None
        Simulated time [s] at which the state turned non-finite, for a run stopped there
        (``run(..., on_divergence="stop")``); ``None`` for a run that went to its end. The rows
        recorded are those before that time, every state in them finite.
    divergence : str or None
        What diverged (the message :class:`SimulationDivergedError` would carry), or ``None``.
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
    diverged_at: float | None = None
    divergence: str | None = None

    @property
    def diverged(self) -> bool:
        """Whether the run stopped because the plant's state turned non-finite."""
        return self.diverged_at is not None

    def state(self, name: str) -> np.ndarray:
        """The column of state ``name``.

        Parameters
        ----------
        name : str
            One of ``state_names``.
        """
        return self.x[:, _column("state", name, self.state_names)]

    def output(self, name: str) -> np.ndarray:
        """The column of measured output ``name``.

        Parameters
        ----------
        name : str
            One of ``output_names``.
        """
        return self.y[:, _column("output", name, self.output_names)]

    def command(self, name: str) -> np.ndarray:
        """The column of command ``name``.

        Parameters
        ----------
        name : str
            One of ``input_names``.
        """
        return self.u[:, _column("input", name, self.input_names)]

    @property
    def simulated_s(self) -> float:
        """Simulated duration [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else math.inf


def _column(kind: str, name: str, names: tuple[str, ...]) -> int:
    try:
        return names.index(name)
    except ValueError:
        raise ValueError(f"the run has no {kind} {name!r}; it has {names}") from None


_CONTROLLER_MEMBERS = ("rate_hz", "name", "record_names", "bind", "reset", "step", "record")


def _controllers(controllers: object) -> list[Controller]:
    """The controllers as a list, each with the :class:`Controller` members, names distinct."""
    if not isinstance(controllers, Sequence) or isinstance(controllers, (str, bytes)):
        raise TypeError(f"controllers must be a sequence of controllers, got {controllers!r}")
    seen: set[str] = set()
    for i, c in enumerate(controllers):
        missing = [m for m in _CONTROLLER_MEMBERS if not hasattr(c, m)]
        if missing:
            raise TypeError(
                f"controllers[{i}] ({type(c).__name__}) is not a Controller: it has no "
                + ", ".join(missing)
            )
        _signal(f"controllers[{i}].name", c.name)
        names = c.record_names
        if not isinstance(names, (tuple, list)) or not all(isinstance(n, str) for n in names):
            raise TypeError(f"controller {c.name!r}: record_names must be a tuple of str")
        if c.name in seen:
            raise ValueError(f"two controllers are named {c.name!r}: their signals would mix")
        seen.add(c.name)
    return list(controllers)


def _parts(name: str, parts: object, kind: type) -> dict[str, Any]:
    """A mapping of signal names to parts of ``kind`` (``None``: empty)."""
    if parts is None:
        return {}
    if not isinstance(parts, Mapping):
        raise TypeError(
            f"{name} must be a mapping of signal names to {kind.__name__}, got {parts!r}"
        )
    out = {}
    for key, part in parts.items():
        _signal(f"{name} key", key)
        if not isinstance(part, kind):
            raise TypeError(f"{name}[{key!r}] must be a {kind.__name__}, got {part!r}")
        out[key] = part
    return out


def _divisor(physics_hz: float, rate_hz: float, what: str) -> int:
    return _validate.divider(what, rate_hz, "physics_hz", physics_hz)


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

    Raises
    ------
    TypeError, ValueError
        For a ``plant`` that is not a :class:`~robustpid.plants.Plant`, a controller without
        the :class:`Controller` members or with a rate that is not finite and > 0, two
        controllers of the same name, a part of the wrong kind, a name the plant does not
        have, a ``physics_hz`` or ``record_hz`` that is not finite and > 0 (or a rate that does
        not divide the physics rate), or a ``seed`` that is not an integer >= 0.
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
        if not isinstance(plant, Plant):
            raise TypeError(f"plant must be a Plant, got {plant!r} ({type(plant).__name__})")
        self.physics_hz = _validate.positive("physics_hz", physics_hz)
        self.plant = plant
        self.controllers = _controllers(controllers)
        self.actuators = _parts("actuators", actuators, Actuator)
        self.sensors = _parts("sensors", sensors, Sensor)
        if isinstance(disturbances, Disturbance) or not isinstance(disturbances, Sequence):
            raise TypeError(f"disturbances must be a sequence of Disturbance, got {disturbances!r}")
        for i, d in enumerate(disturbances):
            if not isinstance(d, Disturbance):
                raise TypeError(f"disturbances[{i}] must be a Disturbance, got {d!r}")
        self.disturbances = list(disturbances)
        self.seed = _validate.integer("seed", seed, minimum=0)
        for name in self.actuators:
            plant.index("input", name)
        for name in self.sensors:
            plant.index("output", name)
        rates = [_controller_rate(f"controller {c.name!r}", c.rate_hz) for c in self.controllers]
        self._every = [
            _divisor(self.physics_hz, r, f"controller {c.name!r} rate_hz")
            for c, r in zip(self.controllers, rates, strict=True)
        ]
        fastest = max(rates, default=self.physics_hz)
        given = _validate.optional_positive("record_hz", record_hz)
        self.record_hz = fastest if given is None else given
        self._record_every = _divisor(self.physics_hz, self.record_hz, "record_hz")
        for c in self.controllers:
            c.bind(plant)

    def run(
        self,
        seconds: float,
        x0: Sequence[float] | None = None,
        u0: Sequence[float] | None = None,
        *,
        on_divergence: str = "raise",
        recorder: Recorder | None = None,
    ) -> SimResult:
        """Simulate ``seconds`` [s] from state ``x0`` (default the plant's initial state).

        Parameters
        ----------
        seconds : float
            Simulated time [s], finite and >= 0, rounded to whole physics steps (at most
            :data:`MAX_STEPS`). ``0`` gives the one row of the initial state (its outputs, and
            the controllers' first tick).
        x0 : sequence of float or None
            The initial state, one finite value per state; ``None`` for the plant's
            ``initial_state()``.
        u0 : sequence of float or None
            The commands and actuator outputs before the first controller tick, one finite
            value per input (default zero).
        on_divergence : {"raise", "stop"}
            What to do when the plant's state turns NaN or infinite (checked, cheaply, at every
            controller tick and every recorded row): ``"raise"`` :class:`SimulationDivergedError`
            (which carries the run up to then), or ``"stop"`` and return that run, marked
            :attr:`SimResult.diverged`.
        recorder : Recorder or None
            Telemetry for this run (:class:`robustpid.telemetry.Recorder`): every
            :class:`PIDLoop` and every level of a :class:`CascadeLoop` recorded as a loop (a
            cascade's as ``<loop name>.<level name>``) on each of its ticks, with the simulated
            time and the ``dt`` it was given (see :mod:`robustpid.sim.recording`); a recorder
            made with ``when_full="wait"`` loses no tick of a run however long. The recorder is
            not closed here. ``None``: no telemetry, at no cost per tick.

        Returns
        -------
        SimResult
            One row per record tick.
        """
        plant = self.plant
        seconds = _validate.nonnegative("seconds", seconds)
        on_divergence = _validate.choice("on_divergence", on_divergence, ON_DIVERGENCE)
        h = 1.0 / self.physics_hz
        n_steps = round(seconds * self.physics_hz)
        if n_steps > MAX_STEPS:
            raise ValueError(
                f"seconds = {seconds:g} at {self.physics_hz:g} Hz is {n_steps:.3g} physics steps; "
                f"a run takes at most {MAX_STEPS:.0e} (hours of wall time, and its recording "
                "would not fit in memory)"
            )
        rng = np.random.default_rng(self.seed)
        if x0 is None:
            x = finite_values(
                f"{plant.name} initial_state()", plant.initial_state(), plant.state_names
            )
        else:
            x = finite_values("x0", x0, plant.state_names)
        n_in, n_dist = len(plant.input_names), len(plant.disturbance_names)
        u = finite_values("u0", u0, plant.input_names) if u0 is not None else [0.0] * n_in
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
        if recorder is not None:  # telemetry: this run's loops wrapped to record their ticks
            from robustpid.sim.recording import recorded_ticks

            ticks = recorded_ticks(ticks, recorder)
        constraints = [d for d in disturbances if type(d).after_step is not Disturbance.after_step]
        # the state is checked at every controller tick and every recorded row: every step
        # whose index is a multiple of the greatest common divisor of their periods
        check_every = math.gcd(record_every, *self._every)
        isfinite = math.isfinite
        diverged_at: float | None = None
        failure: Exception | None = None
        wall0 = time.perf_counter()
        for k in range(n_steps + 1):
            t = k * h
            # a sum of finite values is finite unless it overflows: then look at each one
            if k % check_every == 0 and not isfinite(sum(x)) and not all(map(isfinite, x)):
                diverged_at = t
                break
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
            try:
                step(t, x, ua, w, h)
                if post is not None:
                    post(x)
            except (ArithmeticError, ValueError) as exc:
                # an overflow inside the step (math.sin(inf), a float too large): divergence
                failure = exc
                diverged_at = t
                break
            for d in constraints:
                d.after_step(t, x)
        wall = time.perf_counter() - wall0

        n = len(rec_t)
        for j, ctrl in enumerate(self.controllers):
            if len(rec_sig[j]) != n * len(ctrl.record_names):
                raise ValueError(
                    f"controller {ctrl.name!r}: record() must return one value per record_names "
                    f"entry ({len(ctrl.record_names)})"
                )

        def mat(a: array[float], cols: int) -> np.ndarray:
            return np.frombuffer(a, dtype=float).reshape(n, cols).copy()

        signals: dict[str, np.ndarray] = {}
        for j, ctrl in enumerate(self.controllers):
            block = mat(rec_sig[j], len(ctrl.record_names))
            for col, sig in enumerate(ctrl.record_names):
                signals[f"{ctrl.name}.{sig}"] = block[:, col]
        divergence = None
        if diverged_at is not None:
            bad = tuple(
                name for name, v in zip(plant.state_names, x, strict=True) if not isfinite(v)
            )
            values = ", ".join(
                f"{name}={v!r}"
                for name, v in zip(plant.state_names, x, strict=True)
                if not isfinite(v)
            )
            last = f"{rec_t[-1]:g} s" if n else "the start"
            commands = ", ".join(
                f"{name}={v!r}" for name, v in zip(plant.input_names, ua, strict=True)
            )
            if failure is not None:
                state = ", ".join(
                    f"{name}={v!r}" for name, v in zip(plant.state_names, x, strict=True)
                )
                what = (
                    f"{plant.name} step raised {type(failure).__name__} ({failure}) from the "
                    f"state {state}"
                )
            else:
                what = f"{plant.name} state {values} is not finite"
            divergence = (
                f"the simulation diverged at t = {diverged_at:g} s: {what} "
                f"(finite at {last}; inputs applied {commands or 'none'})"
            )
        result = SimResult(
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
            diverged_at=diverged_at,
            divergence=divergence,
        )
        if diverged_at is not None and on_divergence == "raise":
            raise SimulationDivergedError(
                divergence or "", diverged_at, bad, list(x), result
            ) from failure
        return result


def metrics_of(result: SimResult, loop: str = "pid") -> dict[str, Any]:
    """Tracking figures of one PID loop of a run: RMS, max and final error, saturation share.

    Never NaN: see :func:`result_metrics` for a diverged run and for figures that do not exist.

    Parameters
    ----------
    result : SimResult
        The run.
    loop : str
        Name of the PID loop whose recorded signals (``"<loop>.setpoint"``,
        ``"<loop>.measurement"``, ``"<loop>.saturated"``) are scored.

    Returns
    -------
    dict
        ``rms_error``, ``max_abs_error`` and ``final_abs_error`` [measurement units] and
        ``saturated_share`` (fraction of the recorded ticks at a limit).
    """
    if not isinstance(result, SimResult):
        raise TypeError(f"result must be a SimResult, got {result!r}")
    if f"{loop}.setpoint" not in result.signals:
        loops = sorted({k.split(".", 1)[0] for k in result.signals})
        raise ValueError(f"the run has no loop {loop!r}; it has {loops}")
    return _defined(_metrics_of(result, loop), result)


def _metrics_of(result: SimResult, loop: str) -> dict[str, Any]:
    sp = result.signals[f"{loop}.setpoint"]
    m = result.signals[f"{loop}.measurement"]
    sat = result.signals[f"{loop}.saturated"]
    return {**_tracking(sp - m), "saturated_share": float(np.mean(sat != 0))}


def _tracking(err: np.ndarray) -> dict[str, float]:
    # RMS, largest and final absolute error of a tracking error signal
    te = tracking_error(err)
    return {"rms_error": te.rms, "max_abs_error": te.max_abs, "final_abs_error": te.final_abs}


def result_metrics(sim: Simulator, result: SimResult) -> dict[str, Any]:
    """Figures of a run, from each controller's own ``metrics(result)`` where it has one.

    Other controllers contribute the tracking figures of their recorded loop (see
    :func:`metrics_of`), prefixed by the loop's name.

    No figure is NaN or infinite. For a run that diverged (:attr:`SimResult.diverged`, from
    ``run(..., on_divergence="stop")``) every figure is ``None`` (the run has no final error,
    no RMS over its length) and two keys say why: ``"diverged_at_s"`` (the simulated time [s])
    and ``"divergence"`` (the message). Otherwise a figure that came out NaN or infinite (from a
    non-finite signal, e.g. a setpoint function returning NaN) is ``None``, and ``"undefined"``
    lists those figures. ``None`` is JSON's ``null``.

    Parameters
    ----------
    sim : Simulator
        The simulator that made the run (its controllers are asked for their figures).
    result : SimResult
        The run.
    """
    out: dict[str, Any] = {}
    for ctrl in sim.controllers:
        own = getattr(ctrl, "metrics", None)
        if callable(own):
            out.update(own(result))
        elif f"{ctrl.name}.setpoint" in result.signals:
            for key, value in _metrics_of(result, ctrl.name).items():
                out[f"{ctrl.name}.{key}"] = value
    return _defined(out, result)


def _defined(figures: dict[str, Any], result: SimResult) -> dict[str, Any]:
    """``figures`` without NaN or infinity: ``None`` in their place, and the reason."""
    if result.diverged:
        out: dict[str, Any] = dict.fromkeys(figures)
        out["diverged_at_s"] = result.diverged_at
        out["divergence"] = result.divergence
        return out
    out = {}
    undefined = []
    for key, value in figures.items():
        if isinstance(value, float) and not math.isfinite(value):
            out[key] = None
            undefined.append(key)
        else:
            out[key] = value
    if undefined:
        out["undefined"] = "not finite (from a non-finite signal): " + ", ".join(undefined)
    return out
