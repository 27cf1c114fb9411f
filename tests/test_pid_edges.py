"""The PID at its edges: overflow, bad error maps, re-seeds, track, manual slew, argument types,
the simple-pid call form and reset from a measured rate. GIVEN / WHEN / THEN, one behaviour each.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import pytest

import robustpid.pid as pid_module
from robustpid import PID, wrap_angle
from twin import TwinPID

DT = 0.01


def state_of(pid: PID) -> dict[str, object]:
    """Every slot except the fault counters: what 'state untouched' means."""
    slots = [s for c in type(pid).__mro__ for s in getattr(c, "__slots__", ())]
    skip = {"fault_count", "last_fault"}
    return {s: copy.copy(getattr(pid, s)) for s in slots if s not in skip and hasattr(pid, s)}


def assert_bad_sample(pid: PID, args: tuple[float, ...], reason: str, **kwargs: Any) -> None:
    """The promise for a bad sample: previous command, no state change, one fault, a reason."""
    before = state_of(pid)
    last = pid.last_output
    faults = pid.fault_count
    assert pid.update(*args, **kwargs) == last
    assert state_of(pid) == before
    assert pid.fault_count == faults + 1
    assert pid.last_fault == reason


# ----------------------------------------------------------------------------- error_map, overflow


def test_error_map_given_an_overflowing_error_is_a_fault_not_an_exception() -> None:
    # GIVEN a heading loop WHEN the error overflows (1e308 - -1e308 = inf, wrap_angle refuses it)
    pid = PID(1.0, error_map=wrap_angle)
    # THEN the sample is a bad one: previous command, nothing changed, the reason named
    assert_bad_sample(pid, (1e308, -1e308, DT), pid_module.FAULT_ERROR)
    assert pid.update(0.5, 0.0, DT) == pytest.approx(0.5)  # and the loop goes on


def test_error_map_after_a_huge_measurement_step_is_a_fault() -> None:
    pid = PID(1.0, 0.5, 0.1, error_map=wrap_angle, derivative_cutoff_hz=20.0)
    pid.update(0.0, -1e308, DT)
    # the step 1e308 - -1e308 overflows: wrap_angle cannot take it
    assert_bad_sample(pid, (0.0, 1e308, DT), pid_module.FAULT_STEP)


def test_error_map_inside_a_retune_never_raises() -> None:
    # GIVEN an accepted sample with a huge setpoint WHEN the new setpoint weight makes the
    # weighted error overflow THEN the retune takes the step and the sample is a fault
    pid = PID(1.0, 1.0, error_map=wrap_angle)
    pid.update(1e308, 0.0, DT)
    pid.setpoint_weight = 2.0
    u = pid.last_output
    assert pid.update(1e308, 0.0, DT) == u
    assert pid.fault_count == 1 and pid.last_fault == pid_module.FAULT_ERROR
    assert math.isfinite(pid.integral)


def test_error_map_in_manual_mode_never_raises() -> None:
    pid = PID(1.0, error_map=wrap_angle)
    pid.set_auto_mode(False, last_output=0.3)
    assert_bad_sample(pid, (1e308, -1e308, DT), pid_module.FAULT_ERROR)
    pid.set_auto_mode(True)
    assert math.isfinite(pid.integral)


@pytest.mark.parametrize(
    ("error_map", "reason"),
    [
        (lambda e: 1.0 / 0.0 if e > 1.0 else e, "FAULT_MAP"),
        (lambda e: math.nan if e > 1.0 else e, "FAULT_MAP_VALUE"),
        (lambda e: math.inf if e > 1.0 else e, "FAULT_MAP_VALUE"),
        (lambda e: "far" if e > 1.0 else e, "FAULT_MAP"),
    ],
)
def test_error_map_that_raises_or_returns_garbage_is_a_fault(error_map: Any, reason: str) -> None:
    pid = PID(1.0, 0.5, 0.1, output_limits=(-3.0, 3.0), error_map=error_map)
    pid.update(0.5, 0.0, DT)
    assert_bad_sample(pid, (2.0, 0.0, DT), getattr(pid_module, reason))
    assert pid.update(0.6, 0.0, DT) == pytest.approx(pid.components.output)


def test_error_map_that_tames_an_overflow_is_used() -> None:
    # a saturating error map maps the infinite error to a finite one: nothing is wrong
    pid = PID(1.0, error_map=lambda e: max(-1.0, min(1.0, e)))
    assert pid.update(1e308, -1e308, DT) == 1.0
    assert pid.fault_count == 0


def test_an_overflowing_p_term_saturates_towards_the_error() -> None:
    # GIVEN a gain so large that kp * error overflows for |error| > 1.8
    pid = PID(1e308, output_limits=(-1.0, 1.0))
    assert pid.update(0.0, -0.5, DT) == 1.0
    # WHEN the error turns negative and P overflows THEN the command saturates low (it froze
    # at the old limit, +1, before)
    assert pid.update(0.0, 2.0, DT) == -1.0
    assert pid.fault_count == 0 and pid.saturation == -1
    assert pid.update(0.0, -2.0, DT) == 1.0
    assert pid.saturation == 1


def test_an_overflowing_command_without_a_bound_is_a_fault() -> None:
    pid = PID(1e308)
    pid.update(0.0, 0.5, DT)
    assert_bad_sample(pid, (0.0, 2.0, DT), pid_module.FAULT_OVERFLOW)


def test_an_overflowing_command_saturates_at_the_slew_limit_without_output_limits() -> None:
    pid = PID(1e308, output_rate_limit=10.0)
    assert pid.update(0.0, -2.0, DT) == pytest.approx(0.1)
    assert pid.update(0.0, -2.0, DT) == pytest.approx(0.2)
    assert pid.fault_count == 0 and pid.components.rate_limited


def test_terms_overflowing_both_ways_saturate_towards_the_error() -> None:
    # P = +inf (error 2) and D = -inf (the measurement rose by 1 in 1 ms): inf - inf is NaN
    pid = PID(1e308, 0.0, 1e308, output_limits=(-1.0, 1.0))
    pid.update(3.0, 0.0, 0.001)
    assert pid.update(3.0, 1.0, 0.001) == 1.0
    assert pid.fault_count == 0


def test_an_overflowed_step_leaves_every_state_finite_and_the_loop_recovers() -> None:
    pid = PID(1e300, 1e300, 1e300, output_limits=(-1.0, 1.0), derivative_cutoff_hz=20.0)
    for m in (0.0, 1e10, -1e10, 3.0, 1e-300):
        u = pid.update(0.0, m, 1e-300)
        assert -1.0 <= u <= 1.0
        assert math.isfinite(pid.integral) and math.isfinite(pid._d_state)
    pid.tunings = (1.0, 0.0, 0.0)
    assert pid.update(0.5, 0.0, DT) == pytest.approx(0.5, abs=1.0)


def test_an_overflow_in_manual_mode_returns_the_manual_command() -> None:
    pid = PID(1e308, output_limits=(-1.0, 1.0))
    pid.set_auto_mode(False, last_output=0.25)
    assert pid.update(0.0, 5.0, DT) == 0.25
    assert pid.fault_count == 0


def test_a_weighted_error_that_overflows_is_a_fault_even_when_p_is_finite() -> None:
    # with setpoint_weight = 0, P is -kp * measurement: finite, while the error overflows
    pid = PID(1.0, 1.0, setpoint_weight=0.0, output_limits=(-5.0, 5.0))
    pid.update(0.0, 0.0, DT)
    assert_bad_sample(pid, (1e308, -1e308, DT), pid_module.FAULT_ERROR)


# ----------------------------------------------------------------------------- re-seeds


def test_retune_after_a_huge_error_keeps_the_integral_finite_and_the_loop_recovers() -> None:
    # GIVEN a saturated loop with a huge error WHEN kp grows so that kp * error overflows
    p = PID(1.0, 1.0, output_limits=(-10.0, 10.0))
    p.update(0.0, 1e300, DT)
    p.kp = 1e10
    # THEN it stays saturated low, the integral stays finite, and it recovers when the
    # measurement does (it returned -10 for ever with an infinite integral before)
    for _ in range(3):
        assert p.update(0.0, 1e300, DT) == -10.0
        assert math.isfinite(p.integral)
    assert abs(p.update(0.0, 0.0, DT)) < 0.1
    assert p.fault_count == 0


def test_retune_at_a_limit_does_not_wind_the_integral_against_a_huge_p() -> None:
    # the same with a finite but huge re-seed: kp * error = -1e305 would have been cancelled by
    # an integral of 1e305, and the command then held +10 for ever once the error was gone
    p = PID(1.0, 1.0, output_limits=(-10.0, 10.0))
    p.update(0.0, 1e300, DT)
    p.kp = 1e5
    assert p.update(0.0, 1e300, DT) == -10.0
    assert abs(p.integral) <= 10.0
    assert abs(p.update(0.0, 0.0, DT)) < 0.1


def test_return_to_auto_after_a_huge_error_keeps_the_integral_sensible() -> None:
    p = PID(1.0, 1.0, output_limits=(-10.0, 10.0))
    p.update(0.0, 1e300, DT)
    p.set_auto_mode(False)
    p.set_auto_mode(True)
    assert p.integral == 0.0  # P alone holds the command at -10: no integral needed
    assert p.update(0.0, 1e300, DT) == -10.0
    assert abs(p.update(0.0, 0.0, DT)) < 0.1


def test_return_to_auto_with_an_overflowed_p_refuses_the_seed() -> None:
    p = PID(1.0, 1.0, output_limits=(-10.0, 10.0))
    p.update(0.0, 1e300, DT)
    p.set_auto_mode(False)
    p.kp = 1e10
    p.update(0.0, 1e300, DT)  # the retune runs here; P = -inf: the command saturates low
    p.set_auto_mode(True, last_output=3.0)
    assert math.isfinite(p.integral)
    assert p.update(0.0, 1e300, DT) == -10.0
    assert abs(p.update(0.0, 0.0, DT)) < 10.0
    assert math.isfinite(p.integral)


def test_a_starting_output_at_a_limit_does_not_wind_the_integral_the_other_way() -> None:
    # a motor at rest (starting_output 0 = the lower limit) and a first error that is negative
    pid = PID(2.0, 1.0, output_limits=(0.0, 10.0), starting_output=0.0)
    assert pid.update(0.0, 3.0, DT) == 0.0
    assert pid.integral <= 0.0  # not +6, which would hold 0 against P = -6
    # the usual case is unchanged: a positive first error starts exactly there
    pid = PID(2.0, 1.0, output_limits=(0.0, 10.0), starting_output=4.0)
    assert pid.update(1.0, 0.0, DT) == pytest.approx(4.0)


def test_retune_while_unsaturated_is_bumpless_as_before() -> None:
    pid = PID(1.0, 1.0, 0.1, output_limits=(-10.0, 10.0))
    for m in (0.0, 0.1, 0.2):
        pid.update(1.0, m, DT)
    u = pid.last_output
    pid.tunings = (2.0, 0.5, 0.2)
    # the step is what the new gains make of the new sample only: the same measurement, so P
    # stays, D goes from the new kd's -0.2 * 10 to 0, and I adds the new ki's step
    assert pid.update(1.0, 0.2, DT) == pytest.approx(u + 0.5 * 0.8 * DT + 0.2 * 10.0, abs=1e-9)


# ----------------------------------------------------------------------------- track


def test_track_twice_before_an_update_is_one_report() -> None:
    pid = PID(1.0, 1.0, anti_windup="back_calculation", tracking_time=0.1)
    pid.integral = 1.0
    pid.update(0.0, 0.0, DT)
    pid.track(0.0)
    pid.track(0.0)  # the same report again: it must not double
    pid.update(0.0, 0.0, DT)
    assert pid.integral == pytest.approx(1.0 - DT / 0.1)


def test_a_second_track_replaces_the_first() -> None:
    pid = PID(1.0, 1.0, anti_windup="back_calculation", tracking_time=0.1)
    pid.integral = 1.0
    pid.update(0.0, 0.0, DT)
    pid.track(0.5)
    pid.track(0.0)
    pid.update(0.0, 0.0, DT)
    assert pid.integral == pytest.approx(1.0 - DT / 0.1)


@pytest.mark.parametrize("strategy", ["clamp", "conditional", "none"])
def test_track_leaves_no_gap_behind_with_any_strategy(strategy: str) -> None:
    # GIVEN many reports of a clipped command with a strategy that does not track
    pid = PID(1.0, 1.0, anti_windup=strategy, tracking_time=0.1, output_limits=(-5.0, 5.0))
    pid.integral = 1.0
    for _ in range(100):
        u = pid.update(1.0, 1.0, DT)
        pid.track(u - 0.5)
    # WHEN the strategy becomes back-calculation THEN at most the last report counts
    pid.anti_windup = "back_calculation"
    i0 = pid.integral
    pid.update(1.0, 1.0, DT)
    assert pid.integral >= i0 - 0.5 * DT / 0.1 - 1e-12
    assert pid.integral > 0.5  # (the hundred reports summed to a gap of -50 before)


def test_track_refuses_a_bool_and_counts_a_non_finite_value() -> None:
    pid = PID(1.0, 1.0)
    with pytest.raises(TypeError, match="applied_output"):
        pid.track(True)
    pid.track(math.nan)
    assert pid.fault_count == 1 and pid.last_fault == pid_module.FAULT_APPLIED
    pid.track(1e308)
    pid.update(0.0, 0.0, DT)
    pid.track(-1e308)  # fine: within range of the last command
    assert pid.fault_count == 1


# ----------------------------------------------------------------------------- manual mode and slew


def test_manual_mode_moves_to_the_manual_output_at_the_rate_limit() -> None:
    # GIVEN a slew limit of 10 /s (0.1 per 10 ms step) WHEN switched to manual at 100
    pid = PID(1.0, output_rate_limit=10.0)
    pid.set_auto_mode(False, last_output=100.0)
    outs = [pid.update(0.0, 0.0, DT) for _ in range(5)]
    # THEN the command ramps there (it jumped to 100 before)
    assert outs == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5])
    pid.manual_output = 0.45
    assert pid.update(0.0, 0.0, DT) == pytest.approx(0.45)


def test_manual_output_change_is_slew_limited_and_then_held() -> None:
    pid = PID(1.0, output_rate_limit=1.0, output_limits=(-1.0, 1.0))
    pid.set_auto_mode(False, last_output=0.0)
    pid.manual_output = -1.0
    outs = [pid.update(0.0, 0.0, 0.25) for _ in range(6)]
    assert outs == pytest.approx([-0.25, -0.5, -0.75, -1.0, -1.0, -1.0])


def test_return_to_auto_with_a_slew_limit_does_not_jump() -> None:
    pid = PID(1.0, 1.0, output_rate_limit=10.0, output_limits=(-50.0, 50.0))
    pid.update(0.0, 0.0, DT)
    pid.set_auto_mode(False, last_output=40.0)
    pid.update(0.0, 0.0, DT)  # moves 0.1 towards 40
    pid.set_auto_mode(True)  # continue from 40: the command still moves at the rate limit
    u = pid.update(0.0, 0.0, DT)
    assert u == pytest.approx(0.2)
    pid.set_auto_mode(False)
    pid.set_auto_mode(True, last_output=-40.0)
    assert pid.update(0.0, 0.0, DT) == pytest.approx(0.1)


def test_slew_holds_across_any_sequence_of_mode_changes() -> None:
    import random

    rng = random.Random(3)
    rate = 5.0
    pid = PID(2.0, 1.0, 0.05, output_rate_limit=rate, output_limits=(-20.0, 20.0))
    prev = pid.last_output
    for _ in range(2000):
        r = rng.random()
        if r < 0.05:
            pid.set_auto_mode(False, last_output=rng.uniform(-30, 30))
        elif r < 0.1:
            pid.set_auto_mode(True, last_output=rng.choice([None, rng.uniform(-30, 30)]))
        elif r < 0.15:
            pid.manual_output = rng.uniform(-30, 30)
        dt = rng.uniform(0.001, 0.02)
        u = pid.update(rng.uniform(-5, 5), rng.uniform(-5, 5), dt)
        assert abs(u - prev) <= rate * dt * (1 + 1e-9) + 1e-12
        prev = u


def test_the_docstrings_say_the_slew_holds_in_manual_mode() -> None:
    for doc in (PID.set_auto_mode.__doc__, PID.manual_output.__doc__):
        assert "rate" in (doc or "")
    assert "manual" in (PID.output_rate_limit.__doc__ or "")


# ----------------------------------------------------------------------------- argument types


def numpy() -> Any:
    return pytest.importorskip("numpy")


NUMERIC_ARGS = [
    "kp",
    "ki",
    "kd",
    "setpoint",
    "setpoint_weight",
    "feedforward",
    "derivative_cutoff_hz",
    "tracking_time",
    "output_rate_limit",
    "max_dt",
    "starting_output",
]


@pytest.mark.parametrize("name", NUMERIC_ARGS)
def test_a_numpy_bool_is_not_a_number_for_the_constructor(name: str) -> None:
    np = numpy()
    kwargs: dict[str, Any] = {"kp": 1.0, name: np.bool_(True)}
    with pytest.raises(TypeError, match=name):
        PID(**kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"output_limits": (True, 2.0)},
        {"integral_limits": (None, True)},
        {"dt_policy": "clamped", "dt_limits": (0.001, True)},
        {"dt_policy": "nominal", "nominal_dt": True},
    ],
)
def test_a_bool_is_not_a_number_in_limits_or_dt_settings(kwargs: dict[str, Any]) -> None:
    with pytest.raises(TypeError):
        PID(1.0, **kwargs)


@pytest.mark.parametrize(
    "name",
    [
        "kp",
        "ki",
        "kd",
        "setpoint",
        "setpoint_weight",
        "feedforward",
        "derivative_cutoff_hz",
        "output_rate_limit",
        "tracking_time",
        "max_dt",
        "manual_output",
        "integral",
    ],
)
def test_a_numpy_bool_is_not_a_number_for_the_setters(name: str) -> None:
    np = numpy()
    pid = PID(1.0, 1.0)
    before = getattr(pid, name)
    with pytest.raises(TypeError, match=name):
        setattr(pid, name, np.bool_(True))
    assert getattr(pid, name) == before


def test_flags_must_be_bools() -> None:
    np = numpy()
    pid = PID(1.0, 1.0)
    with pytest.raises(TypeError, match="True or False"):
        pid.set_auto_mode("no")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        pid.auto_mode = 0  # type: ignore[assignment]
    assert pid.auto_mode
    with pytest.raises(TypeError, match="integrator_hold"):
        pid.integrator_hold = "no"  # type: ignore[assignment]
    with pytest.raises(TypeError, match="integrator_hold"):
        pid.integrator_hold = 1  # type: ignore[assignment]
    assert not pid.integrator_hold
    pid.set_auto_mode(np.bool_(False))
    assert not pid.auto_mode
    pid.integrator_hold = np.bool_(True)
    assert pid.integrator_hold is True


def test_set_saturation_takes_an_integer_direction_only() -> None:
    pid = PID(1.0, 1.0)
    with pytest.raises(TypeError, match="direction"):
        pid.set_saturation(True)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="direction"):
        pid.set_saturation(2)
    pid.set_saturation(1)
    pid.update(1.0, 0.0, DT)
    assert pid.integral == 0.0


@pytest.mark.parametrize(
    ("args", "kwargs", "name"),
    [
        ((1.0, 0.0), {"dt": True}, "dt"),
        ((1.0, 0.0, False), {}, "dt"),
        ((1.0, 0.0, "0.01"), {}, "dt"),
        ((1.0, 0.0, DT), {"measurement_rate": True}, "measurement_rate"),
        ((1.0, 0.0, DT), {"measurement_rate": "1"}, "measurement_rate"),
        ((1.0, 0.0, DT), {"feedforward": True}, "feedforward"),
        ((1.0, "0.5", DT), {}, "measurement"),
        ((1.0, None, DT), {}, "measurement"),
        (("1", 0.5, DT), {}, "setpoint"),
    ],
)
@pytest.mark.parametrize("cfg", [{}, {"error_map": wrap_angle, "setpoint_weight": 0.5}])
def test_update_refuses_a_bool_or_a_non_number_naming_it(
    args: tuple[Any, ...], kwargs: dict[str, Any], name: str, cfg: dict[str, Any]
) -> None:
    # a bool is a programming error, never a sample: dt=True must not be taken as 1 s (setpoint
    # and measurement are not type-checked on every call, for speed: only what their arithmetic
    # refuses is named)
    pid = PID(1.0, 1.0, 0.1, **cfg)
    pid.update(1.0, 0.5, DT)
    before = state_of(pid)
    with pytest.raises(TypeError, match=name):
        pid.update(*args, **kwargs)
    assert state_of(pid) == before and pid.fault_count == 0


def test_update_refuses_numpy_bools_and_accepts_ints_and_numpy_scalars() -> None:
    np = numpy()
    pid = PID(1.0, 1.0)
    with pytest.raises(TypeError, match="dt"):
        pid.update(1.0, 0.0, np.bool_(True))
    with pytest.raises(TypeError, match="dt"):
        pid.update(1.0, 0.0, np.bool_(False))
    with pytest.raises(TypeError, match="measurement_rate"):
        pid.update(1.0, 0.0, DT, measurement_rate=np.bool_(True))
    assert pid.fault_count == 0
    ref = PID(1.0, 1.0)
    assert pid.update(1, 0, 1) == ref.update(1.0, 0.0, 1.0)
    assert pid.update(np.float32(0.5), np.int64(0), np.float32(0.5)) == ref.update(0.5, 0.0, 0.5)
    assert pid(np.float32(0.25), 0.5) == ref(0.25, 0.5)


def test_the_call_form_refuses_a_bool_dt() -> None:
    pid = PID(1.0, 1.0, setpoint=1.0)
    with pytest.raises(TypeError, match="dt"):
        pid(0.5, True)


def test_an_error_map_of_two_arguments_is_refused_at_construction() -> None:
    with pytest.raises(TypeError, match="error_map"):
        PID(1.0, error_map=lambda a, b: a - b)  # type: ignore[misc]
    with pytest.raises(TypeError, match="error_map"):
        PID(1.0, error_map=math.atan2)  # type: ignore[arg-type]
    PID(1.0, error_map=math.sin)  # one argument: fine


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"dt_policy": "nominal", "nominal_dt": 0.01, "max_dt": 0.005}, "nominal_dt"),
        ({"nominal_dt": 0.01, "max_dt": 0.005}, "nominal_dt"),
        ({"dt_policy": "clamped", "dt_limits": (0.001, 0.02), "max_dt": 0.01}, "dt_limits"),
        ({"output_limits": (-1.0, 1.0), "integral_limits": (5.0, 10.0)}, "cannot overlap"),
        ({"output_limits": (0.0, None), "integral_limits": (None, -1.0)}, "cannot overlap"),
        (
            {"output_limits": (-1.0, 1.0), "integral_limits": (5.0, 10.0), "feedforward": 0.5},
            "feedforward",
        ),
    ],
)
def test_contradictory_settings_are_refused_with_the_reason(
    kwargs: dict[str, Any], words: str
) -> None:
    with pytest.raises(ValueError, match=words):
        PID(1.0, **kwargs)


def test_contradictory_setters_are_refused_and_change_nothing() -> None:
    pid = PID(1.0, 1.0, dt_policy="clamped", dt_limits=(0.001, 0.02), max_dt=0.05)
    with pytest.raises(ValueError, match="dt_limits"):
        pid.max_dt = 0.01
    assert pid.max_dt == 0.05
    pid = PID(1.0, 1.0, output_limits=(-1.0, 1.0), integral_limits=(-0.5, 0.5))
    with pytest.raises(ValueError, match="cannot overlap"):
        pid.integral_limits = (2.0, 3.0)
    with pytest.raises(ValueError, match="cannot overlap"):
        pid.output_limits = (1.0, 2.0)
    assert pid.integral_limits == (-0.5, 0.5) and pid.output_limits == (-1.0, 1.0)


def test_integral_limits_that_trim_around_the_feedforward_are_fine() -> None:
    # thrust between 10 and 20 N, hover at 15 N, the integral trims +-2 N: a sound setting
    pid = PID(1.0, 1.0, output_limits=(10.0, 20.0), feedforward=15.0, integral_limits=(-2, 2))
    assert pid.update(0.0, 0.0, DT) == 15.0
    with pytest.raises(ValueError, match="feedforward"):
        pid.feedforward = 30.0
    assert pid.feedforward == 15.0


# ----------------------------------------------------------------------------- simple-pid's habit

KP, KI, KD = 1.0, 0.5, 0.01
LIMITS = (-2.0, 2.0)


def simple_pid_config(**kwargs: Any) -> PID:
    """robustpid in the configuration that reproduces simple-pid 2.0.1."""
    return PID(
        KP, KI, KD, anti_windup="none", integral_limits=LIMITS, output_limits=LIMITS, **kwargs
    )


def measurements(n: int) -> list[float]:
    import random

    rng = random.Random(1)
    return [1.0 + 1.5 * math.sin(2 * math.pi * k * 1e-3) + rng.gauss(0, 0.02) for k in range(n)]


def test_the_simple_pid_call_form_uses_the_stored_setpoint() -> None:
    # GIVEN the habit of a simple-pid user
    pid = PID(1, 0.1, 0.05, setpoint=1.0)
    # THEN pid(measurement, dt) is (measurement, dt): 0.8 + 0.1 * 0.8 * 0.01 (0.19 before)
    assert pid(0.2, 0.01) == pytest.approx(0.8008)
    assert pid.setpoint == 1.0
    pid.setpoint = 0.0
    assert pid(0.2, 0.01) == pytest.approx(-0.2 + 0.0008 - 0.0002 - 0.0)


def test_the_simple_pid_configuration_reproduces_simple_pid_outputs() -> None:
    simple_pid = pytest.importorskip("simple_pid")
    ref = simple_pid.PID(KP, KI, KD, setpoint=1.0, sample_time=None, output_limits=LIMITS)
    ours = simple_pid_config(setpoint=1.0)
    ms = measurements(3000)
    for k, m in enumerate(ms):
        if k == 1500:  # a setpoint change the simple-pid way
            ref.setpoint = ours.setpoint = -0.5
        a, b = ref(m, 1e-3), ours(m, 1e-3)
        assert b == pytest.approx(a, rel=1e-12, abs=1e-12)  # the sum's order rounds differently
    p, i, d = ref.components
    c = ours.components
    assert (c.p, c.i, c.d) == pytest.approx((p, i, d), rel=1e-12, abs=1e-12)


def test_the_simple_pid_configuration_is_bit_exact_for_a_pi_controller() -> None:
    simple_pid = pytest.importorskip("simple_pid")
    ref = simple_pid.PID(KP, KI, 0.0, setpoint=1.0, sample_time=None, output_limits=LIMITS)
    ours = PID(
        KP,
        KI,
        setpoint=1.0,
        anti_windup="none",
        integral_limits=LIMITS,
        output_limits=LIMITS,
    )
    outs = [(ref(m, 1e-3), ours(m, 1e-3)) for m in measurements(2000)]
    assert all(a == b for a, b in outs)


def test_the_call_form_is_the_compiled_law() -> None:
    # pid(measurement, dt) is the same specialised law, not a Python wrapper around update
    pid = PID(1.0, 1.0, setpoint=1.0)
    call = type(pid).__dict__["__call__"]
    assert call.__code__.co_filename.startswith("<robustpid.PID.call[")
    assert pid(0.5, DT) == PID(1.0, 1.0).update(1.0, 0.5, DT)


def test_the_call_form_with_the_clock_and_with_keywords() -> None:
    now = [10.0]
    pid = PID(0.0, 1.0, anti_windup="none", setpoint=2.0, clock=lambda: now[0])
    pid(0.0)  # the first clocked call has no interval
    now[0] += 0.5
    assert pid(0.0) == pytest.approx(2.0 * 0.5)
    assert pid(0.0, 0.5, feedforward=1.0) == pytest.approx(2.0 + 1.0)


def test_a_subclass_overriding_update_sees_the_call_form_through_it() -> None:
    seen: list[tuple[float, ...]] = []

    class Logged(PID):
        __slots__ = ()

        def update(self, *args: Any, **kwargs: Any) -> float:  # type: ignore[override]
            seen.append(args)
            return super().update(*args, **kwargs)

    pid = Logged(2.0, setpoint=1.0)
    assert pid(0.25, DT) == 1.5
    assert seen == [(1.0, 0.25, DT)]


def test_the_setpoint_is_validated_and_round_trips_in_the_repr() -> None:
    with pytest.raises(ValueError, match="setpoint"):
        PID(1.0, setpoint=math.nan)
    pid = PID(1.0, setpoint=0.5)
    with pytest.raises(ValueError, match="setpoint"):
        pid.setpoint = math.inf
    with pytest.raises(TypeError, match="setpoint"):
        pid.setpoint = "1"  # type: ignore[assignment]
    pid.setpoint = 2  # an int is a number
    assert pid.setpoint == 2.0 and type(pid.setpoint) is float
    again = eval(repr(pid), {"PID": PID})
    assert again.setpoint == 2.0 and again(0.0, DT) == pid(0.0, DT)
    pid.reset()
    assert pid.setpoint == 2.0  # a setting, kept by reset


def test_the_old_three_argument_call_is_an_error_not_a_silent_misreading() -> None:
    pid = PID(1.0)
    with pytest.raises(TypeError):
        pid(1.0, 0.5, DT, None, None)  # type: ignore[call-arg]


# ----------------------------------------------------------------------------- reset from a rate


@pytest.mark.parametrize("cutoff", [None, 20.0])
@pytest.mark.parametrize("derivative_on", ["measurement", "error"])
def test_reset_from_a_measured_rate_starts_d_there(
    cutoff: float | None, derivative_on: str
) -> None:
    pid = PID(1.0, 0.0, 0.5, derivative_cutoff_hz=cutoff, derivative_on=derivative_on)
    for k in range(20):
        pid.update(0.0, 0.02 * k, DT)  # a ramp of 2 /s
    pid.reset(measurement_rate=2.0)
    pid.update(0.0, 0.5, DT)
    assert pid.components.d == -0.5 * 2.0
    # and the filter goes on from there: the next D moves towards the differenced rate
    pid.update(0.0, 0.52, DT)
    if cutoff is None:
        assert pid.components.d == pytest.approx(-0.5 * 2.0)
    else:
        assert pid.components.d == pytest.approx(-0.5 * 2.0, rel=1e-9)


def test_reset_without_a_rate_restarts_d_from_zero_as_documented() -> None:
    pid = PID(1.0, 0.0, 0.5, derivative_cutoff_hz=5.0)
    for k in range(50):
        pid.update(0.0, 0.02 * k, DT)
    pid.reset()
    ds = []
    for k in range(4):
        pid.update(0.0, 1.0 + 0.02 * k, DT)
        ds.append(pid.components.d)
    assert ds[0] == 0.0 and ds[1] > -1.0 and ds[1] < 0.0  # ramps back in through the filter
    assert "ramps" in (PID.reset.__doc__ or "") and "measurement_rate" in (PID.reset.__doc__ or "")


def test_reset_from_a_rate_is_used_by_the_first_clocked_call_but_not_after_a_stall() -> None:
    now = [0.0]
    pid = PID(0.0, 0.0, 1.0, max_dt=0.1, clock=lambda: now[0])
    pid.reset(measurement_rate=3.0)
    pid.update(0.0, 1.0)  # the first clocked call: no interval, D from the given rate
    assert pid.components.d == -3.0
    now[0] += 0.01
    pid.update(0.0, 1.01)
    assert pid.components.d == pytest.approx(-1.0)
    now[0] += 1.0  # a stall: the derivative restarts from zero, not from the old rate
    pid.update(0.0, 1.5)
    assert pid.components.d == 0.0 and pid.stall_count == 1


def test_reset_validates_the_rate() -> None:
    pid = PID(1.0, 0.0, 1.0)
    with pytest.raises(TypeError, match="measurement_rate"):
        pid.reset(measurement_rate=True)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="measurement_rate"):
        pid.reset(measurement_rate=math.nan)
    with pytest.raises(TypeError):
        pid.reset(2.0)  # type: ignore[misc]  # keyword only: reset(x) reads as nothing


# ------------------------------------------------------------------------ the twin at the edges

EXTREME = [0.0, 1.0, -2.0, 1e300, -1e300, 1e308, -1e308, 1e-300]


@pytest.mark.parametrize(
    "cfg",
    [
        {"kp": 1e308},
        {"kp": 1e308, "output_limits": (-1.0, 1.0)},
        {"kp": 1.0, "ki": 1e300, "output_limits": (-1.0, 1.0), "anti_windup": "none"},
        {"kp": 1.0, "ki": 1.0, "kd": 1e300, "output_limits": (-5.0, 5.0)},
        {"kp": 1e300, "kd": 1e300, "output_rate_limit": 100.0, "derivative_cutoff_hz": 30.0},
        {"kp": 2.0, "ki": 1.0, "error_map": wrap_angle, "output_limits": (-3.0, 3.0)},
        {"kp": 1e308, "setpoint_weight": 0.5, "output_limits": (-1.0, 1.0)},
        {"kp": 1.0, "ki": 1.0, "derivative_on": "error", "kd": 0.1, "output_limits": (-1, 1)},
        {"kp": 1e300, "ki": 1e300, "anti_windup": "back_calculation", "output_limits": (-2, 2)},
    ],
)
def test_the_law_agrees_with_the_twin_on_extreme_samples(cfg: dict[str, Any]) -> None:
    import itertools

    pid = PID(**cfg)
    twin = TwinPID(**cfg)
    seq = list(itertools.product(EXTREME, EXTREME))
    for i, (sp, y) in enumerate(seq):
        dt = (DT, 1e-300, 0.5)[i % 3]
        u = pid.update(sp, y, dt)
        v = twin.update(sp, y, dt)
        assert u == pytest.approx(v, rel=1e-9, abs=1e-9), (i, sp, y, dt)
        assert pid.fault_count == twin.faults, (i, sp, y, dt, pid.last_fault)
        assert math.isfinite(u) and math.isfinite(pid.integral)


def test_every_feature_combination_compiles_in_the_call_form_too() -> None:
    from robustpid._law import _source

    feats = ["emap", "weight", "derr", "filter", "slew", "stall", "ilim", "manual", "hold", "seed"]
    for mask in range(0, 1 << len(feats), 7):
        chosen = {f for i, f in enumerate(feats) if mask >> i & 1}
        for extra in ({"aw", "back"}, {"aw", "clamp", "nominal"}, {"clamped"}):
            src, fields = _source(frozenset(chosen | extra | {"call"}))
            compile(src, "<test>", "exec")
            assert src.lstrip().startswith("def update(self, measurement, dt=None")
            assert _source(frozenset(chosen | extra))[1] == fields


# ---------------------------------------------------------------- the twin across mode changes


def _mode_configs() -> Any:
    from hypothesis import strategies as st

    @st.composite
    def configs(draw: st.DrawFn) -> dict[str, Any]:
        lo = draw(st.floats(min_value=-5.0, max_value=0.0))
        hi = draw(st.floats(min_value=0.0, max_value=5.0))
        cfg: dict[str, Any] = {
            "kp": draw(st.floats(min_value=0.0, max_value=20.0)),
            "ki": draw(st.floats(min_value=0.0, max_value=20.0)),
            "kd": draw(st.floats(min_value=0.0, max_value=1.0)),
            "output_limits": (lo, hi) if draw(st.booleans()) else (None, None),
            "anti_windup": draw(st.sampled_from(["none", "clamp", "conditional"])),
            "setpoint_weight": draw(st.sampled_from([1.0, 0.5])),
            "feedforward": draw(st.floats(min_value=-2.0, max_value=2.0)),
        }
        if draw(st.booleans()):
            cfg["output_rate_limit"] = draw(st.floats(min_value=0.5, max_value=200.0))
        if draw(st.booleans()):
            cfg["derivative_cutoff_hz"] = draw(st.floats(min_value=1.0, max_value=100.0))
        if draw(st.booleans()):
            cfg["starting_output"] = draw(st.floats(min_value=-6.0, max_value=6.0))
        return cfg

    return configs()


def _mode_ops() -> Any:
    from hypothesis import strategies as st

    moderate = st.floats(min_value=-3.0, max_value=3.0)
    update = st.tuples(st.just("u"), moderate, moderate, st.floats(min_value=1e-3, max_value=0.05))
    mode = st.tuples(st.just("m"), st.booleans(), st.one_of(st.none(), moderate))
    manual = st.tuples(st.just("o"), moderate)
    return st.lists(st.one_of(update, update, update, mode, manual), min_size=1, max_size=60)


def test_mode_changes_agree_with_the_twin() -> None:
    from hypothesis import HealthCheck, given, settings

    @settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(cfg=_mode_configs(), ops=_mode_ops())
    def check(cfg: dict[str, Any], ops: list[tuple[Any, ...]]) -> None:
        pid = PID(**cfg)
        twin = TwinPID(**cfg)
        for op in ops:
            if op[0] == "u":
                _, sp, y, dt = op
                assert pid.update(sp, y, dt) == pytest.approx(
                    twin.update(sp, y, dt), rel=1e-9, abs=1e-9
                )
                assert pid.integral == pytest.approx(twin.integral, rel=1e-9, abs=1e-9)
            elif op[0] == "m":
                pid.set_auto_mode(op[1], last_output=op[2])
                twin.set_auto_mode(op[1], last_output=op[2])
            else:
                pid.manual_output = op[1]
                twin.set_manual_output(op[1])

    check()


def test_a_wrong_type_on_the_first_clocked_call_changes_nothing() -> None:
    # GIVEN a loop run with explicit dt, then switched to the clock (its first clocked call
    # restarts the derivative) WHEN that call gets a bool THEN TypeError and the state is intact
    now = [0.0]
    pid = PID(1.0, 1.0, 0.1, derivative_cutoff_hz=10.0, clock=lambda: now[0])
    for m in (0.0, 0.1, 0.2):
        pid.update(1.0, m, DT)
    before = state_of(pid)
    with pytest.raises(TypeError, match="measurement"):
        pid.update(1.0, "0.3")
    assert state_of(pid) == before


def test_a_float32_dt_does_not_make_the_state_float32() -> None:
    np = pytest.importorskip("numpy")
    p = PID(1.0, 0.5, 0.01)
    p.update(1.0, 0.5, np.float32(0.01))
    outs = [p.update(1.0, 0.5, 0.01) for _ in range(3)]
    assert type(p.integral) is float and all(type(u) is float for u in outs)
    q = PID(1.0, 0.5, 0.01)
    q.update(1.0, 0.5, 0.01)  # the same first dt as a float: the same result
    assert q.update(1.0, 0.5, 0.01) == pytest.approx(outs[0], rel=1e-6)
