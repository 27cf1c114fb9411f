"""Robustness report of PID gains on a model: margins, Ms, bandwidth, step and load responses.

The gain and phase margins, the closed-loop poles and the bandwidth come from python-control
on the loop ``C(s) G(s)`` with the dead time as a Padé approximant (``control.pade``, sixth
order): ``control.stability_margins``, ``control.poles`` of ``control.feedback`` and
``control.bandwidth`` of the complementary sensitivity (the first frequency where ``|T|``
falls 3 dB below its DC value). The maximum sensitivity ``Ms = max |1 / (1 + L(j w))|`` is
taken on the *exact* frequency response (the delay exact) on a dense grid. The time responses
are the sampled loop (the PID discretised as :class:`robustpid.PID` does it: backward-Euler
integral, derivative by differences on the measurement, the low-pass ``alpha = 1 - exp(-2 pi f
dt)``; the plant held by a zero-order hold, the delay as a chain of samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustpid import analysis
from robustpid.tuning.models import Model, PIDGains

__all__ = ["RobustnessReport", "controller_response", "robustness_report", "step_metrics"]


@dataclass
class RobustnessReport:
    """What :func:`robustness_report` measured.

    Attributes
    ----------
    gains : PIDGains
        The gains judged.
    stable : bool
        Whether every closed-loop pole (Padé model) is in the open left half plane.
    gain_margin : float
        Factor by which the loop gain may *grow* before instability (inf if none).
    gain_reduction_margin : float
        Factor (< 1) to which it may *shrink* (open-loop unstable plants; 0 if none).
    phase_margin_deg : float
        Phase margin at the gain crossover [deg].
    crossover_rad_s : float
        Gain crossover ``|L| = 1`` [rad/s].
    ms : float
        Maximum sensitivity ``max |1 / (1 + L)|`` (1.4: robust, 2: aggressive).
    ms_frequency_rad_s : float
        Where it peaks [rad/s].
    bandwidth_rad_s : float
        Closed-loop (``T``) -3 dB bandwidth [rad/s].
    step : dict
        Setpoint step of ``step_size``: ``rise_time_s`` (10-90 %), ``overshoot_pct``,
        ``settling_time_s`` (2 %), ``steady_state_error``.
    load : dict
        Step load of ``load_size`` at the plant input: ``peak`` [output units], ``peak_time_s``,
        ``settling_time_s`` (back within 2 % of the peak, or of the step), ``iae``.

    t : numpy.ndarray
        Time of the step and load responses [s].
    y_step, y_load : numpy.ndarray
        The setpoint-step and load-step responses [output units].
    """

    gains: PIDGains
    stable: bool
    gain_margin: float
    gain_reduction_margin: float
    phase_margin_deg: float
    crossover_rad_s: float
    ms: float
    ms_frequency_rad_s: float
    bandwidth_rad_s: float
    step: dict[str, float]
    load: dict[str, float]
    t: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    y_step: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    y_load: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (no arrays): standard JSON, no NaN or infinity.

        A figure that does not exist (an infinite gain margin, a response that never settles)
        is ``None``, and ``"null_reasons"`` (present only then) maps its key (``"gain_margin"``,
        ``"step.settling_time_s"``) to the reason.
        """
        reasons: dict[str, str] = {}
        span = f"{float(self.t[-1]):.3g} s" if self.t.size else "the response"

        def plain(key: str, value: float) -> float | None:
            if math.isfinite(value):
                return value
            reasons[key] = _null_reason(key, value, span)
            return None

        out: dict[str, Any] = {
            "gains": self.gains.to_dict(),
            "stable": self.stable,
            "gain_margin": plain("gain_margin", self.gain_margin),
            "gain_reduction_margin": plain("gain_reduction_margin", self.gain_reduction_margin),
            "phase_margin_deg": plain("phase_margin_deg", self.phase_margin_deg),
            "crossover_rad_s": plain("crossover_rad_s", self.crossover_rad_s),
            "ms": plain("ms", self.ms),
            "ms_frequency_rad_s": plain("ms_frequency_rad_s", self.ms_frequency_rad_s),
            "bandwidth_rad_s": plain("bandwidth_rad_s", self.bandwidth_rad_s),
            "step": {k: plain(f"step.{k}", v) for k, v in self.step.items()},
            "load": {k: plain(f"load.{k}", v) for k, v in self.load.items()},
        }
        if reasons:
            out["null_reasons"] = reasons
        return out

    def format(self) -> str:
        """A few lines for a terminal."""
        g = self.gains
        s, ld = self.step, self.load
        gm = "inf" if math.isinf(self.gain_margin) else f"{self.gain_margin:.2f}"
        lines = [
            f"gains ({g.rule or 'given'}): kp = {g.kp:.6g}, ki = {g.ki:.6g}, kd = {g.kd:.6g}",
            f"closed loop {'stable' if self.stable else 'UNSTABLE'}; Ms = {self.ms:.3f} at "
            f"{self.ms_frequency_rad_s:.3g} rad/s",
            f"gain margin {gm}"
            + (
                f", gain-reduction margin {self.gain_reduction_margin:.3f}"
                if self.gain_reduction_margin > 0
                else ""
            )
            + f", phase margin {self.phase_margin_deg:.1f} deg at {self.crossover_rad_s:.3g} "
            f"rad/s, bandwidth {self.bandwidth_rad_s:.3g} rad/s",
            f"step: rise {s['rise_time_s']:.3g} s, overshoot {s['overshoot_pct']:.1f} %, "
            f"settling {s['settling_time_s']:.3g} s, offset {s['steady_state_error']:.2g}",
            f"load: peak {ld['peak']:.3g} at {ld['peak_time_s']:.3g} s, settling "
            f"{ld['settling_time_s']:.3g} s, IAE {ld['iae']:.3g}",
        ]
        lines.extend(f"note: {n}" for n in g.notes)
        return "\n".join(lines)


_NULL_REASONS = {
    "gain_margin": "no phase crossover: the loop gain may grow without bound",
    "phase_margin_deg": "no gain crossover",
    "crossover_rad_s": "no gain crossover",
    "ms": "the loop passes through -1 (unstable)",
    "bandwidth_rad_s": "the closed loop is unstable or |T| never falls 3 dB",
    "step.rise_time_s": "the response never reached 90 % of the step within {span}",
    "step.settling_time_s": "the response had not settled within 2 % by the end ({span})",
    "load.settling_time_s": "the load response had not settled within 2 % by the end ({span})",
}


def _null_reason(key: str, value: float, span: str) -> str:
    # why a figure of the report does not exist (it is written as null)
    if not math.isnan(value) and key in _NULL_REASONS:
        return _NULL_REASONS[key].format(span=span)
    if key.startswith(("step.", "load.")) and math.isnan(value):
        return "undefined: the response is not finite (unstable) or the step is zero"
    if key.startswith("load."):
        return "the load response is not finite (unstable)"
    return "undefined" if math.isnan(value) else f"{'-' if value < 0 else ''}infinite"


def _derivative_tf(cutoff_hz: float | None) -> float:
    # the derivative filter's time constant [s]
    return 0.0 if cutoff_hz is None else 1.0 / (2.0 * math.pi * cutoff_hz)


def controller_response(
    gains: PIDGains, omega: np.ndarray, derivative_cutoff_hz: float | None = None
) -> np.ndarray:
    """``C(j w) = kp + ki/(j w) + kd j w / (Tf j w + 1)``, ``Tf = 1/(2 pi f_c)``, at ``omega``."""
    s = 1j * np.asarray(omega, dtype=float)
    tf = _derivative_tf(derivative_cutoff_hz)
    return np.asarray(gains.kp + gains.ki / s + gains.kd * s / (tf * s + 1.0))


def step_metrics(t: np.ndarray, y: np.ndarray, target: float) -> dict[str, float]:
    """Rise time (10-90 % of ``target``) [s], overshoot [% of target], 2 % settling time [s].

    ``steady_state_error`` is ``target`` minus the mean of the last 5 % of ``y``. The figures are
    :func:`robustpid.analysis.step_metrics`' for a step from 0 to ``target``, a sample on the
    band's edge inside; NaN for a response that is not finite or a ``target`` of 0.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s], from the step.
    y : numpy.ndarray
        The response [output units].
    target : float
        The step's size [output units].
    """
    m = analysis.step_metrics(t, y, step=target, settling_band=0.02, tail=0.05)
    return {
        "steady_state_error": m.steady_state_error,
        "rise_time_s": m.rise_time,
        "overshoot_pct": m.overshoot_pct,
        "settling_time_s": m.settling_time,
    }


def _load_metrics(t: np.ndarray, y: np.ndarray, load: float) -> dict[str, float]:
    if not np.all(np.isfinite(y)):
        return {"peak": math.inf, "peak_time_s": math.nan, "settling_time_s": math.inf,
                "iae": math.inf}  # fmt: skip
    # back within 2 % of the peak; the IAE as sum(|y|) dt
    m = analysis.disturbance_metrics(t, y, band=0.02, dt=float(t[1] - t[0]) if len(t) > 1 else None)
    return {
        "peak": m.peak,
        "peak_time_s": m.peak_time,
        "settling_time_s": m.settling_time,
        "iae": m.iae,
    }


def _frequency_grid(model: Model, gains: PIDGains, cutoff_hz: float | None) -> np.ndarray:
    # from 1e-3 of the lowest to 10x the highest frequency where |L| > 0.1 (beyond, any phase
    # crossing has a gain margin above 10), dense enough that the delay turns < 0.05 rad a step
    w = np.logspace(-5, 6, 2201)
    mag = np.abs(controller_response(gains, w, cutoff_hz) * model.frequency_response(w))
    big = np.nonzero(mag > 0.1)[0]
    w_hi = float(w[big[-1]]) * 10.0 if big.size else 1e3
    small = np.nonzero(mag < 10.0)[0]
    w_lo = max(float(w[small[0]]) * 1e-3, 1e-5) if small.size else 1e-5
    w_lo = min(w_lo, w_hi * 1e-4)
    decades = math.log10(w_hi / w_lo)
    n = int(min(max(3000, model.delay * w_hi * math.log(10) * decades / 0.05), 50_000))
    return np.asarray(np.logspace(math.log10(w_lo), math.log10(w_hi), n))


def _discrete_pid(gains: PIDGains, dt: float, cutoff_hz: float | None, on_error: bool,
                  weight: float) -> tuple[Any, Any]:  # fmt: skip
    # (C_y, C_r) as discrete transfer functions: u = C_r r - C_y y
    import control

    z = control.tf([1.0, 0.0], [1.0], dt)
    integral = gains.ki * dt * z / (z - 1.0)
    diff = (z - 1.0) / (dt * z)
    if cutoff_hz is not None:
        alpha = -math.expm1(-2.0 * math.pi * cutoff_hz * dt)
        diff = diff * alpha * z / (z - (1.0 - alpha))
    cy = gains.kp + integral + gains.kd * diff
    cr = weight * gains.kp + integral + (gains.kd * diff if on_error else 0.0)
    return control.minreal(cy, verbose=False), control.minreal(cr, verbose=False)


def robustness_report(
    model: Model,
    gains: PIDGains,
    *,
    derivative_cutoff_hz: float | None = None,
    derivative_on: str = "measurement",
    setpoint_weight: float = 1.0,
    sample_time: float | None = None,
    step_size: float = 1.0,
    load_size: float = 1.0,
    duration: float | None = None,
    pade_order: int = 6,
) -> RobustnessReport:
    """Judge ``gains`` on ``model``: margins, Ms, bandwidth, step and load responses.

    Parameters
    ----------
    model : Model
        The process ``G(s)`` (input: the PID's command; output: its measurement).
    gains : PIDGains
        The PID.
    derivative_cutoff_hz : float or None
        The PID's derivative low-pass [Hz] (``None``: a pure derivative, e.g. from a gyro; then
        the model needs a relative degree of at least 2).
    derivative_on : {"measurement", "error"}
        As :class:`robustpid.PID`; changes only the setpoint response.
    setpoint_weight : float
        ``b`` of the P term; changes only the setpoint response.
    sample_time : float or None
        The controller period [s] for the time responses (default: about 1/3000 of the run).
    step_size, load_size : float
        Setpoint step [output units] and load step at the plant input [input units].
    duration : float or None
        Length of the time responses [s] (default: from the crossover and the integral time).
    pade_order : int
        Order of the Padé delay for the margins, poles and bandwidth. With a delay much longer
        than the lag (``L/T`` of several) the Padé margins drift (Ziegler–Nichols on
        ``e^{-5s}/(s+1)``: a gain margin of 1.04 where the exact first phase crossover gives
        about 1.4); Ms is on the exact response either way.
    """
    import control

    if derivative_on not in ("measurement", "error"):
        raise ValueError('derivative_on must be "measurement" or "error"')
    tf = _derivative_tf(derivative_cutoff_hz)
    s = control.tf("s")
    c_cont = gains.kp + gains.ki / s + gains.kd * s / (tf * s + 1.0)
    g_pade = model.lti(pade_order)
    open_loop = c_cont * g_pade
    gms, pms, sms, _wpcs, wgcs, _wms = control.stability_margins(open_loop, returnall=True)
    gms, pms, wgcs = np.atleast_1d(gms), np.atleast_1d(pms), np.atleast_1d(wgcs)
    up = [float(g) for g in gms if g > 1.0]
    down = [float(g) for g in gms if 0.0 < g < 1.0]
    gm = min(up) if up else math.inf
    grm = max(down) if down else 0.0
    if pms.size:
        k = int(np.argmin(np.abs(pms)))
        pm, wgc = float(pms[k]), float(wgcs[k])
    else:
        pm, wgc = math.inf, math.nan
    sm_pade = float(np.min(np.atleast_1d(sms))) if np.size(sms) else math.inf
    # Ms on the exact frequency response (the delay exact), checked against the Pade figure
    w = _frequency_grid(model, gains, derivative_cutoff_hz)
    sens = 1.0 / np.abs(1.0 + controller_response(gains, w, derivative_cutoff_hz)
                        * model.frequency_response(w))  # fmt: skip
    k_ms = int(np.argmax(sens))
    ms, ms_w = float(sens[k_ms]), float(w[k_ms])
    ms = max(ms, 1.0 / sm_pade if sm_pade > 0 else math.inf) if model.delay == 0 else ms
    try:
        t_cl = control.feedback(open_loop, 1)
        poles = control.poles(t_cl)
        stable = bool(np.all(poles.real < 0))
        bandwidth = float(control.bandwidth(t_cl)) if stable else math.nan
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - degenerate models
        stable, bandwidth = ms < 1e6, math.nan

    # time responses of the sampled loop
    w_ref = wgc if math.isfinite(wgc) and wgc > 0 else 1.0
    if duration is None:
        duration = 25.0 / w_ref + 6.0 * model.delay
        if gains.ki > 0:
            duration = max(duration, min(5.0 * gains.ti, 60.0 / w_ref))
    dt = sample_time if sample_time is not None else duration / 3000.0
    if model.delay > 0:
        dt = min(dt, model.delay / 5.0)
    n = round(duration / dt)
    t = np.arange(n + 1) * dt
    g_d = model.discrete(dt)
    cy, cr = _discrete_pid(gains, dt, derivative_cutoff_hz, derivative_on == "error",
                           setpoint_weight)  # fmt: skip
    closed_load = control.feedback(g_d, cy)  # y / load
    closed_ref = control.series(control.ss(cr), closed_load)  # y / r
    y_step = step_size * np.squeeze(control.step_response(closed_ref, t).outputs)
    y_load = load_size * np.squeeze(control.step_response(closed_load, t).outputs)
    with np.errstate(all="ignore"):
        step = step_metrics(t, y_step, step_size)
        load = _load_metrics(t, y_load, load_size)
    return RobustnessReport(
        gains=gains,
        stable=stable,
        gain_margin=gm,
        gain_reduction_margin=grm,
        phase_margin_deg=pm,
        crossover_rad_s=wgc,
        ms=ms,
        ms_frequency_rad_s=ms_w,
        bandwidth_rad_s=bandwidth,
        step=step,
        load=load,
        t=t,
        y_step=y_step,
        y_load=y_load,
    )
