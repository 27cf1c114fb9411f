"""The benchmark's metric definitions on signals with known answers, and a small run."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from robustpid.bench.metrics import (
    bootstrap_median,
    max_overshoot_deg,
    oscillation_incidents,
    stabilization_times,
)
from robustpid.bench.pendulum import (
    CONTROLLERS,
    RIG,
    episode_schedule,
    lqr_gains,
    run_benchmark,
    run_episode,
)

T = np.arange(0.0, 10.0, 0.001)


def test_stabilization_time_of_an_exponential_decay() -> None:
    # error = 10 deg * exp(-t / 0.2) after an event at t = 1: inside 1 deg from t = 1 + 0.2 ln 10
    e = np.where(T >= 1.0, math.radians(10.0) * np.exp(-(T - 1.0) / 0.2), 0.0)
    (ts,) = stabilization_times(T, e, [1.0])
    assert ts == pytest.approx(0.2 * math.log(10.0), abs=2e-3)


def test_stabilization_needs_half_a_second_inside_the_band_before_the_next_event() -> None:
    e = np.full_like(T, math.radians(5.0))
    e[(T > 2.0) & (T < 2.4)] = 0.0  # only 0.4 s inside: not stable
    e[T > 3.0] = 0.0
    assert stabilization_times(T, e, [1.0], end=10.0) == [pytest.approx(2.0, abs=2e-3)]
    assert stabilization_times(T, e, [1.0, 3.2]) == [math.inf, 0.0]
    assert stabilization_times(T, e, [1.0], cuts=[2.9]) == [math.inf]


def test_overshoot_is_measured_after_the_first_crossing() -> None:
    # a step response with 20 % overshoot: error goes 1 -> -0.2 -> 0
    e = np.where(T < 1.0, 0.0, np.exp(-(T - 1.0)) * np.cos(3.0 * (T - 1.0)))
    peak_other_side = float(np.max(-e[1.0 + math.pi / 6 < T]))
    assert max_overshoot_deg(T, e, [1.0]) == pytest.approx(math.degrees(peak_other_side))
    # a push that deflects and returns without crossing: no overshoot
    push = np.where(T < 1, 0.0, np.exp(-(T - 1.0)) * (T - 1.0))
    assert max_overshoot_deg(T, push, [1.0]) == 0.0


def test_oscillation_incidents_need_both_limits_or_four_big_crossings() -> None:
    u = np.zeros_like(T)
    e = np.zeros_like(T)
    assert oscillation_incidents(T, e, u, 1.0) == 0
    u[(T > 2.1) & (T < 2.2)] = 1.0
    u[(T > 2.5) & (T < 2.6)] = -1.0  # both limits inside window [2, 3)
    e[(T >= 5.0) & (T < 6.0)] = math.radians(3.0) * np.sin(2 * math.pi * 3 * T[(T >= 5) & (T < 6)])
    noise = math.radians(1.0) * np.sin(2 * math.pi * 40 * T)  # small chatter: not oscillation
    e[T >= 7.0] = noise[T >= 7.0]
    assert oscillation_incidents(T, e, u, 1.0) == 2


def test_bootstrap_median_and_infinities() -> None:
    s = bootstrap_median([1.0, 2.0, 3.0, 4.0, 5.0])
    assert s["median"] == 3.0 and s["lo"] <= 3.0 <= s["hi"]
    assert bootstrap_median([math.inf] * 3 + [1.0])["median"] is None
    assert bootstrap_median([])["median"] is None


def test_episode_schedules_are_seeded_and_keep_the_obstacle_clear() -> None:
    a, b = episode_schedule(3), episode_schedule(3)
    assert a == b and episode_schedule(4) != a
    for i in range(20):
        s = episode_schedule(i)
        assert abs(math.degrees(s.start_angle)) <= RIG.start_angle_deg
        assert 8.0 <= s.hold_start <= 20.0
        for t, d in s.pushes:
            assert 1.5 <= abs(d) <= 3.0
            assert not (s.hold_start - 1.5 <= t <= s.hold_start + RIG.hold_s + 2.0)
            assert all(abs(t - ts) > 1.0 for ts, _ in s.steps)


def test_physical_push_limit_and_lqr_gains() -> None:
    assert RIG.physical_push_limit == pytest.approx(3.97, abs=0.01)
    k = lqr_gains()
    assert len(k) == 3 and all(g > 0 for g in k)


@pytest.mark.slow
def test_episode_is_deterministic_and_the_textbook_pid_winds_up() -> None:
    a = run_episode("cascaded", 0)
    assert a == run_episode("cascaded", 0)
    assert not a["fell"] and a["stabilization_time_s"] < 0.5
    assert run_episode("textbook", 0)["fell"]  # falls after the obstacle lets go


@pytest.mark.slow
def test_small_benchmark_run_has_the_report_shape() -> None:
    rep = run_benchmark(2, controllers=("cascaded", "lqr"), jobs=1, ceiling_episodes=1)
    assert set(rep) >= {"rig", "rows"}
    assert [r["controller"] for r in rep["rows"]] == ["cascaded", "lqr"]
    row = rep["rows"][0]
    for key in ("stabilization_time_s", "max_overshoot_deg", "oscillation_incidents", "iae"):
        assert set(row[key]) == {"median", "lo", "hi"}
    assert row["falls"] == 0
    assert 0.0 < row["push_ceiling_share"] <= 1.2
    assert set(CONTROLLERS) == {"textbook", "anti_windup", "anti_windup_lowpass", "cascaded", "lqr"}
    with pytest.raises(ValueError):
        run_benchmark(1, controllers=("pid2000",))


def test_altitude_windup_and_kick() -> None:
    from robustpid.bench.altitude import derivative_kick, windup_climb

    textbook, _ = windup_climb("none")
    clamp, _ = windup_climb("clamp")
    assert textbook["overshoot_m"] > 1.5 * clamp["overshoot_m"]
    assert textbook["recovery_s"] > 1.5 * clamp["recovery_s"]
    on_error, _ = derivative_kick("error")
    on_measurement, _ = derivative_kick("measurement")
    # the kick is kd * step / dt = 0.173 * 1 / 0.01 = 17.3 N on top of P and the hover thrust
    assert on_error["peak_command_n"] == pytest.approx(17.3 + 0.432 + 0.265, rel=0.02)
    assert on_error["peak_command_n"] > 10 * on_measurement["peak_command_n"]


def test_run_benchmark_refuses_bad_counts() -> None:
    for kwargs in (
        {"episodes": 0},
        {"episodes": 2.5},
        {"ceiling_episodes": -1},
        {"jobs": 0},
        {"controllers": []},
        {"controllers": "lqr"},
        {"controllers": ["lqr", "lqr"]},
        {"controllers": ["pd"]},
    ):
        args = {"episodes": 1, **kwargs}
        with pytest.raises((ValueError, TypeError)):
            run_benchmark(**args)  # type: ignore[arg-type]


def _slow_task(args: tuple[str, int, object]) -> dict[str, object]:
    # stands in for an episode in the workers (inherited through fork): leaves a mark, then waits
    import os
    import time

    with open(os.environ["ROBUSTPID_TEST_MARKS"], "a") as f:
        f.write(f"{args[1]}\n")
    time.sleep(0.2)
    return {"controller": args[0], "episode": args[1]}


@pytest.mark.slow
def test_an_interrupt_cancels_the_queue_and_ends_every_worker(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import multiprocessing

    import robustpid.bench.pendulum as pendulum

    if multiprocessing.get_start_method() != "fork":
        pytest.skip("the stand-in task reaches the workers through fork")
    marks = tmp_path / "marks"
    marks.touch()
    monkeypatch.setenv("ROBUSTPID_TEST_MARKS", str(marks))
    _slow_task.__module__, _slow_task.__qualname__ = pendulum.__name__, "_episode_task"
    monkeypatch.setattr(pendulum, "_episode_task", _slow_task)

    def interrupt(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_benchmark(40, controllers=("lqr",), jobs=2, ceiling_episodes=0, progress=interrupt)
    assert multiprocessing.active_children() == []  # every worker ended and was joined
    started = len(marks.read_text().split())
    time.sleep(0.5)
    assert len(marks.read_text().split()) == started  # nothing runs on
    assert started < 10  # the queue of 40 was cancelled, not drained


@pytest.mark.slow
def test_bench_quadrotor_writes_its_plots(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from robustpid.bench.quadrotor import run_quadrotor_bench

    report = run_quadrotor_bench(1, plots=tmp_path / "plots")
    names = sorted(Path(p).name for p in report["plots"])
    assert names == [
        "quadrotor_gust_0.png",
        "quadrotor_gust_1.png",
        "quadrotor_gust_2.png",
        "quadrotor_gusts.png",
    ]
    for p in report["plots"]:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError):
        run_quadrotor_bench(0)


def test_gains_replace_the_designed_settings_of_a_controller() -> None:
    from robustpid.bench.pendulum import make_controller, pid_gains

    kp, ki, kd = pid_gains()
    assert make_controller("anti_windup", lambda t: 0.0).pid.tunings[:3] == (kp, ki, kd)
    loop = make_controller("anti_windup", lambda t: 0.0, gains={"kp": 7.0, "kd": 0.4})
    assert loop.pid.tunings[:3] == (7.0, ki, 0.4)
    low = make_controller("anti_windup_lowpass", lambda t: 0.0, gains={"derivative_cutoff_hz": 5.0})
    assert low.pid.derivative_cutoff_hz == 5.0
    # the same gains as the design give the same episode; others another one
    assert run_episode("anti_windup", 1, gains={"kp": kp}) == run_episode("anti_windup", 1)
    assert run_episode("anti_windup", 1, gains={"kp": 0.5 * kp}) != run_episode("anti_windup", 1)


@pytest.mark.parametrize(
    ("controller", "gains", "error"),
    [
        ("lqr", {"kp": 1.0}, ValueError),
        ("cascaded", {"kp": 1.0}, ValueError),
        ("textbook", {"kp": -1.0}, ValueError),
        ("textbook", {"kp": float("nan")}, ValueError),
        ("textbook", [("kp", 1.0)], TypeError),
    ],
)
def test_gains_that_do_not_apply_are_refused(controller: str, gains: object, error: type) -> None:
    from robustpid.bench.pendulum import make_controller

    with pytest.raises(error, match="gains"):
        make_controller(controller, lambda t: 0.0, gains=gains)  # type: ignore[arg-type]
