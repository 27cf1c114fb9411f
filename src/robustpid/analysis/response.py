"""Step metrics, disturbance metrics, integral errors, tracking error and oscillations (numpy).

The conventions (time, bands, settling, never settling) are those of
:mod:`robustpid.analysis.samples`, whose settling core the step and disturbance metrics use.
Beyond them:

- **Normalised response**: ``yn = (y - initial) / step``; the rise limits and the settling band
  of :func:`step_metrics` are fractions of the step, compared on ``yn``.
- **Undefined** figures are ``math.nan``: a step of 0, or a window with a NaN or infinite
  sample (a run that diverged). Figures that did not happen within the trace (never rose,
  never settled) are ``math.inf``. ``to_dict()`` writes both as ``None`` with the reason.
- **Sums** (IAE, ISE, ITAE, RMS, means) propagate a NaN or an infinity, as IEEE arithmetic does.

Against :func:`control.step_info` on the same samples, with ``initial=0``, ``step`` its steady
state value, ``rise_limits=RiseTimeLimits``, ``settling_band=SettlingTimeThreshold`` and
``inclusive=False``, the rise time, settling time, overshoot, peak and peak time agree (to the
sample; ``tests/test_analysis.py``). The definitions differ where step_info's has no answer or
another reference: a response that never settles is ``inf`` here and NaN there; one that never
reaches a rise limit is ``inf`` here and an ``IndexError`` there; step_info's ``Peak`` is the
largest ``|y|`` (for a non-minimum-phase response whose undershoot is deeper than its peak, the
undershoot), here the sample farthest in the step's direction; step_info's times are absolute,
here they are measured from ``start`` (the same for a trace starting at 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from robustpid import _validate
from robustpid.analysis.samples import (
    HOLD_SLACK_S,
    _cuts,
    _events,
    _hold,
    _optional_time,
    _segment_end,
    _settle,
    overshoot,
)

__all__ = [
    "DisturbanceMetrics",
    "IntegralErrors",
    "StepMetrics",
    "TrackingError",
    "disturbance_metrics",
    "final_value",
    "first_hold_after_events",
    "integral_errors",
    "oscillation_count",
    "overshoot_after_events",
    "step_metrics",
    "tracking_error",
]


def _array(name: str, values: object, ndim: tuple[int, ...] = (1,)) -> np.ndarray:
    # a real-valued array of one of `ndim` dimensions with at least one sample; values as given
    if isinstance(values, (str, bytes)) or values is None:
        raise TypeError(f"{name} must be an array of real numbers, got {values!r}")
    try:
        raw = np.asarray(values)
    except (TypeError, ValueError):  # ragged
        raise TypeError(f"{name} must be an array of real numbers, got {values!r}") from None
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name} must hold real numbers, got an array of {raw.dtype}")
    if raw.ndim not in ndim:
        shape = " or ".join(f"{d}-D" for d in ndim)
        raise ValueError(f"{name} must be {shape}, got shape {raw.shape}")
    if raw.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one sample, got none")
    return raw.astype(float, copy=False)


def _time_array(t: object) -> np.ndarray:
    ta = _array("t", t)
    # the common case in two passes with no index arrays; the first offender only on failure
    if not np.isfinite(ta).all():
        bad = np.flatnonzero(~np.isfinite(ta))
        raise ValueError(f"t must be finite, got t[{bad[0]}] = {ta[bad[0]]!r}")
    if (ta[1:] <= ta[:-1]).any():
        i = int(np.flatnonzero(ta[1:] <= ta[:-1])[0])
        raise ValueError(
            f"t must be strictly increasing, got t[{i}] = {ta[i]!r}, t[{i + 1}] = {ta[i + 1]!r}"
        )
    return ta


def _same_length(name: str, values: np.ndarray, n: int) -> np.ndarray:
    if values.shape[0] != n:
        raise ValueError(
            f"{name} must have one value per time (len(t) = {n}), got {values.shape[0]}"
        )
    return values


def _indices(ta: np.ndarray, start: float, stop: float, closed: bool) -> tuple[int, int]:
    # the samples of a window of a strictly increasing time array, by bisection: start <= t <
    # stop (t <= stop when closed), as robustpid.analysis.samples' windows
    lo = int(np.searchsorted(ta, start, side="left"))
    hi = int(np.searchsorted(ta, stop, side="right" if closed else "left"))
    return lo, max(lo, hi)


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def final_value(y: object, *, tail: float = 0.05) -> float:
    """The mean of the last ``tail`` of the samples: where a response ended up.

    Parameters
    ----------
    y : array_like
        The samples, one-dimensional.
    tail : float
        Share of the samples, in ``(0, 1]``: the last ``floor(len(y) * tail)`` samples, at least
        one (``tail`` is read as the nearest fraction with a denominator up to 10**6, so
        ``0.05`` takes exactly every twentieth: ``len(y) // 20``).
    """
    ya = _array("y", y)
    share = Fraction(_validate.fraction("tail", tail)).limit_denominator(10**6)
    n_tail = max(1, len(ya) * share.numerator // share.denominator)
    with np.errstate(all="ignore"):
        return float(np.mean(ya[-n_tail:]))


@dataclass(frozen=True)
class StepMetrics:
    """The figures of a step response (see :func:`step_metrics`).

    Attributes
    ----------
    rise_time : float
        From the first sample at ``rise_limits[0]`` of the step to the first at
        ``rise_limits[1]`` [s]; ``inf`` if either is never reached.
    peak : float
        The sample farthest in the step's direction (largest ``yn``) [units of ``y``].
    peak_time : float
        Its time, the first if several, from ``start`` [s].
    overshoot : float
        How far the response went past ``initial + step`` [units of ``y``], >= 0.
    overshoot_pct : float
        ``max(0, max(yn) - 1)`` [% of the step].
    undershoot : float
        How far it went the other way, below ``initial`` for an upward step [units of ``y``].
    undershoot_pct : float
        ``max(0, -min(yn))`` [% of the step].
    settling_time : float
        Until the response settles within ``settling_band`` of the step around
        ``initial + step`` [s from ``start``]; ``inf`` if it never does.
    final_value : float
        Mean of the last ``tail`` of the window's samples [units of ``y``].
    steady_state_error : float
        ``initial + step - final_value`` [units of ``y``].
    step : float
        The step's size used [units of ``y``].
    initial : float
        The value before the step [units of ``y``].
    rise_limits : tuple of float
        The rise time's limits (fractions of the step).
    settling_band : float
        The settling band's half-width (a fraction of the step).
    settling_hold : float or None
        How long the response had to stay in the band [s]; ``None``: to the end.
    """

    rise_time: float
    peak: float
    peak_time: float
    overshoot: float
    overshoot_pct: float
    undershoot: float
    undershoot_pct: float
    settling_time: float
    final_value: float
    steady_state_error: float
    step: float
    initial: float
    rise_limits: tuple[float, float] = (0.1, 0.9)
    settling_band: float = 0.02
    settling_hold: float | None = None

    def reasons(self) -> dict[str, str]:
        """Why each figure that is not finite does not exist, by its key in :meth:`to_dict`."""
        out = {}
        lo, hi = self.rise_limits
        undefined = "undefined: the step is 0 or the response is not finite"
        for key, value, never in (
            ("rise_time_s", self.rise_time, f"the response never reached {100 * hi:g} % "
             f"(or {100 * lo:g} %) of the step"),
            ("settling_time_s", self.settling_time, "the response did not settle within "
             f"{100 * self.settling_band:g} % of the step by the end of the trace"),
            ("peak", self.peak, ""),
            ("peak_time_s", self.peak_time, ""),
            ("overshoot", self.overshoot, ""),
            ("overshoot_pct", self.overshoot_pct, ""),
            ("undershoot", self.undershoot, ""),
            ("undershoot_pct", self.undershoot_pct, ""),
            ("final_value", self.final_value, ""),
            ("steady_state_error", self.steady_state_error, ""),
        ):  # fmt: skip
            if not math.isfinite(value):
                out[key] = never if (never and math.isinf(value)) else undefined
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON: ``None`` for a figure that is not finite, and ``"reasons"``."""
        out: dict[str, Any] = {
            "rise_time_s": _finite_or_none(self.rise_time),
            "peak": _finite_or_none(self.peak),
            "peak_time_s": _finite_or_none(self.peak_time),
            "overshoot": _finite_or_none(self.overshoot),
            "overshoot_pct": _finite_or_none(self.overshoot_pct),
            "undershoot": _finite_or_none(self.undershoot),
            "undershoot_pct": _finite_or_none(self.undershoot_pct),
            "settling_time_s": _finite_or_none(self.settling_time),
            "final_value": _finite_or_none(self.final_value),
            "steady_state_error": _finite_or_none(self.steady_state_error),
        }
        reasons = self.reasons()
        if reasons:
            out["reasons"] = reasons
        return out


def _window_mask(ta: np.ndarray, start: float | None, stop: float | None) -> np.ndarray | None:
    # the samples with start <= t < stop; None for all of them
    if start is None and stop is None:
        return None
    sel = np.ones(len(ta), dtype=bool)
    if start is not None:
        sel &= ta >= start
    if stop is not None:
        sel &= ta < stop
    return sel


def step_metrics(
    t: object,
    y: object,
    *,
    step: float | None = None,
    initial: float = 0.0,
    start: float | None = None,
    stop: float | None = None,
    rise_limits: tuple[float, float] = (0.1, 0.9),
    settling_band: float = 0.02,
    settling_hold: float | None = None,
    inclusive: bool = True,
    tail: float = 0.05,
) -> StepMetrics:
    """Rise time, peak, overshoot, undershoot, settling time and final value of a step response.

    Over the samples with ``start <= t < stop``: the response to a step from ``initial`` by
    ``step``, normalised as ``yn = (y - initial) / step`` (so a downward step is read the same
    way). Times are sample times, measured from ``start``. A step of 0 or a window with a
    sample that is not finite gives NaN for every normalised figure (the final value and the
    steady-state error are still computed); a limit never reached or a band never kept gives
    ``inf``. See the module docstring for how this compares with :func:`control.step_info`.

    Parameters
    ----------
    t : array_like
        Sample times [s], finite and strictly increasing (uniform or not).
    y : array_like
        The response, one value per time [its units].
    step : float or None
        Size of the step [units of ``y``]; ``None``: the window's last sample minus ``initial``
        (the final value, as :func:`control.step_info` takes it from data).
    initial : float
        The value before the step [units of ``y``], finite.
    start : float or None
        When the step happens [s]: the window's start and the times' reference; ``None``: the
        first sample.
    stop : float or None
        End of the window [s], exclusive; ``None``: the end of the trace.
    rise_limits : tuple of float
        ``(low, high)`` fractions of the step, ``0 <= low < high``: the rise time runs from the
        first sample at or above ``low`` to the first at or above ``high``.
    settling_band : float
        Half-width of the settling band, a fraction of the step, > 0.
    settling_hold : float or None
        How long [s] (>= 0) the response must stay inside the band; ``None``: to the end.
    inclusive : bool
        Whether a sample exactly on the band's edge is inside (``False``: as
        :func:`control.step_info`).
    tail : float
        Share of the window's last samples whose mean is the final value, in ``(0, 1]``.

    Returns
    -------
    StepMetrics
        The figures.

    Raises
    ------
    TypeError, ValueError
        For a bad argument, or a window without samples.
    """
    ta = _time_array(t)
    ya = _same_length("y", _array("y", y), len(ta))
    initial = _validate.finite("initial", initial)
    t0 = None if start is None else _validate.finite("start", start)
    t1 = _optional_time("stop", stop)
    lims = _validate.sequence("rise_limits", rise_limits, 2)
    low = _validate.nonnegative("rise_limits[0]", lims[0])
    high = _validate.finite("rise_limits[1]", lims[1])
    if not low < high:
        raise ValueError(f"rise_limits must be (low, high) with low < high, got {rise_limits!r}")
    band = _validate.positive("settling_band", settling_band)
    hold = _hold(settling_hold)
    inclusive = _validate.flag("inclusive", inclusive)
    sel = _window_mask(ta, t0, t1)
    tw, yw = (ta, ya) if sel is None else (ta[sel], ya[sel])
    if len(tw) == 0:
        raise ValueError(f"no sample in the window [{start!r}, {stop!r}) of t")
    size = float(yw[-1]) - initial if step is None else _validate.real("step", step)
    ref = float(tw[0]) if t0 is None else t0
    end = final_value(yw, tail=tail)
    nan = math.nan
    common: dict[str, Any] = {
        "final_value": end,
        "steady_state_error": initial + size - end,
        "step": size,
        "initial": initial,
        "rise_limits": (low, high),
        "settling_band": band,
        "settling_hold": hold,
    }
    if size == 0 or not math.isfinite(size) or not bool(np.all(np.isfinite(yw))):
        return StepMetrics(nan, nan, nan, nan, nan, nan, nan, nan, **common)
    with np.errstate(all="ignore"):
        yn = (yw - initial) / size
        above_low = np.nonzero(yn >= low)[0]
        above_high = np.nonzero(yn >= high)[0]
        rise = (
            float(tw[above_high[0]] - tw[above_low[0]])
            if above_low.size and above_high.size
            else math.inf
        )
        k = int(np.argmax(yn))
        over_pct = max(0.0, float(np.max(yn)) - 1.0) * 100.0
        under_pct = max(0.0, -float(np.min(yn))) * 100.0
        under = max(0.0, float(np.max(initial - yw) if size > 0 else np.max(yw - initial)))
        inside = np.abs(yn - 1.0) <= band if inclusive else np.abs(yn - 1.0) < band
    ts = tw.tolist()
    return StepMetrics(
        rise_time=rise,
        peak=float(yw[k]),
        peak_time=float(tw[k] - ref),
        overshoot=overshoot(ts, yw, initial + size, initial=initial),
        overshoot_pct=over_pct,
        undershoot=under,
        undershoot_pct=under_pct,
        settling_time=_settle(ts, inside.tolist(), 0, len(ts), ref, hold),
        **common,
    )


@dataclass(frozen=True)
class DisturbanceMetrics:
    """The figures of a disturbance response (see :func:`disturbance_metrics`).

    Attributes
    ----------
    peak : float
        The largest deviation from the reference, with its sign [units of ``y``].
    peak_time : float
        Its time, the first if several, from the first sample [s].
    settling_time : float
        Until the deviation settles within the band [s from the first sample]; ``inf`` if it
        never does.
    iae : float
        Integral of the absolute deviation [units of ``y`` times s].
    """

    peak: float
    peak_time: float
    settling_time: float
    iae: float


def disturbance_metrics(
    t: object,
    y: object,
    *,
    reference: float = 0.0,
    band: float = 0.02,
    inclusive: bool = True,
    dt: float | None = None,
) -> DisturbanceMetrics:
    """Peak, settling and IAE of the response to a disturbance (a load step) from ``reference``.

    The settling band is ``band`` times the peak's size around ``reference`` (back within 2 %
    of the peak by default); the IAE is :func:`integral_errors`' rectangle rule.

    Parameters
    ----------
    t : array_like
        Sample times [s], finite and strictly increasing; the disturbance acts at ``t[0]``.
    y : array_like
        The response, one value per time [its units].
    reference : float
        Where the response should stay [units of ``y``], finite.
    band : float
        Half-width of the settling band, a fraction of the peak deviation, > 0.
    inclusive : bool
        Whether a sample exactly on the band's edge is inside.
    dt : float or None
        The sample interval [s] of a uniform trace (the rectangle rule as ``sum * dt``);
        ``None``: each sample held until the next (see :func:`integral_errors`).
    """
    ta = _time_array(t)
    ya = _same_length("y", _array("y", y), len(ta))
    reference = _validate.finite("reference", reference)
    band = _validate.positive("band", band)
    inclusive = _validate.flag("inclusive", inclusive)
    with np.errstate(all="ignore"):
        dev = ya - reference
        i = int(np.argmax(np.abs(dev)))
        peak = float(dev[i])
        width = band * abs(peak)
        inside = np.abs(dev) <= width if inclusive else np.abs(dev) < width
    ts = ta.tolist()
    iae = (integral_errors(dev, dt=dt) if dt is not None else integral_errors(dev, t=ta)).iae
    return DisturbanceMetrics(
        peak=peak,
        peak_time=float(ta[i] - ta[0]),
        settling_time=_settle(ts, inside.tolist(), 0, len(ts), ts[0], None),
        iae=iae,
    )


@dataclass(frozen=True)
class IntegralErrors:
    """Integral criteria of an error signal (see :func:`integral_errors`).

    Attributes
    ----------
    iae : float
        Integral of ``|e|`` [error units times s].
    ise : float
        Integral of ``e**2`` [error units squared times s].
    itae : float
        Integral of ``(t - t0) |e|`` [error units times s^2], ``t0`` the first sample's time.
    """

    iae: float
    ise: float
    itae: float


def integral_errors(
    error: object,
    *,
    dt: float | None = None,
    t: object = None,
    method: str = "rectangle",
) -> IntegralErrors:
    """IAE, ISE and ITAE of an error signal, sampled uniformly (``dt``) or at times ``t``.

    ``method="rectangle"``: each sample held until the next (the way a discrete loop sees it);
    with ``dt`` that is ``sum(|e|) * dt``, every sample held for ``dt``; with ``t`` each
    sample is held until the next and the last for the interval before it. ``"trapezoid"``:
    the trapezoid rule between samples (no hold after the last). Sums propagate NaN and
    infinity.

    Parameters
    ----------
    error : array_like
        The error samples, one-dimensional [its units].
    dt : float or None
        Sample interval [s], > 0, of a uniform trace; give ``dt`` or ``t``, not both.
    t : array_like or None
        Sample times [s], finite and strictly increasing, one per error sample.
    method : str
        ``"rectangle"`` or ``"trapezoid"``.
    """
    e = _array("error", error)
    method = _validate.choice("method", method, ("rectangle", "trapezoid"))
    if (dt is None) == (t is None):
        raise TypeError("integral_errors needs dt (a uniform trace) or t (sample times), not both")
    with np.errstate(all="ignore"):
        a = np.abs(e)
        sq = e * e
        if dt is not None:
            step = _validate.positive("dt", dt)
            tau = np.arange(len(e), dtype=float) * step  # k * dt, as the integers times dt
            if method == "rectangle":
                return IntegralErrors(
                    float(a.sum() * step), float(sq.sum() * step), float((tau * a).sum() * step)
                )
            w = np.full(len(e) - 1, step)
        else:
            ta = _time_array(t)
            _same_length("error", e, len(ta))
            tau = ta - ta[0]
            w = np.diff(ta)
            if method == "rectangle":
                hold = np.append(w, w[-1] if len(w) else 0.0)
                return IntegralErrors(
                    float(np.sum(a * hold)), float(np.sum(sq * hold)), float(np.sum(tau * a * hold))
                )

        def trapezoid(v: np.ndarray) -> float:
            return float(np.sum(0.5 * (v[1:] + v[:-1]) * w))

        return IntegralErrors(trapezoid(a), trapezoid(sq), trapezoid(tau * a))


@dataclass(frozen=True)
class TrackingError:
    """Tracking figures of an error signal (see :func:`tracking_error`).

    Attributes
    ----------
    rms : float
        Root mean square of the error (of its length, for a vector error) [error units].
    max_abs : float
        Largest absolute error (largest length) [error units].
    mean_abs : float
        Mean absolute error (mean length) [error units].
    final_abs : float
        Absolute error (length) at the last sample [error units].
    """

    rms: float
    max_abs: float
    mean_abs: float
    final_abs: float


def tracking_error(error: object, *, t: object = None) -> TrackingError:
    """RMS, largest, mean and final absolute value of a tracking error.

    A two-dimensional ``error`` (one row per sample, one column per axis: a position error) is
    scored by its Euclidean length at each sample. Means are over the samples, or over time
    when ``t`` is given (the trapezoid rule over ``[t[0], t[-1]]``, for a non-uniform trace).
    NaN and infinity propagate.

    Parameters
    ----------
    error : array_like
        Setpoint minus measurement at each sample: shape ``(n,)`` or ``(n, axes)``.
    t : array_like or None
        Sample times [s], finite and strictly increasing, at least two; ``None``: the samples
        weigh the same.
    """
    e = _array("error", error, (1, 2))
    with np.errstate(all="ignore"):
        if e.ndim == 1:
            sq, size = e**2, np.abs(e)
        else:
            sq = np.zeros(e.shape[0])
            for j in range(e.shape[1]):
                sq += e[:, j] ** 2
            size = np.sqrt(sq)
        if t is None:
            return TrackingError(
                rms=float(np.sqrt(np.mean(sq))),
                max_abs=float(np.max(size)),
                mean_abs=float(np.mean(size)),
                final_abs=float(size[-1]),
            )
        ta = _time_array(t)
        _same_length("error", e, len(ta))
        if len(ta) < 2:
            raise ValueError("a time-weighted tracking error needs at least two samples")
        span = float(ta[-1] - ta[0])
        w = np.diff(ta)

        def mean(v: np.ndarray) -> float:
            return float(np.sum(0.5 * (v[1:] + v[:-1]) * w)) / span

        return TrackingError(
            rms=math.sqrt(mean(sq)) if mean(sq) >= 0 else math.nan,
            max_abs=float(np.max(size)),
            mean_abs=mean(size),
            final_abs=float(size[-1]),
        )


def overshoot_after_events(
    t: object,
    error: object,
    events: object,
    *,
    end: float | None = None,
    cuts: Sequence[float] = (),
    window: float | None = None,
    include_end: bool = True,
) -> list[float]:
    """Per event: the largest excursion past the reference after the error first crossed it.

    In each event's window (:func:`robustpid.analysis.samples.event_windows`), the primary
    excursion is the sample of largest ``|error|`` (the step itself, or the deflection a push
    causes); once the error has come back through zero after it, the largest deviation on the
    other side is that event's overshoot [error units], >= 0. 0 for a window that is empty or
    whose error never crosses back.

    Parameters
    ----------
    t : array_like
        Sample times [s], finite and strictly increasing.
    error : array_like
        Setpoint minus measurement, one value per time.
    events : sequence of float
        Event times [s], finite, in increasing order.
    end : float or None
        No window runs past this time [s]; ``None``: the end of the trace.
    cuts : sequence of float
        Times [s] at which a window ends early.
    window : float or None
        Longest window [s] after an event, > 0; ``None``: no limit.
    include_end : bool
        Whether a sample exactly at a window's end belongs to it.
    """
    ta = _time_array(t)
    ea = _same_length("error", _array("error", error), len(ta))
    ev = _events(events)
    end_v = _optional_time("end", end)
    cut_v = _cuts(cuts)
    win = _validate.optional_positive("window", window)
    closed = _validate.flag("include_end", include_end)
    out = []
    for k, e in enumerate(ev):
        lo, hi = _indices(ta, e, _segment_end(ev, k, end_v, cut_v, win), closed)
        seg = ea[lo:hi]
        value = 0.0
        if len(seg):
            peak = int(np.argmax(np.abs(seg)))
            sign0 = np.sign(seg[peak])
            if sign0 != 0:
                crossed = np.flatnonzero(np.sign(seg[peak:]) == -sign0)
                if len(crossed):
                    value = float(np.max(-sign0 * seg[peak + crossed[0] :]))
        out.append(value)
    return out


def first_hold_after_events(
    t: object,
    error: object,
    events: object,
    *,
    band: float,
    hold: float,
    end: float | None = None,
    cuts: Sequence[float] = (),
    window: float | None = None,
    include_end: bool = True,
) -> list[float]:
    """Per event: the time [s] until the error first stays within ``+-band`` for ``hold`` seconds.

    The array form of :func:`robustpid.analysis.samples.settling_after_events` with a ``hold``
    and the inclusive band (``|error| <= band``), for long traces: the stretches of samples
    inside the band are found once, then each event's window (that of
    :func:`robustpid.analysis.samples.event_windows`) is searched by bisection instead of sample
    by sample. The same numbers (``tests/test_analysis.py`` pins them against the definition).

    Parameters
    ----------
    t : array_like
        Sample times [s], finite and strictly increasing (uniform or not).
    error : array_like
        The deviation from the reference at each sample; NaN is never inside the band.
    events : sequence of float
        Event times [s], finite, in increasing order.
    band : float
        Half-width of the band [error units], > 0.
    hold : float
        How long [s] (>= 0) the error must stay inside.
    end : float or None
        No window runs past this time [s]; ``None``: the end of the trace.
    cuts : sequence of float
        Times [s] at which a window ends early.
    window : float or None
        Longest window [s] after an event, > 0; ``None``: no limit.
    include_end : bool
        Whether a sample exactly at a window's end belongs to it.

    Returns
    -------
    list of float
        One settling time per event [s], ``math.inf`` for one that never settles.
    """
    ta = _time_array(t)
    ea = _same_length("error", _array("error", error), len(ta))
    ev = _events(events)
    band = _validate.positive("band", band)
    held = _hold(hold)
    if held is None:
        raise TypeError("hold must be a real number of seconds >= 0, got None")
    end_v = _optional_time("end", end)
    cut_v = _cuts(cuts)
    win = _validate.optional_positive("window", window)
    closed = _validate.flag("include_end", include_end)
    # the stretches of consecutive samples inside: first indices, and one past their last
    with np.errstate(invalid="ignore"):
        inside = np.abs(ea) <= band
    edges = np.diff(inside.astype(np.int8), prepend=0, append=0)
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    need = held - HOLD_SLACK_S
    out = []
    for k, e in enumerate(ev):
        lo, hi = _indices(ta, e, _segment_end(ev, k, end_v, cut_v, win), closed)
        value = math.inf
        first = int(np.searchsorted(stops, lo, side="right"))  # stretches ending after lo
        last = int(np.searchsorted(starts, hi, side="left"))  # stretches starting before hi
        if first < last:
            # each stretch clipped to the window: does its last sample come hold after its first?
            s = np.maximum(starts[first:last], lo)
            f = np.minimum(stops[first:last], hi) - 1
            ok = np.flatnonzero(ta[f] - ta[s] >= need)
            if len(ok):
                value = float(ta[s[ok[0]]]) - e
        out.append(value)
    return out


def oscillation_count(
    t: object,
    error: object,
    *,
    amplitude: float,
    window: float = 1.0,
    crossings: int = 4,
    command: object = None,
    limit: float | None = None,
) -> int:
    """Count the ``window``-second windows that show an oscillation.

    Windows are consecutive from ``t[0]`` (whole windows only). One counts when the command
    touches both limits (within 1 % of ``+-limit``), or when the error crosses zero at least
    ``crossings`` times with an amplitude of ``amplitude`` or more: a crossing is counted when
    the error passes from beyond ``-amplitude`` to beyond ``+amplitude`` or back (a hysteresis,
    so noise around the setpoint is not an oscillation).

    Parameters
    ----------
    t : array_like
        Sample times [s], finite and strictly increasing.
    error : array_like
        Setpoint minus measurement, one value per time.
    amplitude : float
        The hysteresis [error units], > 0.
    window : float
        Window length [s], > 0.
    crossings : int
        Crossings (>= 1) that make a window an oscillation.
    command : array_like or None
        The command, one value per time; with ``limit``, a window in which it touches both
        limits counts. ``None``: the error alone.
    limit : float or None
        The command's symmetric limit, > 0; given with ``command``.
    """
    ta = _time_array(t)
    ea = _same_length("error", _array("error", error), len(ta))
    amplitude = _validate.positive("amplitude", amplitude)
    window = _validate.positive("window", window)
    crossings = _validate.integer("crossings", crossings, minimum=1)
    if (command is None) != (limit is None):
        raise TypeError("oscillation_count takes command and limit together, or neither")
    ua = None if command is None else _same_length("command", _array("command", command), len(ta))
    top = None if limit is None else _validate.positive("limit", limit)
    if len(ta) < 2:
        return 0
    t0 = float(ta[0])
    n_windows = math.floor((ta[-1] - ta[0]) / window + 1e-9)
    if n_windows <= 0:
        return 0
    # window w holds the samples with t0 + w window <= t < t0 + (w + 1) window: its indices
    # edges[w] .. edges[w + 1] - 1 (found by bisection, so a long trace costs one pass)
    edges = np.searchsorted(ta, [t0 + w * window for w in range(n_windows + 1)], side="left")
    stop = int(edges[-1])
    sizes = np.diff(edges)
    full = sizes > 0  # a window without a sample does not count
    if not full.any():
        return 0
    starts = edges[:-1][full]
    counted = np.zeros(int(np.count_nonzero(full)), dtype=bool)
    if ua is not None and top is not None:
        # the command at both limits (within 1 %) in the window; NaN is at neither
        u = ua[:stop]
        counted = (np.maximum.reduceat(u, starts) >= 0.99 * top) & (
            np.minimum.reduceat(u, starts) <= -0.99 * top
        )
    # the hysteresis crossings: a sample beyond +-amplitude whose side differs from the previous
    # such sample's in the same window (the first beyond-sample of a window only sets the side)
    e = ea[:stop]
    side = np.where(e >= amplitude, 1, np.where(e <= -amplitude, -1, 0)).astype(np.int8)
    beyond = np.flatnonzero(side)
    signs = side[beyond]
    window_of = np.repeat(np.arange(n_windows), sizes)[beyond]
    change = (signs[1:] != signs[:-1]) & (window_of[1:] == window_of[:-1])
    crossed = np.bincount(window_of[1:][change], minlength=n_windows)[full]
    return int(np.count_nonzero(counted | (crossed >= crossings)))
