"""PID(deadband=...) and PID(direction="reverse"): no integral drift inside the band, no jump at
its edge, and a reverse-acting controller that is exactly the negated loop."""

from __future__ import annotations

import math
import random
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robustpid import PID
from test_properties import configs, samples

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ---------------------------------------------------------------------------- deadband


def test_the_integral_does_not_drift_inside_the_band() -> None:
    pid = PID(2.0, 5.0, 0.1, deadband=0.2, output_limits=(-10.0, 10.0), derivative_cutoff_hz=5.0)
    pid.update(1.0, 0.0, 0.01)  # outside the band: the integral moves
    before = pid.integral
    assert before != 0.0
    rng = random.Random(3)
    for _ in range(20_000):  # 200 s of noise inside the band, biased to one side
        pid.update(1.0, 1.0 - rng.uniform(-0.05, 0.199), 0.01)
    assert pid.integral == before
    assert pid.components.p == 0.0
    # the same loop without a deadband drifts
    plain = PID(2.0, 5.0, 0.1, output_limits=(-10.0, 10.0), derivative_cutoff_hz=5.0)
    for _ in range(1000):
        plain.update(1.0, 1.0 - rng.uniform(-0.05, 0.199), 0.01)
    assert abs(plain.integral) > 1.0


@pytest.mark.parametrize("weight", [1.0, 0.5])
def test_no_jump_at_the_edge_of_the_band(weight: float) -> None:
    band, kp = 0.3, 4.0
    pid = PID(kp, 0.0, 0.0, deadband=band, setpoint_weight=weight)
    last = None
    # the P error crosses the band's edge, on both sides, in steps of 1e-6
    for k in range(-2000, 2001):
        e = band + k * 1e-6
        u = pid.update(e / weight, 0.0, 0.01)
        assert u == pytest.approx(kp * max(e - band, 0.0), abs=1e-12)
        if last is not None:
            assert abs(u - last) <= kp * 1e-6 * 1.001
        last = u
    for e in (-band - 1e-3, -band, -band + 1e-3):
        u = pid.update(e / weight, 0.0, 0.01)
        assert u == pytest.approx(kp * min(e + band, 0.0), abs=1e-12)


def test_the_derivative_sees_the_measurement_inside_the_band() -> None:
    pid = PID(1.0, 1.0, 0.5, deadband=1.0)
    pid.update(0.0, 0.0, 0.01)
    u = pid.update(0.0, 0.1, 0.01)  # inside the band: P and I are zero, D damps the motion
    c = pid.components
    assert c.p == 0.0 and c.i == 0.0
    assert c.d == pytest.approx(-0.5 * 0.1 / 0.01) and u == pytest.approx(c.d)


def test_a_nonfinite_measurement_inside_the_band_is_still_a_fault() -> None:
    pid = PID(1.0, 1.0, 0.0, deadband=1.0)
    u = pid.update(0.0, 0.1, 0.01, measurement_rate=0.0)
    assert pid.update(0.0, math.nan, 0.01, measurement_rate=0.0) == u
    assert pid.fault_count == 1


def test_deadband_is_checked_and_fixed() -> None:
    with pytest.raises(ValueError, match="deadband must be >= 0"):
        PID(1.0, deadband=-0.1)
    with pytest.raises(ValueError, match="deadband"):
        PID(1.0, deadband=math.inf)
    with pytest.raises(TypeError, match="deadband"):
        PID(1.0, deadband="0.1")  # type: ignore[arg-type]
    with pytest.raises(AttributeError, match="deadband is fixed"):
        PID(1.0).deadband = 0.1  # type: ignore[misc]
    assert "deadband" not in PID(1.0, deadband=0.0)._features()


def test_a_retune_inside_and_outside_the_band_is_bumpless() -> None:
    pid = PID(1.0, 1.0, 0.0, deadband=0.2)
    for _ in range(10):
        u = pid.update(1.0, 0.5, 0.01)
    pid.tunings = (3.0, 1.0, 0.0)
    v = pid.update(1.0, 0.5, 0.01)
    assert v - u == pytest.approx(1.0 * 0.3 * 0.01)  # the integration of one step only


# ---------------------------------------------------------------------------- reverse action


def _negated(cfg: dict[str, Any]) -> dict[str, Any]:
    # the direct loop whose negated command a reverse-acting cfg gives: limits, feed-forward
    # and every other value in output units negated
    out = dict(cfg)
    out["direction"] = "direct"
    for key in ("output_limits", "integral_limits"):
        if key in cfg:
            lo, hi = cfg[key]
            out[key] = (None if hi is None else -hi, None if lo is None else -lo)
    out["feedforward"] = -cfg.get("feedforward", 0.0)
    if cfg.get("starting_output") is not None:
        out["starting_output"] = -cfg["starting_output"]
    return out


@SETTINGS
@given(
    cfg=configs(),
    seq=samples,
    start=st.one_of(st.none(), st.floats(-3.0, 3.0)),
    report=st.sampled_from([None, 0.3, -0.4]),
)
def test_reverse_action_is_the_negated_loop(
    cfg: dict[str, Any], seq: list, start: float | None, report: float | None
) -> None:
    cfg.pop("error_map", None)  # (wrap_angle is odd except at +-pi)
    cfg["direction"] = "reverse"
    if start is not None:
        cfg["starting_output"] = start
    rev, ref = PID(**cfg), PID(**_negated(cfg))
    for k, (sp, y, dt, rate) in enumerate(seq):
        u = rev.update(sp, y, dt, rate)
        v = ref.update(sp, y, dt, rate)
        assert u == -v, k
        assert rev.integral == -ref.integral and rev.saturation == -ref.saturation
        if report is not None and k % 7 == 3:  # the actuator applied something else
            rev.track(u + report)
            ref.track(v - report)
        if k % 11 == 5:
            rev.set_saturation(1)
            ref.set_saturation(-1)
    assert rev.fault_count == ref.fault_count


def test_a_reverse_loop_with_the_gains_designed_negative_needs_no_wrapper() -> None:
    # a cooler: more command, lower temperature. Designed as u = -2 e - 0.5 int e, it is
    # PID(2, 0.5, direction="reverse") with the actuator's own limits (0..1)
    pid = PID(2.0, 0.5, direction="reverse", output_limits=(0.0, 1.0), anti_windup="clamp")
    temp, dt = 30.0, 0.1
    for _ in range(3000):
        u = pid.update(20.0, temp, dt)
        assert 0.0 <= u <= 1.0
        temp += dt * (0.1 * (35.0 - temp) - 3.0 * u)  # heat leaks in, the cooler takes it out
    assert temp == pytest.approx(20.0, abs=1e-3)
    assert pid.integral == pytest.approx(0.5, abs=1e-3)  # the cooling that holds 20 degrees
    # hot and saturated at full cooling for long: no windup, the command leaves the limit at once
    for _ in range(500):
        pid.update(20.0, 40.0, dt)
    assert pid.integral <= 1.0
    assert pid.update(20.0, 19.0, dt) < 1.0


def test_negative_gains_are_refused_with_the_way_to_reverse_action() -> None:
    with pytest.raises(ValueError, match=r'kp must be >= 0.*direction="reverse"'):
        PID(-1.0)
    with pytest.raises(ValueError, match=r'ki must be >= 0.*direction="reverse"'):
        PID(1.0, direction="reverse").ki = -0.5
    with pytest.raises(ValueError, match="direction must be one of"):
        PID(1.0, direction="backwards")
    with pytest.raises(AttributeError, match="direction is fixed"):
        PID(1.0).direction = "reverse"  # type: ignore[misc]


def test_reset_with_a_rate_and_components_keep_the_reverse_sign() -> None:
    rev, ref = PID(1.0, 0.0, 0.2, direction="reverse"), PID(1.0, 0.0, 0.2)
    rev.reset(measurement_rate=2.0)
    ref.reset(measurement_rate=2.0)
    assert rev.update(1.0, 0.5, 0.01) == -ref.update(1.0, 0.5, 0.01)
    assert rev.components.p == -ref.components.p and rev.components.d == -ref.components.d
