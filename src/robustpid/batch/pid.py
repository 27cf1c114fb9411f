"""N PID controllers in numpy arrays, each row the law of :class:`robustpid.PID`.

A :class:`BatchPID` holds the settings and the state of N controllers as arrays of shape
``(n,)`` and advances all of them in one :meth:`BatchPID.update`, with array operations only (no
Python loop over the rows). Row ``i`` computes what a scalar ``PID`` built with row ``i``'s
settings computes for row ``i``'s inputs: the same proportional, integral and derivative terms,
the same anti-windup strategies, derivative options and low-pass, slew limit, feed-forward,
setpoint weight, error map, dt policies, stall handling, modes, saturation and tracking reports,
and the same fault policy, per row: a bad sample in row ``i`` returns row ``i``'s previous
command, leaves its state as it was and counts its fault, and the other rows go on.

The settings are checked by the scalar controller's own rules: every distinct row is built once
as a :class:`robustpid.PID` at construction (and again when a setting changes), so a row the
scalar controller refuses is refused here, with its message and the row's index.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from robustpid import GainSchedule, _validate
from robustpid.filters import wrap_angle
from robustpid.pid import (
    FAULT_APPLIED,
    FAULT_DT,
    FAULT_ERROR,
    FAULT_FEEDFORWARD,
    FAULT_INPUT,
    FAULT_MAP,
    FAULT_MAP_VALUE,
    FAULT_NONE,
    FAULT_OVERFLOW,
    FAULT_RATE,
    FAULT_STEP,
    PID,
)

__all__ = ["BatchPID", "BatchPIDComponents"]

Array = NDArray[np.float64]
_INF = math.inf
_TWO_PI = 2.0 * math.pi
_MIN_TRACKING_TIME = 1e-6  # [s] the scalar law's floor for a tracking time that underflows

# the fault codes of BatchPID.last_fault, by index (0: none)
_FAULTS = (
    FAULT_NONE,
    FAULT_INPUT,
    FAULT_RATE,
    FAULT_FEEDFORWARD,
    FAULT_DT,
    FAULT_ERROR,
    FAULT_STEP,
    FAULT_MAP,
    FAULT_MAP_VALUE,
    FAULT_OVERFLOW,
    FAULT_APPLIED,
)
_C_INPUT, _C_RATE, _C_FF, _C_DT, _C_ERROR, _C_STEP, _C_MAP, _C_MAP_VALUE, _C_OVERFLOW = range(1, 10)
_C_APPLIED = 10

# the per-row numbers, and the pairs, of the constructor (each a scalar or an array of n)
_NUMBERS = (
    "kp",
    "ki",
    "kd",
    "setpoint",
    "tracking_time",
    "derivative_cutoff_hz",
    "setpoint_weight",
    "output_rate_limit",
    "feedforward",
    "nominal_dt",
    "max_dt",
    "starting_output",
    "deadband",
)
_PAIRS = ("output_limits", "integral_limits", "dt_limits")
_CHOICES = ("anti_windup", "derivative_on", "dt_policy", "direction")
# the settings that may be assigned after construction (as on PID)
_SETTABLE = (
    "output_limits",
    "anti_windup",
    "integral_limits",
    "tracking_time",
    "derivative_cutoff_hz",
    "output_rate_limit",
    "feedforward",
    "max_dt",
)


def _wrap(x: Array) -> Array:
    # robustpid.wrap_angle on arrays, to the bit: the IEEE remainder of x by 2 pi (fmod is
    # exact, and so is the one subtraction of 2 pi that brings |r| <= pi, by Sterbenz's lemma),
    # -pi mapped to pi, NaN for +-inf and NaN
    r = np.fmod(x, _TWO_PI)
    r = np.where(r > math.pi, r - _TWO_PI, r)
    r = np.where(r < -math.pi, r + _TWO_PI, r)
    return np.where(r == -math.pi, math.pi, r)


class BatchPIDComponents(NamedTuple):
    """The terms of the last update of every row, arrays of shape ``(n,)``.

    Attributes
    ----------
    p, i, d, feedforward : numpy.ndarray
        The proportional, integral, derivative and feed-forward terms [output units].
    output : numpy.ndarray
        The commands returned (after limits and slew limit) [output units].
    saturated : numpy.ndarray
        Integers: +1 where the command was held at its upper bound, -1 at its lower, else 0.
    rate_limited : numpy.ndarray
        Booleans: where the slew limit changed the command.
    """

    p: Array
    i: Array
    d: Array
    feedforward: Array
    output: Array
    saturated: NDArray[np.int8]
    rate_limited: NDArray[np.bool_]


def _dot_propagates() -> bool:
    # whether a dot product with zeros is NaN exactly when a term is not finite (as IEEE
    # arithmetic has it: inf * 0 and NaN * 0 are NaN, finite * 0 is 0)
    for size in (1, 7, 1000, 100_003):
        x = np.zeros(size)
        for bad in (math.nan, math.inf, -math.inf):
            x[size // 2] = bad
            with np.errstate(all="ignore"):
                if not math.isnan(x.dot(np.zeros(size))):
                    return False
        x[size // 2] = 1e308
        if x.dot(np.zeros(size)) != 0.0:
            return False
    return True


_DOT = _dot_propagates()


def _compact(a: Any) -> Any:
    # a setting the same in every row as a Python float (numpy broadcasts it; the law's scalar
    # arithmetic on it is the scalar law's), else the array; None stays None
    if a is None:
        return None
    a = np.asarray(a)
    if a.ndim == 0:
        return float(a)
    first = a[0]
    if np.all(a == first) and not np.isnan(first):
        return float(first)
    return a


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _option(name: str) -> Any:
    # a setting of BatchPID as an attribute (arrays are read-only copies); the settable ones
    # check every row again when assigned
    def getter(self: BatchPID) -> Any:
        value = self._options[name]
        if isinstance(value, np.ndarray):
            return _frozen(value.copy())
        if isinstance(value, tuple):
            return tuple(None if c is None else _frozen(c.copy()) for c in value)
        return value

    def setter(self: BatchPID, value: Any) -> None:
        self._configure(**{name: value})

    doc = f"``{name}`` of every row (see :class:`robustpid.PID`)."
    if name in _SETTABLE:
        return property(getter, setter, doc=doc + " Assigning it checks every row again.")
    return property(getter, doc=doc)


class BatchPID:
    r"""N discrete PID controllers advanced together, each row the law of :class:`robustpid.PID`.

    Every keyword is :class:`robustpid.PID`'s (see there for what each does), except ``clock``
    (a batch is always given its ``dt``) and ``schedule``, which is refused: a batch has no
    gain schedule (assign each row's gains, :attr:`tunings`, as its variable changes; the
    re-seed is the same). Each numeric setting is a scalar (the same for every
    row) or an array of shape ``(n,)``; each bound of a pair (``output_limits``,
    ``integral_limits``, ``dt_limits``) likewise, with ``None`` (or an infinite bound) for
    unbounded. An optional setting (``derivative_cutoff_hz``, ``output_rate_limit``,
    ``tracking_time``, ``nominal_dt``, ``max_dt``, ``starting_output``) is ``None`` for every
    row or a number for every row. The strings (``anti_windup``, ``derivative_on``,
    ``dt_policy``, ``direction``) and ``error_map`` are shared by all rows.

    Parameters
    ----------
    kp, ki, kd : float or array_like
        The gains, finite and >= 0.
    n : int or None
        The number of controllers; needed when every setting is a scalar, else it is the length
        of the arrays (and, if given, must equal it).
    setpoint : float or array_like
        The stored setpoint the call form ``batch(measurement, dt)`` uses.
    output_limits : (low, high)
        The command bounds [output units], each a float, an array or ``None``.
    anti_windup : {"clamp", "conditional", "back_calculation", "none"}
        The anti-windup strategy of every row.
    integral_limits : (low, high)
        Hard bounds on the integral term [output units].
    tracking_time : float, array_like or None
        ``Tt`` of back-calculation [s] (``None``: the Åström–Hägglund default, per row).
    derivative_on : {"measurement", "error"}
        What the D term differentiates.
    derivative_cutoff_hz : float, array_like or None
        Cutoff of the derivative low-pass [Hz], or ``None`` for no filter.
    setpoint_weight : float or array_like
        ``b``, the weight of the setpoint in P.
    output_rate_limit : float, array_like or None
        The largest ``|du/dt|`` [output units / s], or ``None``.
    feedforward : float or array_like
        The constant feed-forward [output units].
    error_map : callable or None
        :func:`robustpid.wrap_angle` (run on the arrays, to the bit), or a function that maps an
        array of differences to an array of the same shape elementwise. Where its result is not
        finite the row's sample is a fault; if it raises, every row's sample is (``FAULT_MAP``).
    dt_policy : {"measured", "nominal", "clamped"}
        Which ``dt`` the I and D terms use.
    nominal_dt : float, array_like or None
        The loop period [s] of ``dt_policy="nominal"``.
    dt_limits : (min, max) or None
        ``(min, max)`` [s] of ``dt_policy="clamped"``.
    max_dt : float, array_like or None
        The longest ``dt`` that is not a stalled loop [s].
    starting_output : float, array_like or None
        The command each row starts from (bumpless start), or ``None``.
    deadband : float or array_like
        The error's deadband [measurement units], >= 0: P and I see
        ``sign(e) * max(|e| - deadband, 0)``, D does not (as ``PID(deadband=...)``).
    direction : {"direct", "reverse"}
        ``"reverse"``: every row is reverse acting, the command of the negated loop with the
        output limits, feed-forward and reports as given (as ``PID(direction=...)``).
    schedule : None
        Refused unless ``None``: a batch has no gain schedule.

    Notes
    -----
    **Equality with the scalar law.** Row ``i`` of every output, state and counter equals that of
    a ``PID`` with row ``i``'s settings fed row ``i``'s inputs and the same calls (mode changes,
    saturation and tracking reports, retunes, setting changes), also through bad samples and
    overflows: the same operations in the same order on IEEE doubles, so the results are the
    same floats (``-0.0`` and ``0.0`` may differ, which no comparison sees). The one operation
    that is not the standard library's is the low-pass coefficient ``-expm1(-2 pi f dt)``,
    numpy's ``expm1`` against ``math.expm1``: both are the C library's on the platforms
    tested, and the tests hold it to 1e-12 relative elsewhere. ``tests/test_batch_pid.py``
    checks all of it over random configurations and input streams.

    **Faults.** A bad sample (non-finite setpoint, measurement, rate or feed-forward, a ``dt``
    not finite and > 0, an overflowing error or step, a bad error map value) in row ``i``
    returns row ``i``'s previous command, leaves its state untouched, counts it in
    ``fault_count[i]`` and names it in ``last_fault[i]``. Arguments of the wrong type or shape
    raise (a programming error, never a bad sample).

    Examples
    --------
    >>> import numpy as np
    >>> batch = BatchPID(np.array([1.0, 2.0, 4.0]), 0.5, output_limits=(-1.0, 1.0))
    >>> u = batch.update(0.5, np.array([0.0, 0.1, np.nan]), 0.01)
    >>> u.shape, batch.fault_count.tolist()
    ((3,), [0, 0, 1])
    """

    # the state, per row (arrays of shape (n,)), set by reset()
    _integral: Array
    _last_output: Array
    _manual_output: Array
    _gap: Array
    _gap_base: Array
    _sat: NDArray[np.int8]
    _sat_dir: NDArray[np.int8]
    _sat_sticky: NDArray[np.int8]
    _track_pending: NDArray[np.bool_]
    _prev_meas: Any  # (a float when every row was given the same measurement)
    _prev_sp: Any
    _has_prev: NDArray[np.bool_]
    _d_state: Array
    _ff_used: Any
    _hold: NDArray[np.bool_]
    _auto: NDArray[np.bool_]
    _seed: Array
    _has_seed: NDArray[np.bool_]
    _fault_count: NDArray[np.int64]
    _stall_count: NDArray[np.int64]
    _fault_code: NDArray[np.int8]

    def __init__(
        self,
        kp: Any,
        ki: Any = 0.0,
        kd: Any = 0.0,
        *,
        n: int | None = None,
        setpoint: Any = 0.0,
        output_limits: Any = (None, None),
        anti_windup: str = "clamp",
        integral_limits: Any = (None, None),
        tracking_time: Any = None,
        derivative_on: str = "measurement",
        derivative_cutoff_hz: Any = None,
        setpoint_weight: Any = 1.0,
        output_rate_limit: Any = None,
        feedforward: Any = 0.0,
        error_map: Callable[[Any], Any] | None = None,
        dt_policy: str = "measured",
        nominal_dt: Any = None,
        dt_limits: Any = None,
        max_dt: Any = None,
        starting_output: Any = None,
        deadband: Any = 0.0,
        direction: str = "direct",
        schedule: None = None,
    ) -> None:
        if schedule is not None:
            if not isinstance(schedule, GainSchedule):
                raise TypeError(
                    f"schedule must be a robustpid.GainSchedule or None, got {schedule!r}"
                )
            raise ValueError(
                "BatchPID takes no gain schedule (schedule=None only): assign each row's gains "
                "(batch.tunings = (kp, ki, kd), arrays of n) as the scheduling variable changes; "
                "the integral is re-seeded as on any retune"
            )
        options: dict[str, Any] = {
            "kp": kp,
            "ki": ki,
            "kd": kd,
            "setpoint": setpoint,
            "output_limits": output_limits,
            "anti_windup": anti_windup,
            "integral_limits": integral_limits,
            "tracking_time": tracking_time,
            "derivative_on": derivative_on,
            "derivative_cutoff_hz": derivative_cutoff_hz,
            "setpoint_weight": setpoint_weight,
            "output_rate_limit": output_rate_limit,
            "feedforward": feedforward,
            "error_map": error_map,
            "dt_policy": dt_policy,
            "nominal_dt": nominal_dt,
            "dt_limits": dt_limits,
            "max_dt": max_dt,
            "starting_output": starting_output,
            "deadband": deadband,
            "direction": direction,
        }
        self._n = self._size(n, options)
        self._shape = (self._n,)
        self._zeros = _frozen(np.zeros(self._n))
        self._options: dict[str, Any] = {}
        self._settle(options)
        self._setpoint = self._options["setpoint"]
        self._target = tuple(self._options[k] for k in ("kp", "ki", "kd", "setpoint_weight"))
        self._gains = self._target
        self._apply()
        self.reset()

    # ------------------------------------------------------------------ settings

    @staticmethod
    def _size(n: object, options: dict[str, Any]) -> int:
        sizes: dict[str, tuple[int, Any]] = {}
        for name in (*_NUMBERS, *_PAIRS):
            value = options[name]
            parts: dict[str, Any] = {name: value}
            if name in _PAIRS and value is not None:
                if (
                    isinstance(value, str | bytes)
                    or not hasattr(value, "__len__")
                    or len(value) != 2
                ):
                    _validate.limits(name, value)  # the scalar's TypeError naming it
                items = _validate.sequence(name, value, 2)
                parts = {f"{name}[0]": items[0], f"{name}[1]": items[1]}
            for label, part in parts.items():
                if part is not None and not isinstance(part, str | bytes) and np.ndim(part) > 0:
                    sizes[label] = (len(np.asarray(part).reshape(-1)), part)
        if n is not None:
            size = _validate.integer("n", n, minimum=1)
        elif sizes:
            size = next(iter(sizes.values()))[0]
        else:
            raise TypeError("BatchPID needs n= when every setting is a scalar")
        for label, (_, part) in sizes.items():
            BatchPID._column(label, part, size)  # names a wrong shape
        return size

    @staticmethod
    def _column(name: str, value: object, n: int) -> Array | None:
        # a numeric setting as a float array of shape (n,), or None
        if value is None:
            return None
        if isinstance(value, str | bytes) or _validate_is_bool(value):
            _validate.real(name, value)  # the TypeError naming it
        try:
            a = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(
                f"{name} must be a real number or an array of them, got {value!r}"
            ) from None
        if a.ndim == 0:
            return np.full(n, float(a))
        if a.shape != (n,):
            raise ValueError(f"{name} must be a scalar or an array of shape ({n},), got {a.shape}")
        return a

    def _pair(self, name: str, value: object) -> tuple[Array | None, Array | None] | None:
        if value is None:
            return None
        items = _validate.sequence(name, value, 2)
        return (
            self._column(f"{name}[0]", items[0], self._n),
            self._column(f"{name}[1]", items[1], self._n),
        )

    def _settle(self, options: dict[str, Any]) -> None:
        # check every option by the scalar controller's rules (each distinct row is built once
        # as a PID) and keep them as arrays
        cols: dict[str, Any] = {}
        for name in _NUMBERS:
            cols[name] = self._column(name, options[name], self._n)
        for name in _PAIRS:
            cols[name] = self._pair(name, options[name])
        emap = options["error_map"]
        if emap is not None:
            _validate.unary_callable("error_map", emap)
        flat: list[Array] = []
        for name in _NUMBERS:
            if cols[name] is not None:
                flat.append(cols[name])
        for name in _PAIRS:
            if cols[name] is not None:
                flat.extend(c for c in cols[name] if c is not None)
        table = np.stack(flat, axis=1)
        _, rows = np.unique(table, axis=0, return_index=True)
        for i in sorted(int(r) for r in rows):
            kwargs: dict[str, Any] = {k: options[k] for k in _CHOICES}
            kwargs["error_map"] = emap
            for name in _NUMBERS:
                col = cols[name]
                kwargs[name] = None if col is None else float(col[i])
            for name in _PAIRS:
                pair = cols[name]
                kwargs[name] = (
                    None
                    if pair is None
                    else tuple(None if c is None else float(c[i]) for c in pair)
                )
            try:
                PID(**kwargs)
            except (TypeError, ValueError) as e:
                raise type(e)(f"{e} (row {i})" if self._n > 1 else str(e)) from None
        for name in _NUMBERS:
            self._options[name] = cols[name]
        for name in _PAIRS:
            self._options[name] = cols[name]
        for name in (*_CHOICES, "error_map"):
            self._options[name] = options[name]

    def _apply(self) -> None:
        # derive the constants the law reads, and its feature flags, from the options (a
        # setting may be huge: 2 pi f overflows to inf, as in the scalar law, without a warning)
        with np.errstate(all="ignore"):
            self._derive()

    def _derive(self) -> None:
        o = self._options
        n = self._n

        def bound(pair: Any, side: int, default: float) -> Array:
            c = None if pair is None else pair[side]
            return np.full(n, default) if c is None else c

        self._lo = bound(o["output_limits"], 0, -_INF)
        self._hi = bound(o["output_limits"], 1, _INF)
        self._i_min = bound(o["integral_limits"], 0, -_INF)
        self._i_max = bound(o["integral_limits"], 1, _INF)
        self._ff = o["feedforward"]
        self._aw_name = o["anti_windup"]
        self._AW = self._aw_name != "none"
        self._CLAMP = self._aw_name == "clamp"
        self._COND = self._aw_name == "conditional"
        self._BACK = self._aw_name == "back_calculation"
        self._ILIM = o["integral_limits"] is not None and not (
            np.all(self._i_min == -_INF) and np.all(self._i_max == _INF)
        )
        self._DERR = o["derivative_on"] == "error"
        cutoff = o["derivative_cutoff_hz"]
        self._FILTER = cutoff is not None
        self._omega = None if cutoff is None else _TWO_PI * cutoff
        self._alpha_key: Any = None
        self._alpha: Any = None
        self._SLEW = o["output_rate_limit"] is not None
        self._slew = o["output_rate_limit"]
        self._STALL = o["max_dt"] is not None
        self._max_dt = o["max_dt"]
        self._NOMINAL = o["dt_policy"] == "nominal"
        self._CLAMPED = o["dt_policy"] == "clamped"
        self._nominal_dt = o["nominal_dt"]
        dtl = o["dt_limits"]
        self._dt_min: Array | None = None if dtl is None else dtl[0]
        self._dt_max: Array | None = None if dtl is None else dtl[1]
        c = _compact
        self._lo_c, self._hi_c = c(self._lo), c(self._hi)
        self._i_min_c, self._i_max_c = c(self._i_min), c(self._i_max)
        self._ff_c = c(self._ff)
        self._FF0 = self._ff_c is not None and bool(np.all(self._ff == 0.0))
        self._omega_c = c(self._omega)
        self._slew_c = c(self._slew)
        self._max_dt_c = c(self._max_dt)
        self._nominal_dt_c = c(self._nominal_dt)
        self._dt_min_c, self._dt_max_c = c(self._dt_min), c(self._dt_max)
        # whether some row has a bound on that side (the slew limit always bounds both)
        self._LO = self._SLEW or bool(np.any(self._lo > -_INF))
        self._HI = self._SLEW or bool(np.any(self._hi < _INF))
        emap = o["error_map"]
        self._emap: Callable[[Any], Any] | None = _wrap if emap is wrap_angle else emap
        self._EMAP = emap is not None
        band = o["deadband"]
        self._DEADBAND = bool(np.any(band > 0.0))
        self._band_c = c(band)
        self._REVERSE = o["direction"] == "reverse"
        self._features_from_gains()

    def _features_from_gains(self) -> None:
        kp, ki, kd, b = self._gains
        self._WEIGHT = bool(np.any(b != 1.0))
        self._tt_inv = self._tracking_inverse(kp, ki, kd)
        self._kp_c, self._ki_c, self._kd_c, self._b_c = (_compact(g) for g in self._gains)
        self._tt_inv_c = _compact(self._tt_inv)

    def _tracking_inverse(self, kp: Array, ki: Array, kd: Array) -> Array:
        # 1 / Tt of back-calculation per row, by the scalar law's rule
        tt = self._options["tracking_time"]
        with np.errstate(all="ignore"):
            if tt is not None:
                inv = 1.0 / tt
            else:
                t = np.where(kd > 0.0, np.sqrt(kd / ki), kp / ki)
                t = np.where(t > _MIN_TRACKING_TIME, t, _MIN_TRACKING_TIME)
                inv = np.where((kd > 0.0) | (kp > 0.0), 1.0 / t, 1.0)
            return np.where(ki == 0.0, 0.0, inv)

    def _configure(self, **changes: Any) -> None:
        # a setter's path: every row checked again by the scalar rules, then the state fitted
        # to the new settings as PID._reconfigure does
        options = {k: self._public(k) for k in (*_NUMBERS, *_PAIRS, *_CHOICES, "error_map")}
        kp, ki, kd, b = self._target
        options.update(kp=kp, ki=ki, kd=kd, setpoint_weight=b, setpoint=self._setpoint)
        options.update(changes)
        old_pending = self._track_pending
        self._settle(options)
        self._options["kp"], self._options["ki"], self._options["kd"] = kp, ki, kd
        self._apply()
        if "output_limits" in changes:
            self._last_output = _frozen(
                np.minimum(np.maximum(self._last_output, self._lo), self._hi)
            )
            self._manual_output = np.minimum(np.maximum(self._manual_output, self._lo), self._hi)
        if ("output_limits" in changes or "feedforward" in changes) and self._AW:
            top = self._hi - self._ff
            bottom = self._lo - self._ff
            self._integral = np.minimum(np.maximum(self._integral, bottom), top)
        if "anti_windup" in changes and not self._AW and old_pending.any():
            self._end_track(old_pending)
        if "integral_limits" in changes:
            self._integral = np.minimum(np.maximum(self._integral, self._i_min), self._i_max)

    def _public(self, name: str) -> Any:
        # an option as the constructor takes it (arrays, pairs of arrays or None)
        return self._options[name]

    output_limits = _option("output_limits")
    anti_windup = _option("anti_windup")
    integral_limits = _option("integral_limits")
    tracking_time = _option("tracking_time")
    derivative_on = _option("derivative_on")
    derivative_cutoff_hz = _option("derivative_cutoff_hz")
    output_rate_limit = _option("output_rate_limit")
    feedforward = _option("feedforward")
    error_map = _option("error_map")
    dt_policy = _option("dt_policy")
    nominal_dt = _option("nominal_dt")
    dt_limits = _option("dt_limits")
    max_dt = _option("max_dt")
    starting_output = _option("starting_output")

    @property
    def n(self) -> int:
        """The number of controllers (rows)."""
        return self._n

    # ------------------------------------------------------------------ gains (live)

    def _gain_array(self, name: str, value: object) -> Array:
        a = self._column(name, value, self._n)
        assert a is not None
        probe = PID(0.0)
        for v in np.unique(a):
            try:
                setattr(probe, name, float(v))  # the scalar rule of the gain
            except (TypeError, ValueError) as e:
                i = int(np.flatnonzero((a == v) | (np.isnan(a) & np.isnan(v)))[0])
                raise type(e)(f"{e} (row {i})" if self._n > 1 else str(e)) from None
        return a

    def _publish(self, index: int, name: str, value: object) -> None:
        target = list(self._target)
        target[index] = self._gain_array(name, value)
        self._target = tuple(target)
        self._retune_pending = True

    @property
    def kp(self) -> Array:
        """Proportional gains [output/error]; assigning them causes no bump (as on PID)."""
        return _frozen(self._target[0].copy())

    @kp.setter
    def kp(self, value: Any) -> None:
        self._publish(0, "kp", value)

    @property
    def ki(self) -> Array:
        """Integral gains [output/(error*s)]; assigning them causes no bump."""
        return _frozen(self._target[1].copy())

    @ki.setter
    def ki(self, value: Any) -> None:
        self._publish(1, "ki", value)

    @property
    def kd(self) -> Array:
        """Derivative gains [output*s/error]; assigning them causes no bump."""
        return _frozen(self._target[2].copy())

    @kd.setter
    def kd(self, value: Any) -> None:
        self._publish(2, "kd", value)

    @property
    def setpoint_weight(self) -> Array:
        """``b`` of every row; assigning it causes no bump."""
        return _frozen(self._target[3].copy())

    @setpoint_weight.setter
    def setpoint_weight(self, value: Any) -> None:
        self._publish(3, "setpoint_weight", value)

    @property
    def tunings(self) -> tuple[Array, Array, Array]:
        """The gains ``(kp, ki, kd)``; assigning a triple replaces all three (no bump)."""
        return (self.kp, self.ki, self.kd)

    @tunings.setter
    def tunings(self, gains: tuple[Any, Any, Any]) -> None:
        try:
            kp, ki, kd = gains
        except (TypeError, ValueError):
            raise TypeError(f"tunings must be (kp, ki, kd), got {gains!r}") from None
        new = (
            self._gain_array("kp", kp),
            self._gain_array("ki", ki),
            self._gain_array("kd", kd),
            self._target[3],
        )
        self._target = new
        self._retune_pending = True

    @property
    def setpoint(self) -> Array:
        """The stored setpoints the call form ``batch(measurement, dt)`` uses."""
        return _frozen(self._setpoint.copy())

    @setpoint.setter
    def setpoint(self, value: Any) -> None:
        a = self._column("setpoint", value, self._n)
        assert a is not None
        if not np.all(np.isfinite(a)):
            _validate.finite("setpoint", float(a[~np.isfinite(a)][0]))
        self._setpoint = a

    def _retune(self) -> None:
        # PID._retune on every row: the integral re-seeded so that the command does not jump
        new = self._target
        kp0, _, kd0, b0 = self._gains
        kp1, ki1, kd1, b1 = new
        y = self._prev_meas
        with np.errstate(all="ignore"):
            sp = self._prev_sp
            ds = self._d_state
            e0 = b0 * sp - y
            e1 = b1 * sp - y
            if self._emap is not None:
                try:
                    e0 = np.asarray(self._emap(e0), dtype=float)
                    e1 = np.asarray(self._emap(e1), dtype=float)
                except Exception:
                    e1 = np.full(self._n, math.nan)
            if self._DEADBAND:
                e0 = self._deadbanded(e0)
                e1 = self._deadbanded(e1)
            sat = self._sat_now()
            integral = self._integral
            rest = kp1 * e1 + kd1 * ds + self._ff_used
            up = sat > 0
            held = np.where(up, self._hi, self._lo) - rest
            held = np.where(up, np.maximum(held, integral), np.minimum(held, integral))
            free = integral + (kp0 * e0 - kp1 * e1 + (kd0 - kd1) * ds)
            seeded = np.where((sat == 1) | (sat == -1), held, free)
            ok = self._has_prev & (ki1 != 0.0) & np.isfinite(seeded)
            clipped = np.minimum(np.maximum(seeded, self._i_min), self._i_max)
            self._integral = np.where(ok, clipped, integral)
        self._gains = new
        self._features_from_gains()
        self._retune_pending = False

    # ------------------------------------------------------------------ state

    def reset(self, *, measurement_rate: Any = None) -> None:
        """Clear every row's state: afterwards the batch behaves exactly as a new one.

        Parameters
        ----------
        measurement_rate : float, array_like or None
            The rate of each measurement now [measurement units / s], if known: the derivative
            state starts from it (see :meth:`robustpid.PID.reset`).
        """
        n = self._n
        rate = None
        if measurement_rate is not None:
            rate = self._column("measurement_rate", measurement_rate, n)
            assert rate is not None
            if not np.all(np.isfinite(rate)):
                _validate.finite("measurement_rate", float(rate[~np.isfinite(rate)][0]))
        self._gains = self._target
        self._features_from_gains()
        self._retune_pending = False
        self._hold = np.zeros(n, dtype=bool)
        self._auto = np.ones(n, dtype=bool)
        ff = self._ff
        start_opt = self._options["starting_output"]
        if start_opt is None:
            self._integral = np.zeros(n)
            start = np.minimum(np.maximum(ff, self._lo), self._hi)
            self._seed = np.zeros(n)
            self._has_seed = np.zeros(n, dtype=bool)
        else:
            start = np.minimum(np.maximum(start_opt, self._lo), self._hi)
            self._integral = np.minimum(np.maximum(start - ff, self._i_min), self._i_max)
            self._seed = start.copy()
            self._has_seed = np.ones(n, dtype=bool)
        self._last_output = _frozen(start.copy())
        self._gap = np.zeros(n)
        self._gap_base = np.zeros(n)
        self._sat_dir = np.zeros(n, dtype=np.int8)
        self._sat_sticky = np.zeros(n, dtype=np.int8)
        self._track_pending = np.zeros(n, dtype=bool)
        self._manual_output = start.copy()
        self._prev_meas = np.zeros(n)
        self._has_prev = np.zeros(n, dtype=bool)
        self._prev_sp = np.zeros(n)
        if rate is None:
            self._d_state = np.zeros(n)
        else:  # (reverse action keeps the negated measurement, and so its negated rate)
            self._d_state = rate.copy() if self._REVERSE else -rate
        self._ff_used = ff.copy()
        self._sat = np.zeros(n, dtype=np.int8)
        self._sat_pending: Any = None
        self._fault_count = np.zeros(n, dtype=np.int64)
        self._stall_count = np.zeros(n, dtype=np.int64)
        self._fault_code = np.zeros(n, dtype=np.int8)
        self._flags()

    def _flags(self) -> None:
        # Python-level summaries of the masks, so that the common case skips their work
        self._all_prev = bool(self._has_prev.all())
        self._all_auto = bool(self._auto.all())
        self._any_hold = bool(self._hold.any())
        self._any_seed = bool(self._has_seed.any())
        self._any_sat_dir = bool(self._sat_dir.any())
        self._any_pending = bool(self._track_pending.any())

    @property
    def fault_count(self) -> NDArray[np.int64]:
        """The bad samples (and bad :meth:`track` reports) counted per row since the reset."""
        return _frozen(self._fault_count.copy())

    @property
    def stall_count(self) -> NDArray[np.int64]:
        """The stalled steps (``dt > max_dt``) accepted per row since the reset."""
        return _frozen(self._stall_count.copy())

    @property
    def last_fault(self) -> tuple[str, ...]:
        """Per row, the reason of its last fault (``""`` if none), as ``PID.last_fault``."""
        return tuple(_FAULTS[c] for c in self._fault_code.tolist())

    @property
    def integral(self) -> Array:
        """The integral terms [output units]; assigning clamps them to ``integral_limits``."""
        return _frozen(self._integral.copy())

    @integral.setter
    def integral(self, value: Any) -> None:
        a = self._finite_input("integral", value)
        self._integral = np.minimum(np.maximum(a, self._i_min), self._i_max)

    @property
    def last_output(self) -> Array:
        """The last commands returned [output units]."""
        return self._last_output

    @property
    def saturation(self) -> NDArray[np.int8]:
        """+1 where the last command was held at its upper bound, -1 at its lower, else 0."""
        return _frozen(np.sign(self._sat_now()).astype(np.int8))

    def _last_terms(self) -> tuple[Array, Array]:
        # P and D of the last update per row, recomputed from the state as update() did
        kp, _, kd, b = self._gains
        y = self._prev_meas
        sp = self._prev_sp
        with np.errstate(all="ignore"):
            d = kd * self._d_state
            e = np.where(b == 1.0, sp - y, b * sp - y)
            if self._emap is not None:
                try:
                    e = np.asarray(self._emap(e), dtype=float)
                except Exception:
                    e = np.full(self._n, math.nan)
            if self._DEADBAND:
                e = self._deadbanded(e)
            p = np.where(self._has_prev, kp * e, 0.0)
        return p, d

    @property
    def components(self) -> BatchPIDComponents:
        """The terms and saturation flags of every row's last update."""
        p, d = self._last_terms()
        sat = self._sat_now()
        return BatchPIDComponents(
            _frozen(p),
            self.integral,
            _frozen(d),
            _frozen(np.broadcast_to(self._ff_used, (self._n,)).copy()),
            self._last_output,
            _frozen(np.sign(sat).astype(np.int8)),
            _frozen((sat == 2) | (sat == -2)),
        )

    # ------------------------------------------------------------------ modes and feedback

    def _mask(self, name: str, value: object) -> NDArray[np.bool_]:
        # a flag for every row, or an array of flags
        if value is True or value is False:
            return np.full(self._n, value)
        a = np.asarray(value)
        if a.ndim == 0:
            return np.full(self._n, _validate.flag(name, value))
        if a.dtype.kind != "b":
            raise TypeError(f"{name} must be True or False, or an array of them, got {value!r}")
        if a.shape != (self._n,):
            raise ValueError(
                f"{name} must be a flag or an array of shape ({self._n},), got {a.shape}"
            )
        return a.copy()

    def _finite_input(self, name: str, value: object) -> Array:
        a = self._column(name, value, self._n)
        assert a is not None
        if not np.all(np.isfinite(a)):
            _validate.finite(name, float(a[~np.isfinite(a)][0]))
        return a

    @property
    def auto_mode(self) -> NDArray[np.bool_]:
        """Per row, ``True`` in automatic mode; assigning is ``set_auto_mode(value)``."""
        return _frozen(self._auto.copy())

    @auto_mode.setter
    def auto_mode(self, enabled: Any) -> None:
        self.set_auto_mode(enabled)

    @property
    def integrator_hold(self) -> NDArray[np.bool_]:
        """Per row, while true the integral is frozen; assign a flag or an array of flags."""
        return _frozen(self._hold.copy())

    @integrator_hold.setter
    def integrator_hold(self, value: Any) -> None:
        self._hold = self._mask("integrator_hold", value)
        self._any_hold = bool(self._hold.any())

    @property
    def manual_output(self) -> Array:
        """The commands ``update`` returns in manual mode [output units], within the limits."""
        return _frozen(self._manual_output.copy())

    @manual_output.setter
    def manual_output(self, value: Any) -> None:
        a = self._finite_input("manual_output", value)
        self._manual_output = np.minimum(np.maximum(a, self._lo), self._hi)

    def set_auto_mode(self, enabled: Any, last_output: Any = None) -> None:
        """Switch rows between automatic and manual mode without a bump (as on PID).

        Parameters
        ----------
        enabled : bool or array_like of bool
            ``True`` for automatic control, ``False`` for manual, for every row or per row.
        last_output : float, array_like or None
            As :meth:`robustpid.PID.set_auto_mode`'s, for every row or per row.
        """
        enabled_rows = self._mask("enabled", enabled)
        lo, hi = self._lo, self._hi
        given = last_output is not None
        lastv = (
            np.minimum(np.maximum(self._finite_input("last_output", last_output), lo), hi)
            if given
            else None
        )
        auto = self._auto
        manual = ~enabled_rows
        if manual.any():
            from_auto = manual & auto
            if lastv is None:
                self._manual_output = np.where(from_auto, self._last_output, self._manual_output)
            else:
                self._manual_output = np.where(manual, lastv, self._manual_output)
        to_auto = enabled_rows & ~auto
        if to_auto.any():
            out = self._manual_output if lastv is None else lastv
            no_prev = to_auto & ~self._has_prev
            self._seed = np.where(no_prev, out, self._seed)
            self._has_seed = self._has_seed | no_prev
            p, d = self._last_terms()
            with np.errstate(all="ignore"):
                seeded = self._reseed(out, p + d + self._ff_used)
            self._integral = np.where(to_auto & self._has_prev, seeded, self._integral)
            if not self._SLEW:
                self._last_output = _frozen(np.where(to_auto, out, self._last_output))
            self._end_track(to_auto)
        self._auto = (auto & enabled_rows) | to_auto
        self._flags()

    def set_saturation(self, direction: Any) -> None:
        """Report per row that the actuator side downstream is saturated (as on PID).

        Parameters
        ----------
        direction : int or array_like of int
            +1: it cannot go higher, -1: it cannot go lower, 0: not saturated; for every row or
            per row. The flag stays until changed.
        """
        if type(direction) is int and -1 <= direction <= 1:
            d = np.full(self._n, direction, dtype=np.int8)
        else:
            a = np.asarray(direction)
            if a.ndim == 0:
                v = _validate.integer("direction", direction, minimum=-1, maximum=1)
                d = np.full(self._n, v, dtype=np.int8)
            else:
                if a.dtype.kind not in "iu":
                    raise TypeError(f"direction must be integers, got {a.dtype}")
                if a.shape != (self._n,):
                    raise ValueError(
                        f"direction must be an integer or an array of shape ({self._n},), "
                        f"got {a.shape}"
                    )
                if np.any((a < -1) | (a > 1)):
                    raise ValueError("direction must be -1, 0 or 1 in every row")
                d = a.astype(np.int8)
        self._sat_sticky = d
        self._sat_dir = np.where(self._track_pending, self._sat_dir, d)
        self._any_sat_dir = bool(self._sat_dir.any())

    def track(self, applied_output: Any) -> None:
        """Report per row the command really applied after the last update (as on PID).

        A non-finite value in a row (or one so far from its last command that the difference
        overflows) is ignored for that row and counted as its fault.

        Parameters
        ----------
        applied_output : float or array_like
            The commands the actuators really received [output units].
        """
        applied = self._column("applied_output", applied_output, self._n)
        assert applied is not None
        last = self._last_output
        with np.errstate(all="ignore"):
            delta = applied - last
        bad = ~np.isfinite(delta)
        if bad.any():
            self._fault_count = self._fault_count + bad
            self._fault_code = np.where(bad, _C_APPLIED, self._fault_code).astype(np.int8)
        if not self._AW:
            return
        good = ~bad
        fresh = good & ~self._track_pending
        self._gap_base = np.where(fresh, self._gap, self._gap_base)
        self._track_pending = self._track_pending | good
        self._gap = np.where(good, self._gap_base + delta, self._gap)
        direction = np.where(
            applied < last, 1, np.where(applied > last, -1, self._sat_sticky)
        ).astype(np.int8)
        self._sat_dir = np.where(good, direction, self._sat_dir)
        self._flags()

    def _end_track(self, rows: NDArray[np.bool_]) -> None:
        self._sat_dir = np.where(rows, self._sat_sticky, self._sat_dir)
        self._track_pending = self._track_pending & ~rows
        self._gap = np.where(rows, 0.0, self._gap)

    def _reseed(self, command: Array, rest: Array) -> Array:
        # PID._reseed per row
        integral = command - rest
        wound = ((command >= self._hi) & (integral < 0.0)) | (
            (command <= self._lo) & (integral > 0.0)
        )
        integral = np.where(wound, 0.0, integral)
        clipped = np.minimum(np.maximum(integral, self._i_min), self._i_max)
        return np.where(np.isfinite(integral), clipped, self._integral)

    # ------------------------------------------------------------------ the law

    def _input(self, name: str, value: object) -> Any:
        # an update argument: a float, or a float array of shape (n,) that is not the caller's
        if type(value) is float:
            return value
        if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == self._shape:
            return value.copy()  # (the caller may change its array after the call)
        a = np.asarray(value)
        kind = a.dtype.kind
        if kind not in "fiu":
            if a.ndim == 0 or kind in "bUSO":
                _validate.real(name, value if a.ndim == 0 else a.flat[0])
            raise TypeError(f"{name} must be real numbers, got an array of {a.dtype}")
        if a.ndim == 0:
            return float(a)
        if a.shape != (self._n,):
            raise ValueError(
                f"{name} must be a scalar or an array of shape ({self._n},), got {a.shape}"
            )
        if kind != "f" or a.dtype != np.float64:
            return a.astype(np.float64)
        return a.copy() if a is value else a

    def __call__(
        self,
        measurement: Any,
        dt: Any,
        *,
        measurement_rate: Any = None,
        feedforward: Any = None,
    ) -> Array:
        """``update(self.setpoint, measurement, dt, ...)``: the call form.

        Parameters
        ----------
        measurement : float or array_like
            The measured process values [measurement units].
        dt : float or array_like
            Time since the previous update [s].
        measurement_rate : float, array_like or None
            Measured rates of the measurements [units/s], used for D.
        feedforward : float, array_like or None
            Replaces the constant feed-forward for this call [output units].
        """
        return self.update(
            self._setpoint,
            measurement,
            dt,
            measurement_rate=measurement_rate,
            feedforward=feedforward,
        )

    def update(
        self,
        setpoint: Any,
        measurement: Any,
        dt: Any,
        *,
        measurement_rate: Any = None,
        feedforward: Any = None,
    ) -> Array:
        """Compute every row's command for one control step.

        Parameters
        ----------
        setpoint : float or array_like
            The targets [measurement units], one for all rows or one per row.
        measurement : float or array_like
            The measured process values [measurement units].
        dt : float or array_like
            Time since the previous update [s], > 0 (a row whose ``dt`` is not is a bad sample).
        measurement_rate : float, array_like or None
            Measured rates of the measurements [units/s], used for D instead of differencing.
        feedforward : float, array_like or None
            Replaces the constant feed-forward for this call [output units].

        Returns
        -------
        numpy.ndarray
            The commands, shape ``(n,)`` (read-only), within ``output_limits``.

        Raises
        ------
        TypeError
            If an argument is not real numbers (a bool, a string, an object array).
        ValueError
            If an array argument does not have shape ``(n,)``.
        """
        # (a float passes as it is; an array is checked, and copied if it is the caller's)
        sp = setpoint if type(setpoint) is float else self._input("setpoint", setpoint)
        m = measurement if type(measurement) is float else self._input("measurement", measurement)
        dt = dt if type(dt) is float else self._input("dt", dt)
        rate = (
            None if measurement_rate is None else self._input("measurement_rate", measurement_rate)
        )
        ff = self._ff_c if feedforward is None else self._input("feedforward", feedforward)
        if self._retune_pending:
            self._retune()
        with np.errstate(all="ignore"):
            return self._step(sp, m, dt, rate, ff)

    def _step(self, sp: Any, m: Any, dt: Any, rate: Any, ff: Any) -> Array:
        # The law of robustpid._law._template, one array operation per scalar one, in the same
        # order. Settings shared by every row are Python floats here (see _compact), so that the
        # dt policy, the stall test and the filter coefficient stay scalar arithmetic.
        # codes of the faults found before the command (0: none; -1: the weighted error is not
        # finite, whose reason comes from the sample), or None
        code: Any = None
        if type(dt) is float:
            if not (dt > 0.0 and dt - dt == 0.0):
                return self._all_fault(_C_DT)
        else:
            bad_dt = ~((dt > 0.0) & (dt - dt == 0.0))
            if bad_dt.any():
                code = np.where(bad_dt, _C_DT, 0).astype(np.int8)

        has_prev = self._has_prev
        all_prev = self._all_prev
        d_state = self._d_state
        stalled: Any = None
        if self._STALL:
            max_dt = self._max_dt_c
            st = dt > max_dt
            if type(st) is bool:
                if st:
                    stalled = np.ones(self._n, dtype=bool)
                    dt = max_dt
            else:
                if code is not None:
                    st &= code == 0
                if st.any():
                    stalled = st
                    dt = np.where(st, max_dt, dt)
            if stalled is not None:
                d_state = np.where(stalled & has_prev, 0.0, d_state)
                has_prev = has_prev & ~stalled
                all_prev = False
        slew_dt = dt
        if self._NOMINAL:
            dt = self._nominal_dt_c
        if self._CLAMPED:
            lo_dt, hi_dt = self._dt_min_c, self._dt_max_c
            if type(dt) is float and type(lo_dt) is float and type(hi_dt) is float:
                dt = lo_dt if dt < lo_dt else hi_dt if dt > hi_dt else dt
            else:
                dt = np.minimum(np.maximum(dt, lo_dt), hi_dt)

        if self._REVERSE:
            # the law of the negated loop (the state keeps the negated setpoint and measurement)
            sp = -sp
            m = -m
            if rate is not None:
                rate = -rate
        kp, ki, kd, b = self._kp_c, self._ki_c, self._kd_c, self._b_c
        emap = self._emap
        prev_m = self._prev_meas
        prev_sp = self._prev_sp
        try:
            if emap is not None:
                inbad = ~(np.isfinite(sp) & np.isfinite(m))
                if inbad.any():
                    code = self._first(code, inbad, _C_INPUT)
                error = self._mapped(sp - m)
            else:
                error = sp - m
            if self._DEADBAND:
                error = self._deadbanded(error)
            check = None  # an array whose non-finite entries are faults (the weighted error)
            if self._WEIGHT:
                w = b * sp - m
                if emap is not None:
                    w = self._mapped(w)
                if self._DEADBAND:
                    w = self._deadbanded(w)
                p = kp * w
                check = error
            else:
                p = kp * error

            FILTER = self._FILTER
            ds = d_state
            if rate is not None:
                raw = -rate
                if FILTER and not all_prev:
                    ds = np.where(has_prev, ds, raw)
                if self._DERR:
                    dsp = sp - prev_sp
                    if emap is not None:
                        dsp = self._mapped(dsp)
                    with_sp = raw + dsp / dt
                    raw = with_sp if all_prev else np.where(has_prev, with_sp, raw)
            else:
                if emap is not None and self._DERR:
                    r = (self._mapped(sp - prev_sp) - self._mapped(m - prev_m)) / dt
                elif emap is not None:
                    r = -self._mapped(m - prev_m) / dt
                elif self._DERR:
                    r = ((sp - prev_sp) - (m - prev_m)) / dt
                else:
                    r = (prev_m - m) / dt
                raw = r if all_prev else np.where(has_prev, r, ds)
            if FILTER:
                ds = ds + self._alpha_for(dt) * (raw - ds)
            else:
                ds = raw
            d = kd * ds
        except _MapFailedError:
            return self._all_fault(_C_MAP)

        lo = self._lo_c
        hi = self._hi_c
        if self._SLEW:
            last_out = self._last_output
            step = self._slew_c * slew_dt
            hi = np.minimum(last_out + step, hi)
            lo = np.maximum(last_out - step, lo)

        # (+ 0.0 only turns -0.0 into 0.0: skipped for a feed-forward of zero in every row)
        rest = p + d if self._FF0 and ff is self._ff_c else p + d + ff
        old = self._integral
        integral = old
        if self._AW:
            di = ki * error * dt
            if self._any_sat_dir:
                sd = self._sat_dir
                di = np.where(((sd > 0) & (di > 0.0)) | ((sd < 0) & (di < 0.0)), 0.0, di)
            if self._CLAMP:
                # grow only up to the headroom left by P + D + FF; never drive the integral:
                # for di > 0 the sum is capped at max(top, integral), for di < 0 floored at
                # min(bottom, integral) (the scalar's two branches; a side without a bound in
                # any row is skipped: its cap is +-inf, or a row that faults)
                integral = integral + di
                if self._LO:
                    np.maximum(integral, np.minimum(lo - rest, old), out=integral)
                if self._HI:
                    np.minimum(integral, np.maximum(hi - rest, old), out=integral)
            elif self._COND:
                v = rest + integral
                blocked = ((di > 0.0) & (v >= hi)) | ((di < 0.0) & (v <= lo))
                integral = np.where(blocked, integral, integral + di)
            else:  # back-calculation
                gain = dt * self._tt_inv_c
                corr = self._gap * (
                    np.minimum(gain, 1.0) if type(gain) is not float else min(gain, 1.0)
                )
                # the correction unwinds integral of the saturating sign only, and stops at 0
                integral = integral + corr
                np.maximum(integral, np.minimum(old, 0.0), out=integral)
                np.minimum(integral, np.maximum(old, 0.0), out=integral)
                integral += di
        else:
            integral = integral + ki * error * dt
        if self._ILIM:
            integral = np.minimum(np.maximum(integral, self._i_min_c), self._i_max_c)
        if not self._all_auto or self._any_hold or stalled is not None:
            active = self._auto & ~self._hold
            if stalled is not None:
                active &= ~stalled
            integral = np.where(active, integral, old)
        if self._any_seed:
            integral = np.where(self._has_seed, self._reseed(self._seed, rest), integral)

        unsat = rest + integral
        out = unsat
        if self._LO:
            out = np.maximum(out, lo)
        if self._HI:
            out = np.minimum(out, hi)
        if out is unsat:
            out = unsat.copy()
        if not self._all_auto:
            manual = self._manual_output
            if self._SLEW:
                manual = np.minimum(np.maximum(manual, lo), hi)
            out = np.where(self._auto, out, manual)
        gap = out - unsat if self._BACK else None
        # one test for every row: a sum with a NaN or an infinity is not finite (a finite sum
        # that overflows only sends the step to the exact test below)
        total = float(unsat.dot(self._zeros)) if _DOT else self._not_finite(unsat)
        if check is not None:
            total += self._not_finite(check)
        if code is None and total - total == 0.0:
            # every row accepted: commit
            n = self._n
            if self._any_pending:
                self._end_track(self._track_pending.copy())
                self._any_pending = False
                self._any_sat_dir = bool(self._sat_dir.any())
            self._integral = integral
            self._prev_meas = m
            if not all_prev or stalled is not None:
                self._has_prev = np.ones(n, dtype=bool)
            self._all_prev = True
            self._prev_sp = sp
            self._d_state = ds if isinstance(ds, np.ndarray) else np.full(n, ds)
            self._ff_used = ff
            self._sat_pending = (unsat, lo, hi, self._lo_c, self._hi_c)
            if gap is not None:
                self._gap = gap
            out.flags.writeable = False
            self._last_output = out
            if stalled is not None:
                self._stall_count = self._stall_count + stalled
            if self._any_seed:
                self._has_seed = np.zeros(n, dtype=bool)
                self._any_seed = False
            return self._last_output
        if check is not None:
            errbad = ~np.isfinite(check)
            if errbad.any():
                code = self._first(code, errbad, -1)
        finite = np.isfinite(unsat)
        sat = self._saturation_of(unsat, lo, hi, self._lo_c, self._hi_c)
        return self._slow_commit(
            code, finite, sp, m, rate, ff, error, ds, integral, unsat, out, sat, gap, lo, hi,
            has_prev, stalled,
        )  # fmt: skip

    def _deadbanded(self, e: Any) -> Any:
        # what P and I see with a deadband, as the scalar law's three branches (x - x keeps a
        # NaN or an infinity inside the band)
        band = self._band_c
        r = np.where(e > band, e - band, np.where(e < -band, e + band, e - e))
        return float(r) if r.ndim == 0 else r

    def _not_finite(self, x: Any) -> float:
        # 0.0 if every entry of x is finite, else NaN (a dot product with zeros: one call, and
        # it cannot overflow), or NaN or an infinity (a sum) where the dot product is not IEEE's
        if type(x) is not np.ndarray or x.ndim == 0:
            v = float(x)
            return v - v
        if _DOT:
            return float(x.dot(self._zeros))
        total = float(x.sum())
        return total - total

    @staticmethod
    def _saturation_of(unsat: Array, lo: Any, hi: Any, out_lo: Any, out_hi: Any) -> Any:
        # +-1 at an output limit, +-2 at the slew limit (lo, hi: the step's bounds)
        up = np.asarray(unsat > hi, dtype=np.int8)
        down = np.asarray(unsat < lo, dtype=np.int8)
        at_hi = np.asarray(hi != out_hi, dtype=np.int8)
        at_lo = np.asarray(lo != out_lo, dtype=np.int8)
        return up * (1 + at_hi) - down * (1 + at_lo)

    def _sat_now(self) -> NDArray[np.int8]:
        # the saturation codes of the last update (computed when read: the law never reads them)
        pending = self._sat_pending
        if pending is not None:
            self._sat = np.broadcast_to(self._saturation_of(*pending), (self._n,)).astype(np.int8)
            self._sat_pending = None
        return self._sat

    def _slow_commit(
        self,
        code: Any,
        finite: NDArray[np.bool_],
        sp: Any,
        m: Any,
        rate: Any,
        ff: Any,
        error: Array,
        ds: Array,
        integral: Array,
        unsat: Array,
        out: Array,
        sat: NDArray[np.int8],
        gap: Array | None,
        lo: Array,
        hi: Array,
        has_prev: NDArray[np.bool_],
        stalled: Any,
    ) -> Array:
        # some row faulted, or its command is not finite: PID._nonfinite per row, then a masked
        # commit of the rows accepted
        n = self._n
        if code is None:
            code = np.zeros(n, dtype=np.int8)
        sp_a = np.broadcast_to(sp, (n,))
        m_a = np.broadcast_to(m, (n,))
        ff_a = np.broadcast_to(ff, (n,))
        over_ok: Any = None  # the rows accepted through an overflow (their gap is 0)
        # rows flagged by the weighted error check: the reason of the sample, else ERROR
        weighted = code == -1
        examine = weighted | ((code == 0) & ~finite)
        if examine.any():
            reason = self._bad_sample(sp_a, m_a, rate, ff_a, has_prev)
            code = np.where(weighted, np.where(reason > 0, reason, _C_ERROR), code)
            nonfinite = (code == 0) & ~finite
            code = np.where(nonfinite & (reason > 0), reason, code)
            over = nonfinite & (reason == 0)
            if over.any():
                # a term overflowed from sound inputs: saturate on the side it overflowed to
                nan = np.isnan(unsat)
                upside = (unsat > 0.0) | (nan & (error > 0.0))
                downside = ~upside & ((unsat < 0.0) | (nan & (error < 0.0)))
                code = np.where(over & ~upside & ~downside, _C_OVERFLOW, code)
                bound = np.where(upside, hi, lo)
                osat = np.where(
                    upside,
                    np.where(hi == self._hi, 1, 2),
                    np.where(lo == self._lo, -1, -2),
                ).astype(np.int8)
                unbounded = ~np.isfinite(bound)
                code = np.where(over & unbounded & self._auto, _C_OVERFLOW, code)
                osat = np.where(unbounded, 0, osat).astype(np.int8)
                oout = np.where(self._auto, bound, np.clip(self._manual_output, lo, hi))
                over = over & (code == 0)
                out = np.where(over, oout, out)
                sat = np.where(over, osat, sat).astype(np.int8)
                over_ok = over
                integral = np.where(over & ~np.isfinite(integral), self._integral, integral)
                ds = np.where(over & ~np.isfinite(ds), self._d_state, ds)
        ok = code == 0
        bad = ~ok
        self._fault_count = self._fault_count + bad
        self._fault_code = np.where(bad, code, self._fault_code).astype(np.int8)
        pending = self._track_pending & ok
        if pending.any():
            self._end_track(pending)
        self._integral = np.where(ok, integral, self._integral)
        self._prev_meas = np.where(ok, m_a, self._prev_meas)
        self._has_prev = self._has_prev | ok
        self._prev_sp = np.where(ok, sp_a, self._prev_sp)
        self._d_state = np.where(ok, ds, self._d_state)
        self._ff_used = np.where(ok, ff_a, self._ff_used)
        self._sat = np.where(ok, sat, self._sat_now()).astype(np.int8)
        if gap is not None:
            self._gap = np.where(
                ok, gap if over_ok is None else np.where(over_ok, 0.0, gap), self._gap
            )
        elif over_ok is not None:
            self._gap = np.where(over_ok, 0.0, self._gap)
        self._last_output = _frozen(np.where(ok, out, self._last_output))
        if stalled is not None:
            self._stall_count = self._stall_count + (stalled & ok)
        self._has_seed = self._has_seed & bad
        self._flags()
        return self._last_output

    def _bad_sample(
        self,
        sp: Array,
        m: Array,
        rate: Any,
        ff: Array,
        has_prev: NDArray[np.bool_],
    ) -> NDArray[np.int8]:
        # PID._bad_sample per row: why the sample is bad (a code), or 0
        n = self._n
        reason = np.zeros(n, dtype=np.int8)

        def first(mask: Any, c: int) -> None:
            nonlocal reason
            reason = np.where((reason == 0) & mask, c, reason).astype(np.int8)

        first(~(np.isfinite(sp) & np.isfinite(m)), _C_INPUT)
        if rate is not None:
            first(~np.isfinite(np.broadcast_to(rate, (n,))), _C_RATE)
        first(~np.isfinite(ff), _C_FF)
        diffs: list[tuple[Array, int, Any]] = [(sp - m, _C_ERROR, True)]
        if rate is None:
            diffs.append((m - self._prev_meas, _C_STEP, has_prev))
        if self._DERR:
            diffs.append((sp - self._prev_sp, _C_STEP, has_prev))
        emap = self._emap
        if emap is None:
            for x, c, rows in diffs:
                first(~np.isfinite(x) & rows, c)
            return reason
        b = self._gains[3]
        if self._WEIGHT:
            diffs.append((b * sp - m, _C_ERROR, b != 1.0))
        for x, c, rows in diffs:
            try:
                y = np.asarray(emap(x), dtype=float)
            except Exception:
                first(np.broadcast_to(rows, (n,)), c)  # (every row: the map fails as a whole)
                continue
            code = np.where(np.isfinite(x), _C_MAP_VALUE, c)
            reason = np.where((reason == 0) & ~np.isfinite(y) & rows, code, reason).astype(np.int8)
        return reason

    def _mapped(self, x: Any) -> Array:
        # the error map on an array; a map that raises fails the whole sample
        assert self._emap is not None
        try:
            y = self._emap(x)
        except Exception as e:
            raise _MapFailedError from e
        return np.asarray(y, dtype=float)

    @staticmethod
    def _first(code: Any, mask: Any, c: int) -> Any:
        if code is None:
            return np.where(mask, c, 0).astype(np.int8)
        return np.where((code == 0) & mask, c, code).astype(np.int8)

    def _alpha_for(self, dt: Any) -> Any:
        # the filter's coefficient 1 - exp(-omega dt), kept while dt (a float) does not change
        omega = self._omega_c
        if type(dt) is float:
            if self._alpha_key != dt:
                self._alpha = (
                    -math.expm1(-omega * dt) if type(omega) is float else (-np.expm1(-omega * dt))
                )
                self._alpha_key = dt
            return self._alpha
        return -np.expm1(-omega * dt)

    def _all_fault(self, c: int) -> Array:
        # every row's sample is bad (a bad scalar dt, a failed error map)
        self._fault_count = self._fault_count + 1
        self._fault_code = np.full(self._n, c, dtype=np.int8)
        return self._last_output

    def __repr__(self) -> str:
        return f"BatchPID(n={self._n}, anti_windup={self._aw_name!r})"


class _MapFailedError(Exception):
    """The error map raised on the batch's arrays."""


def _validate_is_bool(value: object) -> bool:
    if isinstance(value, bool):
        return True
    return getattr(getattr(value, "dtype", None), "kind", None) == "b"
