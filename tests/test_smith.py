"""The Smith predictor: the delay-free loop when its model is exact, its delay line, its checks.

The benchmark's figures (benchmarks/bench_smith.py, the README's table) are pinned at the end.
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

import robustpid
from robustpid import PID, SmithPredictor
from robustpid.pid import FAULT_DT, FAULT_INPUT, FAULT_NONE

ROOT = Path(__file__).resolve().parents[1]


def load_benchmark(name: str) -> Any:
    path = ROOT / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def lag_step(x: float, u: float, k: float, tau: float, dt: float) -> float:
    # the exact zero-order-hold step of k / (tau s + 1)
    return k * u + (x - k * u) * math.exp(-dt / tau)


def test_smith_predictor_is_a_robustpid_name() -> None:
    assert "SmithPredictor" in robustpid.__all__
    assert robustpid.SmithPredictor is SmithPredictor


@pytest.mark.parametrize("limits", [(None, None), (-0.8, 0.8)])
def test_with_an_exact_model_the_loop_is_the_delay_free_loop_delayed(
    limits: tuple[float | None, float | None],
) -> None:
    k, tau, delay, dt = 2.0, 1.5, 0.8, 0.01
    n = round(delay / dt)
    # the delay-free loop: the PI on k / (tau s + 1), a setpoint step and a load step
    pid = PID(0.9, 0.7, output_limits=limits)
    x, free_u, free_y = 0.0, [], []
    for _ in range(1500):
        u = pid.update(1.0, x, dt)
        free_u.append(u)
        free_y.append(x)
        x = lag_step(x, u, k, tau, dt)
    # the same PI in a Smith predictor on the delayed process
    smith = SmithPredictor(PID(0.9, 0.7, output_limits=limits), k, tau, delay, dt)
    x, line, sp_u, sp_y = 0.0, [0.0] * n, [], []
    for _ in range(1500):
        u = smith.update(1.0, x, dt)
        sp_u.append(u)
        sp_y.append(x)
        line.append(u)
        x = lag_step(x, line.pop(0), k, tau, dt)
    # the same commands, and the process output is the delay-free one, n samples late
    assert max(abs(a - b) for a, b in zip(free_u, sp_u, strict=True)) < 1e-12
    assert max(abs(sp_y[i + n] - free_y[i]) for i in range(1500 - n)) < 1e-12
    if limits[1] is not None:
        assert max(sp_u) == 0.8  # the limit was reached: the model was fed the limited command


def test_the_delay_line_is_exact_for_a_fractional_delay_and_a_changing_dt() -> None:
    # the delayed model is the undelayed one, ``delay`` late, whatever the sequence of dt (each
    # at least the dt given) and whether or not the delay is a whole number of steps
    k, tau, delay, dt_min = 1.3, 0.7, 0.4567, 0.01
    smith = SmithPredictor(PID(0.5, 2.0), k, tau, delay, dt_min)
    rng = random.Random(9)
    t, ticks = 0.0, []  # (time, undelayed model output, command from then on)
    for i in range(400):
        dt = dt_min * (1.0 + rng.random())
        if i:
            t += dt
        u = smith.update(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), dt)
        ticks.append((t, smith.model_output, u))
        back = t - delay
        if back >= 0.0:
            # the undelayed model at t - delay, from the last tick before it
            t_j, x_j, u_j = max((tick for tick in ticks if tick[0] <= back), key=lambda s: s[0])
            expected = lag_step(x_j, u_j, k, tau, back - t_j)
            assert smith.delayed_model_output == pytest.approx(expected, abs=1e-12)
        else:
            assert smith.delayed_model_output == 0.0  # at rest under the initial command 0
    assert smith.history_size == math.ceil(delay / dt_min) + 2


def test_a_constant_command_gives_the_fopdt_step_response() -> None:
    k, tau, delay, dt = 2.0, 0.5, 0.333, 0.01
    pid = PID(0.0, 0.0, feedforward=1.5)  # a constant command of 1.5 from the start
    smith = SmithPredictor(pid, k, tau, delay, dt)
    t = 0.0
    for i in range(200):
        if i:
            t += dt
        smith.update(0.0, 0.0, dt)
        step = k * 1.5 * -math.expm1(-max(t - delay, 0.0) / tau)
        assert smith.delayed_model_output == pytest.approx(step, abs=1e-12)
        assert smith.model_output == pytest.approx(k * 1.5 * -math.expm1(-t / tau), abs=1e-12)


def test_without_delay_the_pid_sees_the_measurement() -> None:
    smith = SmithPredictor(PID(1.0, 1.0), 1.0, 1.0, 0.0, 0.01)
    plain = PID(1.0, 1.0)
    for i in range(50):
        y = math.sin(0.1 * i)
        assert smith.update(1.0, y, 0.01) == plain.update(1.0, y, 0.01)
        assert smith.prediction == y


def test_the_start_is_bumpless_from_the_pids_starting_output() -> None:
    # the process at rest at K u0 under u0: the loop holds u0, no bump
    k, u0 = 2.0, 0.4
    smith = SmithPredictor(PID(1.0, 1.0, starting_output=u0), k, 1.0, 1.0, 0.01)
    for _ in range(300):
        assert smith.update(k * u0, k * u0, 0.01) == pytest.approx(u0, abs=1e-12)
    explicit = SmithPredictor(PID(1.0, 1.0), k, 1.0, 1.0, 0.01, initial_command=u0)
    assert explicit.model_output == explicit.delayed_model_output == k * u0


def test_a_bad_measurement_holds_the_command_and_the_model_keeps_time() -> None:
    k, tau, delay, dt = 1.0, 1.0, 0.5, 0.01
    smith = SmithPredictor(PID(1.0, 1.0), k, tau, delay, dt)
    u = smith.update(1.0, 0.0, dt)
    x_before = smith.model_output
    pid_faults = smith.pid.fault_count
    assert smith.update(1.0, math.nan, dt) == u
    assert smith.last_fault == FAULT_INPUT and smith.fault_count == 1
    assert smith.pid.fault_count == pid_faults  # the PID was not called
    # the held command was applied for dt: the model advanced with it
    assert smith.model_output == pytest.approx(lag_step(x_before, u, k, tau, dt), abs=1e-15)
    x_now = smith.model_output
    for bad_dt in (0.0, -0.01, math.nan, math.inf):
        assert smith.update(1.0, 0.0, bad_dt) == u
        assert smith.last_fault == FAULT_DT
    assert smith.model_output == x_now and smith.fault_count == 5  # time stood still
    assert smith.update(math.inf, 0.0, dt) == u and smith.last_fault == FAULT_INPUT
    smith.reset()
    assert smith.fault_count == 0 and smith.last_fault == FAULT_NONE
    assert smith.model_output == 0.0 and smith.pid.last_output == 0.0


def test_a_bad_first_sample_starts_nothing() -> None:
    smith = SmithPredictor(PID(1.0, 1.0), 1.0, 1.0, 0.5, 0.01)
    assert smith.update(1.0, math.nan, 0.01) == 0.0 and smith.fault_count == 1
    assert smith.update(1.0, 0.0, 0.01) == PID(1.0, 1.0).update(1.0, 0.0, 0.01)


def test_a_fault_of_the_pid_is_counted_too() -> None:
    smith = SmithPredictor(PID(1e308, 0.0), 1.0, 1.0, 0.5, 0.01)
    smith.update(0.0, 0.0, 0.01)
    smith.update(1e308, -1e308, 0.01)  # the error overflows inside the PID
    assert smith.fault_count == 1 and smith.last_fault == smith.pid.last_fault != FAULT_NONE


@pytest.mark.parametrize(
    ("name", "value", "error"),
    [
        ("gain", 0.0, ValueError),
        ("gain", math.nan, ValueError),
        ("gain", True, TypeError),
        ("time_constant", 0.0, ValueError),
        ("time_constant", -1.0, ValueError),
        ("time_constant", math.inf, ValueError),
        ("delay", -0.1, ValueError),
        ("delay", math.nan, ValueError),
        ("delay", "1", TypeError),
        ("dt", 0.0, ValueError),
        ("dt", None, TypeError),
        ("initial_command", math.inf, ValueError),
    ],
)
def test_the_smith_predictor_refuses_a_bad_setting(
    name: str, value: object, error: type[Exception]
) -> None:
    kwargs: dict[str, Any] = {"gain": 1.0, "time_constant": 1.0, "delay": 1.0, "dt": 0.01}
    kwargs[name] = value
    with pytest.raises(error, match=name):
        SmithPredictor(PID(1.0, 1.0), **kwargs)


def test_the_smith_predictor_refuses_what_is_not_a_pid_or_too_long_a_delay_line() -> None:
    with pytest.raises(TypeError, match="pid"):
        SmithPredictor(lambda sp, y, dt: 0.0, 1.0, 1.0, 1.0, 0.01)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="delay"):
        SmithPredictor(PID(1.0), 1.0, 1.0, 1e6, 1e-3)
    smith = SmithPredictor(PID(1.0), -2.0, 1.0, 1.0, 0.01)  # a negative gain is a process
    assert smith.gain == -2.0
    with pytest.raises(TypeError, match="dt"):
        smith.update(1.0, 0.0, True)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="measurement"):
        smith.update(1.0, "0", 0.01)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- the benchmark


def test_the_benchmarks_smith_ms_is_the_analytic_one() -> None:
    pytest.importorskip("scipy")
    bench = load_benchmark("bench_smith")
    from robustpid.tuning.models import PIDGains

    # Ti = T: the inner loop is 1 / (lam s + 1), lam = T / (kp K), and S = 1 - e^{-Ls}/(lam s + 1)
    kp = 1.2
    gains = PIDGains.from_standard(kp, bench.PLANT.time_constant)
    lam = bench.PLANT.time_constant / (kp * bench.PLANT.gain)
    ms = max(
        abs(1.0 - cmath.exp(-1j * w * bench.PLANT.delay) / (1j * w * lam + 1.0)) for w in bench._W
    )
    assert bench.smith_ms(gains, bench.PLANT) == pytest.approx(ms, rel=1e-12)


def test_the_benchmarks_pi_loop_is_the_tuning_reports_loop() -> None:
    # the benchmark's own simulation of the SIMC loop gives robustness_report's load IAE
    pytest.importorskip("scipy")
    bench = load_benchmark("bench_smith")
    from robustpid.tuning.report import robustness_report
    from robustpid.tuning.rules import simc

    gains = simc(bench.PLANT)
    report = robustness_report(bench.PLANT.model(), gains, sample_time=bench.DT,
                               duration=bench.DURATION)  # fmt: skip
    assert bench.load_iae("pi", gains) == pytest.approx(report.load["iae"], rel=1e-6)
    assert bench.pi_ms(gains, bench.PLANT) == pytest.approx(report.ms, rel=1e-3)


#: The README's table (benchmarks/bench_smith.py): load IAE of simc_pi, smith_ti_T, smith_best.
README_IAE = {
    "exact": (2.034, 1.686, 1.680),
    "K +20 %": (2.170, 1.686, 1.680),
    "K -20 %": (2.000, 1.686, 1.680),
    "T +20 %": (2.174, 1.721, 1.754),
    "T -20 %": (2.000, 1.686, 1.680),
    "L +20 %": (2.252, 1.691, 1.758),
    "L -20 %": (2.000, 1.686, 1.680),
}
README_GAINS = {"simc_pi": (0.5, 1.0), "smith_ti_T": (1.4582, 1.0), "smith_best": (1.1771, 0.8)}


@pytest.mark.slow
def test_the_readme_figures_of_the_smith_benchmark() -> None:
    pytest.importorskip("scipy")
    bench = load_benchmark("bench_smith")
    report = bench.measure()
    table = bench.format_table(report)
    assert round(report["ms_target"], 3) == 1.590, table
    for name, (kp, ti) in README_GAINS.items():
        assert round(report["gains"][name]["kp"], 4) == kp, table
        assert round(report["gains"][name]["ti"], 3) == ti, table
    for row in report["rows"]:
        got = tuple(round(row[n]["load_iae"], 3) for n in ("simc_pi", "smith_ti_T", "smith_best"))
        assert got == README_IAE[row["plant"]], table


def test_the_example_shows_the_smith_predictor_beating_the_pi_at_the_same_ms() -> None:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), env.get("PYTHONPATH")]))
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "smith_predictor.py")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    pattern = r"^(exact model|dead time \+20 %)\s+(SIMC PI|Smith predictor)\s+load IAE ([\d.]+)"
    iae = {(m[0], m[1]): float(m[2]) for m in re.findall(pattern, proc.stdout, re.M)}
    assert len(iae) == 4
    # the benchmark's figures (README_IAE): the exact plant and L +20 %
    assert iae[("exact model", "SIMC PI")] == README_IAE["exact"][0]
    assert iae[("exact model", "Smith predictor")] == README_IAE["exact"][2]
    assert iae[("dead time +20 %", "SIMC PI")] == README_IAE["L +20 %"][0]
    assert iae[("dead time +20 %", "Smith predictor")] == README_IAE["L +20 %"][2]


def test_the_integrated_error_of_a_load_step_is_fixed_by_the_integral_gain() -> None:
    # the guide's reading of the table: 1 / ki for the PI, 1 / ki + K L for the Smith predictor,
    # whatever the process (stable), and the IAE equals it where the response keeps its sign
    pytest.importorskip("scipy")
    import numpy as np

    bench = load_benchmark("bench_smith")
    from robustpid.tuning.models import FOPDT, PIDGains

    pi, smith = PIDGains(0.5, 0.5), PIDGains(1.1771, 1.1771 / 0.8)
    for plant in (bench.PLANT, FOPDT(0.8, 1.0, 1.0), FOPDT(1.0, 1.2, 1.0)):
        _, y = bench.simulate("pi", pi, plant, duration=80.0)
        assert float(np.sum(y) * bench.DT) == pytest.approx(1.0 / pi.ki, rel=1e-4)
        _, y = bench.simulate("smith", smith, plant, duration=80.0)
        expected = 1.0 / smith.ki + bench.PLANT.gain * bench.PLANT.delay
        assert float(np.sum(y) * bench.DT) == pytest.approx(expected, rel=1e-4)


def test_the_guides_step_and_load_figures() -> None:
    # the load peaks, setpoint overshoots and settling times the guide quotes
    pytest.importorskip("scipy")
    import numpy as np

    bench = load_benchmark("bench_smith")
    from robustpid.tuning.models import PIDGains

    figures = {}
    for name, kind, gains in (("simc", "pi", PIDGains(0.5, 0.5)),
                              ("best", "smith", PIDGains(1.1771, 1.1771 / 0.8))):  # fmt: skip
        _, y = bench.simulate(kind, gains, duration=30.0)
        t, s = bench.simulate(kind, gains, load=0.0, setpoint=1.0, duration=30.0)
        outside = np.nonzero(np.abs(s - 1.0) > 0.02)[0]
        figures[name] = (
            round(float(y.max()), 3),
            round(float(s.max() - 1.0) * 100.0, 1),
            round(float(t[outside[-1] + 1]), 1),  # from the step
        )
    assert figures == {"simc": (0.725, 4.1, 6.0), "best": (0.685, 1.0, 3.2)}


def test_steps_shorter_than_the_sized_dt_are_exact_again_at_steady_state() -> None:
    # the delay line holds ceil(delay / dt) + 2 commands: at a quarter of that dt it is short of
    # the delay, the oldest command standing in for older ones; once the command has been
    # constant for the delay, the delayed model is exact again
    k, tau, delay, dt = 1.5, 0.5, 0.3, 0.01
    smith = SmithPredictor(PID(1.0, 3.0, output_limits=(-1.0, 1.0)), k, tau, delay, dt)
    short = dt / 4.0
    steps = 0
    for i in range(8000):
        measurement = math.sin(0.05 * i) if i < 400 else 0.0
        setpoint = 0.0 if i < 400 else 10.0  # saturates: the command is then constant at 1.0
        u = smith.update(setpoint, measurement, short)
        steps += 1
    assert u == 1.0
    assert smith.model_output == pytest.approx(k, abs=1e-12)
    assert smith.delayed_model_output == pytest.approx(k, abs=1e-9)
    assert smith.history_size == 32 and steps * short > 400 * short + delay + 5 * tau
