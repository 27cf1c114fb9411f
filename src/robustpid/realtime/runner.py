"""The fixed-rate loop runner.

:class:`LoopRunner` calls a step function at a fixed rate on absolute deadlines
``t0 + k * period`` (no drift: a deadline never depends on when the previous tick ran), sleeps
until shortly before each deadline and, if asked, spins on the clock for the last part, then
passes the step the **measured** dt since the previous tick. A tick that wakes a full period or
more late serves the latest deadline passed and the deadlines in between are skipped, never run
in a burst. Sub-steps run every N ticks for the outer loops of a cascade. Every way out of a run
(its end, :meth:`LoopRunner.stop`, SIGINT and SIGTERM, an exception in the step, the watchdog)
goes through the user's failsafe exactly once, and a signal ends the process within a second
when the step does not return (see :class:`LoopRunner`, "Ending a run").

The clock and the sleep are injected, so the scheduling is tested with a fake clock; the
defaults are ``time.perf_counter`` (``CLOCK_MONOTONIC`` on Linux) and ``time.sleep``.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any

from robustpid import _validate
from robustpid.cascade import Cascade
from robustpid.pid import PID
from robustpid.realtime.profile import AppliedProfile, RealtimeProfile, apply_profile
from robustpid.realtime.stats import (
    DEFAULT_STALL_S,
    MAX_TICKS,
    STOP_REASONS,
    LoopStats,
    TickLog,
    loop_stats,
)
from robustpid.telemetry import Recorder

__all__ = [
    "FAILSAFE_REASONS",
    "SIGNAL_EXIT_S",
    "SIGNAL_GRACE_S",
    "LoopRunner",
    "Step",
]

#: A step, a sub-step: called with the measured dt [s]; the return value is ignored.
Step = Callable[[float], object]

#: The reasons the failsafe is called with: every way a run ends (the ``stop_reason`` values).
FAILSAFE_REASONS = STOP_REASONS

#: After SIGINT or SIGTERM, how long the step has to return before the runner takes it as hung
#: and runs the failsafe from another thread [s].
SIGNAL_GRACE_S = 0.25
#: After SIGINT or SIGTERM, the latest the process ends when the step or the failsafe does not
#: return [s]: the failsafe's bound is the rest of this after ``SIGNAL_GRACE_S``.
SIGNAL_EXIT_S = 0.8

_INF = math.inf
_LONG_WAIT_S = 0.02  # [s] waits longer than this are slept in slices of it
_SIGNALS = ("SIGINT", "SIGTERM")
_WATCH_POLL_S = (1e-3, 0.5)  # [s] the watchdog thread's poll interval, at least and at most
_DISARM = 0  # the byte that tells the shutdown thread the run is over (no signal is number 0)


def _positive(value: object, name: str, unit: str = "") -> float:
    # a finite number > 0 as a float; the unit (" [s]") goes into the name the message shows.
    # (kept with this signature for robustpid.realtime.check)
    return _validate.positive(f"{name}{unit}", value)


def _rate(rate_hz: object) -> float:
    rate = _validate.positive("rate_hz [Hz]", rate_hz)
    if not math.isfinite(1.0 / rate):
        raise ValueError(f"rate_hz [Hz] is too small: its period 1 / {rate!r} s overflows")
    return rate


def _seconds(seconds: object) -> float | None:
    return None if seconds is None else _validate.positive("seconds [s]", seconds)


def _substeps(substeps: object) -> tuple[tuple[Step, int], ...]:
    if isinstance(substeps, (str, bytes)) or not hasattr(substeps, "__iter__"):
        raise TypeError(f"substeps must be a sequence of (fn, every) pairs, got {substeps!r}")
    subs: list[tuple[Step, int]] = []
    for i, item in enumerate(substeps):
        try:
            fn, every = item
        except (TypeError, ValueError):
            raise TypeError(f"substeps[{i}] must be a pair (fn, every), got {item!r}") from None
        _validate.unary_callable(f"substeps[{i}] fn", fn)
        subs.append((fn, _validate.integer(f"substeps[{i}] every", every, minimum=1)))
    return tuple(subs)


class _Due:
    # a sub-step in the loop: when it is due next (a deadline index) and when it last ran
    __slots__ = ("due", "every", "fn", "last")

    def __init__(self, fn: Step, every: int) -> None:
        self.fn = fn
        self.every = every
        self.due = 0
        self.last = 0.0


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
        self._step = _validate.unary_callable("step", step)
        self._log = TickLog(
            _validate.integer("record_ticks", record_ticks, minimum=2, maximum=MAX_TICKS)
        )
        self._stall_s = _validate.positive("stall_s [s]", stall_s)
        self._clock = _validate.nullary_callable("clock", clock)
        self._sleep = _validate.unary_callable("sleep", sleep)
        self._cpu_clock = _validate.nullary_callable("cpu_clock", cpu_clock)


class _SignalGuard:
    # SIGINT and SIGTERM during one run, from the main thread: the handlers, a socket the
    # interpreter writes each signal's number to (signal.set_wakeup_fd, at the C level, so it
    # is written even while the main thread is stuck in a C call), and the shutdown thread that
    # reads it and ends the process when the loop does not get back after a signal.

    def __init__(self, runner: LoopRunner) -> None:
        self.runner = runner
        self.late: list[int] = []  # signals that came while the loop was already ending
        self.handler_writes = False  # no wakeup fd here: the Python handler writes the byte
        self._numbers = [getattr(signal, n) for n in _SIGNALS if hasattr(signal, n)]
        self._old_handlers: dict[int, Any] = {}
        self._old_fd: int | None = None
        self._r, self._w = socket.socketpair()
        self._w.setblocking(False)
        self._thread = threading.Thread(target=self._watch, name="robustpid-shutdown", daemon=True)

    # -------------------------------------------------------------- main thread

    def install(self) -> None:
        self._thread.start()
        try:
            self._old_fd = signal.set_wakeup_fd(self._w.fileno(), warn_on_full_buffer=False)
        except (ValueError, OSError):  # pragma: no cover - a platform without it for sockets
            self.handler_writes = True
        for num in self._numbers:
            self._old_handlers[num] = signal.signal(num, self.runner._on_signal)

    def uninstall(self) -> list[int]:
        # restore the wakeup fd and the handlers, stop the thread; returns the late signals
        if self._old_fd is not None:
            signal.set_wakeup_fd(self._old_fd)
            self._old_fd = None
        for num, handler in self._old_handlers.items():
            # None: a handler not installed from Python, which cannot be put back
            signal.signal(num, signal.SIG_DFL if handler is None else handler)
        self._old_handlers.clear()
        with contextlib.suppress(OSError):
            self._w.send(bytes([_DISARM]))
        if self._thread.is_alive():
            self._thread.join(SIGNAL_EXIT_S + 1.0)
        self._r.close()
        self._w.close()
        return self.late

    def wake(self, signum: int) -> None:
        # from the Python handler when the interpreter does not write the byte itself
        with contextlib.suppress(OSError):
            self._w.send(bytes([signum]))

    # -------------------------------------------------------------- the shutdown thread

    def _watch(self) -> None:
        sock = self._r
        first = 0  # the first signal's number, 0 before it
        deadline = exit_end = _INF
        hung = f"the loop was not back within {SIGNAL_GRACE_S:g} s (a step that does not return)"
        while True:
            if first:  # (never 0: that would make the socket non-blocking)
                wait = None if deadline == _INF else max(1e-3, deadline - time.monotonic())
                sock.settimeout(wait)
            try:
                data = sock.recv(64)
            except (TimeoutError, BlockingIOError):  # not over in time after a signal
                if self._hung(first):
                    self._exit(first, exit_end, hung)
                if self.runner._work_started == _INF:
                    # the loop is back and its thread runs the failsafe: let it finish, however
                    # long it takes (a failsafe ramping the motors down); a second signal still
                    # ends the process
                    deadline = exit_end = _INF
                elif time.monotonic() >= exit_end:
                    self._exit(first, exit_end, hung)
                else:
                    deadline = exit_end  # the loop's thread runs the failsafe: wait for it
                continue
            except OSError:  # pragma: no cover - closed: the run is over
                return
            if not data:  # pragma: no cover
                return
            for byte in data:
                if byte == _DISARM:
                    return
                if byte not in self._numbers:
                    self._forward(byte)
                elif not first:
                    first, now = byte, time.monotonic()
                    deadline = now + SIGNAL_GRACE_S
                    exit_end = now + SIGNAL_EXIT_S
                else:  # a second signal: no more grace
                    exit_end = min(exit_end, time.monotonic() + SIGNAL_EXIT_S)
                    self._hung(first)
                    self._exit(first, exit_end, f"then {signal.Signals(byte).name}")

    def _forward(self, byte: int) -> None:
        # another signal with a Python handler: its byte belongs to the previous wakeup fd
        if self._old_fd is not None and self._old_fd >= 0:
            with contextlib.suppress(OSError):
                os.write(self._old_fd, bytes([byte]))

    def _hung(self, signum: int) -> bool:
        # after the grace: start the failsafe here if nobody has; True when the process must
        # end now (the failsafe started here, or it is done and the step is still running)
        runner = self.runner
        if runner._claim_failsafe():
            worker = threading.Thread(
                target=runner._run_failsafe_quietly,
                args=(signal.Signals(signum).name,),
                name="robustpid-failsafe",
                daemon=True,
            )
            worker.start()
            return True
        return runner._failsafe_done.is_set() and runner._work_started < _INF

    def _exit(self, signum: int, exit_end: float, why: str) -> None:
        # the failsafe's end awaited until exit_end at the latest, stdio flushed, one line on
        # stderr, and os._exit: nothing else of the process runs
        runner = self.runner
        flush_s = 0.05  # the last part of the time is the flush's
        done = runner._failsafe_done.wait(max(0.0, exit_end - flush_s - time.monotonic()))
        name = signal.Signals(signum).name
        status = 128 + signum
        if not done:
            what = f"the failsafe did not return within {SIGNAL_EXIT_S:g} s"
        elif runner._failsafe_error is not None:
            err = runner._failsafe_error
            what = f"the failsafe raised {type(err).__name__}: {err}"
        else:
            what = "the failsafe ran"
        line = f"robustpid: {name}, {why}; {what}; exiting with status {status}\n"
        flusher = threading.Thread(target=_flush_stdio, name="robustpid-flush", daemon=True)
        flusher.start()
        flusher.join(max(0.01, exit_end - time.monotonic()))
        with contextlib.suppress(OSError):
            os.write(2, line.encode(errors="replace"))
        os._exit(status)


def _flush_stdio() -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            if stream is not None:
                stream.flush()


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

    Every argument is checked here: a ``TypeError`` for the wrong kind of value (a bool or a
    string for a number, a float for a count, a callable that takes the wrong arguments), a
    ``ValueError`` for a value out of range, each naming the argument.

    Parameters
    ----------
    rate_hz : float
        The loop rate [Hz], finite and > 0; the period is ``1 / rate_hz`` [s].
    step : callable
        ``step(dt)``, called once per tick with the measured interval since the previous tick's
        wake-up [s] (the nominal period on the first tick). Its return value is ignored.
    substeps : sequence of (callable, int)
        Slower loops of a cascade: ``(fn, every)`` runs ``fn(dt)`` on every ``every``-th
        deadline (an int ``>= 1``), with its own measured dt since its previous call (the
        nominal ``every * period`` the first time). Sub-steps due on a tick run before
        ``step``, in the order given: list the outermost loop first, so each inner loop sees a
        fresh setpoint. A sub-step whose deadline was skipped runs on the next tick served.
    profile : RealtimeProfile or None
        The operating-system settings for the run (``None``: ``RealtimeProfile()``, 1 ns timer
        slack and the GC paused, no spin), applied to the thread that calls :meth:`run` and
        restored after it. A profile that spins a whole period or more under SCHED_FIFO is
        refused (the thread would never sleep).
    failsafe : callable or None
        ``failsafe(reason)``, called exactly once each time a run ends, whatever ends it, with
        the run's ``stop_reason``: ``"completed"``, ``"stopped"`` (:meth:`stop`), ``"SIGINT"``,
        ``"SIGTERM"``, ``"exception"`` (before the step's exception propagates) or
        ``"watchdog"``. Put the actuators in a safe state here. It runs on the thread that
        calls :meth:`run`, except when the step does not return: then on the watchdog thread,
        or after a signal on a thread of its own (see "Ending a run"). If it raises,
        :meth:`run` raises its exception once everything is restored. If it hangs,
        :meth:`run` does not return; SIGINT or SIGTERM then still ends the process within
        :data:`SIGNAL_EXIT_S`.
    watchdog_periods : float or None
        Trip the watchdog when a tick's work runs longer than this many periods (finite and
        > 0), or ``None`` for no watchdog. A step that returns too late ends the loop through
        the failsafe. A step that hangs is caught by a watchdog thread that polls every half
        limit (at least 1 ms, at most 0.5 s): it calls the failsafe from its own thread about
        1.5 limits after the tick's wake-up (the limit + 0.5 s above a 1 s limit; 1.5 ms at
        least), plus up to the interpreter's thread switch interval
        (``sys.getswitchinterval()``, 5 ms by default) while a pure-Python step holds the GIL
        (measured: 6-9 ms for a 3 ms limit; a C call that keeps the GIL blocks it entirely).
        The loop does not call it again when the step returns: a step that can
        block (a bus read) should check :attr:`running` before it writes its command, so that
        a late return does not overwrite the failsafe's safe state. On a shared virtual
        machine a stall of the whole process (up to 180 ms) looks like an overrun: keep the
        limit above that there.
    watchdog_thread : bool
        Whether to start the watchdog thread (with ``watchdog_periods``). It is started before
        the profile is applied, so it runs on the normal scheduler and on any CPU.
    handle_signals : bool
        Handle SIGINT and SIGTERM during the run (when :meth:`run` is called from the main
        thread): see "Ending a run". The previous handlers are restored after.
    gc_collect_every : int or None
        With the GC paused, run ``gc.collect(gc_generation)`` after every this many ticks
        (an int >= 1), in the slack before the next deadline; ``None``: never. A step that
        makes cyclic garbage needs it; :meth:`request_collect` asks for one collection.
    gc_generation : int
        The generation of those collections (0, 1 or 2). With the heap frozen at the start of
        the run only the objects made since are examined.
    record_ticks : int
        Ticks kept in the log for the statistics, 2 to 10^8 (100 000: 100 s at 1 kHz, 2.4 MB).
    stall_s : float
        A dt longer than the period by more than this is a stall [s] (for the statistics).
    clock : callable
        ``clock() -> float``, a monotonic clock [s].
    sleep : callable
        ``sleep(seconds)``: blocks for at least that long.
    cpu_clock : callable
        ``cpu_clock() -> float``, the process CPU time [s], for ``cpu_percent``.
    recorder : Recorder or None
        Telemetry (:class:`robustpid.telemetry.Recorder`): a step records its PID with
        :meth:`record` (a cascade with :meth:`record_cascade`), which adds the tick's time
        (since the run's first tick) and the measured dt the step or sub-step was given. The
        recorder's own thread writes the file; it is not closed by the runner. ``None``:
        nothing is recorded, at no cost per tick.

    Notes
    -----
    The loop allocates no container per tick (the log is preallocated); the floats it makes are
    freed at once by reference counting and never wake the cyclic GC.

    **Ending a run.** The failsafe runs exactly once per run, on every way out; a lock makes
    sure two threads never both start it. With ``handle_signals`` and :meth:`run` on the main
    thread:

    - SIGINT or SIGTERM asks the loop to end after the current tick. When the step returns
      within :data:`SIGNAL_GRACE_S` (0.25 s) the run ends the usual way: the failsafe runs on
      the loop's thread with ``reason`` the signal's name, and :meth:`run` returns the
      statistics with that ``stop_reason`` (the signal is not raised again: the caller decides
      what to do next).
    - When the loop has not got back by then (a step that does not return, before or after
      the watchdog fired), or when a second SIGINT or SIGTERM arrives, a shutdown thread
      started with the run runs the failsafe on a thread of its own, unless it has already
      started, writes one line on stderr, flushes ``sys.stdout`` and ``sys.stderr`` and ends
      the process with ``os._exit(128 + signum)`` of the **first** signal: exit status 143
      for SIGTERM, 130 for SIGINT (a parent sees that status, not a death by the signal). The
      process ends at the latest :data:`SIGNAL_EXIT_S` (0.8 s) after the signal (plus the
      time the shutdown thread waits for the GIL or a CPU): a failsafe that has not returned
      50 ms before that is abandoned (the line says so), one that raises is reported on that
      line. Nothing else runs on the way out (no ``finally`` blocks, no ``atexit``). Measured
      on a 2-core virtual machine: 0.26-0.27 s after SIGTERM for a step blocked in ``time.sleep``,
      0.30-0.35 s for a busy-looping step, 0.77 s when the failsafe hangs as well.
    - A signal that arrives when the loop is already ending for another reason (during the
      failsafe of a completed run, say) is delivered again to the previous handler once it is
      restored, so it is never lost; a step that does not return then still ends the process
      as above.
    - The shutdown thread learns of a signal from the interpreter's C-level handler
      (``signal.set_wakeup_fd``; the previous wakeup fd is restored after the run and the
      other signals' bytes are passed on to it), so it acts even when the main thread is
      blocked in a C call that does not return to Python. Only a C call that holds the GIL
      blocks it (and every other thread): then only SIGKILL ends the process.

    Without ``handle_signals``, or when :meth:`run` is not called from the main thread (Python
    only lets the main thread set signal handlers; the run's statistics note it), the runner
    installs nothing and the process's own handlers apply: by default SIGTERM ends the process
    at once without the failsafe, and SIGINT raises ``KeyboardInterrupt`` in the main thread,
    not in the loop's. The main
    thread should then end the loop with :meth:`stop` (for example from its own handler, or
    in ``except KeyboardInterrupt``), and the failsafe runs once with ``"stopped"``.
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
        recorder: Recorder | None = None,
    ) -> None:
        super().__init__(rate_hz, step, record_ticks, stall_s, clock, sleep, cpu_clock)
        if recorder is not None and not isinstance(recorder, Recorder):
            raise TypeError(
                f"recorder must be a robustpid.telemetry.Recorder or None, got {recorder!r} "
                f"({type(recorder).__name__})"
            )
        self._recorder = recorder
        self._tick_dt = 0.0  # with a recorder: the dt of the step or sub-step running
        self._tick_t = 0.0  # ... and the time of its tick since the run's first [s]
        self._substeps = _substeps(substeps)
        if profile is None:
            profile = RealtimeProfile()
        if not isinstance(profile, RealtimeProfile):
            raise TypeError(f"profile must be a RealtimeProfile or None, got {profile!r}")
        if profile.fifo_priority is not None and profile.spin_s >= self._period:
            raise ValueError(
                f"profile spins {profile.spin_s * 1e6:g} us of a {self._period * 1e6:g} us "
                f"period under SCHED_FIFO (priority {profile.fifo_priority}): the loop's thread "
                "would never sleep, starving its core until the kernel throttles it; spin less "
                "than a period, or set fifo_priority=None"
            )
        self._profile = profile
        self._failsafe = (
            None if failsafe is None else _validate.unary_callable("failsafe", failsafe)
        )
        self._watchdog_periods = _validate.optional_positive("watchdog_periods", watchdog_periods)
        self._watchdog_thread = _validate.flag("watchdog_thread", watchdog_thread)
        self._handle_signals = _validate.flag("handle_signals", handle_signals)
        self._gc_collect_every = (
            None
            if gc_collect_every is None
            else _validate.integer("gc_collect_every", gc_collect_every, minimum=1)
        )
        self._gc_generation = _validate.integer(
            "gc_generation", gc_generation, minimum=0, maximum=2
        )

        self._running = False
        self._active = False
        self._stop_reason = "completed"
        self._notes: list[str] = []
        self._lock = threading.Lock()
        self._work_started = _INF  # the wake-up of the tick at work, read by the watchdog
        self._failsafe_lock = threading.Lock()
        self._failsafe_claimed = False  # the failsafe has been started in this run
        self._failsafe_done = threading.Event()  # ... and has returned or raised
        self._failsafe_error: BaseException | None = None
        self._guard: _SignalGuard | None = None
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
        """Whether the loop is running (and not asked to stop, signalled or tripped)."""
        return self._running

    @property
    def tick_time(self) -> float:
        """During a step, the wake-up time of the current tick [s, clock time]; else ``inf``."""
        return self._work_started

    # ------------------------------------------------------------------ telemetry

    @property
    def recorder(self) -> Recorder | None:
        """The telemetry recorder given, or ``None``."""
        return self._recorder

    def record(self, loop: str, pid: PID, setpoint: float, measurement: float) -> None:
        """From a step: record its PID's tick, with the tick's time and measured dt.

        Parameters
        ----------
        loop : str
            The loop's name (letters, digits, ``_`` and ``.``).
        pid : PID
            The loop's controller, after its update.
        setpoint : float
            The setpoint given to the update.
        measurement : float
            The measurement given to the update.

        Raises
        ------
        RuntimeError
            If the runner was built without a recorder.
        """
        rec = self._recorder
        if rec is None:
            raise RuntimeError("record() needs LoopRunner(..., recorder=Recorder(...))")
        rec.record(loop, self._tick_t, pid, setpoint, measurement, self._tick_dt)

    def record_cascade(self, cascade: Cascade, prefix: str = "") -> None:
        """From a step: record the levels of ``cascade`` that ran on its last update.

        The step must give the cascade the measured dt (``cascade.update(..., dt=dt)``).

        Parameters
        ----------
        cascade : Cascade
            The chain, after its update.
        prefix : str
            The loops' common prefix (``<prefix>.<level name>``), or ``""``.

        Raises
        ------
        RuntimeError
            If the runner was built without a recorder.
        """
        rec = self._recorder
        if rec is None:
            raise RuntimeError("record_cascade() needs LoopRunner(..., recorder=Recorder(...))")
        rec.record_cascade(self._tick_t, cascade, self._tick_dt, prefix=prefix)

    def _recording(self, step: Step, subs: list[_Due]) -> Step:
        # the step and the sub-steps wrapped to keep, for record(), the dt they are given and
        # the tick's wake-up since the run's first tick (both set before the steps run)
        def timed(fn: Step) -> Step:
            def call(dt: float) -> object:
                self._tick_dt = dt
                self._tick_t = self._work_started - (self._first_wake or 0.0)
                return fn(dt)

            return call

        for sub in subs:
            sub.fn = timed(sub.fn)
        return timed(step)

    # ------------------------------------------------------------------ control

    def stop(self) -> None:
        """Ask the loop to end after the current tick (from the step or another thread).

        :meth:`run` then calls the failsafe with ``"stopped"`` and returns with
        ``stop_reason == "stopped"``.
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
        gen = _validate.integer("generation", generation, minimum=0, maximum=2)
        self._collect_request = max(self._collect_request, gen)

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
        # so it takes no lock, it only raises the flags (and records a late signal)
        guard = self._guard
        if self._running:
            self._stop_reason = signal.Signals(signum).name
            self._running = False
        elif guard is not None:
            guard.late.append(signum)
        if guard is not None and guard.handler_writes:
            guard.wake(signum)

    # ------------------------------------------------------------------ the failsafe, once

    def _claim_failsafe(self) -> bool:
        # True for the one caller per run that is to run the failsafe
        with self._failsafe_lock:
            if self._failsafe_claimed:
                return False
            self._failsafe_claimed = True
            return True

    def _run_failsafe(self, reason: str) -> None:
        # by the thread that claimed it; an exception is kept (for run() to raise) and re-raised
        try:
            if self._failsafe is not None:
                self._failsafe(reason)
        except BaseException as exc:
            self._failsafe_error = exc
            self._notes.append(f"the failsafe raised {type(exc).__name__}: {exc}")
            raise
        finally:
            self._failsafe_done.set()

    def _run_failsafe_quietly(self, reason: str) -> None:
        # on the watchdog's or the shutdown's thread: the error is kept for run()
        with contextlib.suppress(BaseException):
            self._run_failsafe(reason)

    def _finish(self, reason: str) -> None:
        # on the loop's thread once the loop ended: the failsafe, or wait for the other
        # thread's call to return (and raise what it raised)
        if self._claim_failsafe():
            self._run_failsafe(reason)
            return
        self._failsafe_done.wait()
        if self._failsafe_error is not None:
            raise self._failsafe_error

    # ------------------------------------------------------------------ the watchdog

    def _watchdog_limit_s(self) -> float:
        if self._watchdog_periods is None:
            return _INF
        return self._watchdog_periods * self._period

    def _watch(self, done: threading.Event, poll_s: float) -> None:
        clock = self._clock
        limit = self._watchdog_limit_s()
        while not done.wait(poll_s):
            started = self._work_started
            now = clock()
            if now - started > limit:
                overrun = (now - started) / self._period
                note = (
                    f"watchdog: a step had been running {overrun:.1f} periods "
                    f"(limit {self._watchdog_periods:g}); failsafe called from the watchdog "
                    "thread"
                )
                if not self._end("watchdog", note):
                    self._notes.append(note)  # stopped or signalled, then the step hung
                if self._claim_failsafe():
                    self._run_failsafe_quietly("watchdog")
                return

    # ------------------------------------------------------------------ the loop

    def _deadlines(self, duration: float | None) -> float:
        if duration is None:
            return _INF
        n = duration * self._rate_hz
        if not math.isfinite(n):
            raise ValueError(
                f"seconds [s] is too long: {duration!r} s at {self._rate_hz!r} Hz is more "
                "deadlines than can be counted; pass None to run until stop()"
            )
        return max(1, round(n))

    def run(self, seconds: float | None = None) -> LoopStats:
        """Run the loop.

        Parameters
        ----------
        seconds : float or None
            Run for ``round(seconds * rate_hz)`` deadlines, at least one (served or skipped),
            starting one period after the call (each rephase moves the later ones by the
            tick's lateness); ``None``: until :meth:`stop`, a signal or the watchdog.

        Returns
        -------
        LoopStats
            Also kept as :attr:`stats`.

        Raises
        ------
        BaseException
            Whatever a step raised, after the failsafe was called; whatever the failsafe
            raised, once everything is restored.
        RealtimeError
            With a strict profile, when a setting cannot be applied (before the first tick;
            the failsafe is not called, no tick having run).
        """
        n_deadlines = self._deadlines(_seconds(seconds))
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
        self._failsafe_claimed = False
        self._failsafe_done.clear()
        self._failsafe_error = None

        done = threading.Event()
        watcher: threading.Thread | None = None
        limit = self._watchdog_limit_s()
        if self._watchdog_thread and limit < _INF:
            lo, hi = _WATCH_POLL_S
            watcher = threading.Thread(
                target=self._watch,
                args=(done, min(max(0.5 * limit, lo), hi)),
                name="robustpid-watchdog",
            )
            watcher.daemon = True
            watcher.start()
        late: list[int] = []
        wall0 = self._clock()
        cpu0 = self._cpu_clock()
        try:
            # the handlers first, so that a signal while the profile is applied or restored
            # only raises the flag; the shutdown thread starts on the normal scheduler
            if self._handle_signals:
                if threading.current_thread() is threading.main_thread():
                    self._guard = _SignalGuard(self)
                    self._guard.install()
                else:
                    self._notes.append(
                        "signals not handled: run() was not called from the main thread"
                    )
            applied = self._applied = apply_profile(self._profile)
            wall0 = self._clock()  # the cost of the loop, not of the profile's first collection
            cpu0 = self._cpu_clock()
            try:
                self._notes.extend(applied.notes)
                try:
                    self._loop(n_deadlines)
                except BaseException as exc:
                    self._work_started = _INF  # no step is running any more
                    with self._lock:
                        self._running = False
                        self._stop_reason = "exception"
                        self._notes.append(f"exception in a step: {type(exc).__name__}: {exc}")
                    self._finish("exception")
                    raise
                with self._lock:  # ended: a signal from now on comes late
                    self._running = False
                done.set()
                self._finish(self._stop_reason)
            finally:
                applied.restore()
        finally:
            if self._guard is not None:
                late = self._guard.uninstall()
                self._guard = None
            done.set()
            if watcher is not None:
                watcher.join()
            wall1 = self._clock()
            cpu1 = self._cpu_clock()
            self._running = False
            self._active = False
            self._stats = self._compute_stats(wall1 - wall0, cpu1 - cpu0)
            for signum in late:  # to the previous handlers, now in place
                signal.raise_signal(signum)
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
        if self._recorder is not None:  # telemetry: the steps keep their dt for record()
            step = self._recording(step, subs)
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
