"""Tuning from a log: the plant identified from closed-loop data, gains by the rules, the reports.

:func:`tune_from_log` takes a loop's log (a :class:`robustpid.logs.LoopSignals`, or the arrays
``(t_s, setpoint, measurement, command)``) and

1. refuses, with the reason, a log that cannot identify anything: a vehicle that did not fly
   (``LoopSignals.flying`` is ``False``: the reason from the log's own evidence), a setpoint
   that does not excite the loop (:func:`robustpid.analysis.closedloop.estimate_step_response`'s
   ``excited`` and ``reason``), a command that does not move, or a model that explains too
   little of the measurement;
2. takes the command from the log, or rebuilds it from the controller's gains and the error
   (``kp e + ki integral(e) - kd d(measurement)/dt + kff setpoint``: derivative on the
   measurement, as PX4's rate controller and :class:`robustpid.PID` do it);
3. identifies the plant from command to measurement (:func:`identify_from_log`): a first-order
   lag with dead time (FOPDT, ``K e^{-L s} / (T s + 1)``) or an integrator with a lag (a rate
   loop's plant, ``K e^{-L s} / (s (T s + 1))``), the one with the smaller residual when
   ``model="auto"``;
4. proposes gains with a rule of :mod:`robustpid.tuning.rules` (AMIGO's PID rule by default; an
   integrator with a lag is handed to the rules as an IPDT whose dead time includes the lag,
   the usual reduction, which makes the proposal cautious) and
5. judges the current and the proposed gains on the identified model with
   :func:`robustpid.tuning.robustness_report` (a unit setpoint step, and a load step at the
   plant's input of the size the log's command moves by: its standard deviation).

**The fit.** On closed-loop data the command carries the measurement noise back in: the model
is therefore simulated from the command (output error), never regressed on the measurement's
differences, and its output at a sample depends on the command of earlier samples only, which
that sample's noise has not touched, so the noise does not bias the fit. For each delay (whole
samples) and lag the response to the command is computed by a recursive filter; the gain, the
offsets and the lag's unknown initial state then follow by linear least squares, and the lag
and the delay are found on a grid and refined in turn. An integrator's output drifts with any
bias of the command (a trim, a load); its fit gives each tenth of the record its own start
value and bias. A command that holds one level, steps once and holds another (a bump test) is
fitted by :func:`robustpid.tuning.fit_fopdt` or :func:`robustpid.tuning.fit_ipdt`, the step
test's fitters.

The data's quality is stated in ``LogTuning.quality``: the fit's normalised RMS residual
(RMS residual over the measurement's standard deviation), the samples, the command's standard
deviation, and the step estimate's evidence (setpoint excitation, coherence).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustpid import _validate
from robustpid.tuning.models import FOPDT, IPDT, Model, PIDGains
from robustpid.tuning.report import RobustnessReport, robustness_report
from robustpid.tuning.rules import MODEL_RULES, model_rule

__all__ = [
    "MAX_NRMSE",
    "MODEL_KINDS",
    "IdentifiedModel",
    "LogTuning",
    "identify_from_log",
    "tune_from_log",
]

#: the models :func:`identify_from_log` fits; ``"auto"`` picks the better
MODEL_KINDS = ("fopdt", "integrator_lag")
#: the largest normalised RMS residual of a fit that :func:`tune_from_log` tunes on
MAX_NRMSE = 0.5
#: the fit's grids: lags and delays tried before refining
_N_LAGS = 16
_N_DELAYS = 12
#: an integrator's fit: the record in this many pieces, each with its own start and bias
_SEGMENTS = 10


def _plain(value: float) -> float | None:
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class IdentifiedModel:
    """A plant model fitted to a log (see :func:`identify_from_log`).

    Attributes
    ----------
    kind : str
        ``"fopdt"`` (``K e^{-L s} / (T s + 1)``) or ``"integrator_lag"`` (``K e^{-L s} /
        (s (T s + 1))``).
    gain : float
        ``K`` [measurement per command; per second for the integrator].
    time_constant : float
        ``T`` [s].
    delay : float
        ``L`` [s].
    nrmse : float
        RMS residual over the measurement's standard deviation (0: a perfect fit, 1: no better
        than its mean).
    rms_residual : float
        RMS residual [measurement units].
    method : str
        ``"output_error"`` (the general fit) or ``"bump_test"`` (a single step, by the step
        test's fitters).
    """

    kind: str
    gain: float
    time_constant: float
    delay: float
    nrmse: float
    rms_residual: float
    method: str = "output_error"

    @property
    def model(self) -> Model:
        """The transfer function, for :func:`robustpid.tuning.robustness_report`."""
        if self.kind == "fopdt":
            return FOPDT(self.gain, self.time_constant, self.delay).model()
        den = (self.time_constant, 1.0, 0.0) if self.time_constant > 0 else (1.0, 0.0)
        return Model((self.gain,), den, self.delay, "integrator_lag")

    def rule_model(self) -> FOPDT | IPDT:
        """The model the tuning rules take: the FOPDT, or an IPDT with the lag in its delay."""
        if self.kind == "fopdt":
            return FOPDT(self.gain, self.time_constant, self.delay)
        return IPDT(self.gain, self.delay + self.time_constant)

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (a non-finite figure is ``None``)."""
        return {
            "kind": self.kind,
            "gain": _plain(self.gain),
            "time_constant_s": _plain(self.time_constant),
            "delay_s": _plain(self.delay),
            "nrmse": _plain(self.nrmse),
            "rms_residual": _plain(self.rms_residual),
            "method": self.method,
        }

    def format(self) -> str:
        """One line for a terminal."""
        shape = "/ (T s + 1)" if self.kind == "fopdt" else "/ (s (T s + 1))"
        return (
            f"model {self.kind}: K e^(-L s) {shape} with K = {self.gain:.4g}, T = "
            f"{self.time_constant:.4g} s, L = {self.delay:.4g} s; fit residual "
            f"{100 * self.nrmse:.1f} % of the measurement's std ({self.method})"
        )


@dataclass(frozen=True)
class LogTuning:
    """What :func:`tune_from_log` found.

    Attributes
    ----------
    refused : str or None
        Why no model or no gains could be had (one sentence with the figures); ``None``: tuned.
    model : IdentifiedModel or None
        The model chosen.
    candidates : dict of str to IdentifiedModel
        Every model fitted, by kind.
    current : PIDGains or None
        The controller's gains in the log (or given).
    proposed : PIDGains or None
        The rule's gains on the model.
    current_report, proposed_report : RobustnessReport or None
        Their robustness on the model.
    quality : dict of str to float
        ``nrmse``, ``samples``, ``duration_s``, ``dt_s``, ``command_std``, and the step
        estimate's ``setpoint_std``, ``noise_std``, ``snr``, ``coherence`` where it ran.
    notes : tuple of str
        How the command was had, how the rule saw the model, caveats.
    """

    refused: str | None
    model: IdentifiedModel | None = None
    candidates: dict[str, IdentifiedModel] = field(default_factory=dict)
    current: PIDGains | None = None
    proposed: PIDGains | None = None
    current_report: RobustnessReport | None = None
    proposed_report: RobustnessReport | None = None
    quality: dict[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (standard: non-finite figures are ``None``)."""
        plain = _plain
        return {
            "refused": self.refused,
            "model": None if self.model is None else self.model.to_dict(),
            "candidates": {k: m.to_dict() for k, m in self.candidates.items()},
            "current": None if self.current is None else self.current.to_dict(),
            "proposed": None if self.proposed is None else self.proposed.to_dict(),
            "current_report": (
                None if self.current_report is None else self.current_report.to_dict()
            ),
            "proposed_report": (
                None if self.proposed_report is None else self.proposed_report.to_dict()
            ),
            "quality": {k: plain(v) for k, v in self.quality.items()},
            "notes": list(self.notes),
        }

    def format(self) -> str:
        """Lines for a terminal: the refusal, or the model, the data's quality and the reports."""
        q = self.quality
        lines = []
        if self.refused is not None:
            lines.append(f"refused: {self.refused}")
        if self.model is not None:
            lines.append(self.model.format())
        if q:
            parts = [f"{q.get('samples', 0):.0f} samples over {q.get('duration_s', 0):.3g} s"]
            if "snr" in q:
                parts.append(f"setpoint std {q['setpoint_std']:.3g} ({q['snr']:.3g} x noise)")
            if "coherence" in q:
                parts.append(f"coherence {q['coherence']:.2f}")
            lines.append("data: " + ", ".join(parts))
        for title, report in (("current", self.current_report), ("proposed", self.proposed_report)):
            if report is not None:
                lines.append(f"-- {title} --")
                lines.append(report.format())
        lines.extend(f"note: {n}" for n in self.notes)
        return "\n".join(lines)


def _lag(u: np.ndarray, a: float) -> np.ndarray:
    # v[k+1] = a v[k] + (1 - a) u[k], v[0] = u[0]: a first-order lag, sampled with a hold
    from scipy.signal import lfilter

    out = np.empty_like(u)
    out[0] = u[0]
    out[1:] = lfilter([1.0 - a], [1.0, -a], u[:-1], zi=[a * u[0]])[0]
    return out


def _delayed(u: np.ndarray, d: int) -> np.ndarray:
    if d <= 0:
        return u
    return np.concatenate((np.full(d, u[0]), u[:-d]))


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    # without BLAS: its threads cost more than they save on a busy machine for these sizes
    return float(np.sum(a * b))


def _segment_size(n: int) -> int:
    # an integrator's fit: pieces of equal length (the record's remainder joins none)
    return max(n // _SEGMENTS, min(n, 50))


def _regress(
    kind: str, z: np.ndarray, f: np.ndarray, y: np.ndarray, dt: float
) -> tuple[float, np.ndarray]:
    # the gain (of z) and the lag's unknown start (f) by least squares after projecting out the
    # offsets; (gain, fitted y) on the samples fitted (all for the FOPDT, whole pieces for the
    # integrator)
    if kind == "fopdt":
        n = y.size

        def project(v: np.ndarray) -> np.ndarray:
            return np.asarray(v - v.mean())

    else:  # the integrator: per piece a start value and a bias (a ramp), the gain shared
        size = _segment_size(y.size)
        m = y.size // size
        n = m * size
        tt = np.arange(size) * dt
        tt = tt - tt.mean()
        tn = tt / math.sqrt(_dot(tt, tt))

        def project(v: np.ndarray) -> np.ndarray:
            a = v[:n].reshape(m, size)
            a = a - a.mean(axis=1, keepdims=True)
            return np.asarray(a - (a * tn).sum(axis=1, keepdims=True) * tn).ravel()

    zc, fc, yc = project(z), project(f), project(y)
    szz, sff, szf = _dot(zc, zc), _dot(fc, fc), _dot(zc, fc)
    szy, sfy = _dot(zc, yc), _dot(fc, yc)
    det = szz * sff - szf * szf
    if det > 1e-12 * szz * sff and szz > 0:
        k = (sff * szy - szf * sfy) / det
        c = (szz * sfy - szf * szy) / det
    else:
        k, c = (szy / szz if szz > 0 else 0.0), 0.0
    return k, y[:n] - (yc - k * zc - c * fc)


def _response(
    kind: str, u: np.ndarray, tc: float, d: int, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    # the model's response to the command from a lag at rest at u[0], and the free response
    # of the lag's start (its unknown initial state): (z, f)
    a = math.exp(-dt / tc) if tc > 0 else 0.0
    v = _lag(_delayed(u, d), a)
    free = np.exp(np.arange(u.size) * (-dt / tc)) if tc > 0 else np.eye(1, u.size)[0]
    if kind == "fopdt":
        return v, free
    # integrate the lag's output (held over each sample): z[k] = dt sum_{j<k} v[j]
    z = np.empty_like(v)
    z[0] = 0.0
    np.cumsum(v[:-1] * dt, out=z[1:])
    fz = np.empty_like(free)
    fz[0] = 0.0
    np.cumsum(free[:-1] * dt, out=fz[1:])
    return z, fz


def _fit_oe(
    kind: str, t: np.ndarray, u: np.ndarray, y: np.ndarray, dt: float, max_delay_s: float
) -> IdentifiedModel:
    from scipy.optimize import minimize_scalar

    span = float(t[-1] - t[0])
    sd = float(np.std(y))
    d_max = max(1, min(round(max_delay_s / dt), y.size // 4))
    delays = np.unique(np.round(np.geomspace(1, d_max, _N_DELAYS)).astype(int))
    delays = np.concatenate(([0], delays))
    t_hi = span / 2 if kind == "fopdt" else span / (2 * _SEGMENTS)
    lags = np.geomspace(dt / 2, max(t_hi, dt), _N_LAGS)

    def cost(tc: float, d: int) -> float:
        _, fit = _regress(kind, *_response(kind, u, tc, d, dt), y, dt)
        return float(np.mean((y[: fit.size] - fit) ** 2))

    grid = np.array([[cost(tc, int(d)) for tc in lags] for d in delays])
    i, j = np.unravel_index(int(np.argmin(grid)), grid.shape)
    # refine the lag and the delay in turn (they trade against each other): the lag between
    # its grid neighbours, the delay sample by sample between its own
    lo_d = int(delays[max(i - 1, 0)])
    hi_d = int(delays[min(i + 1, delays.size - 1)])
    step = max(1, (hi_d - lo_d) // 40)
    lo_t = math.log(lags[max(j - 2, 0)])
    hi_t = math.log(lags[min(j + 2, lags.size - 1)])
    best_d, tc = int(delays[i]), float(lags[j])
    for _ in range(3):
        res = minimize_scalar(
            lambda lt, d=best_d: cost(math.exp(lt), d), bounds=(lo_t, hi_t), method="bounded",
            options={"xatol": 1e-3},
        )  # fmt: skip
        tc = float(math.exp(res.x))
        d_new = min(range(lo_d, hi_d + 1, step), key=lambda d: cost(tc, d))
        if d_new == best_d:
            break
        best_d = d_new
    k, fit = _regress(kind, *_response(kind, u, tc, best_d, dt), y, dt)
    rms = float(np.sqrt(np.mean((y[: fit.size] - fit) ** 2)))
    # the FOPDT's recursion is the exact zero-order-hold sampling of its lag; the integrator's
    # sums the lag's output held over each sample, half a sample later than the exact hold
    delay = best_d * dt + (0.5 * dt if kind == "integrator_lag" else 0.0)
    return IdentifiedModel(kind, k, tc, delay, rms / sd if sd > 0 else math.inf, rms)


def _one_step(u: np.ndarray) -> bool:
    # a bump test's command: one level, one step, another level
    du = np.abs(np.diff(u))
    if du.size == 0 or float(du.max()) == 0.0:
        return False
    big = du > 1e-6 * float(np.max(np.abs(u)) or 1.0)
    return int(np.count_nonzero(big)) == 1


def identify_from_log(
    t_s: object,
    command: object,
    measurement: object,
    *,
    model: str = "auto",
    max_delay_s: float | None = None,
) -> dict[str, IdentifiedModel]:
    """Fit the plant from command to measurement: FOPDT and/or an integrator with a lag.

    See the module docstring for the method.

    Parameters
    ----------
    t_s : array_like
        Sample times [s], finite, uniform (to 1 %), at least 20.
    command : array_like
        The controller's output (the plant's input), one value per time.
    measurement : array_like
        The plant's output, one value per time.
    model : {"auto", "fopdt", "integrator_lag"}
        Which model to fit; ``"auto"``: both.
    max_delay_s : float or None
        The longest dead time tried [s], > 0; ``None``: a tenth of the record.

    Returns
    -------
    dict of str to IdentifiedModel
        The fits by kind, the better (smaller ``nrmse``) first.

    Raises
    ------
    TypeError, ValueError
        For arrays that are not real, finite and of one length, times that are not uniform,
        or an unknown ``model``.
    """
    kind = _validate.choice("model", model, ("auto", *MODEL_KINDS))
    t, u, y = (_series(name, v) for name, v in (("t_s", t_s), ("command", command),
                                               ("measurement", measurement)))  # fmt: skip
    if not (u.size == t.size and y.size == t.size):
        raise ValueError(
            f"command and measurement must have one value per time (len(t_s) = {t.size}), "
            f"got {u.size} and {y.size}"
        )
    if t.size < 20:
        raise ValueError(f"t_s needs at least 20 samples, got {t.size}")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0 or float(np.max(np.abs(steps - dt))) > 0.01 * dt:
        raise ValueError("t_s must be uniform (to 1 % of its median interval): resample first")
    span = float(t[-1] - t[0])
    max_delay = span / 10 if max_delay_s is None else _validate.positive("max_delay_s", max_delay_s)
    kinds = MODEL_KINDS if kind == "auto" else (kind,)
    fits: dict[str, IdentifiedModel] = {}
    if _one_step(u):
        from robustpid.tuning.identify import fit_fopdt, fit_ipdt

        sd = float(np.std(y))
        for k in kinds:
            f = fit_fopdt(t, u, y) if k == "fopdt" else fit_ipdt(t, u, y)
            m = f.model
            tc = m.time_constant if isinstance(m, FOPDT) else 0.0
            fits[k] = IdentifiedModel(
                k, m.gain, tc, m.delay, f.rms_residual / sd if sd > 0 else math.inf,
                f.rms_residual, "bump_test",
            )  # fmt: skip
    else:
        for k in kinds:
            fits[k] = _fit_oe(k, t, u, y, dt, max_delay)
    return dict(sorted(fits.items(), key=lambda kv: kv[1].nrmse))


def _series(name: str, values: object) -> np.ndarray:
    if isinstance(values, (str, bytes)) or values is None:
        raise TypeError(f"{name} must be an array of real numbers, got {values!r}")
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got {values!r}") from None
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ValueError(f"{name} must be finite, got {name}[{bad[0]}] = {a[bad[0]]!r}")
    return a


_GAIN_KEYS = ("kp", "ki", "kd", "kff")


def _gains(value: object) -> dict[str, float]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise TypeError(f"gains must be a mapping such as {{'kp': 0.1, 'ki': 0.2}}, got {value!r}")
    out = {}
    for key, v in value.items():
        if key not in (*_GAIN_KEYS, "d_cutoff_hz"):
            raise ValueError(
                f"gains: unknown key {key!r}; allowed: {', '.join(_GAIN_KEYS)}, d_cutoff_hz"
            )
        if v is None:
            continue
        out[key] = (
            _validate.positive(f"gains[{key!r}]", v)
            if key == "d_cutoff_hz"
            else _validate.nonnegative(f"gains[{key!r}]", v)
        )
    return out


def _reconstruct(g: dict[str, float], t: np.ndarray, sp: np.ndarray, y: np.ndarray) -> np.ndarray:
    # kp e + ki integral(e) - kd dy/dt + kff sp (backward Euler, as robustpid.PID)
    dt = np.diff(t, prepend=t[0])
    e = sp - y
    integral = np.cumsum(e * dt)
    dy = np.zeros_like(y)
    dy[1:] = np.diff(y) / np.where(dt[1:] > 0, dt[1:], 1.0)
    return (
        g.get("kp", 0.0) * e
        + g.get("ki", 0.0) * integral
        - g.get("kd", 0.0) * dy
        + g.get("kff", 0.0) * sp
    )


def tune_from_log(
    signals: Any,
    *,
    gains: Mapping[str, float] | None = None,
    model: str = "auto",
    rule: str = "amigo_pid",
    derivative_cutoff_hz: float | None = None,
    window_s: float | None = None,
    horizon_s: float | None = None,
) -> LogTuning:
    """Identify the plant from a loop's log, propose gains, and report on both gain sets.

    See the module docstring for each step and when it refuses.

    Parameters
    ----------
    signals : LoopSignals or tuple
        A :class:`robustpid.logs.LoopSignals` (its ``t_s``, ``setpoint``, ``measurement``,
        ``command`` (or ``None``), ``gains``, ``flying`` and ``flying_reason`` are read), or
        ``(t_s, setpoint, measurement, command)`` arrays on one uniform grid (``command`` may
        be ``None``: rebuilt from the gains).
    gains : mapping or None
        The controller's gains (``kp``, ``ki``, ``kd``, ``kff``, and optionally
        ``d_cutoff_hz``), overriding those of ``signals``; needed when the log has no command.
    model : {"auto", "fopdt", "integrator_lag"}
        The plant model; ``"auto"``: the better fit.
    rule : str
        A rule of :data:`robustpid.tuning.rules.MODEL_RULES`.
    derivative_cutoff_hz : float or None
        The derivative low-pass of the controller [Hz], for the reports (overrides
        ``gains["d_cutoff_hz"]``); ``None``: from the gains, else a pure derivative.
    window_s, horizon_s : float or None
        The step estimate's window and horizon [s] (for the excitation check), as
        :func:`robustpid.analysis.closedloop.estimate_step_response` takes them.

    Returns
    -------
    LogTuning
        The model, the gains, the reports and the data's quality, or ``refused`` with the
        reason.

    Raises
    ------
    TypeError, ValueError
        For bad arguments (arrays that are not real and finite, an unknown model or rule, bad
        gains).
    """
    from robustpid.analysis.closedloop import estimate_step_response

    kind = _validate.choice("model", model, ("auto", *MODEL_KINDS))
    rule = _validate.choice("rule", rule, MODEL_RULES)
    if derivative_cutoff_hz is not None:
        derivative_cutoff_hz = _validate.positive("derivative_cutoff_hz", derivative_cutoff_hz)
    flying: bool | None = None
    flying_reason = ""
    if isinstance(signals, Sequence) and not isinstance(signals, (str, bytes)):
        if len(signals) != 4:
            raise ValueError(
                "signals must be a LoopSignals or (t_s, setpoint, measurement, command), got "
                f"a sequence of {len(signals)}"
            )
        t_raw, sp_raw, y_raw, u_raw = signals
        log_gains: dict[str, float] = {}
    elif all(hasattr(signals, a) for a in ("t_s", "setpoint", "measurement")):
        t_raw, sp_raw, y_raw = signals.t_s, signals.setpoint, signals.measurement
        u_raw = getattr(signals, "command", None)
        log_gains = {k: v for k, v in dict(getattr(signals, "gains", {}) or {}).items()
                     if k in (*_GAIN_KEYS, "d_cutoff_hz")}  # fmt: skip
        flying = getattr(signals, "flying", None)
        flying_reason = str(getattr(signals, "flying_reason", "") or "")
    else:
        raise TypeError(
            "signals must be a LoopSignals or (t_s, setpoint, measurement, command), got "
            f"{type(signals).__name__}"
        )
    g = {**_gains(log_gains), **_gains(gains)}
    cutoff = derivative_cutoff_hz if derivative_cutoff_hz is not None else g.get("d_cutoff_hz")
    t, sp, y = _series("t_s", t_raw), _series("setpoint", sp_raw), _series("measurement", y_raw)
    if not (sp.size == t.size and y.size == t.size):
        raise ValueError(
            f"setpoint and measurement must have one value per time (len(t_s) = {t.size}), "
            f"got {sp.size} and {y.size}"
        )
    notes: list[str] = []
    quality: dict[str, float] = {
        "samples": float(t.size),
        "duration_s": float(t[-1] - t[0]) if t.size else 0.0,
    }
    current = (
        PIDGains(g.get("kp", 0.0), g.get("ki", 0.0), g.get("kd", 0.0), "current")
        if any(k in g for k in ("kp", "ki", "kd"))
        else None
    )
    if flying is False:
        return LogTuning(
            f"the vehicle did not fly in this log: {flying_reason or 'no reason given'}",
            current=current, quality=quality,
        )  # fmt: skip
    if t.size < 20:
        return LogTuning(f"the log holds {t.size} samples, too few to identify a plant",
                         current=current, quality=quality)  # fmt: skip
    quality["dt_s"] = float(np.median(np.diff(t)))
    if u_raw is None:
        if current is None:
            return LogTuning(
                "the log has no command and no gains are known to rebuild it from the error "
                "(give them: kp, ki, kd)",
                quality=quality,
            )
        u = _reconstruct(g, t, sp, y)
        notes.append(
            "the command was rebuilt from the gains and the error (kp e + ki integral(e) - kd "
            "dy/dt + kff sp)"
        )
    else:
        u = _series("command", u_raw)
        if u.size != t.size:
            raise ValueError(
                f"command must have one value per time (len(t_s) = {t.size}), got {u.size}"
            )
    quality["command_std"] = float(np.std(u))
    open_loop = float(np.std(sp)) == 0.0
    if not open_loop:
        est = estimate_step_response(t, sp, y, window_s=window_s, horizon_s=horizon_s)
        for key in ("setpoint_std", "noise_std", "snr", "coherence"):
            if key in est.evidence:
                quality[key] = est.evidence[key]
        if not est.excited:
            return LogTuning(f"the setpoint does not excite the loop: {est.reason}",
                             current=current, quality=quality, notes=tuple(notes))  # fmt: skip
    else:
        notes.append("the setpoint is constant: identified as an open-loop test")
    if quality["command_std"] == 0.0:
        return LogTuning("the command never moves: nothing to identify", current=current,
                         quality=quality, notes=tuple(notes))  # fmt: skip
    if float(np.std(y)) == 0.0:
        return LogTuning("the measurement never moves: nothing to identify", current=current,
                         quality=quality, notes=tuple(notes))  # fmt: skip
    try:
        fits = identify_from_log(t, u, y, model=kind)
    except ValueError as exc:  # a bump test's fitter: no step, no response
        return LogTuning(f"no model could be fitted: {exc}", current=current, quality=quality,
                         notes=tuple(notes))  # fmt: skip
    best = next(iter(fits.values()))
    quality["nrmse"] = best.nrmse
    if not best.nrmse <= MAX_NRMSE:
        return LogTuning(
            f"no model explains the measurement: the best fit ({best.kind}) leaves "
            f"{100 * best.nrmse:.0f} % of its std (at most {100 * MAX_NRMSE:.0f} % allowed)",
            candidates=fits, current=current, quality=quality, notes=tuple(notes),
        )  # fmt: skip
    rm = best.rule_model()
    if not rm.delay > 0:
        half = 0.5 * quality["dt_s"]
        rm = FOPDT(rm.gain, rm.time_constant, half) if isinstance(rm, FOPDT) else IPDT(
            rm.gain, half)  # fmt: skip
        notes.append(f"no dead time identified: the rule takes half a sample ({half:.3g} s)")
    if best.kind == "integrator_lag":
        notes.append(
            f"the rule sees the integrator with its lag as an IPDT with L = {rm.delay:.4g} s "
            "(lag + dead time): a cautious proposal; the reports use the full model"
        )
    proposed = model_rule(rm, rule)
    plant = best.model
    dt = quality["dt_s"]
    # a load step the size of the log's own command moves (1 unit may be far off its scale)
    load = quality["command_std"]
    notes.append(f"the reports' load step is the command's std in the log, {load:.4g}")

    def judge(gs: PIDGains) -> RobustnessReport | None:
        try:
            return robustness_report(plant, gs, derivative_cutoff_hz=cutoff, sample_time=dt,
                                     load_size=load)  # fmt: skip
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            notes.append(f"no report for the {gs.rule} gains: {exc}")
            return None

    return LogTuning(
        None,
        model=best,
        candidates=fits,
        current=current,
        proposed=proposed,
        current_report=None if current is None else judge(current),
        proposed_report=judge(proposed),
        quality=quality,
        notes=tuple(notes),
    )
