"""The recorder: per tick per loop, one append to a bounded buffer; a thread writes the file.

A control loop calls :meth:`LoopChannel.record` (or :meth:`Recorder.record`) after each
``PID.update``; the call reads the PID's :attr:`~robustpid.PID.components` and fault counter and
appends one tuple to a ``collections.deque`` with a maximum length: no lock, no I/O, no wait.
A background thread (started with the recorder, on the normal scheduler) takes the ticks out in
small batches, has the writer encode and write them, and flushes the file every ``flush_s``
seconds, so that a killed process leaves a file readable up to its last flush.

**When the writer falls behind** (a disk that stalls, a machine too busy for the thread), the
buffer fills and the **oldest** ticks not yet written are dropped, counted in
:attr:`Recorder.dropped`. Dropping the oldest is what a bounded ``deque`` does in its append,
atomically and without a branch in the tick, and it keeps the latest ticks: those that show the
state the loop is in now, and, when the run ends cleanly, the moments before its end (a
failsafe, a landing), which are the ones looked at. The file then has a gap in time where the
ticks were dropped (a reader's gap report shows it) and the count in its
``"robustpid.recorder"`` metadata (MCAP).

Standard library only (the MCAP writer imports ``mcap`` when it is built).
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import inspect
import math
import os
import threading
import time
import weakref
from collections.abc import Mapping
from typing import Any

from robustpid import _validate
from robustpid.cascade import Cascade
from robustpid.pid import PID
from robustpid.telemetry.schema import check_loop_name
from robustpid.telemetry.writers import TelemetryWriter, open_writer

__all__ = [
    "DEFAULT_CAPACITY",
    "DEFAULT_FLUSH_S",
    "WHEN_FULL",
    "CascadeChannel",
    "LoopChannel",
    "Recorder",
    "pid_settings",
]

#: Ticks the buffer holds by default (all loops together): 16 s of one loop at 1 kHz, about
#: 5 MB.
DEFAULT_CAPACITY = 16_384
#: Seconds between two flushes of the file by default: what a killed process loses at most
#: (plus the ticks still in the buffer).
DEFAULT_FLUSH_S = 0.5
#: What a full buffer does (``Recorder(when_full=...)``): drop the oldest unwritten tick (a
#: real-time loop: the tick never waits), or make the recording call wait for the writer (a
#: simulation, which has no deadline and must lose nothing).
WHEN_FULL: tuple[str, ...] = ("drop_oldest", "wait")
_WAIT_S = 0.001  # [s] with when_full="wait": the poll of a recording call waiting for room
_POLL_S = 0.02  # [s] the thread wakes this often to take the ticks out
#: The recorders not closed yet: closed at the interpreter's exit, so that a program that forgets
#: to close one still leaves a finished file (a killed one leaves the file up to its last flush).
_OPEN: weakref.WeakSet[Recorder] = weakref.WeakSet()
_SLICE_S = 100e-6  # [s] the writer's thread lets go of the GIL after this much writing


def pid_settings(pid: PID) -> dict[str, Any]:
    """A PID's gains, limits and options as JSON data, for a run's configuration.

    Every constructor argument whose value is a number, a string, a bool, ``None`` or a tuple
    of those (a callable, such as the clock or an error map, is named by its ``repr``).

    Parameters
    ----------
    pid : PID
        The controller.
    """
    if not isinstance(pid, PID):
        raise TypeError(f"pid must be a robustpid.PID, got {pid!r} ({type(pid).__name__})")
    out: dict[str, Any] = {}
    for name in inspect.signature(PID).parameters:
        value = getattr(pid, name, None)
        if isinstance(value, tuple):
            value = list(value)
        if callable(value):
            value = repr(value)
        if isinstance(value, float) and not math.isfinite(value):
            value = None
        out[name] = value
    return out


class LoopChannel:
    """One loop of a :class:`Recorder`: a name and its PID, one :meth:`LoopChannel.record` a tick.

    Made by :meth:`Recorder.loop`.

    Parameters
    ----------
    name : str
        The loop's name (checked by :meth:`Recorder.loop`).
    pid : PID
        Its controller.
    index : int
        Its number in the recorder (the ticks in the buffer carry it).
    append : callable
        The buffer's ``append``.

    Attributes
    ----------
    name : str
        The loop's name (its MCAP topic is ``/robustpid/<name>``).
    pid : PID
        Its controller.
    count : int
        Ticks recorded (written or dropped).
    """

    __slots__ = ("_append", "_faults", "_index", "count", "name", "pid")

    def __init__(self, name: str, pid: PID, index: int, append: Any) -> None:
        self.name = name
        self.pid = pid
        self._index = index
        self._append = append
        self._faults = pid.fault_count
        self.count = 0

    def record(self, t_s: float, setpoint: float, measurement: float, dt_s: float) -> None:
        """Record the tick the PID has just run.

        Cheap and never blocking: it reads the PID's terms, flags and fault counter and appends
        them to the buffer; the values are not checked here (a value that is not a finite number
        is written as null). ``fault`` is the PID's ``last_fault`` when its fault counter moved
        since the previous record, else ``""``.

        Parameters
        ----------
        t_s : float
            Time of the tick [s].
        setpoint : float
            The setpoint given to the update.
        measurement : float
            The measurement given to the update.
        dt_s : float
            The interval given to the update [s].
        """
        pid = self.pid
        faults = pid.fault_count
        if faults == self._faults:
            self._append(
                (self._index, t_s, dt_s, setpoint, measurement, pid.components, "", faults)
            )
        else:
            self._faults = faults
            self._append(
                (
                    self._index,
                    t_s,
                    dt_s,
                    setpoint,
                    measurement,
                    pid.components,
                    pid.last_fault,
                    faults,
                )
            )
        self.count += 1

    def __repr__(self) -> str:
        return f"LoopChannel({self.name!r}, count={self.count})"


class CascadeChannel:
    """Every level of a :class:`~robustpid.Cascade` as its own loop, recorded at its own rate.

    Made by :meth:`Recorder.cascade`. Call :meth:`record` after each ``cascade.update``: the
    levels that ran on that tick are recorded, each with the interval its PID was given (the
    sum of the fast ``dt`` since its previous tick, as the cascade sums it), its setpoint and
    measurement as the level holds them (before the negation of a reverse level) and its
    PID's terms. A tick the cascade refused (a bad ``dt``) records nothing.

    Attributes
    ----------
    loops : tuple of LoopChannel
        One per level, outermost first, named ``<prefix>.<level>`` (or ``<level>``).

    Parameters
    ----------
    cascade : Cascade
        The chain.
    loops : tuple of LoopChannel
        Its levels' channels.
    after_update : bool
        See :meth:`Recorder.cascade`.
    """

    __slots__ = ("_cascade", "_dt_fast", "_faults", "_levels", "_sums", "_ticks", "loops")

    def __init__(
        self, cascade: Cascade, loops: tuple[LoopChannel, ...], *, after_update: bool = False
    ) -> None:
        self._cascade = cascade
        self.loops = loops
        self._levels = tuple(cascade.levels)
        self._sums = [0.0] * len(loops)
        self._ticks = [lv.ticks for lv in self._levels]
        if after_update:
            # made just after an update that is to be recorded: the levels that ran in it are
            # not seen yet. The fastest level runs on every accepted tick, so its count is the
            # cascade's, and a level ran on the tick whose index is a multiple of its divider.
            n = max(lv.ticks for lv in self._levels if lv.divider == 1)
            for k, lv in enumerate(self._levels):
                if n > 0 and (n - 1) % lv.divider == 0:
                    self._ticks[k] -= 1
        self._faults = cascade.fault_count
        self._dt_fast = 1.0 / cascade.rate_hz

    def record(self, t_s: float, dt_s: float | None = None) -> None:
        """Record the levels that ran on the cascade's last tick.

        Parameters
        ----------
        t_s : float
            Time of the tick [s].
        dt_s : float or None
            The ``dt`` given to ``cascade.update`` [s] (``None``: the nominal fast period, as
            the cascade takes it).
        """
        cascade = self._cascade
        if cascade.fault_count != self._faults:  # a refused tick: no level ran
            self._faults = cascade.fault_count
            return
        step = self._dt_fast if dt_s is None else dt_s
        sums = self._sums
        ticks = self._ticks
        for k, lv in enumerate(self._levels):
            total = sums[k] + step
            if lv.ticks != ticks[k]:
                ticks[k] = lv.ticks
                self.loops[k].record(t_s, lv.setpoint, lv.measurement, total)
                total = 0.0
            sums[k] = total

    def __repr__(self) -> str:
        return f"CascadeChannel({[ch.name for ch in self.loops]!r})"


class Recorder:
    """Record control loops to a telemetry file without making a tick wait on I/O.

    Parameters
    ----------
    writer : TelemetryWriter, str or os.PathLike
        A :class:`~robustpid.telemetry.McapWriter` or :class:`~robustpid.telemetry.CsvWriter`,
        or a file path whose suffix names the format (``.mcap`` or ``.csv``). The recorder
        owns it from now on: :meth:`close` closes it.
    config : mapping or None
        The run's configuration (gains, limits, rig, ...), with a path only (a writer carries
        its own). The settings of each loop declared before the first tick is written are
        added under ``"loops"`` (see :meth:`loop`).
    capacity : int
        Ticks the buffer holds (all loops together), 16 to 10^7; past it the oldest unwritten
        ticks are dropped and counted (see the module's notes for why the oldest).
    when_full : {"drop_oldest", "wait"}
        What a full buffer does: ``"drop_oldest"`` (the default, for a real-time loop: the
        recording call never waits, the oldest unwritten tick is dropped and counted) or
        ``"wait"`` (for a simulation or any run without deadlines: the recording call waits
        until the writer has emptied half the buffer, and nothing is lost).
    flush_s : float
        Seconds between two flushes of the file, 0.01 to 3600: what a killed process loses at
        most, besides the ticks still in the buffer.

    Raises
    ------
    TypeError, ValueError
        For a writer that is neither a writer nor a path, a path with another suffix, a config
        that is not JSON data or given with a writer, or a capacity or flush interval out of
        range.

    Examples
    --------
    >>> import os, tempfile
    >>> from robustpid import PID
    >>> from robustpid.telemetry import Recorder
    >>> pid = PID(2.0, 1.0, output_limits=(-1.0, 1.0))
    >>> path = os.path.join(tempfile.mkdtemp(), "run.csv")
    >>> with Recorder(path, config={"rig": "bench"}) as rec:
    ...     loop = rec.loop("speed", pid)
    ...     for k in range(100):
    ...         u = pid.update(1.0, 0.0, 0.001)
    ...         loop.record(k * 0.001, 1.0, 0.0, 0.001)
    >>> rec.written, rec.dropped
    (100, 0)
    """

    def __init__(
        self,
        writer: TelemetryWriter | str | os.PathLike[str],
        *,
        config: Mapping[str, Any] | None = None,
        capacity: int = DEFAULT_CAPACITY,
        flush_s: float = DEFAULT_FLUSH_S,
        when_full: str = "drop_oldest",
    ) -> None:
        self.capacity = _validate.integer("capacity", capacity, minimum=16, maximum=10**7)
        self.flush_s = _validate.positive("flush_s [s]", flush_s)
        self.when_full = _validate.choice("when_full", when_full, WHEN_FULL)
        if not 0.01 <= self.flush_s <= 3600.0:
            raise ValueError(f"flush_s [s] must be in [0.01, 3600], got {flush_s!r}")
        if isinstance(writer, TelemetryWriter):
            if config is not None:
                raise ValueError(
                    "config goes to the writer when the recorder is given one: "
                    f"{type(writer).__name__}(path, config=...)"
                )
            if writer.closed:
                raise ValueError(f"{writer!r} is closed")
            self.writer = writer
        elif isinstance(writer, (str, os.PathLike)):
            self.writer = open_writer(writer, config=config)
        else:
            raise TypeError(
                "writer must be a McapWriter, a CsvWriter or a file path (.mcap or .csv), got "
                f"{writer!r} ({type(writer).__name__})"
            )
        self._buffer: collections.deque[tuple[Any, ...]] = collections.deque(maxlen=self.capacity)
        self._append: Any = self._buffer.append if self.when_full == "drop_oldest" else self._wait
        self._loops: dict[str, LoopChannel] = {}
        self._names: list[str] = []
        self._cascades: dict[int, CascadeChannel] = {}
        self._declare = threading.Lock()  # declaring loops (never taken by a tick)
        self._io = threading.Lock()  # the writer's calls: the thread's, flush()'s, close()'s
        self._written = 0
        self._discarded = 0  # taken out but not written, after a writer error
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="robustpid-telemetry", daemon=True)
        self._thread.start()
        _OPEN.add(self)

    # ------------------------------------------------------------------ loops

    def loop(self, name: str, pid: PID) -> LoopChannel:
        """The channel of the loop ``name``, made on the first call (declare loops up front).

        A loop declared before the first tick is written has its PID's settings
        (:func:`pid_settings`) in the file's configuration under ``"loops"``; a later one is
        recorded all the same, without them.

        Parameters
        ----------
        name : str
            Letters, digits, ``_`` and ``.`` (``roll_rate``, ``altitude.velocity``).
        pid : PID
            The loop's controller.

        Raises
        ------
        TypeError
            If ``pid`` is not a :class:`~robustpid.PID` or ``name`` not a string.
        ValueError
            If ``name`` is not a loop's name, or is already the loop of another PID.
        """
        channel = self._loops.get(name)
        if channel is not None:
            if channel.pid is not pid:
                raise ValueError(f"loop {name!r} already records another PID")
            return channel
        check_loop_name(name)
        if not isinstance(pid, PID):
            raise TypeError(f"pid must be a robustpid.PID, got {pid!r} ({type(pid).__name__})")
        with self._declare:
            channel = self._loops.get(name)
            if channel is None:
                channel = LoopChannel(name, pid, len(self._names), self._append)
                self._names.append(name)
                self._loops[name] = channel
                loops = {n: pid_settings(ch.pid) for n, ch in self._loops.items()}
                self.writer.update_config("loops", loops)
        return channel

    def cascade(
        self, cascade: Cascade, prefix: str = "", *, after_update: bool = False
    ) -> CascadeChannel:
        """A channel for a cascade: each level its own loop, ``<prefix>.<level name>``.

        Each call makes a new channel, which follows the cascade from its state now (make it
        after a ``reset``, before the run's first tick); the levels' loops are those of
        :meth:`loop`, made on the first call.

        Parameters
        ----------
        cascade : Cascade
            The chain.
        prefix : str
            The loops' common prefix (``"altitude"`` gives ``altitude.velocity``), or ``""``
            for the levels' names alone.
        after_update : bool
            Whether the cascade's last update is still to be recorded by the channel's first
            :meth:`~CascadeChannel.record` (``False``: the channel is made before the update).

        Raises
        ------
        TypeError, ValueError
            If ``cascade`` is not a :class:`~robustpid.Cascade`, or a name is not a loop's name.
        """
        if not isinstance(cascade, Cascade):
            raise TypeError(
                f"cascade must be a robustpid.Cascade, got {cascade!r} ({type(cascade).__name__})"
            )
        if not isinstance(prefix, str):
            raise TypeError(f"prefix must be a str, got {prefix!r} ({type(prefix).__name__})")
        loops = tuple(
            self.loop(f"{prefix}.{lv.name}" if prefix else lv.name, lv.pid) for lv in cascade.levels
        )
        after = _validate.flag("after_update", after_update)
        channel = self._cascades[id(cascade)] = CascadeChannel(cascade, loops, after_update=after)
        return channel

    def record(
        self, loop: str, t_s: float, pid: PID, setpoint: float, measurement: float, dt_s: float
    ) -> None:
        """Record one tick of the loop ``loop``: :meth:`loop` then :meth:`LoopChannel.record`.

        Parameters
        ----------
        loop : str
            The loop's name.
        t_s : float
            Time of the tick [s].
        pid : PID
            The loop's controller, after its update.
        setpoint : float
            The setpoint given to the update.
        measurement : float
            The measurement given to the update.
        dt_s : float
            The interval given to the update [s].
        """
        channel = self._loops.get(loop)
        if channel is None or channel.pid is not pid:
            channel = self.loop(loop, pid)
        channel.record(t_s, setpoint, measurement, dt_s)

    def record_cascade(
        self, t_s: float, cascade: Cascade, dt_s: float | None = None, *, prefix: str = ""
    ) -> None:
        """Record the levels of ``cascade`` that ran on its last tick (see :meth:`cascade`).

        The first call for a cascade makes its channel and records the levels that ran in
        the update just made (call it after every update from the first one: a channel made
        in the middle of a run gives a slower level a short first interval).

        Parameters
        ----------
        t_s : float
            Time of the tick [s].
        cascade : Cascade
            The chain, after its update.
        dt_s : float or None
            The ``dt`` given to ``cascade.update`` [s].
        prefix : str
            The loops' common prefix (used when the cascade is first seen).
        """
        channel = self._cascades.get(id(cascade))
        if channel is None:
            channel = self.cascade(cascade, prefix, after_update=True)
        channel.record(t_s, dt_s)

    # ------------------------------------------------------------------ figures

    @property
    def loops(self) -> tuple[str, ...]:
        """The names of the loops declared, in order."""
        return tuple(self._names)

    @property
    def recorded(self) -> int:
        """Ticks recorded, all loops together (written, waiting or dropped)."""
        return sum(ch.count for ch in list(self._loops.values()))

    @property
    def written(self) -> int:
        """Ticks handed to the writer."""
        return self._written

    @property
    def pending(self) -> int:
        """Ticks in the buffer, not yet written."""
        return len(self._buffer)

    @property
    def dropped(self) -> int:
        """Ticks that will never be written: pushed out of a full buffer, or after an error.

        Exact once the recorder is closed; while it runs, a snapshot of moving counters.
        """
        return max(0, self.recorded - self._written - len(self._buffer))

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed

    # ------------------------------------------------------------------ the thread

    def _wait(self, item: tuple[Any, ...]) -> None:
        # when_full="wait": a full buffer makes the caller sleep (the writer's thread then has
        # the interpreter) until half of it is written
        buf = self._buffer
        if len(buf) >= self.capacity:
            half = self.capacity // 2
            while len(buf) > half and self.error is None and self._thread.is_alive():
                time.sleep(_WAIT_S)
        buf.append(item)

    def _drain(self) -> None:
        # the ticks buffered when it starts (a loop that records faster than the writer
        # writes cannot keep it here: the thread goes back to look at its stop flag)
        buf = self._buffer
        take = buf.popleft
        names = self._names
        write = self.writer.write
        clock = time.perf_counter
        left = len(buf)
        while left > 0 and buf:
            if self.error is not None:  # nothing is written any more: empty the buffer
                n = len(buf)
                for _ in range(n):
                    take()
                self._discarded += n
                return
            done = 0
            with self._io:
                end = clock() + _SLICE_S
                try:
                    while left > 0 and buf:
                        index, t, dt, sp, m, c, fault, faults = take()
                        left -= 1
                        tick = (t, dt, sp, m, c[0], c[1], c[2], c[3], c[4], c[5] != 0, c[6])
                        write(names[index], (*tick, fault, faults))
                        done += 1
                        if clock() >= end:
                            break
                except Exception as exc:  # a full disk, a closed file: stop writing, count
                    self.error = exc
            self._written += done
            time.sleep(0)  # a control thread waiting for the GIL takes it here

    def _run(self) -> None:
        next_flush = time.monotonic() + self.flush_s
        while not self._stop.wait(_POLL_S):
            self._drain()
            now = time.monotonic()
            if now >= next_flush and self.error is None and self._written:
                with self._io:
                    try:
                        self.writer.flush()
                    except Exception as exc:
                        self.error = exc
                next_flush = now + self.flush_s

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until the ticks recorded so far are written and flushed (not from a tick).

        Parameters
        ----------
        timeout_s : float
            The longest wait [s].

        Returns
        -------
        bool
            Whether the ticks recorded before the call have left the buffer and the file is
            flushed (``False`` on a timeout or after an error); ticks pushed out of a full
            buffer count as gone (see :attr:`dropped`).
        """
        timeout = _validate.positive("timeout_s [s]", timeout_s)
        end = time.monotonic() + timeout
        target = self.recorded
        buf = self._buffer

        def out() -> int:  # ticks that have left the buffer: written, pushed out or discarded
            return self.recorded - len(buf)

        while out() < target and time.monotonic() < end and self._thread.is_alive():
            time.sleep(_POLL_S / 4)
        if out() < target or self.error is not None:
            return False
        with self._io:
            try:
                self.writer.flush()
            except Exception as exc:
                self.error = exc
                return False
        return True

    def close(self) -> None:
        """Write what is buffered, finish and close the file; again: nothing.

        Raises
        ------
        OSError
            If writing the file failed during the run (the ticks from then on are counted as
            dropped); the file is closed all the same.
        """
        if self._closed:
            return
        self._closed = True
        _OPEN.discard(self)
        self._stop.set()
        self._thread.join()
        self._drain()
        summary = {
            "recorded": self.recorded,
            "written": self._written,
            "dropped": self.dropped,
            "capacity": self.capacity,
        }
        try:
            self.writer.close(summary)
        except Exception as exc:
            if self.error is None:
                self.error = exc
        if self.error is not None:
            raise OSError(
                f"telemetry to {self.writer.path!r} failed: {type(self.error).__name__}: "
                f"{self.error} ({self.dropped} ticks dropped)"
            ) from self.error

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"Recorder({self.writer!r}, loops={list(self._names)!r}, recorded={self.recorded}, "
            f"dropped={self.dropped})"
        )


@atexit.register
def _close_open_recorders() -> None:
    # at the interpreter's exit: finish the files of the recorders nobody closed
    for rec in list(_OPEN):
        with contextlib.suppress(Exception):
            rec.close()
