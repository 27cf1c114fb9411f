"""The fixed-rate loop runner, and the naive ``time.sleep`` loop it is measured against.

:class:`LoopRunner` calls a step function at a fixed rate on absolute deadlines
``t0 + k * period`` (no drift: a deadline never depends on when the previous tick ran), sleeps
until shortly before each deadline and, if asked, spins on the clock for the last part, then
passes the step the **measured** dt since the previous tick. A tick that wakes a full period or
more late serves the latest deadline passed and the deadlines in between are skipped, never run
in a burst. Sub-steps run every N ticks for the outer loops of a cascade. SIGINT and SIGTERM, an
exception in the step and the watchdog end the loop through the user's failsafe.

The clock and the sleep are injected, so the scheduling is tested with a fake clock; the
defaults are ``time.perf_counter`` (``CLOCK_MONOTONIC`` on Linux) and ``time.sleep``.
"""

from __future__ import annotations

import gc
import math
import signal
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any

from robustpid.realtime.profile import AppliedProfile, RealtimeProfile, apply_profile
from robustpid.realtime.stats import DEFAULT_STALL_S, LoopStats, TickLog, loop_stats

__all__ = ["FAILSAFE_REASONS", "LoopRunner", "NaiveLoop", "Step"]

#: A step, a sub-step: called with the measured dt [s]; the return value is ignored.
Step = Callable[[float], object]

#: Stop reasons for which the failsafe is called.
FAILSAFE_REASONS = ("SIGINT", "SIGTERM", "watchdog", "exception")

_INF = math.inf
_LONG_WAIT_S = 0.02  # [s] waits longer than this are slept in slices of it
_SIGNALS = ("SIGINT", "SIGTERM")


def _positive(value: object, name: str, unit: str = "") -> float:
    # a finite number > 0 (not a bool), as a float; ``unit`` is appended to the message
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"{name} must be finite and > 0{unit}, got {value!r}")
    return x


def _rate(rate_hz: object) -> float:
    return _positive(rate_hz, "rate_hz", " [Hz]")


def _seconds(seconds: object) -> float | None:
    return None if seconds is None else _positive(seconds, "seconds", " [s]")


class _Due:
    # a sub-step in the loop: when it is due next (a deadline index) and when it last ran
    __slots__ = ("due", "every", "fn", "last")

    def __init__(self, fn: Step, every: int) -> None:
        self.fn = fn
        self.every = every
        self.due = 0
        self.last = 0.0


def _callable(name: str, fn: object) -> None:
    if not callable(fn):
        raise TypeError(f"{name} must be callable, got {fn!r}")


class _TimedLoop:
    # what both loops take and check: the rate, the step, the tick log, the stall threshold and
    # the injectable clock, sleep and CPU clock

    def __init__(
        self,
        rate_hz: float,
        step: Step,
        record_ticks: int,
        stall_s: float,
        clock: Callable[[], float],
        sleep: Callable[[float], object],
        cpu_clock: Callable[[], float],
    ) -> None:
        self._rate_hz = _rate(rate_hz)
        self._period = 1.0 / self._rate_hz
        _callable("step", step)
        self._step = step
        self._log = TickLog(record_ticks)
        self._stall_s = _positive(stall_s, "stall_s", " [s]")
        for name, dep in (("clock", clock), ("sleep", sleep), ("cpu_clock", cpu_clock)):
            _callable(name, dep)
        self._clock = clock
        self._sleep = sleep
        self._cpu_clock = cpu_clock


class LoopRunner(_TimedLoop):
    """Run a step function at a fixed rate, on absolute deadlines, with the measured dt.

    Tick ``k`` is due at ``t0 + k * period``: the work and the wake-up latency never shift the
    schedule. A tick a full period or more late serves the latest deadline passed and skips the
    others (no burst to catch up). With the profile's ``rephase_after`` (set by
    :meth:`RealtimeProfile.control`), a tick that woke later than that fraction of a period
    restarts the grid at its wake-up, so that the next tick comes a full period later instead of
    the rest of one; the loop then trades its phase for regular intervals. Only a late wake-up
    rephases: when the previous tick's work ran past the deadline the grid is kept, so a step
    that is too slow shows as overruns and skipped deadlines, never as a slower loop (a pause of
    the process that falls in the work counts as the work's).

    Parameters
    ----------
    rate_hz : float
        The loop rate [Hz]; the period is ``1 / rate_hz`` [s].
    step : callable
        ``step(dt)``, called once per tick with the measured interval since the previous tick's
        wake-up [s] (the nominal period on the first tick). Its return value is ignored.
    substeps : sequence of (callable, int)
        Slower loops of a cascade: ``(fn, every)`` runs ``fn(dt)`` on every ``every``-th
        deadline (``every >= 1``), with its own measured dt since its previous call (the nominal
        ``every * period`` the first time). Sub-steps due on a tick run before ``step``, in the
        order given: list the outermost loop first, so each inner loop sees a fresh setpoint. A
        sub-step whose deadline was skipped runs on the next tick served.
    profile : RealtimeProfile or None
        The operating-system settings for the run (``None``: ``RealtimeProfile()``, 1 ns timer
        slack and the GC paused, no spin), applied to the thread that calls :meth:`run` and
        restored after it.
    failsafe : callable or None
        ``failsafe(reason)``, called when the loop ends on SIGINT or SIGTERM (``reason`` is
        ``"SIGINT"`` or ``"SIGTERM"``), an exception in a step (``"exception"``, before the
        exception propagates) or the watchdog (``"watchdog"``). Put the actuators in a safe
        state here; it must be idempotent (see ``watchdog_periods``). Not called when the loop
        completes or is stopped with :meth:`stop`.
    watchdog_periods : float or None
        Trip the watchdog when a tick's work runs longer than this many periods (> 0), or
        ``None`` for no watchdog. A step that returns too late ends the loop through the
        failsafe. A step that hangs is caught by a watchdog thread that polls every half limit:
        it calls the failsafe from its own thread about 1.5 limits after the tick's wake-up,
        plus up to the interpreter's thread switch interval (``sys.getswitchinterval()``, 5 ms
        by default) while a pure-Python step holds the GIL (measured: 6-9 ms for a 3 ms limit;
        a C call that keeps the GIL blocks it entirely), and the loop calls the failsafe again,
        never concurrently, when the step returns, so that a late step cannot leave its
        command in place. On a shared virtual machine a stall of the whole process
        (up to 180 ms) looks like an overrun: keep the limit above that there.
    watchdog_thread : bool
        Whether to start the watchdog thread (with ``watchdog_periods``). It is started before
        the profile is applied, so it runs on the normal scheduler and on any CPU.
    handle_signals : bool
        Turn SIGINT and SIGTERM into a stop through the failsafe during the run (when :meth:`run`
        is called from the main thread); the previous handlers are restored after.
    gc_collect_every : int or None
        With the GC paused, run ``gc.collect(gc_generation)`` after every this many ticks, in
        the slack before the next deadline; ``None``: never. A step that makes cyclic garbage
        needs it; :meth:`request_collect` asks for one collection.
    gc_generation : int
        The generation of those collections (0, 1 or 2). With the heap frozen at the start of
        the run only the objects made since are examined.
    record_ticks : int
        Ticks kept in the log for the statistics (100 000: 100 s at 1 kHz, 2.4 MB).
    stall_s : float
        A dt longer than the period by more than this is a stall [s] (for the statistics).
    clock : callable
        ``clock() -> float``, a monotonic clock [s].
    sleep : callable
        ``sleep(seconds)``: blocks for at least that long.
    cpu_clock : callable
        ``cpu_clock() -> float``, the process CPU time [s], for ``cpu_percent``.

    Notes
    -----
    The loop allocates no container per tick (the log is preallocated); the floats it makes are
    freed at once by reference counting and never wake the cyclic GC.
    """

    def __init__(
        self,
        rate_hz: float,
        step: Step,
        *,
        substeps: Sequence[tuple[Step, int]] = (),
        profile: RealtimeProfile | None = None,
        failsafe: Callable[[str], object] | None = None,
        watchdog_periods: float | None = None,
        watchdog_thread: bool = True,
        handle_signals: bool = True,
        gc_collect_every: int | None = None,
        gc_generation: int = 0,
        record_ticks: int = 100_000,
        stall_s: float = DEFAULT_STALL_S,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], object] = time.sleep,
        cpu_clock: Callable[[], float] = time.process_time,
    ) -> None:
        super().__init__(rate_hz, step, record_ticks, stall_s, clock, sleep, cpu_clock)
        subs: list[tuple[Step, int]] = []
        for item in substeps:
            try:
                fn, every = item
            except (TypeError, ValueError):
                raise TypeError(f"a sub-step is a pair (fn, every), got {item!r}") from None
            _callable("a sub-step", fn)
            if isinstance(every, bool) or not isinstance(every, int) or every < 1:
                raise ValueError(f"a sub-step's every must be an int >= 1, got {every!r}")
            subs.append((fn, every))
        self._substeps = tuple(subs)
        if profile is None:
            profile = RealtimeProfile()
        if not isinstance(profile, RealtimeProfile):
            raise TypeError(f"profile must be a RealtimeProfile or None, got {profile!r}")
        self._profile = profile
        if failsafe is not None:
            _callable("failsafe", failsafe)
        self._failsafe = failsafe
        if watchdog_periods is not None:
            wd = float(watchdog_periods)
            if not (math.isfinite(wd) and wd > 0.0):
                raise ValueError(f"watchdog_periods must be finite and > 0, got {wd!r}")
        self._watchdog_periods = watchdog_periods
        self._watchdog_thread = bool(watchdog_thread)
        self._handle_signals = bool(handle_signals)
        if gc_collect_every is not None and (
            isinstance(gc_collect_every, bool)
            or not isinstance(gc_collect_every, int)
            or gc_collect_every < 1
        ):
            raise ValueError(f"gc_collect_every must be an int >= 1, got {gc_collect_every!r}")
        self._gc_collect_every = gc_collect_every
        if gc_generation not in (0, 1, 2):
            raise ValueError(f"gc_generation must be 0, 1 or 2, got {gc_generation!r}")
        self._gc_generation = gc_generation

        self._running = False
        self._active = False
        self._stop_reason = "completed"
        self._notes: list[str] = []
        self._lock = threading.Lock()
        self._work_started = _INF  # the wake-up of the tick at work, read by the watchdog
        self._failsafe_lock = threading.Lock()
        self._collect_request = -1  # a generation asked for by request_collect, or -1
        self._stats: LoopStats | None = None
        self._applied: AppliedProfile | None = None
        self._counters = (0, 0, 0, 0, 0, 0)
        self._first_wake: float | None = None

    # ------------------------------------------------------------------ properties

    @property
    def rate_hz(self) -> float:
        """The loop rate [Hz]."""
        return self._rate_hz

    @property
    def period_s(self) -> float:
        """The loop period [s]."""
        return self._period

    @property
    def profile(self) -> RealtimeProfile:
        """The operating-system settings used for each run."""
        return self._profile

    @property
    def log(self) -> TickLog:
        """The ticks of the last run (the last ``record_ticks`` of them)."""
        return self._log

    @property
    def stats(self) -> LoopStats | None:
        """The statistics of the last run (also after it ended with an exception), or ``None``."""
        return self._stats

    @property
    def applied(self) -> AppliedProfile | None:
        """What the last run's profile actually applied, or ``None`` before the first run."""
        return self._applied

    @property
    def running(self) -> bool:
        """Whether the loop is running (and not asked to stop)."""
        return self._running

    @property
    def tick_time(self) -> float:
        """During a step, the wake-up time of the current tick [s, clock time]; else ``inf``."""
        return self._work_started

    # ------------------------------------------------------------------ control

    def stop(self) -> None:
        """Ask the loop to end after the current tick (from the step or another thread).

        The failsafe is not called; :meth:`run` returns with ``stop_reason == "stopped"``.
        """
        with self._lock:
            if self._running:
                self._stop_reason = "stopped"
                self._running = False

    def request_collect(self, generation: int = 2) -> None:
        """Ask for one ``gc.collect(generation)`` after the current tick's work.

        Parameters
        ----------
        generation : int
            0, 1 or 2.
        """
        if generation not in (0, 1, 2):
            raise ValueError(f"generation must be 0, 1 or 2, got {generation!r}")
        self._collect_request = max(self._collect_request, generation)

    def _end(self, reason: str, note: str | None = None) -> bool:
        # the first reason to end wins; returns whether this call ended the loop
        with self._lock:
            if not self._running:
                return False
            self._running = False
            self._stop_reason = reason
            if note:
                self._notes.append(note)
            return True

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        # runs in the main thread between two bytecodes, maybe inside ``with self._lock``:
        # so it takes no lock, it only raises the flags
        if self._running:
            self._stop_reason = signal.Signals(signum).name
            self._running = False

    def _call_failsafe(self, reason: str) -> None:
        # serialised: the watchdog thread and the loop's thread may both call it
        if self._failsafe is not None:
            with self._failsafe_lock:
                self._failsafe(reason)

    # ------------------------------------------------------------------ the watchdog

    def _watchdog_limit_s(self) -> float:
        if self._watchdog_periods is None:
            return _INF
        return float(self._watchdog_periods) * self._period

    def _watch(self, done: threading.Event, poll_s: float) -> None:
        clock = self._clock
        limit = self._watchdog_limit_s()
        while not done.wait(poll_s):
            started = self._work_started
            now = clock()
            if now - started > limit:
                overrun = (now - started) / self._period
                if self._end(
                    "watchdog",
                    f"watchdog: a step had been running {overrun:.1f} periods "
                    f"(limit {self._watchdog_periods:g}); failsafe called from the watchdog "
                    "thread",
                ):
                    self._call_failsafe("watchdog")
                return

    # ------------------------------------------------------------------ the loop

    def run(self, seconds: float | None = None) -> LoopStats:
        """Run the loop.

        Parameters
        ----------
        seconds : float or None
            Run for ``round(seconds * rate_hz)`` deadlines (served or skipped), starting one
            period after the call (each rephase moves the later ones by the tick's lateness);
            ``None``: until :meth:`stop`, a signal or the watchdog.

        Returns
        -------
        LoopStats
            Also kept as :attr:`stats`.

        Raises
        ------
        BaseException
            Whatever a step raised, after the failsafe was called.
        RealtimeError
            With a strict profile, when a setting cannot be applied (before the first tick).
        """
        duration = _seconds(seconds)
        with self._lock:
            if self._active:
                raise RuntimeError("this LoopRunner is already running")
            self._active = True
            self._running = True
        self._stop_reason = "completed"
        self._notes = []
        self._log.clear()
        self._collect_request = -1
        self._work_started = _INF
        self._counters = (0, 0, 0, 0, 0, 0)
        self._first_wake = None
        n_deadlines: float = _INF if duration is None else max(1, round(duration * self._rate_hz))

        done = threading.Event()
        watcher: threading.Thread | None = None
        limit = self._watchdog_limit_s()
        if self._watchdog_thread and limit < _INF:
            watcher = threading.Thread(
                target=self._watch, args=(done, 0.5 * limit), name="robustpid-watchdog"
            )
            watcher.daemon = True
            watcher.start()
        old_handlers: dict[int, Any] = {}
        wall0 = self._clock()
        cpu0 = self._cpu_clock()
        try:
            applied = self._applied = apply_profile(self._profile)
            wall0 = self._clock()  # the cost of the loop, not of the profile's first collection
            cpu0 = self._cpu_clock()
            try:
                self._notes.extend(applied.notes)
                if self._handle_signals:
                    if threading.current_thread() is threading.main_thread():
                        for name in _SIGNALS:
                            if hasattr(signal, name):
                                num = getattr(signal, name)
                                old_handlers[num] = signal.signal(num, self._on_signal)
                    else:
                        self._notes.append(
                            "signals not handled: run() was not called from the main thread"
                        )
                try:
                    self._loop(n_deadlines)
                except BaseException as exc:
                    self._work_started = _INF  # no step is running any more
                    with self._lock:
                        self._running = False
                        self._stop_reason = "exception"
                        self._notes.append(f"exception in a step: {type(exc).__name__}: {exc}")
                    self._call_failsafe("exception")
                    raise
                if self._stop_reason in FAILSAFE_REASONS:
                    done.set()
                    if watcher is not None:  # its own failsafe call, if any, comes first
                        watcher.join()
                    self._call_failsafe(self._stop_reason)
            finally:
                for num, handler in old_handlers.items():
                    signal.signal(num, handler)
                applied.restore()
        finally:
            done.set()
            if watcher is not None:
                watcher.join()
            wall1 = self._clock()
            cpu1 = self._cpu_clock()
            self._running = False
            self._active = False
            self._stats = self._compute_stats(wall1 - wall0, cpu1 - cpu0)
        return self._stats

    def _compute_stats(self, wall_s: float, cpu_s: float) -> LoopStats:
        ticks, skipped, stalls, overruns, step_overruns, rephases = self._counters
        log = self._log
        return loop_stats(
            self._rate_hz,
            log.wake_s(),
            log.lateness_s(),
            log.work_s(),
            ticks=ticks,
            skipped=skipped,
            stalls=stalls,
            overruns=overruns,
            step_overruns=step_overruns,
            rephases=rephases,
            duration_s=wall_s,
            cpu_s=cpu_s,
            first_wake_s=self._first_wake,
            stall_s=self._stall_s,
            stop_reason=self._stop_reason,
            notes=self._notes,
        )

    def _loop(self, n_deadlines: float) -> None:
        # Everything the loop touches per tick is a local: attribute loads cost tens of ns.
        clock = self._clock
        sleep = self._sleep
        period = self._period
        spin = self._profile.spin_s
        reph = self._profile.rephase_after
        rephase_s = _INF if reph is None else reph * period
        step = self._step
        subs = [_Due(fn, every) for fn, every in self._substeps]
        log = self._log
        wake_buf, late_buf, work_buf = log._wake, log._lateness, log._work
        cap = log.capacity
        i = 0
        stall_dt = period + self._stall_s
        wd_limit = self._watchdog_limit_s()
        collect_every = self._gc_collect_every or 0
        collect_gen = self._gc_generation
        collect = gc.collect
        ticks = skipped = stalls = overruns = step_overruns = rephases = 0
        prev_w = 0.0
        k = 0
        t0 = clock() + period
        try:
            while self._running:
                deadline = t0 + k * period
                now = clock()
                on_time = now < deadline  # then any lateness is the wait's, not the last step's
                if now < deadline - spin:
                    wait = deadline - spin - now
                    if wait > _LONG_WAIT_S:
                        # a slow loop sleeps in slices, so a stop or a signal is seen soon
                        while wait > 0.0 and self._running:
                            sleep(wait if wait < _LONG_WAIT_S else _LONG_WAIT_S)
                            wait = deadline - spin - clock()
                    else:
                        sleep(wait)
                    now = clock()
                if not self._running:  # stopped or signalled during the wait: no more steps
                    break
                while now < deadline:  # the spin finish (and a guard against early wake-ups)
                    now = clock()
                if not self._running:  # ... or during the spin
                    break
                late = now - deadline
                if late >= period:  # a full period late: serve the latest deadline passed
                    j = int((now - t0) / period)
                    if t0 + j * period > now:  # rounding
                        j -= 1
                    if j <= k:  # rounding the other way at a boundary: it is still late
                        j = k + 1
                    if j > k:
                        overruns += 1
                        if j >= n_deadlines:
                            skipped += int(n_deadlines) - k
                            break
                        skipped += j - k
                        k = j
                        deadline = t0 + k * period
                        late = now - deadline
                if late > rephase_s and on_time:  # restart the grid: the next tick a period on
                    t0 = now - k * period
                    rephases += 1
                if ticks:
                    dt = now - prev_w
                    if dt > stall_dt:
                        stalls += 1
                else:
                    dt = period
                    self._first_wake = now
                prev_w = now
                self._work_started = now
                if subs:
                    for sub in subs:
                        if k >= sub.due:
                            every = sub.every
                            sub_dt = now - sub.last if ticks else every * period
                            sub.last = now
                            sub.due = (k // every + 1) * every
                            sub.fn(sub_dt)
                step(dt)
                end = clock()
                self._work_started = _INF
                ticks += 1
                work = end - now
                wake_buf[i] = now
                late_buf[i] = late
                work_buf[i] = work
                i += 1
                if i == cap:
                    i = 0
                if work > period:
                    step_overruns += 1
                if work > wd_limit:
                    self._end(
                        "watchdog",
                        f"watchdog: a step ran {work / period:.1f} periods "
                        f"(limit {self._watchdog_periods:g})",
                    )
                    break
                if collect_every and ticks % collect_every == 0:
                    collect(collect_gen)
                if self._collect_request >= 0:
                    gen, self._collect_request = self._collect_request, -1
                    collect(gen)
                k += 1
                if k >= n_deadlines:
                    break
        finally:
            log.count = ticks
            log.next_index = i
            self._counters = (ticks, skipped, stalls, overruns, step_overruns, rephases)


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
        """Run the loop for ``seconds`` of wall time [s] and return its statistics."""
        duration = _seconds(seconds)
        if duration is None:
            raise ValueError("the naive loop needs seconds")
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
