"""The response analysis: pinned against python-control's step_info, and its properties.

``control.step_info`` and :func:`robustpid.analysis.step_metrics` read the same samples of
step responses of several transfer functions; the times agree to the sample and the
percentages to rounding. Hypothesis checks what must hold of any trace: invariance under a
shift or a power-of-two scale (exact in floating point), a monotone approach that never
overshoots, what "settled" means sample by sample, and the integral and tracking figures.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robustpid import analysis
from robustpid.analysis import (
    disturbance_metrics,
    event_windows,
    final_value,
    integral_errors,
    oscillation_count,
    overshoot,
    overshoot_after_events,
    settling_after_events,
    settling_time,
    step_metrics,
    tracking_error,
)
from test_docstrings import method_missing_parameters, missing_parameters, public_methods

control = pytest.importorskip("control")

SRC = Path(__file__).resolve().parents[1] / "src"
PROPERTY = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ----------------------------------------------------------------------- against step_info


def _systems() -> dict[str, Any]:
    s = control.tf("s")
    num, den = control.pade(0.5, 5)
    return {
        "first order": 2.0 / (0.5 * s + 1),
        "underdamped": 1.0 / (s**2 + 0.6 * s + 1),
        "third order": 1.0 / (s + 1) ** 3,
        "delay (pade)": control.tf(num, den) / (s + 1),
        "non-minimum phase": (1 - s) / (s**2 + s + 1),
        "negative gain": -3.0 / (s**2 + 0.8 * s + 4),
    }


BANDS = [(0.02, (0.1, 0.9)), (0.05, (0.05, 0.95)), (0.01, (0.2, 0.8))]


@pytest.mark.parametrize("name", list(_systems()))
@pytest.mark.parametrize(("band", "limits"), BANDS)
def test_step_metrics_agree_with_control_step_info(
    name: str, band: float, limits: tuple[float, float]
) -> None:
    sys_ = _systems()[name]
    t = np.linspace(0.0, 40.0, 4001)
    y = np.squeeze(control.step_response(sys_, t).outputs)
    for final in (None, float(control.dcgain(sys_))):
        if final is None:  # the final value from the data: its last sample
            info = control.step_info(y, t, SettlingTimeThreshold=band, RiseTimeLimits=limits)
        else:
            info = control.step_info(
                sys_, t, SettlingTimeThreshold=band, RiseTimeLimits=limits, final_output=final
            )
        m = step_metrics(t, y, step=final, rise_limits=limits, settling_band=band, inclusive=False)
        assert m.rise_time == info["RiseTime"]  # the same samples: exactly
        assert m.settling_time == info["SettlingTime"]
        assert m.peak_time == info["PeakTime"]
        assert abs(m.peak) == pytest.approx(info["Peak"], rel=1e-12)
        assert m.overshoot_pct == pytest.approx(info["Overshoot"], rel=1e-9, abs=1e-12)
        assert m.undershoot_pct == pytest.approx(info["Undershoot"], rel=1e-9, abs=1e-12)
        assert m.overshoot == pytest.approx(
            info["Overshoot"] / 100 * abs(m.step), rel=1e-9, abs=1e-12
        )


def test_an_edge_sample_is_inside_or_outside_as_asked() -> None:
    # the last sample outside is exactly on the 25 % edge: step_info's convention (inclusive
    # False) counts it outside, the default counts it inside
    t = np.arange(6.0)
    y = np.array([0.0, 0.5, 1.5, 0.75, 1.0, 1.0])
    info = control.step_info(y, t, SettlingTimeThreshold=0.25)
    exclusive = step_metrics(t, y, step=1.0, settling_band=0.25, inclusive=False)
    assert exclusive.settling_time == info["SettlingTime"] == 4.0
    assert step_metrics(t, y, step=1.0, settling_band=0.25).settling_time == 3.0


def test_the_documented_differences_from_step_info() -> None:
    t = np.linspace(0.0, 3.0, 301)
    y = 1.0 - np.exp(-t) * np.cos(5 * t)  # still ringing at the end
    info = control.step_info(y, t, final_output=1.0)
    m = step_metrics(t, y, step=1.0)
    assert math.isnan(info["SettlingTime"]) and m.settling_time == math.inf  # never settles
    slow = 1.0 - np.exp(-t / 10)  # never reaches 90 %
    with pytest.raises(IndexError):
        control.step_info(slow, t, final_output=1.0)
    assert step_metrics(t, slow, step=1.0).rise_time == math.inf
    deep = np.where(t < 1.0, -2.0 * np.sin(math.pi * t), 1.0 - np.exp(-(t - 1.0) * 5))
    info = control.step_info(deep, t, final_output=1.0)  # a deep undershoot: its |y| is the peak
    assert info["Peak"] == pytest.approx(2.0) and info["PeakTime"] == pytest.approx(0.5)
    m = step_metrics(t, deep, step=1.0)
    assert m.peak == pytest.approx(float(np.max(deep))) and m.peak_time > 1.0
    assert m.undershoot_pct == pytest.approx(info["Undershoot"])
    ring = step_metrics(t, y, step=1.0)
    shifted = step_metrics(t + 5.0, y, step=1.0)  # times are from the window's start
    assert shifted.peak_time == pytest.approx(ring.peak_time) and ring.peak_time < 1.0


# ---------------------------------------------------------------------------- definitions


def test_a_response_that_never_settles_or_has_no_step_is_explicit() -> None:
    t = np.linspace(0, 10, 101)
    ring = 1.0 + 0.5 * np.sin(3 * t)
    m = step_metrics(t, ring, step=1.0)
    assert m.settling_time == math.inf
    d = m.to_dict()
    assert (
        d["settling_time_s"] is None
        and "did not settle within 2 %" in d["reasons"]["settling_time_s"]
    )
    flat = step_metrics(t, np.zeros_like(t))  # the last sample is the start: no step
    assert all(
        math.isnan(getattr(flat, f))
        for f in ("rise_time", "peak", "overshoot_pct", "settling_time", "undershoot")
    )
    assert flat.final_value == 0.0 and flat.steady_state_error == 0.0
    bad = np.where(t > 5, np.nan, t / 5)
    b = step_metrics(t, bad, step=1.0)
    assert math.isnan(b.settling_time) and math.isnan(b.rise_time)
    assert b.to_dict()["reasons"]["rise_time_s"].startswith("undefined")
    never = step_metrics(t, 0.5 * (1 - np.exp(-t)), step=1.0)
    assert never.rise_time == math.inf and "never reached 90 %" in never.reasons()["rise_time_s"]


def test_a_downward_step_reads_like_an_upward_one() -> None:
    t = np.linspace(0, 10, 1001)
    up = 1.0 - np.exp(-t) * np.cos(2 * t)
    a = step_metrics(t, 2.0 + up, step=1.0, initial=2.0)
    b = step_metrics(t, 2.0 - up, step=-1.0, initial=2.0)
    for f in ("rise_time", "peak_time", "settling_time", "overshoot_pct", "undershoot_pct"):
        assert getattr(a, f) == pytest.approx(getattr(b, f), abs=1e-12), f
    assert a.overshoot == pytest.approx(b.overshoot) and a.overshoot > 0.1
    assert a.peak - 2.0 == pytest.approx(2.0 - b.peak)


def test_the_window_and_the_hold() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    y = np.where(t < 2.0, 0.0, 1.0 - np.exp(-(t - 2.0) / 0.3))
    y[(t > 6.0) & (t < 6.2)] = 0.5  # a dip later on
    whole = step_metrics(t, y, step=1.0, start=2.0)
    assert whole.settling_time == pytest.approx(6.2 - 2.0, abs=0.011)
    held = step_metrics(t, y, step=1.0, start=2.0, settling_hold=1.0)
    assert held.settling_time == pytest.approx(0.3 * math.log(50), abs=0.011)
    cut = step_metrics(t, y, step=1.0, start=2.0, stop=6.0)
    assert cut.settling_time == held.settling_time
    with pytest.raises(ValueError, match="no sample"):
        step_metrics(t, y, start=20.0)


def test_settling_after_events_windows_and_rules() -> None:
    t = np.arange(0.0, 10.0, 0.5)
    e = np.array([1.0 if 2.0 <= x < 3.0 or 6.0 <= x < 6.6 else 0.0 for x in t])
    # after the last exit, from 1 s and from 5 s (the second window ends at the trace's end)
    assert settling_after_events(t, e, [1.0, 5.0], band=0.1) == [2.0, 2.0]
    assert settling_after_events(t, e, [1.0], band=0.1, end=2.6) == [math.inf]
    # with a hold of 1 s: the first stretch lasting it
    assert settling_after_events(t, e, [1.5], band=0.1, hold=1.0) == [1.5]
    assert settling_after_events(t, e, [2.0], band=0.1, hold=1.0, cuts=[4.0]) == [1.0]
    assert settling_after_events(t, e, [2.0], band=0.1, hold=1.0, cuts=[3.5]) == [math.inf]
    assert settling_after_events(t, e, [2.0], band=0.1, window=1.0) == [1.0]
    assert settling_after_events(t, e, [2.0], band=0.1, window=1.0, include_end=False) == [math.inf]
    assert settling_after_events(t, e, [7.0], band=0.1) == [0.0]
    assert settling_after_events(t, e, [7.2], band=0.1) == [pytest.approx(0.3)]
    assert settling_after_events(t, e, [7.2], band=0.1, zero_if_inside=True) == [0.0]
    assert settling_after_events(t, e, [20.0], band=0.1) == [math.inf]  # no sample
    assert event_windows(t, [1.0, 5.0], cuts=[4.0]) == [(2, 9), (10, 20)]
    assert event_windows(t, [1.0], window=1.0, include_end=False) == [(2, 4)]
    # the band's edge
    edge = np.full_like(t, 0.1)
    assert settling_after_events(t, edge, [0.0], band=0.1) == [0.0]
    assert settling_after_events(t, edge, [0.0], band=0.1, inclusive=False) == [math.inf]
    assert settling_time(t, edge, band=0.1, target=0.0, inclusive=False) == math.inf
    nan = np.where(t > 8.0, np.nan, 0.0)  # a NaN is never inside
    assert settling_after_events(t, nan, [0.0], band=0.1) == [math.inf]


def test_overshoot_after_events_and_past_a_target() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    e = np.where(t < 1.0, 0.0, np.exp(-(t - 1.0)) * np.cos(3.0 * (t - 1.0)))
    (o,) = overshoot_after_events(t, e, [1.0])
    assert o == pytest.approx(float(np.max(-e)))
    assert overshoot_after_events(t, np.abs(e), [1.0]) == [0.0]  # never crosses back
    assert overshoot_after_events(t, e, [1.0], cuts=[1.3]) == [0.0]  # cut before the crossing
    y = 1.0 - e
    assert overshoot(t, y, 1.0) == pytest.approx(float(np.max(y)) - 1.0)
    assert overshoot(t, 2.0 - y, 1.0, initial=2.0) == pytest.approx(float(np.max(y)) - 1.0)
    assert overshoot(t, y, 1.0, stop=1.5) == 0.0
    assert math.isnan(overshoot(t, y, 1.0, initial=1.0))


def test_integral_errors_rules() -> None:
    n, dt = 101, 0.01
    t = np.arange(n) * dt
    e = 2.0 - t  # linear and positive: the trapezoid rule is exact
    trap = integral_errors(e, t=t, method="trapezoid")
    assert trap.iae == pytest.approx(2.0 - 0.5, rel=1e-12)
    assert trap.ise == pytest.approx((8.0 - 1.0) / 3.0, rel=1e-3)
    assert trap.itae == pytest.approx(1.0 - 1.0 / 3.0, rel=1e-3)
    assert integral_errors(e, dt=dt, method="trapezoid").iae == pytest.approx(trap.iae)
    rect = integral_errors(e, dt=dt)
    assert rect.iae == float(np.sum(np.abs(e)) * dt)  # the held samples, every one for dt
    assert integral_errors(e, t=t).iae == pytest.approx(rect.iae, rel=1e-12)
    uneven = np.array([0.0, 0.1, 0.5, 0.6, 2.0])
    assert integral_errors(np.ones(5), t=uneven).iae == pytest.approx(2.0 + 1.4)
    assert integral_errors(np.array([3.0]), t=np.array([1.0])).iae == 0.0
    assert math.isinf(integral_errors(np.array([1.0, math.inf]), dt=1.0).iae)
    m = disturbance_metrics(t, -np.sin(math.pi * t) * np.exp(-3 * t), dt=dt)
    assert m.peak < 0 and 0.0 < m.peak_time < 0.5 and 0.0 < m.settling_time < t[-1]


def test_tracking_error_of_scalar_and_vector_errors() -> None:
    e = np.array([3.0, -4.0, 0.0, 1.0])
    te = tracking_error(e)
    assert te.rms == math.sqrt(26.0 / 4) and te.max_abs == 4.0 and te.mean_abs == 2.0
    assert te.final_abs == 1.0
    vec = tracking_error(np.column_stack([e, np.zeros(4), -e]))
    assert vec.max_abs == pytest.approx(4.0 * math.sqrt(2)) and vec.rms == pytest.approx(
        te.rms * math.sqrt(2)
    )
    timed = tracking_error(np.array([1.0, 1.0, 3.0]), t=np.array([0.0, 3.0, 4.0]))
    assert timed.mean_abs == pytest.approx((3.0 + 2.0) / 4.0)
    assert math.isnan(tracking_error(np.array([1.0, np.nan])).rms)


def test_final_value_and_oscillation_count() -> None:
    assert final_value(np.arange(40.0)) == 38.5  # the last 40 // 20 = 2 samples
    assert final_value(np.arange(40.0), tail=0.1) == 37.5
    assert final_value(np.arange(3.0)) == 2.0  # at least one
    t = np.arange(0.0, 4.0, 0.001)
    e = np.where(t < 2.0, 0.1 * np.sin(2 * math.pi * 5 * t), 0.0)
    assert oscillation_count(t, e, amplitude=0.05) == 2
    assert oscillation_count(t, e, amplitude=0.2) == 0
    u = np.where((t > 2.1) & (t < 2.2), 1.0, np.where((t > 2.5) & (t < 2.6), -1.0, 0.0))
    assert oscillation_count(t, e, amplitude=0.2, command=u, limit=1.0) == 1


@pytest.mark.parametrize(
    ("call", "error"),
    [
        (lambda: step_metrics([0.0, 1.0, 1.0], [0.0, 1.0, 1.0]), ValueError),  # t repeats
        (lambda: step_metrics([0.0, math.nan], [0.0, 1.0]), ValueError),
        (lambda: step_metrics([0.0, 1.0], [0.0]), ValueError),
        (lambda: step_metrics([], []), ValueError),
        (lambda: step_metrics(["a", "b"], [0.0, 1.0]), TypeError),
        (lambda: step_metrics([0.0, 1.0], [True, False]), TypeError),
        (lambda: step_metrics([0.0, 1.0], [0.0, 1.0], settling_band=0.0), ValueError),
        (lambda: step_metrics([0.0, 1.0], [0.0, 1.0], settling_band=True), TypeError),
        (lambda: step_metrics([0.0, 1.0], [0.0, 1.0], rise_limits=(0.9, 0.1)), ValueError),
        (lambda: step_metrics([0.0, 1.0], [0.0, 1.0], tail=0.0), ValueError),
        (lambda: step_metrics([0.0, 1.0], [0.0, 1.0], initial=math.inf), ValueError),
        (lambda: settling_after_events([0.0, 1.0], [0.0, 1.0], [1.0, 0.0], band=1), ValueError),
        (lambda: settling_after_events([0.0, 1.0], [0.0, 1.0], [0.0], band=-1), ValueError),
        (lambda: settling_after_events([0.0, 1.0], [0.0, 1.0], [0.0], band=1, hold=-1), ValueError),
        (lambda: settling_after_events([0.0, 1.0], [0.0, 1.0], 0.0, band=1), TypeError),
        (lambda: settling_after_events([1.0, 0.0], [0.0, 1.0], [0.0], band=1), ValueError),
        (lambda: settling_after_events([0.0, 1.0], "ab", [0.0], band=1), TypeError),
        (lambda: settling_time([0.0, 1.0], [0.0, 1.0], band=1, inclusive=1), TypeError),
        (lambda: integral_errors([1.0, 2.0]), TypeError),
        (lambda: integral_errors([1.0], dt=1.0, t=[0.0]), TypeError),
        (lambda: integral_errors([1.0], dt=0.0), ValueError),
        (lambda: integral_errors([1.0], dt=1.0, method="simpson"), ValueError),
        (lambda: tracking_error(np.zeros((2, 2, 2))), ValueError),
        (lambda: tracking_error([1.0], t=[0.0]), ValueError),
        (lambda: oscillation_count([0.0, 1.0], [0.0, 1.0], amplitude=1.0, limit=1.0), TypeError),
    ],
)
def test_bad_inputs_are_refused(call: Any, error: type[Exception]) -> None:
    with pytest.raises(error):
        call()


def test_every_public_parameter_is_documented() -> None:
    seen: set[int] = set()
    for name in analysis.__all__:
        obj = getattr(analysis, name)
        if not callable(obj):
            continue
        assert missing_parameters(obj) == [], name
        if isinstance(obj, type):
            for method_name, method, doc in public_methods(obj, seen):
                assert method_missing_parameters(method, doc) == [], method_name


def test_the_standard_library_half_needs_no_numpy() -> None:
    # the demo scores its runs with it on a bare Python
    code = (
        "import sys; import robustpid.demo; from robustpid.analysis import settling_time; "
        "print(settling_time([0.0, 1.0, 2.0], [0.0, 1.0, 1.0], band=0.1, target=1.0), "
        "'numpy' in sys.modules)"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["1.0", "False"]


# ----------------------------------------------------------------------------- properties

# dyadic samples: sums, differences and power-of-two scalings below are exact
_values = st.integers(-512, 512).map(lambda k: k / 16)
_traces = st.lists(_values, min_size=2, max_size=60)


def _grid(n: int) -> np.ndarray:
    return np.arange(n) * 0.25


def _figures(m: Any) -> tuple[float, ...]:
    return (m.rise_time, m.peak_time, m.settling_time, m.overshoot_pct, m.undershoot_pct)


def _same(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return all((math.isnan(x) and math.isnan(y)) or x == y for x, y in zip(a, b, strict=True))


@PROPERTY
@given(_traces, st.integers(-1000, 1000), st.integers(-4, 4), st.integers(-100, 100))
def test_step_metrics_are_shift_and_scale_invariant(
    ys: list[float], shift: int, power: int, t_shift: int
) -> None:
    t, y = _grid(len(ys)), np.array(ys)
    base = step_metrics(t, y, step=4.0, settling_band=0.05)
    moved = step_metrics(t + t_shift, y + shift, step=4.0, initial=float(shift),
                         settling_band=0.05)  # fmt: skip
    assert _same(_figures(base), _figures(moved))
    scale = 2.0**power
    scaled = step_metrics(t * scale, y * scale, step=4.0 * scale, settling_band=0.05)
    expect = (base.rise_time * scale, base.peak_time * scale, base.settling_time * scale,
              base.overshoot_pct, base.undershoot_pct)  # fmt: skip
    assert _same(_figures(scaled), expect)
    mirrored = step_metrics(t, -y, step=-4.0, settling_band=0.05)
    assert _same(_figures(base), _figures(mirrored))


@PROPERTY
@given(st.lists(st.integers(0, 64).map(lambda k: k / 16), min_size=2, max_size=60))
def test_a_monotone_approach_does_not_overshoot(ys: list[float]) -> None:
    y = np.sort(np.array(ys))
    if y[-1] == 0.0:
        return
    m = step_metrics(_grid(len(y)), y)  # the step to the last sample
    assert m.overshoot == 0.0 and m.overshoot_pct == 0.0 and m.undershoot_pct == 0.0
    assert m.peak == y[-1] and 0.0 <= m.rise_time <= m.settling_time <= _grid(len(y))[-1]


@PROPERTY
@given(_traces, st.sampled_from([0.0625, 0.5, 2.0]), st.booleans(), st.integers(0, 59))
def test_settled_means_inside_from_that_sample_on(
    ys: list[float], band: float, inclusive: bool, first: int
) -> None:
    t, y = _grid(len(ys)), np.array(ys)
    start = float(t[min(first, len(t) - 1)])
    s = settling_time(t, y, band=band, target=1.0, start=start, inclusive=inclusive)
    dev = np.abs(y - 1.0)
    inside = dev <= band if inclusive else dev < band
    window = t >= start
    if math.isinf(s):
        assert not inside[-1]
        return
    k = int(np.flatnonzero(t == start + s)[0])
    assert np.all(inside[k:]) and (k == int(np.argmax(window)) or not inside[k - 1])


@PROPERTY
@given(_traces, st.sampled_from([0.0, 0.25, 1.0, 3.0]), st.lists(st.integers(0, 59), max_size=3))
def test_a_hold_is_a_stretch_inside_that_lasts(ys: list[float], hold: float, at: list[int]) -> None:
    t, e = _grid(len(ys)), np.array(ys)
    events = sorted({float(t[min(i, len(t) - 1)]) for i in at})
    got = settling_after_events(t, e, events, band=1.0, hold=hold)
    last_exit = settling_after_events(t, e, events, band=1.0)
    inside = np.abs(e) <= 1.0
    for k, (ev, s) in enumerate(zip(events, got, strict=True)):
        stop = events[k + 1] if k + 1 < len(events) else math.inf
        if math.isinf(s):
            continue
        i = int(np.flatnonzero(t == ev + s)[0])
        stretch = inside[i:] & (t[i:] <= stop)
        j = i + (int(np.argmin(stretch)) if not np.all(stretch) else len(stretch))
        assert np.all(inside[i:j]) and t[j - 1] - t[i] >= hold - 1e-9
        if hold == 0.0:
            assert s <= last_exit[k]  # the first entry is no later than the last exit


@PROPERTY
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=80), st.integers(1, 3))
def test_tracking_and_integral_figures_are_ordered(values: list[float], axes: int) -> None:
    e = np.array(values)
    te = tracking_error(e)
    tol = 1e-9 * (1.0 + te.max_abs)
    assert te.max_abs + tol >= te.rms >= te.mean_abs - tol >= -tol
    assert te.final_abs == abs(values[-1])
    vec = tracking_error(np.column_stack([e] * axes))
    assert vec.max_abs == pytest.approx(math.sqrt(axes) * te.max_abs)
    ie = integral_errors(e, dt=0.5)
    assert ie.iae >= 0.0 and ie.ise >= 0.0 and ie.itae >= 0.0
    assert ie.iae == pytest.approx(te.mean_abs * 0.5 * len(e), rel=1e-9, abs=1e-9)


# --- the array forms against the definitions, sample by sample --------------------------------


def _overshoot_twin(
    t: np.ndarray, e: np.ndarray, events: list[float], end: float, cuts: list[float]
) -> list[float]:
    # overshoot_after_events written with one boolean mask per window
    out = []
    for k, ev in enumerate(events):
        stop = min([end] + [c for c in cuts if c > ev] + events[k + 1 : k + 2])
        seg = e[(t >= ev) & (t < stop)]
        value = 0.0
        if len(seg):
            peak = int(np.argmax(np.abs(seg)))
            sign0 = np.sign(seg[peak])
            if sign0 != 0:
                later = seg[peak:]
                back = [i for i, v in enumerate(later) if np.sign(v) == -sign0]
                if back:
                    value = max(float(-sign0 * v) for v in later[back[0] :])
        out.append(value)
    return out


def _oscillation_twin(
    t: np.ndarray, e: np.ndarray, u: np.ndarray, limit: float, amplitude: float
) -> int:
    # oscillation_count sample by sample: a window of samples, the command at both limits or
    # four hysteresis crossings
    count = 0
    for w in range(math.floor((t[-1] - t[0]) / 1.0 + 1e-9)):
        sel = (t >= t[0] + w) & (t < t[0] + w + 1)
        if not sel.any():
            continue
        if u[sel].max() >= 0.99 * limit and u[sel].min() <= -0.99 * limit:
            count += 1
            continue
        side = n = 0
        for v in e[sel]:
            if v >= amplitude and side <= 0:
                n += side < 0
                side = 1
            elif v <= -amplitude and side >= 0:
                n += side > 0
                side = -1
        count += n >= 4
    return count


@pytest.mark.parametrize("seed", range(8))
def test_the_array_forms_equal_the_definitions_sample_by_sample(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 6000
    t = np.arange(n) * 1e-3
    if seed % 3 == 2:
        t[3000:] += 1.5  # a gap: a window without samples
    events = sorted(rng.uniform(0.0, 5.5, rng.integers(1, 6)).tolist())
    # after each event a decaying wobble, with noise and spikes: inside and outside the band,
    # crossings back through zero, windows at both command limits, NaN samples
    e = rng.normal(0.0, rng.uniform(0.0005, 0.004), n)
    for ev in events:
        after = t >= ev
        tau = t[after] - ev
        e[after] += 0.08 * np.sin(tau * rng.uniform(10, 40)) * np.exp(-tau * rng.uniform(1, 6))
    e[rng.integers(0, n, 4)] = np.nan if seed == 5 else 0.3
    u = np.clip(np.sin(t * rng.uniform(1, 20)) * rng.uniform(0.5, 1.5), -1.0, 1.0)
    cuts = sorted(rng.uniform(0.0, 6.0, rng.integers(0, 3)).tolist())
    end = float(rng.uniform(4.0, t[-1])) if seed % 2 else None
    band, hold = math.radians(1.0), float(rng.choice([0.0, 0.1, 0.5]))
    for closed in (True, False):
        kw: dict[str, Any] = {"end": end, "cuts": cuts, "include_end": closed}
        assert analysis.first_hold_after_events(
            t, e, events, band=band, hold=hold, **kw
        ) == settling_after_events(t, e, events, band=band, hold=hold, **kw)
    stop = float(t[-1])
    got = overshoot_after_events(t, e, events, end=stop, cuts=cuts, include_end=False)
    assert got == _overshoot_twin(t, e, events, stop, cuts)
    amp = math.radians(2.0)
    for limit in (1.0, 0.5, 5.0):
        want = _oscillation_twin(t, e, u, limit, amp)
        assert oscillation_count(t, e, amplitude=amp, command=u, limit=limit) == want
    wobble = np.where(np.arange(n) % 50 < 25, 2 * amp, -2 * amp)
    expected = _oscillation_twin(t, wobble, u * 0, 1.0, amp)
    assert expected >= 5
    assert oscillation_count(t, wobble, amplitude=amp, command=u * 0, limit=1.0) == expected
    assert oscillation_count(t, wobble, amplitude=amp) == expected


def test_first_hold_after_events_needs_a_hold() -> None:
    with pytest.raises(TypeError, match="hold"):
        analysis.first_hold_after_events([0.0, 1.0], [0.0, 0.0], [0.0], band=0.1, hold=None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="band"):
        analysis.first_hold_after_events([0.0, 1.0], [0.0, 0.0], [0.0], band=0.0, hold=0.1)
