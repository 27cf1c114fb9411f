"""Batched actuators, sensors and disturbances: N of each, one per episode, run at once.

Each is built from the scalar parts of :mod:`robustpid.sim.parts` (one per episode, with that
episode's settings) and does per column the operations of the scalar part in the same order,
so each column equals the scalar part run alone (``tests/test_batch_sim.py``). The random draws
are the scalar simulator's: each episode's generator (``numpy.random.default_rng(seed)``) is
drawn in the order the scalar simulator draws it (the sensors in output order, then the
disturbances), and, as there, a sensor's noise for the whole run is drawn up front
(``(n_reads, N)`` floats per noisy sensor).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from robustpid.sim.parts import Actuator, Hold, Kick, Sensor

__all__ = ["BatchActuator", "BatchHold", "BatchKicks", "BatchSensor", "NoiseBlocks", "draw_noise"]


def _parts(name: str, parts: Sequence[object], kind: type) -> list[object]:
    if isinstance(parts, (str, bytes)) or not isinstance(parts, Sequence) or not parts:
        raise TypeError(f"{name} must be a non-empty sequence of {kind.__name__}, got {parts!r}")
    for i, p in enumerate(parts):
        if not isinstance(p, kind):
            raise TypeError(f"{name}[{i}] must be a {kind.__name__}, got {p!r}")
    return list(parts)


class BatchActuator:
    """N actuator channels (:class:`robustpid.sim.Actuator`): dead zone, saturation, rate, lag.

    Parameters
    ----------
    actuators : sequence of Actuator
        One per episode (their settings are read; they are not changed).
    h : float
        The physics step [s] (the lag's factor ``1 - exp(-h / lag_s)`` is computed once).

    Attributes
    ----------
    value : numpy.ndarray
        The outputs, ``(N,)``.
    """

    def __init__(self, actuators: Sequence[Actuator], h: float) -> None:
        acts: list[Actuator] = _parts("actuators", actuators, Actuator)  # type: ignore[assignment]
        self.n = len(acts)
        self.h = h
        self._lo = np.array([a.lo for a in acts])
        self._hi = np.array([a.hi for a in acts])
        self._dz = np.array([a.dead_zone for a in acts])
        self._has_dz = self._dz != 0.0
        self._any_dz = bool(self._has_dz.any())
        rate = [a.rate_limit for a in acts]
        self._has_rate = np.array([r is not None for r in rate])
        self._any_rate = bool(self._has_rate.any())
        # the step of the rate limit, rate_limit * h, as the scalar part computes it
        self._rate_step = np.array([0.0 if r is None else r * h for r in rate])
        lags = [a.lag_s for a in acts]
        self._has_lag = np.array([lag is not None for lag in lags])
        self._all_lag = bool(self._has_lag.all())
        self._any_lag = bool(self._has_lag.any())
        self._alpha = np.array([1.0 if lag is None else -math.expm1(-h / lag) for lag in lags])
        self.value = np.zeros(self.n)
        self._u = np.empty(self.n)
        self._t = np.empty(self.n)

    def reset(self, value: np.ndarray | float = 0.0) -> None:
        """Set the outputs to ``value`` (within the limits).

        Parameters
        ----------
        value : numpy.ndarray or float
            The outputs to start from [input units].
        """
        self.value = np.minimum(np.maximum(np.broadcast_to(value, (self.n,)), self._lo), self._hi)

    def apply(self, command: np.ndarray) -> np.ndarray:
        """The outputs over the next physics step for ``command`` (``(N,)``).

        Parameters
        ----------
        command : numpy.ndarray
            The commands [input units], ``(N,)``.
        """
        u = self._u
        if self._any_dz:
            dz = self._dz
            c = command
            moved = np.where(c > 0, c - dz, c + dz)
            dead = (-dz <= c) & (c <= dz)
            u[:] = np.where(self._has_dz, np.where(dead, 0.0, moved), c)
            np.maximum(u, self._lo, out=u)
        else:
            np.maximum(command, self._lo, out=u)
        np.minimum(u, self._hi, out=u)
        y = self.value
        if self._any_rate:
            step = self._rate_step
            up, down = y + step, y - step
            limited = np.where(u > up, up, np.where(u < down, down, u))
            u[:] = np.where(self._has_rate, limited, u)
        if self._any_lag:
            t = self._t
            np.subtract(u, y, out=t)
            np.multiply(self._alpha, t, out=t)
            np.add(y, t, out=t)
            if self._all_lag:
                y[:] = t
            else:
                y[:] = np.where(self._has_lag, t, u)
        else:
            y[:] = u
        return y


def draw_noise(rng: np.random.Generator, sensor: Sensor, n_reads: int) -> np.ndarray | None:
    """A sensor's noise for a run, drawn from ``rng`` as :meth:`Sensor.reset` draws it.

    ``None`` for a sensor without noise (which draws nothing).

    Parameters
    ----------
    rng : numpy.random.Generator
        The episode's generator.
    sensor : Sensor
        The scalar sensor.
    n_reads : int
        Most readings of the run.
    """
    if not sensor.noise_std:
        return None
    return rng.standard_normal(n_reads) * sensor.noise_std


class NoiseBlocks:
    """The noise of N sensors for a run, drawn block by block from each episode's generator.

    Episode ``j``'s column is ``rngs[j].standard_normal(n_reads) * stds[j]`` (as
    :meth:`robustpid.sim.Sensor.reset` draws it: a generator's normals drawn in blocks are the
    same numbers as drawn in one go), zero for an episode whose sensor has no noise (which
    draws nothing), but only ``block`` reads are held at a time: memory ``block x N``.

    Parameters
    ----------
    rngs : sequence of numpy.random.Generator
        Per episode, its generator, positioned where the scalar simulator draws this sensor.
    stds : sequence of float
        Per episode, the sensor's noise standard deviation (0: no noise, no draw).
    n_reads : int
        Most readings of the run (the draw of each generator).
    block : int
        Reads per block, >= 1.
    """

    def __init__(
        self,
        rngs: Sequence[np.random.Generator],
        stds: Sequence[float],
        n_reads: int,
        block: int = 4096,
    ) -> None:
        if len(rngs) != len(stds):
            raise ValueError("NoiseBlocks: one generator per standard deviation")
        self._rngs = list(rngs)
        self._stds = [float(s) for s in stds]
        self.n_reads = n_reads
        self.block = max(1, int(block))
        self._start = -self.block
        self._rows = np.zeros((self.block, len(self._rngs)))

    def row(self, i: int) -> np.ndarray:
        """The noise of read ``i`` of every episode, ``(N,)``.

        Parameters
        ----------
        i : int
            The read, counted from 0; reads come in increasing order.
        """
        off = i - self._start
        if off >= self.block:
            self._start = start = i - i % self.block
            size = min(self.block, self.n_reads - start)
            rows = self._rows
            for col, (rng, std) in enumerate(zip(self._rngs, self._stds, strict=True)):
                if std:
                    rows[:size, col] = rng.standard_normal(size) * std
            off = i - start
        return self._rows[off]


class BatchSensor:
    """N sensor channels (:class:`robustpid.sim.Sensor`): bias, noise, quantisation, latency.

    Parameters
    ----------
    sensors : sequence of Sensor
        One per episode (their settings are read).
    noise : numpy.ndarray, NoiseBlocks or None
        The noise of each read: ``(n_reads, N)`` (:func:`draw_noise` per episode, zero for
        those without) or drawn block by block (:class:`NoiseBlocks`); ``None`` when no
        episode's sensor is noisy.

    The reading of :meth:`read` is written into one of two buffers in turn, so the reading
    before it stays valid (a controller may keep it as its previous measurement).

    Sensors sampling at their own rate (``rate_hz``) are not supported here (``ValueError``):
    every read is a sample, as for the rigs' sensors.
    """

    def __init__(self, sensors: Sequence[Sensor], noise: np.ndarray | NoiseBlocks | None) -> None:
        sens: list[Sensor] = _parts("sensors", sensors, Sensor)  # type: ignore[assignment]
        if any(s.rate_hz is not None for s in sens):
            raise ValueError("BatchSensor: sensors with their own rate_hz are not batched")
        self.n = len(sens)
        self._bias = np.array([s.bias for s in sens])
        res = [s.resolution for s in sens]
        self._has_res = np.array([r is not None for r in res])
        self._any_res = bool(self._has_res.any())
        self._all_res = bool(self._has_res.all())
        self._res = np.array([1.0 if r is None else r for r in res])
        self._delay = np.array([s.delay_samples for s in sens], dtype=np.intp)
        self._max_delay = int(self._delay.max())
        self._noise = noise
        self._i = 0
        self._line: np.ndarray | None = None
        self._bufs = (np.empty(self.n), np.empty(self.n))
        self._q = np.empty(self.n)
        self._cols = np.arange(self.n)

    def read(self, true_value: np.ndarray) -> np.ndarray:
        """The readings of the signals whose true values are ``true_value`` (``(N,)``).

        Returns an array that the read after next overwrites.

        Parameters
        ----------
        true_value : numpy.ndarray
            The true values [signal units], ``(N,)``.
        """
        i = self._i
        v = self._bufs[i % 2]
        np.add(true_value, self._bias, out=v)
        noise = self._noise
        if noise is not None:
            np.add(v, noise.row(i) if isinstance(noise, NoiseBlocks) else noise[i], out=v)
        # (without noise the scalar sensor adds 0.0, which changes only the sign of a zero)
        self._i = i + 1
        if self._any_res:
            q = self._q
            np.divide(v, self._res, out=q)
            # a non-finite q is left as it was by the scalar sensor; rounding and scaling it
            # gives it back unchanged (NaN stays NaN, inf stays inf)
            if self._all_res:
                np.multiply(np.round(q, out=q), self._res, out=v)
            else:
                v[:] = np.where(self._has_res, np.round(q) * self._res, v)
        if self._max_delay:
            # the reading of delay samples ago (the first one until there is such)
            if self._line is None:
                self._line = np.empty((self._max_delay + 1, self.n))
            line = self._line
            line[i % len(line)] = v
            back = np.maximum(i - self._delay, 0) % len(line)
            v[:] = line[back, self._cols]
        return v


class BatchKicks:
    """The kicks of N episodes (:class:`robustpid.sim.Kick`, one per episode), per physics step.

    A kick at time ``t_j`` is applied at the first step ``k`` with ``t_j <= k h + 1e-12``, as the
    scalar part applies it; kicks of one episode due at the same step are added in time order.

    Parameters
    ----------
    kicks : sequence of Kick
        One per episode, on the same state, already :meth:`~robustpid.sim.Kick.reset` for the
        run (a :class:`~robustpid.sim.RandomKicks` has drawn its schedule).
    h : float
        The physics step [s].
    n_steps : int
        Physics steps in the run.
    """

    def __init__(self, kicks: Sequence[Kick], h: float, n_steps: int) -> None:
        ks: list[Kick] = _parts("kicks", kicks, Kick)  # type: ignore[assignment]
        states = {k.state for k in ks}
        if len(states) != 1:
            raise ValueError(f"BatchKicks: every episode's kick must be on one state, got {states}")
        self.state = states.pop()
        grid = np.arange(n_steps) * h + 1e-12
        events: dict[int, list[tuple[int, float]]] = {}
        for col, kick in enumerate(ks):
            if not kick.times:
                continue
            steps = np.searchsorted(grid, np.array(kick.times), side="left")
            for k, d in zip(steps.tolist(), kick.deltas, strict=True):
                if k < n_steps:
                    events.setdefault(k, []).append((col, d))
        # per step: rounds of (columns, deltas), no column twice in a round
        self.events: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        for k, items in events.items():
            rounds: list[list[tuple[int, float]]] = []
            for col, d in items:
                for r in rounds:
                    if all(c != col for c, _ in r):
                        r.append((col, d))
                        break
                else:
                    rounds.append([(col, d)])
            self.events[k] = [
                (np.array([c for c, _ in r], dtype=np.intp), np.array([d for _, d in r]))
                for r in rounds
            ]

    def apply(self, k: int, x: np.ndarray) -> None:
        """Apply the kicks due at step ``k`` to the state row ``x`` (``(N,)``), in place.

        Parameters
        ----------
        k : int
            The physics step.
        x : numpy.ndarray
            The kicked state's row.
        """
        for cols, deltas in self.events.get(k, ()):
            x[cols] += deltas


class BatchHold:
    """The obstacles of N episodes (:class:`robustpid.sim.Hold`, one per episode).

    Per physics step, the columns pinned before the step (``start <= k h - 1e-12 < end``) and
    after it (``start <= k h < end``), as the scalar part pins them.

    Parameters
    ----------
    holds : sequence of Hold
        One per episode, on the same state and rate state.
    h : float
        The physics step [s].
    n_steps : int
        Physics steps in the run.
    """

    def __init__(self, holds: Sequence[Hold], h: float, n_steps: int) -> None:
        hs: list[Hold] = _parts("holds", holds, Hold)  # type: ignore[assignment]
        names = {(x.state, x.rate_state) for x in hs}
        if len(names) != 1:
            raise ValueError(f"BatchHold: every episode's hold must be on one state, got {names}")
        self.state, self.rate_state = names.pop()
        grid = np.arange(n_steps) * h
        self.value = np.array([x.value for x in hs])
        starts = np.array([x.start for x in hs])
        ends = np.array([x.start + x.duration for x in hs])
        self._before = self._windows(grid - 1e-12, starts, ends)
        self._after = self._windows(grid, starts, ends)

    @staticmethod
    def _windows(
        grid: np.ndarray, starts: np.ndarray, ends: np.ndarray
    ) -> dict[int, np.ndarray | None]:
        # per step where the set of pinned columns changes: the columns pinned from then on
        first = np.searchsorted(grid, starts, side="left")  # first k with start <= grid[k]
        stop = np.searchsorted(grid, ends, side="left")  # first k with grid[k] >= end
        changes = sorted(set(first.tolist()) | set(stop.tolist()))
        out: dict[int, np.ndarray | None] = {}
        for k in changes:
            cols = np.flatnonzero((first <= k) & (k < stop))
            out[k] = cols if len(cols) else None
        return out

    def schedule(self) -> tuple[dict[int, np.ndarray | None], dict[int, np.ndarray | None]]:
        """The changes of the pinned columns, before and after the step, by step."""
        return self._before, self._after
