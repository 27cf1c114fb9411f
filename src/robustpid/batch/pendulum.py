"""The pendulum benchmark's episodes, many at once: the batched rig and the five controllers.

:func:`run_episodes` runs N episodes of :mod:`robustpid.bench.pendulum` together: the plants
(:class:`~robustpid.batch.plants.BatchPendulum`), the motor, the encoder and the gyro
(:mod:`robustpid.batch.parts`), the pushes and the obstacle, and the controller, each as numpy
arrays of N columns, integrated with RK4 at the physics rate, the controllers ticking at the
control rate. Each episode does the operations of the scalar simulator in the same order with
the same random draws, so its result equals :func:`robustpid.bench.pendulum.run_episode` for the
same controller, index, rig and gains (``tests/test_batch_sim.py`` pins it).

Episodes run in chunks of ``chunk``: memory grows with the chunk, not with the whole call. Per
episode of a chunk the run holds the recorded angle and applied torque (two floats per control
tick), from which the episode's metrics are computed by
:func:`robustpid.bench.pendulum.episode_metrics`, as :func:`run_episode` computes them, and a
block of the gyro's noise: the scalar simulator draws an episode's noise up front, this draws
the same numbers from the same generator block by block.

The PID controllers are :class:`~robustpid.batch.BatchPID` rows, each built with its scalar
PID's settings (the cascade: one per level, the rate level's saturation reported to the angle
level as :class:`robustpid.Cascade` reports it); the LQR's law is a private vectorised copy of
:class:`robustpid.controllers.LQRController`'s few operations.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from robustpid import _validate
from robustpid.batch.parts import BatchActuator, BatchHold, BatchKicks, BatchSensor, NoiseBlocks
from robustpid.batch.pid import BatchPID
from robustpid.batch.plants import BatchPendulum
from robustpid.bench.pendulum import (
    CONTROLLERS,
    Schedule,
    episode_metrics,
    episode_schedule,
    lqr_gains,
    make_controller,
    run_episode,
)
from robustpid.pid import PID
from robustpid.sim.parts import Actuator, Hold, Kick
from robustpid.sim.rigs import Rig

__all__ = ["CHUNK", "run_episodes"]

#: Episodes integrated together by default (memory per episode: the recorded angle and torque,
#: 16 bytes per control tick, 480 kB for a 30 s episode, and 32 kB of gyro noise).
CHUNK = 512


def _bound(value: float | None, default: float) -> float:
    return default if value is None else value


class _Noise(NoiseBlocks):
    # robustpid.batch.parts.NoiseBlocks' numbers, drawn faster: each episode's block into a
    # contiguous row of a (N, block) array (the generator writes it in place, then it is
    # scaled in place: the same normals times the same std), a read being the strided column
    # (a short block keeps the column's cache lines few: 256 reads of 1000 episodes read
    # their noise in about half the time 4096 take, the draws costing about the same)

    def __init__(
        self,
        rngs: Sequence[np.random.Generator],
        stds: Sequence[float],
        n_reads: int,
        block: int = 256,
    ) -> None:
        self._rngs = list(rngs)
        self._stds = [float(s) for s in stds]
        self.n_reads = n_reads
        self.block = max(1, min(int(block), n_reads))
        self._start = -self.block
        self._cols = np.zeros((len(self._rngs), self.block))

    def row(self, i: int) -> np.ndarray:
        off = i - self._start
        if off >= self.block:
            self._start = start = i - i % self.block
            size = min(self.block, self.n_reads - start)
            cols = self._cols
            mul = np.multiply
            for col, (rng, std) in enumerate(zip(self._rngs, self._stds, strict=True)):
                if std:
                    r = cols[col, :size]
                    rng.standard_normal(out=r)
                    mul(r, std, out=r)
            off = i - start
        return self._cols[:, off]


class _Motor:
    # robustpid.batch.parts.BatchActuator for the rigs' motor (saturation and lag, no dead
    # zone, no rate limit), the same operations with fewer passes: the output is written in
    # place; it starts at 0 (within the limits, as BatchActuator.reset(0.0) puts it)

    @staticmethod
    def fits(actuators: Sequence[Actuator]) -> bool:
        return all(a.dead_zone == 0.0 and a.rate_limit is None and a.lag_s for a in actuators)

    def __init__(self, actuators: Sequence[Actuator], h: float) -> None:
        self._lo = np.array([a.lo for a in actuators])
        self._hi = np.array([a.hi for a in actuators])
        # the lag's factor as the scalar part computes it
        self._alpha = np.array([-math.expm1(-h / a.lag_s) for a in actuators])  # type: ignore[operator]
        self.value = np.minimum(np.maximum(np.zeros(len(actuators)), self._lo), self._hi)
        self._u = np.empty(len(actuators))

    def apply(self, command: np.ndarray) -> np.ndarray:
        u, y = self._u, self.value
        np.maximum(command, self._lo, out=u)
        np.minimum(u, self._hi, out=u)
        np.subtract(u, y, out=u)
        np.multiply(self._alpha, u, out=u)
        np.add(y, u, out=y)
        return y


class _Loop:
    # a batched controller: step(sp, theta, omega, dt) -> torque command
    def step(self, sp: np.ndarray, theta: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
        raise NotImplementedError


_SHARED = ("anti_windup", "derivative_on", "dt_policy", "direction", "error_map")
_PAIRS = ("output_limits", "integral_limits", "dt_limits")


def _batch_pid(pids: Sequence[PID]) -> BatchPID:
    # the scalar PIDs' settings as one BatchPID (row i: pids[i]'s settings), which runs each
    # row as its scalar PID runs
    kwargs: dict[str, Any] = {}
    for name in inspect.signature(PID).parameters:
        if name == "clock":
            continue
        values = [getattr(p, name) for p in pids]
        if name in _SHARED:
            if any(v != values[0] for v in values):
                raise ValueError(f"run_episodes: one {name} per batch")  # pragma: no cover
            kwargs[name] = values[0]
        elif all(v is None for v in values):
            kwargs[name] = None
        elif name in _PAIRS:
            kwargs[name] = (
                np.array([_bound(v[0], -math.inf) for v in values]),
                np.array([_bound(v[1], math.inf) for v in values]),
            )
        else:
            kwargs[name] = np.array(values, dtype=float)
    return BatchPID(**kwargs)


class _PIDLoop(_Loop):
    def __init__(self, loops: Sequence[Any]) -> None:
        self.pid = _batch_pid([lp.pid for lp in loops])
        if any(lp.rate_output is not None for lp in loops):
            raise ValueError("not a benchmark loop")  # pragma: no cover

    def step(self, sp: np.ndarray, theta: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
        return self.pid.update(sp, theta, dt)


class _CascadeLoop(_Loop):
    def __init__(self, loops: Sequence[Any]) -> None:
        for lp in loops:
            if len(lp.cascade.levels) != 2 or lp.rates is not None:
                raise ValueError("not the benchmark's cascade")  # pragma: no cover
            if any(lv.reverse for lv in lp.cascade.levels):
                raise ValueError("not the benchmark's cascade")  # pragma: no cover
        self.angle = _batch_pid([lp.cascade.levels[0].pid for lp in loops])
        self.rate = _batch_pid([lp.cascade.levels[1].pid for lp in loops])
        self._blocked = np.zeros(len(loops), dtype=np.int8)

    def step(self, sp: np.ndarray, theta: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
        rate_sp = self.angle.update(sp, theta, dt)
        out = self.rate.update(rate_sp, omega, dt)
        # saturation passes outwards (robustpid.Cascade): the rate level's reaches the angle
        # level's next tick; reported when it changes, as the scalar cascade does (the flag
        # stays until changed)
        sat = self.rate.saturation
        if not np.array_equal(sat, self._blocked):
            self.angle.set_saturation(sat)
            self._blocked = sat
        return out


class _LQRLoop(_Loop):
    def __init__(self, loops: Sequence[Any]) -> None:
        self.k1 = np.array([lp.k[0] for lp in loops])
        self.k2 = np.array([lp.k[1] for lp in loops])
        self.k3 = np.array([lp.k[2] for lp in loops])
        self.hi = np.array([lp.limit for lp in loops])
        self.lo = -self.hi
        self.z = np.zeros(len(loops))

    def step(self, sp: np.ndarray, theta: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
        e = theta - sp
        z = self.z + e * dt
        v = -(self.k1 * e + self.k2 * omega + self.k3 * z)
        out = np.minimum(np.maximum(v, self.lo), self.hi)
        keep = (out == v) | ((v > out) == (self.k3 * e > 0))
        self.z = np.where(keep, z, self.z)
        return out


def _batched(controller: str, loops: Sequence[Any]) -> _Loop:
    if controller == "cascaded":
        return _CascadeLoop(loops)
    if controller == "lqr":
        return _LQRLoop(loops)
    return _PIDLoop(loops)


def _constant(name: str, values: list[float]) -> float:
    if any(v != values[0] for v in values):
        raise ValueError(
            f"run_episodes: every rig of one call needs the same {name}, got {sorted(set(values))}"
        )
    return values[0]


def _setpoint_events(
    schedules: Sequence[Schedule], tick_times: np.ndarray
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    # per control tick: the columns whose setpoint changes there and their new values (the
    # piecewise-constant setpoint: the value of the last step at or before the tick's time)
    per_tick: dict[int, dict[int, float]] = {}
    for col, sched in enumerate(schedules):
        if not sched.steps:
            continue
        ticks = np.searchsorted(tick_times, [s for s, _ in sched.steps], side="left")
        for j, (_, value) in zip(ticks.tolist(), sched.steps, strict=True):
            if j < len(tick_times):
                per_tick.setdefault(j, {})[col] = value
    return {
        j: (np.array(list(d), dtype=np.intp), np.array(list(d.values())))
        for j, d in per_tick.items()
    }


def _loops(
    controller: str, rigs: Sequence[Rig], gains: Sequence[Mapping[str, float] | None]
) -> list[Any]:
    # the scalar controllers (their settings, checked as the scalar episode checks them)
    def zero(t: float) -> float:
        return 0.0

    if controller != "lqr":
        return [make_controller(controller, zero, r, g) for r, g in zip(rigs, gains, strict=True)]
    from robustpid.controllers import LQRController

    for r, g in zip(rigs, gains, strict=True):
        if g is not None and (not isinstance(g, Mapping) or g):
            make_controller("lqr", zero, r, g)  # refuses it, as the scalar episode does
    cache: dict[Rig, list[float]] = {}
    out = []
    for r in rigs:
        k = cache.get(r)
        if k is None:
            k = cache[r] = lqr_gains(r)
        out.append(LQRController(k, r.torque_limit, zero, rate_hz=r.control_hz))
    return out


def _run_chunk(
    controller: str,
    rigs: Sequence[Rig],
    indices: Sequence[int],
    gains: Sequence[Mapping[str, float] | None],
) -> list[dict[str, Any]]:
    n = len(rigs)
    rig0 = rigs[0]
    physics_hz, control_hz = rig0.physics_hz, rig0.control_hz
    h = 1.0 / physics_hz
    n_steps = round(rig0.episode_s * physics_hz)
    every = _validate.divider("control_hz", control_hz, "physics_hz", physics_hz)
    record_every = every  # the benchmark records at the control rate
    n_reads = n_steps // every + 2
    schedules = [episode_schedule(i, r) for i, r in zip(indices, rigs, strict=True)]
    ctrl = _batched(controller, _loops(controller, rigs, gains))

    # the parts, drawn per episode in the scalar simulator's order (sensors in output order:
    # the encoder draws nothing, the gyro its noise; the pushes and the obstacle draw nothing)
    sensors = [r.sensors() for r in rigs]
    encoder = BatchSensor([s["theta"] for s in sensors], None)
    for s in sensors:
        if s["theta"].noise_std:
            raise ValueError("run_episodes: a noisy encoder is not batched")  # pragma: no cover
    rngs = [np.random.default_rng(seed) for seed in indices]
    stds = [s["omega"].noise_std for s in sensors]
    noise = _Noise(rngs, stds, n_reads) if any(stds) else None
    gyro = BatchSensor([s["omega"] for s in sensors], noise)
    torques = [r.actuators()["torque"] for r in rigs]
    motor: BatchActuator | _Motor
    if _Motor.fits(torques):
        motor = _Motor(torques, h)
    else:
        motor = BatchActuator(torques, h)
        motor.reset(0.0)
    plant = BatchPendulum([r.params for r in rigs])
    kicks = BatchKicks(
        [Kick("omega", [t for t, _ in s.pushes], [d for _, d in s.pushes]) for s in schedules],
        h,
        n_steps,
    )
    holds = BatchHold(
        [
            Hold("theta", math.radians(r.hold_deg), s.hold_start, r.hold_s, "omega")
            for r, s in zip(rigs, schedules, strict=True)
        ],
        h,
        n_steps,
    )
    before, after = holds.schedule()
    hold_value = holds.value
    tick_times = np.arange(0, n_steps + 1, every) * h
    sp_events = _setpoint_events(schedules, tick_times)

    x = np.empty((2, n))
    x[0] = [s.start_angle for s in schedules]
    x[1] = 0.0
    theta, omega = x[0], x[1]
    sp = np.zeros(n)
    u = np.zeros(n)
    ua = motor.value
    n_rec = n_steps // record_every + 1
    # one row per episode (its trace contiguous for the metrics; writing a column per tick
    # costs what writing a row does, the first touch of the pages)
    rec_theta = np.empty((n, n_rec))
    rec_u = np.empty((n, n_rec))
    pinned_before: np.ndarray | None = None
    pinned_after: np.ndarray | None = None
    last_tick = -math.inf
    row = 0
    step = plant.step
    apply = motor.apply
    kick_events = kicks.events
    with np.errstate(all="ignore"):
        for k in range(n_steps + 1):
            t = k * h
            if k % every == 0:
                j = k // every
                m_theta = encoder.read(theta)
                m_omega = gyro.read(omega)
                change = sp_events.get(j)
                if change is not None:
                    sp = sp.copy()  # the controllers keep the last one
                    sp[change[0]] = change[1]
                dt = t - last_tick if last_tick > -math.inf else every * h
                last_tick = t
                u = ctrl.step(sp, m_theta, m_omega, dt)
            if k % record_every == 0:
                rec_theta[:, row] = theta
                rec_u[:, row] = ua
                row += 1
            if k == n_steps:
                break
            ua = apply(u)
            if k in kick_events:
                kicks.apply(k, omega)
            if k in before:
                pinned_before = before[k]
            if pinned_before is not None:
                theta[pinned_before] = hold_value[pinned_before]
                omega[pinned_before] = 0.0
            step(x, ua, None, h)
            if k in after:
                pinned_after = after[k]
            if pinned_after is not None:
                theta[pinned_after] = hold_value[pinned_after]
                omega[pinned_after] = 0.0
    rec_t = np.arange(0, n_steps + 1, record_every) * h
    finite = np.asarray(np.isfinite(rec_theta).all(axis=1) & np.isfinite(x).all(axis=0))
    out = []
    for col in range(n):
        rig, index = rigs[col], indices[col]
        if not finite[col]:
            # a run that diverged: the scalar episode says how (it raises)
            out.append(run_episode(controller, index, rig, gains[col]))
            continue
        out.append(
            episode_metrics(
                controller,
                index,
                rig,
                schedules[col],
                rec_t,
                _setpoint_trace(schedules[col], rec_t),
                rec_theta[col],
                rec_u[col],
            )
        )
    return out


def _setpoint_trace(sched: Schedule, t: np.ndarray) -> np.ndarray:
    # the piecewise-constant setpoint at the recorded times (robustpid.sim.setups.steps)
    sp = np.zeros(len(t))
    for start, value in sched.steps:
        sp[np.searchsorted(t, start, side="left") :] = value
    return sp


def run_episodes(
    controller: str,
    rigs: Sequence[Rig],
    indices: Sequence[int],
    gains: Sequence[Mapping[str, float] | None] | None = None,
    *,
    chunk: int = CHUNK,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run benchmark episodes together, each equal to its scalar episode.

    ``result[i]`` is ``run_episode(controller, indices[i], rigs[i], gains[i])``.

    Parameters
    ----------
    controller : str
        One of :data:`robustpid.bench.pendulum.CONTROLLERS`.
    rigs : sequence of Rig
        Per episode, its rig (plant, motor, sensors, schedule settings); all share
        ``physics_hz``, ``control_hz`` and ``episode_s``.
    indices : sequence of int
        Per episode, its index (its schedule and its noise seed), each >= 0.
    gains : sequence of mapping or None, or None
        Per episode, the settings that replace the designed ones
        (:func:`robustpid.bench.pendulum.make_controller`); ``None``: the designs.
    chunk : int
        Episodes integrated together (memory grows with it), >= 1.
    progress : callable or None
        Called with ``(done, total)`` episodes after each chunk.

    Returns
    -------
    list of dict
        Per episode, the figures of :func:`robustpid.bench.pendulum.run_episode`, equal to
        them (floats to rounding, and bit for bit where the operations are the same, which
        they are throughout).

    Raises
    ------
    TypeError, ValueError
        For an unknown controller, sequences of different lengths, rigs with different rates
        or episode lengths, a bad index or gains (as :func:`run_episode` refuses them).
    """
    controller = _validate.choice("controller", controller, CONTROLLERS)
    rigs = list(_validate.sequence("rigs", rigs))
    indices = [
        _validate.integer(f"indices[{i}]", v, minimum=0)
        for i, v in enumerate(_validate.sequence("indices", indices))
    ]
    if len(rigs) != len(indices):
        raise ValueError(f"one rig per index: {len(rigs)} rigs, {len(indices)} indices")
    for i, r in enumerate(rigs):
        if not isinstance(r, Rig):
            raise TypeError(f"rigs[{i}] must be a pendulum Rig, got {r!r}")
    if gains is None:
        per: list[Mapping[str, float] | None] = [None] * len(rigs)
    else:
        per = list(_validate.sequence("gains", gains))
        if len(per) != len(rigs):
            raise ValueError(f"one gains entry per episode: {len(rigs)} rigs, {len(per)} gains")
    chunk = _validate.integer("chunk", chunk, minimum=1)
    if not rigs:
        return []
    for name in ("physics_hz", "control_hz", "episode_s"):
        _constant(name, [getattr(r, name) for r in rigs])
    out: list[dict[str, Any]] = []
    total = len(rigs)
    for lo in range(0, total, chunk):
        hi = min(lo + chunk, total)
        out += _run_chunk(controller, rigs[lo:hi], indices[lo:hi], per[lo:hi])
        if progress is not None:
            progress(hi, total)
    return out
