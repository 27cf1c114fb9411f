"""The signal table every log reader returns: named series, resampling and a dropout report.

A :class:`Signal` is one series (its name, its sample times [s] and its values); a
:class:`SignalTable` holds every series of one log with the log's parameters and metadata.
:meth:`SignalTable.resample` puts some of them on one uniform grid (linear interpolation inside
the span they all cover, never extrapolated), and :meth:`SignalTable.gaps` reports the
dropouts of one series (intervals longer than a factor times its median interval).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustpid import _validate

__all__ = ["FORMATS", "GapReport", "Signal", "SignalTable"]

#: The formats a :class:`SignalTable` comes from.
FORMATS = ("ulog", "mcap", "rosbag2", "csv")


@dataclass(frozen=True)
class Signal:
    """One series of a log.

    Parameters
    ----------
    name : str
        ``"topic.field"``: ``"vehicle_rates_setpoint.roll"``, ``"vehicle_angular_velocity.xyz[0]"``,
        ``"robustpid/roll_rate.setpoint"`` (a topic without its leading ``/``, a dot, the field).
    t_s : numpy.ndarray
        Sample times [s], float64, non-decreasing (equal times allowed), never NaN.
    values : numpy.ndarray
        The samples, float64, as many as ``t_s`` (a missing sample is NaN).

    Raises
    ------
    ValueError
        For times that are not finite or decrease, or lengths that differ.
    """

    name: str
    t_s: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=np.float64).reshape(-1)
        v = np.asarray(self.values, dtype=np.float64).reshape(-1)
        if t.shape != v.shape:
            raise ValueError(
                f"signal {self.name!r}: {t.size} times but {v.size} values (t_s and values "
                "must have the same length)"
            )
        if t.size and not np.all(np.isfinite(t)):
            raise ValueError(f"signal {self.name!r}: t_s must be finite")
        if t.size > 1 and np.any(np.diff(t) < 0):
            raise ValueError(f"signal {self.name!r}: t_s must be non-decreasing")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "values", v)

    def __len__(self) -> int:
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        """Time from the first sample to the last [s] (0 for fewer than two)."""
        return float(self.t_s[-1] - self.t_s[0]) if self.t_s.size > 1 else 0.0

    def median_dt_s(self) -> float | None:
        """The median interval between distinct sample times [s], or ``None`` (< 2 samples)."""
        dt = np.diff(np.unique(self.t_s))
        return float(np.median(dt)) if dt.size else None

    def finite(self) -> Signal:
        """The signal without its NaN samples, equal times merged (the last sample kept)."""
        keep = np.isfinite(self.values)
        t, v = self.t_s[keep], self.values[keep]
        if t.size > 1:
            # the last of each run of equal times: np.unique on the reversed array
            _, first_rev = np.unique(t[::-1], return_index=True)
            idx = t.size - 1 - first_rev
            t, v = t[idx], v[idx]
        return Signal(self.name, t, v)


@dataclass(frozen=True)
class GapReport:
    """The dropouts of one signal: intervals longer than ``factor`` times the median interval.

    Parameters
    ----------
    name : str
        The signal.
    samples : int
        Its number of samples.
    median_dt_s : float or None
        The median interval [s] (``None`` with fewer than two distinct times).
    factor : float
        An interval longer than ``factor * median_dt_s`` is a gap.
    count : int
        The number of gaps.
    longest_s : float
        The longest gap [s] (0 without one).
    share : float
        The gaps' total time over the signal's span (0 to 1).
    intervals : tuple of (float, float)
        Each gap's (start, end) [s]: the samples on either side.
    """

    name: str
    samples: int
    median_dt_s: float | None
    factor: float
    count: int
    longest_s: float
    share: float
    intervals: tuple[tuple[float, float], ...]

    def to_dict(self, *, max_intervals: int = 20) -> dict[str, Any]:
        """The report as standard JSON data, with at most ``max_intervals`` of the intervals.

        Parameters
        ----------
        max_intervals : int
            How many gaps to list (the longest first); ``count`` always counts them all.
        """
        longest = sorted(self.intervals, key=lambda iv: iv[0] - iv[1])[:max_intervals]
        out: dict[str, Any] = {
            "name": self.name,
            "samples": self.samples,
            "median_dt_s": self.median_dt_s,
            "factor": self.factor,
            "count": self.count,
            "longest_s": self.longest_s,
            "share": self.share,
            "intervals_s": [list(iv) for iv in sorted(longest)],
        }
        if self.median_dt_s is None:
            out["median_dt_s_reason"] = "fewer than two distinct sample times"
        return out

    def format(self) -> str:
        """One line: the count, the longest and the share of time."""
        if self.median_dt_s is None:
            return f"{self.name}: {self.samples} samples, no interval to judge"
        rate = 1.0 / self.median_dt_s if self.median_dt_s > 0 else float("inf")
        if not self.count:
            return f"{self.name}: {self.samples} samples at {rate:.4g} Hz, no dropout"
        return (
            f"{self.name}: {self.samples} samples at {rate:.4g} Hz, {self.count} dropout(s) "
            f"> {self.factor:g} x {self.median_dt_s * 1e3:.3g} ms, longest "
            f"{self.longest_s * 1e3:.4g} ms, {100 * self.share:.2g}% of the time"
        )


@dataclass
class SignalTable:
    """Every series of one log.

    Parameters
    ----------
    format : str
        Where it came from: ``"ulog"``, ``"mcap"``, ``"rosbag2"`` or ``"csv"``.
    source : str
        The file's name.
    signals : dict of str to Signal
        The series by name.
    params : dict of str to float
        The log's parameters (PX4's ``MC_ROLLRATE_P``, ...); empty where the log has none.
    metadata : dict of str to str
        Other facts of the log: robustpid's own files put their configuration JSON under
        ``"config"``; a CSV read with named columns keeps them under ``"setpoint"``,
        ``"measurement"`` and ``"command"``.
    notes : list of str
        What the reader skipped or repaired (a non-JSON channel, a truncated end), one sentence
        each.
    """

    format: str
    source: str
    signals: dict[str, Signal] = field(default_factory=dict)
    params: dict[str, float] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def __getitem__(self, name: str) -> Signal:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(self._unknown(name)) from None

    def __contains__(self, name: object) -> bool:
        return name in self.signals

    def _unknown(self, name: str) -> str:
        near = [n for n in self.signals if name.split(".")[0] in n][:8]
        hint = f"; similar: {', '.join(near)}" if near else ""
        return f"no signal {name!r} in {self.source} ({len(self.signals)} signals{hint})"

    def names(self, prefix: str = "") -> list[str]:
        """The signals' names that start with ``prefix``, sorted.

        Parameters
        ----------
        prefix : str
            E.g. ``"vehicle_rates_setpoint."``; ``""`` for all.
        """
        return sorted(n for n in self.signals if n.startswith(prefix))

    @property
    def span_s(self) -> tuple[float, float] | None:
        """The first and last sample time over every signal [s], or ``None`` for no samples."""
        spans = [(s.t_s[0], s.t_s[-1]) for s in self.signals.values() if len(s)]
        if not spans:
            return None
        return float(min(a for a, _ in spans)), float(max(b for _, b in spans))

    @property
    def log_span_s(self) -> tuple[float, float] | None:
        """The span the log covers [s]: the logger's own where it states one, else :attr:`span_s`.

        A ULog states it (its start and last timestamps): a topic may carry a stale timestamp
        from before logging began, which :attr:`span_s` would include.
        """
        text = self.metadata.get("log_span_s", "")
        try:
            lo, hi = (float(x) for x in text.split(","))
        except ValueError:
            return self.span_s
        return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) and hi > lo else self.span_s

    def resample(
        self,
        names: Iterable[str],
        rate_hz: float | None = None,
        *,
        start_s: float | None = None,
        stop_s: float | None = None,
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Some signals on one uniform grid, by linear interpolation (never extrapolated).

        The grid covers only the span every named signal covers (from the latest first sample
        to the earliest last one), cut to ``[start_s, stop_s]``; NaN samples are left out
        before interpolating.

        Parameters
        ----------
        names : iterable of str
            The signals.
        rate_hz : float or None
            The grid's rate [Hz]; ``None``: the fastest of the signals' median rates.
        start_s, stop_s : float or None
            Cut the grid to this window [s] (``None``: no cut on that side).

        Returns
        -------
        tuple of (numpy.ndarray, dict of str to numpy.ndarray)
            The grid's times [s] and each signal's values on it.

        Raises
        ------
        KeyError
            For a name the table does not hold.
        ValueError
            For a bad rate or window, or signals whose spans do not overlap.
        """
        wanted = list(dict.fromkeys(names))
        if not wanted:
            raise ValueError("names: name at least one signal")
        series = [self[n].finite() for n in wanted]
        for s in series:
            if len(s) < 2:
                raise ValueError(f"signal {s.name!r}: fewer than two finite samples to resample")
        if rate_hz is None:
            dts = [s.median_dt_s() for s in series]
            rate = 1.0 / min(d for d in dts if d is not None and d > 0)
        else:
            rate = _validate.positive("rate_hz", rate_hz)
        lo = max(float(s.t_s[0]) for s in series)
        hi = min(float(s.t_s[-1]) for s in series)
        if start_s is not None:
            lo = max(lo, _validate.finite("start_s", start_s))
        if stop_s is not None:
            hi = min(hi, _validate.finite("stop_s", stop_s))
        if not hi > lo:
            raise ValueError(
                f"the signals {', '.join(wanted)} share no time span (from {lo:.6g} s to "
                f"{hi:.6g} s) to resample"
            )
        n = int(np.floor((hi - lo) * rate * (1 + 1e-12))) + 1
        t = lo + np.arange(n) / rate
        t = t[t <= hi]
        return t, {s.name: np.interp(t, s.t_s, s.values) for s in series}

    def gaps(self, name: str, *, factor: float = 3.0) -> GapReport:
        """The dropouts of one signal: intervals longer than ``factor`` x its median interval.

        Parameters
        ----------
        name : str
            The signal.
        factor : float
            The threshold over the median interval, > 1.

        Returns
        -------
        GapReport
            The count, the longest, the share of time and each gap.

        Raises
        ------
        KeyError
            For a name the table does not hold.
        ValueError
            For a factor that is not a number > 1.
        """
        factor = _validate.finite("factor", factor)
        if factor <= 1.0:
            raise ValueError(f"factor must be > 1, got {factor!r}")
        sig = self[name]
        t = np.unique(sig.t_s[np.isfinite(sig.values)])
        dt = np.diff(t)
        if not dt.size:
            return GapReport(name, len(sig), None, factor, 0, 0.0, 0.0, ())
        median = float(np.median(dt))
        big = np.flatnonzero(dt > factor * median)
        span = float(t[-1] - t[0])
        lost = float(dt[big].sum())
        return GapReport(
            name=name,
            samples=len(sig),
            median_dt_s=median,
            factor=factor,
            count=int(big.size),
            longest_s=float(dt[big].max()) if big.size else 0.0,
            share=lost / span if span > 0 else 0.0,
            intervals=tuple((float(t[i]), float(t[i + 1])) for i in big),
        )

    def summary(self) -> dict[str, Any]:
        """Standard JSON data: the format, the source, each signal's count and rate, the notes."""
        sigs: dict[str, Any] = {}
        for name, s in sorted(self.signals.items()):
            dt = s.median_dt_s()
            sigs[name] = {"samples": len(s), "rate_hz": (1.0 / dt) if dt else None}
        return {
            "format": self.format,
            "source": self.source,
            "span_s": list(self.span_s) if self.span_s else None,
            "params": len(self.params),
            "notes": list(self.notes),
            "signals": sigs,
        }


def _table_from(
    fmt: str,
    source: str,
    series: Mapping[str, tuple[np.ndarray, np.ndarray]],
    **kwargs: Any,
) -> SignalTable:
    # a table from name -> (times, values), each sorted by time (stable) where it is not
    notes: list[str] = list(kwargs.pop("notes", []))
    signals: dict[str, Signal] = {}
    unsorted = []
    for name, (t, v) in series.items():
        t = np.asarray(t, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        keep = np.isfinite(t)
        t, v = t[keep], v[keep]
        if t.size > 1 and np.any(np.diff(t) < 0):
            order = np.argsort(t, kind="stable")
            t, v = t[order], v[order]
            unsorted.append(name)
        signals[name] = Signal(name, t, v)
    if unsorted:
        shown = ", ".join(unsorted[:5]) + (", ..." if len(unsorted) > 5 else "")
        notes.append(f"{len(unsorted)} signal(s) had timestamps out of order, sorted: {shown}")
    return SignalTable(fmt, source, signals, notes=notes, **kwargs)
