"""Gains that place a loop's gain crossover and phase margin: :func:`tune_for`.

At the crossover ``wc`` the loop ``L = C G`` must satisfy ``|C(j wc) G(j wc)| = 1`` and
``arg L(j wc) = -180 deg + PM``: two equations, so each form keeps one free parameter and the
rest is fixed by a documented choice.

- ``"p"``: ``kp = 1 / |G(j wc)|``; the phase margin is whatever the model's phase gives
  (``180 + arg G(j wc)``), said in :attr:`Design.notes`. With no bandwidth asked, the
  crossover is where the model's phase is ``-180 + PM``.
- ``"pi"``: ``C = kp (1 + 1/(Ti s))``; ``Ti`` sets the phase (between -90 and 0 deg).
- ``"pd"``: ``C = kp + kd s / (1 + s / wf)``; ``kd`` sets the phase (0 to ``90 - atan(wc/wf)``).
- ``"pid"``: ``C = kp (1 + 1/(Ti s) + Td s / (1 + s / wf))`` with ``Ti = 4 Td``
  (:data:`TI_OVER_TD`: the two zeros of the unfiltered PID coincide at ``-1/(2 Td)``; the
  ratio of the Ziegler–Nichols PID rules, and the usual one of frequency-domain PID design);
  ``Td`` sets the phase (-90 to ``90 - atan(wc/wf)`` deg), ``kp`` the gain.

The derivative filter's cutoff is ``wf = 10 wc`` (:data:`FILTER_RATIO`), at most half the
Nyquist frequency of the loop's sample rate where the model knows it (``rate_hz / 4`` [Hz]); a
rig loop's own derivative cutoff is not used, the design sets it.
The gains are those of :class:`robustpid.PID` (parallel form: ``ki = kp / Ti``, ``kd = kp Td``)
and the achieved figures are :func:`~robustpid.tuning.report.robustness_report`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustpid._validate import choice, finite, limits, optional_positive, positive
from robustpid.tuning import report as _report
from robustpid.tuning.loops import LoopSpec, plant_loop
from robustpid.tuning.models import FOPDT, IPDT, Model, PIDGains
from robustpid.tuning.report import RobustnessReport, controller_response, robustness_report

__all__ = [
    "CROSSOVER_TOLERANCE",
    "FILTER_RATIO",
    "FORMS",
    "LIMITS",
    "MAX_LEAD_DEG",
    "MS_CEILING_FACTOR",
    "MS_LIMIT",
    "NYQUIST_FRACTION",
    "PHASE_TOLERANCE_DEG",
    "TI_OVER_TD",
    "Design",
    "InfeasibleDesignError",
    "ms_limit",
    "tune_for",
]

#: The controller forms :func:`tune_for` designs.
FORMS = ("p", "pi", "pd", "pid")
#: ``Ti / Td`` of the PID form: a double zero of the unfiltered PID at ``s = -1 / (2 Td)``.
TI_OVER_TD = 4.0
#: The derivative filter's cutoff over the crossover, ``wf / wc``.
FILTER_RATIO = 10.0
#: The highest crossover, as a fraction of the Nyquist frequency ``pi rate_hz`` [rad/s]: a tenth
#: (``wc h <= 0.31``; the zero-order hold's half sample of delay, in the rigs' models, then costs
#: at most 9 deg of phase, and the sampled PID stays close to the continuous one).
NYQUIST_FRACTION = 0.1
#: With no bandwidth asked: the largest maximum sensitivity allowed for a phase margin of 45 deg
#: or more (see :func:`ms_limit`).
MS_LIMIT = 1.7
#: With a bandwidth asked: the largest Ms accepted, as a multiple of :func:`ms_limit` (3.4 for a
#: margin of 45 deg or more). A loop that meets the margin at its crossover but comes closer to
#: -1 elsewhere (an FOPDT with 80 deg of lead: Ms 157, a gain margin of 0.1 dB) is refused.
MS_CEILING_FACTOR = 2.0
#: With no bandwidth asked: the most phase lead [deg] the PD or PID may give at the crossover. More
#: lead puts the controller's zeros far below the crossover (70 deg: the PID's double zero at
#: ``wc / 8.5``; 83 deg: ``wc / 86``) and the step response creeps to the setpoint on them.
MAX_LEAD_DEG = 70.0
#: How far the robustness report's crossover may be from the design's (a fraction).
CROSSOVER_TOLERANCE = 0.05
#: How far the robustness report's phase margin may be from the design's [deg].
PHASE_TOLERANCE_DEG = 2.0
#: The limits :class:`InfeasibleDesignError` names, and what each means.
LIMITS: dict[str, str] = {
    "delay": "the phase lag of the model's dead time at the crossover is more than the form "
    "can make up",
    "phase": "the model's own phase at the crossover (its poles and zeros) is outside what the "
    "form can bring to the asked phase margin",
    "unstable pole": "the crossover is too low to stabilise an unstable pole of the model",
    "actuator": "the command for a setpoint step would leave the actuator's output limits",
    "sample rate": "the crossover is above the loop's sample rate allows",
    "robustness": "the maximum sensitivity Ms is above the limit (ms_limit with no bandwidth "
    "asked, twice that with one)",
    "stability": "the loop closed at that crossover is unstable (another crossover of the "
    "loop gain, or a resonance)",
}

_PADE_ORDER = 6  # the robustness report's
_SEARCH_STEP = 2.0**0.25  # the grid of crossovers searched for the feasible range
_BISECTIONS = 7


class InfeasibleDesignError(ValueError):
    """The crossover and phase margin asked cannot be met; the message says which limit stops it.

    Parameters
    ----------
    message : str
        What stops the request, with figures.
    limit : str
        One of :data:`LIMITS`.
    max_bandwidth_rad_s : float or None
        The largest crossover [rad/s] below the one asked that meets the request's phase margin
        and every limit, or ``None`` where there is none.
    min_bandwidth_rad_s : float or None
        The smallest crossover [rad/s] above the one asked that does (an unstable pole's lower
        bound), or ``None``.
    """

    def __init__(
        self,
        message: str,
        limit: str,
        max_bandwidth_rad_s: float | None = None,
        min_bandwidth_rad_s: float | None = None,
    ) -> None:
        super().__init__(message)
        self.limit = limit
        self.max_bandwidth_rad_s = max_bandwidth_rad_s
        self.min_bandwidth_rad_s = min_bandwidth_rad_s

    def __reduce__(self) -> tuple[Any, ...]:
        # pickled whole (a worker process's error reaches its caller with its figures)
        return (
            type(self),
            (str(self), self.limit, self.max_bandwidth_rad_s, self.min_bandwidth_rad_s),
        )


def ms_limit(phase_margin_deg: float) -> float:
    """The largest Ms :func:`tune_for` accepts when it picks the crossover itself.

    :data:`MS_LIMIT` (1.7, the top of the range Skogestad's SIMC rules reach), raised for small
    phase margins to 1.2 times the least Ms any loop with that margin has, ``1 / (2 sin(PM/2))``
    (the distance from -1 to the loop at its crossover is ``2 sin(PM/2)``): 2.3 for 30 deg.

    Parameters
    ----------
    phase_margin_deg : float
        The phase margin asked [deg], in (0, 90).
    """
    pm = finite("phase_margin_deg", phase_margin_deg)
    if not 0.0 < pm < 90.0:
        raise ValueError(f"phase_margin_deg must be in (0, 90) deg, got {pm!r}")
    return max(MS_LIMIT, 1.2 / (2.0 * math.sin(math.radians(pm) / 2.0)))


def _short(value: float) -> str:
    # six significant digits, as Python reads it back
    return repr(float(f"{value:.6g}"))


@dataclass(frozen=True)
class Design:
    """Gains from :func:`tune_for` and what the robustness report measured of them.

    Attributes
    ----------
    kp, ki, kd : float
        The gains of :class:`robustpid.PID` [command/error, command/(error s), command s/error].
    d_cutoff_hz : float or None
        The derivative filter's cutoff [Hz] (``None``: no derivative).
    crossover_rad_s : float
        The achieved gain crossover [rad/s] (the robustness report's).
    phase_margin_deg : float
        The achieved phase margin [deg] (the robustness report's).
    gain_margin_db : float
        The gain margin [dB] (``inf``: the gain may grow without bound).
    ms : float
        The maximum sensitivity ``max |1 / (1 + L)|``.
    form : str
        The form designed, one of :data:`FORMS`.
    requested_crossover_rad_s : float
        The crossover the gains were solved for [rad/s] (the one asked, or the one chosen).
    requested_phase_margin_deg : float
        The phase margin asked [deg].
    gain_reduction_margin_db : float or None
        For an open-loop unstable model: how far [dB, negative] the gain may fall before the
        loop goes unstable; ``None`` where there is no such bound.
    output_limits : (float or None, float or None)
        The actuator's limits the model knows (a rig's loop), for :meth:`pid_kwargs`.
    feedforward : float
        The command at the operating point (a rig's loop: hover thrust), for :meth:`pid_kwargs`.
    notes : tuple of str
        What the design chose or could not do (the P form's phase margin, a chosen crossover).
    model : Model
        The model designed on: the one given, negated for a negative gain (and for a rig's
        reverse-acting loop, whose loop negates the signals).
    direction : {"direct", "reverse"}
        ``"reverse"`` for a model whose gain is negative: the gains are those of the negated
        loop, for ``PID(..., direction="reverse")`` (in :meth:`pid_kwargs`).
    """

    kp: float
    ki: float
    kd: float
    d_cutoff_hz: float | None
    crossover_rad_s: float
    phase_margin_deg: float
    gain_margin_db: float
    ms: float
    form: str = "pid"
    requested_crossover_rad_s: float = math.nan
    requested_phase_margin_deg: float = math.nan
    gain_reduction_margin_db: float | None = None
    output_limits: tuple[float | None, float | None] = (None, None)
    feedforward: float = 0.0
    notes: tuple[str, ...] = ()
    model: Model | None = field(default=None, repr=False, compare=False)
    direction: str = "direct"

    def gains(self) -> PIDGains:
        """The gains as :class:`~robustpid.tuning.models.PIDGains` (for the tuning functions)."""
        return PIDGains(
            self.kp,
            self.ki,
            self.kd,
            f"tune_for({self.form}, {self.requested_crossover_rad_s:.4g} rad/s, "
            f"{self.requested_phase_margin_deg:g} deg)",
            self.notes,
        )

    def report(self, **options: Any) -> RobustnessReport:
        """The full robustness report of the gains on ``model``, with its time responses.

        Parameters
        ----------
        **options
            Further keywords of :func:`~robustpid.tuning.report.robustness_report`
            (``step_size``, ``duration``, ...); the derivative cutoff is the design's.
        """
        if self.model is None:
            raise ValueError("the design carries no model to report on")
        return robustness_report(
            self.model, self.gains(), derivative_cutoff_hz=self.d_cutoff_hz, **options
        )

    def pid_kwargs(self) -> dict[str, Any]:
        """Keywords for :class:`robustpid.PID`: ``PID(**design.pid_kwargs())``.

        The gains, the derivative cutoff when there is a derivative, the output limits and
        feed-forward where the model knows them (a rig's loop), and ``direction="reverse"`` for
        a model whose gain is negative.
        """
        out: dict[str, Any] = {"kp": self.kp, "ki": self.ki, "kd": self.kd}
        if self.d_cutoff_hz is not None:
            out["derivative_cutoff_hz"] = self.d_cutoff_hz
        if self.output_limits != (None, None):
            out["output_limits"] = self.output_limits
        if self.feedforward != 0.0:
            out["feedforward"] = self.feedforward
        if self.direction != "direct":
            out["direction"] = self.direction
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON: an infinite gain margin is ``None`` (no phase crossover)."""

        def plain(v: float | None) -> float | None:
            return v if v is not None and math.isfinite(v) else None

        return {
            "kp": self.kp,
            "ki": self.ki,
            "kd": self.kd,
            "d_cutoff_hz": self.d_cutoff_hz,
            "crossover_rad_s": self.crossover_rad_s,
            "phase_margin_deg": self.phase_margin_deg,
            "gain_margin_db": plain(self.gain_margin_db),
            "ms": self.ms,
            "form": self.form,
            "requested_crossover_rad_s": self.requested_crossover_rad_s,
            "requested_phase_margin_deg": self.requested_phase_margin_deg,
            "gain_reduction_margin_db": plain(self.gain_reduction_margin_db),
            "output_limits": list(self.output_limits),
            "feedforward": self.feedforward,
            "notes": list(self.notes),
            "direction": self.direction,
            "pid_kwargs": {
                k: list(v) if isinstance(v, tuple) else v for k, v in self.pid_kwargs().items()
            },
        }

    def __str__(self) -> str:
        """``PID(kp=..., ki=..., kd=..., ...)``: a line to paste (six significant digits)."""
        parts = []
        for key, value in self.pid_kwargs().items():
            if isinstance(value, tuple):
                text = "(" + ", ".join("None" if v is None else _short(v) for v in value) + ")"
            elif isinstance(value, str):
                text = f'"{value}"'
            else:
                text = _short(value)
            parts.append(f"{key}={text}")
        return f"PID({', '.join(parts)})"


# --- the model, as the design sees it --------------------------------------------------------


@dataclass(frozen=True)
class _Plant:
    model: Model
    rate_hz: float | None
    output_limits: tuple[float | None, float | None]
    u0: float
    step: float
    rhp_poles: tuple[complex, ...]
    zeros: tuple[complex, ...]
    poles: tuple[complex, ...]
    gain_sign: float  # angle of the leading coefficient ratio [rad]: 0 or pi
    offset_deg: float  # added to the factors' phase sum: the low-frequency anchor
    pade: tuple[np.ndarray, np.ndarray] = (np.ones(1), np.ones(1))  # the report's Pade model
    # a process whose gain is negative: designed negated (its limits and operating command
    # too), for a PID run with direction="reverse"
    reverse: bool = False

    @property
    def w_max_sampled(self) -> float:
        return math.inf if self.rate_hz is None else NYQUIST_FRACTION * math.pi * self.rate_hz

    def response(self, w: float) -> complex:
        return complex(self.model.frequency_response(w))

    def phase_deg(self, w: float, *, delay: bool = True) -> float:
        # continuous phase of G(j w) [deg]: a sum over the factors, each continuous in w > 0
        ph = self.gain_sign
        ph += sum(math.atan2(w - z.imag, -z.real) for z in self.zeros)
        ph -= sum(math.atan2(w - p.imag, -p.real) for p in self.poles)
        out = math.degrees(ph) + self.offset_deg
        return out - (math.degrees(self.model.delay * w) if delay else 0.0)

    def scales(self) -> list[float]:
        # the model's characteristic frequencies [rad/s]
        out = [abs(r) for r in (*self.poles, *self.zeros) if abs(r) > 1e-12]
        if self.model.delay > 0:
            out.append(1.0 / self.model.delay)
        if self.rate_hz is not None:
            out.append(self.w_max_sampled)
        return out or [1.0]


def _lowest(coeffs: tuple[float, ...]) -> tuple[int, float]:
    # (power of s, coefficient) of the lowest-order non-zero term
    for k, c in enumerate(reversed(coeffs)):
        if c != 0.0:
            return k, c
    raise ValueError("a zero polynomial")  # pragma: no cover - Model refuses it


def _from_control(system: Any) -> Model:
    import control

    if not (system.ninputs == 1 and system.noutputs == 1):
        raise ValueError(
            f"model: a single-input single-output system is needed, got {system.ninputs} "
            f"inputs and {system.noutputs} outputs"
        )
    if not control.isctime(system):
        raise ValueError(
            f"model: a continuous-time system is needed, got a discrete one (dt = {system.dt})"
        )
    tf = control.tf(system)
    num = np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float)
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise ValueError("model: the transfer function's coefficients must be finite")
    return Model(tuple(num), tuple(den), 0.0, "transfer function")


def _plant(
    model: object, rate_hz: float | None, output_limits: object, step: float | None
) -> _Plant:
    u0, spec_step = 0.0, 1.0
    spec_rate: float | None = None
    spec_limits: tuple[float | None, float | None] = (None, None)
    if isinstance(model, str):
        model = plant_loop(model)
    if isinstance(model, LoopSpec):
        if model.model is None:
            raise ValueError(f"model: the loop {model.name!r} has no linear model")
        base = model.model
        if model.reverse:  # the rig's loop negates the signals: the PID sees -G
            base = Model(tuple(-c for c in base.num), base.den, base.delay, base.name)
        u0, spec_rate = model.u0, model.rate_hz
        spec_limits, spec_step = model.output_limits, model.step_size
    elif isinstance(model, (FOPDT, IPDT)):
        base = model.model()
    elif isinstance(model, Model):
        base = model
    else:
        try:
            import control
        except ImportError:  # pragma: no cover - python-control is a dependency of tuning
            control = None
        if control is None or not isinstance(model, control.LTI):
            raise TypeError(
                "model must be a rig's loop name, a LoopSpec, a Model, a FOPDT, an IPDT or a "
                f"python-control system, got {type(model).__name__}"
            )
        base = _from_control(model)
    coeffs = (*base.num, *base.den)
    if not all(math.isfinite(c) for c in coeffs):
        raise ValueError("model: the coefficients must be finite")
    rate = optional_positive("rate_hz", rate_hz) if rate_hz is not None else spec_rate
    lims = limits("output_limits", output_limits) if output_limits is not None else spec_limits
    size = positive("step", step) if step is not None else spec_step
    zeros = tuple(complex(z) for z in np.roots(base.num)) if len(base.num) > 1 else ()
    poles = tuple(complex(p) for p in np.roots(base.den)) if len(base.den) > 1 else ()
    scale = max([abs(p) for p in poles] + [1.0])
    rhp = tuple(p for p in poles if p.real > 1e-9 * scale)
    n_rhp_real = sum(1 for p in rhp if abs(p.imag) <= 1e-9 * scale)
    k_num, c_num = _lowest(base.num)
    k_den, c_den = _lowest(base.den)
    reverse = (c_num / c_den) * (-1.0) ** n_rhp_real < 0
    if reverse:  # more command, less output: the negated loop, with the actuator's frame
        base = Model(tuple(-c for c in base.num), base.den, base.delay, base.name)
        lims = _negated(lims)
        u0 = -u0
    lead_num, lead_den = base.num[0], base.den[0]
    sign = 0.0 if lead_num / lead_den > 0 else math.pi
    # the low-frequency anchor: G ~ c s^k, arg = 90 k deg, and -180 deg for each real
    # unstable pole (1 / (s - a) starts at -180 and rises to -90)
    anchor = 90.0 * (k_num - k_den) - 180.0 * n_rhp_real
    plant = _Plant(base, rate, lims, float(u0), size, rhp, zeros, poles, sign, 0.0, reverse=reverse)
    small = 1e-9 * min(plant.scales())
    raw = plant.phase_deg(small, delay=False)
    offset = 360.0 * round((anchor - raw) / 360.0)
    lti = base.lti(_PADE_ORDER)
    pade = (
        np.atleast_1d(np.squeeze(lti.num[0][0])).astype(float),
        np.atleast_1d(np.squeeze(lti.den[0][0])).astype(float),
    )
    return _Plant(base, rate, lims, float(u0), size, rhp, zeros, poles, sign, offset, pade, reverse)


# --- one design at one crossover -------------------------------------------------------------


@dataclass(frozen=True)
class _Attempt:
    wc: float
    gains: PIDGains | None
    cutoff_hz: float | None
    limit: str | None  # the limit that stops it (None: feasible)
    reason: str
    report: RobustnessReport | None = None
    predicted_pm: float = math.nan
    slower: bool | None = True  # whether a slower crossover may meet it (None: either way)


def _phase_range(form: str, r: float) -> tuple[float, float]:
    # the controller phases [deg] each form reaches with gains >= 0 (open interval)
    top = 90.0 - math.degrees(math.atan(r))
    return {"p": (0.0, 0.0), "pi": (-90.0, 0.0), "pd": (0.0, top), "pid": (-90.0, top)}[form]


def _solve(form: str, m: float, phi: float, wc: float, r: float) -> PIDGains:
    # the gains with |C(j wc)| = m and arg C(j wc) = phi [rad]
    if form == "p":
        return PIDGains(m)
    if form == "pi":
        return PIDGains(m * math.cos(phi), -wc * m * math.sin(phi))
    q = 1.0 + r * r
    if form == "pd":
        kd = m * math.sin(phi) * q / wc
        return PIDGains(m * (math.cos(phi) - r * math.sin(phi)), 0.0, kd)
    a, t = TI_OVER_TD, math.tan(phi)
    lead = 1.0 - r * t
    x = (a * q * t + math.sqrt((a * q * t) ** 2 + 4.0 * a * q * lead)) / (2.0 * a * lead)
    c = complex(1.0 + x * r / q, x / q - 1.0 / (a * x))  # C(j wc) / kp, x = wc Td
    kp = m / abs(c)
    td = x / wc
    return PIDGains.from_standard(kp, a * td, td)


def _cutoff_hz(plant: _Plant, form: str, wc: float) -> float | None:
    if form in ("p", "pi"):
        return None
    hz = FILTER_RATIO * wc / (2.0 * math.pi)
    if plant.rate_hz is not None:
        hz = min(hz, plant.rate_hz / 4.0)
    return hz


def _figures(plant: _Plant, gains: PIDGains, cutoff_hz: float | None) -> RobustnessReport:
    # the robustness report's frequency figures (margins, crossover, Ms, poles) with time
    # responses of a few samples only: they are not read here, and cost most of the report
    span = plant.model.delay if plant.model.delay > 0 else 1e-3
    return robustness_report(
        plant.model, gains, derivative_cutoff_hz=cutoff_hz, duration=span, sample_time=span / 2
    )


def _controller_polys(gains: PIDGains, cutoff_hz: float | None) -> tuple[np.ndarray, np.ndarray]:
    # C(s) = kp + ki/s + kd s / (tf s + 1) as (numerator, denominator), highest power first
    tf = 0.0 if cutoff_hz is None else 1.0 / (2.0 * math.pi * cutoff_hz)
    lag = np.array([tf, 1.0]) if tf > 0 else np.ones(1)
    num = np.polyadd(gains.kp * np.polymul(lag, [1.0, 0.0]), gains.kd * np.array([1.0, 0.0, 0.0]))
    if gains.ki > 0:
        num = np.polyadd(num, gains.ki * lag)
        return num, np.polymul(lag, [1.0, 0.0])
    return np.polydiv(num, [1.0, 0.0])[0], lag


def _quick(plant: _Plant, gains: PIDGains, cutoff_hz: float | None) -> tuple[bool, int, float]:
    # what the search needs, cheaply, as the report computes it: stability (the closed-loop
    # poles with the report's Pade delay), the number of gain crossovers and Ms (the exact
    # response on the report's grid)
    nc, dc = _controller_polys(gains, cutoff_hz)
    ng, dg = plant.pade
    char = np.polyadd(np.polymul(dc, dg), np.polymul(nc, ng))
    stable = bool(np.all(np.roots(char).real < 0))
    w = _report._frequency_grid(plant.model, gains, cutoff_hz)
    loop = controller_response(gains, w, cutoff_hz) * plant.model.frequency_response(w)
    mag = np.abs(loop)
    crossings = int(np.count_nonzero(np.diff(np.sign(mag - 1.0)) != 0))
    ms = float(np.max(1.0 / np.abs(1.0 + loop)))
    return stable, crossings, ms


def _command_peak(
    plant: _Plant, gains: PIDGains, cutoff_hz: float | None, wc: float
) -> tuple[float, float]:
    # the command's range (min, max) for a setpoint step of plant.step from the operating
    # point: u = (kp + ki/s) r / (1 + C G) (the derivative on the measurement, as PID's
    # default), the delay as the report's Pade approximant
    from scipy import signal

    nc, dc = _controller_polys(gains, cutoff_hz)
    ng, dg = plant.pade
    char = np.polyadd(np.polymul(dc, dg), np.polymul(nc, ng))
    if gains.ki > 0:  # C_r = (kp s + ki) / s and dc = s (tf s + 1): the s cancels
        num = np.polymul(np.polymul([gains.kp, gains.ki], np.polydiv(dc, [1.0, 0.0])[0]), dg)
    else:
        num = np.polymul(gains.kp * dc, dg)
    horizon = 20.0 / wc + 5.0 * plant.model.delay
    if gains.ki > 0:
        horizon = max(horizon, min(5.0 * gains.ti, 200.0 / wc))
    t = np.linspace(0.0, horizon, 2001)
    with np.errstate(all="ignore"):
        _, y = signal.step((num, char), T=t)
    u = plant.step * np.append(y, gains.kp)  # the kick at the step itself
    if not np.all(np.isfinite(u)):
        return (-math.inf, math.inf)
    return (plant.u0 + float(u.min()), plant.u0 + float(u.max()))


def _attempt(
    plant: _Plant, form: str, pm: float, wc: float, *, choosing: bool, full: bool = True
) -> _Attempt:
    # the design at wc, and the first limit it breaks; with full, judged by the robustness
    # report, else (the search) by the same figures computed cheaply (see _quick)
    if wc > plant.w_max_sampled * (1.0 + 1e-9):
        return _Attempt(
            wc, None, None, "sample rate",
            f"a crossover of {wc:.4g} rad/s is above {NYQUIST_FRACTION:g} of the Nyquist "
            f"frequency of the {plant.rate_hz:g} Hz loop ({plant.w_max_sampled:.4g} rad/s)",
        )  # fmt: skip
    g = plant.response(wc)
    if not (abs(g) > 0 and math.isfinite(abs(g))):
        return _Attempt(wc, None, None, "phase", f"the model's gain at {wc:.4g} rad/s is {abs(g)}")
    arg = plant.phase_deg(wc)
    need = -180.0 + pm - arg  # the controller phase the margin asks [deg]
    cutoff = _cutoff_hz(plant, form, wc)
    r = 0.0 if cutoff is None else wc / (2.0 * math.pi * cutoff)
    lo, hi = _phase_range(form, r)
    m = 1.0 / abs(g)
    predicted = pm
    if form == "p":
        predicted = 180.0 + arg
        phi = 0.0
        if not predicted > 0 or (choosing and predicted < pm):
            return _Attempt(
                wc, None, None, _lag_limit(plant, wc, predicted, 0.0),
                f"under P alone the phase margin at {wc:.4g} rad/s would be {predicted:.1f} deg "
                f"(the model's phase there is {arg:.1f} deg)",
            )  # fmt: skip
    elif choosing and need > MAX_LEAD_DEG and hi > MAX_LEAD_DEG:
        return _Attempt(
            wc, None, None, _lag_limit(plant, wc, need, MAX_LEAD_DEG),
            f"a phase margin of {pm:g} deg at {wc:.4g} rad/s needs {need:.1f} deg of phase lead "
            f"from the controller, more than the {MAX_LEAD_DEG:g} deg a chosen crossover may ask "
            f"(the model's phase there is {arg:.1f} deg)",
        )  # fmt: skip
    elif need >= hi:
        delay_lag = math.degrees(plant.model.delay * wc)
        return _Attempt(
            wc, None, None, _lag_limit(plant, wc, need, hi),
            f"a phase margin of {pm:g} deg at {wc:.4g} rad/s needs {need:.1f} deg of phase lead "
            f"from the controller, and the {form.upper()} form gives less than {hi:.1f} deg "
            f"(the model's phase there is {arg:.1f} deg, {delay_lag:.1f} deg of it the delay)",
        )  # fmt: skip
    elif need <= lo:
        return _Attempt(
            wc, None, None, "phase",
            f"the model's phase at {wc:.4g} rad/s is {arg:.1f} deg: a phase margin of {pm:g} deg "
            f"needs {need:.1f} deg from the controller, and the {form.upper()} form gives no "
            f"more lag than {lo:.0f} deg (the margin would be at least {pm + lo - need:.1f} deg: "
            "ask for more margin or a faster crossover)",
            slower=False,
        )  # fmt: skip
    else:
        phi = math.radians(need)
    gains = _solve(form, m, phi, wc, r)
    report: RobustnessReport | None = None
    if full:
        report = _figures(plant, gains, cutoff)
        stable, ms, crossings = report.stable, report.ms, 1
        got_wc, got_pm = report.crossover_rad_s, report.phase_margin_deg
    else:
        stable, crossings, ms = _quick(plant, gains, cutoff)
        got_wc, got_pm = wc, predicted
    if not stable:
        if plant.rhp_poles:
            fastest = max(abs(p) for p in plant.rhp_poles)
            return _Attempt(
                wc, gains, cutoff, "unstable pole",
                f"the model has an unstable pole at {fastest:.4g} rad/s and a crossover of "
                f"{wc:.4g} rad/s does not stabilise it (the closed loop is unstable)",
                report, slower=False,
            )  # fmt: skip
        return _Attempt(
            wc, gains, cutoff, "stability",
            f"the loop closed for a crossover of {wc:.4g} rad/s is unstable (the loop gain "
            "crosses 1 more than once, or a resonance)",
            report, slower=None,
        )  # fmt: skip
    off_wc = abs(got_wc / wc - 1.0) > CROSSOVER_TOLERANCE
    off_pm = abs(got_pm - predicted) > PHASE_TOLERANCE_DEG
    if off_wc or off_pm or crossings > 1:
        return _Attempt(
            wc, gains, cutoff, "stability",
            f"the loop designed for {wc:.4g} rad/s and {predicted:.1f} deg crosses over at "
            f"{got_wc:.4g} rad/s with {got_pm:.1f} deg (another crossover of the loop gain)",
            report, slower=None,
        )  # fmt: skip
    if plant.output_limits != (None, None):
        u_lo, u_hi = _command_peak(plant, gains, cutoff, wc)
        lim_lo, lim_hi = plant.output_limits
        if (lim_hi is not None and u_hi > lim_hi) or (lim_lo is not None and u_lo < lim_lo):
            if plant.reverse:  # said in the actuator's own frame
                u_lo, u_hi = -u_hi, -u_lo
                lim_lo, lim_hi = _negated((lim_lo, lim_hi))
            return _Attempt(
                wc, gains, cutoff, "actuator",
                f"a setpoint step of {plant.step:.4g} asks the command to span "
                f"[{u_lo:.4g}, {u_hi:.4g}], beyond the output limits "
                f"({_bound(lim_lo)}, {_bound(lim_hi)})",
                report,
            )  # fmt: skip
    ms_cap = ms_limit(pm) if choosing else MS_CEILING_FACTOR * ms_limit(pm)
    if not ms <= ms_cap:
        rule = "a chosen crossover's limit" if choosing else "the ceiling for any crossover"
        return _Attempt(
            wc, gains, cutoff, "robustness",
            f"Ms would be {ms:.3g} at {wc:.4g} rad/s, above {ms_cap:.3g} ({rule}: the loop "
            "would come that close to -1 elsewhere)",
            report,
        )  # fmt: skip
    return _Attempt(wc, gains, cutoff, None, "", report, predicted)


def _negated(lims: tuple[float | None, float | None]) -> tuple[float | None, float | None]:
    # the limits of -u: (-high, -low)
    lo, hi = lims
    return (None if hi is None else 0.0 - hi, None if lo is None else 0.0 - lo)


def _bound(v: float | None) -> str:
    return "None" if v is None else f"{v:.4g}"


def _lag_limit(plant: _Plant, wc: float, need: float, top: float) -> str:
    # the delay when the form would reach the phase without it and it is at least half of the
    # model's lag there; else the model's own phase (its poles: a lag, a motor, an integrator)
    lag = math.degrees(plant.model.delay * wc)
    if lag > 0 and need - lag < top and lag >= -0.5 * plant.phase_deg(wc):
        return "delay"
    return "phase"


# --- the search over crossovers --------------------------------------------------------------


def _search_bounds(plant: _Plant) -> tuple[float, float]:
    scales = plant.scales()
    lo = min(scales) / 100.0
    hi = plant.w_max_sampled if plant.rate_hz is not None else max(scales) * 100.0
    if plant.model.delay > 0:
        hi = min(hi, math.pi / plant.model.delay)  # the delay's lag alone is then 180 deg
    return lo, max(hi, lo * 10.0)


class _Judge:
    # the design at a crossover, cheaply (the search) or by the robustness report (its result)
    def __init__(self, plant: _Plant, form: str, pm: float, choosing: bool) -> None:
        self.plant, self.form, self.pm, self.choosing = plant, form, pm, choosing

    def quick(self, wc: float) -> _Attempt:
        return _attempt(self.plant, self.form, self.pm, wc, choosing=self.choosing, full=False)

    def full(self, wc: float) -> _Attempt:
        return _attempt(self.plant, self.form, self.pm, wc, choosing=self.choosing, full=True)

    def boundary(self, good: _Attempt, bad: float) -> _Attempt | None:
        # bisect (on a log scale) between a feasible and an infeasible crossover, then judge the
        # feasible end by the report (or, failing that, the feasible grid point)
        lo, hi = good.wc, bad
        for _ in range(_BISECTIONS):
            mid = math.sqrt(lo * hi)
            if self.quick(mid).limit is None:
                lo = mid
            else:
                hi = mid
        for w in (lo, good.wc):
            a = self.full(w)
            if a.limit is None:
                return a
        return None


def _fastest(plant: _Plant, form: str, pm: float) -> tuple[_Attempt, _Attempt | None]:
    # the fastest feasible crossover (and the attempt just above it that failed, None if the
    # top of the search was feasible), searched from the top down
    judge = _Judge(plant, form, pm, True)
    lo, hi = _search_bounds(plant)
    w = hi
    above: _Attempt | None = None
    while w >= lo:
        a = judge.quick(w)
        if a.limit is None:
            if above is None:
                top = judge.full(w)
                if top.limit is None:
                    return top, None
                above = top
            else:
                best = judge.boundary(a, above.wc)
                if best is not None:
                    return best, above
                above = judge.full(w)
        else:
            above = a
        w /= _SEARCH_STEP
    assert above is not None
    raise InfeasibleDesignError(
        f"no crossover from {lo:.3g} to {hi:.3g} rad/s meets a phase margin of {pm:g} deg with "
        f"the {form.upper()} form; at the slowest: {above.reason}",
        above.limit or "phase",
    )


def _neighbours(
    plant: _Plant, form: str, pm: float, failed: _Attempt
) -> tuple[float | None, float | None]:
    # the largest feasible crossover below the one that failed, or (when its limit is a lower
    # bound, or nothing is below) the smallest above it; None where none is found
    judge = _Judge(plant, form, pm, False)
    lo, hi = _search_bounds(plant)
    step = _SEARCH_STEP**2
    if failed.slower is not False:
        w, prev = failed.wc / step, failed.wc
        while w >= lo:
            a = judge.quick(w)
            if a.limit is None:
                best = judge.boundary(a, prev)
                if best is not None:
                    return best.wc, None
            prev, w = w, w / step
    if failed.slower is not True:
        w, prev = failed.wc * step, failed.wc
        while w <= hi:
            a = judge.quick(w)
            if a.limit is None:
                best = judge.boundary(a, prev)
                if best is not None:
                    return None, best.wc
            prev, w = w, w * step
    return None, None


def tune_for(
    model: object,
    *,
    bandwidth_rad_s: float | None = None,
    phase_margin_deg: float = 60.0,
    form: str = "pid",
    rate_hz: float | None = None,
    output_limits: tuple[float | None, float | None] | None = None,
    step: float | None = None,
) -> Design:
    """Gains that put the loop's gain crossover at ``bandwidth_rad_s`` with ``phase_margin_deg``.

    Solves ``|C(j wc) G(j wc)| = 1`` and ``arg C(j wc) G(j wc) = -180 + PM`` for the form's
    gains (the module's docstring gives each form's free parameter: the PID keeps ``Ti = 4 Td``
    and a derivative filter at ``10 wc``), then checks the result with
    :func:`~robustpid.tuning.report.robustness_report`: the closed loop is stable, and its
    crossover and phase margin are within 5 % and 2 deg of the request
    (:data:`CROSSOVER_TOLERANCE`, :data:`PHASE_TOLERANCE_DEG`); the figures returned are the
    report's.

    With ``bandwidth_rad_s=None`` the crossover is the fastest at which the phase margin is
    reachable (with ``ki > 0`` for the PI and PID forms), every limit below holds and
    ``Ms <= ms_limit(phase_margin_deg)`` (1.7 for a margin of 45 deg or more): searched on a
    grid of ratio ``2^(1/4)`` from the top (the sample-rate limit, or where the delay alone lags
    180 deg), then bisected.

    Parameters
    ----------
    model : str, LoopSpec, Model, FOPDT, IPDT or python-control system
        The process, command -> measurement: a rig's loop by name (``"pendulum"``, ``"altitude"``,
        ``"dc_motor"``, ``"dc_motor_position"``, see :func:`~robustpid.tuning.loops.plant_loop`)
        or its :class:`~robustpid.tuning.loops.LoopSpec` (the linearised model, the controller
        rate, the actuator's limits, the operating command and the rig's setpoint step), a
        :class:`~robustpid.tuning.models.Model`, a FOPDT or IPDT, or a continuous-time SISO
        python-control ``TransferFunction`` or ``StateSpace``. A model whose gain is negative
        (less output for more command: the static gain's sign, an unstable model's at high
        frequency) is designed negated, for a reverse-acting PID (:attr:`Design.direction`); a
        rig's reverse-acting loop is negated as its loop negates the signals.
    bandwidth_rad_s : float or None
        The gain crossover asked [rad/s], finite and > 0; ``None``: the fastest (see above).
    phase_margin_deg : float
        The phase margin asked [deg], in (0, 90). The P form meets it only where the model's
        phase allows: with a bandwidth asked it places the crossover and says the margin it gets
        in :attr:`Design.notes`.
    form : {"pid", "pi", "pd", "p"}
        The controller's form.
    rate_hz : float or None
        The controller's sample rate [Hz]; ``None``: the rig's, or none known (no sample-rate
        limit, no clipping of the derivative filter).
    output_limits : (float or None, float or None) or None
        The actuator's limits on the command [command units]; ``None``: the rig's, or none.
    step : float or None
        The setpoint step the actuator must follow without saturating [measurement units]
        (from the operating command); ``None``: the rig's setpoint step, or 1 for a model.

    Returns
    -------
    Design
        The gains and the robustness report's figures of them.

    Raises
    ------
    InfeasibleDesignError
        When the request cannot be met: the message names the limit (``error.limit``, one of
        :data:`LIMITS`: the delay, the model's phase, an unstable pole, the actuator, the sample
        rate, stability, robustness: an Ms above twice :func:`ms_limit`, where the loop meets
        the margin at its crossover but comes close to -1 elsewhere) and the largest feasible
        crossover below the one asked
        (``error.max_bandwidth_rad_s``), or the smallest above it where none is below
        (``error.min_bandwidth_rad_s``: an unstable pole).
    TypeError, ValueError
        For an argument of the wrong type or out of range.

    Examples
    --------
    >>> from robustpid import PID
    >>> from robustpid.tuning import FOPDT, tune_for
    >>> design = tune_for(FOPDT(gain=2.0, time_constant=1.0, delay=0.1), bandwidth_rad_s=3.0)
    >>> round(design.crossover_rad_s, 1), round(design.phase_margin_deg)
    (3.0, 60)
    >>> pid = PID(**design.pid_kwargs())
    >>> fastest = tune_for("pendulum", phase_margin_deg=50)
    >>> fastest.ms <= 1.7
    True
    """
    choice("form", form, FORMS)
    pm = finite("phase_margin_deg", phase_margin_deg)
    if not 0.0 < pm < 90.0:
        raise ValueError(f"phase_margin_deg must be in (0, 90) deg, got {pm!r}")
    wc_asked = None if bandwidth_rad_s is None else positive("bandwidth_rad_s", bandwidth_rad_s)
    plant = _plant(model, rate_hz, output_limits, step)
    notes: list[str] = []
    if wc_asked is None:
        a, above = _fastest(plant, form, pm)
        if above is None and plant.rate_hz is None and plant.model.delay == 0:
            raise ValueError(
                "bandwidth_rad_s: nothing in the model limits the crossover (no dead time, no "
                "sample rate, no actuator limit stops it up to "
                f"{a.wc:.3g} rad/s): give bandwidth_rad_s, or rate_hz or output_limits"
            )
        if above is not None:
            stop = f"{above.limit}: {above.reason}"
        elif plant.rate_hz is not None and a.wc >= plant.w_max_sampled * (1.0 - 1e-9):
            stop = (
                f"sample rate: {NYQUIST_FRACTION:g} of the Nyquist frequency of the "
                f"{plant.rate_hz:g} Hz loop"
            )
        else:
            stop = "the top of the search"
        notes.append(f"crossover chosen: the fastest that meets every limit ({stop})")
    else:
        a = _attempt(plant, form, pm, wc_asked, choosing=False)
        if a.limit is not None:
            below, above_wc = _neighbours(plant, form, pm, a)
            if below is not None:
                where = f"; the largest feasible crossover is {below:.4g} rad/s"
            elif above_wc is not None:
                where = f"; the smallest feasible crossover is {above_wc:.4g} rad/s"
            else:
                where = "; no crossover meets the request"
            raise InfeasibleDesignError(f"{a.limit}: {a.reason}{where}", a.limit, below, above_wc)
    assert a.gains is not None and a.report is not None
    rep = a.report
    lead = -180.0 + pm - plant.phase_deg(a.wc)
    if form in ("pd", "pid") and lead > MAX_LEAD_DEG:
        notes.append(
            f"the controller gives {lead:.1f} deg of phase lead at the crossover, more than "
            f"{MAX_LEAD_DEG:g} deg: its zeros are far below the crossover and the step response "
            "creeps to the setpoint on them"
        )
    if form == "p":
        notes.append(
            f"form p sets only the gain: the phase margin is {rep.phase_margin_deg:.1f} deg "
            f"(asked {pm:g} deg)"
        )
    limits_given = _negated(plant.output_limits) if plant.reverse else plant.output_limits
    if plant.reverse:
        notes.append(
            "the model's gain is negative: the gains are the negated loop's, for "
            'PID(..., direction="reverse")'
        )
    gm_db = 20.0 * math.log10(rep.gain_margin) if math.isfinite(rep.gain_margin) else math.inf
    grm = rep.gain_reduction_margin
    grm_db = 20.0 * math.log10(grm) if grm > 0 else None
    return Design(
        kp=a.gains.kp,
        ki=a.gains.ki,
        kd=a.gains.kd,
        d_cutoff_hz=a.cutoff_hz,
        crossover_rad_s=rep.crossover_rad_s,
        phase_margin_deg=rep.phase_margin_deg,
        gain_margin_db=gm_db,
        ms=rep.ms,
        form=form,
        requested_crossover_rad_s=a.wc,
        requested_phase_margin_deg=pm,
        gain_reduction_margin_db=grm_db,
        output_limits=limits_given,
        feedforward=-plant.u0 if plant.reverse else plant.u0,
        notes=tuple(notes),
        model=plant.model,
        direction="reverse" if plant.reverse else "direct",
    )
