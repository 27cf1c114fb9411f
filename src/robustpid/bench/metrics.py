"""Control-quality metrics of the benchmark, with the benchmark's bands and windows.

Each is a call into :mod:`robustpid.analysis`, where the definitions live; angles in radians
in, degrees out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from robustpid.analysis.response import (
    first_hold_after_events,
    oscillation_count,
    overshoot_after_events,
)

__all__ = [
    "bootstrap_median",
    "max_overshoot_deg",
    "oscillation_incidents",
    "stabilization_times",
]


def stabilization_times(
    t: np.ndarray,
    error: np.ndarray,
    events: Sequence[float],
    *,
    band: float = math.radians(1.0),
    hold: float = 0.5,
    end: float | None = None,
    cuts: Sequence[float] = (),
) -> list[float]:
    """Per event: the time until the error stays within ``+-band`` for at least ``hold`` seconds.

    For each event time (a push or a setpoint step), the stabilization time is the delay from the
    event to the start of the first stretch of at least ``hold`` [s] during which
    ``|error| <= band``, the stretch ending before the next event, the next of ``cuts`` (e.g. an
    obstacle taking hold) or ``end`` (the sample at that time included). ``inf`` when there is
    no such stretch. :func:`robustpid.analysis.settling_after_events` with the events sorted (in
    its array form, :func:`robustpid.analysis.first_hold_after_events`).

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s].
    error : numpy.ndarray
        Setpoint minus measurement [rad].
    events : sequence of float
        Event times [s], in any order (the result follows their sorted order).
    band : float
        Half-width of the band [rad].
    hold : float
        How long the error must stay inside [s].
    end : float or None
        No stretch runs past this time [s]; ``None``: the end of the trace.
    cuts : sequence of float
        Times [s] at which an event's stretch ends early.
    """
    return first_hold_after_events(
        t, error, sorted(events), band=band, hold=hold, end=end, cuts=cuts, include_end=True
    )


def max_overshoot_deg(
    t: np.ndarray, error: np.ndarray, events: Sequence[float], cuts: Sequence[float] = ()
) -> float:
    """The largest excursion past the setpoint after the first crossing, over all events [deg].

    For each event, the primary excursion is the largest deviation from the setpoint before the
    next event (the step itself, or the deflection a push causes); once the angle has come back
    through the setpoint after it, the largest deviation on the other side is that event's
    overshoot. Zero for an event whose response never crosses back. A segment also ends at the
    next of ``cuts``; the last ends before the last sample.
    :func:`robustpid.analysis.overshoot_after_events` with the events sorted.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s].
    error : numpy.ndarray
        Setpoint minus measurement [rad].
    events : sequence of float
        Event times [s], in any order.
    cuts : sequence of float
        Times [s] at which an event's segment ends early.
    """
    worst = 0.0
    for value in overshoot_after_events(
        t, error, sorted(events), end=float(t[-1]), cuts=cuts, include_end=False
    ):
        worst = max(worst, value)
    return math.degrees(worst)


def oscillation_incidents(
    t: np.ndarray,
    error: np.ndarray,
    command: np.ndarray,
    limit: float,
    *,
    window: float = 1.0,
    amplitude: float = math.radians(2.0),
    crossings: int = 4,
) -> int:
    """Count the ``window``-second windows that show an oscillation.

    A window (consecutive, from t = 0) counts when the command touches both limits (within 1 % of
    ``+-limit``) or when the angle crosses the setpoint at least ``crossings`` times with an
    amplitude of ``amplitude`` or more: a crossing is counted when the error passes from beyond
    ``-amplitude`` to beyond ``+amplitude`` or back (a hysteresis, so sensor noise around the
    setpoint is not an oscillation). :func:`robustpid.analysis.oscillation_count`.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s].
    error : numpy.ndarray
        Setpoint minus measurement [rad].
    command : numpy.ndarray
        The command [N m].
    limit : float
        The command's limit [N m].
    window : float
        Window length [s].
    amplitude : float
        The hysteresis [rad].
    crossings : int
        Crossings that make a window an oscillation.
    """
    return oscillation_count(
        t,
        error,
        amplitude=amplitude,
        window=window,
        crossings=crossings,
        command=command,
        limit=limit,
    )


def bootstrap_median(
    values: Sequence[float], *, level: float = 0.95, resamples: int = 2000, seed: int = 0
) -> dict[str, Any]:
    """Median of ``values`` and a percentile-bootstrap interval of the median.

    Returns ``{"median", "lo", "hi"}``; infinite values (never stabilised) are kept as such
    and reported as ``None`` (JSON has no infinity), with a ``"reason"`` saying why.
    """
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return {"median": None, "lo": None, "hi": None, "reason": "no values"}
    rng = np.random.default_rng(seed)
    with np.errstate(invalid="ignore"):  # medians of resamples may be infinite
        meds = np.median(rng.choice(v, size=(resamples, len(v)), replace=True), axis=1)
        lo, hi = np.percentile(meds, [100 * (1 - level) / 2, 100 * (1 + level) / 2])

    def clean(x: float) -> float | None:
        return float(x) if math.isfinite(x) else None

    out: dict[str, Any] = {
        "median": clean(float(np.median(v))),
        "lo": clean(float(lo)),
        "hi": clean(float(hi)),
    }
    if out["median"] is None:
        out["reason"] = "more than half of the values are not finite (never reached, or fell)"
    elif out["hi"] is None:
        out["reason"] = "the upper end of the interval is not finite (some values are)"
    return out
