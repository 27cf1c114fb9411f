"""``loop-check``: a PID in the runner, in a naive ``time.sleep`` loop and in the floor.

:class:`NaiveLoop` is that naive loop, the baseline the runner is measured against (also by
``benchmarks/bench_loop.py``).

The step of every loop is the same work: a :class:`robustpid.PID` holding a simulated
first-order plant (``tau dy/dt = K u - y``, integrated exactly over the measured dt) at its
setpoint. The runner runs with the real-time profile; the naive loop is
``step(dt); time.sleep(period)`` with nothing applied; the floor is the runner spinning most of
each period. They take turns in blocks of about a second, each for the same total time.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from array import array
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from itertools import pairwise
from types import FrameType
from typing import Any, Protocol

from robustpid import _validate
from robustpid._files import atomic_path
from robustpid.pid import PID
from robustpid.realtime.profile import RealtimeProfile
from robustpid.realtime.runner import LoopRunner, Step, _positive, _rate, _TimedLoop
from robustpid.realtime.stats import DEFAULT_STALL_S, LoopStats, TickLog, loop_stats

__all__ = [
    "BLOCK_S",
    "FLOOR_SPIN_FRACTION",
    "GOALS",
    "MIN_BLOCK_PERIODS",
    "LoopCheckResult",
    "NaiveLoop",
    "format_loop_check",
    "loop_check",
    "pid_plant_step",
    "plot_dt_histogram",
]

#: The goals of the runner, checked in the report: dt p50 within this of the period
#: [us], lateness p90 and dev p99 excluding stalls at most these [us], served fraction at least.
GOALS = {
    "dt_p50_within_us": 1.0,
    "lateness_p90_us": 50.0,
    "dev_p99_excl_stalls_us": 250.0,
    "served_fraction": 0.85,
}

_PLANT_TAU_S = 0.05  # [s]
_PLANT_GAIN = 1.0  # [plant units per command unit]


class NaiveLoop(_TimedLoop):
    """The textbook loop, as a baseline: ``while True: step(dt); time.sleep(period)``.

    It measures dt with the same clock and passes it to the step, but sleeps a fixed period
    after the work, so every tick is late by the work, the sleep's wake-up latency and the timer
    slack, and the lateness accumulates: the loop drifts. No profile is applied.

    Parameters
    ----------
    rate_hz : float
        The rate the loop means to run at [Hz].
    step : callable
        ``step(dt)`` with the measured dt [s] (the nominal period on the first tick).
    record_ticks : int
        Ticks kept for the statistics.
    stall_s : float
        A dt longer than the period by more than this is a stall [s].
    clock, sleep, cpu_clock : callable
        As for :class:`LoopRunner`.
    """

    def __init__(
        self,
        rate_hz: float,
        step: Step,
        *,
        record_ticks: int = 100_000,
        stall_s: float = DEFAULT_STALL_S,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], object] = time.sleep,
        cpu_clock: Callable[[], float] = time.process_time,
    ) -> None:
        super().__init__(rate_hz, step, record_ticks, stall_s, clock, sleep, cpu_clock)
        self._stats: LoopStats | None = None
        self._running = False

    def stop(self) -> None:
        """End the run after the current tick (safe from a signal handler or another thread)."""
        self._running = False

    @property
    def log(self) -> TickLog:
        """The ticks of the last run (lateness is ``dt - period``)."""
        return self._log

    @property
    def stats(self) -> LoopStats | None:
        """The statistics of the last run, or ``None``."""
        return self._stats

    def run(self, seconds: float) -> LoopStats:
        """Run the loop for ``seconds`` of wall time [s] (finite and > 0); return its statistics.

        Parameters
        ----------
        seconds : float
            How long to run [s].
        """
        duration = _validate.positive("seconds [s]", seconds)
        clock, sleep, step, period = self._clock, self._sleep, self._step, self._period
        log = self._log
        log.clear()
        wake_buf, late_buf, work_buf = log._wake, log._lateness, log._work
        cap = log.capacity
        i = 0
        stall_dt = period + self._stall_s
        two_periods = 2.0 * period
        ticks = stalls = overruns = step_overruns = 0
        first = prev = 0.0
        nan = math.nan
        wall0 = clock()
        cpu0 = self._cpu_clock()
        end_time = wall0 + duration
        self._running = True
        try:
            while self._running:
                now = clock()
                if now >= end_time:
                    break
                if ticks:
                    dt = now - prev
                    late = dt - period
                    if dt >= two_periods:
                        overruns += 1
                    if dt > stall_dt:
                        stalls += 1
                else:
                    dt = period
                    late = nan
                    first = now
                prev = now
                step(dt)
                done = clock()
                ticks += 1
                work = done - now
                if work > period:
                    step_overruns += 1
                wake_buf[i] = now
                late_buf[i] = late
                work_buf[i] = work
                i += 1
                if i == cap:
                    i = 0
                sleep(period)
        finally:
            log.count = ticks
            log.next_index = i
            wall1 = clock()
            cpu1 = self._cpu_clock()
        span = prev - first
        scheduled = round(span * self._rate_hz) + 1 if ticks else 0
        self._stats = loop_stats(
            self._rate_hz,
            log.wake_s(),
            log.lateness_s(),
            log.work_s(),
            ticks=ticks,
            skipped=max(0, scheduled - ticks),
            stalls=stalls,
            overruns=overruns,
            step_overruns=step_overruns,
            duration_s=wall1 - wall0,
            cpu_s=cpu1 - cpu0,
            first_wake_s=first if ticks else None,
            stall_s=self._stall_s,
        )
        return self._stats


def pid_plant_step(setpoint: float = 1.0) -> tuple[Callable[[float], float], PID]:
    """The work of one loop-check tick: a PID on a first-order plant, with the measured dt.

    Parameters
    ----------
    setpoint : float
        The plant output the PID holds [plant units].

    Returns
    -------
    step : callable
        ``step(dt) -> command``; ``dt`` in seconds. It allocates no container.
    pid : PID
        The controller, for inspection.
    """
    pid = PID(
        kp=2.0,
        ki=20.0,
        kd=0.01,
        output_limits=(-5.0, 5.0),
        derivative_cutoff_hz=100.0,
        max_dt=0.1,
    )
    update = pid.update
    exp = math.exp
    state = [0.0]  # plant output y

    def step(dt: float) -> float:
        y = state[0]
        u = update(setpoint, y, dt)
        state[0] = y + (_PLANT_GAIN * u - y) * (1.0 - exp(-dt / _PLANT_TAU_S))
        return u

    return step, pid


#: The spin finish of the floor loop, as a fraction of the period: it sleeps the rest, so that
#: a SCHED_FIFO loop whose work takes under 5 % of the period stays clear of the kernel's
#: real-time throttling (``sched_rt_runtime_us``: 95 % of each second). At rates of several kHz
#: the work alone fills that margin: the throttled 50 ms then show as stalls.
FLOOR_SPIN_FRACTION = 0.9
#: The length of the blocks in which loop-check interleaves its loops [s].
BLOCK_S = 1.0
#: The fewest periods in a block: at low rates the blocks grow and are fewer.
MIN_BLOCK_PERIODS = 50


@dataclass(frozen=True)
class LoopCheckResult:
    """The outcome of :func:`loop_check`.

    Attributes
    ----------
    rate_hz : float
        The rate asked for [Hz].
    seconds : float
        How long each loop ran [s].
    profile : RealtimeProfile
        The runner's profile.
    runner, naive : LoopStats
        The statistics of the runner and of the naive loop.
    runner_dt_s, naive_dt_s : tuple of float
        Their measured dt, tick by tick [s] (for the histogram).
    floor : LoopStats or None
        The floor: the same runner spinning :data:`FLOOR_SPIN_FRACTION` of each period, so
        that only the pauses of the process remain (``None``: not measured). A reference, not
        a bound: on a shared host a virtual CPU that spins may be preempted more.
    floor_dt_s : tuple of float
        Its measured dt [s].
    blocks : int
        The number of blocks each loop ran in, taking turns.
    """

    rate_hz: float
    seconds: float
    profile: RealtimeProfile
    runner: LoopStats
    naive: LoopStats
    runner_dt_s: tuple[float, ...] = field(repr=False, default=())
    naive_dt_s: tuple[float, ...] = field(repr=False, default=())
    floor: LoopStats | None = None
    floor_dt_s: tuple[float, ...] = field(repr=False, default=())
    blocks: int = 1

    def to_json(self) -> dict[str, Any]:
        """``{"rate_hz", "seconds", "runner", "naive"[, "floor"], "blocks"}``.

        Each loop's figures are :meth:`LoopStats.summary` and its ``rephases``.
        """
        out: dict[str, Any] = {
            "rate_hz": self.rate_hz,
            "seconds": self.seconds,
            "runner": self.runner.summary(),
            "naive": self.naive.summary(),
        }
        if self.floor is not None:
            out["floor"] = self.floor.summary()
        for key in ("runner", "naive", "floor"):
            if key in out:
                out[key]["rephases"] = getattr(self, key).rephases
        out["blocks"] = self.blocks
        return out

    def goals_met(self, stats: LoopStats | None = None) -> dict[str, bool]:
        """Which of :data:`GOALS` the runner (or ``stats``) met (``False`` when undefined).

        Parameters
        ----------
        stats : LoopStats or None
            The statistics to judge; ``None``: the runner's.
        """
        s = self.runner if stats is None else stats
        period_us = 1e6 / self.rate_hz
        return {
            "dt_p50_within_us": abs(s.dt.p50 - period_us) <= GOALS["dt_p50_within_us"],
            "lateness_p90_us": s.lateness.p90 <= GOALS["lateness_p90_us"],
            "dev_p99_excl_stalls_us": s.dev_excl_stalls.p99 <= GOALS["dev_p99_excl_stalls_us"],
            "served_fraction": s.served_fraction >= GOALS["served_fraction"],
        }


class _Loop(Protocol):
    @property
    def log(self) -> TickLog: ...

    def run(self, seconds: float) -> LoopStats: ...


class _Blocks:
    """The blocks one loop ran in, and their statistics taken together.

    The counters cover every block; the distributions the most recent blocks that hold
    ``window`` ticks (like the runner's own log), kept as arrays of floats.
    """

    def __init__(self, rate_hz: float, loop: _Loop, window: int = 100_000) -> None:
        self.rate_hz = rate_hz
        self.loop = loop
        self.window = window
        self.parts: list[LoopStats] = []
        self.kept: deque[tuple[array[float], array[float], array[float]]] = deque()
        self.kept_ticks = 0

    def run(self, seconds: float) -> LoopStats:
        stats = self.loop.run(seconds)
        self.parts.append(stats)
        log = self.loop.log
        if len(log):
            block = (
                array("d", log.wake_s()),
                array("d", log.lateness_s()),
                array("d", log.work_s()),
            )
            self.kept.append(block)
            self.kept_ticks += len(block[0])
            while len(self.kept) > 1 and self.kept_ticks - len(self.kept[0][0]) >= self.window:
                self.kept_ticks -= len(self.kept.popleft()[0])
        return stats

    def dt_s(self) -> tuple[float, ...]:
        """The measured dt of the kept blocks, none across two blocks [s]."""
        return tuple(b - a for wake, _, _ in self.kept for a, b in pairwise(wake))

    def stats(self) -> LoopStats:
        parts = self.parts
        notes: list[str] = []
        for p in parts:
            notes += [n for n in p.notes if n not in notes]
        stopped = [p.stop_reason for p in parts if p.stop_reason != "completed"]
        wake: list[float] = []
        late: list[float] = []
        work: list[float] = []
        breaks: list[int] = []
        for w, lt, wk in self.kept:
            if wake:
                breaks.append(len(wake))
            wake.extend(w)
            late.extend(lt)
            work.extend(wk)
        stats = loop_stats(
            self.rate_hz,
            wake,
            late,
            work,
            ticks=sum(p.ticks for p in parts),
            skipped=sum(p.skipped for p in parts),
            stalls=sum(p.stalls for p in parts),
            overruns=sum(p.overruns for p in parts),
            step_overruns=sum(p.step_overruns for p in parts),
            rephases=sum(p.rephases for p in parts),
            duration_s=math.fsum(p.duration_s for p in parts),
            cpu_s=math.fsum(p.cpu_percent * p.duration_s / 100.0 for p in parts),
            stall_s=parts[0].stall_s,
            stop_reason=stopped[0] if stopped else "completed",
            notes=notes,
            breaks=breaks,
        )
        # the rate from each block's own figure: a block's log may hold only its last ticks
        intervals = 0
        span = 0.0
        for p in parts:
            if p.ticks >= 2 and math.isfinite(p.achieved_hz) and p.achieved_hz > 0.0:
                intervals += p.ticks - 1
                span += (p.ticks - 1) / p.achieved_hz
        achieved = intervals / span if span > 0.0 else math.nan
        return replace(stats, achieved_hz=achieved, served_fraction=achieved / self.rate_hz)


def loop_check(
    rate_hz: float = 1000.0,
    seconds: float = 10.0,
    *,
    profile: RealtimeProfile | None = None,
    floor: bool = True,
    block_s: float = BLOCK_S,
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], object] = time.sleep,
    cpu_clock: Callable[[], float] = time.process_time,
) -> LoopCheckResult:
    """Measure the runner, the naive loop and the floor on this machine, taking turns.

    The loops take turns in blocks of ``block_s`` (at least :data:`MIN_BLOCK_PERIODS` periods)
    until each has run ``seconds``, so that all of them meet the same spells of host noise (on a
    shared virtual machine these come and go over seconds to minutes, and measuring one loop
    after the other compares the spells, not the loops). The floor is the runner with a spin
    finish of :data:`FLOOR_SPIN_FRACTION` of the period (or the runner's own, if longer): it
    absorbs any late wake-up from sleep, so what it still shows is the time the process was not
    running at all. Each block applies and restores the profile, and no dt is taken across two
    blocks. SIGINT and SIGTERM end the measurement at the end of the block they arrive in (at
    once in a naive block), as ``KeyboardInterrupt``, with every profile restored.

    Parameters
    ----------
    rate_hz : float
        The loop rate [Hz].
    seconds : float
        How long each loop runs in all [s].
    profile : RealtimeProfile or None
        The runner's profile; ``None``: :meth:`RealtimeProfile.control`. The floor uses it with
        the longer spin.
    floor : bool
        Whether to measure the floor (it costs ``FLOOR_SPIN_FRACTION`` of one core while it
        runs).
    block_s : float
        The length of a block [s], > 0.
    clock, sleep, cpu_clock : callable
        The clock [s], sleep and process CPU time [s] of the loops.

    Returns
    -------
    LoopCheckResult

    Raises
    ------
    KeyboardInterrupt
        When SIGINT or SIGTERM arrived (the measurement stops there).
    """
    if profile is None:
        profile = RealtimeProfile.control()
    duration = _positive(seconds, "seconds", " [s]")
    block_s = _positive(block_s, "block_s", " [s]")
    rate = _rate(rate_hz)

    def runner_blocks(prof: RealtimeProfile) -> _Blocks:
        step, _ = pid_plant_step()
        loop = LoopRunner(rate, step, profile=prof, clock=clock, sleep=sleep, cpu_clock=cpu_clock)
        return _Blocks(rate, loop)

    runner = runner_blocks(profile)
    naive_step, _ = pid_plant_step()
    naive_loop = NaiveLoop(rate, naive_step, clock=clock, sleep=sleep, cpu_clock=cpu_clock)
    naive = _Blocks(rate, naive_loop)
    loops = [runner, naive]
    floor_loop: _Blocks | None = None
    if floor:
        floor_spin = max(profile.spin_s, FLOOR_SPIN_FRACTION / rate)
        floor_loop = runner_blocks(replace(profile, spin_s=floor_spin))
        loops.append(floor_loop)
    # whole deadlines, shared out between blocks of at least MIN_BLOCK_PERIODS periods
    n_deadlines = max(1, round(duration * rate))
    n_blocks = max(1, min(math.ceil(duration / block_s - 1e-9), n_deadlines // MIN_BLOCK_PERIODS))
    per_block = [n_deadlines // n_blocks + (b < n_deadlines % n_blocks) for b in range(n_blocks)]
    # SIGINT and SIGTERM only set a flag (the runner blocks install their own handlers, which
    # do the same): the measurement stops between blocks, never inside a profile's apply or
    # restore, where an exception would leave SCHED_FIFO or the timer slack in place.
    caught: list[str] = []

    def on_signal(signum: int, frame: FrameType | None) -> None:
        caught.append(signal.Signals(signum).name)
        naive_loop.stop()

    old_handlers: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for name in ("SIGINT", "SIGTERM"):
            if hasattr(signal, name):
                num = getattr(signal, name)
                old_handlers[num] = signal.signal(num, on_signal)
    try:
        for count in per_block:
            for loop in loops:
                stats = loop.run(count / rate)
                if stats.stop_reason in ("SIGINT", "SIGTERM"):
                    caught.append(stats.stop_reason)
                if caught:
                    raise KeyboardInterrupt(caught[0])
    finally:
        for num, handler in old_handlers.items():
            signal.signal(num, handler)
    return LoopCheckResult(
        rate_hz=rate,
        seconds=duration,
        profile=profile,
        runner=runner.stats(),
        naive=naive.stats(),
        runner_dt_s=runner.dt_s(),
        naive_dt_s=naive.dt_s(),
        floor=None if floor_loop is None else floor_loop.stats(),
        floor_dt_s=() if floor_loop is None else floor_loop.dt_s(),
        blocks=len(runner.parts),
    )


def _fmt(x: float, digits: int = 1) -> str:
    return "n/a" if math.isnan(x) else f"{x:,.{digits}f}"


def format_loop_check(result: LoopCheckResult) -> str:
    """The jitter report: the runner beside the naive loop (and the floor), and the goals.

    Parameters
    ----------
    result : LoopCheckResult
        What :func:`loop_check` measured.
    """
    loops = [result.runner, result.naive]
    if result.floor is not None:
        loops.append(result.floor)
    r = result.runner
    period_us = 1e6 / result.rate_hz
    met = result.goals_met()

    def mark(key: str) -> str:
        return "met" if met[key] else "NOT MET"

    def row(label: str, fn: Callable[[LoopStats], str], goal: str = "") -> list[str]:
        return [label, *(fn(s) for s in loops), goal]

    rows = [
        row("achieved rate [Hz]", lambda s: _fmt(s.achieved_hz)),
        row(
            "ticks served",
            lambda s: _fmt(s.served_fraction, 3),
            f">= {GOALS['served_fraction']:g}  {mark('served_fraction')}",
        ),
        row(
            "dt p50 [us]",
            lambda s: _fmt(s.dt.p50),
            f"{period_us:,.0f} +- {GOALS['dt_p50_within_us']:g}  {mark('dt_p50_within_us')}",
        ),
        row("wake-up lateness p50 [us]", lambda s: _fmt(s.lateness.p50)),
        row(
            "wake-up lateness p90 [us]",
            lambda s: _fmt(s.lateness.p90),
            f"<= {GOALS['lateness_p90_us']:g}  {mark('lateness_p90_us')}",
        ),
        row("|dt - period| p50 [us]", lambda s: _fmt(s.dev.p50)),
        row("|dt - period| p99 [us]", lambda s: _fmt(s.dev.p99)),
        row(
            "|dt - period| p99 excl. stalls [us]",
            lambda s: _fmt(s.dev_excl_stalls.p99),
            f"<= {GOALS['dev_p99_excl_stalls_us']:g}  {mark('dev_p99_excl_stalls_us')}",
        ),
        row("|dt - period| max [us]", lambda s: _fmt(s.dev.max)),
        row(f"stalls (dt > period + {r.stall_s * 1e3:g} ms)", lambda s: str(s.stalls)),
        row("overruns (a deadline lost)", lambda s: str(s.overruns)),
        row("rephases (late ticks)", lambda s: str(s.rephases)),
        row("step work p50 [us]", lambda s: _fmt(s.work.p50)),
        row("CPU [% of one core]", lambda s: _fmt(s.cpu_percent)),
    ]
    names = ["runner", "naive", "floor"][: len(loops)]
    widths = [max(len(x[0]) for x in rows)]
    widths += [max(8, len(names[i]), *(len(x[i + 1]) for x in rows)) for i in range(len(loops))]
    head = ["", *names, "goal (runner)"]

    def line(cells: list[str]) -> str:
        parts = [f"{cells[0]:<{widths[0]}}"]
        parts += [f"{c:>{w}}" for c, w in zip(cells[1:-1], widths[1:], strict=True)]
        parts.append(cells[-1])
        return "  ".join(parts).rstrip()

    blocks = result.blocks
    lines = [
        f"loop-check: {result.rate_hz:g} Hz for {result.seconds:g} s each, interleaved in "
        f"blocks of about {result.seconds / blocks:g} s; the step is a PID on a simulated "
        "first-order plant",
        f"runner: absolute deadlines; {result.profile.describe()}",
        f"naive:  step(dt); time.sleep({1.0 / result.rate_hz:g}); nothing applied",
    ]
    if result.floor is not None:
        lines.append(
            f"floor:  the runner spinning {FLOOR_SPIN_FRACTION:.0%} of each period: no late "
            "wake-up from sleep, only the time the process did not run"
        )
    lines += ["", line(head)]
    lines += [line(x) for x in rows]
    f = result.floor
    if (
        f is not None
        and not met["dev_p99_excl_stalls_us"]
        and not math.isnan(f.dev_excl_stalls.p99)
    ):
        if not result.goals_met(f)["dev_p99_excl_stalls_us"]:
            lines.append(
                "note: the floor misses the p99 goal too: in this run the process was paused "
                "(by the host or, without SCHED_FIFO, by other tasks) in more than 1 tick in 100, "
                "and spinning through the period did not help"
            )
        else:
            lines.append(
                "note: the floor meets the p99 goal: the runner's wake-ups from sleep lost it "
                "(try a longer --spin-us, or --pin a quiet CPU)"
            )
    for note in r.notes:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def plot_dt_histogram(result: LoopCheckResult, path: str) -> None:
    """Write a histogram of the measured dt of the loops to an image file.

    Needs matplotlib (``pip install 'robustpid[plot]'``), imported here only.

    Parameters
    ----------
    result : LoopCheckResult
        What :func:`loop_check` measured.
    path : str
        The image file; the format follows its extension (``.png``, ``.svg``, ``.pdf``...).
    """
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("the histogram needs matplotlib: pip install 'robustpid[plot]'") from exc
    period_us = 1e6 / result.rate_hz
    top = 3.0 * period_us
    bins = [top * i / 300 for i in range(301)]
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.subplots()
    for label, dts, color, width in (  # the runner last, on top
        ("naive time.sleep", result.naive_dt_s, "tab:orange", 1.0),
        ("floor: the runner spinning", result.floor_dt_s, "tab:green", 1.0),
        ("runner", result.runner_dt_s, "tab:blue", 1.6),
    ):
        if not dts:
            continue
        us = [min(d * 1e6, top) for d in dts]  # the last bin holds everything beyond
        ax.hist(
            us,
            bins=bins,
            histtype="step",
            color=color,
            linewidth=width,
            label=f"{label} ({len(us)} ticks)",
        )
    ax.axvline(period_us, color="k", linewidth=0.8, linestyle="--", label="period")
    ax.set_yscale("log")
    ax.set_xlabel(f"measured dt [us] (the last bin holds everything above {top:,.0f} us)")
    ax.set_ylabel("ticks")
    ax.set_title(
        f"loop-check at {result.rate_hz:g} Hz, {result.seconds:g} s each, "
        f"taking turns in {result.blocks} block{'s' if result.blocks > 1 else ''}"
    )
    ax.legend()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
