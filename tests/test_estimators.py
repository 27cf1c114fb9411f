"""The estimators of robustpid.filters against analytic signals, their fault policy and checks.

ComplementaryFilter, AttitudeComplementaryFilter and RateEstimator: exact where the maths says
they are (a ramp's rate and angle for any sequence of dt, a constant rate's rotation), within
their known response elsewhere (a sinusoid's rate), the bias as documented, a bad sample held
and counted, every argument checked. The pinned figures of benchmarks/bench_estimators.py (the
README's table) are rerun at the end (slow).
"""

from __future__ import annotations

import cmath
import importlib.util
import math
import os
import random
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import robustpid.filters
from robustpid.filters import (
    FAULT_DT,
    FAULT_NONE,
    FAULT_SAMPLE,
    AttitudeComplementaryFilter,
    ComplementaryFilter,
    LowPass,
    RateEstimator,
    cutoff_from_time_constant,
)

ROOT = Path(__file__).resolve().parents[1]
BAD_NUMBERS: tuple[object, ...] = (math.nan, math.inf, -math.inf, -1.0, 0.0, True, "1", None)


def jittered(n: int, dt: float, seed: int = 0, spread: float = 0.5) -> list[float]:
    rng = random.Random(seed)
    return [dt * (1.0 - spread + 2.0 * spread * rng.random()) for _ in range(n)]


def load_benchmark(name: str) -> Any:
    path = ROOT / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_the_estimators_are_filters_names() -> None:
    for name in ("ComplementaryFilter", "AttitudeComplementaryFilter", "RateEstimator"):
        assert name in robustpid.filters.__all__
        assert getattr(robustpid.filters, name).__module__ == "robustpid._estimators"


# ----------------------------------------------------------------------------- RateEstimator


@pytest.mark.parametrize("damping", [0.5, 1.0, 2.0])
def test_a_ramps_rate_is_exact_after_the_transients(damping: float) -> None:
    est = RateEstimator(15.0, damping)
    rate = 0.0
    for k in range(3000):
        rate = est.update(0.3 + 1.7 * k * 0.001, 0.001)
    assert rate == pytest.approx(1.7, abs=1e-9)
    assert est.position == pytest.approx(0.3 + 1.7 * 2999 * 0.001, abs=1e-9)


def test_dt_jitter_gives_the_same_rate_as_a_fixed_dt_for_a_ramp() -> None:
    fixed, jitter = RateEstimator(20.0), RateEstimator(20.0)
    for k in range(3000):
        r_fixed = fixed.update(-2.5 * k * 0.001, 0.001)
    t = 0.0
    for dt in jittered(3000, 0.001, seed=3, spread=0.9):
        t += dt
        r_jitter = jitter.update(-2.5 * t, dt)
    assert r_fixed == pytest.approx(-2.5, abs=1e-9)
    assert r_jitter == pytest.approx(r_fixed, abs=1e-9)


@pytest.mark.parametrize(("freq", "dt", "damping"), [(3.0, 1e-3, 1.0), (1.0, 1e-3, 0.7),
                                                     (8.0, 2e-3, 1.5)])  # fmt: skip
def test_a_sinusoids_rate_has_the_filters_known_gain_and_lag(
    freq: float, dt: float, damping: float
) -> None:
    bw = 12.0
    est = RateEstimator(bw, damping)
    g = est.response(freq, dt)
    w = 2.0 * math.pi * freq
    worst = 0.0
    for k in range(8000):
        t = k * dt
        rate = est.update(0.2 * math.sin(w * t), dt)
        if k > 6000:  # the transients (a few 1 / (zeta w)) are gone
            expected = abs(g) * 0.2 * math.sin(w * t + cmath.phase(g))
            worst = max(worst, abs(rate - expected))
    assert worst < 1e-9
    # and the discrete response is the continuous tracker's, s w^2 / (s^2 + 2 zeta w s + w^2),
    # to within pi f dt
    s, wn = 1j * w, 2.0 * math.pi * bw
    ideal = s * wn * wn / (s * s + 2.0 * damping * wn * s + wn * wn)
    assert abs(g / ideal - 1.0) < math.pi * freq * dt
    # below the tracker's bandwidth the estimate lags the true rate
    assert -math.pi / 2 < cmath.phase(g / (1j * w)) < 0.0


@pytest.mark.parametrize("damping", [0.3, 1.0, 3.0])
def test_the_gains_put_the_poles_at_the_exact_image_of_the_continuous_ones(damping: float) -> None:
    est = RateEstimator(10.0, damping)
    wn = 2.0 * math.pi * 10.0
    roots = [(-damping + cmath.sqrt(damping * damping - 1.0)) * wn,
             (-damping - cmath.sqrt(damping * damping - 1.0)) * wn]  # fmt: skip
    for dt in (1e-4, 1e-3, 0.01, 0.05):
        alpha, beta = est.gains(dt)
        z1, z2 = (cmath.exp(r * dt) for r in roots)
        # z^2 - (2 - alpha - beta) z + (1 - alpha) = (z - z1)(z - z2)
        assert 1.0 - alpha == pytest.approx((z1 * z2).real, rel=1e-12, abs=1e-15)
        assert 2.0 - alpha - beta == pytest.approx((z1 + z2).real, rel=1e-12, abs=1e-15)


def test_the_rate_stays_bounded_for_any_sequence_of_dt() -> None:
    rng = random.Random(5)
    for damping in (0.2, 1.0, 4.0):
        est = RateEstimator(30.0, damping)
        t = 0.0
        for _ in range(5000):
            dt = 10.0 ** rng.uniform(-5.0, 1.0)
            t += dt
            rate = est.update(math.sin(t) + rng.uniform(-0.01, 0.01), dt)
            assert math.isfinite(rate)
            assert abs(est.position) < 10.0


def test_white_noise_reaches_the_rate_as_documented() -> None:
    # sigma sqrt(w^3 dt / 4) for zeta = 1, against sigma sqrt(2) / dt for a finite difference
    rng = random.Random(11)
    dt, sigma, bw = 1e-3, 1e-3, 10.0
    est = RateEstimator(bw)
    sq, n = 0.0, 0
    for k in range(60_000):
        r = est.update(rng.gauss(0.0, sigma), dt)
        if k > 2000:
            sq += r * r
            n += 1
    w = 2.0 * math.pi * bw
    assert math.sqrt(sq / n) == pytest.approx(sigma * math.sqrt(w**3 * dt / 4.0), rel=0.1)


def test_a_bad_sample_or_dt_holds_the_rate_and_leaves_the_state_untouched() -> None:
    clean, faulty = RateEstimator(20.0), RateEstimator(20.0)
    for k in range(300):
        x = math.sin(0.01 * k)
        r_clean = clean.update(x, 0.001)
        r_faulty = faulty.update(x, 0.001)
        if k == 150:
            for sample, dt, cause in ((math.nan, 0.001, FAULT_SAMPLE),
                                      (math.inf, 0.001, FAULT_SAMPLE), (x, 0.0, FAULT_DT),
                                      (x, -1e-3, FAULT_DT), (x, math.nan, FAULT_DT),
                                      (math.nan, math.inf, FAULT_DT)):  # fmt: skip
                assert faulty.update(sample, dt) == r_faulty
                assert faulty.last_fault == cause
    assert r_faulty == r_clean and faulty.position == clean.position
    assert faulty.fault_count == 6 and clean.fault_count == 0
    faulty.reset()
    assert faulty.fault_count == 0 and faulty.last_fault == FAULT_NONE and faulty.value == 0.0
    assert faulty.update(5.0, 0.001) == 0.0 and faulty.position == 5.0  # started again


def test_an_overflowing_update_is_a_fault() -> None:
    est = RateEstimator(20.0)
    est.update(-1.7e308, 1e-3)
    assert est.update(1.7e308, 1e-3) == 0.0
    assert est.fault_count == 1


@pytest.mark.parametrize("name", ["bandwidth_hz", "damping"])
@pytest.mark.parametrize("value", BAD_NUMBERS)
def test_the_rate_estimator_refuses_a_bad_setting(name: str, value: object) -> None:
    kwargs: dict[str, Any] = {"bandwidth_hz": 10.0, "damping": 1.0, name: value}
    with pytest.raises((TypeError, ValueError), match=name):
        RateEstimator(**kwargs)


def test_the_rate_estimator_refuses_a_wrong_type_at_run_time() -> None:
    est = RateEstimator(10.0)
    with pytest.raises(TypeError, match="dt"):
        est.update(1.0, True)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="sample"):
        est.update("1.0", 0.001)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="frequency_hz"):
        est.response(600.0, 1e-3)  # above Nyquist
    with pytest.raises(ValueError, match="dt"):
        est.gains(0.0)
    assert est.fault_count == 0


# ----------------------------------------------------------------------------- ComplementaryFilter


@pytest.mark.parametrize("bias_tau", [None, 2.0])
def test_the_complementary_filter_tracks_a_ramp_exactly_under_jitter(
    bias_tau: float | None,
) -> None:
    cf = ComplementaryFilter(0.3, bias_time_constant=bias_tau)
    t = 0.0
    value = cf.update(0.1, 0.8, 0.001)
    for dt in jittered(4000, 0.001, seed=7, spread=0.9):
        t += dt
        value = cf.update(0.1 + 0.8 * t, 0.8, dt)
        assert value == pytest.approx(0.1 + 0.8 * t, abs=1e-12)
    assert cf.bias == pytest.approx(0.0, abs=1e-9)


def test_with_no_rate_the_blend_is_the_exact_low_pass_of_the_time_constant() -> None:
    # one home: the blend per step is LowPass's exact alpha for the cutoff 1 / (2 pi tau)
    tau = 0.05
    cf = ComplementaryFilter(tau)
    lp = LowPass(cutoff_from_time_constant(tau))
    rng = random.Random(2)
    for dt in jittered(500, 0.004, seed=1, spread=0.9):
        x = rng.uniform(-1.0, 1.0)
        assert cf.update(x, 0.0, dt) == pytest.approx(lp.apply(x, dt), abs=1e-14)


def test_a_gyro_bias_leaves_the_documented_offset_without_a_bias_estimate() -> None:
    tau, dt, bias, angle = 0.2, 0.002, 0.05, 0.3
    cf = ComplementaryFilter(tau)
    for _ in range(5000):
        value = cf.update(angle, bias, dt)  # a still sensor: the rate reads its bias
    offset = cf.bias_offset(bias, dt)
    assert value - angle == pytest.approx(offset, rel=1e-9)
    assert offset == pytest.approx(bias * tau, rel=0.01)  # about b tau for dt << tau


@pytest.mark.parametrize("dt", [0.001, 0.02, 5.0])
def test_with_a_bias_estimate_the_steady_state_is_the_true_angle(dt: float) -> None:
    # dt = 5 s is 25 tau and twice the bias time constant: the loop is stable for any dt
    cf = ComplementaryFilter(0.2, bias_time_constant=2.5)
    steps = int(60.0 / dt) + 50
    t = 0.0
    for _ in range(steps):
        t += dt
        value = cf.update(0.4 + 0.1 * t, 0.1 + 0.05, dt)  # a ramp, read by a biased gyro
    assert value == pytest.approx(0.4 + 0.1 * t, abs=1e-9)
    assert cf.bias == pytest.approx(0.05, abs=1e-9)


def test_without_an_angle_sample_the_filter_integrates_the_rate() -> None:
    cf = ComplementaryFilter(0.5, initial=1.0)
    assert cf.update(None, 2.0, 0.01) == pytest.approx(1.02)
    assert cf.update(None, -1.0, 0.02) == pytest.approx(1.0)
    fresh = ComplementaryFilter(0.5)
    assert fresh.update(None, 2.0, 0.01) == 0.0  # nothing to start from yet
    assert fresh.update(0.5, 2.0, 0.01) == 0.5 and fresh.fault_count == 0


def test_a_heading_takes_the_short_way_round() -> None:
    cf = ComplementaryFilter(0.1, wrap=True, initial=math.pi - 0.05)
    for _ in range(2000):
        value = cf.update(-math.pi + 0.05, 0.0, 0.001)  # 0.1 rad away across +-pi
    assert value == pytest.approx(-math.pi + 0.05, abs=1e-9)
    assert -math.pi < value <= math.pi
    plain = ComplementaryFilter(0.1, initial=math.pi - 0.05)
    for _ in range(10):
        plain.update(-math.pi + 0.05, 0.0, 0.001)
    assert plain.value < 3.0  # without wrap the estimate crosses the circle the long way


def test_a_bad_sample_holds_the_angle_and_is_counted() -> None:
    cf = ComplementaryFilter(0.5, bias_time_constant=5.0)
    cf.update(0.2, 0.0, 0.01)
    before = (cf.value, cf.bias)
    for angle, rate, dt, cause in ((math.nan, 0.0, 0.01, FAULT_SAMPLE),
                                   (0.1, math.inf, 0.01, FAULT_SAMPLE),
                                   (0.1, 0.0, 0.0, FAULT_DT), (0.1, 0.0, math.nan, FAULT_DT),
                                   (math.nan, 0.0, -1.0, FAULT_DT)):  # fmt: skip
        assert cf.update(angle, rate, dt) == before[0]
        assert cf.last_fault == cause
    assert (cf.value, cf.bias) == before and cf.fault_count == 5
    with pytest.raises(TypeError, match="dt"):
        cf.update(0.1, 0.0, True)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="rate"):
        cf.update(0.1, "0", 0.01)  # type: ignore[arg-type]
    cf.reset(0.7)
    assert cf.value == 0.7 and cf.bias == 0.0 and cf.fault_count == 0


@pytest.mark.parametrize("value", BAD_NUMBERS)
@pytest.mark.parametrize("name", ["time_constant", "bias_time_constant", "initial"])
def test_the_complementary_filter_refuses_a_bad_setting(name: str, value: object) -> None:
    optional = name != "time_constant"
    if value is None and optional:
        ComplementaryFilter(0.5, **{name: value})  # None: no bias estimate / the first sample
        return
    if name == "initial" and value in (-1.0, 0.0):
        assert ComplementaryFilter(0.5, initial=value).value == value  # any finite angle
        return
    kwargs: dict[str, Any] = {name: value}
    tau = kwargs.pop("time_constant", 0.5)
    with pytest.raises((TypeError, ValueError), match=name):
        ComplementaryFilter(tau, **kwargs)
    with pytest.raises(TypeError, match="wrap"):
        ComplementaryFilter(0.5, wrap=1)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- attitude


def qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def up_in_body(q: tuple[float, ...], g: float = 9.80665) -> tuple[float, float, float]:
    # R(q)^T (0, 0, g) by rotating the vector with the conjugate quaternion
    w, x, y, z = q
    conj = (w, -x, -y, -z)
    _, vx, vy, vz = qmul(qmul(conj, (0.0, 0.0, 0.0, g)), q)
    return (vx, vy, vz)


def same_rotation(a: tuple[float, ...], b: tuple[float, ...], tol: float) -> None:
    dot = abs(sum(x * y for x, y in zip(a, b, strict=True)))
    assert dot == pytest.approx(1.0, abs=tol), (a, b)


@pytest.mark.parametrize("with_accel", [False, True])
def test_a_constant_rate_rotates_the_quaternion_as_the_analytic_rotation(with_accel: bool) -> None:
    q0 = (math.cos(0.2), math.sin(0.2) * 0.6, 0.0, math.sin(0.2) * 0.8)  # some tilted start
    omega = (0.7, -1.1, 0.4)  # [rad/s] in the body frame
    rate = math.sqrt(sum(c * c for c in omega))
    f = AttitudeComplementaryFilter(0.5, initial=q0)
    t = 0.0
    for dt in jittered(2000, 0.002, seed=4, spread=0.9):
        t += dt
        h = 0.5 * rate * t
        truth = qmul(q0, (math.cos(h), *(math.sin(h) * c / rate for c in omega)))
        # with the accelerometer consistent with the true attitude the correction is nil
        q = f.update(up_in_body(truth) if with_accel else None, omega, dt)
        same_rotation(q, truth, 1e-12)
    assert sum(c * c for c in q) == pytest.approx(1.0, abs=1e-15)


def test_the_tilt_relaxes_towards_gravity_with_the_time_constant_and_yaw_stays() -> None:
    tau, dt, roll = 0.4, 0.01, 0.3
    yaw = 1.0
    f = AttitudeComplementaryFilter(tau, initial=(math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))
    accel = (0.0, 9.80665 * math.sin(roll), 9.80665 * math.cos(roll))  # rolled by 0.3 rad
    for k in range(1, 101):
        f.update(accel, (0.0, 0.0, 0.0), dt)
        assert roll - f.roll == pytest.approx(roll * math.exp(-k * dt / tau), abs=1e-12)
        assert f.yaw == pytest.approx(yaw, abs=1e-12) and f.pitch == pytest.approx(0.0, abs=1e-12)


def test_the_first_accelerometer_sample_sets_roll_and_pitch() -> None:
    roll, pitch = -0.4, 0.25
    g = 9.80665
    accel = (-g * math.sin(pitch), g * math.sin(roll) * math.cos(pitch),
             g * math.cos(roll) * math.cos(pitch))  # fmt: skip
    f = AttitudeComplementaryFilter(1.0)
    assert f.update(None, (0.1, 0.0, 0.0), 0.01) == (1.0, 0.0, 0.0, 0.0)  # not started yet
    f.update(accel, (0.0, 0.0, 0.0), 0.01)
    assert (f.roll, f.pitch, f.yaw) == pytest.approx((roll, pitch, 0.0), abs=1e-12)
    assert up_in_body(f.quaternion) == pytest.approx(accel, abs=1e-12)


def test_an_accelerating_sample_beyond_the_tolerance_does_not_correct() -> None:
    f = AttitudeComplementaryFilter(0.2, acceleration_tolerance=0.1, initial=(1.0, 0, 0, 0))
    f.update((0.0, 5.0, 14.0), (0.0, 0.0, 0.0), 0.01)  # |a| = 1.5 g
    f.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01)  # free fall: no direction
    assert f.quaternion == (1.0, 0.0, 0.0, 0.0) and f.rejected_count == 2
    f.update((0.0, 1.0, 9.75), (0.0, 0.0, 0.0), 0.01)  # within 10 %: corrects
    assert f.roll > 0.0 and f.rejected_count == 2 and f.fault_count == 0


def test_the_upside_down_estimate_still_turns_towards_gravity() -> None:
    f = AttitudeComplementaryFilter(0.1, initial=(0.0, 1.0, 0.0, 0.0))  # rolled by pi
    for _ in range(300):
        f.update((0.0, 0.0, 9.81), (0.0, 0.0, 0.0), 0.01)
    assert abs(f.roll) < 1e-6 and abs(f.pitch) < 1e-6


def test_a_bad_attitude_sample_holds_the_estimate() -> None:
    f = AttitudeComplementaryFilter(0.5, initial=(1.0, 0.0, 0.0, 0.0))
    f.update((0.0, 1.0, 9.7), (0.1, 0.0, 0.0), 0.01)
    before = f.quaternion
    for accel, gyro, dt, cause in (((0.0, math.nan, 9.8), (0.0, 0.0, 0.0), 0.01, FAULT_SAMPLE),
                                   (None, (0.0, math.inf, 0.0), 0.01, FAULT_SAMPLE),
                                   (None, (0.0, 0.0, 0.0), 0.0, FAULT_DT),
                                   (None, (0.0, 0.0, 0.0), math.inf, FAULT_DT)):  # fmt: skip
        assert f.update(accel, gyro, dt) == before
        assert f.last_fault == cause
    assert f.fault_count == 4
    with pytest.raises(ValueError, match="gyro"):
        f.update(None, (0.0, 0.0), 0.01)
    with pytest.raises(TypeError, match="accel"):
        f.update("abc", (0.0, 0.0, 0.0), 0.01)  # type: ignore[arg-type]
    f.reset()
    assert f.quaternion == (1.0, 0.0, 0.0, 0.0) and f.fault_count == 0


@pytest.mark.parametrize("value", BAD_NUMBERS)
@pytest.mark.parametrize("name", ["time_constant", "gravity", "acceleration_tolerance"])
def test_the_attitude_filter_refuses_a_bad_setting(name: str, value: object) -> None:
    if value is None and name == "acceleration_tolerance":
        AttitudeComplementaryFilter(0.5, acceleration_tolerance=None)
        return
    kwargs: dict[str, Any] = {name: value}
    tau = kwargs.pop("time_constant", 0.5)
    with pytest.raises((TypeError, ValueError), match=name):
        AttitudeComplementaryFilter(tau, **kwargs)


@pytest.mark.parametrize("initial", [(0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (math.nan, 0, 0, 1)])
def test_the_attitude_filter_refuses_a_bad_initial_quaternion(initial: Any) -> None:
    with pytest.raises((TypeError, ValueError), match="initial"):
        AttitudeComplementaryFilter(0.5, initial=initial)


# ----------------------------------------------------------------------------- the benchmark

#: The README's table (benchmarks/bench_estimators.py, 5 episodes): quiet rms, all rms, IAE,
#: effort, as printed.
README_TABLE = {
    "differences": (0.4105, 0.4340, 0.7160, 5.811),
    "differences_lp20": (0.0475, 0.0776, 0.7058, 5.562),
    "gyro": (0.0508, 0.0508, 0.7056, 5.378),
    "estimator_10hz": (0.0662, 0.1692, 0.7059, 5.867),
    "estimator_20hz": (0.0318, 0.1071, 0.7084, 5.580),
    "estimator_40hz": (0.0464, 0.0790, 0.7088, 5.594),
}


def test_the_rate_sources_of_the_benchmark_are_what_they_say() -> None:
    pytest.importorskip("numpy")
    bench = load_benchmark("bench_estimators")
    diff = bench.make_rate_source("differences")
    assert diff(0.0, 9.0, 0.001) == 0.0 and diff(0.002, 9.0, 0.001) == pytest.approx(2.0)
    assert bench.make_rate_source("gyro")(0.0, 9.0, 0.001) == 9.0
    est = bench.make_rate_source("estimator_20hz")
    for k in range(3000):
        rate = est(0.5 * k * 0.001, 0.0, 0.001)
    assert rate == pytest.approx(0.5, abs=1e-9)


@pytest.mark.slow
def test_the_readme_figures_of_the_estimator_benchmark() -> None:
    pytest.importorskip("numpy")
    bench = load_benchmark("bench_estimators")
    report = bench.measure(5)
    table = bench.format_table(report)
    for r in report["rows"]:
        quiet, everything, iae, effort = README_TABLE[r["source"]]
        assert round(r["rate_rms_quiet_rad_s"], 4) == quiet, table
        assert round(r["rate_rms_all_rad_s"], 4) == everything, table
        assert round(r["iae_rad_s"], 4) == iae, table
        assert round(r["effort_n_m_s"], 3) == effort, table


def run_example(name: str, *args: str) -> str:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), env.get("PYTHONPATH")]))
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / name), *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    return proc.stdout


def test_the_example_shows_each_estimator_doing_its_job() -> None:
    out = run_example("estimators.py", "--seconds", "3")
    diff, est = (float(x) for x in re.findall(r"differences ([\d.]+) rad/s, RateEstimator ([\d.]+)",
                                               out)[0])  # fmt: skip
    assert est < diff / 5
    plain, debiased = (float(x) for x in re.findall(r"complementary ([\d.]+) rad, with bias "
                                                    r"estimate ([\d.]+)", out)[0])  # fmt: skip
    assert debiased < plain
    assert float(re.findall(r"([\d.e+-]+) from the analytic quaternion", out)[0]) < 1e-12
    tilt, start = (float(x) for x in re.findall(r"tilt ([\d.]+) deg \(from ([\d.]+)", out)[0])
    assert tilt == pytest.approx(start * math.exp(-2.0 / 0.5), rel=1e-3)
