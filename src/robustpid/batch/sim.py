"""A batched closed-loop simulator: N episodes of a rig with batched PID loops, run at once.

:class:`BatchSimulator` is the batched analogue of :class:`robustpid.sim.Simulator`: one batched
plant (:mod:`robustpid.batch.plants`, a column per episode), per plant input a column of
actuators, per output a column of sensors, and :class:`BatchPIDLoop` controllers (the batched
:class:`robustpid.sim.PIDLoop`: a :class:`~robustpid.batch.BatchPID` reading an output by name
and driving an input by name, each at its own rate). Each episode has its own seed: its
generator is ``numpy.random.default_rng(seed)``, drawn in the scalar simulator's order (the
sensors in output order). Each episode's signals equal those of the scalar simulator run alone
with that episode's seed and parts (the same operations in the same order, so the same floats;
``tests/test_batch_rigs.py``).

:func:`simulate_batch` runs the default closed loop of a rig (:mod:`robustpid.sim.setups`) over
N episodes with per-episode seeds, per-episode rig parameters and per-episode PID settings;
:func:`reference_simulator` builds the scalar run of one such episode.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from robustpid import _validate
from robustpid.batch.parts import BatchActuator, BatchSensor, NoiseBlocks, draw_noise
from robustpid.batch.pid import BatchPID
from robustpid.batch.plants import BatchAltitude, BatchCartPole, BatchDCMotor, BatchPendulum
from robustpid.cascade import Cascade, Level
from robustpid.controllers import cartpole_cascade
from robustpid.pid import PID
from robustpid.sim import rigs as _rigs
from robustpid.sim.core import CascadeLoop, PIDLoop, SimResult, Simulator, result_metrics
from robustpid.sim.parts import Actuator, Sensor, steps

__all__ = [
    "BATCH_RIGS",
    "BatchCascadeLoop",
    "BatchLevel",
    "BatchPIDLoop",
    "BatchResult",
    "BatchSimulator",
    "reference_simulator",
    "simulate_batch",
    "vary_rig",
]

BatchPlant = BatchAltitude | BatchCartPole | BatchDCMotor | BatchPendulum

#: A setpoint or feed-forward of a batched loop: a number, an array of one value per episode,
#: or a function of time [s] returning either.
BatchSignal = float | np.ndarray | Callable[[float], Any]


def _per_episode(name: str, value: object, n: int) -> float | np.ndarray | Callable[[float], Any]:
    # a finite number, an (n,) array of finite numbers, or a callable of time
    if callable(value):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return _validate.finite(name, value)
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise ValueError(
            f"{name} must be a number, {n} numbers or a function of time, got {value!r}"
        )
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


def _at(value: float | np.ndarray | Callable[[float], Any], t: float) -> Any:
    return value(t) if callable(value) else value


class BatchPIDLoop:
    """A :class:`~robustpid.batch.BatchPID` closing one loop in every episode.

    The batched :class:`robustpid.sim.PIDLoop`: row ``j`` of the PID is episode ``j``'s
    controller. Its recorded signals are the scalar loop's (``setpoint``, ``measurement``,
    ``command``, ``p``, ``i``, ``d``, ``ff``, ``saturated``), one column per episode.

    Parameters
    ----------
    pid : BatchPID
        The controllers, one row per episode.
    measurement : str
        The plant output it regulates.
    command : str
        The plant input it drives.
    setpoint : float, numpy.ndarray or callable
        The target: a number, one per episode (shape ``(n,)``), or a function of time [s]
        returning either.
    rate_hz : float
        Tick rate [Hz].
    rate_output : str or None
        A plant output used as ``measurement_rate``.
    feedforward : float, numpy.ndarray, callable or None
        Per-call feed-forward like ``setpoint``; ``None`` uses the PID's own.
    name : str
        Prefix of this loop's recorded signals.
    """

    record_names: tuple[str, ...] = PIDLoop.record_names

    def __init__(
        self,
        pid: BatchPID,
        measurement: str,
        command: str,
        setpoint: BatchSignal = 0.0,
        rate_hz: float = 1000.0,
        rate_output: str | None = None,
        feedforward: BatchSignal | None = None,
        name: str = "pid",
    ) -> None:
        if not isinstance(pid, BatchPID):
            raise TypeError(f"pid must be a BatchPID, got {pid!r} ({type(pid).__name__})")
        self.pid = pid
        self.n = pid.n
        self.measurement = _validate.name("measurement", measurement)
        self.command = _validate.name("command", command)
        self.rate_output = (
            None if rate_output is None else _validate.name("rate_output", rate_output)
        )
        self.setpoint = _per_episode("setpoint", setpoint, self.n)
        self.feedforward = (
            None if feedforward is None else _per_episode("feedforward", feedforward, self.n)
        )
        self.rate_hz = _validate.positive("BatchPIDLoop rate_hz", rate_hz)
        self.name = _validate.name("name", name)
        self._iy = self._iu = 0
        self._ir: int | None = None
        self._sp: Any = 0.0
        self._m = np.zeros(self.n)

    def scorer(self) -> Any:
        """What :func:`robustpid.sim.result_metrics` asks of the loop: its name."""
        return _Loop(self.name)

    def bind(self, output_names: Sequence[str], input_names: Sequence[str]) -> None:
        """Find the signals among the plant's outputs and inputs.

        Parameters
        ----------
        output_names, input_names : sequence of str
            The plant's outputs and inputs, in order.
        """
        self._iy = _index("output", self.measurement, output_names)
        self._iu = _index("input", self.command, input_names)
        self._ir = (
            None if self.rate_output is None else _index("output", self.rate_output, output_names)
        )

    def reset(self) -> None:
        """Reset the PIDs."""
        self.pid.reset()

    def step(self, t: float, dt: float, y: np.ndarray, u: np.ndarray) -> None:
        """One update of every row.

        Parameters
        ----------
        t : float
            Time of the tick [s].
        dt : float
            Time since the previous tick [s].
        y : numpy.ndarray
            Measured outputs, ``(n_outputs, N)``.
        u : numpy.ndarray
            Commands, ``(n_inputs, N)``; the loop writes its row.
        """
        sp = _at(self.setpoint, t)
        m = y[self._iy]
        rate = None if self._ir is None else y[self._ir]
        ff = None if self.feedforward is None else _at(self.feedforward, t)
        u[self._iu] = self.pid.update(sp, m, dt, measurement_rate=rate, feedforward=ff)
        self._sp, self._m = sp, m

    def record(self, out: np.ndarray) -> None:
        """Write the recorded signals into ``out`` (``(len(record_names), N)``).

        Parameters
        ----------
        out : numpy.ndarray
            The row block of one recorded tick.
        """
        c = self.pid.components
        out[0] = self._sp
        out[1] = self._m
        out[2] = c.output
        out[3] = c.p
        out[4] = c.i
        out[5] = c.d
        out[6] = c.feedforward
        out[7] = c.saturated


@dataclass(frozen=True)
class BatchLevel:
    """One level of a :class:`BatchCascadeLoop` (the batched :class:`robustpid.Level`).

    Parameters
    ----------
    name : str
        The level's name (its recorded signals are ``"<loop>.<name>.<signal>"``).
    pid : BatchPID
        Its controllers, one row per episode.
    rate_hz : float
        Its rate [Hz]; the fastest level's rate is a whole multiple of it.
    reverse : bool
        Reverse acting (setpoint, measurement and rate negated), as on :class:`robustpid.Level`.
    """

    name: str
    pid: BatchPID
    rate_hz: float
    reverse: bool = False


class BatchCascadeLoop:
    """A chain of batched levels on one plant input: :class:`robustpid.sim.CascadeLoop`, batched.

    Each row of the levels' PIDs is one episode's :class:`robustpid.Cascade`: each level's
    output is the next one's setpoint (held between its ticks), and saturation passes outwards
    (per row) as there. The simulator ticks it at the fastest level's rate.

    Parameters
    ----------
    levels : sequence of BatchLevel
        The chain, outermost first.
    measurements : sequence of str
        The plant output each level regulates, outermost first.
    command : str
        The plant input the innermost level drives.
    setpoint : float, numpy.ndarray or callable
        The outermost target: a number, one per episode, or a function of time [s].
    rates : sequence of str or None, or None
        Per level, an output used as that level's measured rate, or ``None``.
    name : str
        Prefix of the recorded signals.
    """

    def __init__(
        self,
        levels: Sequence[BatchLevel],
        measurements: Sequence[str],
        command: str,
        setpoint: BatchSignal = 0.0,
        rates: Sequence[str | None] | None = None,
        name: str = "cascade",
    ) -> None:
        self.levels = list(levels)
        if not self.levels or not all(isinstance(lv, BatchLevel) for lv in self.levels):
            raise TypeError(f"levels must be a non-empty sequence of BatchLevel, got {levels!r}")
        k = len(self.levels)
        if len(measurements) != k or (rates is not None and len(rates) != k):
            raise ValueError(f"one measurement (and rate or None) per level: {k} levels")
        self.n = self.levels[0].pid.n
        if any(lv.pid.n != self.n for lv in self.levels):
            raise ValueError("every level must have one row per episode")
        self.measurements = [_validate.name("measurement", m) for m in measurements]
        self.rates = (
            None
            if rates is None
            else [None if r is None else _validate.name("rate", r) for r in rates]
        )
        self.command = _validate.name("command", command)
        self.setpoint = _per_episode("setpoint", setpoint, self.n)
        self.name = _validate.name("name", name)
        self.rate_hz = max(
            _validate.positive(f"level {lv.name!r} rate_hz", lv.rate_hz) for lv in self.levels
        )
        self._dividers = [
            _validate.divider(f"level {lv.name!r} rate_hz", lv.rate_hz, "the fastest", self.rate_hz)
            for lv in self.levels
        ]
        signals = ("setpoint", "measurement", "output", "p", "i", "d", "saturated")
        self.record_names = ("setpoint", *(f"{lv.name}.{s}" for lv in self.levels for s in signals))
        self._iy: list[int] = []
        self._ir: list[int | None] = []
        self._iu = 0
        self.reset()

    def bind(self, output_names: Sequence[str], input_names: Sequence[str]) -> None:
        """Find the signals among the plant's outputs and inputs.

        Parameters
        ----------
        output_names, input_names : sequence of str
            The plant's outputs and inputs, in order.
        """
        self._iy = [_index("output", m, output_names) for m in self.measurements]
        self._ir = [
            None if r is None else _index("output", r, output_names)
            for r in (self.rates or [None] * len(self.levels))
        ]
        self._iu = _index("input", self.command, input_names)

    def reset(self) -> None:
        """Reset every level (as :meth:`robustpid.Cascade.reset`)."""
        n = self.n
        self._count = 0
        self._dt_sum = [0.0] * len(self.levels)
        self._blocked = [np.zeros(n, dtype=np.int8) for _ in self.levels]
        self._sp_lv: list[Any] = [0.0] * len(self.levels)
        self._m_lv: list[Any] = [0.0] * len(self.levels)
        self._out: list[Any] = []
        for lv in self.levels:
            lv.pid.reset()
            self._out.append(lv.pid.last_output)
        self._sp: Any = 0.0

    def step(self, t: float, dt: float, y: np.ndarray, u: np.ndarray) -> None:
        """One tick of the fastest level (the operations of :meth:`robustpid.Cascade.update`).

        Parameters
        ----------
        t : float
            Time of the tick [s].
        dt : float
            Time since the previous tick [s].
        y : numpy.ndarray
            Measured outputs, ``(n_outputs, N)``.
        u : numpy.ndarray
            Commands, ``(n_inputs, N)``; the loop writes its row.
        """
        sp = self._sp = _at(self.setpoint, t)
        count = self._count
        self._count = count + 1
        for i, lv in enumerate(self.levels):
            self._dt_sum[i] += dt
            if count % self._dividers[i] == 0:
                m = y[self._iy[i]]
                ir = self._ir[i]
                r = None if ir is None else y[ir]
                if lv.reverse:
                    out = lv.pid.update(
                        -sp, -m, self._dt_sum[i], measurement_rate=None if r is None else -r
                    )
                else:
                    out = lv.pid.update(sp, m, self._dt_sum[i], measurement_rate=r)
                self._sp_lv[i], self._m_lv[i], self._out[i] = sp, m, out
                self._dt_sum[i] = 0.0
            sp = self._out[i]
        blocked: np.ndarray = np.zeros(self.n, dtype=np.int8)
        for i in reversed(range(len(self.levels))):
            lv = self.levels[i]
            if not np.array_equal(blocked, self._blocked[i]):
                # (rows whose flag is unchanged get it again: no effect without tracking)
                self._blocked[i] = blocked
                lv.pid.set_saturation(blocked)
            own = lv.pid.saturation
            direction = np.where(own != 0, own, blocked).astype(np.int8)
            blocked = -direction if lv.reverse else direction
        u[self._iu] = sp

    def record(self, out: np.ndarray) -> None:
        """Write the recorded signals into ``out`` (``(len(record_names), N)``).

        Parameters
        ----------
        out : numpy.ndarray
            The row block of one recorded tick.
        """
        out[0] = self._sp
        row = 1
        for i, lv in enumerate(self.levels):
            c = lv.pid.components
            for v in (self._sp_lv[i], self._m_lv[i], self._out[i], c.p, c.i, c.d, c.saturated):
                out[row] = v
                row += 1

    def scorer(self) -> Any:
        """A scalar :class:`robustpid.sim.CascadeLoop` of the same names, for its figures."""
        levels = [Level(lv.name, PID(1.0), lv.rate_hz, reverse=lv.reverse) for lv in self.levels]
        return CascadeLoop(Cascade(levels), self.measurements, self.command, name=self.name)


def _index(kind: str, name: str, names: Sequence[str]) -> int:
    if name not in names:
        raise ValueError(f"unknown {kind} {name!r}; the plant has {tuple(names)}")
    return list(names).index(name)


def _divisor(physics_hz: float, rate: float, what: str) -> int:
    return _validate.divider(what, rate, "physics_hz", physics_hz)


@dataclass
class BatchResult:
    """Everything a batched run recorded: one row per record tick, one column per episode.

    Parameters
    ----------
    plant : str
        Name of the plant.
    state_names, output_names, input_names : tuple of str
        Names of the rows of ``x``, ``y`` and ``u`` (and ``u_applied``).
    t : numpy.ndarray
        Record times [s], ``(n_rec,)``.
    x, y, u, u_applied : numpy.ndarray
        States, measured outputs (as the controllers last saw them), commands and applied
        inputs, ``(n_rec, rows, N)``.
    signals : dict of str to numpy.ndarray
        Each controller's recorded signals (``"<loop>.<signal>"``), ``(n_rec, N)``.
    seeds : tuple of int
        Each episode's seed.
    physics_hz : float
        The physics rate [Hz].
    wall_s : float
        Wall time of the run [s].
    diverged_at : list of float or None
        Per episode, the time [s] at which its state was found non-finite, or ``None``.
    divergence : list of str or None
        Per episode, why it diverged (the scalar simulator's message), or ``None``.
    scorers : tuple
        Per controller, what :func:`robustpid.sim.result_metrics` asks of it (its name, and
        a cascade's ``metrics``).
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
    signals: dict[str, np.ndarray]
    seeds: tuple[int, ...]
    physics_hz: float
    wall_s: float
    diverged_at: list[float | None] = field(default_factory=list)
    divergence: list[str | None] = field(default_factory=list)
    scorers: tuple[Any, ...] = ()

    @property
    def n(self) -> int:
        """How many episodes."""
        return len(self.seeds)

    def episode(self, j: int) -> SimResult:
        """Episode ``j`` as the scalar simulator's :class:`~robustpid.sim.SimResult`.

        A diverged episode keeps the rows before its divergence and is marked
        :attr:`~robustpid.sim.SimResult.diverged` (as ``run(..., on_divergence="stop")``).

        Parameters
        ----------
        j : int
            The episode, ``0 <= j < n``.
        """
        j = _validate.integer("j", j, minimum=0)
        if j >= self.n:
            raise ValueError(f"j must be < {self.n}, got {j}")
        at = self.diverged_at[j] if self.diverged_at else None
        rows = len(self.t) if at is None else int(np.searchsorted(self.t, at, side="left"))

        def col(a: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(a[:rows, :, j])

        return SimResult(
            plant=self.plant,
            state_names=self.state_names,
            output_names=self.output_names,
            input_names=self.input_names,
            t=self.t[:rows].copy(),
            x=col(self.x),
            y=col(self.y),
            u=col(self.u),
            u_applied=col(self.u_applied),
            signals={k: np.ascontiguousarray(v[:rows, j]) for k, v in self.signals.items()},
            wall_s=self.wall_s / max(self.n, 1),
            physics_hz=self.physics_hz,
            diverged_at=at,
            divergence=self.divergence[j] if self.divergence else None,
        )

    def metrics(self) -> list[dict[str, Any]]:
        """Per episode, :func:`robustpid.sim.result_metrics` of its run (the same figures)."""
        # result_metrics reads only the controllers' names and metrics methods
        sim = cast(Simulator, _Named(list(self.scorers)))
        return [result_metrics(sim, self.episode(j)) for j in range(self.n)]


@dataclass
class _Loop:
    name: str


@dataclass
class _Named:
    controllers: list[Any]


def _outputs(plant: BatchPlant, x: np.ndarray, ua: np.ndarray) -> np.ndarray:
    # the ideal outputs, a fresh (n_outputs, N) array
    if isinstance(plant, BatchDCMotor):
        return np.array(plant.outputs(x, ua))
    return x.copy()  # altitude, cart-pole, pendulum: the state itself


class BatchSimulator:
    """N episodes of one plant with batched PID loops, each equal to its scalar run.

    Parameters
    ----------
    plant : BatchAltitude, BatchDCMotor, BatchCartPole or BatchPendulum
        The plants, one column per episode.
    controllers : sequence of BatchPIDLoop or BatchCascadeLoop
        The loops, each with one row per episode, each at a rate dividing ``physics_hz``.
    physics_hz : float
        The physics (RK4) rate [Hz].
    actuators : mapping of str to sequence of Actuator, or None
        Per plant input, one actuator per episode (their settings are read).
    sensors : mapping of str to sequence of Sensor, or None
        Per plant output, one sensor per episode (no ``rate_hz`` of their own).
    seeds : sequence of int
        Each episode's seed, an integer >= 0.
    record_hz : float or None
        Recording rate [Hz]; ``None``: the fastest controller's.
    name : str
        The plant's name (for the results and messages).

    Notes
    -----
    Disturbances are not part of the batched simulator yet (the default loops of the altitude
    axis and the DC motor have none). The state is checked at every controller tick and recorded
    row as in the scalar simulator; a diverged episode goes on (in NaN) without touching the
    others and :meth:`BatchResult.episode` cuts it where the scalar run would stop. The scalar
    simulator also stops when a plant's step raises (``math.sin(inf)``); numpy does not raise,
    so such an episode is found at the next check instead.
    """

    def __init__(
        self,
        plant: BatchPlant,
        controllers: Sequence[BatchPIDLoop | BatchCascadeLoop],
        *,
        physics_hz: float = 1000.0,
        actuators: Mapping[str, Sequence[Actuator]] | None = None,
        sensors: Mapping[str, Sequence[Sensor]] | None = None,
        seeds: Sequence[int],
        record_hz: float | None = None,
        name: str = "plant",
    ) -> None:
        if not isinstance(plant, (BatchAltitude, BatchCartPole, BatchDCMotor, BatchPendulum)):
            raise TypeError(f"plant must be a batched plant, got {plant!r}")
        self.plant = plant
        self.n = plant.n
        self.name = _validate.name("name", name)
        self.physics_hz = _validate.positive("physics_hz", physics_hz)
        self.controllers = list(controllers)
        for i, c in enumerate(self.controllers):
            if not isinstance(c, (BatchPIDLoop, BatchCascadeLoop)):
                raise TypeError(f"controllers[{i}] must be a batched loop, got {c!r}")
            if c.n != self.n:
                raise ValueError(f"controllers[{i}] has {c.n} rows for {self.n} episodes")
            c.bind(plant.output_names, plant.input_names)
        self.seeds = tuple(_validate.integer("seed", s, minimum=0) for s in seeds)
        if len(self.seeds) != self.n:
            raise ValueError(f"one seed per episode: {self.n} episodes, {len(self.seeds)} seeds")
        self.actuators = self._columns("actuators", actuators, plant.input_names, Actuator)
        self.sensors = self._columns("sensors", sensors, plant.output_names, Sensor)
        self._every = [
            _divisor(self.physics_hz, c.rate_hz, f"{c.name} rate_hz") for c in self.controllers
        ]
        fastest = max((c.rate_hz for c in self.controllers), default=self.physics_hz)
        given = _validate.optional_positive("record_hz", record_hz)
        self.record_hz = fastest if given is None else given
        self._record_every = _divisor(self.physics_hz, self.record_hz, "record_hz")

    def _columns(
        self, what: str, parts: Mapping[str, Sequence[Any]] | None, names: Sequence[str], kind: type
    ) -> dict[str, list[Any]]:
        out: dict[str, list[Any]] = {}
        for key, column in (parts or {}).items():
            _index(what[:-1], key, names)
            column = list(column)
            if len(column) != self.n or not all(isinstance(p, kind) for p in column):
                raise TypeError(
                    f"{what}[{key!r}] must be {self.n} {kind.__name__}s, one per episode"
                )
            out[key] = column
        return out

    def run(self, seconds: float, x0: Sequence[float] | np.ndarray | None = None) -> BatchResult:
        """Simulate ``seconds`` [s] of every episode from ``x0``.

        Parameters
        ----------
        seconds : float
            Simulated time [s], rounded to whole physics steps.
        x0 : array_like or None
            The initial state: ``(n_states,)`` for all episodes or ``(n_states, N)``; ``None``
            for zero. The commands and actuators start at zero.

        Returns
        -------
        BatchResult
            One row per record tick, one column per episode.
        """
        plant, n = self.plant, self.n
        seconds = _validate.nonnegative("seconds", seconds)
        h = 1.0 / self.physics_hz
        n_steps = round(seconds * self.physics_hz)
        ns, n_in, n_out = len(plant.state_names), len(plant.input_names), len(plant.output_names)
        x = np.zeros((ns, n))
        if x0 is not None:
            given = np.asarray(x0, dtype=float)
            if given.shape not in ((ns,), (ns, n)):
                raise ValueError(f"x0 must be ({ns},) or ({ns}, {n}), got shape {given.shape}")
            if not np.isfinite(given).all():
                raise ValueError("x0 must be finite")
            x[:] = given if given.ndim == 2 else given[:, None]
        u = np.zeros((n_in, n))
        acts: list[tuple[int, BatchActuator]] = []
        for i, name in enumerate(plant.input_names):
            if name in self.actuators:
                a = BatchActuator(self.actuators[name], h)
                a.reset(0.0)
                acts.append((i, a))
        passive = [i for i, name in enumerate(plant.input_names) if name not in self.actuators]
        fastest_every = min(self._every, default=1)
        n_reads = n_steps // fastest_every + 2
        # the noise, drawn per episode in the scalar simulator's order (sensors in output order)
        rngs = [np.random.default_rng(s) for s in self.seeds]
        noisy = [
            name
            for name in plant.output_names
            if any(s.noise_std for s in self.sensors.get(name, ()))
        ]
        sens: list[tuple[int, BatchSensor]] = []
        for i, name in enumerate(plant.output_names):
            column = self.sensors.get(name)
            if column is None:
                continue
            noise: np.ndarray | NoiseBlocks | None = None
            if name in noisy:
                stds = [s.noise_std for s in column]
                if len(noisy) == 1:
                    noise = NoiseBlocks(rngs, stds, n_reads)  # memory: a block, not the run
                else:
                    noise = np.zeros((n_reads, n))
                    for j, (rng, s) in enumerate(zip(rngs, column, strict=True)):
                        drawn = draw_noise(rng, s, n_reads)
                        if drawn is not None:
                            noise[:, j] = drawn
            sens.append((i, BatchSensor(column, noise)))
        for c in self.controllers:
            c.reset()
        ua = np.zeros((n_in, n))
        for i, a in acts:
            ua[i] = a.value
        w = np.zeros((len(plant.disturbance_names), n))
        y = _outputs(plant, x, ua)
        record_every = self._record_every
        n_rec = n_steps // record_every + 1
        rec_x, rec_y = np.empty((n_rec, ns, n)), np.empty((n_rec, n_out, n))
        rec_u, rec_ua = np.empty((n_rec, n_in, n)), np.empty((n_rec, n_in, n))
        rec_sig = [np.empty((n_rec, len(c.record_names), n)) for c in self.controllers]
        ticks = list(zip(self.controllers, self._every, strict=True))
        last_tick = [-math.inf] * len(ticks)
        check_every = math.gcd(record_every, *self._every)
        alive = np.ones(n, dtype=bool)
        diverged_at: list[float | None] = [None] * n
        divergence: list[str | None] = [None] * n
        last_row_t = np.full(n, np.nan)  # per episode, the time of its last finite row
        row = 0
        wall0 = time.perf_counter()
        with np.errstate(all="ignore"):
            for k in range(n_steps + 1):
                t = k * h
                if k % check_every == 0:
                    bad = alive & ~np.isfinite(x).all(axis=0)
                    if bad.any():
                        for j in np.flatnonzero(bad).tolist():
                            diverged_at[j] = t
                            divergence[j] = self._message(
                                t, x[:, j], ua[:, j], float(last_row_t[j])
                            )
                        alive &= ~bad
                ticked = False
                for j, (ctrl, every) in enumerate(ticks):
                    if k % every == 0:
                        if not ticked:
                            y = _outputs(plant, x, ua)
                            for i, s in sens:
                                y[i] = s.read(y[i])
                            ticked = True
                        lt = last_tick[j]
                        dt = t - lt if lt > -math.inf else every * h
                        last_tick[j] = t
                        ctrl.step(t, dt, y, u)
                if k % record_every == 0:
                    rec_x[row] = x
                    rec_y[row] = y
                    rec_u[row] = u
                    rec_ua[row] = ua
                    for ctrl, block in zip(self.controllers, rec_sig, strict=True):
                        ctrl.record(block[row])
                    last_row_t[alive] = t
                    row += 1
                if k == n_steps:
                    break
                for i, a in acts:
                    ua[i] = a.apply(u[i])
                for i in passive:
                    ua[i] = u[i]
                self._step(x, ua, w, h)
        wall = time.perf_counter() - wall0
        signals: dict[str, np.ndarray] = {}
        for ctrl, block in zip(self.controllers, rec_sig, strict=True):
            for col, sig in enumerate(ctrl.record_names):
                signals[f"{ctrl.name}.{sig}"] = block[:, col, :]
        return BatchResult(
            plant=self.name,
            state_names=tuple(plant.state_names),
            output_names=tuple(plant.output_names),
            input_names=tuple(plant.input_names),
            t=np.arange(0, n_steps + 1, record_every) * h,
            x=rec_x,
            y=rec_y,
            u=rec_u,
            u_applied=rec_ua,
            signals=signals,
            seeds=self.seeds,
            physics_hz=self.physics_hz,
            wall_s=wall,
            diverged_at=diverged_at,
            divergence=divergence,
            scorers=tuple(c.scorer() for c in self.controllers),
        )

    def _step(self, x: np.ndarray, ua: np.ndarray, w: np.ndarray, h: float) -> None:
        plant = self.plant
        if isinstance(plant, BatchPendulum):
            plant.step(x, ua[0], w[0], h)
        else:
            plant.step(x, ua, w, h)

    def _message(self, t: float, x: np.ndarray, ua: np.ndarray, last: float) -> str:
        # the scalar simulator's message for a state found non-finite
        plant = self.plant
        values = ", ".join(
            f"{name}={float(v)!r}"
            for name, v in zip(plant.state_names, x.tolist(), strict=True)
            if not math.isfinite(v)
        )
        when = f"{last:g} s" if last == last else "the start"
        commands = ", ".join(
            f"{name}={float(v)!r}" for name, v in zip(plant.input_names, ua.tolist(), strict=True)
        )
        return (
            f"the simulation diverged at t = {t:g} s: {self.name} state {values} is not finite "
            f"(finite at {when}; inputs applied {commands or 'none'})"
        )


# ---------------------------------------------------------------------- the rigs' default loops


@dataclass(frozen=True)
class _Setup:
    # a rig's default closed loop (robustpid.sim.setups), written once for both simulators:
    # its levels (one for a single PID) as (name, PID keywords, rate [Hz], reverse), from
    # the nominal rig
    levels: Callable[[Any], list[tuple[str, dict[str, Any], float, bool]]]
    measurements: tuple[str, ...]
    rates: tuple[str | None, ...]
    command: str
    name: str
    setpoint: Callable[[], Callable[[float], float]]
    plant: Callable[[Sequence[Any]], BatchPlant]  # the batched plant of the varied rigs
    outputs: tuple[str, ...] | None  # the outputs read through the rig's sensors (None: all)
    cascade: bool = False


def _altitude_levels(rig: _rigs.AltitudeRig) -> list[tuple[str, dict[str, Any], float, bool]]:
    p = rig.params
    kp, ki, kd = rig.setup_gains()
    kw = {
        "kp": kp,
        "ki": ki,
        "kd": kd,
        "output_limits": (0.0, p.thrust_max),
        "feedforward": p.hover_thrust,
        "output_rate_limit": 5.0,
    }
    return [("height", kw, rig.control_hz, False)]


def _dc_motor_levels(rig: _rigs.DCMotorRig) -> list[tuple[str, dict[str, Any], float, bool]]:
    kp, ki, kd = rig.position_gains()
    v = rig.voltage_limit
    kw = {
        "kp": kp,
        "ki": ki,
        "kd": kd,
        "output_limits": (-v, v),
        "output_rate_limit": 2000.0,
        "derivative_cutoff_hz": rig.position_cutoff_hz,
    }
    return [("position", kw, rig.control_hz, False)]


def _cartpole_levels(rig: _rigs.CartPoleRig) -> list[tuple[str, dict[str, Any], float, bool]]:
    # robustpid.controllers.cartpole_cascade's levels: their gains and limits
    # (tests/test_batch_rigs.py pins the default run to robustpid.sim's)
    out = []
    for lv in cartpole_cascade(force_limit=rig.force_limit).levels:
        pid = lv.pid
        kw = {"kp": pid.kp, "ki": pid.ki, "kd": pid.kd, "output_limits": pid.output_limits}
        out.append((lv.name, kw, lv.rate_hz, lv.reverse))
    return out


_ALT, _DCM = _rigs.ALTITUDE.loop("height"), _rigs.DC_MOTOR.loop("position")
_SETUPS: dict[str, _Setup] = {
    "altitude": _Setup(
        _altitude_levels,
        (_ALT.measurement,),
        (_ALT.rate_output,),
        _ALT.command,
        _ALT.name,
        lambda: steps((0, 1.0), (5, 1.5)),
        lambda rigs: BatchAltitude([r.params for r in rigs]),
        _ALT.outputs,
    ),
    "dc_motor": _Setup(
        _dc_motor_levels,
        (_DCM.measurement,),
        (_DCM.rate_output,),
        _DCM.command,
        _DCM.name,
        lambda: steps((0, 0.0), (0.1, 1.0), (0.6, -1.0)),
        lambda rigs: BatchDCMotor([r.params for r in rigs]),
        _DCM.outputs,
    ),
    "cartpole": _Setup(
        _cartpole_levels,
        ("x", "theta"),
        ("x_dot", "theta_dot"),
        "force",
        "cart",
        lambda: steps((0, 0.0), (1, 1.0)),
        lambda rigs: BatchCartPole([r.params for r in rigs]),
        None,
        cascade=True,
    ),
}

#: The rigs :func:`simulate_batch` runs: their default loops (:mod:`robustpid.sim.setups`)
#: are a single PID (altitude, DC motor) or a cascade (cart-pole).
BATCH_RIGS: tuple[str, ...] = tuple(_SETUPS)


def _setup(rig: str) -> tuple[_Setup, Any]:
    if not isinstance(rig, str) or rig not in _SETUPS:
        raise ValueError(f"unknown batched rig {rig!r}; choose from {BATCH_RIGS}")
    return _SETUPS[rig], _rigs.RIGS[rig]


def vary_rig(rig: Any, params: Mapping[str, Any] | None) -> Any:
    """``rig`` with some of its numbers changed: its own fields or its plant's parameters.

    Parameters
    ----------
    rig : SimulatedRig
        A frozen rig record (:mod:`robustpid.sim.rigs`).
    params : mapping of str to value, or None
        Field names of the rig (``range_noise``, ``voltage_limit``) or of its plant's
        parameters (``mass``, ``drag``, ``motor_tau``, ``resistance``) and their values;
        ``None`` or empty: ``rig`` itself.

    Returns
    -------
    SimulatedRig
        The changed record (``dataclasses.replace``).
    """
    if not params:
        return rig
    own = {f.name for f in dataclasses.fields(rig)}
    plant_params = getattr(rig, "params", None)
    inner = (
        {f.name for f in dataclasses.fields(plant_params)}
        if dataclasses.is_dataclass(plant_params)
        else set()
    )
    outer: dict[str, Any] = {}
    nested: dict[str, Any] = {}
    for key, value in params.items():
        if key in own and key != "params":
            outer[key] = value
        elif key in inner:
            nested[key] = value
        else:
            raise ValueError(
                f"{rig.name} has no parameter {key!r}; "
                f"choose from {sorted((own - {'params'}) | inner)}"
            )
    if nested:
        outer["params"] = dataclasses.replace(cast(Any, plant_params), **nested)
    return dataclasses.replace(rig, **outer)


def _episodes(name: str, values: Sequence[Any] | None, n: int) -> list[Any]:
    if values is None:
        return [None] * n
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Sequence):
        raise TypeError(f"{name} must be a sequence of {n} mappings (or None), got {values!r}")
    if len(values) != n:
        raise ValueError(f"{name}: one entry per episode: {n} seeds, {len(values)} entries")
    return list(values)


def _levels(
    nominal: Any, setup: _Setup, gains: Mapping[str, Any] | None
) -> list[tuple[str, dict[str, Any], float, bool]]:
    # the levels with an episode's PID keywords in place (a cascade's as "<level>.<keyword>")
    levels = setup.levels(nominal)
    for key, value in (gains or {}).items():
        if setup.cascade:
            level, _, keyword = str(key).partition(".")
            names = [name for name, _, _, _ in levels]
            if level not in names or not keyword:
                raise ValueError(
                    f"gains of a cascade are '<level>.<keyword>' with a level of {names}, "
                    f"got {key!r}"
                )
            levels[names.index(level)][1][keyword] = value
        else:
            levels[0][1][key] = value
    return levels


def reference_simulator(
    rig: str,
    seed: int = 0,
    params: Mapping[str, Any] | None = None,
    gains: Mapping[str, Any] | None = None,
    setpoint: float | Callable[[float], float] | None = None,
    record_hz: float | None = None,
) -> tuple[Simulator, list[float]]:
    """The scalar run of one episode of :func:`simulate_batch`: simulator and initial state.

    With no ``params`` and ``gains`` it is :func:`robustpid.sim.default_simulator` of the rig.

    Parameters
    ----------
    rig : str
        One of :data:`BATCH_RIGS`.
    seed : int
        The episode's seed.
    params : mapping or None
        The episode's rig numbers (:func:`vary_rig`): the plant, actuators and sensors.
    gains : mapping or None
        The episode's PID keywords replacing the default loop's (``kp``, ``output_limits``...;
        for the cart-pole's cascade ``"<level>.<keyword>"``: ``"pole.kd"``).
    setpoint : float, callable or None
        The setpoint; ``None``: the setup's schedule.
    record_hz : float or None
        Recording rate [Hz]; ``None``: the control rate.
    """
    setup, nominal = _setup(rig)
    varied = vary_rig(nominal, params)
    levels = _levels(nominal, setup, gains)
    sp = setup.setpoint() if setpoint is None else setpoint
    ctrl: Any
    if setup.cascade:
        cascade = Cascade(
            [Level(name, PID(**kw), rate, reverse=rev) for name, kw, rate, rev in levels]
        )
        ctrl = CascadeLoop(
            cascade, setup.measurements, setup.command, sp, rates=setup.rates, name=setup.name
        )
    else:
        ((_, kw, rate, _),) = levels
        ctrl = PIDLoop(
            PID(**kw),
            setup.measurements[0],
            setup.command,
            sp,
            rate_hz=rate,
            rate_output=setup.rates[0],
            name=setup.name,
        )
    sim = varied.simulator([ctrl], outputs=setup.outputs, seed=seed, record_hz=record_hz)
    return sim, [0.0] * len(sim.plant.state_names)


def _stack(values: list[Any]) -> Any:
    # one keyword over the episodes: the value itself when all agree, else an array (a pair:
    # a pair of arrays)
    first = values[0]
    if all(v == first for v in values[1:]):
        return first
    if isinstance(first, tuple):
        return tuple(_stack([v[i] for v in values]) for i in range(len(first)))
    if any(v is None for v in values):
        raise ValueError("a PID setting must be None for every episode or for none")
    if callable(first) or isinstance(first, str):
        raise ValueError(f"{first!r}: a setting that is not a number must be the same for all")
    return np.array(values, dtype=float)


def simulate_batch(
    rig: str,
    seeds: Sequence[int],
    params: Sequence[Mapping[str, Any] | None] | None = None,
    *,
    gains: Sequence[Mapping[str, Any] | None] | None = None,
    seconds: float = 10.0,
    setpoint: float | np.ndarray | Callable[[float], Any] | None = None,
    record_hz: float | None = None,
) -> BatchResult:
    """Run the default closed loop of ``rig`` over N episodes at once.

    Episode ``j`` equals the scalar run ``reference_simulator(rig, seeds[j], params[j],
    gains[j], setpoint, record_hz)``, bit for bit (the same operations in the same order:
    ``tests/test_batch_rigs.py``); with no ``params`` or ``gains`` that is
    :func:`robustpid.sim.simulate` of the rig with that seed. The controller is the default
    loop's, designed on the nominal rig; ``params`` change the plant, actuators and sensors it
    meets (a larger ``mass`` keeps the gains and the hover feed-forward of the nominal mass).

    Parameters
    ----------
    rig : str
        One of :data:`BATCH_RIGS` (``"altitude"``, ``"dc_motor"``, ``"cartpole"``).
    seeds : sequence of int
        One seed per episode (N = its length).
    params : sequence of mapping or None
        Per episode, rig numbers to change (:func:`vary_rig`: ``{"mass": 0.03}``,
        ``{"range_noise": 0.01}``), or ``None`` for the nominal rig. The rates stay the rig's.
    gains : sequence of mapping or None
        Per episode, PID keywords replacing the default loop's (``{"kp": 0.5}``; the
        cart-pole's cascade: ``{"pole.kd": 12.0}``); a setting must be a number for all
        episodes or ``None`` for all.
    seconds : float
        Simulated time [s].
    setpoint : float, numpy.ndarray, callable or None
        The (outermost) setpoint: a number, one per episode, or a function of time; ``None``:
        the setup's schedule.
    record_hz : float or None
        Recording rate [Hz]; ``None``: the control rate (the fastest level's).

    Returns
    -------
    BatchResult
        The signals; :meth:`BatchResult.metrics` gives each episode's
        :func:`robustpid.sim.result_metrics`, :meth:`BatchResult.episode` its
        :class:`~robustpid.sim.SimResult`.

    Examples
    --------
    >>> res = simulate_batch("altitude", [0, 1, 2], [None, {"mass": 0.03}, None], seconds=2)
    >>> res.signals["height.measurement"].shape
    (201, 3)
    """
    setup, nominal = _setup(rig)
    seeds = list(seeds) if isinstance(seeds, Sequence) else [seeds]
    n = len(seeds)
    if n == 0:
        raise ValueError("seeds: at least one episode")
    rigs = [vary_rig(nominal, p) for p in _episodes("params", params, n)]
    for r in rigs:
        for fixed in ("physics_hz", "control_hz"):
            if getattr(r, fixed, None) != getattr(nominal, fixed, None):
                raise ValueError(f"{fixed} cannot vary between episodes")
    per_episode = [_levels(nominal, setup, g) for g in _episodes("gains", gains, n)]
    batch_levels = []
    for i, (name, kw, rate, rev) in enumerate(per_episode[0]):
        kws = [levels[i][1] for levels in per_episode]
        if any(set(k) != set(kw) for k in kws):
            raise ValueError("gains: every episode must set the same PID keywords")
        pid = BatchPID(n=n, **{key: _stack([k[key] for k in kws]) for key in kw})
        batch_levels.append(BatchLevel(name, pid, rate, rev))
    sp: Any = setup.setpoint() if setpoint is None else setpoint
    ctrl: BatchPIDLoop | BatchCascadeLoop
    if setup.cascade:
        ctrl = BatchCascadeLoop(
            batch_levels, setup.measurements, setup.command, sp, setup.rates, name=setup.name
        )
    else:
        (lv,) = batch_levels
        ctrl = BatchPIDLoop(
            lv.pid,
            setup.measurements[0],
            setup.command,
            sp,
            rate_hz=lv.rate_hz,
            rate_output=setup.rates[0],
            name=setup.name,
        )
    acts = [r.actuators() for r in rigs]
    sens = [r.sensors(setup.outputs) for r in rigs]
    sim = BatchSimulator(
        setup.plant(rigs),
        [ctrl],
        physics_hz=nominal.physics_hz,
        actuators={name: [a[name] for a in acts] for name in acts[0]},
        sensors={name: [s[name] for s in sens] for name in sens[0]},
        seeds=seeds,
        record_hz=record_hz,
        name=nominal.plant().name,
    )
    return sim.run(seconds)
