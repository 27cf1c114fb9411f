"""The bad-input sweep: every public constructor and CLI option against bad values.

For each parameter the table below states its contract (a finite number > 0, a flag, a pair of
limits, ...). Every value of the sweep (non-finite, negative, zero, huge, the wrong type) is then
either refused with a ``TypeError``/``ValueError`` naming the parameter, or allowed by that
contract, in which case the object built with it must work: a few steps give finite outputs. A
value that is accepted but not allowed by the contract is a silent accept and fails the test.

The CLI half walks every option of every sub-command of the real parser, so an option added
without a checked type fails here until its contract is written down.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

np = pytest.importorskip("numpy")

# ----------------------------------------------------------------------------- the values

NAN, INF = math.nan, math.inf


class _Opaque:
    def __repr__(self) -> str:
        return "<opaque>"


HUGE = 1e308
NUMBER_VALUES: tuple[object, ...] = (
    NAN,
    INF,
    -INF,
    -1.0,
    0.0,
    1e308,
    True,
    np.bool_(True),
    "1",
    1 + 0j,
    [1.0],
    None,
    _Opaque(),
)
INT_VALUES: tuple[object, ...] = (-1, 0, 10**18, 2.5, True, np.bool_(False), "3", None, NAN)
FLAG_VALUES: tuple[object, ...] = ("no", 0, 1, None, 1.0, "False", [True])
LIMIT_VALUES: tuple[object, ...] = (
    (NAN, 1.0),
    (1.0, NAN),
    (1.0, -1.0),
    (INF, INF),
    (-INF, -INF),
    "ab",
    5.0,
    (1.0, 2.0, 3.0),
    (True, 2.0),
    ("0", "1"),
)


def _is_real(v: object) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(
        v, (bool, np.bool_)
    )


# contracts: a predicate saying which of the values the parameter legitimately accepts
Allowed = Callable[[object], bool]


def finite(v: object) -> bool:
    return _is_real(v) and math.isfinite(float(v))  # type: ignore[arg-type]


def positive(v: object) -> bool:
    return finite(v) and float(v) > 0.0  # type: ignore[arg-type]


def nonnegative(v: object) -> bool:
    return finite(v) and float(v) >= 0.0  # type: ignore[arg-type]


def optional(inner: Allowed) -> Allowed:
    return lambda v: v is None or inner(v)


def at_most(bound: float, inner: Allowed = positive) -> Allowed:
    return lambda v: inner(v) and float(v) <= bound  # type: ignore[arg-type]


def fraction(v: object) -> bool:  # (0, 1]
    return finite(v) and 0.0 < float(v) <= 1.0  # type: ignore[arg-type]


def pos_int(v: object) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v >= 1


def nonneg_int(v: object) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v >= 0


def never(v: object) -> bool:
    return False


@dataclass(frozen=True)
class Param:
    """One parameter of one entry point and its contract."""

    name: str
    allowed: Allowed
    values: tuple[object, ...] = NUMBER_VALUES


@dataclass(frozen=True)
class Entry:
    """A public constructor (or function), its valid arguments and a smoke run."""

    label: str
    build: Callable[..., Any]
    base: dict[str, Any]
    params: tuple[Param, ...]
    smoke: Callable[[Any], list[float]] | None = None


def _bad(v: object) -> str:
    return repr(v)


def _finite_list(values: list[float]) -> list[float]:
    return [float(v) for v in values]


# ----------------------------------------------------------------------------- smoke runs


def _smoke_filter(f: Any) -> list[float]:
    return [f.apply(x, 0.001) for x in (0.0, 1.0, -1.0, 1e300, -1e300, 0.5)]


def _smoke_plant_params(kind: type) -> Callable[[Any], list[float]]:
    # 10 ms free of the plant with these parameters, through the simulator: finite rows, or
    # (absurd but finite parameters, e.g. a 1e308 m pendulum) a SimulationDivergedError that
    # names the time and the state, never a NaN row or a bare OverflowError
    from robustpid.sim import SimulationDivergedError, Simulator

    def smoke(params: Any) -> list[float]:
        try:
            result = Simulator(kind(params), [], physics_hz=1000.0).run(0.01)
        except SimulationDivergedError as exc:
            assert "t =" in str(exc), exc
            return []
        return [float(v) for v in result.x.ravel()]

    return smoke


def _smoke_pid(pid: Any) -> list[float]:
    # finite samples, huge ones included, and a retune and a mode change: finite commands
    out = [pid.update(1.0, m, 0.01) for m in (0.0, 0.5, 1e300, -1e300, 2.0)]
    pid.tunings = (2.0, 1.0, 0.0)
    pid.set_auto_mode(False, last_output=0.3)
    pid.set_auto_mode(True)
    out += [pid.update(1.0, m, 0.01) for m in (0.9, 1.0)] + [pid(0.5, 0.01)]
    return out


_PID_PARAMS = (
    Param("kp", nonnegative),
    Param("ki", nonnegative),
    Param("kd", nonnegative),
    Param("setpoint", finite),
    Param("setpoint_weight", finite),
    Param("feedforward", finite),
    Param("derivative_cutoff_hz", optional(positive)),
    Param("output_rate_limit", optional(positive)),
    Param("tracking_time", optional(positive)),
    Param("max_dt", optional(positive)),
    Param("starting_output", optional(finite)),
    Param("output_limits", never, LIMIT_VALUES),
    Param("integral_limits", never, LIMIT_VALUES),
    Param("anti_windup", never, ("clip", "", 1, None, True)),
    Param("derivative_on", never, ("setpoint", 0, None)),
    Param("dt_policy", never, ("fixed", None, 2)),
    Param("error_map", never, (lambda a, b: a, 5, "wrap", lambda: 0.0)),
    Param("deadband", nonnegative),
    Param("direction", never, ("forward", "", 1, None, True)),
    Param("schedule", never, (5, "table", {0.0: 1.0}, (1.0, 2.0))),
    Param("clock", never, (5, None, "monotonic")),
)


def _smoke_actuator(a: Any) -> list[float]:
    return [a.apply(c, 0.001) for c in (0.0, 1.0, -5.0, 1e300)] if hasattr(a, "apply") else []


def _entries() -> list[Entry]:
    from robustpid import PID, Level, LowPass, Notch, SlewLimiter
    from robustpid.controllers import AttitudeControl, Mixer, PositionControl, RateControl
    from robustpid.plants import (
        Altitude,
        AltitudeParams,
        CartPole,
        CartPoleParams,
        DCMotor,
        DCMotorParams,
        Pendulum,
        PendulumParams,
        PlanarQuadrotor,
        PlanarQuadrotorParams,
        Quadrotor,
        QuadrotorParams,
    )
    from robustpid.sim import Actuator, Gust, Hold, RandomKicks, Sensor, StepDisturbance

    entries = [
        Entry("PID", PID, {"kp": 1.0}, _PID_PARAMS, _smoke_pid),
        Entry(
            "PID with limits",
            lambda **kw: PID(1.0, 0.5, 0.1, output_limits=(-2.0, 2.0), **kw),
            {},
            tuple(p for p in _PID_PARAMS[3:] if p.name != "output_limits"),
            _smoke_pid,
        ),
        Entry(
            "LowPass",
            LowPass,
            {"cutoff_hz": 10.0},
            (Param("cutoff_hz", positive), Param("initial", optional(finite))),
            _smoke_filter,
        ),
        Entry(
            "Notch",
            Notch,
            {"center_hz": 50.0, "bandwidth_hz": 10.0},
            (Param("center_hz", positive), Param("bandwidth_hz", at_most(99.0))),
            _smoke_filter,
        ),
        Entry(
            "SlewLimiter",
            SlewLimiter,
            {"rate_limit": 5.0},
            (Param("rate_limit", positive), Param("initial", optional(finite))),
            _smoke_filter,
        ),
        Entry(
            "Level",
            lambda **kw: Level("outer", _pid(), **kw),
            {"rate_hz": 100.0},
            (
                Param("rate_hz", positive),
                Param("reverse", lambda v: isinstance(v, bool), FLAG_VALUES),
            ),
        ),
        Entry(
            "Actuator",
            Actuator,
            {},
            (
                Param("lag_s", optional(nonnegative)),
                Param("rate_limit", optional(positive)),
                Param("dead_zone", nonnegative),
                Param("limits", lambda v: False, LIMIT_VALUES),
            ),
        ),
        Entry(
            "Sensor",
            Sensor,
            {},
            (
                Param("noise_std", nonnegative),
                Param("bias", finite),
                Param("resolution", optional(positive)),
                Param("delay_samples", nonneg_int, INT_VALUES),
                Param("rate_hz", optional(positive)),
            ),
        ),
        Entry(
            "StepDisturbance",
            StepDisturbance,
            {"channel": "torque", "value": 1.0},
            (Param("value", finite), Param("start", nonnegative)),
        ),
        Entry(
            "Gust",
            Gust,
            {"channel": "torque", "sigma": 1.0, "tau": 0.5},
            (Param("sigma", nonnegative), Param("tau", positive), Param("gain", finite)),
        ),
        Entry(
            "Hold",
            Hold,
            {"state": "angle", "value": 0.2, "start": 1.0, "duration": 2.0},
            (
                Param("value", finite),
                Param("start", nonnegative),
                Param("duration", lambda v: positive(v) or v == INF),
            ),
        ),
        Entry(
            "RandomKicks",
            RandomKicks,
            {"state": "rate", "magnitude": (1.0, 2.0), "interval": (3.0, 5.0)},
            (Param("start", nonnegative), Param("interval", lambda v: False, LIMIT_VALUES)),
        ),
        Entry(
            "PositionControl",
            PositionControl,
            {},
            (
                Param("mass", positive),
                Param("position_gain_xy", nonnegative),
                Param("max_velocity_xy", positive),
                Param("max_tilt", at_most(1.5)),
            ),
        ),
        Entry(
            "AttitudeControl",
            AttitudeControl,
            {},
            (Param("yaw_weight", at_most(1.0)),),
        ),
        Entry("RateControl", RateControl, {}, (Param("derivative_cutoff_hz", optional(positive)),)),
        Entry(
            "Mixer",
            Mixer,
            {},
            (
                Param("yaw_margin", at_most(1.0, nonnegative)),
                Param("airmode", lambda v: isinstance(v, bool), FLAG_VALUES),
            ),
        ),
    ]
    entries += _more_entries()
    plants = (
        (AltitudeParams, Altitude),
        (CartPoleParams, CartPole),
        (DCMotorParams, DCMotor),
        (PendulumParams, Pendulum),
        (PlanarQuadrotorParams, PlanarQuadrotor),
        (QuadrotorParams, Quadrotor),
    )
    for params, plant in plants:
        fields = []
        for name, default in ((f, getattr(params(), f)) for f in params.__dataclass_fields__):
            fields.append(Param(name, _plant_rule(params.__name__, name, default)))
        entries.append(
            Entry(params.__name__, params, {}, tuple(fields), _smoke_plant_params(plant))
        )
    return entries


def _more_entries() -> list[Entry]:
    from robustpid import PID
    from robustpid.controllers import LQRController, QuadrotorCascade, rate_gains
    from robustpid.plants import Pendulum
    from robustpid.realtime import LoopRunner, NaiveLoop, RealtimeProfile, TickLog
    from robustpid.sim import PIDLoop, Simulator

    def step(dt: float) -> None:
        pass

    def pid_loop(**kw: Any) -> Any:
        return PIDLoop(PID(1.0), "theta", "torque", **kw)

    def simulator(**kw: Any) -> Any:
        return Simulator(Pendulum(), [PIDLoop(PID(1.0), "theta", "torque", rate_hz=100.0)], **kw)

    def sim_smoke(sim: Any) -> list[float]:
        try:
            result = sim.run(0.05)
        except ValueError as exc:  # a run too long to finish (1e308 Hz) is refused, by rate
            assert "Hz" in str(exc), exc
            return []
        return [float(v) for v in result.x.ravel()]

    def divides(rate: float) -> Allowed:  # a controller rate must divide the physics rate
        return lambda v: positive(v) and float(v) <= rate and (rate / float(v)).is_integer()  # type: ignore[arg-type]

    counts = INT_VALUES
    return [
        Entry("PIDLoop", pid_loop, {}, (Param("rate_hz", positive),)),
        Entry(
            "Simulator",
            simulator,
            {},
            (
                Param("physics_hz", lambda v: positive(v) and (float(v) / 100.0).is_integer()),  # type: ignore[arg-type]
                Param("seed", nonneg_int, counts),
                Param("record_hz", optional(divides(1000.0))),
            ),
            sim_smoke,
        ),
        Entry(
            "QuadrotorCascade",
            QuadrotorCascade,
            {},
            (
                Param("rate_hz", divides(1000.0)),
                Param("attitude_hz", divides(1000.0)),
                Param("position_hz", divides(250.0)),
            ),
        ),
        Entry(
            "LQRController",
            lambda **kw: LQRController(
                kw.pop("gains", (-20.0, -1.0, -50.0)), kw.pop("limit", 1.0), lambda t: 0.0, **kw
            ),
            {},
            (Param("limit", positive), Param("rate_hz", positive)),
        ),
        Entry(
            "rate_gains",
            rate_gains,
            {"inertia": 1.66e-5, "motor_tau": 0.03, "bandwidth": 70.0},
            (Param("inertia", positive), Param("zeta", positive)),
        ),
        Entry(
            "LoopRunner",
            lambda **kw: LoopRunner(rate_hz=kw.pop("rate_hz", 100.0), step=step, **kw),
            {},
            (
                Param("rate_hz", positive),
                Param("watchdog_periods", optional(positive)),
                Param("gc_collect_every", lambda v: v is None or pos_int(v), counts),
                Param("gc_generation", lambda v: nonneg_int(v) and v <= 2, counts),  # type: ignore[operator]
                Param("record_ticks", lambda v: pos_int(v) and 2 <= v <= 10**8, counts),  # type: ignore[operator]
                Param("stall_s", positive),
                Param("handle_signals", lambda v: isinstance(v, bool), FLAG_VALUES),
            ),
        ),
        Entry(
            "NaiveLoop",
            lambda **kw: NaiveLoop(kw.pop("rate_hz", 100.0), step, **kw),
            {},
            (Param("rate_hz", positive), Param("stall_s", positive)),
        ),
        Entry(
            "RealtimeProfile",
            RealtimeProfile,
            {},
            (
                Param("spin_s", nonnegative),
                Param("timer_slack_ns", lambda v: v is None or pos_int(v), counts),
                Param("fifo_priority", lambda v: v is None or (pos_int(v) and v <= 99), counts),  # type: ignore[operator]
                Param("rephase_after", optional(lambda v: finite(v) and 0.0 < float(v) < 1.0)),  # type: ignore[arg-type]
                Param("pause_gc", lambda v: isinstance(v, bool), FLAG_VALUES),
            ),
        ),
        Entry("TickLog", TickLog, {}, (Param("capacity", pos_int, (-1, 0, 2.5, True, "3", None)),)),
    ]


_NONNEGATIVE_FIELDS = {
    "gravity",
    "drag",
    "motor_tau",
    "cart_friction",
    "friction",
    "load_inertia",
    "drag_xy",
    "drag_z",
}


def _plant_rule(params: str, field: str, default: object) -> Allowed:
    if field in _NONNEGATIVE_FIELDS:
        return nonnegative
    if field == "inductance":
        return optional(positive)
    if field == "efficiency":
        return fraction
    if field == "battery_sag":  # a share of the thrust lost: [0, 1)
        return lambda v: nonnegative(v) and float(v) < 1.0  # type: ignore[arg-type]
    if params == "QuadrotorParams" and field in ("ixx", "iyy", "izz"):
        # a rigid body: each principal inertia is at most the sum of the other two
        return at_most(2.0 * float(default), positive)  # type: ignore[arg-type]
    return positive


def _pid() -> Any:
    from robustpid import PID

    return PID(1.0, 0.5, 0.01, output_limits=(-1.0, 1.0))


def _cases() -> list[tuple[Entry, Param, object]]:
    return [(e, p, v) for e in _entries() for p in e.params for v in p.values]


CASES = _cases()
COUNTS = {"refused": 0, "accepted": 0}


@pytest.mark.parametrize(
    ("entry", "param", "value"),
    CASES,
    ids=[f"{e.label}-{p.name}-{_bad(v)}" for e, p, v in CASES],
)
def test_every_constructor_refuses_or_honours_each_bad_value(
    entry: Entry, param: Param, value: object
) -> None:
    kwargs = {**entry.base, param.name: value}
    if value == HUGE and param.allowed(value):
        # finite but absurd (a 1e308 m pendulum): refused by name, or honoured below
        try:
            entry.build(**kwargs)
        except (TypeError, ValueError) as exc:
            assert param.name in str(exc), f"the message does not name {param.name}: {exc}"
            return
    if param.allowed(value):
        obj = entry.build(**kwargs)  # an allowed value is accepted...
        if entry.smoke is not None:  # ...and the object then works: finite outputs
            outputs = entry.smoke(obj)
            assert all(math.isfinite(v) for v in outputs), outputs
        return
    with pytest.raises((TypeError, ValueError)) as info:
        entry.build(**kwargs)
    assert param.name in str(info.value), f"the message does not name {param.name}: {info.value}"


# ----------------------------------------------------------------------------- the CLI

#: options whose value may be 0 (every other numeric option refuses it)
ZERO_ALLOWED = {
    ("demo", "--held"),  # free take-off
    ("sim", "--seed"),
    ("tune", "--seed"),
    ("sweep", "--seed"),
    ("bench", "--ceiling-episodes"),  # 0 skips the push ceiling
    ("loop-check", "--pin"),  # CPU 0
    ("loop-check", "--spin-us"),  # no spin
    ("tune", "--port"),  # a free port
}
#: positional arguments that take free text, checked by the command against its list
FREE_TEXT = {
    ("sim", "plant"),
    # a log and its columns: any path or CSV header; checked when read (one line, exit 2)
    ("analyze", "log"),
    ("analyze", "--time"),
    ("analyze", "--setpoint"),
    ("analyze", "--measurement"),
    ("analyze", "--command"),
    ("tune", "--log"),
    ("tune", "--time"),
    ("tune", "--setpoint"),
    ("tune", "--measurement"),
    ("tune", "--command"),
    ("tune", "--host"),
    ("tune", "--fopdt"),
}
NUMBER_TEXTS = ("-1", "0", "nan", "inf", "-inf", "1e308", "1e400", "abc", "")


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    from robustpid.cli import build_parser

    parser = build_parser()
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _prefix(command: str, parser: argparse.ArgumentParser, but: str) -> list[str]:
    # the command and a valid value for each required positional argument but ``but``
    argv = [command]
    for action in parser._actions:
        if not action.option_strings and action.required and action.dest != but:
            argv.append(next(iter(action.choices or ())))
    return argv


def _option_cases() -> list[tuple[str, str, str, bool]]:
    cases = []
    for command, parser in _subparsers().items():
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._StoreTrueAction)):
                continue
            name = action.option_strings[-1] if action.option_strings else action.dest
            kind = getattr(action.type, "__name__", None)
            if kind in ("number", "integer"):
                for text in NUMBER_TEXTS:
                    ok = text == "0" and (command, name) in ZERO_ALLOWED
                    cases.append((command, name, text, ok))
            elif kind in ("output_file", "output_dir", "image_file"):
                cases.append((command, name, "no-such-folder/deeper/x.json", kind == "output_dir"))
                cases.append((command, name, ".", kind == "output_dir"))
            elif action.choices is not None:
                cases.append((command, name, "no-such-choice", False))
            else:
                assert (command, name) in FREE_TEXT, (
                    f"robustpid {command} {name}: an option without a checked type"
                )
    return cases


OPTION_CASES = _option_cases()


@pytest.mark.parametrize(
    ("command", "option", "text", "allowed"),
    OPTION_CASES,
    ids=[f"{c} {o} {t!r}" for c, o, t, _ in OPTION_CASES],
)
def test_every_cli_option_refuses_a_bad_value_in_one_line_before_any_work(
    command: str,
    option: str,
    text: str,
    allowed: bool,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)  # relative paths land here: nothing may be written
    parser = _subparsers()[command]
    argv = _prefix(command, parser, but=option)
    argv.append(f"{option}={text}" if option.startswith("-") else text)  # "=": "-1" is a value
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            parser.parse_args(argv[1:])
            status = 0
        except SystemExit as exc:
            status = int(exc.code or 0)
    if allowed:
        assert status == 0, err.getvalue()
        return
    lines = err.getvalue().strip().splitlines()
    assert status == 2 and len(lines) == 1, err.getvalue()
    assert option.lstrip("-") in lines[0] and "Traceback" not in lines[0]
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_the_sweep_covers_every_option_of_every_command() -> None:
    covered = {(c, o) for c, o, _, _ in OPTION_CASES}
    for command, parser in _subparsers().items():
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._StoreTrueAction)):
                continue
            name = action.option_strings[-1] if action.option_strings else action.dest
            assert (command, name) in covered or (command, name) in FREE_TEXT
    assert {c for c, _ in covered} >= {"demo", "sim", "bench", "tune", "loop-check"}
