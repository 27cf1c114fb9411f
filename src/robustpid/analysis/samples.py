"""Settling and overshoot, sample by sample: the standard-library half of the analysis.

These definitions look at samples one by one (comparisons, no sums), so they need no numpy: the
demo, which runs on the standard library alone, scores its runs with them, and
:mod:`robustpid.analysis.response` builds its step metrics on the same core.

Conventions, here and in :mod:`robustpid.analysis.response`:

- ``t`` [s] is finite and strictly increasing; it need not be uniform. Every time returned is a
  sample's time minus a reference (the event, or the start of the window): no interpolation
  between samples, as :func:`control.step_info` does it.
- A trace's values may be NaN or infinite (a run that diverged); a NaN is never inside a band.
- **Band**: a sample is inside when ``|deviation| <= band`` (``inclusive=True``) or
  ``|deviation| < band`` (``inclusive=False``, the convention of :func:`control.step_info`).
- **Settling** with ``hold=None``: the first sample from which the trace stays inside the band
  to the end of its window (after the last exit). With ``hold`` [s]: the first sample of the
  first stretch of samples inside the band that lasts at least ``hold`` within the window (the
  first entry that holds). A trace inside from the window's first sample settles at that
  sample. **Never settling** is ``math.inf``: no such sample within the window (the last
  sample is outside, no stretch lasts ``hold``, or the window holds no sample).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

from robustpid import _validate

__all__ = [
    "HOLD_SLACK_S",
    "event_windows",
    "overshoot",
    "settling_after_events",
    "settling_time",
]

#: A stretch inside the band counts when it lasts at least ``hold`` less this [s], so the rounding
#: of a float time grid (``k * dt``) does not drop a stretch of exactly ``hold``.
HOLD_SLACK_S = 1e-9


def _floats(name: str, values: object) -> list[float]:
    # a one-dimensional sequence of real numbers (a list, a tuple, a numpy array) as floats
    if isinstance(values, (str, bytes)) or values is None:
        raise TypeError(f"{name} must be a sequence of real numbers, got {values!r}")
    tolist = getattr(values, "tolist", None)
    raw = tolist() if callable(tolist) else values
    if getattr(getattr(values, "dtype", None), "kind", "") == "f" and isinstance(raw, list):
        if raw and isinstance(raw[0], list):
            raise TypeError(f"{name}[0] must be a real number, got {raw[0]!r}")
        if not raw:
            raise ValueError(f"{name} must hold at least one sample, got none")
        return raw  # a one-dimensional float array: Python floats already
    if not isinstance(raw, (list, tuple)):
        try:
            raw = list(raw)  # type: ignore[arg-type]
        except TypeError:
            raise TypeError(f"{name} must be a sequence of real numbers, got {values!r}") from None
    out = [v if type(v) is float else _validate.real(f"{name}[{i}]", v) for i, v in enumerate(raw)]
    if not out:
        raise ValueError(f"{name} must hold at least one sample, got none")
    return out


def _times(t: object) -> list[float]:
    ts = _floats("t", t)
    if all(map(math.isfinite, ts)) and all(map(float.__lt__, ts, ts[1:])):
        return ts
    for i, v in enumerate(ts):
        if not math.isfinite(v):
            raise ValueError(f"t must be finite, got t[{i}] = {v!r}")
        if i and v <= ts[i - 1]:
            raise ValueError(
                f"t must be strictly increasing, got t[{i - 1}] = {ts[i - 1]!r}, t[{i}] = {v!r}"
            )
    raise AssertionError("unreachable")  # pragma: no cover


def _trace(name: str, values: object, n: int) -> list[float]:
    out = _floats(name, values)
    if len(out) != n:
        raise ValueError(f"{name} must have one value per time (len(t) = {n}), got {len(out)}")
    return out


def _optional_time(name: str, value: object) -> float | None:
    # None, or a time that is not NaN (an infinite bound is no bound)
    if value is None:
        return None
    v = _validate.real(name, value)
    if math.isnan(v):
        raise ValueError(f"{name} must be a time [s] or None, got {value!r}")
    return v


def _hold(value: object) -> float | None:
    return None if value is None else _validate.nonnegative("hold", value)


def _inside(deviation: list[float], band: float, inclusive: bool) -> list[bool]:
    # the one band test: NaN is never inside
    if inclusive:
        return [abs(d) <= band for d in deviation]
    return [abs(d) < band for d in deviation]


def _settle(
    ts: list[float],
    inside: list[bool],
    lo: int,
    hi: int,
    ref: float,
    hold: float | None,
    zero_if_inside: bool = False,
) -> float:
    # the settling time of samples lo .. hi - 1 from the reference time ref [s] (module docstring)
    if lo >= hi:
        return math.inf
    if hold is None:
        j = hi - 1
        while j >= lo and inside[j]:
            j -= 1
        if j < lo:
            return 0.0 if zero_if_inside else ts[lo] - ref
        return math.inf if j == hi - 1 else ts[j + 1] - ref
    need = hold - HOLD_SLACK_S
    start: float | None = None
    for i in range(lo, hi):
        if inside[i]:
            if start is None:
                start = ts[i]
            if ts[i] - start >= need:
                return start - ref
        else:
            start = None
    return math.inf


def _window(ts: list[float], start: float, stop: float, include_stop: bool) -> tuple[int, int]:
    # the indices of the samples with start <= t < stop (t <= stop if include_stop)
    lo = bisect.bisect_left(ts, start)
    hi = bisect.bisect_right(ts, stop) if include_stop else bisect.bisect_left(ts, stop)
    return lo, max(lo, hi)


def _events(events: object) -> list[float]:
    given = _validate.sequence("events", events)
    ev = [_validate.finite(f"events[{i}]", e) for i, e in enumerate(given)]
    for i in range(1, len(ev)):
        if ev[i] < ev[i - 1]:
            raise ValueError(f"events must be in increasing order, got {ev[i - 1]!r}, {ev[i]!r}")
    return ev


def _cuts(cuts: object) -> list[float]:
    out = []
    for i, c in enumerate(_validate.sequence("cuts", cuts)):
        v = _optional_time(f"cuts[{i}]", c)
        assert v is not None
        out.append(v)
    return out


def _segment_end(
    events: list[float], k: int, end: float | None, cuts: list[float], window: float | None
) -> float:
    # where the window of event k ends: the next event, the next cut after it, `end`, or
    # `window` seconds after it, whichever comes first
    e = events[k]
    stop = events[k + 1] if k + 1 < len(events) else math.inf
    if end is not None:
        stop = min(stop, end)
    later = [c for c in cuts if c > e]
    if later:
        stop = min(stop, *later)
    if window is not None:
        stop = min(stop, e + window)
    return stop


def event_windows(
    t: object,
    events: object,
    *,
    end: float | None = None,
    cuts: Sequence[float] = (),
    window: float | None = None,
    include_end: bool = True,
) -> list[tuple[int, int]]:
    """The samples that belong to each event: ``(first index, one past the last)``.

    Event ``k``'s window runs from its time to the first of: the next event, the next of
    ``cuts`` after it, ``end``, and ``window`` seconds after it; the sample at that end
    belongs to it when ``include_end``.

    Parameters
    ----------
    t : sequence of float
        Sample times [s], finite and strictly increasing.
    events : sequence of float
        Event times [s] (a setpoint step, a push), finite, in increasing order.
    end : float or None
        No window runs past this time [s]; ``None``: the end of the trace.
    cuts : sequence of float
        Times [s] at which a window ends early (an obstacle taking hold), no event's own.
    window : float or None
        Longest window [s] after an event, > 0; ``None``: no limit.
    include_end : bool
        Whether a sample exactly at a window's end belongs to it.
    """
    ts = _times(t)
    ev = _events(events)
    end_v = _optional_time("end", end)
    cut_v = _cuts(cuts)
    win = _validate.optional_positive("window", window)
    closed = _validate.flag("include_end", include_end)
    return [
        _window(ts, e, _segment_end(ev, k, end_v, cut_v, win), closed) for k, e in enumerate(ev)
    ]


def settling_after_events(
    t: object,
    error: object,
    events: object,
    *,
    band: float,
    hold: float | None = None,
    end: float | None = None,
    cuts: Sequence[float] = (),
    window: float | None = None,
    include_end: bool = True,
    inclusive: bool = True,
    zero_if_inside: bool = False,
) -> list[float]:
    """Per event: the time [s] from the event until the error settles within ``+-band``.

    Each event's window is that of :func:`event_windows`; within it, settling is the module's
    definition (after the last exit with ``hold=None``, the first entry that holds ``hold``
    seconds otherwise), measured from the event's time. ``math.inf`` where it never settles.

    Parameters
    ----------
    t : sequence of float
        Sample times [s], finite and strictly increasing (uniform or not).
    error : sequence of float
        The deviation from the reference at each sample (setpoint minus measurement, or
        measurement minus target), in its own units; NaN is never inside the band.
    events : sequence of float
        Event times [s], finite, in increasing order.
    band : float
        Half-width of the band [error units], > 0.
    hold : float or None
        How long [s] (>= 0) the error must stay inside; ``None``: to the end of the window.
    end : float or None
        No window runs past this time [s]; ``None``: the end of the trace.
    cuts : sequence of float
        Times [s] at which a window ends early.
    window : float or None
        Longest window [s] after an event, > 0; ``None``: no limit.
    include_end : bool
        Whether a sample exactly at a window's end belongs to it.
    inclusive : bool
        Whether a sample exactly on the band's edge is inside (``False``: as
        :func:`control.step_info`).
    zero_if_inside : bool
        With ``hold=None``: a window inside the band at every sample settles in 0 s (at the
        event) rather than at its first sample (the same when an event falls on a sample).

    Returns
    -------
    list of float
        One settling time per event [s], ``math.inf`` for one that never settles.
    """
    ts = _times(t)
    err = _trace("error", error, len(ts))
    ev = _events(events)
    band = _validate.positive("band", band)
    held = _hold(hold)
    end_v = _optional_time("end", end)
    cut_v = _cuts(cuts)
    win = _validate.optional_positive("window", window)
    closed = _validate.flag("include_end", include_end)
    inside = _inside(err, band, _validate.flag("inclusive", inclusive))
    zero = _validate.flag("zero_if_inside", zero_if_inside)
    out = []
    for k, e in enumerate(ev):
        lo, hi = _window(ts, e, _segment_end(ev, k, end_v, cut_v, win), closed)
        out.append(_settle(ts, inside, lo, hi, e, held, zero))
    return out


def settling_time(
    t: object,
    y: object,
    *,
    band: float,
    target: float = 0.0,
    start: float | None = None,
    stop: float | None = None,
    hold: float | None = None,
    inclusive: bool = True,
    include_stop: bool = False,
) -> float:
    """The time [s] from ``start`` until ``y`` settles within ``target +- band``.

    The module's definition over the samples with ``start <= t < stop`` (``t <= stop`` if
    ``include_stop``), measured from ``start``. ``math.inf`` if it never settles.

    Parameters
    ----------
    t : sequence of float
        Sample times [s], finite and strictly increasing (uniform or not).
    y : sequence of float
        The response [its units]; NaN is never inside the band.
    band : float
        Half-width of the band [units of ``y``], > 0.
    target : float
        Centre of the band [units of ``y``], finite.
    start : float or None
        Start of the window and reference of the time returned [s]; ``None``: the first
        sample's time.
    stop : float or None
        End of the window [s]; ``None``: the end of the trace.
    hold : float or None
        How long [s] (>= 0) ``y`` must stay inside; ``None``: to the end of the window.
    inclusive : bool
        Whether a sample exactly on the band's edge is inside.
    include_stop : bool
        Whether a sample exactly at ``stop`` belongs to the window.
    """
    ts = _times(t)
    ys = _trace("y", y, len(ts))
    band = _validate.positive("band", band)
    target = _validate.finite("target", target)
    t0 = ts[0] if start is None else _validate.finite("start", start)
    t1 = _optional_time("stop", stop)
    held = _hold(hold)
    inside = _inside([v - target for v in ys], band, _validate.flag("inclusive", inclusive))
    closed = _validate.flag("include_stop", include_stop)
    lo, hi = _window(ts, t0, math.inf if t1 is None else t1, closed)
    return _settle(ts, inside, lo, hi, t0, held)


def overshoot(
    t: object,
    y: object,
    target: float,
    *,
    initial: float = 0.0,
    start: float | None = None,
    stop: float | None = None,
) -> float:
    """How far ``y`` went past ``target`` in the step's direction [units of ``y``], >= 0.

    The step goes from ``initial`` towards ``target``; the overshoot is the largest
    ``y - target`` (``target - y`` for a downward step) over the samples with
    ``start <= t < stop``, and 0 if ``y`` never passed ``target``. NaN when ``target`` equals
    ``initial`` (no direction); a NaN sample is skipped.

    Parameters
    ----------
    t : sequence of float
        Sample times [s], finite and strictly increasing.
    y : sequence of float
        The response [its units].
    target : float
        Where the step goes [units of ``y``], finite.
    initial : float
        Where the step starts [units of ``y``], finite.
    start, stop : float or None
        The window [s]: from ``start`` (``None``: the first sample) to before ``stop``
        (``None``: the end).
    """
    ts = _times(t)
    ys = _trace("y", y, len(ts))
    target = _validate.finite("target", target)
    initial = _validate.finite("initial", initial)
    t0 = ts[0] if start is None else _validate.finite("start", start)
    t1 = _optional_time("stop", stop)
    lo, hi = _window(ts, t0, math.inf if t1 is None else t1, False)
    if target == initial:
        return math.nan
    if target > initial:
        past = [v - target for v in ys[lo:hi] if v == v]
    else:
        past = [target - v for v in ys[lo:hi] if v == v]
    return max(0.0, max(past)) if past else 0.0
