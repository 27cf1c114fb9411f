"""A closed loop judged from its log: its step response, and its health.

The step response by windowed deconvolution; the health: tracking, timing, saturation, and the
noise in the derivative path.

**The step response.** A loop's log holds its setpoint ``x`` and its measurement ``y``; if the
loop is linear about its operating point, ``y = h * x + n`` with ``h`` the impulse response of
the closed loop from setpoint to measurement and ``n`` what the setpoint does not explain
(sensor noise, disturbances). :func:`estimate_step_response` cuts the log into overlapping
windows (half a window apart), removes each window's linear trend, tapers both signals with a
Hann window ``w`` and estimates ``h`` in each by regularised (Wiener) deconvolution::

    H(f) = conj(X(f)) Y(f) / (|X(f)|^2 + lambda)

with ``X``, ``Y`` the FFTs of the tapered signals and ``lambda = sigma^2 sum(w^2) + 1e-3
mean(|X|^2)``: the power the measurement noise (``sigma``, estimated from the measurement's
second differences) puts in each FFT bin, plus a floor that keeps the ratio bounded where the
setpoint has no power. Where the setpoint excites, ``H`` is the ratio ``Y / X``; where it does
not, ``H`` falls towards 0 instead of amplifying noise. The inverse FFT gives ``h``. A causal
loop has no response at negative lags: what ``h`` holds there (over one horizon) is the
estimate's error at the window's lowest frequencies, which the taper causes and which is as
large at the positive lags beside them, so its mean is taken off ``h`` (without this a
first-order loop's estimate drifts upwards like a ramp and shows a 7 % overshoot it does not
have). The cumulative sum of ``h`` is the response to a unit step, kept up to ``horizon_s``.
The windows' responses are averaged, each weighted by its setpoint's standard deviation (a
window whose setpoint hardly moves says little); the spread is their weighted standard
deviation. Windows whose setpoint moves less than three times the measurement noise are left
out.

A window must be several times longer than the response: the taper makes ``w y`` differ from
``h * (w x)`` by about the response's length over the window's. The default is eight horizons
(4 s for the 0.5 s of a rate loop); on a simulated quadrotor rate loop (30 s of random
sticks) four horizons leave a 3.4 % RMS error against the true step response, eight 2.5 %.

**Refusing without cause.** A log does not always hold a step response: a hover whose rate
setpoint moves by 0.004 rad/s, a bench log whose sticks move the setpoint while the vehicle sits
still, or is moved by hand while its attitude loop answers. The estimate is ``excited=False``,
with a one-sentence reason with the figures, when

- the setpoint's standard deviation is less than :data:`MIN_SNR` times the measurement noise,
- fewer than :data:`MIN_WINDOWS` windows have a setpoint that moves (too short a log, or a
  setpoint that moves in a moment of it only),
- the coherence between setpoint and measurement, averaged over the loop's band (from
  ``1 / window_s`` to the estimated closed-loop bandwidth, weighted by the setpoint's power), is
  below :data:`MIN_COHERENCE`: the measurement does not follow the setpoint,
- more than :data:`MAX_ACAUSAL` of the deconvolved response's energy lies at negative lags
  (within the horizon): the measurement leads the setpoint, so the setpoint follows the
  measurement (a vehicle moved by hand on the bench, whose attitude loop answers with rate
  setpoints) and no response of the loop to its setpoint can be read.

Its figures (rise time, overshoot, settling time) are then ``None``. An excited estimate may
still carry a caveat in ``reason`` (the setpoint's band narrower than the loop's).

The figures are :func:`robustpid.analysis.step_metrics`' on the estimate: a unit step, the rise
time from 10 % to 90 %, the settling time within :data:`SETTLING_BAND` (5 %: an estimate from a
log is noisier than a simulated response).

**The loop's health.** :func:`loop_report`: the tracking error (RMS, largest), the timing (median
``dt``, its standard deviation, the largest, the share of intervals more than 1.5 median), the
share of samples at the command's limits, and the noise in the derivative path: a Welch power
spectrum of the D term (or, without it, of the measurement's finite-difference derivative), its
peak and the band that holds 80 % of its power.

numpy, and scipy (``scipy.signal``) imported when the functions run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustpid import _validate
from robustpid.analysis.response import _array, step_metrics, tracking_error

__all__ = [
    "D_BAND_SHARE",
    "MAX_ACAUSAL",
    "MIN_COHERENCE",
    "MIN_SNR",
    "MIN_WINDOWS",
    "SETTLING_BAND",
    "DerivativeNoise",
    "LoopReport",
    "StepEstimate",
    "estimate_step_response",
    "loop_report",
    "measurement_noise",
]

#: fewest windows with a moving setpoint for a confident estimate
MIN_WINDOWS = 3
#: the setpoint's standard deviation must be at least this many times the measurement noise
MIN_SNR = 3.0
#: the least setpoint-to-measurement coherence (averaged over the loop's band) to be confident
MIN_COHERENCE = 0.5
#: the largest share of the deconvolved response's energy at negative lags (the measurement
#: ahead of the setpoint) for a confident estimate
MAX_ACAUSAL = 0.25
#: settling band of the estimate's settling time, a fraction of the unit step
SETTLING_BAND = 0.05
#: default response length [s] (a rate loop's: PX4 Flight Review and PIDtoolbox use 0.5 s)
DEFAULT_HORIZON_S = 0.5
#: default window length, in horizons
WINDOW_HORIZONS = 8.0
#: regularisation floor, a fraction of a window's mean setpoint power per FFT bin
_FLOOR = 1e-3
#: the share of the derivative path's power the reported band holds
D_BAND_SHARE = 0.8


@dataclass(frozen=True)
class StepEstimate:
    """A closed loop's step response estimated from its log (see :func:`estimate_step_response`).

    Attributes
    ----------
    t_s : numpy.ndarray
        Time from the step [s], uniform, from 0 to the horizon.
    y : numpy.ndarray
        The response to a unit setpoint step (the windows' weighted mean); ``y[0]`` is the
        response at the step's own sample (0 for a loop that measures before it acts, up to the
        estimate's noise). Empty when no window could be cut.
    spread : numpy.ndarray
        The windows' weighted standard deviation at each time.
    windows : int
        Windows averaged (those whose setpoint moves).
    excited : bool
        Whether the log excites the loop enough for the estimate to be trusted.
    reason : str or None
        Why not (``excited`` False), or a caveat; one sentence with the figures. ``None``: none.
    evidence : dict of str to float
        ``setpoint_std``, ``noise_std`` (of the measurement), ``snr`` (their ratio; ``inf``
        for a noise-free measurement), ``setpoint_bandwidth_hz`` (the highest frequency where
        the setpoint's power is above the measurement noise's), ``loop_bandwidth_hz`` (of the
        estimate, 0.35 / rise time), ``coherence`` (in the loop's band), ``band_low_hz``,
        ``band_high_hz``, ``acausal_share`` (of the response's energy at negative lags),
        ``windows_total``, ``windows_excited``, ``window_s``, ``horizon_s``,
        ``dt_s``, ``duration_s``, ``resampled`` (1.0 if the times were not uniform).
    rise_time_s, overshoot_pct, settling_time_s : float or None
        The estimate's figures; ``None`` when not excited or when the figure does not exist
        (never rose, never settled).
    """

    t_s: np.ndarray
    y: np.ndarray
    spread: np.ndarray
    windows: int
    excited: bool
    reason: str | None
    evidence: dict[str, float] = field(default_factory=dict)
    rise_time_s: float | None = None
    overshoot_pct: float | None = None
    settling_time_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (standard: a non-finite figure is ``None``)."""
        return {
            "excited": self.excited,
            "reason": self.reason,
            "windows": self.windows,
            "rise_time_s": self.rise_time_s,
            "overshoot_pct": self.overshoot_pct,
            "settling_time_s": self.settling_time_s,
            "evidence": {k: _plain(v) for k, v in self.evidence.items()},
            "step_response": {
                "t_s": [float(v) for v in self.t_s],
                "y": [_plain(float(v)) for v in self.y],
                "spread": [_plain(float(v)) for v in self.spread],
            },
        }


def _plain(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _signals(t_s: object, **series: object) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    # finite 1-D arrays of one length, the times non-decreasing
    t = _array("t_s", t_s)
    out = {}
    for name, values in series.items():
        a = _array(name, values)
        if a.shape[0] != t.shape[0]:
            raise ValueError(
                f"{name} must have one value per time (len(t_s) = {t.shape[0]}), got {a.shape[0]}"
            )
        out[name] = a
    for name, a in (("t_s", t), *out.items()):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ValueError(f"{name} must be finite, got {name}[{bad[0]}] = {a[bad[0]]!r}")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0])
        raise ValueError(
            f"t_s must be non-decreasing, got t_s[{i}] = {t[i]!r}, t_s[{i + 1}] = {t[i + 1]!r}"
        )
    return t, out


def _uniform(
    t: np.ndarray, series: dict[str, np.ndarray]
) -> tuple[float, dict[str, np.ndarray], bool]:
    # the sample period and the series on a uniform grid (interpolated if the times are not)
    steps = np.diff(t)
    steps = steps[steps > 0]
    if steps.size == 0:
        raise ValueError("t_s must span a time: every sample has the same time")
    dt = float(np.median(steps))
    if t.size > 1 and float(np.max(np.abs(np.diff(t) - dt))) <= 0.01 * dt:
        return dt, series, False
    grid = t[0] + dt * np.arange(math.floor((t[-1] - t[0]) / dt) + 1)
    keep = np.concatenate(([True], np.diff(t) > 0))
    return dt, {k: np.interp(grid, t[keep], v[keep]) for k, v in series.items()}, True


def measurement_noise(measurement: object) -> float:
    """The white noise on a signal, from its second differences (robust: a median).

    For white noise of standard deviation ``sigma`` the second difference has the variance
    ``6 sigma^2``; a signal that is smooth at the sampling rate adds little to it. The median
    absolute value, divided by 0.6745 (the normal distribution's), makes it insensitive to steps
    and spikes.

    Parameters
    ----------
    measurement : array_like
        The samples, one-dimensional, uniform in time, at least 3.

    Returns
    -------
    float
        The estimated noise standard deviation [units of the signal].
    """
    y = _array("measurement", measurement)
    if y.size < 3:
        raise ValueError(f"measurement needs at least 3 samples, got {y.size}")
    d2 = np.diff(y, 2)
    return float(np.median(np.abs(d2)) / 0.6745 / math.sqrt(6.0))


def _lengths(dt: float, window_s: float | None, horizon_s: float | None) -> tuple[float, float]:
    if window_s is not None:
        window_s = _validate.positive("window_s", window_s)
    if horizon_s is not None:
        horizon_s = _validate.positive("horizon_s", horizon_s)
    if horizon_s is None:
        horizon_s = DEFAULT_HORIZON_S if window_s is None else window_s / WINDOW_HORIZONS
    if window_s is None:
        window_s = WINDOW_HORIZONS * horizon_s
    if not horizon_s < window_s:
        raise ValueError(
            f"horizon_s must be shorter than window_s, got horizon_s = {horizon_s!r}, "
            f"window_s = {window_s!r}"
        )
    if window_s < 8 * dt:
        raise ValueError(
            f"window_s must hold at least 8 samples of dt = {dt:g} s, got {window_s!r}"
        )
    return window_s, horizon_s


def estimate_step_response(
    t_s: object,
    setpoint: object,
    measurement: object,
    *,
    window_s: float | None = None,
    horizon_s: float | None = None,
) -> StepEstimate:
    """The closed loop's step response from setpoint to measurement, by windowed deconvolution.

    See the module docstring for the method and for when the estimate is refused
    (``excited=False``, with the reason and the figures).

    Parameters
    ----------
    t_s : array_like
        Sample times [s], finite and non-decreasing; non-uniform times are interpolated onto a
        uniform grid of their median interval.
    setpoint : array_like
        The loop's setpoint, one value per time [units of the measurement].
    measurement : array_like
        What the loop controls, one value per time.
    window_s : float or None
        Window length [s], > 0; ``None``: eight horizons.
    horizon_s : float or None
        Length of the estimated response [s], > 0 and shorter than the window; ``None``: an
        eighth of ``window_s``, or 0.5 s (a rate loop's) when neither is given.

    Returns
    -------
    StepEstimate
        The response, its spread, its figures, and whether it can be trusted.

    Raises
    ------
    TypeError, ValueError
        For arrays that are not real, of different lengths, with a non-finite sample, times
        that go back, or lengths out of range.
    """
    from scipy import signal

    t, s = _signals(t_s, setpoint=setpoint, measurement=measurement)
    dt, s, resampled = _uniform(t, s)
    x, y = s["setpoint"], s["measurement"]
    window_s, horizon_s = _lengths(dt, window_s, horizon_s)
    n = x.size
    n_win = round(window_s / dt)
    n_h = round(horizon_s / dt) + 1
    hop = max(1, n_win // 2)
    noise = measurement_noise(y) if n >= 3 else 0.0
    evidence: dict[str, float] = {
        "window_s": n_win * dt,
        "horizon_s": (n_h - 1) * dt,
        "dt_s": dt,
        "duration_s": (n - 1) * dt,
        "noise_std": noise,
        "setpoint_std": float(np.std(x)),
        "resampled": 1.0 if resampled else 0.0,
    }
    sp_std = evidence["setpoint_std"]
    evidence["snr"] = sp_std / noise if noise > 0 else (math.inf if sp_std > 0 else 0.0)
    t_out = dt * np.arange(n_h)
    empty = np.zeros(0)
    if n < n_win:
        evidence.update(windows_total=0.0, windows_excited=0.0)
        return StepEstimate(
            empty, empty, empty, 0, False,
            f"the log holds {(n - 1) * dt:.3g} s, shorter than one window of {n_win * dt:.3g} s "
            f"(at least {MIN_WINDOWS} half-overlapping windows are needed)",
            evidence,
        )  # fmt: skip

    taper = np.hanning(n_win)
    starts = range(0, n - n_win + 1, hop)
    noise_power = noise**2 * float(np.sum(taper**2))
    threshold = MIN_SNR * noise
    steps: list[np.ndarray] = []
    weights: list[float] = []
    ahead: list[np.ndarray] = []
    for k in starts:
        xw, yw = x[k : k + n_win], y[k : k + n_win]
        std = float(np.std(xw))
        if std <= threshold or std == 0.0:
            continue
        xf = np.fft.rfft(signal.detrend(xw) * taper)
        yf = np.fft.rfft(signal.detrend(yw) * taper)
        px = np.abs(xf) ** 2
        lam = noise_power + _FLOOR * float(np.mean(px))
        full = np.fft.irfft(np.conj(xf) * yf / (px + lam), n_win)
        # a causal loop has no response at negative lags: what the estimate holds there over
        # a horizon is its error at the window's lowest frequencies, as large at the positive
        # lags next to them; taken off (else the step response drifts as a ramp)
        h = full[:n_h] - np.mean(full[n_win - n_h + 1 :])
        steps.append(np.cumsum(h))
        weights.append(std)
        # the response at negative lags (the measurement ahead of the setpoint), same length
        ahead.append(full[n_win - n_h + 1 :])
    total = len(starts)
    evidence.update(windows_total=float(total), windows_excited=float(len(steps)))

    # the setpoint's band: where its power is above the measurement noise's (white)
    nper = min(n_win, n)
    f, pxx = signal.welch(x - np.mean(x), fs=1.0 / dt, nperseg=nper)
    noise_psd = 2.0 * noise**2 * dt
    above = np.flatnonzero(pxx > max(noise_psd, 1e-12 * float(np.max(pxx, initial=0.0))))
    evidence["setpoint_bandwidth_hz"] = float(f[above[-1]]) if above.size else 0.0

    if steps:
        w = np.asarray(weights)
        # the windows' mean impulse response on both sides of 0 (the noise averages out)
        neg = np.sum(w[:, None] * np.asarray(ahead), axis=0) / float(np.sum(w))
        pos = np.diff(np.sum(w[:, None] * np.asarray(steps), axis=0) / float(np.sum(w)),
                      prepend=0.0)  # fmt: skip
        e_neg, e_pos = float(np.sum(neg**2)), float(np.sum(pos**2))
        evidence["acausal_share"] = e_neg / (e_neg + e_pos) if e_neg + e_pos > 0 else 0.0
        stack = np.asarray(steps)
        mean = np.sum(w[:, None] * stack, axis=0) / float(np.sum(w))
        spread = np.sqrt(np.sum(w[:, None] * (stack - mean) ** 2, axis=0) / float(np.sum(w)))
    else:
        mean = spread = np.zeros(n_h)
    m = step_metrics(t_out, mean, step=1.0, initial=0.0, settling_band=SETTLING_BAND)
    rise = m.rise_time
    loop_bw = 0.35 / rise if math.isfinite(rise) and rise > 0 else math.nan
    evidence["loop_bandwidth_hz"] = loop_bw

    # coherence in the loop's band, weighted by the setpoint's power there
    fc, coh = signal.coherence(x, y, fs=1.0 / dt, nperseg=nper)
    lo = 1.0 / (n_win * dt)
    hi = loop_bw if math.isfinite(loop_bw) else 0.5 / dt
    hi = max(min(hi, 0.5 / dt), 2.0 * lo)
    band = (fc >= lo) & (fc <= hi)
    wsum = float(np.sum(pxx[band]))
    coherence = float(np.sum(coh[band] * pxx[band]) / wsum) if wsum > 0 else 0.0
    evidence.update(coherence=coherence, band_low_hz=lo, band_high_hz=hi)

    reason: str | None = None
    if noise > 0 and sp_std < MIN_SNR * noise:
        reason = (
            f"the setpoint hardly moves: its std {sp_std:.3g} is {sp_std / noise:.2g} x the "
            f"measurement noise {noise:.3g} (needs {MIN_SNR:g} x)"
        )
    elif len(steps) < MIN_WINDOWS:
        reason = (
            f"only {len(steps)} of {total} windows of {n_win * dt:.3g} s have a setpoint that "
            f"moves more than {MIN_SNR:g} x the measurement noise ({noise:.3g}; the setpoint's "
            f"std is {sp_std:.3g}): at least {MIN_WINDOWS} are needed"
        )
    elif coherence < MIN_COHERENCE:
        reason = (
            f"the measurement does not follow the setpoint: their coherence is {coherence:.2f} "
            f"in {lo:.3g}-{hi:.3g} Hz (needs {MIN_COHERENCE:g}; setpoint std {sp_std:.3g}, "
            f"measurement noise {noise:.3g})"
        )
    elif evidence.get("acausal_share", 0.0) > MAX_ACAUSAL:
        reason = (
            f"the measurement leads the setpoint: {100 * evidence['acausal_share']:.0f} % of the "
            f"estimated response lies at negative lags (at most {100 * MAX_ACAUSAL:.0f} % "
            "allowed): the setpoint follows the measurement (a hand-moved vehicle, an outer "
            "loop), it does not drive it"
        )
    if reason is not None:
        return StepEstimate(t_out, mean, spread, len(steps), False, reason, evidence)
    if math.isfinite(loop_bw) and evidence["setpoint_bandwidth_hz"] < loop_bw:
        reason = (
            f"caveat: the setpoint excites up to {evidence['setpoint_bandwidth_hz']:.3g} Hz only, "
            f"below the loop's estimated bandwidth of {loop_bw:.3g} Hz: the fast part of the "
            "response is regularised towards 0"
        )
    return StepEstimate(
        t_out,
        mean,
        spread,
        len(steps),
        True,
        reason,
        evidence,
        rise_time_s=_plain(m.rise_time),
        overshoot_pct=_plain(m.overshoot_pct),
        settling_time_s=_plain(m.settling_time),
    )


@dataclass(frozen=True)
class DerivativeNoise:
    """The noise in a loop's derivative path (see :func:`loop_report`).

    Attributes
    ----------
    source : str
        ``"d_term"`` (the PID's D term) or ``"measurement_derivative"`` (the finite-difference
        derivative of the measurement, [units/s]).
    f_hz : numpy.ndarray
        Frequencies of the spectrum [Hz].
    psd : numpy.ndarray
        Welch power spectral density, one-sided [units^2/Hz].
    rms : float
        RMS of the signal after removing its mean [units].
    peak_hz : float
        Where the spectrum peaks (above the lowest bin) [Hz].
    band_hz : tuple of float
        The band that holds :data:`D_BAND_SHARE` of the power (from its 10 % to its 90 %
        cumulative point) [Hz].
    """

    source: str
    f_hz: np.ndarray
    psd: np.ndarray
    rms: float
    peak_hz: float
    band_hz: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (the spectrum left out)."""
        return {
            "source": self.source,
            "rms": _plain(self.rms),
            "peak_hz": _plain(self.peak_hz),
            "band_hz": [_plain(self.band_hz[0]), _plain(self.band_hz[1])],
        }


@dataclass(frozen=True)
class LoopReport:
    """A loop's health from its log (see :func:`loop_report`).

    Attributes
    ----------
    tracking_rms, tracking_max : float
        RMS and largest ``|setpoint - measurement|``.
    dt_median_s, dt_std_s, dt_max_s : float
        The sample intervals: median, standard deviation, largest [s].
    late_share : float
        Share of the intervals longer than 1.5 median intervals.
    saturation_share : float or None
        Share of the samples whose command is at a limit (within 0.1 % of the range);
        ``None`` without a command or limits (see ``reasons``).
    derivative_noise : DerivativeNoise or None
        The derivative path's spectrum; ``None`` for too short a log.
    reasons : dict of str to str
        Why a figure is ``None``.
    """

    tracking_rms: float
    tracking_max: float
    dt_median_s: float
    dt_std_s: float
    dt_max_s: float
    late_share: float
    saturation_share: float | None
    derivative_noise: DerivativeNoise | None
    reasons: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (standard: ``None`` and a reason where a figure is missing)."""
        return {
            "tracking_rms": _plain(self.tracking_rms),
            "tracking_max": _plain(self.tracking_max),
            "dt_median_s": _plain(self.dt_median_s),
            "dt_std_s": _plain(self.dt_std_s),
            "dt_max_s": _plain(self.dt_max_s),
            "late_share": _plain(self.late_share),
            "saturation_share": self.saturation_share,
            "derivative_noise": (
                None if self.derivative_noise is None else self.derivative_noise.to_dict()
            ),
            "reasons": dict(self.reasons),
        }


def _spectrum(source: str, v: np.ndarray, dt: float) -> DerivativeNoise:
    from scipy import signal

    v = v - np.mean(v)
    f, p = signal.welch(v, fs=1.0 / dt, nperseg=min(v.size, 256))
    rms = float(np.sqrt(np.mean(v**2)))
    if p.size < 2 or float(np.sum(p[1:])) <= 0:
        return DerivativeNoise(source, f, p, rms, math.nan, (math.nan, math.nan))
    peak = float(f[1 + int(np.argmax(p[1:]))])
    c = np.cumsum(p[1:]) / float(np.sum(p[1:]))
    edge = (1.0 - D_BAND_SHARE) / 2.0
    lo = float(f[1 + int(np.searchsorted(c, edge))])
    hi = float(f[1 + min(int(np.searchsorted(c, 1.0 - edge)), c.size - 1)])
    return DerivativeNoise(source, f, p, rms, peak, (lo, hi))


def loop_report(
    t_s: object,
    setpoint: object,
    measurement: object,
    *,
    command: object = None,
    limits: tuple[float, float] | None = None,
    d_term: object = None,
) -> LoopReport:
    """Tracking error, timing jitter, saturation share and the derivative path's noise.

    Parameters
    ----------
    t_s : array_like
        Sample times [s], finite and non-decreasing (as logged: the jitter is read from them).
    setpoint, measurement : array_like
        The loop's setpoint and measurement, one value per time.
    command : array_like or None
        The controller's output, one value per time; ``None``: no saturation share.
    limits : (float, float) or None
        The command's limits ``(low, high)``; ``None``: no saturation share.
    d_term : array_like or None
        The PID's D term, one value per time; ``None``: the spectrum is the measurement's
        finite-difference derivative's.

    Returns
    -------
    LoopReport
        The figures.

    Raises
    ------
    TypeError, ValueError
        For arrays that are not real, of different lengths, with a non-finite sample, times
        that go back, or limits that are not ``low < high``.
    """
    series: dict[str, object] = {"setpoint": setpoint, "measurement": measurement}
    if command is not None:
        series["command"] = command
    if d_term is not None:
        series["d_term"] = d_term
    t, s = _signals(t_s, **series)
    if t.size < 2:
        raise ValueError(f"t_s needs at least 2 samples, got {t.size}")
    reasons: dict[str, str] = {}
    te = tracking_error(s["setpoint"] - s["measurement"])
    steps = np.diff(t)
    dt_med = float(np.median(steps))
    late = float(np.mean(steps > 1.5 * dt_med))
    sat: float | None = None
    if command is None or limits is None:
        reasons["saturation_share"] = (
            "no command in the log" if command is None else "no command limits given"
        )
    else:
        lo, hi = _validate.limits("limits", limits, finite_bounds=True)
        u = s["command"]
        if lo is None and hi is None:
            reasons["saturation_share"] = "the command has no limits"
        else:
            span = (hi - lo) if lo is not None and hi is not None else abs(lo or hi or 0.0)
            tol = 1e-3 * span
            at = np.zeros(u.size, dtype=bool)
            if hi is not None:
                at |= u >= hi - tol
            if lo is not None:
                at |= u <= lo + tol
            sat = float(np.mean(at))
    dn: DerivativeNoise | None = None
    if dt_med <= 0:
        reasons["derivative_noise"] = "the times do not advance"
    elif "d_term" in s:
        dn = _spectrum("d_term", _uniform(t, {"d": s["d_term"]})[1]["d"], dt_med)
    else:
        m = _uniform(t, {"m": s["measurement"]})[1]["m"]
        dn = _spectrum("measurement_derivative", np.diff(m) / dt_med, dt_med)
    return LoopReport(
        tracking_rms=te.rms,
        tracking_max=te.max_abs,
        dt_median_s=dt_med,
        dt_std_s=float(np.std(steps)),
        dt_max_s=float(np.max(steps)),
        late_share=late,
        saturation_share=sat,
        derivative_noise=dn,
        reasons=reasons,
    )
