"""What the tuning page shows, computed: the loop to tune, the checked requests and the responses.

A :class:`Target` is the loop the page tunes: a named plant's loop (its linearised model for the
analysis and its rig for the nonlinear simulation, from :func:`robustpid.tuning.plant_loop`) or
a FOPDT given by its gain, time constant and dead time (:func:`robustpid.tuning.model_loop`).

The page asks four things, each answered by one function here and checked by
:func:`check_request` first (known keys, numbers, finite, in range; a :class:`RequestError`
names the field):

- :func:`design`: the response-time and robustness sliders, through
  :func:`robustpid.tuning.tune_for` (the response time ``tau`` asks for the crossover
  ``2 / tau``, see :func:`bandwidth_for`);
- :func:`linear_view`: the fast part, redrawn on every slider move: the step, load and control
  responses of the linear closed loop, its Bode and Nyquist plots with the crossings marked and
  the Ms circle, and the step figures (by :func:`robustpid.tuning.report.step_metrics`);
- :func:`robustness`: the margins, Ms and bandwidth of :func:`robustpid.tuning.robustness_report`
  (the one definition of them; a separate request, as it takes tens of milliseconds);
- :func:`nonlinear_view`: the rig's simulation (output limits, an optional slew limit, the
  actuator and the sensors' noise) by :func:`robustpid.tuning.run_pid`: a setpoint step, then a
  load step.

The linear time responses are those of the continuous loop ``C(s) G(s)``, the dead time by a
Padé approximant of order :data:`PADE_ORDER`, sampled exactly (the closed loop's zero-order-hold
discretisation is exact for a step) on :data:`TIME_POINTS` points.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from robustpid import analysis
from robustpid.tuning.loops import LoopSpec, model_loop, plant_loop, run_pid
from robustpid.tuning.models import FOPDT, Model, PIDGains
from robustpid.tuning.report import controller_response, robustness_report, step_metrics

__all__ = [
    "FREQUENCY_POINTS",
    "MAX_GAIN",
    "PADE_ORDER",
    "PHASE_MARGIN_RANGE",
    "REQUESTS",
    "RESPONSE_TIME_SPAN",
    "TIME_POINTS",
    "InfeasibleRequestError",
    "RequestError",
    "Target",
    "bandwidth_for",
    "check_request",
    "design",
    "export",
    "fopdt_target",
    "linear_view",
    "load_as_input",
    "nonlinear_view",
    "plant_target",
    "robustness",
]

#: Points of the linear time responses (each of step, load and control).
TIME_POINTS = 400
#: Points of the frequency responses (Bode and Nyquist).
FREQUENCY_POINTS = 300
#: Order of the Padé approximant of the dead time in the linear time responses.
PADE_ORDER = 3
#: The largest gain the page accepts [command units per measurement unit (per s, times s)].
MAX_GAIN = 1e6
#: The phase margins the robustness slider spans [deg].
PHASE_MARGIN_RANGE = (20.0, 85.0)
#: How far the response time may go either side of the target's nominal one (a factor).
RESPONSE_TIME_SPAN = 100.0


class RequestError(ValueError):
    """A value from the page that is refused; :attr:`field` names it (``None``: the request).

    Parameters
    ----------
    message : str
        What is wrong and what is allowed.
    field : str or None
        The field of the request at fault.
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


class InfeasibleRequestError(RequestError):
    """A design the sliders ask for that cannot be met (``tune_for``'s reason, on the field)."""


@dataclass(frozen=True)
class Target:
    """The loop the page tunes.

    Attributes
    ----------
    name : str
        ``"pendulum"``, ``"altitude"``, ``"dc_motor"``, ... or ``"fopdt"``.
    label : str
        What the loop regulates and drives, for the page's title.
    spec : LoopSpec
        The loop for the nonlinear simulation (plant, actuator, sensors, limits, sizes).
    model : Model
        The linear model ``G(s)`` (command -> measurement) that the analysis uses.
    nominal_response_time_s : float
        Where the response-time slider starts [s].
    load_input : float
        The simulation's load step as a step of the command [command units] for the linear
        model: the loop's ``load_size`` on its ``load_channel`` times how much command moves
        the state as that disturbance does (see :func:`load_as_input`).
    """

    name: str
    label: str
    spec: LoopSpec
    model: Model
    nominal_response_time_s: float
    load_input: float

    @property
    def nyquist_hz(self) -> float:
        """Half the controller rate [Hz]: the derivative cutoff stays below it."""
        return 0.5 * self.spec.rate_hz

    @property
    def response_time_range(self) -> tuple[float, float]:
        """The response times the page accepts [s]."""
        t0 = self.nominal_response_time_s
        return t0 / RESPONSE_TIME_SPAN, t0 * RESPONSE_TIME_SPAN

    def describe(self) -> dict[str, Any]:
        """What the page needs to lay itself out: names, limits, sizes, slider ranges."""
        lo, hi = self.spec.output_limits
        return {
            "name": self.name,
            "label": self.label,
            "rate_hz": self.spec.rate_hz,
            "nyquist_hz": self.nyquist_hz,
            "output_limits": [lo, hi],
            "operating_command": self.spec.u0,
            "operating_measurement": self.spec.y0,
            "step_size": self.spec.step_size,
            "load_size": self.spec.load_size,
            "load_channel": self.spec.load_channel,
            "command": self.spec.command,
            "load_input": self.load_input,
            "nominal_response_time_s": self.nominal_response_time_s,
            "response_time_range_s": list(self.response_time_range),
            "phase_margin_range_deg": list(PHASE_MARGIN_RANGE),
            "max_gain": MAX_GAIN,
        }


def load_as_input(spec: LoopSpec) -> float:
    """The loop's load step as the command step that moves the plant's state the same way.

    A disturbance channel that enters the state equations as the command does, scaled (the
    pendulum's and the altitude's force on the body, the DC motor's load torque against the
    motor's torque ``Kt V / R``), is a step of ``k load_size`` on the command, with ``k`` the
    ratio of the two columns of ``df/dw`` and ``df/du`` at the operating point (by central
    differences). Raises ValueError when the columns are not parallel.

    Parameters
    ----------
    spec : LoopSpec
        The loop (its plant, operating point, command, load channel and size).
    """
    if spec.load_channel is None or spec.load_size == 0.0:
        return 0.0
    plant = spec.plant()
    x0, iu = list(spec.x0), plant.index("input", spec.command)
    iw = plant.index("disturbance", spec.load_channel)
    u0 = [0.0] * len(plant.input_names)
    u0[iu] = spec.u0
    w0 = [0.0] * len(plant.disturbance_names)

    def column(vector: list[float], i: int, h: float, of_u: bool) -> np.ndarray:
        up, down = list(vector), list(vector)
        up[i] += h
        down[i] -= h
        fu = plant.derivatives(0.0, x0, up if of_u else u0, w0 if of_u else up)
        fd = plant.derivatives(0.0, x0, down if of_u else u0, w0 if of_u else down)
        return (np.asarray(fu) - np.asarray(fd)) / (2.0 * h)

    hu = 1e-6 * max(1.0, abs(spec.u0))
    bu, bw = column(u0, iu, hu, True), column(w0, iw, 1e-6, False)
    k = float(bu @ bw / (bu @ bu))
    if not np.allclose(bw, k * bu, rtol=1e-4, atol=1e-9 * float(np.max(np.abs(bw)) or 1.0)):
        raise ValueError(f"the load on {spec.load_channel} does not enter as the command does")
    return k * spec.load_size


def bandwidth_for(response_time_s: float) -> float:
    """The crossover [rad/s] the response-time slider asks ``tune_for`` for: ``2 / tau``.

    Parameters
    ----------
    response_time_s : float
        The response time ``tau`` [s], > 0.
    """
    return 2.0 / response_time_s


def _crossover(model: Model, gains: PIDGains, cutoff_hz: float | None) -> float:
    # the highest frequency where |L| falls through 1 on a coarse grid [rad/s] (nan: none)
    w = np.logspace(-4, 5, 900)
    mag = np.abs(controller_response(gains, w, cutoff_hz) * model.frequency_response(w))
    down = np.nonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))[0]
    return float(w[down[-1]]) if down.size else math.nan


def plant_target(name: str) -> Target:
    """The loop of a named plant (a key of :data:`robustpid.tuning.loops.LOOPS`).

    The response-time slider starts where the plant's documented design
    (:func:`robustpid.tuning.tune_plant` by ``method="model"``) crosses over.

    Parameters
    ----------
    name : str
        ``"pendulum"``, ``"altitude"``, ``"dc_motor"`` or ``"dc_motor_position"``.
    """
    from robustpid.sim.rigs import RIGS
    from robustpid.tuning.plants import tune_plant

    spec = plant_loop(name)
    if spec.model is None:  # pragma: no cover - every named loop has a model
        raise ValueError(f"the {name} loop has no linear model")
    rig_name = next((r for r in RIGS if name == r or name.startswith(r + "_")), name)
    loop = name[len(rig_name) + 1 :] or RIGS[rig_name].loop_names[0]
    gains = tune_plant(rig_name, "model", loop=loop).gains
    wc = _crossover(spec.model, gains, spec.derivative_cutoff_hz)
    tau = 2.0 / wc if math.isfinite(wc) else 1.0
    label = f"{rig_name} {loop}: {RIGS[rig_name].loop(loop).signals}"
    return Target(name, label, spec, spec.model, tau, load_as_input(spec))


def fopdt_target(gain: float, time_constant: float, delay: float) -> Target:
    """A FOPDT ``K e^{-L s} / (T s + 1)`` as a loop: a linear plant, the delay as sensor latency.

    The controller runs at a rate that gives the dead time a whole number of samples and at
    least 100 samples per ``T + L`` (the delay rounded to whole samples if it is under 1/100 of
    ``T``); the command is unlimited, the step is 1 and the load step ``1 / K``.

    Parameters
    ----------
    gain : float
        ``K`` [output/input], finite and non-zero (a negative ``K`` is a reverse-acting process:
        refused, flip the sign of the loop).
    time_constant : float
        ``T`` [s], finite and > 0.
    delay : float
        ``L`` [s], finite and >= 0.
    """
    for key, value in (("gain", gain), ("time_constant", time_constant), ("delay", delay)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"{key} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{key} must be finite, got {value!r}")
    if gain <= 0:
        raise ValueError(f"gain must be > 0 (a direct-acting process), got {gain!r}")
    if time_constant <= 0:
        raise ValueError(f"time_constant must be > 0 [s], got {time_constant!r}")
    if delay < 0:
        raise ValueError(f"delay must be >= 0 [s], got {delay!r}")
    dt = (time_constant + delay) / 100.0
    if delay > 0:
        dt = delay / max(1, round(delay / dt))
    rate = 1.0 / dt
    model = FOPDT(float(gain), float(time_constant), round(delay * rate) / rate).model()
    spec = model_loop(model, rate_hz=rate, duration=20.0 * (time_constant + delay))
    label = f"FOPDT: {gain:g} e^(-{delay:g} s) / ({time_constant:g} s + 1)"
    # the SIMC-like pace: a closed-loop time constant of about the delay, or T/2 without one
    tau = 2.0 * max(time_constant / 2.0, 2.0 * delay)
    return Target("fopdt", label, spec, model, tau, load_as_input(spec))


# ----------------------------------------------------------------------------- the requests

#: field -> (allowed null, low, high, low inclusive); a range's ends in the field's units
_FIELDS: dict[str, tuple[bool, float, float, bool]] = {
    "kp": (False, 0.0, MAX_GAIN, True),
    "ki": (False, 0.0, MAX_GAIN, True),
    "kd": (False, 0.0, MAX_GAIN, True),
    "d_cutoff_hz": (True, 0.0, math.inf, False),  # the high end: the target's Nyquist
    "output_rate_limit": (True, 0.0, 1e12, False),
    "response_time_s": (False, 0.0, math.inf, False),  # the ends: the target's range
    "phase_margin_deg": (False, *PHASE_MARGIN_RANGE, True),
    "seq": (True, 0.0, 2.0**53, True),  # the page's request number (returned as it came)
    "client": (True, 0.0, 2.0**53, True),  # the page's random number: whose seq it is
}
_GAINS = ("kp", "ki", "kd", "d_cutoff_hz")
#: request kind -> (required fields, optional fields)
REQUESTS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "design": (("response_time_s", "phase_margin_deg"), ("seq", "client")),
    "linear": (_GAINS, ("seq", "client")),
    "robustness": (_GAINS, ("seq", "client")),
    "nonlinear": (_GAINS, ("output_rate_limit", "seq", "client")),
}


def check_request(kind: str, body: object, target: Target) -> dict[str, float | None]:
    """The request's values, checked: an object of known keys with finite numbers in range.

    Parameters
    ----------
    kind : str
        ``"design"``, ``"linear"``, ``"robustness"`` or ``"nonlinear"``.
    body : object
        The decoded JSON the page sent.
    target : Target
        The loop (the ranges of the cutoff and the response time are its own).

    Raises
    ------
    RequestError
        Naming the field and what it allows.
    """
    if kind not in REQUESTS:
        raise RequestError(f"unknown request {kind!r}; known: {', '.join(REQUESTS)}")
    required, optional = REQUESTS[kind]
    if not isinstance(body, Mapping):
        raise RequestError("the request must be a JSON object")
    unknown = [str(k) for k in body if k not in required and k not in optional]
    if unknown:
        raise RequestError(f"unknown field {unknown[0]!r}; known: {', '.join(required + optional)}",
                           unknown[0][:40])  # fmt: skip
    out: dict[str, float | None] = {}
    for key in required + optional:
        if key not in body:
            if key in required:
                raise RequestError(f"{key} is missing", key)
            out[key] = None
            continue
        out[key] = _check_value(key, body[key], target)
    return out


def _check_value(key: str, value: object, target: Target) -> float | None:
    nullable, low, high, low_inclusive = _FIELDS[key]
    if key == "d_cutoff_hz":
        high = target.nyquist_hz
    if key == "response_time_s":
        low, high = target.response_time_range
        low_inclusive = True
    if value is None:
        if nullable:
            return None
        raise RequestError(f"{key} must be a number, not empty", key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RequestError(f"{key} must be a number, got {str(value)[:40]!r}", key)
    x = float(value)
    if not math.isfinite(x):
        raise RequestError(f"{key} must be finite", key)
    above = x >= low if low_inclusive else x > low
    if not above or x > high:
        lo_text = f"{'>=' if low_inclusive else '>'} {low:g}"
        hi_text = f"< {high:g} (the Nyquist frequency)" if key == "d_cutoff_hz" else f"<= {high:g}"
        raise RequestError(f"{key} must be {lo_text} and {hi_text}, got {x:g}", key)
    if key == "d_cutoff_hz" and x >= high:
        raise RequestError(f"{key} must be below the Nyquist frequency {high:g} Hz", key)
    return x


def _gains(values: Mapping[str, float | None]) -> tuple[PIDGains, float | None]:
    kp, ki, kd = (float(values[k] or 0.0) for k in ("kp", "ki", "kd"))
    return PIDGains(kp, ki, kd, rule="page"), values.get("d_cutoff_hz")


# ----------------------------------------------------------------------------- JSON values


def _num(x: float) -> float | None:
    # a finite float, 6 significant digits; None for nan/inf
    return float(f"{x:.6g}") if math.isfinite(x) else None


def _series(a: np.ndarray) -> list[float | None]:
    # to 6 significant digits (a shorter page), None for nan/inf
    x = np.asarray(a, dtype=float)
    finite = np.isfinite(x)
    safe = np.where(finite & (x != 0.0), np.abs(x), 1.0)
    scale = 10.0 ** (5.0 - np.floor(np.log10(safe)))
    r = np.where(finite, np.round(x * scale) / scale, 0.0)
    values: list[float | None] = r.tolist()
    if not finite.all():
        for i in np.nonzero(~finite)[0]:
            values[int(i)] = None
    return values


def _bounded(y: np.ndarray, scale: float) -> np.ndarray:
    # an unstable response grows without bound: cut it where it leaves 1e6 of its scale
    y = np.asarray(y, dtype=float).copy()
    bad = ~np.isfinite(y) | (np.abs(y) > 1e6 * max(abs(scale), 1e-300))
    if bad.any():
        y[int(np.argmax(bad)) :] = np.nan
    return y


# ----------------------------------------------------------------------------- design


def _tune_for(model: LoopSpec, bandwidth_rad_s: float, phase_margin_deg: float, form: str) -> Any:
    from robustpid.tuning import tune_for

    return tune_for(
        model, bandwidth_rad_s=bandwidth_rad_s, phase_margin_deg=phase_margin_deg, form=form
    )


def design(target: Target, values: Mapping[str, float | None]) -> dict[str, Any]:
    """The sliders' gains: :func:`robustpid.tuning.tune_for` at ``2 / response_time_s`` rad/s.

    Returns the gains (``kp``, ``ki``, ``kd``, ``d_cutoff_hz``), the crossover asked and what
    the design achieved; a request that cannot be met is a :class:`RequestError` on
    ``response_time_s`` carrying ``tune_for``'s message (the limit and the largest feasible
    bandwidth).

    Parameters
    ----------
    target : Target
        The loop.
    values : mapping
        Checked values of a ``"design"`` request.
    """
    tau = float(values["response_time_s"])  # type: ignore[arg-type]
    pm = float(values["phase_margin_deg"])  # type: ignore[arg-type]
    wc = bandwidth_for(tau)
    try:
        d = _tune_for(target.spec, wc, pm, "pid")
    except ValueError as exc:  # tune_for's InfeasibleDesignError is a ValueError
        raise InfeasibleRequestError(str(exc), "response_time_s") from None
    cutoff = d.d_cutoff_hz
    if cutoff is not None and cutoff >= target.nyquist_hz:
        cutoff = None
    return {
        "gains": {"kp": d.kp, "ki": d.ki, "kd": d.kd, "d_cutoff_hz": cutoff},
        "bandwidth_rad_s": wc,
        "achieved": {
            "crossover_rad_s": _num(d.crossover_rad_s),
            "phase_margin_deg": _num(d.phase_margin_deg),
            "gain_margin_db": _num(d.gain_margin_db),
            "ms": _num(d.ms),
        },
    }


# ----------------------------------------------------------------------------- linear


def _pade(delay: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    # (num, den) of the [order/order] Pade approximant of exp(-delay s)
    if delay == 0.0:
        return np.array([1.0]), np.array([1.0])
    k = np.arange(order + 1)
    fac = np.array([math.factorial(int(i)) for i in range(2 * order + 1)], dtype=float)
    c = fac[2 * order - k] * fac[order] / (fac[2 * order] * fac[k] * fac[order - k])
    num = c * (-delay) ** k
    den = c * delay**k
    return num[::-1].copy(), den[::-1].copy()


def _loop_polys(model: Model, gains: PIDGains, cutoff_hz: float | None) -> dict[str, np.ndarray]:
    # polynomials (highest power first) of the closed loop with the PID's derivative on the
    # measurement: u = Cr r - Cy y, Cy = kp + ki/s + kd s/(Tf s + 1), Cr = kp + ki/s
    tf = 0.0 if cutoff_hz is None else 1.0 / (2.0 * math.pi * cutoff_hz)
    pn, pd = _pade(model.delay, PADE_ORDER)
    ng = np.polymul(np.asarray(model.num, float), pn)
    dg = np.polymul(np.asarray(model.den, float), pd)
    filt = np.array([tf, 1.0])
    dc = np.polymul([1.0, 0.0], filt)
    ncr = np.polyadd(np.polymul([gains.kp, 0.0], filt), gains.ki * filt)
    ncy = np.polyadd(ncr, [gains.kd, 0.0, 0.0])
    char = np.polyadd(np.polymul(dg, dc), np.polymul(ng, ncy))
    return {"ng": ng, "dg": dg, "dc": dc, "ncr": ncr, "ncy": ncy, "char": char}


def _scaled(p: np.ndarray, wn: float) -> np.ndarray:
    # p(s) as a polynomial in sigma = s / wn (highest power first), leading zeros dropped
    p = np.trim_zeros(np.asarray(p, dtype=float), "f")
    if p.size == 0:
        return np.array([0.0])
    powers = np.arange(len(p) - 1, -1, -1, dtype=float)
    return np.asarray(p * wn**powers)


def _steps(nums: list[np.ndarray], den: np.ndarray, t: np.ndarray, wn: float) -> list[np.ndarray]:
    # the unit-step responses of num/den for each num at t (uniform from 0), exact for the held
    # step: one controllable canonical form of den, one matrix exponential, one pass. The
    # polynomials are in s / wn and the time in units of 1 / wn, so that the fast poles of a
    # short delay's Pade approximant do not swamp the coefficients
    from scipy.linalg import expm

    d = _scaled(den, wn)
    d_lead = float(d[0])
    d = d / d_lead
    n = len(d) - 1
    outs: list[tuple[np.ndarray, float]] = []
    for num in nums:
        p = _scaled(num, wn) / d_lead
        if len(p) > n + 1:  # pragma: no cover - the loops here are proper
            raise ValueError("improper closed loop")
        p = np.concatenate([np.zeros(n + 1 - len(p)), p])
        outs.append((p[1:] - p[0] * d[1:], float(p[0])))  # C and D of the canonical form
    if n == 0:
        return [np.full(t.shape, dd) for _, dd in outs]
    a = np.zeros((n, n))
    a[0, :] = -d[1:]
    a[1:, :-1] = np.eye(n - 1)
    dt = float(t[1] - t[0]) * wn
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a * dt
    m[0, n] = dt  # B = e1
    e = expm(m)
    ad, bd = e[:n, :n], e[:n, n]
    x = np.zeros(n)
    xs = np.empty((len(t), n))
    with np.errstate(all="ignore"):
        for k in range(len(t)):
            xs[k] = x
            x = ad @ x + bd
        return [np.asarray(xs @ c + dd) for c, dd in outs]


def _horizon(target: Target, gains: PIDGains, wc: float) -> float:
    # long enough for the step to settle and the integral to act: 25 / wc and 6 delays, up to
    # 5 integral times (at most 60 / wc); without a crossover, the loop's own trial length
    w = wc if math.isfinite(wc) and wc > 0 else 25.0 / target.spec.duration
    h = 25.0 / w + 6.0 * target.model.delay
    if gains.ki > 0:
        h = max(h, min(5.0 * gains.ti, 60.0 / w))
    return h


def _crossings(w: np.ndarray, y: np.ndarray, level: float) -> list[int]:
    # indices i where y passes through level between w[i] and w[i + 1]
    s = np.sign(y - level)
    return [int(i) for i in np.nonzero(s[:-1] * s[1:] < 0)[0]]


def _interp(w: np.ndarray, y: np.ndarray, i: int, level: float) -> float:
    # log-frequency where y reaches level between samples i and i + 1
    lw = np.log10(w[i : i + 2])
    f = (level - y[i]) / (y[i + 1] - y[i])
    return float(10 ** (lw[0] + f * (lw[1] - lw[0])))


def linear_view(target: Target, values: Mapping[str, float | None]) -> dict[str, Any]:
    """The linear loop's plots and step figures for the page (fast: no python-control).

    Parameters
    ----------
    target : Target
        The loop.
    values : mapping
        Checked values of a ``"linear"`` request (the gains and the derivative cutoff).
    """
    gains, cutoff = _gains(values)
    model = target.model
    spec = target.spec
    wc = _crossover(model, gains, cutoff)
    horizon = _horizon(target, gains, wc)
    t = np.linspace(0.0, horizon, TIME_POINTS)
    p = _loop_polys(model, gains, cutoff)
    step, load = spec.step_size, target.load_input
    with np.errstate(all="ignore"):
        wn = wc if math.isfinite(wc) and wc > 0 else 1.0 / horizon
        nums = [np.polymul(p["ng"], p["ncr"]), np.polymul(p["ncr"], p["dg"]),
                np.polymul(p["ng"], p["dc"])]  # fmt: skip
        y_step, u_step, y_load = _steps(nums, p["char"], t, wn)
        y_step, u_step, y_load = step * y_step, step * u_step, load * y_load
    y_step, u_step = _bounded(y_step, step), _bounded(u_step, max(abs(step), 1.0) * 1e3)
    y_load = _bounded(y_load, load)

    # frequency responses: three decades either side of the crossover
    w_mid = wc if math.isfinite(wc) else 1.0
    w = np.logspace(math.log10(w_mid) - 3, math.log10(w_mid) + 3, FREQUENCY_POINTS)
    loop = controller_response(gains, w, cutoff) * model.frequency_response(w)
    mag_db = 20.0 * np.log10(np.maximum(np.abs(loop), 1e-300))
    phase = np.degrees(np.unwrap(np.angle(loop)))
    # the phase's branch: the one that puts the crossover's phase in (-360, 0]
    gcs = _crossings(w, mag_db, 0.0)
    ref = phase[gcs[-1]] if gcs else phase[len(phase) // 2]
    phase -= 360.0 * math.ceil(ref / 360.0)
    sens = 1.0 / np.abs(1.0 + loop)
    ms = float(np.max(sens))
    markers: dict[str, list[dict[str, float | None]]] = {"gain_crossovers": [],
                                                         "phase_crossovers": []}  # fmt: skip
    for i in gcs:
        wi = _interp(w, mag_db, i, 0.0)
        ph = float(np.interp(math.log10(wi), np.log10(w), phase))
        markers["gain_crossovers"].append(
            {"w": _num(wi), "phase_deg": _num(ph), "pm_deg": _num(180.0 + ph)}
        )
    for level in (-180.0, -540.0):
        for i in _crossings(w, phase, level):
            wi = _interp(w, phase, i, level)
            mdb = float(np.interp(math.log10(wi), np.log10(w), mag_db))
            markers["phase_crossovers"].append(
                {"w": _num(wi), "phase_deg": _num(level), "mag_db": _num(mdb), "gm_db": _num(-mdb)}
            )
    with np.errstate(all="ignore"):
        sm = step_metrics(t, y_step, step)
        lm = (
            analysis.disturbance_metrics(t, y_load, band=0.02, dt=float(t[1] - t[0]))
            if np.all(np.isfinite(y_load))
            else None
        )
    figures = {
        "rise_time_s": _num(sm["rise_time_s"]),
        "overshoot_pct": _num(sm["overshoot_pct"]),
        "settling_time_s": _num(sm["settling_time_s"]),
        "load_peak": _num(lm.peak) if lm is not None else None,
        "load_settling_time_s": _num(lm.settling_time) if lm is not None else None,
    }
    lo, hi = spec.output_limits
    return {
        "t": _series(t),
        "step": {"y": _series(spec.y0 + y_step), "setpoint": spec.y0 + step},
        "load": {"y": _series(spec.y0 + y_load)},
        "control": {"u": _series(spec.u0 + u_step), "limits": [lo, hi]},
        "bode": {"w": _series(w), "mag_db": _series(mag_db), "phase_deg": _series(phase)},
        "nyquist": {
            "re": _series(loop.real),
            "im": _series(loop.imag),
            "ms": _num(ms),
            "ms_radius": _num(1.0 / ms) if ms > 0 else None,
        },
        "markers": markers,
        "figures": figures,
        "export": export(target, values),
    }


def export(target: Target, values: Mapping[str, float | None]) -> dict[str, Any]:
    """The gains as a Python line (``PID(...)``) and as a JSON object, for the page's export.

    The line carries the loop's output limits; the JSON the gains, the cutoff, the limits and
    the target's name.

    Parameters
    ----------
    target : Target
        The loop.
    values : mapping
        Checked values with the gains and the derivative cutoff.
    """
    gains, cutoff = _gains(values)
    lo, hi = target.spec.output_limits
    args = [f"kp={gains.kp!r}", f"ki={gains.ki!r}", f"kd={gains.kd!r}"]
    if cutoff is not None:
        args.append(f"derivative_cutoff_hz={cutoff!r}")
    if lo is not None or hi is not None:
        args.append(f"output_limits=({lo!r}, {hi!r})")
    rate = values.get("output_rate_limit")
    if rate is not None:
        args.append(f"output_rate_limit={rate!r}")
    data: dict[str, Any] = {
        "target": target.name,
        "kp": gains.kp,
        "ki": gains.ki,
        "kd": gains.kd,
        "derivative_cutoff_hz": cutoff,
        "output_limits": [lo, hi],
    }
    return {"python": f"PID({', '.join(args)})", "json": data}


# ----------------------------------------------------------------------------- report


def robustness(target: Target, values: Mapping[str, float | None]) -> dict[str, Any]:
    """Margins, Ms and bandwidth of the gains: :func:`robustpid.tuning.robustness_report`.

    Only its frequency-domain figures are used (its time responses are kept short: the page
    draws its own, :func:`linear_view`).

    Parameters
    ----------
    target : Target
        The loop.
    values : mapping
        Checked values of a ``"robustness"`` request.
    """
    gains, cutoff = _gains(values)
    model = target.model
    dt = model.delay / 5.0 if model.delay > 0 else 1.0 / target.spec.rate_hz
    rep = robustness_report(
        model, gains, derivative_cutoff_hz=cutoff, sample_time=dt, duration=10.0 * dt
    )
    gm_db = 20.0 * math.log10(rep.gain_margin) if rep.gain_margin > 0 else math.nan
    return {
        "stable": rep.stable,
        "gain_margin": _num(rep.gain_margin),
        "gain_margin_db": _num(gm_db),
        "gain_reduction_margin": _num(rep.gain_reduction_margin),
        "phase_margin_deg": _num(rep.phase_margin_deg),
        "crossover_rad_s": _num(rep.crossover_rad_s),
        "ms": _num(rep.ms),
        "bandwidth_rad_s": _num(rep.bandwidth_rad_s),
    }


# ----------------------------------------------------------------------------- nonlinear


def nonlinear_view(target: Target, values: Mapping[str, float | None]) -> dict[str, Any]:
    """The rig's simulation: a setpoint step at 0, a load step at the horizon, to twice it.

    The PID has the loop's output limits and rate output, the derivative cutoff asked and the
    slew limit ``output_rate_limit`` if given; the sensors' noise and the actuator are the
    rig's. A run that blows up stops where it did (``diverged``).

    Parameters
    ----------
    target : Target
        The loop.
    values : mapping
        Checked values of a ``"nonlinear"`` request.
    """
    gains, cutoff = _gains(values)
    spec = target.spec
    wc = _crossover(target.model, gains, cutoff)
    horizon = _horizon(target, gains, wc)
    # at most 6000 controller ticks a half (the step, then the load): a slow design is cut
    horizon = min(horizon, 6000.0 / spec.rate_hz)
    options: dict[str, Any] = {"derivative_cutoff_hz": cutoff}
    if values.get("output_rate_limit") is not None:
        options["output_rate_limit"] = values["output_rate_limit"]
    res = run_pid(spec, gains, duration=2.0 * horizon, load_at=horizon, **options)
    t = np.asarray(res.t, dtype=float)
    y = np.asarray(res.signals["loop.measurement"], dtype=float)
    u = np.asarray(res.signals["loop.command"], dtype=float)
    # at most about 1500 points a trace: every k-th sample
    k = max(1, len(t) // 1500)
    first = t < horizon
    with np.errstate(all="ignore"):
        sm = step_metrics(t[first], y[first] - spec.y0, spec.step_size)
    return {
        "t": _series(t[::k]),
        "y": _series(y[::k]),
        "u": _series(u[::k]),
        "load_at": horizon,
        "diverged": bool(res.diverged),
        "figures": {
            "rise_time_s": _num(sm["rise_time_s"]),
            "overshoot_pct": _num(sm["overshoot_pct"]),
            "settling_time_s": _num(sm["settling_time_s"]),
        },
    }
