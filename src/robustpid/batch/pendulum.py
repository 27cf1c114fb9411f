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
tick), from which the episode's metrics are computed as :func:`run_episode` computes them, and a
block of the gyro's noise: the scalar simulator draws an episode's noise up front, this draws
the same numbers from the same generator block by block. The metrics with a loop over samples
in their definitions (stabilization, overshoot, oscillation incidents) are computed here by
bisection and runs of samples (the same figures, pinned against :mod:`robustpid.bench.metrics`
in the tests), and so are the integrals of :func:`robustpid.analysis.integral_errors`.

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
from robustpid.analysis.samples import HOLD_SLACK_S
from robustpid.batch.parts import BatchActuator, BatchHold, BatchKicks, BatchSensor, NoiseBlocks
from robustpid.batch.pid import BatchPID
from robustpid.batch.plants import BatchPendulum
from robustpid.bench.pendulum import (
    CONTROLLERS,
    Schedule,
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

#: The stabilization band of robustpid.bench.metrics.stabilization_times [rad].
BAND = math.radians(1.0)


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


def _segment_stop(events: list[float], k: int, end: float | None, cuts: list[float]) -> float:
    # where event k's window ends (robustpid.analysis.samples.event_windows): the next event,
    # the next cut after it or the end, whichever comes first
    e = events[k]
    stop = events[k + 1] if k + 1 < len(events) else math.inf
    if end is not None:
        stop = min(stop, end)
    later = [c for c in cuts if c > e]
    if later:
        stop = min(stop, *later)
    return stop


def _stabilization_times(
    t: np.ndarray,
    inside: np.ndarray,
    runs: tuple[np.ndarray, np.ndarray],
    events: list[float],
    end: float | None,
    cuts: list[float],
    hold: float = 0.5,
) -> list[float]:
    # robustpid.bench.metrics.stabilization_times with its band and hold, by runs of samples
    # inside the band instead of sample by sample: per event, the first run (clipped to the
    # event's window, its end sample included) whose last sample is ``hold`` (less the slack)
    # after its first; tests/test_batch_sim.py pins it against the definition
    starts, stops = runs
    need = hold - HOLD_SLACK_S
    ev = sorted(events)
    out = []
    for k, e in enumerate(ev):
        stop = _segment_stop(ev, k, end, cuts)
        lo = int(np.searchsorted(t, e, side="left"))
        hi = max(lo, int(np.searchsorted(t, stop, side="right")))
        value = math.inf
        if lo < hi:
            first = int(np.searchsorted(stops, lo, side="right"))  # runs ending after lo
            last = int(np.searchsorted(starts, hi, side="left"))  # runs starting before hi
            if first < last:
                s = np.maximum(starts[first:last], lo)
                f = np.minimum(stops[first:last], hi) - 1
                ok = np.flatnonzero(t[f] - t[s] >= need)
                if len(ok):
                    value = float(t[s[ok[0]]]) - e
        out.append(value)
    return out


def _runs(inside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # the stretches of consecutive True: (first indices, one past the last indices)
    edges = np.diff(inside.astype(np.int8), prepend=0, append=0)
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def _max_overshoot_deg(
    t: np.ndarray, e: np.ndarray, events: list[float], cuts: list[float]
) -> float:
    # robustpid.bench.metrics.max_overshoot_deg, each event's segment found by bisection
    ev = sorted(events)
    end = float(t[-1])
    worst = 0.0
    for k, start in enumerate(ev):
        stop = _segment_stop(ev, k, end, cuts)
        lo = int(np.searchsorted(t, start, side="left"))
        hi = int(np.searchsorted(t, stop, side="left"))
        seg = e[lo:hi]
        value = 0.0
        if len(seg):
            peak = int(np.argmax(np.abs(seg)))
            sign0 = np.sign(seg[peak])
            if sign0 != 0:
                crossed = np.flatnonzero(np.sign(seg[peak:]) == -sign0)
                if len(crossed):
                    value = float(np.max(-sign0 * seg[peak + crossed[0] :]))
        worst = max(worst, value)
    return math.degrees(worst)


def _oscillation_incidents(
    t: np.ndarray,
    e: np.ndarray,
    u: np.ndarray,
    limit: float,
    window: float = 1.0,
    amplitude: float = math.radians(2.0),
    crossings: int = 4,
) -> int:
    # robustpid.bench.metrics.oscillation_incidents: per window, the hysteresis crossings are
    # the sign changes between consecutive samples beyond +-amplitude
    if len(t) < 2:
        return 0
    t0 = float(t[0])
    n_windows = math.floor((float(t[-1]) - t0) / window + 1e-9)
    if n_windows <= 0:
        return 0
    # window w holds the samples with t0 + w window <= t < t0 + (w + 1) window
    edges = np.searchsorted(t, [t0 + w * window for w in range(n_windows + 1)], side="left")
    stop = int(edges[-1])
    sizes = np.diff(edges)
    full = sizes > 0
    if not full.any():
        return 0
    starts = edges[:-1][full]
    # the command at both limits within a window
    top, bottom = 0.99 * limit, -0.99 * limit
    both = (np.maximum.reduceat(u[:stop], starts) >= top) & (
        np.minimum.reduceat(u[:stop], starts) <= bottom
    )
    # the hysteresis crossings: sign changes between consecutive samples beyond +-amplitude,
    # both in the same window
    e = e[:stop]
    side = np.where(e >= amplitude, 1, np.where(e <= -amplitude, -1, 0)).astype(np.int8)
    beyond = np.flatnonzero(side)
    signs = side[beyond]
    window_of = np.repeat(np.arange(n_windows), sizes)[beyond]
    change = (signs[1:] != signs[:-1]) & (window_of[1:] == window_of[:-1])
    counts = np.bincount(window_of[1:][change], minlength=n_windows)[full]
    return int(np.count_nonzero(both | (counts >= crossings)))


def _iae(x: np.ndarray, dt: float) -> float:
    # robustpid.analysis.integral_errors(x, dt=dt).iae: the rectangle rule's sum of |x| times dt
    return float(np.sum(np.abs(x)) * dt)


def _metrics(
    controller: str,
    index: int,
    rig: Rig,
    sched: Schedule,
    t: np.ndarray,
    sp: np.ndarray,
    theta: np.ndarray,
    applied: np.ndarray,
) -> dict[str, Any]:
    # the figures of robustpid.bench.pendulum.run_episode from the recorded trace
    fallen = np.flatnonzero(np.abs(theta) > math.radians(rig.fall_deg))
    fall = float(t[fallen[0]]) if len(fallen) else None
    end = fall if fall is not None else float(t[-1])
    e, u = sp - theta, applied
    if fall is not None:
        keep = t <= end
        t, e, u = t[keep], e[keep], u[keep]
    events = [s for s, _ in sched.steps] + [s for s, _ in sched.pushes]
    cuts = [sched.hold_start]
    before = [ev for ev in events if ev < end]
    inside = np.abs(e) <= BAND
    runs = _runs(inside)
    stab = _stabilization_times(t, inside, runs, before, end, cuts)
    stab += [math.inf] * (len(events) - len(before))
    release = sched.hold_start + rig.hold_s
    recovery = (
        _stabilization_times(t, inside, runs, [release], end, [])[0] if release < end else math.inf
    )
    dt = 1.0 / rig.control_hz
    return {
        "controller": controller,
        "episode": index,
        "fell": fall is not None,
        "stabilization_time_s": float(np.median(stab)) if stab else math.nan,
        "release_recovery_s": recovery,
        "max_overshoot_deg": _max_overshoot_deg(t, e, before, cuts),
        "oscillation_incidents": _oscillation_incidents(t, e, u, rig.torque_limit),
        "iae": _iae(e, dt) if fall is None else math.inf,
        "effort": _iae(u, dt),
        "saturated_share": float(np.mean(np.abs(u) >= 0.99 * rig.torque_limit)),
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
            _metrics(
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
