"""The Smith predictor: a PID for a loop whose dead time dominates, with a FOPDT model inside.

A process with a long dead time ``L`` limits any feedback controller: the PID sees what its
command did only ``L`` seconds later, so its gain must stay low. The Smith predictor runs a model
of the process beside the loop and feeds the PID what the model says the process output will be
once the delay has passed, corrected by how far the process strays from the model::

    feedback = model(u)  +  (measurement - model(u delayed by L))

With an exact model the correction is zero and the PID controls the delay-free model: the loop
behaves as the delay-free loop, delayed by ``L`` (:class:`SmithPredictor`). Load disturbances
and model error reach the PID through the correction, ``L`` late.

Standard library only (the core).
"""

from __future__ import annotations

import math
from collections import deque

from robustpid import _validate
from robustpid._law import FAULT_DT, FAULT_INPUT, FAULT_NONE, FAULT_OVERFLOW
from robustpid.pid import PID

__all__ = ["SmithPredictor"]

#: The most commands the delay line may hold (``ceil(delay / dt) + 2``).
MAX_HISTORY = 10_000_000


class SmithPredictor:
    r"""A PID (or PI) around a first-order-plus-dead-time model: the Smith predictor.

    The internal model is ``K e^{-L s} / (T s + 1)``: ``gain`` ``K``, ``time_constant`` ``T``
    and ``delay`` ``L``. Each :meth:`update`:

    1. advances the model over ``dt`` with the command of the previous update held (the exact
       zero-order-hold response of the first-order lag: ``x <- K u + (x - K u) exp(-dt / T)``),
       twice: once undelayed, once fed the commands of ``L`` seconds earlier (the delay line);
    2. gives the PID ``measurement + model - delayed model`` as its measurement, with ``dt``;
    3. stores the PID's command (the command applied until the next update).

    **The delay line** is a ring buffer of the commands with the time each took effect (the sum
    of the ``dt`` given), sized ``ceil(delay / dt) + 2`` for the ``dt`` given here. The delayed
    model is fed, over each step, exactly the commands that were applied ``delay`` seconds
    before it, split where they changed, so it is exact for a fixed ``dt`` whether or not
    ``delay`` is a whole number of steps (a fractional delay is not rounded), and equally exact
    for a changing ``dt`` as long as no step is shorter than the ``dt`` given here (the buffer
    then holds at least ``delay`` seconds of commands). Steps shorter than that (a faster or
    jittering loop: give the shortest period as ``dt``) can leave the buffer short of
    ``delay`` seconds: the oldest command kept stands in for the older ones, an error only while
    the commands of the missing stretch differed from it (and none at steady state).

    **At the start** (and after :meth:`reset`) the model is at steady state under
    ``initial_command``, as if it had been applied for ever: with the process at rest there and
    the PID starting from that command, no bump. The process output's own offset (its
    operating point) needs no model: it enters through the correction, constant.

    Parameters
    ----------
    pid : PID
        The controller. It sees the predicted measurement; its gains, limits and options are
        its own (an output limit limits the command the model is fed too). The Smith predictor
        calls its :meth:`~robustpid.PID.update` with the ``dt`` given; do not update it
        elsewhere.
    gain : float
        ``K`` [measurement units per command unit], finite and not 0 (negative for a process
        whose output falls as the command rises; the PID must then be reverse-acting).
    time_constant : float
        ``T`` [s], finite and > 0.
    delay : float
        ``L`` [s], finite and >= 0 (0: the predictor passes the measurement through).
    dt : float
        The loop period [s], finite and > 0: the shortest step the loop will take (it sizes
        the delay line; see above).
    initial_command : float or None
        The command the model takes as applied before the start [command units]; ``None``
        (default): the PID's ``starting_output``, or 0 without one.

    Attributes
    ----------
    fault_count : int
        Updates refused since construction or the last :meth:`reset` (the PID's own faults
        included).
    last_fault : str
        The cause of the last refused update (``FAULT_NONE`` if none).

    Notes
    -----
    **Bad samples** follow the PID's policy: a ``dt`` that is not finite and > 0 leaves every
    state untouched, counts a fault and returns the last command. A non-finite setpoint or
    measurement (with a good ``dt``) returns the last command too, leaves the PID untouched and
    counts a fault, but advances the model over ``dt``: the last command was applied for that
    time, and the model must stay in step with the process. A fault of the PID itself (e.g.
    an overflow) is counted here as well, with the PID's cause; the command it holds is what
    the model is fed.

    Examples
    --------
    >>> sp = SmithPredictor(PID(0.5, 0.5), gain=1.0, time_constant=1.0, delay=1.0, dt=0.01)
    >>> u = sp.update(setpoint=1.0, measurement=0.0, dt=0.01)
    >>> round(u, 3)
    0.505
    """

    __slots__ = (
        "_command",
        "_decay",
        "_decay_dt",
        "_delay",
        "_dt",
        "_gain",
        "_history",
        "_initial",
        "_initial_given",
        "_prediction",
        "_started",
        "_t",
        "_tau",
        "_x_delayed",
        "_x_now",
        "fault_count",
        "last_fault",
        "pid",
    )

    def __init__(
        self,
        pid: PID,
        gain: float,
        time_constant: float,
        delay: float,
        dt: float,
        *,
        initial_command: float | None = None,
    ) -> None:
        if not isinstance(pid, PID):
            raise TypeError(f"pid must be a PID, got {pid!r} ({type(pid).__name__})")
        self.pid = pid
        self._gain = _validate.finite("gain", gain)
        if self._gain == 0.0:
            raise ValueError("gain must not be 0 (a process the command does not move)")
        self._tau = _validate.positive("time_constant", time_constant)
        self._delay = _validate.nonnegative("delay", delay)
        self._dt = _validate.positive("dt", dt)
        size = math.ceil(self._delay / self._dt) + 2
        if size > MAX_HISTORY:
            raise ValueError(
                f"delay / dt = {self._delay / self._dt:.3g} steps is too long a delay line "
                f"(at most {MAX_HISTORY - 2}): delay={delay!r}, dt={dt!r}"
            )
        self._initial_given = initial_command is not None
        self._initial = (
            0.0 if initial_command is None else _validate.finite("initial_command", initial_command)
        )
        self._history: deque[tuple[float, float]] = deque(maxlen=size)
        self._decay_dt = -1.0
        self._decay = 0.0
        self.reset(pid=False)

    @property
    def gain(self) -> float:
        """The model's gain ``K`` [measurement units per command unit]."""
        return self._gain

    @property
    def time_constant(self) -> float:
        """The model's time constant ``T`` [s]."""
        return self._tau

    @property
    def delay(self) -> float:
        """The model's dead time ``L`` [s]."""
        return self._delay

    @property
    def dt(self) -> float:
        """The loop period the delay line is sized for [s]."""
        return self._dt

    @property
    def history_size(self) -> int:
        """How many commands the delay line holds: ``ceil(delay / dt) + 2``."""
        maxlen = self._history.maxlen
        assert maxlen is not None
        return maxlen

    @property
    def prediction(self) -> float:
        """What the PID saw as its measurement at the last update [measurement units]."""
        return self._prediction

    @property
    def model_output(self) -> float:
        """The undelayed model's output [measurement units] (deviation from the start's)."""
        return self._x_now

    @property
    def delayed_model_output(self) -> float:
        """The delayed model's output [measurement units]: the process as the model expects it."""
        return self._x_delayed

    @property
    def last_output(self) -> float:
        """The last command returned [command units]."""
        return self._command

    def reset(self, *, pid: bool = True) -> None:
        """Return the model to steady state under the initial command, clear the counts.

        Parameters
        ----------
        pid : bool
            Whether to reset the PID as well (default ``True``).
        """
        if _validate.flag("pid", pid):
            self.pid.reset()
        u0 = self._initial
        if not self._initial_given:
            start = self.pid.starting_output
            u0 = 0.0 if start is None else start
        self._command = u0
        self._x_now = self._x_delayed = self._gain * u0
        self._history.clear()
        self._history.append((-math.inf, u0))
        self._t = 0.0
        self._prediction = math.nan
        self._started = False
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def _fault(self, reason: str) -> float:
        self.fault_count += 1
        self.last_fault = reason
        return self._command

    def _advance(self, dt: float) -> bool:
        # the model over [t, t + dt]: False (and nothing changed) if it would not stay finite
        if dt != self._decay_dt:
            self._decay_dt = dt
            self._decay = math.exp(-dt / self._tau)
        k = self._gain
        target = k * self._command
        x_now = target + (self._x_now - target) * self._decay
        if self._delay == 0.0:
            if x_now - x_now != 0.0:
                return False
            self._x_now = self._x_delayed = x_now
            self._t += dt
            return True
        # the delayed model over [t - L, t + dt - L]: the commands of that window, in turn
        start = self._t - self._delay
        end = start + dt
        history = self._history
        while len(history) > 1 and history[1][0] <= start:
            history.popleft()  # superseded before the window opens: no longer needed
        x = self._x_delayed
        tau = self._tau
        at = start
        n = len(history)
        for i in range(n):
            until = history[i + 1][0] if i + 1 < n else math.inf
            if until <= at:
                continue
            stop = until if until < end else end
            target = k * history[i][1]
            x = target + (x - target) * math.exp(-(stop - at) / tau)
            at = stop
            if at >= end:
                break
        if x_now - x_now != 0.0 or x - x != 0.0:
            return False
        self._x_now = x_now
        self._x_delayed = x
        self._t += dt
        return True

    def update(self, setpoint: float, measurement: float, dt: float) -> float:
        """One step of the loop: advance the model, run the PID on the prediction.

        Parameters
        ----------
        setpoint : float
            The target [measurement units].
        measurement : float
            The process output [measurement units].
        dt : float
            Time since the previous update [s], finite and > 0 (see the class notes for a bad
            one).

        Returns
        -------
        float
            The command [command units].
        """
        if setpoint.__class__ is not float or measurement.__class__ is not float:
            setpoint = _validate.real("setpoint", setpoint)
            measurement = _validate.real("measurement", measurement)
        if dt.__class__ is not float:
            dt = _validate.real("dt", dt)
        if not (dt > 0.0) or dt - dt != 0.0:
            return self._fault(FAULT_DT)
        bad = setpoint - setpoint != 0.0 or measurement - measurement != 0.0
        if not self._started:
            if bad:
                return self._fault(FAULT_INPUT)
            self._started = True  # the model's clock starts at this update
        elif not self._advance(dt):
            return self._fault(FAULT_OVERFLOW)
        elif bad:
            return self._fault(FAULT_INPUT)
        prediction = measurement + (self._x_now - self._x_delayed)
        faults = self.pid.fault_count
        command = self.pid.update(setpoint, prediction, dt)
        self._prediction = prediction
        if self.pid.fault_count != faults:
            self.fault_count += 1
            self.last_fault = self.pid.last_fault
        if command != self._command:
            self._command = command
            self._history.append((self._t, command))
        return command

    def __repr__(self) -> str:
        return (
            f"SmithPredictor({self.pid!r}, gain={self._gain!r}, "
            f"time_constant={self._tau!r}, delay={self._delay!r}, dt={self._dt!r})"
        )
