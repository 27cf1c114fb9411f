"""BatchPID against N scalar PIDs: the same floats, row by row, through every option and fault.

Each example draws a batch configuration (every numeric setting a scalar or an array of n,
the strategies shared) and a stream of calls (updates with clean and dirty inputs, bad dt,
stalls, mode changes, holds, saturation and tracking reports, retunes, setting changes,
resets), runs it on a :class:`BatchPID` and on one :class:`robustpid.PID` per row, and checks
after every call that each row's command, counters, last fault, integral, saturation and
components are equal: bit for bit (``==``; NaN nowhere), except through the derivative low-pass,
whose coefficient is numpy's ``expm1`` against ``math.expm1`` (1e-12 relative there, exact where
the platform's two agree).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robustpid import PID, wrap_angle
from robustpid.batch import BatchPID

RTOL = 1e-12

moderate = st.floats(min_value=-3.0, max_value=3.0)
dirty = st.one_of(
    moderate,
    moderate,
    moderate,
    st.just(math.nan),
    st.just(math.inf),
    st.just(-math.inf),
    st.just(1e308),
    st.just(-1e308),
)
dt_clean = st.floats(min_value=1e-4, max_value=0.05)
dt_dirty = st.one_of(
    dt_clean, dt_clean, st.just(0.0), st.just(-0.01), st.just(math.nan), st.just(math.inf)
)


@st.composite
def column(draw: st.DrawFn, n: int, values: st.SearchStrategy[float]) -> Any:
    # a scalar (shared by every row) or an array of n
    if draw(st.booleans()):
        return draw(values)
    return np.array([draw(values) for _ in range(n)])


@st.composite
def batch_configs(draw: st.DrawFn) -> dict[str, Any]:
    n = draw(st.integers(min_value=1, max_value=5))
    gain = st.floats(min_value=0.0, max_value=20.0)
    cfg: dict[str, Any] = {
        "n": n,
        "kp": draw(column(n, gain)),
        "ki": draw(column(n, gain)),
        "kd": draw(column(n, st.floats(min_value=0.0, max_value=1.0))),
        "anti_windup": draw(st.sampled_from(["none", "clamp", "conditional", "back_calculation"])),
        "derivative_on": draw(st.sampled_from(["measurement", "error"])),
        "setpoint_weight": draw(column(n, st.sampled_from([1.0, 0.5, 0.0]))),
        "feedforward": draw(column(n, st.floats(min_value=-5.0, max_value=5.0))),
        "setpoint": draw(column(n, moderate)),
    }
    if draw(st.booleans()):
        lo = draw(column(n, st.floats(min_value=-5.0, max_value=0.0)))
        hi = draw(column(n, st.floats(min_value=0.0, max_value=5.0)))
        cfg["output_limits"] = (lo, hi) if draw(st.booleans()) else (None, hi)
    if draw(st.booleans()):
        cfg["derivative_cutoff_hz"] = draw(column(n, st.floats(min_value=0.5, max_value=200.0)))
    if draw(st.booleans()):
        cfg["output_rate_limit"] = draw(column(n, st.floats(min_value=0.1, max_value=1e3)))
    if draw(st.booleans()):
        ilim = draw(column(n, st.floats(min_value=0.1, max_value=30.0)))
        cfg["integral_limits"] = (-ilim, ilim)
    if draw(st.booleans()):
        cfg["tracking_time"] = draw(column(n, st.floats(min_value=0.01, max_value=2.0)))
    if draw(st.booleans()):
        cfg["error_map"] = wrap_angle
    if draw(st.booleans()):
        cfg["starting_output"] = draw(column(n, moderate))
    if draw(st.booleans()):
        cfg["max_dt"] = draw(column(n, st.floats(min_value=0.005, max_value=0.05)))
    if draw(st.booleans()):
        cfg["deadband"] = draw(column(n, st.floats(min_value=0.0, max_value=1.0)))
    if draw(st.booleans()):
        cfg["direction"] = "reverse"
    policy = draw(st.sampled_from(["measured", "nominal", "clamped"]))
    top = float(np.min(cfg.get("max_dt", 0.05)))
    if policy == "nominal":
        cfg["dt_policy"] = policy
        cfg["nominal_dt"] = draw(column(n, st.floats(min_value=1e-4, max_value=top)))
    elif policy == "clamped":
        cfg["dt_policy"] = policy
        cfg["dt_limits"] = (0.001, min(0.02, top))
    return cfg


def _row(value: Any, i: int) -> Any:
    if isinstance(value, np.ndarray):
        return float(value[i])
    if isinstance(value, tuple):
        return tuple(_row(v, i) for v in value)
    return value


def scalar_pids(cfg: dict[str, Any]) -> list[PID]:
    options = {k: v for k, v in cfg.items() if k != "n"}
    return [PID(**{k: _row(v, i) for k, v in options.items()}) for i in range(cfg["n"])]


@st.composite
def row_values(draw: st.DrawFn, n: int, values: st.SearchStrategy[Any]) -> Any:
    return draw(column(n, values))


@st.composite
def events(draw: st.DrawFn, n: int) -> list[tuple[Any, ...]]:
    update = st.tuples(
        st.just("update"),
        row_values(n, dirty),
        row_values(n, dirty),
        row_values(n, dt_dirty),
        st.one_of(st.none(), row_values(n, dirty)),
        st.one_of(st.none(), row_values(n, dirty)),
    )
    clean_update = st.tuples(
        st.just("update"),
        row_values(n, moderate),
        row_values(n, moderate),
        row_values(n, dt_clean),
        st.one_of(st.none(), row_values(n, moderate)),
        st.none(),
    )
    flags = st.one_of(st.booleans(), st.lists(st.booleans(), min_size=n, max_size=n))
    other = st.one_of(
        st.tuples(st.just("auto"), flags, st.one_of(st.none(), row_values(n, moderate))),
        st.tuples(st.just("hold"), flags),
        st.tuples(
            st.just("saturation"),
            st.one_of(st.integers(-1, 1), st.lists(st.integers(-1, 1), min_size=n, max_size=n)),
        ),
        st.tuples(st.just("track"), row_values(n, dirty)),
        st.tuples(
            st.just("gain"),
            st.sampled_from(["kp", "ki", "kd", "setpoint_weight"]),
            row_values(n, st.floats(min_value=0.0, max_value=10.0)),
        ),
        st.tuples(st.just("manual"), row_values(n, moderate)),
        st.tuples(st.just("integral"), row_values(n, moderate)),
        st.tuples(
            st.just("limits"),
            row_values(n, st.floats(min_value=-4.0, max_value=-0.5)),
            row_values(n, st.floats(min_value=0.5, max_value=4.0)),
        ),
        st.tuples(
            st.just("anti_windup"),
            st.sampled_from(["none", "clamp", "conditional", "back_calculation"]),
        ),
        st.tuples(st.just("feedforward"), row_values(n, moderate)),
        st.tuples(st.just("reset"), st.one_of(st.none(), row_values(n, moderate))),
    )
    return draw(
        st.lists(st.one_of(update, clean_update, clean_update, other), min_size=1, max_size=40)
    )


def _apply(batch: BatchPID, pids: list[PID], event: tuple[Any, ...]) -> None:
    kind = event[0]
    n = len(pids)
    if kind == "update":
        _, sp, m, dt, rate, ff = event
        out = batch.update(sp, m, dt, measurement_rate=rate, feedforward=ff)
        assert out.shape == (n,)
        expected = [
            pid.update(
                _row(sp, i),
                _row(m, i),
                _row(dt, i),
                measurement_rate=_row(rate, i),
                feedforward=_row(ff, i),
            )
            for i, pid in enumerate(pids)
        ]
        _same(out, expected, "update")
    elif kind == "auto":
        _, enabled, last = event
        batch.set_auto_mode(np.array(enabled) if isinstance(enabled, list) else enabled, last)
        for i, pid in enumerate(pids):
            pid.set_auto_mode(enabled[i] if isinstance(enabled, list) else enabled, _row(last, i))
    elif kind == "hold":
        value = event[1]
        batch.integrator_hold = np.array(value) if isinstance(value, list) else value
        for i, pid in enumerate(pids):
            pid.integrator_hold = value[i] if isinstance(value, list) else value
    elif kind == "saturation":
        value = event[1]
        batch.set_saturation(np.array(value) if isinstance(value, list) else value)
        for i, pid in enumerate(pids):
            pid.set_saturation(value[i] if isinstance(value, list) else value)
    elif kind == "track":
        batch.track(event[1])
        for i, pid in enumerate(pids):
            pid.track(_row(event[1], i))
    elif kind == "gain":
        _, name, value = event
        setattr(batch, name, value)
        for i, pid in enumerate(pids):
            setattr(pid, name, _row(value, i))
    elif kind == "manual":
        batch.manual_output = event[1]
        for i, pid in enumerate(pids):
            pid.manual_output = _row(event[1], i)
    elif kind == "integral":
        batch.integral = event[1]
        for i, pid in enumerate(pids):
            pid.integral = _row(event[1], i)
    elif kind == "limits":
        _, lo, hi = event
        limits = (lo, hi)
        try:
            for i, pid in enumerate(pids):
                _ = PID(1.0, **_settings_of(pid, output_limits=_row(limits, i)))
        except ValueError:
            with pytest.raises(ValueError):
                batch.output_limits = limits
            return
        batch.output_limits = limits
        for i, pid in enumerate(pids):
            pid.output_limits = _row(limits, i)
    elif kind == "anti_windup":
        batch.anti_windup = event[1]
        for pid in pids:
            pid.anti_windup = event[1]
    elif kind == "feedforward":
        value = event[1]
        try:
            for i, pid in enumerate(pids):
                _ = PID(1.0, **_settings_of(pid, feedforward=_row(value, i)))
        except ValueError:
            with pytest.raises(ValueError):
                batch.feedforward = value
            return
        batch.feedforward = value
        for i, pid in enumerate(pids):
            pid.feedforward = _row(value, i)
    elif kind == "reset":
        batch.reset(measurement_rate=event[1])
        for i, pid in enumerate(pids):
            pid.reset(measurement_rate=_row(event[1], i))
    else:  # pragma: no cover
        raise AssertionError(kind)


def _settings_of(pid: PID, **changes: Any) -> dict[str, Any]:
    # the settings of a PID that decide whether a change is accepted (the cross-field rules)
    options = {
        "output_limits": pid.output_limits,
        "integral_limits": pid.integral_limits,
        "feedforward": pid.feedforward,
    }
    options.update(changes)
    return options


def _same(got: Any, expected: Any, what: str, exact: bool = True) -> None:
    got = np.asarray(got, dtype=float)
    want = np.asarray(expected, dtype=float)
    assert got.shape == want.shape, what
    assert not np.isnan(want).any() or np.array_equal(np.isnan(got), np.isnan(want)), what
    if exact:
        assert np.array_equal(got, want, equal_nan=True), (what, got.tolist(), want.tolist())
    else:
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=0.0, err_msg=what)


def _check_state(batch: BatchPID, pids: list[PID], exact: bool) -> None:
    _same(batch.last_output, [p.last_output for p in pids], "last_output", exact)
    _same(batch.integral, [p.integral for p in pids], "integral", exact)
    assert batch.fault_count.tolist() == [p.fault_count for p in pids]
    assert batch.stall_count.tolist() == [p.stall_count for p in pids]
    assert list(batch.last_fault) == [p.last_fault for p in pids]
    assert batch.saturation.tolist() == [p.saturation for p in pids]
    assert batch.auto_mode.tolist() == [p.auto_mode for p in pids]
    got = batch.components
    want = [p.components for p in pids]
    for k, name in enumerate(got._fields):
        _same(getattr(got, name), [w[k] for w in want], f"components.{name}", exact)


SETTINGS = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(data=st.data())
def test_a_batch_equals_n_scalar_pids(data: st.DataObject) -> None:
    cfg = data.draw(batch_configs())
    batch = BatchPID(**cfg)
    pids = scalar_pids(cfg)
    # exact unless the filter's expm1 could differ between numpy and math on this platform
    exact = "derivative_cutoff_hz" not in cfg or _expm1_agrees()
    _check_state(batch, pids, exact)
    for event in data.draw(events(cfg["n"])):
        _apply(batch, pids, event)
        _check_state(batch, pids, exact)


def _expm1_agrees() -> bool:
    x = np.geomspace(1e-6, 10.0, 2001)
    return bool(np.array_equal(np.expm1(-x), [math.expm1(-v) for v in x]))


def test_the_equality_test_can_fail() -> None:
    # a batch whose rows differ from the scalar PIDs it is compared with is caught
    cfg = {"n": 2, "kp": np.array([1.0, 2.0]), "ki": 0.5, "output_limits": (-1.0, 1.0)}
    batch = BatchPID(**cfg)
    pids = scalar_pids({**cfg, "kp": np.array([1.0, 2.5])})
    with pytest.raises(AssertionError):
        _apply(batch, pids, ("update", 1.0, 0.9, 0.01, None, None))


# ---------------------------------------------------------------------------- targeted cases


def test_a_bad_sample_in_one_row_leaves_the_others_going() -> None:
    batch = BatchPID(2.0, 1.0, 0.1, n=3, output_limits=(-5.0, 5.0))
    first = batch.update(1.0, np.zeros(3), 0.01).copy()
    out = batch.update(1.0, np.array([0.1, math.nan, 0.1]), 0.01)
    assert out[1] == first[1]
    assert out[0] != first[0] and out[2] == out[0]
    assert batch.fault_count.tolist() == [0, 1, 0]
    assert batch.last_fault[1] == "non-finite setpoint or measurement"
    out = batch.update(1.0, 0.1, np.array([0.01, 0.01, -1.0]))
    assert batch.fault_count.tolist() == [0, 1, 1]
    assert batch.last_fault[2] == "dt not finite and > 0"


def test_clamp_does_not_wind_up_where_a_naive_clip_does() -> None:
    # a saturated row's integral stops at the headroom; the textbook one grows without end
    batch = BatchPID(1.0, 10.0, n=2, output_limits=(-1.0, 1.0))
    for _ in range(1000):
        batch.update(10.0, 0.0, 0.01)
    assert np.all(batch.integral <= 1.0)
    none = BatchPID(1.0, 10.0, n=2, output_limits=(-1.0, 1.0), anti_windup="none")
    for _ in range(1000):
        none.update(10.0, 0.0, 0.01)
    assert np.all(none.integral > 900.0)


def test_wrap_angle_is_the_scalar_one_to_the_bit() -> None:
    from robustpid.batch.pid import _wrap

    rng = np.random.default_rng(1)
    x = np.concatenate(
        [
            rng.normal(0.0, 10.0, 5000),
            rng.normal(0.0, 1e6, 1000),
            np.arange(-20, 21) * math.pi,
            [0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -2 * math.pi, 1e300, math.inf, math.nan],
        ]
    )
    with np.errstate(invalid="ignore"):
        got = _wrap(x)
    want = np.array([wrap_angle(float(v)) for v in x])
    assert np.array_equal(got, want, equal_nan=True)
    real = ~np.isnan(want)
    assert np.array_equal(np.signbit(got[real]), np.signbit(want[real]))  # -0.0 kept


def test_no_python_loop_over_the_rows_in_update() -> None:
    # the cost of an update grows far slower than the number of rows: one Python step per row
    # would make the 100,000-row batch cost at least ~100,000 bytecodes more than the 10-row one
    import sys

    counts = []
    for n in (10, 100_000):
        batch = BatchPID(1.0, 0.5, 0.1, n=n, output_limits=(-1.0, 1.0), max_dt=0.1)
        batch.update(0.0, 0.0, 0.01)
        lines = 0

        def tracer(frame: Any, event: str, arg: Any) -> Any:
            nonlocal lines
            if event == "line":
                lines += 1
            return tracer

        m = np.linspace(-1.0, 1.0, n)
        sys.settrace(tracer)
        try:
            batch.update(0.5, m, 0.01)
            batch.update(0.5, np.where(m > 0.5, math.nan, m), 0.2)
        finally:
            sys.settrace(None)
        counts.append(lines)
    assert counts[1] == counts[0]


# ---------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"kp": np.array([1.0, -1.0])}, ValueError, r"kp must be >= 0.*row 1"),
        ({"kp": np.array([1.0, math.nan])}, ValueError, r"kp must be finite.*row 1"),
        ({"kp": 1.0, "ki": np.array([1.0, 2.0, 3.0]), "n": 2}, ValueError, r"ki must be .*\(2,\)"),
        ({"kp": np.ones((2, 2))}, ValueError, r"kp must be a scalar or an array"),
        ({"kp": 1.0}, TypeError, r"n="),
        ({"kp": True, "n": 2}, TypeError, r"kp must be a real number"),
        ({"kp": "1", "n": 2}, TypeError, r"kp must be a real number"),
        ({"kp": np.array(["a", "b"])}, TypeError, r"kp"),
        ({"kp": 1.0, "n": 0}, ValueError, r"n must be >= 1"),
        ({"kp": 1.0, "n": 2.0}, TypeError, r"n must be an integer"),
        (
            {"kp": 1.0, "n": 2, "output_limits": (np.array([0.0, 2.0]), 1.0)},
            ValueError,
            r"output_limits: low 2.0 > high 1.0.*row 1",
        ),
        ({"kp": 1.0, "n": 2, "output_limits": 1.0}, TypeError, r"output_limits must be a pair"),
        (
            {"kp": 1.0, "n": 2, "derivative_cutoff_hz": np.array([10.0, math.inf])},
            ValueError,
            r"derivative_cutoff_hz must be finite.*row 1",
        ),
        ({"kp": 1.0, "n": 2, "anti_windup": "clip"}, ValueError, r"anti_windup must be one of"),
        ({"kp": 1.0, "n": 2, "dt_policy": "nominal"}, ValueError, r"needs nominal_dt"),
        (
            {
                "kp": 1.0,
                "n": 2,
                "max_dt": np.array([0.1, 0.001]),
                "nominal_dt": 0.01,
                "dt_policy": "nominal",
            },
            ValueError,
            r"max_dt=0.001 is below nominal_dt.*row 1",
        ),
        ({"kp": 1.0, "n": 2, "error_map": 3.0}, TypeError, r"error_map must be callable"),
    ],
)
def test_bad_settings_are_refused_naming_the_parameter(
    kwargs: dict[str, Any], error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        BatchPID(**kwargs)


def test_bad_update_arguments_raise_naming_them() -> None:
    batch = BatchPID(1.0, n=3)
    with pytest.raises(ValueError, match=r"measurement must be a scalar or an array of shape"):
        batch.update(0.0, np.zeros(2), 0.01)
    with pytest.raises(TypeError, match=r"dt must be a real number"):
        batch.update(0.0, 0.0, True)
    with pytest.raises(TypeError, match=r"setpoint"):
        batch.update("1", 0.0, 0.01)
    with pytest.raises(TypeError, match=r"feedforward"):
        batch.update(0.0, 0.0, 0.01, feedforward=np.array([True, False, True]))
    with pytest.raises(ValueError, match=r"measurement_rate"):
        batch.update(0.0, 0.0, 0.01, measurement_rate=np.zeros(4))
    assert batch.fault_count.tolist() == [0, 0, 0]  # a programming error is not a bad sample


def test_bad_setters_raise_and_change_nothing() -> None:
    batch = BatchPID(np.array([1.0, 2.0]), 1.0, output_limits=(-1.0, 1.0))
    with pytest.raises(ValueError, match=r"kp must be >= 0.*row 0"):
        batch.kp = np.array([-1.0, 1.0])
    assert batch.kp.tolist() == [1.0, 2.0]
    with pytest.raises(ValueError, match=r"output_limits"):
        batch.output_limits = (np.array([0.0, 3.0]), 2.0)
    assert batch.output_limits[1].tolist() == [1.0, 1.0]
    with pytest.raises(AttributeError):
        batch.dt_policy = "nominal"  # type: ignore[misc]
    with pytest.raises(TypeError, match=r"integrator_hold"):
        batch.integrator_hold = np.array([1, 0])
    with pytest.raises(ValueError, match=r"direction"):
        batch.set_saturation(np.array([2, 0]))
    with pytest.raises(TypeError, match=r"enabled"):
        batch.set_auto_mode("no")
    with pytest.raises(ValueError, match=r"manual_output must be finite"):
        batch.manual_output = math.nan


def test_the_returned_commands_and_state_are_read_only() -> None:
    batch = BatchPID(1.0, n=2)
    out = batch.update(1.0, 0.0, 0.01)
    with pytest.raises(ValueError):
        out[0] = 5.0
    with pytest.raises(ValueError):
        batch.fault_count[0] = 3
    m = np.zeros(2)
    batch.update(1.0, m, 0.01)
    m[:] = 100.0  # the caller's array is not the state
    assert batch.components.p.tolist() == [1.0, 1.0]


def _bad_input_cases() -> list[tuple[str, object]]:
    from test_bad_inputs import _PID_PARAMS

    return [(p.name, v) for p in _PID_PARAMS if p.name != "clock" for v in p.values]


@pytest.mark.parametrize(("name", "value"), _bad_input_cases(), ids=repr)
def test_every_bad_value_of_the_pid_sweep_is_refused_alike(name: str, value: object) -> None:
    # the values of tests/test_bad_inputs.py's PID contract: the batch refuses what PID refuses
    # (naming the parameter), as a shared value and as one row of an array, and honours the rest
    base: dict[str, Any] = {"kp": 1.0, "ki": 0.5, "kd": 0.1}
    try:
        PID(**{**base, name: value})
    except (TypeError, ValueError) as exc:
        # (a list for a number is an array to the batch: of the wrong shape, a ValueError)
        array = isinstance(value, list | tuple) and name not in ("output_limits", "integral_limits")
        with pytest.raises((TypeError, ValueError) if array else type(exc)) as info:
            BatchPID(n=2, **{**base, name: value})
        assert name in str(info.value)
        if isinstance(value, float) and name not in ("output_limits", "integral_limits"):
            with pytest.raises(type(exc)) as info:
                BatchPID(**{**base, name: np.array([1.0, value])})
            assert name in str(info.value) and "row 1" in str(info.value)
        return
    batch = BatchPID(n=2, **{**base, name: value})
    for m in (0.0, 0.5, 1e300, -1e300, 2.0):
        out = batch.update(1.0, np.array([m, -m]), 0.01)
        assert np.all(np.isfinite(out)), out


def test_a_schedule_is_refused_with_the_way_to_schedule_a_batch() -> None:
    from robustpid import GainSchedule

    with pytest.raises(ValueError, match=r"no gain schedule.*batch\.tunings"):
        BatchPID(1.0, n=2, schedule=GainSchedule([0.0, 1.0], kp=1.0))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="schedule must be"):
        BatchPID(1.0, n=2, schedule=[1.0])  # type: ignore[arg-type]


def test_deadband_and_direction_rows_match_the_scalar_pids() -> None:
    # (one deadband per row, reverse action shared) a deterministic case beside the hypothesis one
    bands = np.array([0.0, 0.1, 0.5])
    batch = BatchPID(2.0, 1.0, 0.05, deadband=bands, direction="reverse", output_limits=(-1, 2))
    pids = [
        PID(2.0, 1.0, 0.05, deadband=b, direction="reverse", output_limits=(-1, 2))
        for b in bands.tolist()
    ]
    for k in range(200):
        y = math.sin(0.05 * k)
        ys = [y, y + 0.01, y - 0.02]
        out = batch.update(0.2, np.array(ys), 0.01)
        want = [p.update(0.2, yi, 0.01) for p, yi in zip(pids, ys, strict=True)]
        assert out.tolist() == want
    assert batch.integral.tolist() == [p.integral for p in pids]


def test_clock_is_not_a_batch_keyword() -> None:
    with pytest.raises(TypeError, match="clock"):
        BatchPID(1.0, n=2, clock=lambda: 0.0)  # type: ignore[call-arg]


def test_the_call_form_and_the_other_settable_options_match_the_scalar_pids() -> None:
    # the stored setpoint (pid(measurement, dt)), and the settable options the random streams
    # above do not change, changed mid-run
    cfg: dict[str, Any] = {
        "n": 3,
        "kp": np.array([1.0, 2.0, 3.0]),
        "ki": 2.0,
        "kd": 0.05,
        "setpoint": np.array([0.5, -0.5, 1.0]),
        "output_limits": (-1.0, 1.0),
        "anti_windup": "back_calculation",
        "derivative_cutoff_hz": 30.0,
    }
    batch = BatchPID(**cfg)
    pids = scalar_pids(cfg)
    rng = np.random.default_rng(3)
    changes: list[tuple[str, Any]] = [
        ("setpoint", np.array([1.0, 0.0, -1.0])),
        ("derivative_cutoff_hz", np.array([5.0, 50.0, 500.0])),
        ("output_rate_limit", 20.0),
        ("tracking_time", np.array([0.1, 0.5, 2.0])),
        ("max_dt", 0.02),
        ("integral_limits", (-0.5, np.array([0.2, 0.5, 0.8]))),
    ]
    for step in range(120):
        if step % 20 == 10:
            name, value = changes[step // 20]
            setattr(batch, name, value)
            for i, pid in enumerate(pids):
                setattr(pid, name, _row(value, i))
        m = rng.normal(0.0, 1.0, 3)
        dt = 0.05 if step % 17 == 0 else 0.01  # a stall, once max_dt is set
        _same(batch(m, dt), [pid(float(m[i]), dt) for i, pid in enumerate(pids)], "call form")
        _check_state(batch, pids, exact=True)
    assert batch.stall_count.tolist() == [p.stall_count for p in pids] != [0, 0, 0]
