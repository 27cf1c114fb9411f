"""The PID update law, written once and specialised per configuration.

CPython pays for every bytecode a feature executes, even when the feature is off: each disabled
option still costs a test on every update. So the law is written once, below, as an ordinary
Python function, :func:`_template`, whose options are guarded by flags (``if FILTER:``,
``if SLEW and (NOMINAL or CLAMPED):``, ``x if EMAP else y``). Run with the flags as variables it
is the general reference law (:func:`reference`). For a given configuration :func:`law_for`
replaces the flags by constants in its syntax tree, drops the branches that can no longer run
and compiles the rest (once per feature set, cached), so a PID pays only for the options it uses.

Flags (module-level names in capitals, the parameters of :func:`_template`): ``EMAP`` (an
error_map is set), ``WEIGHT`` (setpoint weight != 1), ``DERR`` (derivative on error), ``FILTER``
(derivative low-pass), ``SLEW`` (output slew limit), ``STALL`` (max_dt is set), ``NOMINAL`` or
``CLAMPED`` (the dt policy), ``AW`` (any anti-windup) and one of ``CLAMP``, ``COND``, ``BACK``,
``ILIM`` (integral limits), ``DEADBAND`` (a deadband on the error that P and I see), ``REVERSE``
(reverse action: the law of the negated setpoint and measurement), ``SCHED`` (a gain schedule: the
law takes a ``schedule_value``, which a law without it does not even have as a parameter),
``MANUAL`` (manual mode), ``HOLD`` (integrator hold), ``SEED`` (the
first sample sets the integral so that the command starts where it was asked to), and ``CALL``:
each configuration is compiled twice, as ``update(setpoint, measurement, dt, ...)`` and as
``__call__(measurement, dt, ...)``, which reads the stored setpoint (simple-pid's call form)
without the cost of a second Python call.

Rules the template keeps so that the specialisation is a plain substitution: a flag appears only
in a condition (an ``if``, a conditional expression, an ``except`` clause's type); without
``FILTER`` the raw derivative is the derivative state, so ``raw`` is renamed ``ds`` (and the
copy ``ds = ds`` dropped); the settings a law reads are unpacked from ``self._cfg`` in the order
of :data:`CFG_FIELDS`, and a specialised law unpacks only the ones it reads (a law with
``SCHED`` reads the gains ``kp``, ``ki``, ``kd``, ``b`` from ``self._gains`` instead, and
``tt_inv`` from ``self._tt_inv``, which a schedule value replaces in place at every tick:
``robustpid.pid.PID._scheduled``).

The feature a flag stands for is its name in lower case (``SLEW``: ``"slew"``). Which features
a controller uses, and the values of the settings its law reads, come from its settings record
(``robustpid.pid._Settings.features`` and ``law_settings``) and its modes (``MANUAL``,
``HOLD``, ``SEED``); :func:`install` binds them.
"""

from __future__ import annotations

import ast
import copy
import inspect
import linecache
import math
from bisect import bisect_right
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from robustpid.pid import PID

__all__ = [
    "CFG_FIELDS",
    "FLAGS",
    "Law",
    "install",
    "law_for",
    "plain_class",
    "reference",
]

#: Fault codes left in :attr:`PID.last_fault`.
FAULT_NONE = ""
FAULT_INPUT = "non-finite setpoint or measurement"
FAULT_RATE = "non-finite measurement_rate"
FAULT_FEEDFORWARD = "non-finite feedforward"
FAULT_DT = "dt not finite and > 0"
FAULT_ERROR = "error not finite (setpoint - measurement overflows)"
FAULT_STEP = "measurement (or setpoint) step since the last sample overflows"
FAULT_MAP = "error_map raised an exception or returned a non-number"
FAULT_MAP_VALUE = "error_map returned a non-finite value"
FAULT_OVERFLOW = "command overflows and has no finite bound on that side"
FAULT_CLOCK = "clock stepped back"
FAULT_APPLIED = "non-finite applied_output, or too far from the last command"
FAULT_SCHEDULE = "non-finite schedule_value (the last gains held)"
FAULT_SCHEDULE_RANGE = "schedule_value beyond the gain schedule's range (the last gains held)"

expm1 = math.expm1


def _template(
    KEY: frozenset[str],
    EMAP: bool,
    WEIGHT: bool,
    DERR: bool,
    FILTER: bool,
    SLEW: bool,
    STALL: bool,
    NOMINAL: bool,
    CLAMPED: bool,
    AW: bool,
    CLAMP: bool,
    COND: bool,
    BACK: bool,
    ILIM: bool,
    DEADBAND: bool,
    REVERSE: bool,
    SCHED: bool,
    MANUAL: bool,
    HOLD: bool,
    SEED: bool,
    CALL: bool,
) -> Callable[..., float]:
    # KEY: the feature set this law serves, first in _cfg (a closure cell: as fast as a local)
    def update(
        self: PID,
        setpoint: float,
        measurement: float,
        dt: float | None = None,
        measurement_rate: float | None = None,
        feedforward: float | None = None,
        schedule_value: float | None = None,
    ) -> float:
        if CALL:
            setpoint = self._setpoint
        # _cfg is None after new gains were published (PID.tunings), and another thread changing
        # a setting may leave this function and _cfg of different configurations for a moment
        # (an unpack of the wrong length, or another KEY): then re-seed, re-select and go on
        try:
            (
                key,
                kp,
                ki,
                kd,
                b,
                emap,
                omega,
                lo,
                hi,
                slew,
                i_min,
                i_max,
                ff,
                max_dt,
                nominal_dt,
                dt_min,
                dt_max,
                tt_inv,
                band,
            ) = self._cfg  # type: ignore[misc]
        except (TypeError, ValueError):
            key = None
        if key is not KEY:
            if (
                SCHED
                and schedule_value is not None
                and (schedule_value != self._scheduled_at or schedule_value.__class__ is not float)
            ):
                self._scheduled(schedule_value)  # (the gains at schedule_value, for the retune)
            self._retune()
            return self._law(
                setpoint,
                measurement,
                dt,
                measurement_rate=measurement_rate,
                feedforward=feedforward,
            )
        if SCHED:
            # a scheduled law reads its gains (and back-calculation's 1 / Tt, which depends on
            # them) from the controller, not from _cfg, which it does not unpack them from: new
            # gains at every tick cost no new settings tuple
            kp, ki, kd, b = self._gains
            if BACK:
                tt_inv = self._tt_inv
            # A schedule_value other than the last one: the gains the table gives there,
            # without a bump, exactly as PID._scheduled takes them (inlined here for the normal
            # case, a new float value inside the table at every tick). PID._scheduled itself
            # takes a value to convert, a bad one (the last gains held, a fault counted), gains
            # published by hand and not taken yet, and a setpoint weight that crosses 1
            # (another law), and the law runs again.
            if schedule_value is not None and (
                schedule_value != self._scheduled_at or schedule_value.__class__ is not float
            ):
                s_low, s_high, s_xs, s_segments, s_first, s_last = self._settings.schedule._table  # type: ignore[union-attr]
                if (
                    schedule_value.__class__ is not float
                    or not (s_low <= schedule_value <= s_high)
                    or self._target is not self._gains
                ):
                    self._scheduled(schedule_value)
                    return self._law(
                        setpoint,
                        measurement,
                        dt,
                        measurement_rate=measurement_rate,
                        feedforward=feedforward,
                    )
                # the lookup (GainSchedule.lookup: the same floats)
                if schedule_value <= s_xs[0]:
                    s_kp, s_ki, s_kd, s_b = s_first
                elif schedule_value >= s_xs[-1]:
                    s_kp, s_ki, s_kd, s_b = s_last
                else:
                    s_x0, s_width, s_kp, s_dkp, s_ki, s_dki, s_kd, s_dkd, s_b, s_db = s_segments[
                        bisect_right(s_xs, schedule_value) - 1
                    ]
                    s_w = (schedule_value - s_x0) / s_width
                    s_kp = s_kp + s_w * s_dkp
                    s_ki = s_ki + s_w * s_dki
                    s_kd = s_kd + s_w * s_dkd
                    if s_b is not None:
                        s_b = s_b + s_w * s_db
                if s_b is None:
                    s_b = b
                elif (s_b == 1.0) if WEIGHT else (s_b != 1.0):
                    self._scheduled(schedule_value)  # (another law)
                    return self._law(
                        setpoint,
                        measurement,
                        dt,
                        measurement_rate=measurement_rate,
                        feedforward=feedforward,
                    )
                s_new = (s_kp, s_ki, s_kd, s_b)
                if s_new != self._gains:
                    # the integral re-seeded exactly as the retune does (PID._reseed_for)
                    s_y = self._prev_meas
                    if s_y is not None and s_ki != 0.0:
                        s_integral = self._integral
                        s_sp = self._prev_sp
                        s_ds = self._d_state
                        s_e0 = b * s_sp - s_y
                        if WEIGHT or EMAP:
                            s_e1 = s_b * s_sp - s_y
                        else:
                            s_e1 = s_e0  # (b and s_b are 1: the same float)
                        if EMAP:
                            try:
                                s_e0 = emap(s_e0)
                                s_e1 = emap(s_e1)
                            except Exception:
                                s_e1 = math.nan  # no seed: the gain change takes the step
                        if DEADBAND:
                            if s_e0 > band:
                                s_e0 = s_e0 - band
                            elif s_e0 < -band:
                                s_e0 = s_e0 + band
                            else:
                                s_e0 = s_e0 - s_e0
                            if s_e1 > band:
                                s_e1 = s_e1 - band
                            elif s_e1 < -band:
                                s_e1 = s_e1 + band
                            else:
                                s_e1 = s_e1 - s_e1
                        s_sat = self._sat
                        if s_sat == 1 or s_sat == -1:
                            s_seeded = (hi if s_sat > 0 else lo) - (
                                s_kp * s_e1 + s_kd * s_ds + self._ff_used
                            )
                            if (s_seeded < s_integral) if s_sat > 0 else (s_seeded > s_integral):
                                s_seeded = s_integral
                        else:
                            s_seeded = s_integral + (kp * s_e0 - s_kp * s_e1 + (kd - s_kd) * s_ds)
                        if s_seeded - s_seeded == 0.0:
                            if ILIM:
                                if i_min > s_seeded:
                                    s_seeded = i_min
                                if i_max < s_seeded:
                                    s_seeded = i_max
                            self._integral = s_seeded
                    kp = s_kp
                    ki = s_ki
                    kd = s_kd
                    b = s_b
                    if BACK:
                        # (1 / Tt with these gains; a setting changed meanwhile by another
                        # thread: the next update re-selects the law, with these gains)
                        s_settings = self._settings
                        tt_inv = s_settings.tracking_inverse(kp, ki, kd)
                        self._gains = self._target = s_new
                        self._tt_inv = tt_inv
                        if self._settings is not s_settings:
                            self._cfg = None
                    else:
                        self._gains = self._target = s_new
                self._scheduled_at = schedule_value
        if dt is None:
            return self._clocked(setpoint, measurement, measurement_rate, feedforward)
        # a dt that is not a float is converted (an int, numpy's float32, which would otherwise
        # make every state float32 for good) or refused (a bool, a non-number) before the law;
        # dt not finite and > 0 is a bad sample (dt - dt is NaN for inf and NaN). No type test
        # for setpoint and measurement (each would cost ~15 ns an update): arithmetic on a
        # non-number fails into the except of the terms below.
        if dt.__class__ is not float:
            return self._coerced(setpoint, measurement, dt, measurement_rate, feedforward)
        if not (dt > 0.0 and dt - dt == 0.0):
            return self._bad_dt(dt)
        if feedforward is None:
            feedforward = ff
        elif not isinstance(feedforward, float):
            feedforward = self._number("feedforward", feedforward)
        prev_meas = self._prev_meas

        # a stalled loop (dt > max_dt) is handled apart, then the dt policy; the slew limit
        # always uses the measured dt
        if STALL and dt > max_dt:
            return self._stalled(setpoint, measurement, dt, measurement_rate, feedforward)
        if SLEW and (NOMINAL or CLAMPED):
            slew_dt = dt
        if NOMINAL:
            dt = nominal_dt
        if CLAMPED:
            if dt < dt_min:
                dt = dt_min
            elif dt > dt_max:
                dt = dt_max

        # proportional. Non-finite inputs are caught on the command they produce (x - x and
        # 0 * inf are NaN), except before a user's error_map, which may not accept them; an
        # error_map that raises (or returns what is not a number) makes the sample a fault
        try:
            if REVERSE:
                # reverse action: the law of the negated loop (the state keeps the negated
                # setpoint and measurement; the command, its limits and FF are as given)
                setpoint = -setpoint
                measurement = -measurement
            if EMAP:
                if setpoint - setpoint or measurement - measurement:
                    return self._fault(FAULT_INPUT)
                error = emap(setpoint - measurement)
            else:
                error = setpoint - measurement
            if DEADBAND:
                # what P and I see: the error shrunk by the band, continuous at its edges (a
                # NaN or infinite error stays so: x - x)
                if error > band:
                    error -= band
                elif error < -band:
                    error += band
                else:
                    error -= error
            if WEIGHT:
                if DEADBAND:
                    pe = emap(b * setpoint - measurement) if EMAP else b * setpoint - measurement
                    if pe > band:
                        pe -= band
                    elif pe < -band:
                        pe += band
                    else:
                        pe -= pe
                    p = kp * pe
                else:
                    p = kp * (
                        emap(b * setpoint - measurement) if EMAP else b * setpoint - measurement
                    )
                # (weighted, P does not carry the error: an error that is not finite is caught
                # here)
                if error - error:
                    bad = self._bad_sample(setpoint, measurement, measurement_rate, feedforward)
                    return self._fault(bad or FAULT_ERROR)
            else:
                p = kp * error

            # derivative of -measurement (or of the error), each change through error_map; with
            # no previous sample (the first one, or after a stall) the filtered derivative
            # restarts, from the measured rate if one is given, else from the state reset() left
            # (zero, or the rate given to reset); a stall zeroes it first
            if FILTER:
                ds = self._d_state
            if measurement_rate is not None:
                if not isinstance(measurement_rate, float):
                    measurement_rate = self._number("measurement_rate", measurement_rate)
                raw = measurement_rate if REVERSE else -measurement_rate
                if FILTER and prev_meas is None:
                    ds = raw
                if DERR and prev_meas is not None:
                    if EMAP:
                        raw += emap(setpoint - self._prev_sp) / dt
                    else:
                        raw += (setpoint - self._prev_sp) / dt
            elif prev_meas is None:
                raw = ds if FILTER else self._d_state
            elif EMAP and DERR:
                raw = emap(setpoint - self._prev_sp) - emap(measurement - prev_meas)
                raw /= dt
            elif EMAP:
                raw = -emap(measurement - prev_meas) / dt
            elif DERR:
                raw = ((setpoint - self._prev_sp) - (measurement - prev_meas)) / dt
            else:
                raw = (prev_meas - measurement) / dt
            if FILTER:
                if dt != self._alpha_dt:
                    self._alpha_dt = dt
                    self._alpha = -expm1(-omega * dt)
                ds += self._alpha * (raw - ds)
            else:
                ds = raw
            d = kd * ds
        except Exception if EMAP else TypeError:  # noqa: B030 (a class once the flag is folded)
            if EMAP:
                return self._map_failed(setpoint, measurement, measurement_rate, feedforward)
            self._check_numbers(setpoint, measurement, measurement_rate)
            raise

        # the bounds this step may reach: the output limits, tightened by the slew limit
        if SLEW:
            last_out = self._last_output
            step = slew * (slew_dt if NOMINAL or CLAMPED else dt)
            if last_out + step < hi:
                hi = last_out + step
            if last_out - step > lo:
                lo = last_out - step

        # integral, with anti-windup
        # (sat_dir: saturation reported from downstream, see set_saturation and track)
        rest = p + d + feedforward
        integral = self._integral
        # no integration across a stall, in manual mode or under the integrator hold
        if not (MANUAL or HOLD):
            if AW:
                di = ki * error * dt
                sat_dir = self._sat_dir
                if sat_dir and (di > 0.0 if sat_dir > 0 else di < 0.0):
                    di = 0.0
            else:
                integral += ki * error * dt
            if CLAMP:
                # grow only up to the headroom left by P + D + FF; never drive the integral
                if di > 0.0:
                    top = hi - rest
                    if integral + di <= top:
                        integral += di
                    elif top > integral:
                        integral = top
                elif di < 0.0:
                    bottom = lo - rest
                    if integral + di >= bottom:
                        integral += di
                    elif bottom < integral:
                        integral = bottom
            if COND:
                # no integration while the command is saturated in the direction of the step
                v = rest + integral
                if not ((di > 0.0 and v >= hi) or (di < 0.0 and v <= lo)):
                    integral += di
            if BACK:
                # back-calculation: track the applied command; the correction unwinds integral
                # of the saturating sign only, stops at zero, and never more than the whole gap
                # in one step (_gap: the applied command minus the unsaturated one, last step;
                # see track)
                corr = self._gap
                if corr:
                    gain = dt * tt_inv
                    corr *= gain if gain < 1.0 else 1.0
                if corr < 0.0:
                    floor = 0.0 if integral > 0.0 else integral
                    integral += corr
                    if integral < floor:
                        integral = floor
                elif corr > 0.0:
                    ceil = 0.0 if integral < 0.0 else integral
                    integral += corr
                    if integral > ceil:
                        integral = ceil
                integral += di
            if ILIM:
                if integral > i_max:
                    integral = i_max
                elif integral < i_min:
                    integral = i_min
        if SEED:
            integral = self._seeded_integral(rest)

        # the command; sat is +-1 at an output limit, +-2 at the slew limit
        unsat = rest + integral
        if unsat - unsat:  # NaN (non-zero, so true) for NaN and +-inf: a bad sample, or overflow
            return self._nonfinite(
                setpoint,
                measurement,
                measurement_rate,
                feedforward,
                error,
                ds,
                integral,
                unsat,
                lo,
                hi,
            )
        out: float = unsat
        sat = 0
        if out > hi:
            out = hi
            sat = (1 if hi == self._out_max else 2) if SLEW else 1
        elif out < lo:
            out = lo
            sat = (-1 if lo == self._out_min else -2) if SLEW else -1
        if MANUAL:
            # manual mode: the manual command, which the slew limit also reaches only at its rate
            out = self._manual_output
            if SLEW:
                if out > hi:
                    out = hi
                elif out < lo:
                    out = lo

        # commit: nothing above changed the state
        if AW and self._track_pending:
            self._end_track()
        self._integral = integral
        self._prev_meas = measurement
        self._prev_sp = setpoint
        self._d_state = ds
        self._ff_used = feedforward
        self._sat = sat
        if BACK:
            self._gap = out - unsat
        self._last_output = out
        if SEED and self._seed is not None:
            self._end_seed()
        return out

    return update


# ---------------------------------------------------------------------------- the feature set

#: The flags: the parameters of :func:`_template` after ``KEY``, in their order. The feature
#: each stands for is its name in lower case (``FILTER``: ``"filter"``); the settings record
#: (``robustpid.pid._Settings.features``) and the modes (``PID._features``) name the features
#: a controller uses.
FLAGS: tuple[str, ...] = tuple(inspect.signature(_template).parameters)[1:]


def _flags(feats: frozenset[str]) -> dict[str, bool]:
    return {flag: flag.lower() in feats for flag in FLAGS}


# ---------------------------------------------------------------------------- specialisation

_FILE = inspect.getsourcefile(_template) or __file__
_LINES, _FIRST = inspect.getsourcelines(_template)
_TREE: ast.FunctionDef = ast.parse("".join(_LINES)).body[0]  # type: ignore[assignment]
ast.increment_lineno(_TREE, _FIRST - 1)  # the lines of this file, for tracebacks
_UPDATE: ast.FunctionDef = next(n for n in _TREE.body if isinstance(n, ast.FunctionDef))


def _is_cfg_unpack(node: ast.stmt) -> bool:
    return (
        isinstance(node, ast.Assign)
        and isinstance(node.targets[0], ast.Tuple)
        and isinstance(node.value, ast.Attribute)
        and node.value.attr == "_cfg"
    )


def _cfg_unpack(tree: ast.AST) -> ast.Assign:
    return next(n for n in ast.walk(tree) if isinstance(n, ast.stmt) and _is_cfg_unpack(n))  # type: ignore[return-value]


#: Every setting ``update`` may read from the configuration tuple, in its order (after the
#: feature set itself); a specialised law unpacks only the ones it reads.
CFG_FIELDS: tuple[str, ...] = tuple(
    elt.id
    for elt in _cfg_unpack(_UPDATE).targets[0].elts[1:]  # type: ignore[attr-defined]
)


def _subtrees_with(tree: ast.AST, names: set[str], marked: ast.AST) -> set[int]:
    # the ids of the nodes of ``tree`` under which one of ``names`` is read or written, or which
    # hold ``marked``
    found: set[int] = set()

    def walk(node: ast.AST) -> bool:
        hit = node is marked or (isinstance(node, ast.Name) and node.id in names)
        for child in ast.iter_child_nodes(node):
            hit = walk(child) or hit
        if hit:
            found.add(id(node))
        return hit

    walk(tree)
    return found


_RENAMED = {"raw": "ds"}  # without FILTER, the raw derivative is the derivative state
# (and the settings unpack, which each law trims to the settings it reads)
_TOUCHED = _subtrees_with(_UPDATE, set(FLAGS) | set(_RENAMED), _cfg_unpack(_UPDATE))


def _fold(node: ast.AST, flags: dict[str, bool], rename: dict[str, str]) -> Any:
    # A copy of ``node`` with the flags replaced by constants, where an ``if`` (or conditional
    # expression) on a constant keeps only the branch that runs, statements after a return or
    # raise are dropped, and ``rename`` merges names (dropping the ``x = x`` that leaves). A
    # subtree without a flag or a renamed name is shared, not copied (it is never changed).
    if id(node) not in _TOUCHED:
        return node
    if isinstance(node, ast.Name):
        if node.id in flags:
            return ast.copy_location(ast.Constant(flags[node.id]), node)
        return ast.copy_location(ast.Name(rename.get(node.id, node.id), node.ctx), node)
    new = copy.copy(node)
    for field, value in ast.iter_fields(node):
        if isinstance(value, list):
            items: list[Any] = []
            for item in value:
                done = _fold(item, flags, rename) if isinstance(item, ast.AST) else item
                if isinstance(done, list):
                    items.extend(done)
                else:
                    items.append(done)
            if items and isinstance(items[0], ast.stmt):
                items = _live(items)
            setattr(new, field, items)
        elif isinstance(value, ast.AST):
            setattr(new, field, _fold(value, flags, rename))
    return _simplified(new)


def _constant(node: ast.AST) -> bool | None:
    return bool(node.value) if isinstance(node, ast.Constant) else None


def _simplified(node: ast.AST) -> Any:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        value = _constant(node.operand)
        return node if value is None else ast.copy_location(ast.Constant(not value), node)
    if isinstance(node, ast.BoolOp):
        # (flags stand only in conditions, where a kept operand's truth is what counts)
        absorbing = isinstance(node.op, ast.Or)  # True absorbs an "or", False an "and"
        kept = []
        for operand in node.values:
            value = _constant(operand)
            if value is None:
                kept.append(operand)
            elif value is absorbing:
                return ast.copy_location(ast.Constant(absorbing), node)
        if not kept:
            return ast.copy_location(ast.Constant(not absorbing), node)
        if len(kept) == 1:
            return kept[0]
        node.values = kept
        return node
    if isinstance(node, ast.If | ast.IfExp):
        value = _constant(node.test)
        if value is not None:
            return node.body if value else node.orelse
        if isinstance(node, ast.If) and not node.body:
            node.body = [ast.copy_location(ast.Pass(), node)]
    return node


def _live(stmts: list[ast.stmt]) -> list[ast.stmt]:
    # the statements that can run and do something
    kept = []
    for stmt in stmts:
        if (
            isinstance(stmt, ast.Assign)
            and len(stmt.targets) == 1
            and isinstance(stmt.targets[0], ast.Name)
            and isinstance(stmt.value, ast.Name)
            and stmt.targets[0].id == stmt.value.id
        ):
            continue  # x = x, left by a rename
        kept.append(stmt)
        if isinstance(stmt, ast.Return | ast.Raise):
            break  # the rest cannot run
    return kept


# the settings a scheduled law reads from the controller (PID._gains, PID._tt_inv)
_LIVE_GAINS = ("kp", "ki", "kd", "b", "tt_inv")


def _specialised_tree(feats: frozenset[str]) -> tuple[ast.FunctionDef, tuple[str, ...]]:
    # The law's function definition for ``feats`` and the settings it unpacks.
    flags = _flags(feats)
    rename = {} if flags["FILTER"] else _RENAMED
    tree: ast.FunctionDef = _fold(_UPDATE, flags, rename)
    args = copy.copy(tree.args)
    args.args = [ast.arg(a.arg) for a in args.args]  # without annotations
    if flags["CALL"]:
        del args.args[1]  # the call form reads the stored setpoint instead
    if not flags["SCHED"]:
        # without a schedule the law has no schedule_value (the last parameter): not even its
        # default costs an update anything
        assert args.args[-1].arg == "schedule_value"
        del args.args[-1]
        args.defaults = args.defaults[:-1]
    tree.args = args
    tree.returns = None
    # unpack only the settings that are read
    read = {
        n.id
        for n in ast.walk(tree)
        if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load) and n.id in CFG_FIELDS
    }
    if flags["SCHED"]:
        read -= set(_LIVE_GAINS)
    fields = tuple(f for f in CFG_FIELDS if f in read)
    unpack = _cfg_unpack(tree)
    target = unpack.targets[0]
    assert isinstance(target, ast.Tuple)
    names = [e for e in target.elts if e.id == "key" or e.id in read]  # type: ignore[attr-defined]
    _replace(
        tree,
        unpack,
        ast.copy_location(
            ast.Assign([ast.copy_location(ast.Tuple(names, ast.Store()), target)], unpack.value),
            unpack,
        ),
    )
    return tree, fields


def _replace(tree: ast.AST, old: ast.stmt, new: ast.stmt) -> None:
    # replace the statement ``old`` by ``new`` in a tree whose path to ``old`` was copied
    for node in ast.walk(tree):
        for field in ("body", "orelse", "finalbody"):
            stmts = getattr(node, field, None)
            if isinstance(stmts, list) and old in stmts:
                stmts[stmts.index(old)] = new
                return
    raise AssertionError("the settings unpack is not in the law")  # pragma: no cover


def _source(feats: frozenset[str]) -> tuple[str, tuple[str, ...]]:
    """The specialised law for ``feats`` as source text, and the settings it unpacks."""
    tree, fields = _specialised_tree(feats)
    return ast.unparse(tree), fields


class Law(NamedTuple):
    """The law for one feature set.

    Attributes
    ----------
    update : callable
        ``update(self, setpoint, measurement, dt=None, measurement_rate=None, feedforward=None)``.
    call : callable
        The same law in the call form ``(self, measurement, dt=None, ...)``.
    key : frozenset of str
        The feature set; ``self._cfg`` must start with it (the law checks it is its own).
    fields : tuple of str
        The names (from :data:`CFG_FIELDS`) of the settings that follow it in ``self._cfg``.
    """

    update: Callable[..., float]
    call: Callable[..., float]
    key: frozenset[str]
    fields: tuple[str, ...]


_cache: dict[frozenset[str], Law] = {}
_source_lines = None


def _compiled(feats: frozenset[str], key: frozenset[str]) -> Callable[..., float]:
    global _source_lines
    tree, _ = _specialised_tree(feats)
    factory = ast.FunctionDef(
        name="_make",
        args=ast.arguments(
            posonlyargs=[],
            args=[ast.arg("KEY")],
            kwonlyargs=[],
            kw_defaults=[],
            defaults=[],
        ),
        body=[tree, ast.Return(ast.Name("update", ast.Load()))],
        decorator_list=[],
        returns=None,
    )
    ast.copy_location(factory, _TREE)
    module = ast.fix_missing_locations(ast.Module(body=[factory], type_ignores=[]))
    label = "call" if "call" in feats else "update"
    filename = f"<robustpid.PID.{label}[{','.join(sorted(key)) or 'plain'}]>"
    namespace = dict(globals())
    exec(compile(module, filename, "exec", dont_inherit=True), namespace)
    fn: Callable[..., float] = namespace["_make"](key)
    # tracebacks show the template's lines (the specialised code keeps their numbers)
    if _source_lines is None:
        _source_lines = linecache.getlines(_FILE)
    linecache.cache[filename] = (0, None, _source_lines, filename)
    return fn


def law_for(feats: frozenset[str]) -> Law:
    """Return the law compiled for the feature set ``feats`` (once per feature set).

    Parameters
    ----------
    feats : frozenset of str
        A feature set, as ``PID._features`` returns it (the flags' names in lower case).
    """
    law = _cache.get(feats)
    if law is None:
        fields = _specialised_tree(feats)[1]
        law = Law(_compiled(feats, feats), _compiled(feats | {"call"}, feats), feats, fields)
        _cache[feats] = law
    return law


def reference(feats: frozenset[str]) -> Law:
    """Return the general law for ``feats``: the template run with its flags as variables.

    It computes exactly what the specialised law does (but slower); it unpacks every setting
    of :data:`CFG_FIELDS`.

    Parameters
    ----------
    feats : frozenset of str
        A feature set, as ``PID._features`` returns it (the flags' names in lower case).
    """
    flags = _flags(feats)
    flags["CALL"] = False
    update = _template(feats, **flags)
    flags["CALL"] = True
    general_call = _template(feats, **flags)

    def call(self: PID, measurement: float, *args: Any, **kwargs: Any) -> float:
        return general_call(self, 0.0, measurement, *args, **kwargs)

    return Law(update, call, feats, CFG_FIELDS)


# ---------------------------------------------------------------------------- binding


_classes: dict[tuple[type, frozenset[str]], type] = {}


def plain_class(cls: type) -> type:
    """Return the class a specialised class was made from (``cls`` itself if it is not one).

    Parameters
    ----------
    cls : type
        ``type(pid)`` of a controller.
    """
    return cls.__dict__.get("_robustpid_base", cls)  # type: ignore[no-any-return]


def _specialised_class(base: type, law: Law) -> type:
    # A subclass of ``base`` whose update (and __call__) is ``law``. Where ``base`` overrides
    # update or __call__ itself, those stay, and the law is reached through PID.update
    # (super().update) as ``_law``.
    from robustpid.pid import PID

    namespace: dict[str, Any] = {
        "__slots__": (),
        "__module__": base.__module__,
        "__qualname__": base.__qualname__,
        "__doc__": base.__doc__,
        "_robustpid_base": base,
        "_law": law.update,
    }
    if base.update is PID.update:  # type: ignore[attr-defined]
        update = law.update
        update.__doc__ = PID.update.__doc__
        update.__qualname__ = f"{base.__qualname__}.update"
        namespace["update"] = update
        if base.__call__ is PID.__call__:
            call = law.call
            call.__doc__ = PID.__call__.__doc__
            call.__qualname__ = f"{base.__qualname__}.__call__"
            call.__name__ = "__call__"
            namespace["__call__"] = call
    return type(base.__name__, (base,), namespace)


def install(
    pid: PID,
    feats: frozenset[str],
    settings: dict[str, Any],
    gains: tuple[float, float, float, float] | None = None,
) -> None:
    """Make ``pid`` run the law compiled for ``feats``, with ``settings``: the one entry point.

    The law is bound by giving ``pid`` a subclass of its class (made once per class and
    feature set) whose ``update`` and ``__call__`` are the law, and ``pid._cfg`` the tuple of
    the settings that law reads. Safe while another thread runs an update: the settings are
    invalidated first, so that an update meanwhile waits for them (re-selects) rather than
    unpacking a tuple of another shape, and new gains published meanwhile stay pending.

    Parameters
    ----------
    pid : PID
        The controller.
    feats : frozenset of str
        Its feature set (``PID._features``).
    settings : dict
        Every name of :data:`CFG_FIELDS` and its value.
    gains : (kp, ki, kd, setpoint_weight) or None
        The gains ``settings`` were computed with (``pid._gains`` then): if ``pid._gains`` is
        another object by the end (a gain schedule replaced them meanwhile, from another
        thread), the settings are invalidated, so that the next update installs them again.
        ``None``: not checked.
    """
    law = law_for(feats)
    base = plain_class(type(pid))
    cls = _classes.get((base, feats))
    if cls is None:
        cls = _classes[base, feats] = _specialised_class(base, law)
    pid._cfg = None
    if type(pid) is not cls:
        pid.__class__ = cls
    pid._tt_inv = settings["tt_inv"]  # (read by a scheduled law, see PID._scheduled)
    pid._cfg = (law.key, *(settings[f] for f in law.fields))
    if pid._target is not pid._gains or (gains is not None and pid._gains is not gains):
        pid._cfg = None  # gains published meanwhile by another thread: retune next update
