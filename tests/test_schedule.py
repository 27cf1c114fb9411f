"""GainSchedule and PID(schedule=...): interpolation, validation, bumpless gain changes, and a
bad scheduling variable that holds the last gains and counts a fault."""

from __future__ import annotations

import inspect
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robustpid import PID, Cascade, GainSchedule, Level
from robustpid.pid import FAULT_NONE, FAULT_SCHEDULE, FAULT_SCHEDULE_RANGE

TABLE = GainSchedule([0.7, 0.85, 1.0], kp=[3.0, 2.4, 2.0], ki=[1.5, 1.2, 1.0], kd=0.1)


def test_the_table_interpolates_linearly_and_clamps() -> None:
    assert TABLE.gains_at(0.7) == (3.0, 1.5, 0.1, None)
    assert TABLE.gains_at(1.0) == (2.0, 1.0, 0.1, None)
    kp, ki, kd, b = TABLE.gains_at(0.925)
    assert (kp, ki, kd, b) == (pytest.approx(2.2), pytest.approx(1.1), 0.1, None)
    assert TABLE.gains_at(0.1) == TABLE.gains_at(0.7)
    assert TABLE.gains_at(7.0) == TABLE.gains_at(1.0)
    assert TABLE.range == (0.7, 1.0)
    assert TABLE.tolerance == pytest.approx(0.03)  # 10 % of the span by default
    weighted = GainSchedule([0.0, 1.0], kp=1.0, setpoint_weight=[0.0, 1.0])
    assert weighted.gains_at(0.25) == (1.0, 0.0, 0.0, 0.25)


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-10.0, 10.0))
def test_the_gains_are_continuous_and_between_their_neighbours(x: float) -> None:
    kp, ki, _, _ = TABLE.gains_at(x)
    assert 2.0 <= kp <= 3.0 and 1.0 <= ki <= 1.5
    kp2, _, _, _ = TABLE.gains_at(x + 1e-9)
    assert abs(kp2 - kp) <= 4.0 * 1e-9 + 1e-15  # the steepest segment: 0.6 / 0.15


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"breakpoints": [1.0, 1.0], "kp": 1.0}, ValueError, "strictly increasing"),
        ({"breakpoints": [1.0, 0.5], "kp": 1.0}, ValueError, r"breakpoints\[1\] = 0.5 follows"),
        ({"breakpoints": [0.0, math.nan], "kp": 1.0}, ValueError, r"breakpoints\[1\]"),
        ({"breakpoints": [0.0, math.inf], "kp": 1.0}, ValueError, r"breakpoints\[1\]"),
        ({"breakpoints": [0.0], "kp": 1.0}, ValueError, "at least two"),
        ({"breakpoints": 3.0, "kp": 1.0}, TypeError, "breakpoints must be a sequence"),
        ({"breakpoints": [0.0, 1.0], "kp": [1.0, -2.0]}, ValueError, r"kp\[1\] must be >= 0"),
        ({"breakpoints": [0.0, 1.0], "kp": [1.0, 2.0, 3.0]}, ValueError, "3 values for 2"),
        ({"breakpoints": [0.0, 1.0], "kp": 1.0, "ki": [math.nan, 1.0]}, ValueError, r"ki\[0\]"),
        ({"breakpoints": [0.0, 1.0], "kp": 1.0, "kd": [True, 1.0]}, TypeError, r"kd\[0\]"),
        ({"breakpoints": [0.0, 1.0], "kp": 1.0, "tolerance": -1.0}, ValueError, "tolerance"),
    ],
)
def test_the_table_is_validated(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        GainSchedule(**kwargs)


def test_pid_refuses_what_is_not_a_schedule() -> None:
    with pytest.raises(TypeError, match=r"schedule must be a robustpid\.GainSchedule"):
        PID(1.0, schedule={0.0: 1.0})  # type: ignore[arg-type]


def test_a_gain_change_is_bumpless() -> None:
    # a PI loop held at one error; the scheduling variable steps at the last tick
    pid = PID(1.0, 1.0, 0.0, schedule=TABLE, output_limits=(-50.0, 50.0))
    for _ in range(50):
        before = pid.update(1.0, 0.2, 0.01, schedule_value=1.0)
    integral = pid.integral
    after = pid.update(1.0, 0.2, 0.01, schedule_value=0.7)
    assert pid.tunings == (3.0, 1.5, 0.1)
    # the command moves only by the new integration step, not by (kp1 - kp0) * e = 0.8
    assert after - before == pytest.approx(1.5 * 0.8 * 0.01, rel=1e-9)
    # without the re-seed (a controller with the new gains and the old integral) it would jump
    fresh = PID(3.0, 1.5, 0.1)
    fresh.integral = integral
    assert fresh.update(1.0, 0.2, 0.01) - before == pytest.approx(0.8 + 0.012)


def test_a_gain_change_at_every_tick_is_bumpless_while_the_error_holds() -> None:
    pid = PID(1.0, 1.0, 0.0, schedule=TABLE)
    last = pid.update(1.0, 0.4, 0.01, schedule_value=1.0)
    for k in range(1, 301):
        x = 1.0 - 0.001 * k  # battery sag: 1.0 -> 0.7 over 3 s
        u = pid.update(1.0, 0.4, 0.01, schedule_value=x)
        ki = pid.tunings[1]
        assert u - last == pytest.approx(ki * 0.6 * 0.01, rel=1e-6)
        last = u
    assert pid.tunings == (3.0, 1.5, 0.1)


def test_a_nonfinite_variable_holds_the_gains_and_counts_a_fault() -> None:
    pid = PID(1.0, 1.0, 0.0, schedule=TABLE)
    pid.update(1.0, 0.0, 0.01, schedule_value=0.85)
    gains = pid.tunings
    for bad in (math.nan, math.inf, -math.inf):
        last = pid.last_output
        u = pid.update(1.0, 0.5, 0.01, schedule_value=bad)
        assert pid.tunings == gains
        assert u != last  # the command is computed (with the held gains), not held
        c = pid.components
        assert c.p == gains[0] * 0.5 and u == pytest.approx(c.p + c.i + c.d)
    assert pid.fault_count == 3 and pid.last_fault == FAULT_SCHEDULE
    with pytest.raises(TypeError, match="schedule_value"):
        pid.update(1.0, 0.5, 0.01, schedule_value=True)
    with pytest.raises(TypeError, match="schedule_value"):
        pid.update(1.0, 0.5, 0.01, schedule_value="0.9")  # type: ignore[arg-type]


def test_out_of_range_clamps_within_the_tolerance_and_faults_beyond() -> None:
    pid = PID(1.0, 1.0, 0.0, schedule=TABLE)
    pid.update(1.0, 0.0, 0.01, schedule_value=0.68)  # 0.02 below: clamped, no fault
    assert pid.tunings == (3.0, 1.5, 0.1) and pid.fault_count == 0
    assert pid.last_fault == FAULT_NONE
    pid.update(1.0, 0.0, 0.01, schedule_value=1.02)
    assert pid.tunings == (2.0, 1.0, 0.1) and pid.fault_count == 0
    pid.update(1.0, 0.0, 0.01, schedule_value=0.5)  # 0.2 below (tolerance 0.03): a bad reading
    assert pid.tunings == (2.0, 1.0, 0.1)
    assert pid.fault_count == 1 and pid.last_fault == FAULT_SCHEDULE_RANGE
    wide = PID(1.0, schedule=GainSchedule([0.0, 1.0], kp=[1.0, 2.0], tolerance=math.inf))
    wide.update(0.0, 0.0, 0.01, schedule_value=-1e300)
    assert wide.tunings[0] == 1.0 and wide.fault_count == 0


def test_without_a_schedule_the_law_has_no_schedule_parameter() -> None:
    plain = PID(1.0, 1.0)
    assert "sched" not in plain._features()
    assert "schedule_value" not in inspect.signature(type(plain).update).parameters
    assert "schedule_value" in inspect.signature(type(PID(1.0, schedule=TABLE)).update).parameters
    with pytest.raises(TypeError, match="schedule_value"):
        plain.update(1.0, 0.0, 0.01, schedule_value=0.9)  # type: ignore[call-arg]


def test_the_call_form_and_the_clocked_update_take_the_variable() -> None:
    t = [0.0]
    pid = PID(1.0, 1.0, schedule=TABLE, setpoint=1.0, clock=lambda: t[0])
    pid(0.0, 0.01, schedule_value=0.7)
    assert pid.tunings == (3.0, 1.5, 0.1)
    pid.update(1.0, 0.0, schedule_value=1.0)  # dt=None: the clock's first call
    assert pid.tunings == (2.0, 1.0, 0.1)


def test_a_cascade_level_takes_a_schedule() -> None:
    outer = Level("altitude", PID(1.0, output_limits=(-2.0, 2.0)), 50.0)
    inner = Level("velocity", PID(1.0, 0.5, output_limits=(0.0, 1.0)), 100.0, schedule=TABLE)
    assert inner.schedule is TABLE and outer.schedule is None
    cascade = Cascade([outer, inner])
    cascade.update(1.0, [0.0, 0.0], dt=0.01, schedule_value=0.7)
    assert inner.pid.tunings == (3.0, 1.5, 0.1) and outer.pid.tunings == (1.0, 0.0, 0.0)
    cascade.update(1.0, [0.0, 0.0], dt=0.01, schedule_value=[None, 1.0])
    assert inner.pid.tunings == (2.0, 1.0, 0.1)
    cascade.update(1.0, [0.0, 0.0], dt=0.01, schedule_value=math.nan)
    assert inner.pid.fault_count == 1 and inner.pid.last_fault == FAULT_SCHEDULE
    with pytest.raises(ValueError, match="one entry"):
        cascade.update(1.0, [0.0, 0.0], dt=0.01, schedule_value=[1.0])
    with pytest.raises(ValueError, match="not to both"):
        Level("v", PID(1.0, schedule=TABLE), 100.0, schedule=TABLE)
    with pytest.raises(TypeError, match="schedule must be"):
        Level("v", PID(1.0), 100.0, schedule=[1.0])  # type: ignore[arg-type]


def test_gains_set_by_hand_last_until_the_next_schedule_value() -> None:
    pid = PID(1.0, 1.0, 0.0, schedule=TABLE)
    pid.update(1.0, 0.0, 0.01, schedule_value=0.85)
    pid.tunings = (5.0, 0.0, 0.0)
    pid.update(1.0, 0.0, 0.01)  # no value: the hand-set gains run
    assert pid._gains[:3] == (5.0, 0.0, 0.0)
    pid.update(1.0, 0.0, 0.01, schedule_value=0.85)  # the same value as before: the table again
    assert pid.tunings == pytest.approx((2.4, 1.2, 0.1))
