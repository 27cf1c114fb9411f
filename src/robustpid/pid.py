"""The robust discrete PID controller.

The control law is pure: time enters as ``dt`` (seconds); the one convenience, ``dt=None``, reads
an injectable monotonic clock. ``update`` allocates no container and calls no builtin on its
common path, so one update costs a few hundred nanoseconds on CPython.

The module reads as behaviour: the settings (one frozen record, :class:`_Settings`, the source
of every option's default, rule, attribute and ``repr``, and of what the law is specialised
for), the state, and the modes. The update law itself, and its specialisation per feature set,
is :mod:`robustpid._law`.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import math
import threading
import time
from bisect import bisect_right as _bisect_right
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Concatenate, Generic, NamedTuple, ParamSpec, TypeVar, overload

from robustpid import _validate

# (the fault codes are this module's too: a loop compares PID.last_fault with them)
from robustpid._law import FAULT_APPLIED as FAULT_APPLIED
from robustpid._law import FAULT_CLOCK as FAULT_CLOCK
from robustpid._law import FAULT_DT as FAULT_DT
from robustpid._law import FAULT_ERROR as FAULT_ERROR
from robustpid._law import FAULT_FEEDFORWARD as FAULT_FEEDFORWARD
from robustpid._law import FAULT_INPUT as FAULT_INPUT
from robustpid._law import FAULT_MAP as FAULT_MAP
from robustpid._law import FAULT_MAP_VALUE as FAULT_MAP_VALUE
from robustpid._law import FAULT_NONE as FAULT_NONE
from robustpid._law import FAULT_OVERFLOW as FAULT_OVERFLOW
from robustpid._law import FAULT_RATE as FAULT_RATE
from robustpid._law import FAULT_SCHEDULE as FAULT_SCHEDULE
from robustpid._law import FAULT_SCHEDULE_RANGE as FAULT_SCHEDULE_RANGE
from robustpid._law import FAULT_STEP as FAULT_STEP
from robustpid._law import install, plain_class
from robustpid.schedule import GainSchedule

__all__ = ["ANTI_WINDUP_STRATEGIES", "DIRECTIONS", "DT_POLICIES", "PID", "PIDComponents"]

_INF = math.inf
_FIRST_CLOCKED_DT = 1e-9  # [s]
_MIN_TRACKING_TIME = 1e-6  # [s] a floor for gains whose Tt underflows
_TWO_PI = 2.0 * math.pi

#: Names accepted by ``PID(anti_windup=...)``.
ANTI_WINDUP_STRATEGIES = ("none", "clamp", "conditional", "back_calculation")
#: Names accepted by ``PID(dt_policy=...)``.
DT_POLICIES = ("measured", "nominal", "clamped")
#: Names accepted by ``PID(direction=...)``.
DIRECTIONS = ("direct", "reverse")
_DERIVATIVE_ON = ("measurement", "error")


class PIDComponents(NamedTuple):
    """The terms of the last update, for logging and tuning.

    Attributes
    ----------
    p, i, d, feedforward : float
        The proportional, integral, derivative and feed-forward terms [output units].
    output : float
        The command returned (after limits and slew limit) [output units].
    saturated : int
        +1 if the command was held at its upper bound (output limit or slew limit), -1 at its
        lower bound, 0 if not.
    rate_limited : bool
        Whether the slew limit changed the command.
    """

    p: float
    i: float
    d: float
    feedforward: float
    output: float
    saturated: int
    rate_limited: bool


_new_tuple = tuple.__new__  # builds a NamedTuple without its Python-level __new__


# the one validation layer (robustpid._validate), under the names this module has always used
_real = _validate.real
_finite = _validate.finite
_positive = _validate.positive
_optional_positive = _validate.optional_positive
_limits = _validate.limits
_flag = _validate.flag


def _gain(name: str, value: object) -> float:
    # a gain: finite and >= 0; a negative one is refused with the way to a reverse-acting loop
    v = _finite(name, value)
    if v < 0.0:
        raise ValueError(
            f"{name} must be >= 0, got {v!r} (for a loop designed with negative gains, give "
            'their magnitudes and direction="reverse")'
        )
    return v


def _deadband(name: str, value: object) -> float:
    return _validate.nonnegative(name, value)


def _optional_schedule(name: str, value: object) -> GainSchedule | None:
    if value is None or isinstance(value, GainSchedule):
        return value
    raise TypeError(f"{name} must be a robustpid.GainSchedule or None, got {value!r}")


def _deadbanded(e: float, band: float) -> float:
    # the error P and I see with a deadband (the law's lines, for the paths off the hot one)
    if e > band:
        return e - band
    if e < -band:
        return e + band
    return e - e


def _bounds(limits: tuple[float | None, float | None]) -> tuple[float, float]:
    # checked limits as two floats, -inf / +inf where unbounded
    lo, hi = limits
    return (-_INF if lo is None else lo, _INF if hi is None else hi)


def _shown_limits(lo: float, hi: float) -> str:
    return repr((None if lo == -_INF else lo, None if hi == _INF else hi))


_Gains = tuple[float, float, float, float]  # (kp, ki, kd, setpoint_weight)


def _clock_rule(name: str, value: object) -> Callable[[], float]:
    if not callable(value):
        raise TypeError(f"{name} must be callable, got {value!r}")
    return value


def _optional_finite(name: str, value: object) -> float | None:
    return None if value is None else _finite(name, value)


def _optional_map(name: str, value: object) -> Callable[[float], float] | None:
    return None if value is None else _validate.unary_callable(name, value)


def _one_of(choices: tuple[str, ...]) -> Callable[[str, object], str]:
    def rule(name: str, value: object) -> str:
        return _validate.choice(name, value, choices)

    return rule


def _bounded(name: str, value: object) -> tuple[float | None, float | None]:
    # limits, an infinite bound written as None (unbounded on that side)
    lo, hi = _limits(name, value)
    return (None if lo == -_INF else lo, None if hi == _INF else hi)


def _dt_pair(name: str, value: object) -> tuple[float, float] | None:
    if value is None:
        return None
    lo, hi = _limits(name, value)
    if lo is None or hi is None:
        raise ValueError(f"{name} needs both bounds")
    return (_positive(f"{name}[0]", lo), _positive(f"{name}[1]", hi))


def _rule(
    check: Callable[[str, Any], Any], doc: str = "", *, settable: bool = True, live: bool = False
) -> dict[str, Any]:
    # A field's metadata: ``check(name, value)`` returns the value checked (and converted: an
    # int to a float, an infinite limit to None) or raises; ``doc`` is the docstring of the PID
    # attribute that shows it; ``settable``: that attribute may be assigned (else the option is
    # fixed at construction); ``live``: written at run time through a property of its own, to
    # a slot of the controller (the gains, published to the law from any thread, and the
    # setpoint, set every tick): the record keeps the value given at construction, and
    # ``PID._current()`` is the record with the live values.
    return {"check": check, "doc": doc, "settable": settable, "live": live}


@dataclass(frozen=True, kw_only=True)
class _Settings:
    """Every option of a :class:`PID`, checked: the one source of their defaults and rules.

    The fields are ``PID``'s constructor arguments, in their order, with their defaults (the
    constructor takes this signature); each field's metadata holds its rule (see :func:`_rule`).
    A record is checked whole when it is made, also by :func:`dataclasses.replace` (a setter's
    path, :meth:`PID._configure`). ``PID``'s ``repr`` lists the fields that differ from their
    defaults, each option is a ``PID`` attribute (:class:`_Setting`), and :meth:`features` and
    :meth:`law_settings` are what the law is specialised for and what it reads
    (:mod:`robustpid._law`). The law never reads the record: it reads the constants that
    :meth:`law_settings` gives, bound when it is installed. Only :meth:`PID._configure` (and
    construction) replaces a controller's record; a retune (new gains) never does, so that a
    setting changed from one thread and gains published from another cannot undo each other.

    """

    # (the gains may be given by position, every other option by keyword only)
    kp: float = field(kw_only=False, metadata=_rule(_gain, live=True))
    ki: float = field(default=0.0, kw_only=False, metadata=_rule(_gain, live=True))
    kd: float = field(default=0.0, kw_only=False, metadata=_rule(_gain, live=True))
    setpoint: float = field(default=0.0, metadata=_rule(_finite, live=True))
    output_limits: tuple[float | None, float | None] = field(
        default=(None, None),
        metadata=_rule(
            _bounded, "The command bounds ``(low, high)`` [output units]; ``None`` means unbounded."
        ),
    )
    anti_windup: str = field(
        default="clamp",
        metadata=_rule(
            _one_of(ANTI_WINDUP_STRATEGIES),
            "The anti-windup strategy; may be changed between updates (the integral is kept).",
        ),
    )
    integral_limits: tuple[float | None, float | None] = field(
        default=(None, None),
        metadata=_rule(
            _bounded, "Hard bounds on the integral term ``(low, high)`` [output units]."
        ),
    )
    tracking_time: float | None = field(
        default=None,
        metadata=_rule(
            _optional_positive,
            "``Tt`` of back-calculation [s] as set (``None``: the Åström–Hägglund default).",
        ),
    )
    derivative_on: str = field(
        default="measurement",
        metadata=_rule(
            _one_of(_DERIVATIVE_ON),
            '``"measurement"`` or ``"error"``: what the D term differentiates.',
            settable=False,
        ),
    )
    derivative_cutoff_hz: float | None = field(
        default=None,
        metadata=_rule(
            _optional_positive,
            "Cutoff of the derivative low-pass [Hz], or ``None`` for no filter.",
        ),
    )
    setpoint_weight: float = field(default=1.0, metadata=_rule(_finite, live=True))
    output_rate_limit: float | None = field(
        default=None,
        metadata=_rule(
            _optional_positive,
            """The largest ``|du/dt|`` [output units / s], or ``None``.

        It holds in every mode: in manual mode (and across :meth:`set_auto_mode`) the command
        moves towards :attr:`manual_output` at this rate, it does not jump there.
        """,
        ),
    )
    feedforward: float = field(
        default=0.0, metadata=_rule(_finite, "The constant feed-forward [output units].")
    )
    error_map: Callable[[float], float] | None = field(
        default=None,
        metadata=_rule(
            _optional_map,
            "The map applied to the error and its changes, or ``None``.",
            settable=False,
        ),
    )
    dt_policy: str = field(
        default="measured",
        metadata=_rule(_one_of(DT_POLICIES), "Which ``dt`` the I and D terms use.", settable=False),
    )
    nominal_dt: float | None = field(
        default=None,
        metadata=_rule(
            _optional_positive, "The loop period [s] of ``dt_policy='nominal'``.", settable=False
        ),
    )
    dt_limits: tuple[float, float] | None = field(
        default=None,
        metadata=_rule(
            _dt_pair, "``(min, max)`` [s] of ``dt_policy='clamped'``, or ``None``.", settable=False
        ),
    )
    max_dt: float | None = field(
        default=None,
        metadata=_rule(
            _optional_positive, "The longest ``dt`` that is not a stalled loop [s], or ``None``."
        ),
    )
    starting_output: float | None = field(
        default=None,
        metadata=_rule(
            _optional_finite,
            "The command a new (or reset) controller starts from, or ``None``.",
            settable=False,
        ),
    )
    deadband: float = field(
        default=0.0,
        metadata=_rule(
            _deadband,
            "The error's deadband [measurement units]: P and I see "
            "``sign(e) * max(|e| - deadband, 0)``.",
            settable=False,
        ),
    )
    direction: str = field(
        default="direct",
        metadata=_rule(
            _one_of(DIRECTIONS),
            '``"direct"`` or ``"reverse"`` (the command of the negated loop, same limits).',
            settable=False,
        ),
    )
    schedule: GainSchedule | None = field(
        default=None,
        metadata=_rule(
            _optional_schedule,
            "The gain schedule read by ``update(..., schedule_value=x)``, or ``None``.",
            settable=False,
        ),
    )
    clock: Callable[[], float] = field(
        default=time.monotonic,
        metadata=_rule(
            _clock_rule, "The monotonic clock read by ``update(..., dt=None)``.", settable=False
        ),
    )

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, f.metadata["check"](f.name, getattr(self, f.name)))
        self._check()

    def _check(self) -> None:
        # the rules between fields: contradictory settings are refused
        policy = self.dt_policy
        if policy == "nominal" and self.nominal_dt is None:
            raise ValueError('dt_policy="nominal" needs nominal_dt')
        if (policy == "clamped") != (self.dt_limits is not None):
            raise ValueError('dt_limits goes with dt_policy="clamped", and it needs them')
        max_dt = self.max_dt
        if max_dt is not None:
            nominal = self.nominal_dt
            if nominal is not None and max_dt < nominal:
                raise ValueError(
                    f"max_dt={max_dt!r} is below nominal_dt={nominal!r}: every tick at the loop "
                    "period would count as a stalled loop"
                )
            if self.dt_limits is not None and max_dt < self.dt_limits[1]:
                raise ValueError(
                    f"max_dt={max_dt!r} is below the dt_limits maximum {self.dt_limits[1]!r}: a "
                    "dt that dt_limits lets through would count as a stalled loop"
                )
        # Integral limits that overlap neither the output limits nor the output limits shifted
        # by the feed-forward (the integral trims around it) leave no integral for which the
        # command at zero error is inside the limits: every steady state would be saturated.
        lo, hi = _bounds(self.output_limits)
        i_min, i_max = _bounds(self.integral_limits)
        ff = self.feedforward
        if (i_min > hi or i_max < lo) and (i_min + ff > hi or i_max + ff < lo):
            shown = f" (nor those limits minus the feedforward {ff!r})" if ff else ""
            raise ValueError(
                f"integral_limits {_shown_limits(i_min, i_max)} cannot overlap output_limits "
                f"{_shown_limits(lo, hi)}{shown}: the integral alone would hold every command "
                "beyond a limit"
            )

    def gains(self) -> _Gains:
        """``(kp, ki, kd, setpoint_weight)``."""
        return (self.kp, self.ki, self.kd, self.setpoint_weight)

    def trusted(self, **changes: Any) -> _Settings:
        """A copy with ``changes``, not checked: for values checked already (published gains)."""
        new = copy.copy(self)
        for name, value in changes.items():
            object.__setattr__(new, name, value)
        return new

    def features(self, gains: _Gains | None = None) -> frozenset[str]:
        """The features of :mod:`robustpid._law` these settings use (the modes aside).

        Parameters
        ----------
        gains : (kp, ki, kd, setpoint_weight) or None
            The gains the law runs with (a controller's own, see :func:`_rule`'s ``live``);
            ``None``: the record's.
        """
        b = self.setpoint_weight if gains is None else gains[3]
        feats: set[str] = set()
        if self.error_map is not None:
            feats.add("emap")
        if b != 1.0:
            feats.add("weight")
        if self.derivative_on == "error":
            feats.add("derr")
        if self.derivative_cutoff_hz is not None:
            feats.add("filter")
        if self.output_rate_limit is not None:
            feats.add("slew")
        if self.max_dt is not None:
            feats.add("stall")
        if self.dt_policy != "measured":
            feats.add(self.dt_policy)  # "nominal", "clamped"
        if self.anti_windup != "none":
            feats.add("aw")
            feats.add(_AW_FEATURES[self.anti_windup])
        if self.integral_limits != (None, None):
            feats.add("ilim")
        if self.deadband > 0.0:
            feats.add("deadband")
        if self.direction == "reverse":
            feats.add("reverse")
        if self.schedule is not None:
            feats.add("sched")
        return frozenset(feats)

    def law_settings(self, gains: _Gains | None = None) -> dict[str, Any]:
        """Every setting the law may read (:data:`robustpid._law.CFG_FIELDS`), by name.

        Parameters
        ----------
        gains : (kp, ki, kd, setpoint_weight) or None
            As for :meth:`features`.
        """
        kp, ki, kd, b = self.gains() if gains is None else gains
        lo, hi = _bounds(self.output_limits)
        i_min, i_max = _bounds(self.integral_limits)
        dt_min, dt_max = (0.0, _INF) if self.dt_limits is None else self.dt_limits
        cutoff = self.derivative_cutoff_hz
        return {
            "kp": kp,
            "ki": ki,
            "kd": kd,
            "b": b,
            "emap": self.error_map,
            "omega": 0.0 if cutoff is None else _TWO_PI * cutoff,
            "lo": lo,
            "hi": hi,
            "slew": self.output_rate_limit or 0.0,
            "i_min": i_min,
            "i_max": i_max,
            "ff": self.feedforward,
            "max_dt": _INF if self.max_dt is None else self.max_dt,
            "nominal_dt": self.nominal_dt,
            "dt_min": dt_min,
            "dt_max": dt_max,
            "tt_inv": self.tracking_inverse(kp, ki, kd),
            "band": self.deadband,
        }

    def tracking_inverse(self, kp: float, ki: float, kd: float) -> float:
        """``1 / Tt`` of back-calculation [1/s] with these gains (0 without an integral).

        Parameters
        ----------
        kp, ki, kd : float
            The gains.
        """
        if ki == 0.0:
            return 0.0
        if self.tracking_time is not None:
            return 1.0 / self.tracking_time
        if kd > 0.0:
            tt = math.sqrt(kd / ki)  # sqrt(Ti * Td) = sqrt((kp / ki) * (kd / kp))
        elif kp > 0.0:
            tt = kp / ki  # Ti
        else:
            return 1.0
        return 1.0 / (tt if tt > _MIN_TRACKING_TIME else _MIN_TRACKING_TIME)


_CONFIGURING = threading.RLock()  # held by PID._configure
_AW_FEATURES = {"clamp": "clamp", "conditional": "cond", "back_calculation": "back"}
_BACK_CALCULATION = ANTI_WINDUP_STRATEGIES.index("back_calculation")  # (PID._aw)
_FIELDS = {f.name: f for f in dataclasses.fields(_Settings)}


def _checked(name: str, value: object) -> Any:
    # ``value`` checked by the rule of the settings field ``name``
    return _FIELDS[name].metadata["check"](name, value)


_T = TypeVar("_T")
_P = ParamSpec("_P")


class _Setting(Generic[_T]):
    """A :class:`PID` attribute that shows one field of its settings record.

    Reading it reads the record; assigning it (where the field's rule allows) is
    ``PID._configure(name=value)``: the whole record is checked again and the law re-specialised.
    Its docstring is the field's.
    """

    def __set_name__(self, owner: type, name: str) -> None:
        rule = _FIELDS[name].metadata
        self.name = name
        self.settable: bool = rule["settable"]
        self.__doc__ = rule["doc"]

    @overload
    def __get__(self, pid: None, owner: type | None = None) -> _Setting[_T]: ...
    @overload
    def __get__(self, pid: PID, owner: type | None = None) -> _T: ...
    def __get__(self, pid: PID | None, owner: type | None = None) -> _T | _Setting[_T]:
        if pid is None:
            return self
        return getattr(pid._settings, self.name)  # type: ignore[no-any-return]

    def __set__(self, pid: PID, value: _T) -> None:
        if not self.settable:
            raise AttributeError(f"{self.name} is fixed at construction: make a new PID")
        pid._configure(**{self.name: value})


def _takes(
    record: Callable[_P, object],
) -> Callable[[Callable[..., None]], Callable[Concatenate[Any, _P], None]]:
    # A constructor that takes the signature of ``record`` (for type checkers and inspect).
    def decorate(init: Callable[..., None]) -> Callable[Concatenate[Any, _P], None]:
        params = list(inspect.signature(record).parameters.values())
        self = inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)
        init.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
            [self, *params], return_annotation="None"
        )
        return init

    return decorate


class PID:
    r"""A discrete PID controller built to survive real hardware.

    ``u = P + I + D + FF`` with

    - ``P = kp * (b * setpoint - measurement)`` (``b`` is ``setpoint_weight``),
    - ``I``: the sum of ``ki * error * dt`` (backward Euler: the current error is included),
      protected by the chosen ``anti_windup`` strategy,
    - ``D = -kd * d(measurement)/dt`` (or ``kd * d(error)/dt``), low-passed at
      ``derivative_cutoff_hz``,
    - ``FF``: the feed-forward, added inside the limits,

    then clamped to ``output_limits`` and slew-limited to ``output_rate_limit``.

    Parameters
    ----------
    kp, ki, kd : float
        Gains, finite and >= 0: ``kp`` [output/error], ``ki`` [output/(error*s)],
        ``kd`` [output*s/error]. They may be changed between updates without a bump in the
        output (see :attr:`tunings`).
    setpoint : float
        The stored setpoint [measurement units] that the call form ``pid(measurement, dt)``
        uses (simple-pid's habit); ``update(setpoint, measurement, dt)`` takes its own and
        leaves it alone. Default 0.
    output_limits : (float or None, float or None)
        Bounds on the command [output units]; ``None`` means unbounded on that side.
    anti_windup : {"clamp", "conditional", "back_calculation", "none"}
        How the integral is protected while the command is saturated (by the output limits, the
        slew limit, or downstream, see :meth:`set_saturation` and :meth:`track`):

        - ``"none"``: the textbook integral, unbounded (except by ``integral_limits``);
        - ``"clamp"`` (default): the integral may grow only up to the headroom left by
          ``P + D + FF`` inside the limits. Unlike the write-up's dynamic clamp it accounts for D
          and feed-forward and never drives the integral: a P term beyond the limit stops the
          integral from growing, it does not push it to the other side;
        - ``"conditional"``: no integration while the command (with the integral so far) is at
          or beyond a bound and the error pushes further that way;
        - ``"back_calculation"``: Åström–Hägglund tracking, the integral is pulled towards the
          value that would unsaturate the command with time constant ``tracking_time``. The
          correction only unwinds integral of the saturating sign (it stops at zero), so a
          saturated P term cannot wind the integral the other way.
    integral_limits : (float or None, float or None)
        Hard bounds on the integral term [output units], applied after every strategy. They
        must leave the integral a value that, with the feed-forward, is inside
        ``output_limits`` (else no steady state is unsaturated: refused).
    tracking_time : float or None
        ``Tt`` of back-calculation [s]. ``None``: ``sqrt(Ti * Td) = sqrt(kd / ki)`` when
        ``kd > 0``, else ``Ti = kp / ki`` (Åström–Hägglund's rule); 1 s for a pure I controller.
    derivative_on : {"measurement", "error"}
        ``"measurement"`` (default) differentiates ``-measurement`` and so gives no derivative
        kick on a setpoint step; ``"error"`` is the textbook form.
    derivative_cutoff_hz : float or None
        Cutoff of a first-order low-pass on the derivative [Hz]. It is discretised exactly for
        each ``dt`` (``alpha = 1 - exp(-2 pi f dt)``), so the cutoff stays put when the loop rate
        changes or jitters. ``None``: unfiltered.
    setpoint_weight : float
        ``b`` of a two-degree-of-freedom PID, weight of the setpoint in P (default 1).
    output_rate_limit : float or None
        The largest ``|du/dt|`` [output units / s]. A command held back by it counts as
        saturated for the anti-windup. It protects the hardware, so it holds in every mode: in
        manual mode, and across :meth:`set_auto_mode`, the command moves towards its new value
        at this rate rather than jumping.
    feedforward : float
        A constant added to the command inside the limits (e.g. hover thrust) [output units].
        ``update(..., feedforward=x)`` replaces it for one call.
    error_map : callable or None
        Applied to the error, and to each change of the measurement (or error) before it is
        differentiated: it must map a difference to a difference, like :func:`wrap_angle`, and
        take one argument (checked here). A sample for which it raises, or returns what is not
        a finite number, is a bad sample (see Notes).
    dt_policy : {"measured", "nominal", "clamped"}
        Which ``dt`` the I and D terms use: the one given or measured (default); ``nominal_dt``
        always (Betaflight's choice against D spikes from jitter); or the measured one clamped
        to ``dt_limits``.
    nominal_dt : float or None
        The loop period [s]; required by ``dt_policy="nominal"``.
    dt_limits : (float, float) or None
        ``(min, max)`` [s] for ``dt_policy="clamped"``.
    max_dt : float or None
        A ``dt`` above this [s] is a stalled loop: the step integrates nothing and the derivative
        restarts instead of differencing across the gap (counted in :attr:`stall_count`). It
        may not be below ``nominal_dt`` or the ``dt_limits`` maximum (a normal tick would then
        be a stall: refused).
    starting_output : float or None
        The command the controller starts from, e.g. the actuator's current value: the first
        accepted sample sets the integral so that its command is exactly this one (no bump); at
        an output limit that P, D and feed-forward alone already hold, the integral starts at
        zero instead of cancelling them. ``None`` (default): the integral starts at zero and the
        initial command (returned for a faulty first sample, and the slew limiter's start) is
        the feed-forward.
    deadband : float
        A deadband on the error [measurement units], >= 0 (default 0: none). P and I see the
        error shrunk by it, ``sign(e) * max(|e| - deadband, 0)``: zero inside the band, so the
        integral does not drift there, and continuous at its edges, so the command does not
        jump when the error leaves it. With ``setpoint_weight`` the weighted error of P is
        shrunk alike; with ``error_map`` the band applies to the mapped error. D does not see
        the band: it differentiates the measurement (or the raw error) as without it, so it
        still damps motion inside the band. Fixed at construction.
    direction : {"direct", "reverse"}
        ``"direct"`` (default): the command rises when the measurement falls below the
        setpoint. ``"reverse"``: a reverse-acting loop (a cooler, a valve that opens to lower
        the level, a loop designed with negative gains): the command is that of the negated
        loop, P, I and D each of the opposite sign, with the gains given as magnitudes
        (>= 0). Everything in output units is as given, not negated: ``output_limits`` stay
        the actuator's limits, the feed-forward, ``starting_output``, the manual command and
        the reports of :meth:`set_saturation` and :meth:`track` keep their meaning, so
        anti-windup works as for a direct loop. ``PID(kp, ki, kd, direction="reverse",
        output_limits=(lo, hi), feedforward=f)`` returns exactly ``-u``, where ``u`` is what
        ``PID(kp, ki, kd, output_limits=(-hi, -lo), feedforward=-f)`` returns for the same
        inputs. Negative gains are refused (their error message says so), so the sign of a
        loop is never decided by a retune. Fixed at construction.
    schedule : GainSchedule or None
        A gain schedule (:class:`robustpid.GainSchedule`): ``update(..., schedule_value=x)``
        then runs with the gains the table gives at ``x``, changed without a bump (the integral
        is re-seeded as for :attr:`tunings`). A ``schedule_value`` that is not finite, or that
        lies beyond the table's range by more than its tolerance, holds the last gains and
        counts a fault (``FAULT_SCHEDULE``, ``FAULT_SCHEDULE_RANGE`` in :attr:`last_fault`);
        the command is still computed, with the held gains. Without a schedule the update has
        no ``schedule_value`` parameter at all (its law is compiled without it): passing one is
        a ``TypeError``. A value that changes at every tick (the normal case) costs less than
        three plain updates of the same settings: the law re-seeds the integral and takes the
        new gains in place, without being selected again (``benchmarks/bench_update.py``, rows
        g and h). Fixed at construction.
    clock : callable
        A monotonic clock in seconds, read only by ``update(..., dt=None)`` (default
        :func:`time.monotonic`). Inject a fake one in tests.

    Notes
    -----
    **Bad input at run time.** A NaN or infinite setpoint, measurement, ``measurement_rate`` or
    ``feedforward``, a ``dt`` that is not finite and > 0, an error (``setpoint - measurement``)
    or a step since the last sample that overflows the float range, or an ``error_map`` that
    raises or returns a non-finite value, makes ``update`` return the previous command
    unchanged, leaves every state untouched, increments :attr:`fault_count` and names the cause
    in :attr:`last_fault`. A controller never emits NaN for a finite configuration.

    **Overflow.** When the inputs are sound but a term overflows (e.g. ``kp * error`` beyond
    1.8e308), the command is the huge value it is: it saturates at the bound on the side it
    overflowed to (the error's side when terms overflowed both ways), an output limit or the
    slew limit, and the step is accepted (an integral or derivative state that would not be
    finite keeps its value). With no finite bound on that side it is a fault
    (``FAULT_OVERFLOW``), as above.

    **Speed, and the class of a controller.** Each controller runs the update law compiled for
    the options it uses (:mod:`robustpid._law`), so an option that is off costs nothing. The law
    is bound by giving the controller a subclass of its class made for its feature set:
    ``type(pid)`` is that subclass (named ``PID``, ``isinstance(pid, PID)`` holds, pickling and
    copying restore the plain class), not ``PID`` itself. Binding it per instance instead was
    measured on CPython 3.11: a method that calls a law stored on the instance costs 12 % of an
    update in simple-pid's configuration (596 against 532 ns, 8 % with every option on) and
    more in the call form ``pid(m, dt)``, which would take two Python calls; a bound law stored
    in a slot costs nothing measurable but makes every controller a reference cycle (freed
    only by the garbage collector, which a real-time loop pauses) and ``update`` a slot
    without a signature.

    **Wrong types are programming errors.** Every constructor argument and setter raises
    ``TypeError`` naming the argument for a bool (also numpy's) or anything that is not a real
    number. ``update`` does for ``dt`` (``dt=True`` is never taken as 1 s), ``measurement_rate``
    and ``feedforward``, and for a ``setpoint`` or ``measurement`` its arithmetic refuses (a
    string, ``None``); it does not type-check those two on every call, for speed (see
    :meth:`update`). Ints and numpy scalars are numbers.

    Examples
    --------
    >>> pid = PID(2.0, 0.5, 0.1, output_limits=(0.0, 100.0), feedforward=45.0)
    >>> u = pid.update(setpoint=10.0, measurement=9.5, dt=0.01)
    >>> 0.0 <= u <= 100.0
    True
    """

    __slots__ = (
        "_alpha",
        "_alpha_dt",
        "_auto",
        "_aw",
        "_cfg",
        "_clock",
        "_d_state",
        "_ff_used",
        "_gains",
        "_gap",
        "_gap_base",
        "_hold",
        "_i_max",
        "_i_min",
        "_integral",
        "_last_output",
        "_last_time",
        "_manual_output",
        "_out_max",
        "_out_min",
        "_prev_meas",
        "_prev_sp",
        "_sat",
        "_sat_dir",
        "_sat_sticky",
        "_scheduled_at",
        "_seed",
        "_setpoint",
        "_settings",
        "_target",
        "_track_pending",
        "_tt_inv",
        "fault_count",
        "last_fault",
        "stall_count",
    )

    # the slots' types
    _settings: _Settings  # every option, checked (the gains the law runs with)
    _target: tuple[float, float, float, float]  # the gains published (kp, ki, kd, b)
    _gains: tuple[float, float, float, float]  # the gains the law runs with
    _setpoint: float
    # copies of settings that paths run every tick read (set by _apply only)
    _out_min: float
    _out_max: float
    _i_min: float
    _i_max: float
    _aw: int
    _clock: Callable[[], float]
    # the state
    _cfg: tuple[Any, ...] | None
    _alpha: float
    _alpha_dt: float
    _auto: bool
    _hold: bool
    _seed: float | None
    _integral: float
    _last_output: float
    _gap: float
    _gap_base: float
    _sat: int
    _sat_dir: int
    _sat_sticky: int
    _track_pending: bool
    _last_time: float | None
    _prev_meas: float | None
    _prev_sp: float
    _d_state: float
    _ff_used: float
    _manual_output: float
    _scheduled_at: float  # the schedule_value the gains were last taken at (NaN: none)
    _tt_inv: float  # back-calculation's 1 / Tt with _gains, read by a scheduled law (see _law)
    fault_count: int
    stall_count: int
    last_fault: str

    @_takes(_Settings)
    def __init__(self, *args: Any, **options: Any) -> None:
        # the arguments are the fields of _Settings, which checks them
        try:
            settings = _Settings(*args, **options)
        except TypeError as e:
            if _Settings.__qualname__ not in str(e):
                raise
            # a missing or unknown argument: say it of the PID
            raise TypeError(
                str(e).replace(_Settings.__qualname__, type(self).__qualname__)
            ) from None
        self._setpoint = settings.setpoint
        self._scheduled_at = math.nan
        self._target = self._gains = (
            settings.kp,
            settings.ki,
            settings.kd,
            settings.setpoint_weight,
        )
        self._apply(settings)
        self.reset()

    def _apply(self, settings: _Settings) -> None:
        # make ``settings`` the controller's (with the gains it runs with, self._gains); the law
        # is re-specialised by _compile
        self._settings = settings
        self._out_min, self._out_max = _bounds(settings.output_limits)
        self._i_min, self._i_max = _bounds(settings.integral_limits)
        self._aw = ANTI_WINDUP_STRATEGIES.index(settings.anti_windup)
        self._clock = settings.clock

    def _configure(self, **changes: Any) -> None:
        # The setters' one path: the record with ``changes`` is checked whole (a refused change
        # changes nothing), then the state is fitted to it and the law re-specialised. (Setters
        # called from two threads at once each keep their change: one lock serialises them.)
        with _CONFIGURING:
            self._reconfigure(changes)

    def _reconfigure(self, changes: dict[str, Any]) -> None:
        self._apply(dataclasses.replace(self._settings, **changes))
        if "output_limits" in changes:
            lo, hi = self._out_min, self._out_max
            self._last_output = min(max(self._last_output, lo), hi)
            self._manual_output = min(max(self._manual_output, lo), hi)
        if "output_limits" in changes or "feedforward" in changes:
            self._fit_integral()
        if "derivative_cutoff_hz" in changes:
            self._alpha_dt = -1.0  # the filter's coefficient is computed again
        if "anti_windup" in changes and self._track_pending and not self._aw:
            self._end_track()  # "none" ignores the report (and would never clear it)
        self._compile()
        if "integral_limits" in changes:
            self._integral = min(max(self._integral, self._i_min), self._i_max)

    def _current(self) -> _Settings:
        # the settings as a user sees them: the gains published and the setpoint now
        kp, ki, kd, b = self._target
        return self._settings.trusted(
            kp=kp, ki=ki, kd=kd, setpoint_weight=b, setpoint=self._setpoint
        )

    def _features(
        self, settings: _Settings | None = None, gains: _Gains | None = None
    ) -> frozenset[str]:
        # the options this configuration (the controller's, or ``settings`` with ``gains``) and
        # mode use (see robustpid._law)
        if settings is None:
            settings, gains = self._settings, self._gains
        feats = settings.features(gains)
        modes = []
        if not self._auto:
            modes.append("manual")
        if self._hold:
            modes.append("hold")
        if self._seed is not None:
            modes.append("seed")
        return feats.union(modes) if modes else feats

    def _compile(self) -> None:
        # run the update law compiled for this configuration and mode (robustpid._law)
        # (the settings and the gains read once: install checks that they are still the ones)
        settings = self._settings
        gains = self._gains
        install(self, self._features(settings, gains), settings.law_settings(gains), gains)

    def _law_settings(self) -> dict[str, Any]:
        # every setting the law may read (robustpid._law.CFG_FIELDS), by name
        return self._settings.law_settings(self._gains)

    # ------------------------------------------------------------------ configuration

    # each option is an attribute that reads the settings record (and its setter, where there
    # is one, is _configure); the gains and the setpoint have properties of their own
    output_limits = _Setting[tuple[float | None, float | None]]()
    anti_windup = _Setting[str]()
    integral_limits = _Setting[tuple[float | None, float | None]]()
    tracking_time = _Setting[float | None]()
    derivative_on = _Setting[str]()
    derivative_cutoff_hz = _Setting[float | None]()
    output_rate_limit = _Setting[float | None]()
    feedforward = _Setting[float]()
    error_map = _Setting[Callable[[float], float] | None]()
    dt_policy = _Setting[str]()
    nominal_dt = _Setting[float | None]()
    dt_limits = _Setting[tuple[float, float] | None]()
    max_dt = _Setting[float | None]()
    starting_output = _Setting[float | None]()
    deadband = _Setting[float]()
    direction = _Setting[str]()
    schedule = _Setting[GainSchedule | None]()
    clock = _Setting[Callable[[], float]]()

    def _fit_integral(self) -> None:
        # After the limits or the feed-forward change, an integral that alone would drive the
        # command past a limit is windup the change created: cut it back (not with "none").
        if self._aw:
            ff = self._settings.feedforward
            top = self._out_max - ff
            bottom = self._out_min - ff
            self._integral = min(max(self._integral, bottom), top)

    @property
    def tunings(self) -> tuple[float, float, float]:
        """The gains ``(kp, ki, kd)``.

        Assigning a tuple replaces all three atomically: the new gains are published as one
        reference, which ``update`` picks up at its next call (also when the assignment comes from
        another thread), and the integral is re-seeded at that point so that the command does not
        jump (Åström–Hägglund's bumpless parameter change). While the command is held at an
        output limit it cannot jump as long as it stays held, so the integral then moves only as
        far as holding it needs; a re-seed that would not be finite (a new term that overflows)
        is refused, and the retune takes the step.
        """
        kp, ki, kd, _ = self._target
        return (kp, ki, kd)

    @tunings.setter
    def tunings(self, gains: tuple[float, float, float]) -> None:
        try:
            kp, ki, kd = gains
        except (TypeError, ValueError):
            raise TypeError(f"tunings must be (kp, ki, kd), got {gains!r}") from None
        self._publish((_checked("kp", kp), _checked("ki", ki), _checked("kd", kd), self._target[3]))

    def _publish(self, gains: tuple[float, float, float, float]) -> None:
        # Safe from any thread: one reference store for the gains, then the settings tuple is
        # invalidated, which makes the next update re-seed the integral and pick them up.
        self._target = gains
        self._scheduled_at = math.nan  # (gains set by hand: the next schedule_value applies)
        self._cfg = None

    @property
    def kp(self) -> float:
        """Proportional gain [output/error]; changing it causes no bump."""
        return self._target[0]

    @kp.setter
    def kp(self, value: float) -> None:
        t = self._target
        self._publish((_checked("kp", value), t[1], t[2], t[3]))

    @property
    def ki(self) -> float:
        """Integral gain [output/(error*s)]; changing it causes no bump."""
        return self._target[1]

    @ki.setter
    def ki(self, value: float) -> None:
        t = self._target
        self._publish((t[0], _checked("ki", value), t[2], t[3]))

    @property
    def kd(self) -> float:
        """Derivative gain [output*s/error]; changing it causes no bump."""
        return self._target[2]

    @kd.setter
    def kd(self, value: float) -> None:
        t = self._target
        self._publish((t[0], t[1], _checked("kd", value), t[3]))

    @property
    def setpoint_weight(self) -> float:
        """``b``, the setpoint's weight in the P term; changing it causes no bump."""
        return self._target[3]

    @setpoint_weight.setter
    def setpoint_weight(self, value: float) -> None:
        t = self._target
        self._publish((t[0], t[1], t[2], _checked("setpoint_weight", value)))

    @property
    def integrator_hold(self) -> bool:
        """While true the integral is frozen (e.g. while landed), without being reset."""
        return self._hold

    @integrator_hold.setter
    def integrator_hold(self, value: bool) -> None:
        hold = value if value is True or value is False else _flag("integrator_hold", value)
        if hold == self._hold:  # set every tick (e.g. "while landed"): no recompilation
            return
        self._hold = hold
        self._compile()

    # ------------------------------------------------------------------ state

    def reset(self, *, measurement_rate: float | None = None) -> None:
        """Clear every state: afterwards the controller behaves exactly as a new one.

        Settings (gains, limits, strategy, feed-forward, setpoint, clock) are kept; the integral
        is re-seeded from ``starting_output``, and the fault and stall counters return to zero.

        Parameters
        ----------
        measurement_rate : float or None
            The rate of the measurement now [measurement units / s], if it is known (e.g. a gyro
            reading, or the last derivative before the reset). Without it the derivative
            restarts from zero, as in a new controller: the first update has no previous
            measurement to difference, so D is 0 there and, with ``derivative_cutoff_hz``, it
            then ramps back in through the filter over a few time constants
            (``1 / (2 pi cutoff)``). With it, the derivative state starts at that rate: the
            first update's D is ``-kd * measurement_rate`` (also with ``derivative_on="error"``,
            the setpoint taken as steady), and filtering goes on from there.
        """
        rate = None if measurement_rate is None else _finite("measurement_rate", measurement_rate)
        self._gains = self._target
        self._hold = False
        self._auto = True
        ff = self._settings.feedforward
        starting_output = self._settings.starting_output
        if starting_output is None:
            self._integral = 0.0
            start = min(max(ff, self._out_min), self._out_max)
            self._seed = None
        else:
            start = min(max(starting_output, self._out_min), self._out_max)
            self._integral = min(max(start - ff, self._i_min), self._i_max)
            self._seed = start
        self._last_output = start
        self._gap = 0.0
        self._gap_base = 0.0
        self._sat_dir = 0
        self._sat_sticky = 0
        self._track_pending = False
        self._manual_output = start
        self._prev_meas = None
        self._prev_sp = 0.0
        if rate is None:
            self._d_state = 0.0  # read by the first sample only
        else:  # (reverse action keeps the negated measurement, and so its negated rate)
            self._d_state = rate if self._settings.direction == "reverse" else -rate
        self._alpha_dt = -1.0
        self._alpha = 1.0
        self._last_time = None
        self._ff_used = ff
        self._sat = 0
        self.fault_count = 0
        self.stall_count = 0
        self.last_fault = FAULT_NONE
        self._compile()

    @property
    def integral(self) -> float:
        """The integral term [output units]."""
        return self._integral

    @integral.setter
    def integral(self, value: float) -> None:
        self._integral = min(max(_finite("integral", value), self._i_min), self._i_max)

    @property
    def last_output(self) -> float:
        """The last command returned [output units]."""
        return self._last_output

    @property
    def saturation(self) -> int:
        """+1 if the last command was held at its upper bound (limit or slew), -1 lower, else 0."""
        sat = self._sat
        return (sat > 0) - (sat < 0)

    @property
    def components(self) -> PIDComponents:
        """The terms and saturation flags of the last update (see :class:`PIDComponents`)."""
        p, d = self._last_terms()
        sat = self._sat
        return _new_tuple(
            PIDComponents,
            (
                p,
                self._integral,
                d,
                self._ff_used,
                self._last_output,
                (sat > 0) - (sat < 0),
                sat == 2 or sat == -2,
            ),
        )

    # ------------------------------------------------------------------ modes and feedback

    @property
    def auto_mode(self) -> bool:
        """``True`` in automatic mode; assigning is ``set_auto_mode(value)``."""
        return self._auto

    @auto_mode.setter
    def auto_mode(self, enabled: bool) -> None:
        self.set_auto_mode(enabled)

    @property
    def manual_output(self) -> float:
        """The command ``update`` returns in manual mode [output units].

        Kept inside the output limits. With ``output_rate_limit`` the command moves towards it
        at the rate limit (the slew limit protects the hardware in manual mode too), so after a
        change ``update`` returns it only once the slew has reached it.
        """
        return self._manual_output

    @manual_output.setter
    def manual_output(self, value: float) -> None:
        self._manual_output = min(
            max(_finite("manual_output", value), self._out_min), self._out_max
        )

    @property
    def setpoint(self) -> float:
        """The stored setpoint used by the call form ``pid(measurement, dt)``.

        ``update(setpoint, measurement, dt)`` takes its own setpoint and does not change this.
        """
        return self._setpoint

    @setpoint.setter
    def setpoint(self, value: float) -> None:
        if type(value) is float and value - value == 0.0:  # the common case, every tick
            self._setpoint = value
        else:
            self._setpoint = _checked("setpoint", value)

    def set_auto_mode(self, enabled: bool, last_output: float | None = None) -> None:
        """Switch between automatic and manual mode without a bump.

        Parameters
        ----------
        enabled : bool
            ``True`` for automatic control, ``False`` for manual.
        last_output : float or None
            Entering manual mode: the manual command (default: the last command, so the output
            does not move). Returning to automatic: the command to continue from (default: the
            manual command). The integral is set so that, with the last measurement, the
            controller's command equals it; the next ``update`` then continues from there.

        Notes
        -----
        In manual mode ``update`` returns :attr:`manual_output` (kept inside the output limits),
        keeps tracking the measurement and its derivative, and integrates nothing, so the return
        to automatic has no jump. With ``integral_limits`` the integral may not be able to hold
        the command, and then it moves to the nearest value it can. When the command to continue
        from is at an output limit and P, D and feed-forward alone already hold it there, the
        integral is set to zero rather than to a value that cancels the excess (a P term beyond
        a limit does not wind the integral the other way); a seed that would not be finite is
        refused (the integral keeps its value).

        With ``output_rate_limit`` no mode change makes the command jump: entering manual mode,
        the command moves from the last command towards the manual one at the rate limit, and
        returning to automatic, from the last command returned towards the controller's.

        Raises
        ------
        TypeError
            If ``enabled`` is not a bool (``"no"`` is not ``False``), or ``last_output`` is not
            a real number; ``ValueError`` if it is not finite.
        """
        if not (enabled is True or enabled is False):
            enabled = _flag("enabled", enabled)
        lo, hi = self._out_min, self._out_max
        if last_output is not None:
            last_output = min(max(_finite("last_output", last_output), lo), hi)
        if not enabled:
            if self._auto:
                self._manual_output = self._last_output if last_output is None else last_output
            elif last_output is not None:
                self._manual_output = last_output
            self._auto = False
            self._compile()
            return
        if self._auto:
            return
        out = self._manual_output if last_output is None else last_output
        if self._prev_meas is None:
            # no sample yet: the first one will set the integral so that it returns ``out``
            self._seed = out
        else:
            p, d = self._last_terms()
            self._integral = self._reseed(out, p + d + self._ff_used)
        if self._settings.output_rate_limit is None:
            self._last_output = out  # (with a slew limit the command moves from where it is)
        self._end_track()
        self._auto = True
        self._compile()

    def set_saturation(self, direction: int) -> None:
        """Report that the actuator side downstream is saturated.

        Parameters
        ----------
        direction : {-1, 0, 1}
            +1: it cannot go higher (e.g. a mixer at full thrust, an inner loop at its limit),
            so the integral must not grow; -1: it cannot go lower; 0: not saturated. The flag
            stays until changed (report it every tick, as PX4's mixer does). Ignored by
            ``anti_windup="none"``.
        """
        if not (type(direction) is int and -1 <= direction <= 1):  # every tick: fast when right
            direction = _validate.integer("direction", direction, minimum=-1, maximum=1)
        self._sat_sticky = int(direction)
        if not self._track_pending:
            self._sat_dir = self._sat_sticky

    def track(self, applied_output: float) -> None:
        """Report the command that was really applied after the last ``update``.

        Give it when a mixer, an inner loop or the hardware clipped or altered the command.
        The next update treats a lower applied value as saturation upwards (and vice versa) for
        every anti-windup strategy, and ``"back_calculation"`` tracks the applied value. One-shot:
        it refers to the last command only, and a second report before the next update replaces
        the first (it does not add to it). Ignored by ``anti_windup="none"``, like
        :meth:`set_saturation`. A non-finite value (or one so far from the last command that
        the difference overflows) is ignored and counted as a fault.

        Parameters
        ----------
        applied_output : float
            The command the actuator really received [output units].

        Raises
        ------
        TypeError
            If ``applied_output`` is a bool or not a real number.
        """
        applied = (
            applied_output
            if type(applied_output) is float
            else _real("applied_output", applied_output)
        )
        last = self._last_output
        delta = applied - last
        if delta - delta:
            self.fault_count += 1
            self.last_fault = FAULT_APPLIED
            return
        if not self._aw:
            return
        if not self._track_pending:
            self._gap_base = self._gap  # the law's own gap, without any report
            self._track_pending = True
        self._gap = self._gap_base + delta  # back-calculation tracks what was really applied
        self._sat_dir = 1 if applied < last else -1 if applied > last else self._sat_sticky

    def _end_track(self) -> None:
        # the one-shot report of track() has been used by one update (which then stores its own
        # gap, with back-calculation): nothing of it is left
        self._sat_dir = self._sat_sticky
        self._track_pending = False
        self._gap = 0.0

    # ------------------------------------------------------------------ the law

    def _fault(self, reason: str) -> float:
        self.fault_count += 1
        self.last_fault = reason
        return self._last_output

    def _last_terms(self) -> tuple[float, float]:
        # P and D of the last update, recomputed from the state exactly as update() did
        kp, _, kd, b = self._gains
        d = kd * self._d_state
        y = self._prev_meas
        if y is None:
            return 0.0, d
        sp = self._prev_sp
        emap = self._settings.error_map
        e = sp - y if b == 1.0 else b * sp - y
        if emap is not None:
            try:
                e = emap(e)
            except Exception:  # it took this value when the sample was accepted
                return math.nan, d
        band = self._settings.deadband
        if band:
            e = _deadbanded(e, band)
        return kp * e, d

    def _reseed(self, command: float, rest: float) -> float:
        # The integral that makes the command ``command`` (inside the output limits) when the
        # other terms sum to ``rest``: bumpless. At an output limit every integral beyond the
        # boundary holds the command there: take the one nearest to zero, so that a P term
        # beyond the limit does not wind the integral the other way. Not finite (an overflowed
        # term): refused, the integral keeps its value.
        integral = command - rest
        if (command >= self._out_max and integral < 0.0) or (
            command <= self._out_min and integral > 0.0
        ):
            integral = 0.0
        if integral - integral:
            return self._integral
        return min(max(integral, self._i_min), self._i_max)

    def _seeded_integral(self, rest: float) -> float:
        # the first sample after starting_output or an early return to auto: start there
        return self._reseed(self._seed, rest)  # type: ignore[arg-type]

    def _end_seed(self) -> None:
        self._seed = None
        self._compile()

    def _without_history(
        self,
        setpoint: float,
        measurement: float,
        dt: float,
        measurement_rate: float | None,
        feedforward: float | None,
    ) -> tuple[float, bool]:
        # One update that neither integrates nor differences across the gap before it (the
        # derivative restarts); returns the command and whether the sample was accepted.
        prev = self._prev_meas
        d_state = self._d_state
        hold = self._hold
        faults = self.fault_count
        self._prev_meas = None
        if prev is not None:
            self._d_state = 0.0  # the derivative restarts from zero (the state reset() left, else)
        self._hold = True
        self._compile()
        ok = False
        try:
            out = self._law(setpoint, measurement, dt, measurement_rate, feedforward)
            ok = self.fault_count == faults
        finally:
            if not ok:  # a fault, or an argument of the wrong type: nothing changed
                self._prev_meas = prev
                self._d_state = d_state
            self._hold = hold
            self._compile()
        return out, ok

    def _stalled(
        self,
        setpoint: float,
        measurement: float,
        dt: float,
        measurement_rate: float | None,
        feedforward: float | None,
    ) -> float:
        # dt > max_dt: the slew limiter allows at most max_dt's worth of change
        max_dt = self._settings.max_dt
        assert max_dt is not None  # (the law calls this only with a max_dt)
        out, ok = self._without_history(
            setpoint, measurement, max_dt, measurement_rate, feedforward
        )
        if ok:
            self.stall_count += 1
        return out

    def _clocked(
        self,
        setpoint: float,
        measurement: float,
        measurement_rate: float | None,
        feedforward: float | None,
    ) -> float:
        # update(dt=None): measure dt with the clock
        now = self._clock()
        last = self._last_time
        if last is None:
            # The first clocked call has no interval: no integration, no derivative, and the slew
            # limiter holds (a step of 1 ns).
            out, ok = self._without_history(
                setpoint, measurement, _FIRST_CLOCKED_DT, measurement_rate, feedforward
            )
            if ok:
                self._last_time = now
            return out
        dt = now - last
        if dt == 0.0:
            # a coarse clock has not ticked yet: nothing new to compute, and no fault
            return self._last_output
        if dt < 0.0:
            # the clock stepped back: a fault, and measure from here on
            self._last_time = now
            return self._fault(FAULT_CLOCK)
        faults = self.fault_count
        out = self._law(setpoint, measurement, dt, measurement_rate, feedforward)
        if self.fault_count == faults:
            self._last_time = now
        return out

    def _scheduled(self, value: float) -> None:
        # update(..., schedule_value=value) with a gain schedule, for a value other than the
        # last one: take the gains at ``value`` without a bump, or hold the last ones and count
        # a fault for a value that is not finite or beyond the table's tolerance. The law calls
        # this before it reads _cfg, so that this tick runs with the new gains.
        if value.__class__ is not float:
            value = _real("schedule_value", value)
            if value == self._scheduled_at:  # the same value as last time: the same gains
                return
        # (GainSchedule.lookup, inlined: the same floats)
        low, high, xs, segments, first, last = self._settings.schedule._table  # type: ignore[union-attr]
        if not (low <= value <= high):  # (NaN fails both)
            self.fault_count += 1
            self.last_fault = FAULT_SCHEDULE if value - value else FAULT_SCHEDULE_RANGE
            return
        if value <= xs[0]:
            kp, ki, kd, b = first
        elif value >= xs[-1]:
            kp, ki, kd, b = last
        else:
            x0, width, kp, dkp, ki, dki, kd, dkd, b, db = segments[_bisect_right(xs, value) - 1]
            w = (value - x0) / width
            kp = kp + w * dkp
            ki = ki + w * dki
            kd = kd + w * dkd
            if b is not None:
                b = b + w * db
        target = self._target
        running = self._gains
        if b is None:
            b = target[3]
            same_law = True
        else:  # (a setpoint weight that crosses 1 selects another law)
            same_law = (b != 1.0) is (running[3] != 1.0)
        new = (kp, ki, kd, b)
        if new == target:
            self._scheduled_at = value
            return
        if target is not running or not same_law:
            # gains published by hand and not taken yet, or another law: the retune at the
            # next unpack re-seeds the integral and takes the gains
            self._target = new
            self._cfg = None
            self._scheduled_at = value
            return
        # In place (the value changes at every tick): the integral re-seeded exactly as the
        # retune does (PID._reseed_for, inlined), then the gains the scheduled law reads
        # (PID._gains) replaced.
        y = self._prev_meas
        if y is not None and ki != 0.0:
            kp0, _, kd0, b0 = running
            integral = self._integral
            sp = self._prev_sp
            ds = self._d_state
            settings = self._settings
            emap = settings.error_map
            e0 = b0 * sp - y
            e1 = b * sp - y
            if emap is not None:
                try:
                    e0 = emap(e0)
                    e1 = emap(e1)
                except Exception:
                    e1 = math.nan  # no seed: the gain change takes the step
            band = settings.deadband
            if band:
                e0 = _deadbanded(e0, band)
                e1 = _deadbanded(e1, band)
            sat = self._sat
            if sat == 1 or sat == -1:
                rest = kp * e1 + kd * ds + self._ff_used
                seeded = (self._out_max if sat > 0 else self._out_min) - rest
                if (seeded < integral) if sat > 0 else (seeded > integral):
                    seeded = integral
            else:
                seeded = integral + (kp0 * e0 - kp * e1 + (kd0 - kd) * ds)
            if seeded - seeded == 0.0:
                i_min = self._i_min
                if i_min > seeded:
                    seeded = i_min
                i_max = self._i_max
                self._integral = i_max if i_max < seeded else seeded
        if self._aw == _BACK_CALCULATION:
            # back-calculation's 1 / Tt depends on the gains: a scheduled law reads it from
            # _tt_inv. (A setting changed meanwhile by another thread: the law is re-selected,
            # with these gains, so that its 1 / Tt is the new settings'.)
            settings = self._settings
            tt_inv = settings.tracking_inverse(kp, ki, kd)
            self._gains = self._target = new
            self._tt_inv = tt_inv
            if self._settings is not settings:
                self._cfg = None
        else:
            self._gains = self._target = new
        self._scheduled_at = value

    def _retune(self) -> None:
        new = self._target
        self._reseed_for(new)
        self._gains = new
        self._compile()

    def _reseed_for(self, new: tuple[float, float, float, float]) -> None:
        # the integral that keeps the command where it is as the gains go from self._gains to
        # ``new`` (Astrom-Hagglund's bumpless parameter change, see tunings)
        kp0, _, kd0, b0 = self._gains
        kp1, _, kd1, b1 = new
        y = self._prev_meas
        if y is not None and new[1] != 0.0:
            # (with ki = 0 there is no integrator to absorb the change: a P or PD controller
            # takes the step, rather than keeping a bias for ever)
            integral = self._integral
            sp = self._prev_sp
            ds = self._d_state
            emap = self._settings.error_map
            e0 = b0 * sp - y
            e1 = b1 * sp - y
            try:
                if emap is not None:
                    e0 = emap(e0)
                    e1 = emap(e1)
            except Exception:
                e1 = math.nan  # no seed: the retune takes the step
            band = self._settings.deadband
            if band:
                e0 = _deadbanded(e0, band)
                e1 = _deadbanded(e1, band)
            sat = self._sat
            if sat == 1 or sat == -1:
                # the command was held at an output limit: no bump as long as it stays held, so
                # the integral moves only as far as that needs (not at all, mostly)
                rest = kp1 * e1 + kd1 * ds + self._ff_used
                seeded = (self._out_max if sat > 0 else self._out_min) - rest
                if (seeded < integral) if sat > 0 else (seeded > integral):
                    seeded = integral
            else:
                seeded = integral + (kp0 * e0 - kp1 * e1 + (kd0 - kd1) * ds)
            if seeded - seeded == 0.0:  # else a term overflowed: no seed, the retune takes the step
                # (min(max(seeded, i_min), i_max), without the builtins' cost)
                i_min = self._i_min
                if i_min > seeded:
                    seeded = i_min
                i_max = self._i_max
                self._integral = i_max if i_max < seeded else seeded

    def __call__(
        self,
        measurement: float,
        dt: float | None = None,
        measurement_rate: float | None = None,
        feedforward: float | None = None,
        schedule_value: float | None = None,
    ) -> float:
        """``update(self.setpoint, measurement, dt, ...)``: simple-pid's call form.

        ``pid(measurement, dt)`` uses the stored :attr:`setpoint` (``PID(..., setpoint=...)``, or
        assigned); :meth:`update` is the explicit form with the setpoint as its first argument.
        It costs the same as :meth:`update` (the same law, compiled in this form).
        """
        if schedule_value is not None:
            return self.update(
                self._setpoint,
                measurement,
                dt,
                measurement_rate=measurement_rate,
                feedforward=feedforward,
                schedule_value=schedule_value,
            )
        return self.update(
            self._setpoint,
            measurement,
            dt,
            measurement_rate=measurement_rate,
            feedforward=feedforward,
        )

    def update(
        self,
        setpoint: float,
        measurement: float,
        dt: float | None = None,
        measurement_rate: float | None = None,
        feedforward: float | None = None,
        schedule_value: float | None = None,
    ) -> float:
        """Compute the command for one control step.

        Parameters
        ----------
        setpoint : float
            The target [measurement units].
        measurement : float
            The measured process value [measurement units].
        dt : float or None
            Time since the previous update [s], > 0. ``None`` measures it with the clock; the
            first such call has no interval, so it neither integrates nor differentiates.
        measurement_rate : float or None
            A measured rate of the measurement [units/s] (e.g. a gyro's rate for an angle
            loop), used for D instead of differencing the measurement.
        feedforward : float or None
            Replaces the constant ``feedforward`` for this call [output units].
        schedule_value : float or None
            The scheduling variable now, for a controller with a ``schedule`` (only: without one
            the parameter does not exist): the gains become the table's at this value, without
            a bump; a value that is not finite or beyond the table's tolerance holds the last
            gains and counts a fault. ``None``: the gains stay as they are.

        Returns
        -------
        float
            The command [output units], within ``output_limits``.

        Raises
        ------
        TypeError
            If ``dt``, ``measurement_rate`` or ``feedforward`` is a bool (also numpy's: ``dt=True``
            is never taken as 1 s) or not a real number, or ``setpoint`` or ``measurement`` is
            not a number the arithmetic accepts (a string, ``None``): a programming error, never a
            bad sample (a bad sample returns the previous command, see the Notes of
            :class:`PID`). For speed, ``setpoint`` and ``measurement`` are not type-checked on
            every call (each check would cost about 15 ns, 4 % of an update): a bool there counts
            as 0 or 1, as in Python's arithmetic.
        """
        # Every instance runs a version of this law compiled for its own configuration (see
        # robustpid._law.install); this entry is reached only through super() from a subclass
        # that overrides update.
        if schedule_value is not None:
            return self._law(
                setpoint,
                measurement,
                dt,
                measurement_rate=measurement_rate,
                feedforward=feedforward,
                schedule_value=schedule_value,
            )
        return self._law(
            setpoint, measurement, dt, measurement_rate=measurement_rate, feedforward=feedforward
        )

    def _law(
        self,
        setpoint: float,
        measurement: float,
        dt: float | None = None,
        measurement_rate: float | None = None,
        feedforward: float | None = None,
        schedule_value: float | None = None,
    ) -> float:
        # replaced by the compiled law on every specialised class; reached only by an object
        # whose class was never specialised (e.g. built by __new__): select it, then run it
        self._compile()
        if schedule_value is not None:
            return self._law(
                setpoint,
                measurement,
                dt,
                measurement_rate=measurement_rate,
                feedforward=feedforward,
                schedule_value=schedule_value,
            )
        return self._law(
            setpoint, measurement, dt, measurement_rate=measurement_rate, feedforward=feedforward
        )

    def __reduce__(self) -> tuple[Any, ...]:
        # pickle as the plain class plus the slots; the law is selected again on load
        base = plain_class(type(self))
        slots = [n for c in base.__mro__ for n in getattr(c, "__slots__", ())]
        state = {n: getattr(self, n) for n in slots if hasattr(self, n) and n != "_cfg"}
        extra = getattr(self, "__dict__", None)
        return (_restore, (base, state, dict(extra) if extra else None))

    _number = staticmethod(_real)  # update()'s optional numbers that are not floats

    def _coerced(
        self,
        setpoint: object,
        measurement: object,
        dt: object,
        measurement_rate: object,
        feedforward: object,
    ) -> float:
        # update() given a dt the law cannot compare: a bool (also numpy's) or a non-number
        # raises TypeError naming it; a number of another kind is converted
        return self._law(
            _real("setpoint", setpoint),
            _real("measurement", measurement),
            _real("dt", dt),
            None if measurement_rate is None else _real("measurement_rate", measurement_rate),
            None if feedforward is None else _real("feedforward", feedforward),
        )

    def _bad_dt(self, dt: float) -> float:
        # dt not finite and > 0: a bad sample, unless it is a bool (a programming error)
        _real("dt", dt)
        return self._fault(FAULT_DT)

    @staticmethod
    def _check_numbers(setpoint: object, measurement: object, rate: object) -> None:
        # the law's arithmetic failed: name the argument that is not a real number
        _real("setpoint", setpoint)
        _real("measurement", measurement)
        if rate is not None:
            _real("measurement_rate", rate)

    def _map_failed(
        self, setpoint: float, measurement: float, rate: float | None, feedforward: float
    ) -> float:
        # the error_map raised (or the arithmetic on its result, or on a non-number argument)
        self._check_numbers(setpoint, measurement, rate)
        return self._fault(self._bad_sample(setpoint, measurement, rate, feedforward) or FAULT_MAP)

    def _bad_sample(
        self,
        setpoint: float,
        measurement: float,
        rate: float | None,
        feedforward: float,
    ) -> str:
        # Why a sample whose command is not finite is bad, or "" if it is not (a term overflowed
        # from sound inputs). Off the hot path: the law calls it only then.
        if setpoint - setpoint or measurement - measurement:
            return FAULT_INPUT
        if rate is not None and rate - rate:
            return FAULT_RATE
        if feedforward - feedforward:
            return FAULT_FEEDFORWARD
        # the differences the law forms; an error_map may tame one that overflows
        prev = self._prev_meas
        diffs = [(setpoint - measurement, FAULT_ERROR)]
        if prev is not None:
            if rate is None:
                diffs.append((measurement - prev, FAULT_STEP))
            if self._settings.derivative_on == "error":
                diffs.append((setpoint - self._prev_sp, FAULT_STEP))
        emap = self._settings.error_map
        if emap is None:
            for x, reason in diffs:
                if x - x:
                    return reason
            return ""
        b = self._gains[3]
        if b != 1.0:
            diffs.append((b * setpoint - measurement, FAULT_ERROR))
        for x, reason in diffs:
            try:
                y = emap(x)
                bad = y - y
            except Exception:
                return reason if x - x else FAULT_MAP
            if bad:
                return reason if x - x else FAULT_MAP_VALUE
        return ""

    def _nonfinite(
        self,
        setpoint: float,
        measurement: float,
        rate: float | None,
        feedforward: float,
        error: float,
        ds: float,
        integral: float,
        unsat: float,
        lo: float,
        hi: float,
    ) -> float:
        # The law's command is not finite: a bad sample (a fault), or a term that overflowed
        # from sound inputs, which saturates like the huge value it is (lo, hi: this step's
        # bounds, the slew limit included).
        reason = self._bad_sample(setpoint, measurement, rate, feedforward)
        if reason:
            return self._fault(reason)
        # the side it overflowed to; the error's side when terms overflowed both ways (NaN)
        if unsat > 0.0 or (unsat != unsat and error > 0.0):
            bound = hi
            sat = 1 if hi == self._out_max else 2
        elif unsat < 0.0 or (unsat != unsat and error < 0.0):
            bound = lo
            sat = -1 if lo == self._out_min else -2
        else:
            return self._fault(FAULT_OVERFLOW)
        if bound - bound:
            if self._auto:
                return self._fault(FAULT_OVERFLOW)
            sat = 0
        out = bound
        if not self._auto:
            out = self._manual_output
            if out > hi:
                out = hi
            elif out < lo:
                out = lo
        # commit, as the law does; a state that would not be finite keeps its value
        if self._track_pending:
            self._end_track()
        if integral - integral:
            integral = self._integral
        if ds - ds:
            ds = self._d_state
        self._integral = integral
        self._prev_meas = measurement
        self._prev_sp = setpoint
        self._d_state = ds
        self._ff_used = feedforward
        self._sat = sat
        self._gap = 0.0
        self._last_output = out
        if self._seed is not None:
            self._end_seed()
        return out

    def __repr__(self) -> str:
        # the options that differ from their defaults (kp, ki and kd always), from the record
        current = self._current()
        parts = []
        for f in dataclasses.fields(current):
            value = getattr(current, f.name)
            if f.kw_only and value == f.default:
                continue
            shown = getattr(value, "__name__", None) if callable(value) else None
            parts.append(f"{f.name}={shown if shown else repr(value)}")
        return f"{type(self).__name__}({', '.join(parts)})"


def _restore(base: type[PID], state: dict[str, Any], extra: dict[str, Any] | None) -> PID:
    obj = object.__new__(base)
    for name, value in state.items():
        setattr(obj, name, value)
    if extra:
        obj.__dict__.update(extra)
    obj._compile()
    return obj
