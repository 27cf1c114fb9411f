"""Truth tests of the analysis and the tuning from logs: simulated logs whose answer is known.

- A quadrotor's roll-rate loop (the 6-DOF Crazyflie plant, the PX4-style rate level of the
  cascade and its mixer, at 1 kHz, a noisy gyro) flown with random stick inputs (rate-setpoint
  steps and a chirp): the step response estimated from the log matches the true one (a direct
  step on the same simulated loop after a hover) within 5 % RMS; the plant identified from the
  log is the vehicle's (``1 / Ixx`` and the rotor lag).
- A bump test on a FOPDT rig (the tuning's model loop, its dead time as sensor latency):
  identified within 10 % on each parameter.
- Logs that hold no step response are refused, with the figures: a hover whose rate setpoint
  moves by 0.004 rad/s, a bench log whose setpoint moves while the vehicle sits still, too short
  a log.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from robustpid.analysis import step_metrics
from robustpid.analysis.closedloop import estimate_step_response, loop_report
from robustpid.controllers.quadrotor.mixer import Mixer
from robustpid.controllers.quadrotor.rate import RateControl
from robustpid.plants.quadrotor import Quadrotor, QuadrotorParams
from robustpid.tuning import FOPDT, amigo, model_loop, step_test
from robustpid.tuning.fromlog import identify_from_log, tune_from_log

DT = 0.001  # [s] the rate loop's period
GYRO_NOISE = 0.05  # [rad/s] white noise on the gyro
FLIGHT_S = 20.0  # [s]
PARAMS = QuadrotorParams()


def _fly(
    setpoint: np.ndarray,
    *,
    noise: float = 0.0,
    seed: int = 0,
    gust: np.ndarray | None = None,
    tick: Callable[[RateControl, int, float, float], None] | None = None,
    rate: RateControl | None = None,
) -> dict[str, np.ndarray]:
    """The roll-rate loop of the quadrotor flown with ``setpoint`` [rad/s], one value a tick.

    The gyro (roll rate plus white noise) is read before the rate level's update, whose torques
    the mixer turns into rotor speeds at the hover thrust; the plant integrates one tick. ``gust``
    is a roll torque [N m] on the body; ``tick(rate_control, k, measured, setpoint)`` is called
    after each update (a recorder's hook); ``rate``: the rate level (default gains).
    """
    plant, mixer = Quadrotor(PARAMS), Mixer(PARAMS)
    rate = RateControl() if rate is None else rate
    x = plant.hover_state(1.0)
    rng = np.random.default_rng(seed)
    n = setpoint.size
    out = {k: np.zeros(n) for k in ("measurement", "command", "rate", "d")}
    thrust = PARAMS.hover_thrust
    for k in range(n):
        gyro = (x[10] + noise * float(rng.standard_normal()), x[11], x[12])
        sp = float(setpoint[k])
        torque = rate.update((sp, 0.0, 0.0), gyro, DT)
        sat = mixer.saturation
        rate.set_saturation(sat[1], sat[2], sat[3])
        speeds = mixer.update(thrust, *torque)
        out["measurement"][k], out["rate"][k], out["command"][k] = gyro[0], x[10], torque[0]
        out["d"][k] = rate.pids[0].components.d
        if tick is not None:
            tick(rate, k, gyro[0], sp)
        w = (0.0, 0.0, 0.0, 0.0 if gust is None else float(gust[k]), 0.0, 0.0)
        plant.step(k * DT, x, speeds, w, DT)
    out["t_s"] = np.arange(n) * DT
    out["setpoint"] = np.asarray(setpoint, dtype=float)
    return out


def _sticks(duration_s: float, seed: int, amplitude: float = 1.5) -> np.ndarray:
    """Random stick inputs: rate-setpoint steps of random size and length, then a chirp."""
    rng = np.random.default_rng(seed)
    n = round(duration_s / DT)
    sp = np.zeros(n)
    k = 0
    while k < n:
        hold = round(rng.uniform(0.15, 0.8) / DT)
        sp[k : k + hold] = rng.uniform(-amplitude, amplitude)
        k += hold
    m = round(3.0 / DT)  # the last 3 s: a chirp from 0.5 to 15 Hz
    tc = np.arange(m) * DT
    sp[-m:] = 0.5 * amplitude * np.sin(2 * math.pi * (0.5 * tc + 0.5 * (14.5 / 3.0) * tc**2))
    return sp


@pytest.fixture(scope="module")
def flight() -> dict[str, np.ndarray]:
    return _fly(_sticks(FLIGHT_S, seed=1), noise=GYRO_NOISE, seed=2)


@pytest.fixture(scope="module")
def truth() -> np.ndarray:
    """The true closed-loop step response (per unit of step): a 1 rad/s step after 0.5 s of
    hover (the PID's first updates and its derivative filter settled), noise-free."""
    pre = round(0.5 / DT)
    sp = np.zeros(pre + round(0.6 / DT))
    sp[pre:] = 1.0
    return _fly(sp)["rate"][pre:]


def _rms_against(truth: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean((y - truth[: y.size]) ** 2)))


def test_the_estimated_step_response_matches_the_true_one(
    flight: dict[str, np.ndarray], truth: np.ndarray
) -> None:
    est = estimate_step_response(flight["t_s"], flight["setpoint"], flight["measurement"])
    assert est.excited, est.reason
    assert est.windows >= 5
    assert est.y.size == round(0.5 / DT) + 1 and est.t_s[-1] == pytest.approx(0.5)
    rms = _rms_against(truth, est.y)
    assert rms < 0.05, f"RMS {rms:.4f} of a unit step"
    assert rms == pytest.approx(0.026, abs=0.003)  # the figure of the guide and the README
    # the figures agree with the true response's (the same definition, the same band)
    true = step_metrics(est.t_s, truth[: est.y.size], step=1.0, settling_band=0.05)
    assert est.rise_time_s == pytest.approx(true.rise_time, rel=0.15)
    assert est.overshoot_pct is not None and abs(est.overshoot_pct - true.overshoot_pct) < 5.0
    assert est.evidence["coherence"] > 0.9
    assert np.all(est.spread >= 0) and float(np.max(est.spread)) > 0


def test_a_loop_twice_as_slow_is_told_apart(
    flight: dict[str, np.ndarray], truth: np.ndarray
) -> None:
    # the estimate follows the loop, not the method: halve the rate loop's gains and it sees it
    kp, ki, kd = RateControl().pids[0].tunings
    slow = _fly(flight["setpoint"], noise=GYRO_NOISE, seed=3,
                rate=RateControl(gains_roll=(0.5 * kp, 0.5 * ki, 0.5 * kd)))  # fmt: skip
    sp, y = slow["setpoint"], slow["measurement"]
    est = estimate_step_response(flight["t_s"], sp, y)
    assert est.excited
    assert _rms_against(truth, est.y) > 0.05


def test_a_hover_whose_setpoint_hardly_moves_is_refused() -> None:
    # the rate setpoint moves by 0.004 rad/s; gusts and gyro noise move the vehicle more
    rng = np.random.default_rng(4)
    n = round(12.0 / DT)
    sp = 0.004 * np.repeat(rng.uniform(-1.0, 1.0, n // 400 + 1), 400)[:n]
    gust = np.repeat(rng.normal(0.0, 2e-4, n // 50 + 1), 50)[:n]  # [N m]
    log = _fly(sp, noise=GYRO_NOISE, seed=5, gust=gust)
    est = estimate_step_response(log["t_s"], log["setpoint"], log["measurement"])
    assert not est.excited
    assert est.reason is not None and "setpoint" in est.reason
    assert est.rise_time_s is None and est.overshoot_pct is None and est.settling_time_s is None
    assert est.evidence["setpoint_std"] < 0.005
    # a quiet gyro: the setpoint moves more than its noise, but the gusts rule the measurement
    quiet = _fly(sp, noise=1e-4, seed=5, gust=gust)
    est = estimate_step_response(quiet["t_s"], quiet["setpoint"], quiet["measurement"])
    assert not est.excited
    assert est.reason is not None and "coherence" in est.reason
    assert est.evidence["coherence"] < 0.5


def test_a_bench_log_whose_vehicle_sits_still_is_refused(flight: dict[str, np.ndarray]) -> None:
    # the sticks move the setpoint; the gyro reads noise only
    rng = np.random.default_rng(6)
    still = 0.002 * rng.standard_normal(flight["t_s"].size)
    est = estimate_step_response(flight["t_s"], flight["setpoint"], still)
    assert not est.excited
    assert est.reason is not None and "coherence" in est.reason
    assert est.evidence["coherence"] < 0.3  # unrelated signals: about 1 / (segments averaged)
    refused = tune_from_log((flight["t_s"], flight["setpoint"], still, None),
                            gains={"kp": 0.0024, "ki": 0.012})  # fmt: skip
    assert refused.refused is not None and "coherence" in refused.refused
    assert refused.proposed is None


def test_a_setpoint_that_follows_the_measurement_is_refused(flight: dict[str, np.ndarray]) -> None:
    # a vehicle turned by hand on the bench: its attitude loop answers the motion with rate
    # setpoints 20 ms later; setpoint and measurement are coherent, but the wrong way round
    from scipy import signal

    rng = np.random.default_rng(10)
    n = flight["t_s"].size
    b, a = signal.butter(2, 3.0, fs=1.0 / DT)
    moved = signal.lfilter(b, a, rng.standard_normal(n)) * 20.0  # [rad/s]
    lag = round(0.02 / DT)
    answer = -0.8 * np.concatenate((np.zeros(lag), moved[:-lag]))
    est = estimate_step_response(flight["t_s"], answer, moved + 0.002 * rng.standard_normal(n))
    assert est.evidence["coherence"] > 0.9
    assert not est.excited
    assert est.reason is not None and "leads the setpoint" in est.reason
    assert est.evidence["acausal_share"] > 0.5
    # the simulated flight's own response is causal
    ok = estimate_step_response(flight["t_s"], flight["setpoint"], flight["measurement"])
    assert ok.evidence["acausal_share"] < 0.15


def test_too_short_a_log_is_refused(flight: dict[str, np.ndarray]) -> None:
    n = round(3.0 / DT)
    est = estimate_step_response(flight["t_s"][:n], flight["setpoint"][:n],
                                 flight["measurement"][:n])  # fmt: skip
    assert not est.excited and est.reason is not None and "window" in est.reason
    assert est.windows == 0


def test_the_estimate_reads_uneven_times_and_rejects_bad_input(
    flight: dict[str, np.ndarray], truth: np.ndarray
) -> None:
    # timestamps jittered by up to 0.2 ms: resampled onto the median interval
    rng = np.random.default_rng(7)
    t = flight["t_s"] + rng.uniform(0.0, 2e-4, flight["t_s"].size)
    t.sort()
    est = estimate_step_response(t, flight["setpoint"], flight["measurement"])
    assert est.evidence["resampled"] == 1.0
    assert est.excited and _rms_against(truth, est.y) < 0.05
    with pytest.raises(ValueError, match="measurement must have one value per time"):
        estimate_step_response(flight["t_s"], flight["setpoint"], flight["measurement"][:-1])
    bad = flight["measurement"].copy()
    bad[10] = math.nan
    with pytest.raises(ValueError, match=r"measurement must be finite.*\[10\]"):
        estimate_step_response(flight["t_s"], flight["setpoint"], bad)
    with pytest.raises(ValueError, match="horizon_s must be shorter than window_s"):
        estimate_step_response(flight["t_s"], flight["setpoint"], flight["measurement"],
                               window_s=1.0, horizon_s=2.0)  # fmt: skip
    with pytest.raises(TypeError, match="setpoint"):
        estimate_step_response(flight["t_s"], "fast", flight["measurement"])


def test_the_loop_report(flight: dict[str, np.ndarray]) -> None:
    t, sp, y = flight["t_s"], flight["setpoint"], flight["measurement"]
    lim = RateControl().torque_limits[0]
    rep = loop_report(t, sp, y, command=flight["command"], limits=(-lim, lim), d_term=flight["d"])
    err = sp - y
    assert rep.tracking_rms == pytest.approx(float(np.sqrt(np.mean(err**2))))
    assert rep.tracking_max == pytest.approx(float(np.max(np.abs(err))))
    assert rep.dt_median_s == pytest.approx(DT) and rep.late_share == 0.0
    assert rep.saturation_share is not None and 0.0 <= rep.saturation_share < 0.05
    assert rep.derivative_noise is not None and rep.derivative_noise.source == "d_term"
    # timing: every tenth interval twice as long
    steps = np.full(999, DT)
    steps[::10] = 2 * DT
    tj = np.concatenate(([0.0], np.cumsum(steps)))
    rj = loop_report(tj, np.zeros(1000), np.zeros(1000))
    assert rj.late_share == pytest.approx(0.1, abs=0.002) and rj.dt_max_s == pytest.approx(2 * DT)
    assert rj.saturation_share is None and "saturation_share" in rj.reasons
    # saturation: a command at its limits a quarter of the time
    u = np.where(np.arange(1000) % 4 == 0, 1.0, 0.3)
    rs = loop_report(tj, np.zeros(1000), np.zeros(1000), command=u, limits=(-1.0, 1.0))
    assert rs.saturation_share == pytest.approx(0.25)
    # the derivative path: a white gyro's derivative has its power at the top of the band; a
    # 60 Hz vibration in the measurement shows as the peak
    rng = np.random.default_rng(8)
    tt = np.arange(4000) * DT
    white = loop_report(tt, np.zeros(4000), 0.01 * rng.standard_normal(4000))
    assert white.derivative_noise is not None
    assert white.derivative_noise.source == "measurement_derivative"
    assert white.derivative_noise.band_hz[0] > 150.0
    buzz = loop_report(tt, np.zeros(4000), 0.05 * np.sin(2 * math.pi * 60.0 * tt))
    assert buzz.derivative_noise is not None
    assert buzz.derivative_noise.peak_hz == pytest.approx(60.0, abs=4.0)
    assert buzz.to_dict()["derivative_noise"]["peak_hz"] == buzz.derivative_noise.peak_hz
    with pytest.raises(ValueError, match="limits"):
        loop_report(tj, np.zeros(1000), np.zeros(1000), command=u, limits=(1.0, -1.0))


def _rate_gains() -> dict[str, float]:
    kp, ki, kd = RateControl().pids[0].tunings
    return {"kp": kp, "ki": ki, "kd": kd, "d_cutoff_hz": 100.0}


def test_the_rate_loops_plant_is_identified_and_gains_proposed(
    flight: dict[str, np.ndarray], truth: np.ndarray
) -> None:
    log = (flight["t_s"], flight["setpoint"], flight["measurement"], flight["command"])
    result = tune_from_log(log, gains=_rate_gains())
    assert result.refused is None, result.refused
    m = result.model
    assert m is not None and m.kind == "integrator_lag"
    assert m.gain == pytest.approx(1.0 / PARAMS.ixx, rel=0.1)  # [rad/s^2 per N m]
    assert m.time_constant == pytest.approx(PARAMS.motor_tau, rel=0.2)  # the rotor lag [s]
    assert m.delay <= 0.003
    assert result.candidates["fopdt"].nrmse > m.nrmse
    assert result.quality["nrmse"] < 0.2
    cur, prop = result.current_report, result.proposed_report
    assert cur is not None and prop is not None and result.proposed is not None
    assert cur.stable and prop.stable and prop.ms < 1.6
    assert result.proposed.rule == "amigo_pid"
    # the figures of the guide and the README (K 3.5 % and T 6.3 % below the vehicle's)
    assert m.gain == pytest.approx(5.824e4, rel=0.01)
    assert m.time_constant == pytest.approx(0.0281, rel=0.02)
    assert result.proposed.kp == pytest.approx(2.700e-4, rel=0.02)
    assert cur.ms == pytest.approx(1.161, abs=0.03) and prop.ms == pytest.approx(1.108, abs=0.02)
    # the identified model under the current gains predicts the loop's true step response
    true = step_metrics(np.arange(truth.size) * DT, truth, step=1.0)
    assert cur.step["overshoot_pct"] == pytest.approx(true.overshoot_pct, abs=2.0)
    assert cur.step["rise_time_s"] == pytest.approx(true.rise_time, rel=0.15)
    text = result.format()
    assert "integrator_lag" in text and "-- proposed --" in text and "-- current --" in text
    assert result.to_dict()["model"]["kind"] == "integrator_lag"


@pytest.mark.slow  # a second identification and its two robustness reports: about 5 s
def test_without_a_command_it_is_rebuilt_from_the_gains(flight: dict[str, np.ndarray]) -> None:
    log = (flight["t_s"], flight["setpoint"], flight["measurement"], None)
    rebuilt = tune_from_log(log, gains=_rate_gains())
    assert rebuilt.model is not None and rebuilt.refused is None
    assert rebuilt.model.gain == pytest.approx(1.0 / PARAMS.ixx, rel=0.1)
    assert any("rebuilt" in n for n in rebuilt.notes)
    # and without gains there is nothing to rebuild it from
    refused = tune_from_log(log)
    assert refused.refused is not None and "no command" in refused.refused


class _Loop:
    """A stand-in for robustpid.logs.LoopSignals: what tune_from_log reads of it."""

    def __init__(self, **kw: Any) -> None:
        self.__dict__.update(kw)


def test_a_log_of_a_vehicle_that_did_not_fly_is_refused(flight: dict[str, np.ndarray]) -> None:
    loop = _Loop(
        t_s=flight["t_s"], setpoint=flight["setpoint"], measurement=flight["measurement"],
        command=None, gains={"kp": 0.15}, flying=False,
        flying_reason="never armed (armed 0 % of the log); motors at minimum 100 % of the time",
    )  # fmt: skip
    result = tune_from_log(loop)
    assert result.refused is not None and "never armed" in result.refused
    assert result.model is None and result.proposed is None
    with pytest.raises(TypeError, match="signals"):
        tune_from_log(42)
    with pytest.raises(ValueError, match="gains"):
        tune_from_log(loop, gains={"kq": 1.0})


BUMP = FOPDT(2.0, 3.0, 0.5)  # K, T [s], L [s]


def test_a_bump_test_is_identified_from_its_log() -> None:
    spec = model_loop(BUMP.model(), rate_hz=20.0, noise_std=0.02)
    data = step_test(spec, 1.0, duration=30.0, pre=3.0, seed=1)
    fit = identify_from_log(data.t, data.u, data.y, model="fopdt")["fopdt"]
    assert fit.method == "bump_test"
    assert fit.gain == pytest.approx(BUMP.gain, rel=0.1)
    assert fit.time_constant == pytest.approx(BUMP.time_constant, rel=0.1)
    assert fit.delay == pytest.approx(BUMP.delay, rel=0.1)
    # the figures of the guide and the README: K, T, L within 0.01 %, 0.5 %, 0.2 %
    assert (fit.gain, fit.time_constant, fit.delay) == pytest.approx(
        (2.000, 3.015, 0.499), abs=0.002
    )
    # tuned from it: AMIGO on the fitted model is AMIGO on the true one, within the fit
    result = tune_from_log((data.t, np.zeros(data.t.size), data.y, data.u), rule="amigo_pi")
    assert result.refused is None and result.proposed is not None and result.model is not None
    assert result.model.kind == "fopdt"
    assert result.proposed.kp == pytest.approx(amigo(BUMP).kp, rel=0.15)
    assert any("open-loop" in n for n in result.notes)


def test_a_multi_step_test_is_identified_by_output_error() -> None:
    # the same rig driven by a random sequence of command levels (no single step)
    # (the exact sampled FOPDT: a zero-order hold, the dead time a whole number of samples)
    from scipy import signal

    rng = np.random.default_rng(9)
    dt = 0.05
    n = round(120.0 / dt)
    u = np.repeat(rng.choice([-1.0, 1.0], n // 160 + 1), 160)[:n]
    d = round(BUMP.delay / dt)
    a = math.exp(-dt / BUMP.time_constant)
    ud = np.concatenate((np.full(d, u[0]), u[:-d]))
    y = signal.lfilter([0.0, BUMP.gain * (1 - a)], [1.0, -a], ud)
    y += 0.02 * rng.standard_normal(n)
    fits = identify_from_log(np.arange(n) * dt, u, y)
    fit = next(iter(fits.values()))
    assert fit.kind == "fopdt" and fit.method == "output_error"
    assert fit.gain == pytest.approx(BUMP.gain, rel=0.1)
    assert fit.time_constant == pytest.approx(BUMP.time_constant, rel=0.1)
    assert fit.delay == pytest.approx(BUMP.delay, rel=0.1)
    with pytest.raises(ValueError, match="model"):
        identify_from_log(np.arange(n) * dt, u, y, model="second_order")


# -- through files: recorded by the telemetry writer, read back by robustpid.logs --------------


def _recorded_flight(path: Path) -> dict[str, np.ndarray]:
    """The flight of :func:`flight` again, recorded tick by tick to ``path`` (MCAP or CSV)."""
    from robustpid.telemetry import Recorder

    rec = Recorder(path, config={"rig": "quadrotor roll rate"}, capacity=100_000)
    channels: dict[str, Any] = {}

    def tick(rate: RateControl, k: int, measured: float, sp: float) -> None:
        if "roll_rate" not in channels:
            channels["roll_rate"] = rec.loop("roll_rate", rate.pids[0])
        channels["roll_rate"].record(k * DT, sp, measured, DT)

    with rec:
        log = _fly(_sticks(FLIGHT_S, seed=1), noise=GYRO_NOISE, seed=2, tick=tick)
    assert rec.dropped == 0 and rec.written == log["t_s"].size
    return log


@pytest.mark.parametrize("suffix", [".mcap", ".csv"])
def test_a_recorded_flight_read_back_gives_the_same_answer(
    tmp_path: Path, suffix: str, flight: dict[str, np.ndarray], truth: np.ndarray
) -> None:
    from robustpid.logs import loop_signals, read_log

    path = tmp_path / f"flight{suffix}"
    log = _recorded_flight(path)
    np.testing.assert_array_equal(log["measurement"], flight["measurement"])  # the same flight
    table = read_log(path)
    assert table.format == suffix[1:]
    loop = loop_signals(table, "roll_rate")
    assert loop.command is not None
    est = estimate_step_response(loop.t_s, loop.setpoint, loop.measurement)
    assert est.excited, est.reason
    assert _rms_against(truth, est.y) < 0.05
    mem = estimate_step_response(flight["t_s"], flight["setpoint"], flight["measurement"])
    assert float(np.max(np.abs(est.y - mem.y))) < 0.01
    # the gains come from the file's configuration; the plant from its command
    assert loop.gains["kp"] == pytest.approx(RateControl().pids[0].tunings[0])
    fit = identify_from_log(loop.t_s, loop.command, loop.measurement, model="integrator_lag")
    assert fit["integrator_lag"].gain == pytest.approx(1.0 / PARAMS.ixx, rel=0.1)


def test_a_csv_from_another_tool_gives_the_same_answer(
    tmp_path: Path, flight: dict[str, np.ndarray], truth: np.ndarray
) -> None:
    # time in microseconds since boot, named columns, other columns beside them
    from robustpid.logs import loop_signals, read_log

    path = tmp_path / "other.csv"
    t_us = np.round(1_000_000 * (12.5 + flight["t_s"])).astype(np.int64)
    with path.open("w") as f:
        f.write("timestamp_us,roll_rate_sp,gyro_x,battery_v\n")
        for row in zip(t_us, flight["setpoint"], flight["measurement"], strict=True):
            f.write(f"{row[0]},{row[1]:.9g},{row[2]:.9g},11.1\n")
    table = read_log(path, time="timestamp_us", setpoint="roll_rate_sp", measurement="gyro_x")
    loop = loop_signals(table, "loop")
    assert loop.t_s[1] - loop.t_s[0] == pytest.approx(DT)
    est = estimate_step_response(loop.t_s, loop.setpoint, loop.measurement)
    assert est.excited and _rms_against(truth, est.y) < 0.05
    mem = estimate_step_response(flight["t_s"], flight["setpoint"], flight["measurement"])
    assert float(np.max(np.abs(est.y - mem.y))) < 0.01


# -- the real PX4 logs of ../shared: neither holds a step response ------------------------------

ULOG_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog"


@pytest.mark.skipif(not ULOG_DIR.is_dir(), reason="../shared (the real PX4 logs) is absent")
@pytest.mark.parametrize("name", ["sample.ulg", "sample_px4_events.ulg"])
def test_the_real_logs_are_refused_with_a_reason(name: str) -> None:
    from robustpid.logs import loop_signals, read_log

    table = read_log(ULOG_DIR / name)
    for axis in ("roll", "pitch", "yaw"):
        loop = loop_signals(table, axis)
        est = estimate_step_response(loop.t_s, loop.setpoint, loop.measurement)
        result = tune_from_log(loop)
        assert loop.flying is False or not est.excited, (name, axis, est.evidence)
        assert result.refused is not None and result.proposed is None, (name, axis)
        if name == "sample.ulg":  # the bench: never armed
            assert loop.flying is False and "fly" in result.refused


def test_a_log_without_a_response_is_refused_as_standard_json() -> None:
    import json

    rng = np.random.default_rng(11)
    t = np.arange(400) * 0.01
    u = np.where(t >= 1.0, 1.0, 0.0)
    flat = tune_from_log((t, np.zeros(t.size), np.zeros(t.size), u))
    assert flat.refused is not None and "never moves" in flat.refused
    noise = tune_from_log((t, np.zeros(t.size), rng.standard_normal(t.size), u))
    assert noise.refused is not None and "no model explains" in noise.refused
    assert noise.candidates and noise.proposed is None
    for result in (flat, noise):
        json.dumps(result.to_dict(), allow_nan=False)
