"""The battery sag of the altitude axis obeys its physics, and the gain-scheduling figures the
pages print (benchmarks/bench_schedule.py's table) are what the benchmark gives now."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import pytest

from robustpid.plants import Altitude, AltitudeParams

ROOT = Path(__file__).resolve().parents[1]


def test_without_sag_the_plant_is_unchanged_to_the_bit() -> None:
    p = AltitudeParams()
    assert p.battery_sag == 0.0 and p.thrust_fraction(123.0) == 1.0
    plant = Altitude(p)
    for t, x, u, w in ((0.0, [1.0, 0.3], 0.3, 0.01), (50.0, [2.0, -1.1], 0.61, -0.02)):
        expected = [x[1], (u + w - p.drag * x[1]) / p.mass - p.gravity]
        assert plant.derivatives(t, x, [u], [w]) == expected


def test_the_thrust_per_command_falls_linearly_then_stays() -> None:
    p = AltitudeParams(battery_sag=0.3, sag_time=60.0)
    assert p.thrust_fraction(0.0) == 1.0
    assert p.thrust_fraction(30.0) == pytest.approx(0.85, abs=1e-15)
    assert p.thrust_fraction(60.0) == pytest.approx(0.7, abs=1e-15)
    assert p.thrust_fraction(600.0) == p.thrust_fraction(60.0)
    assert p.thrust_fraction(-1.0) == 1.0


def test_a_constant_command_follows_the_analytic_trajectory() -> None:
    # no drag, no ground in reach: m a = u (1 - s t / T) - m g, so z is a cubic in t, which the
    # plant's RK4 integrates exactly (to rounding)
    m, g, s, T, u = 0.027, 9.81, 0.3, 2.0, 0.5
    p = AltitudeParams(drag=0.0, battery_sag=s, sag_time=T)
    plant = Altitude(p)
    x, h = [10.0, 0.0], 1e-3
    for k in range(2000):
        plant.step(k * h, x, [u], [0.0], h)
        plant.post_step(x)
    t = 2.0
    vz = (u / m) * (t - s * t * t / (2 * T)) - g * t
    z = 10.0 + (u / m) * (t * t / 2 - s * t**3 / (6 * T)) - g * t * t / 2
    assert x == pytest.approx([z, vz], rel=1e-9, abs=1e-9)


def test_hover_needs_the_command_over_the_thrust_fraction() -> None:
    p = AltitudeParams(battery_sag=0.3, sag_time=5.0)
    plant = Altitude(p)
    x, h = [1.0, 0.0], 1e-3
    hover = p.hover_thrust / 0.7  # after the sag, 70 % of the command is thrust
    for k in range(5000, 7000):
        plant.step(k * h, x, [hover], [0.0], h)
        plant.post_step(x)
    assert x == pytest.approx([1.0, 0.0], abs=1e-12)
    # the same command on a fresh battery climbs
    fresh = Altitude(AltitudeParams())
    y = [1.0, 0.0]
    for k in range(100):
        fresh.step(k * h, y, [hover], [0.0], h)
    assert y[1] > 0.1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"battery_sag": 1.0}, r"battery_sag must be in \[0, 1\)"),
        ({"battery_sag": -0.1}, "battery_sag must be >= 0"),
        ({"battery_sag": math.nan}, "battery_sag"),
        ({"sag_time": 0.0}, "sag_time"),
    ],
)
def test_the_sag_parameters_are_checked(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        AltitudeParams(**kwargs)


def _bench() -> ModuleType:
    path = ROOT / "benchmarks" / "bench_schedule.py"
    spec = importlib.util.spec_from_file_location("bench_schedule", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_schedule"] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_the_printed_schedule_figures_are_the_benchmarks() -> None:
    pytest.importorskip("numpy")
    from docpages import PAGES

    bench = _bench()
    figures = bench.measure()
    fresh = bench.table(figures).splitlines()
    found = 0
    for page in PAGES:
        lines = page.read_text().splitlines()
        if fresh[0] in lines:
            start = lines.index(fresh[0])
            assert lines[start : start + len(fresh)] == fresh, page.name
            found += 1
    assert found, "no page prints the gain-scheduling table"
    # and what the table says: late in the flight the scheduled gains undo most of the sag
    late_down = [figures[c][3] for c in bench.CASES]
    no_sag, fixed, scheduled = (r["overshoot_pct"] for r in late_down)
    assert scheduled < fixed and abs(scheduled - no_sag) < abs(fixed - no_sag)
