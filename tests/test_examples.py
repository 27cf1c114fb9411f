"""The scripts in examples/ run, each in its own process with a short duration, and do their job."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def run_example(name: str, *args: str) -> str:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), env.get("PYTHONPATH")]))
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    return proc.stdout


def number(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    assert m, f"{pattern!r} not in {text!r}"
    return float(m.group(1))


def test_every_example_is_tested() -> None:
    tested = {
        "cascade.py",
        "dynamic_notch.py",
        "gain_schedule.py",
        "realtime_loop.py",
        "simulation.py",
    }
    tested |= {"estimators.py", "smith_predictor.py"}  # run by test_estimators.py, test_smith.py
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_the_cascade_brings_the_pushed_pendulum_back_upright_within_its_torque() -> None:
    out = run_example("cascade.py", "--seconds", "2.5")
    assert abs(number(r"final angle ([-+\d.]+) deg", out)) < 0.01
    assert number(r"peak torque ([\d.]+) N m", out) <= 1.0


@pytest.mark.realtime
def test_the_real_time_loop_serves_its_ticks_and_ends_through_the_failsafe() -> None:
    out = run_example("realtime_loop.py", "--seconds", "0.5")
    assert number(r"^(\d+) ticks", out) > 0
    assert "stop: completed" in out and "failsafe: completed" in out
    # the PI drives the simulated motor towards 20 rad/s (loosely: the host's load sets the dt)
    assert 10.0 < number(r"speed ([-\d.]+) rad/s", out) < 30.0


def test_the_simulation_shows_the_windup_the_clamp_prevents() -> None:
    pytest.importorskip("numpy")
    out = run_example("simulation.py", "--seconds", "6")
    none = number(r"none\s+([-\d.]+)", out)
    clamp = number(r"clamp\s+([-\d.]+)", out)
    assert none > 0.2 and clamp < none / 2


def test_the_scheduled_gains_overshoot_less_late_in_the_flight_and_ride_out_bad_readings() -> None:
    out = run_example("gain_schedule.py", "--seconds", "20")
    fixed = number(r"fixed gains: +overshoot ([\d.]+) %", out)
    scheduled = number(r"scheduled gains: +overshoot ([\d.]+) %", out)
    assert scheduled < fixed
    assert number(r"held the gains: (\d+) faults", out) == 2
    # the gains at the end are the design's over the thrust left (1 - 0.3 at the end)
    assert number(r"kp=([\d.]+)", out) == pytest.approx(0.027 * 16.0 / 0.7, rel=0.05)


def test_the_dynamic_notches_follow_the_sweeping_line() -> None:
    out = run_example("dynamic_notch.py", "--seconds", "2")
    none = number(r"no notch\s+([\d.]+)", out)
    static = number(r"static notch\s+([\d.]+)", out)
    for mode in ("spectrum", "motor speed"):
        assert number(rf"{mode}\s+([\d.]+)", out) < min(static, none) / 4, mode
