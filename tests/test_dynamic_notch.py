"""The dynamic notch (robustpid.filters.DynamicNotch) and the gyro vibration model."""

from __future__ import annotations

import math
import random
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robustpid.filters import (
    FAULT_CENTER,
    FAULT_DT,
    FAULT_NONE,
    FAULT_SAMPLE,
    DynamicNotch,
    Notch,
)
from robustpid.plants import GyroVibration, Quadrotor

DT = 1e-3


def _sine(f: float, n: int, dt: float = DT, amp: float = 1.0) -> list[float]:
    return [amp * math.sin(2.0 * math.pi * f * k * dt) for k in range(n)]


def _amplitude(ys: list[float]) -> float:
    return max(abs(y) for y in ys)


# -- the spectrum ----------------------------------------------------------------------------


@pytest.mark.parametrize("f", [137.0, 237.4, 318.0])
def test_peak_found_within_a_bin(f: float) -> None:
    rng = random.Random(1)
    notch = DynamicNotch(100.0, 400.0, resolution_hz=15.0)
    for k in range(600):
        notch.apply(math.sin(2 * math.pi * f * k * DT) + 0.2 * rng.gauss(0.0, 1.0), DT)
    assert notch.peak_hz is not None
    assert abs(notch.peak_hz - f) < notch.resolution_hz
    # and the centre went there (at most 500 Hz/s, 0.6 s: far enough)
    assert abs(notch.center_hz - f) < notch.resolution_hz


def test_peak_found_under_dt_jitter() -> None:
    # the bank works on the true sample times: a jittered dt finds the same line
    rng = random.Random(2)
    notch = DynamicNotch(100.0, 400.0, resolution_hz=15.0)
    t = 0.0
    for _ in range(800):
        dt = DT * rng.uniform(0.7, 1.3)
        t += dt
        notch.apply(math.sin(2 * math.pi * 271.0 * t), dt)
    assert notch.peak_hz is not None
    assert abs(notch.peak_hz - 271.0) < notch.resolution_hz


def test_noise_alone_moves_nothing() -> None:
    # no line, no peak: the centre stays where it was
    rng = random.Random(3)
    notch = DynamicNotch(100.0, 400.0, initial_hz=180.0)
    for _ in range(2000):
        notch.apply(rng.gauss(0.0, 1.0), DT)
    assert notch.peak_hz is None
    assert notch.center_hz == 180.0


# -- the filter ------------------------------------------------------------------------------


def test_attenuation_at_the_centre_and_unity_away() -> None:
    notch = DynamicNotch(100.0, 400.0, initial_hz=200.0, q=3.0)
    out = [notch.apply(x, DT, center_hz=200.0) for x in _sine(200.0, 2000)]
    assert _amplitude(out[-300:]) < 0.01
    notch.reset()
    out = [notch.apply(x, DT, center_hz=200.0) for x in _sine(20.0, 2000)]
    assert abs(_amplitude(out[-300:]) - 1.0) < 0.02


def test_a_still_centre_is_the_notch() -> None:
    # one home: at a fixed centre each sample is exactly robustpid.filters.Notch's
    dyn = DynamicNotch(100.0, 400.0, initial_hz=250.0, q=4.0)
    ref = Notch(250.0, 250.0 / 4.0)
    rng = random.Random(4)
    for _ in range(500):
        x, dt = rng.uniform(-1, 1), DT * rng.uniform(0.8, 1.2)
        assert dyn.apply(x, dt, center_hz=250.0) == ref.apply(x, dt)


def test_harmonics_each_notched() -> None:
    dt = 1.0 / 2000.0
    notch = DynamicNotch(50.0, 200.0, harmonics=3, initial_hz=100.0)
    assert notch.centers_hz == (100.0, 200.0, 300.0)
    for f in (100.0, 200.0, 300.0):
        notch.reset()
        out = [notch.apply(x, dt, center_hz=100.0) for x in _sine(f, 4000, dt)]
        assert _amplitude(out[-400:]) < 0.02, f
    notch.reset()
    out = [notch.apply(x, dt, center_hz=100.0) for x in _sine(20.0, 4000, dt)]
    assert _amplitude(out[-400:]) > 0.9


def test_motor_mode_follows_a_moving_line() -> None:
    # the line sweeps 150 -> 300 Hz in 2 s (75 Hz/s); the notch placed from the "motor speed"
    # keeps it down, a static notch at the start does not
    n = 2000
    dyn = DynamicNotch(100.0, 400.0, initial_hz=150.0)
    fixed = Notch(150.0, 50.0)
    phase = 0.0
    out_dyn, out_fixed = [], []
    for k in range(n):
        f = 150.0 + 75.0 * k * DT
        phase += 2 * math.pi * f * DT
        x = math.sin(phase)
        out_dyn.append(dyn.apply(x, DT, center_hz=f))
        out_fixed.append(fixed.apply(x, DT))
    assert _amplitude(out_dyn[-500:]) < 0.05
    assert _amplitude(out_fixed[-500:]) > 0.9


def test_centre_moves_at_a_bounded_rate() -> None:
    rng = random.Random(5)
    notch = DynamicNotch(100.0, 400.0, max_rate_hz_s=200.0, initial_hz=100.0)
    prev = notch.center_hz
    for k in range(3000):
        dt = DT * rng.uniform(0.5, 1.5)
        notch.apply(rng.uniform(-1, 1), dt, center_hz=400.0 if (k // 1000) % 2 == 0 else 100.0)
        assert abs(notch.center_hz - prev) <= 200.0 * dt * (1 + 1e-12)
        prev = notch.center_hz
    # and it gets there: 1.5 s at 200 Hz/s covers the 300 Hz
    for _ in range(1600):
        notch.apply(0.0, DT, center_hz=400.0)
    assert notch.center_hz == 400.0


def test_target_clamped_to_the_range() -> None:
    notch = DynamicNotch(100.0, 400.0, max_rate_hz_s=1e6)
    notch.apply(0.0, DT, center_hz=1000.0)
    assert notch.target_hz == 400.0 == notch.center_hz
    notch.apply(0.0, DT, center_hz=1.0)
    assert notch.target_hz == 100.0 == notch.center_hz


# -- stability while the centre moves ---------------------------------------------------------


def _update_matrix(stage: Notch) -> np.ndarray:
    # the stage's state update with no input: s -> M s (see Notch.apply)
    d = stage._a1
    g = stage._a2 / d
    return np.array([[2 * d - 1, -2 * g * d], [2 * g * d, 1 - 2 * g * g * d]])


def test_every_design_is_a_contraction_of_one_norm() -> None:
    # the proof's core: for every centre, width and dt, the update is non-expansive in the same
    # (Euclidean) norm of the states, and two steps contract strictly; so changing the
    # coefficients between steps while keeping the states cannot make them grow
    rng = random.Random(6)
    for _ in range(2000):
        c = rng.uniform(1.0, 499.0)
        dt = rng.uniform(1e-4, 0.49 / c)
        q = rng.uniform(0.51, 20.0)
        a, b = Notch(c, c / q), Notch(rng.uniform(1.0, 0.49 / dt), 1.0)
        b = Notch(b.center_hz, b.center_hz / rng.uniform(0.51, 20.0))
        a._design(dt)
        b._design(dt)
        if a._passthrough or b._passthrough:
            continue
        ma, mb = _update_matrix(a), _update_matrix(b)
        assert np.linalg.norm(ma, 2) <= 1.0 + 1e-12
        assert np.linalg.norm(mb @ ma, 2) < 1.0


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    jitter=st.floats(0.0, 0.6),
    q=st.floats(0.6, 10.0),
    harmonics=st.integers(1, 3),
    spectrum=st.booleans(),
)
def test_bounded_output_while_the_centre_sweeps_under_jitter(
    seed: int, jitter: float, q: float, harmonics: int, spectrum: bool
) -> None:
    rng = random.Random(seed)
    notch = DynamicNotch(50.0, 450.0, q=q, harmonics=harmonics, max_rate_hz_s=5e4)
    peak = 0.0
    for _ in range(1500):
        dt = DT * (1.0 + jitter * rng.uniform(-1.0, 1.0))
        x = rng.choice((-1.0, 1.0)) if rng.random() < 0.3 else rng.uniform(-1.0, 1.0)
        centre = None if spectrum else rng.uniform(1.0, 600.0)
        y = notch.apply(x, dt, center_hz=centre)
        assert math.isfinite(y)
        peak = max(peak, abs(y))
    assert peak < 6.0
    assert notch.fault_count == 0


# -- validation and faults --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"min_hz": 0.0}, "min_hz"),
        ({"max_hz": 50.0}, "max_hz must be > min_hz"),
        ({"max_hz": math.inf}, "max_hz"),
        ({"q": 0.5}, "q must be > 0.5"),
        ({"harmonics": 0}, "harmonics"),
        ({"max_rate_hz_s": -1.0}, "max_rate_hz_s"),
        ({"resolution_hz": 200.0}, "resolution_hz must be at most"),
        ({"initial_hz": 500.0}, r"initial_hz must be in \[min_hz, max_hz\]"),
    ],
)
def test_validation_messages(kwargs: dict[str, float], match: str) -> None:
    args = {"min_hz": 100.0, "max_hz": 400.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        DynamicNotch(**args)  # type: ignore[arg-type]


def test_type_errors_name_the_parameter() -> None:
    with pytest.raises(TypeError, match="harmonics"):
        DynamicNotch(100.0, 400.0, harmonics=1.5)  # type: ignore[arg-type]
    notch = DynamicNotch(100.0, 400.0)
    with pytest.raises(TypeError, match="sample"):
        notch.apply("1", DT)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="center_hz"):
        notch.apply(1.0, DT, center_hz="200")  # type: ignore[arg-type]


def test_fault_policy_holds_the_output_and_counts() -> None:
    a = DynamicNotch(100.0, 400.0)
    b = DynamicNotch(100.0, 400.0)
    xs = [math.sin(0.7 * k) for k in range(300)]
    for k, x in enumerate(xs):
        ya = a.apply(x, DT, center_hz=220.0)
        if k == 150:
            held = b.apply(math.nan, DT, center_hz=220.0)
            assert held == b.value and b.last_fault == FAULT_SAMPLE
            assert b.apply(x, 0.0, center_hz=220.0) == held and b.last_fault == FAULT_DT
            assert b.apply(x, math.inf) == held
        yb = b.apply(x, DT, center_hz=220.0)
        assert ya == yb  # the bad samples left no trace
    assert a.fault_count == 0 and a.last_fault == FAULT_NONE
    assert b.fault_count == 3


def test_bad_centre_holds_the_target_and_filters() -> None:
    notch = DynamicNotch(100.0, 400.0, initial_hz=200.0)
    notch.apply(0.5, DT, center_hz=300.0)
    target = notch.target_hz
    y = notch.apply(0.5, DT, center_hz=math.nan)
    assert math.isfinite(y) and notch.target_hz == target
    notch.apply(0.5, DT, center_hz=-5.0)
    assert notch.fault_count == 2 and notch.last_fault == FAULT_CENTER
    notch.reset()
    assert notch.fault_count == 0 and notch.center_hz == 200.0


# -- the gyro vibration model -----------------------------------------------------------------


def test_vibration_off_by_default() -> None:
    plant = Quadrotor()
    assert plant.vibration is None
    x = plant.hover_state(1.0)
    x[10:13] = [0.1, -0.2, 0.3]
    y = plant.outputs(0.5, x, plant.hover_input())
    assert y[13:16] == [0.1, -0.2, 0.3]


def _gyro_trace(vib: GyroVibration, speed: float, n: int, dt: float) -> np.ndarray:
    plant = Quadrotor(vibration=vib)
    x = plant.hover_state(1.0)
    x[13:17] = [speed] * 4
    return np.array([plant.outputs(k * dt, x, plant.hover_input())[13] for k in range(n)])


def test_vibration_lines_at_the_rotor_speed_and_harmonics() -> None:
    speed = 1500.0  # rad/s: 238.7 Hz; 2x at 477.5 Hz; 3x at 716 Hz, beyond the 500 Hz Nyquist
    f1 = speed / (2 * math.pi)
    n, dt = 4000, 1e-3
    w = _gyro_trace(GyroVibration(noise_rad_s=0.0), speed, n, dt)
    spec = np.abs(np.fft.rfft(w * np.hanning(n)))
    freqs = np.fft.rfftfreq(n, dt)

    def level(f: float) -> float:
        return float(spec[np.abs(freqs - f) < 2.0].max())

    floor = float(np.median(spec))
    assert level(f1) > 1000 * floor
    assert level(2 * f1) > 1000 * floor
    assert level(1000.0 - 3 * f1 % 1000.0) < 10 * floor  # the 3x line is not aliased in
    # the amplitudes grow as the square of the speed
    fast = _gyro_trace(GyroVibration(noise_rad_s=0.0, sample_hz=1e5), 2 * speed, n, 1e-5)
    slow = _gyro_trace(GyroVibration(noise_rad_s=0.0, sample_hz=1e5), speed, n, 1e-5)
    assert np.max(np.abs(fast)) == pytest.approx(4 * np.max(np.abs(slow)), rel=0.1)


def test_vibration_noise_and_validation() -> None:
    w = _gyro_trace(GyroVibration(amplitudes_rad_s=(0.0,), noise_rad_s=0.02), 1862.0, 4000, 1e-3)
    assert np.std(w) == pytest.approx(0.02 * (1862.0 / Quadrotor().hover_rotor_speed) ** 2, rel=0.1)
    with pytest.raises(ValueError, match="amplitudes_rad_s"):
        GyroVibration(amplitudes_rad_s=())
    with pytest.raises(ValueError, match="noise_rad_s"):
        GyroVibration(noise_rad_s=-1.0)
    with pytest.raises(TypeError, match="vibration"):
        Quadrotor(vibration=0.1)  # type: ignore[arg-type]


# -- the measurement's figures (the README's) -------------------------------------------------


@pytest.mark.slow
def test_vibration_benchmark_figures() -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import bench_vibration

    runs = bench_vibration.measure()
    clean = runs["clean"]["rms_position_error_m"]
    for kind, (db, err_pct) in README_FIGURES.items():
        assert runs[kind]["hf_power_db"] == pytest.approx(db, abs=0.5), kind
        assert 100 * (runs[kind]["rms_position_error_m"] / clean - 1) == pytest.approx(
            err_pct, abs=1.0
        ), kind

    assert 100 * runs["none"]["saturated_share"] == pytest.approx(37.6, abs=2.0)
    assert 100 * runs["lines-only none"]["saturated_share"] == pytest.approx(24.8, abs=2.0)
    assert all(runs[k]["saturated_share"] < 0.001 for k in README_FIGURES if "none" not in k)

    def db(kind: str) -> float:
        return float(runs[kind]["hf_power_db"])

    # the README's claims: both dynamic modes at least 10 dB below no notch; on the lines alone
    # at least 10 dB below the static notch too; with the broadband noise less (its floor)
    for mode in ("dynamic", "motor"):
        assert db("none") - db(mode) >= 10.0
        assert db("lines-only static") - db(f"lines-only {mode}") >= 10.0
        assert 3.0 < db("static") - db(mode) < 10.0


# the README's figures (bench_vibration.py, seed 0): motor commands above 100 Hz [dB], rms
# position error against the no-vibration flight [%]
README_FIGURES = {
    "clean": (9.5, 0.0),
    "none": (62.9, 591.0),
    "static": (54.7, -5.8),
    "dynamic": (48.4, -5.2),
    "motor": (47.8, -2.4),
    "lines-only none": (62.0, 332.1),
    "lines-only static": (53.6, -0.1),
    "lines-only dynamic": (38.9, -2.2),
    "lines-only motor": (10.7, 0.3),
}
