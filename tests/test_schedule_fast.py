"""A schedule value that changes at every tick takes the fast path (the gains replaced in place,
the integral re-seeded without re-selecting the law): it must give exactly what the retune path
gives, i.e. a controller without a schedule whose gains are assigned by hand before each update."""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from robustpid import PID, GainSchedule, wrap_angle
from robustpid._law import CFG_FIELDS, law_for, reference
from robustpid.pid import FAULT_SCHEDULE, FAULT_SCHEDULE_RANGE

BREAKPOINTS = [0.7, 0.85, 1.0]


def _squash(e: float) -> float:
    return 2.0 * math.tanh(0.5 * e)


@st.composite
def configs(draw: st.DrawFn) -> tuple[dict[str, Any], GainSchedule]:
    cfg: dict[str, Any] = {
        "anti_windup": draw(st.sampled_from(["none", "clamp", "conditional", "back_calculation"])),
        "output_limits": draw(st.sampled_from([(None, None), (-1.0, 1.0), (-0.3, 2.0)])),
    }
    if draw(st.booleans()):
        cfg["deadband"] = draw(st.sampled_from([0.01, 0.2]))
    if draw(st.booleans()):
        cfg["error_map"] = draw(st.sampled_from([wrap_angle, _squash]))
    if draw(st.booleans()):
        cfg["direction"] = "reverse"
    if draw(st.booleans()):
        cfg["derivative_cutoff_hz"] = 20.0
    if draw(st.booleans()):
        cfg["feedforward"] = 0.2
    if draw(st.booleans()):
        cfg["integral_limits"] = (-0.8, 0.8)
    if draw(st.booleans()):
        cfg["output_rate_limit"] = 50.0
    weight = draw(st.sampled_from(["none", "fixed", "column", "crossing"]))
    if weight == "fixed":
        cfg["setpoint_weight"] = 0.6
    gain = st.floats(0.0, 4.0, allow_nan=False)
    n = len(BREAKPOINTS)
    kp = draw(st.lists(gain, min_size=n, max_size=n))
    ki = draw(st.lists(gain, min_size=n, max_size=n))
    if draw(st.booleans()):
        ki[draw(st.integers(0, n - 1))] = 0.0  # a P(D) stretch: no integrator to re-seed
    kd = draw(st.lists(st.floats(0.0, 0.2), min_size=n, max_size=n))
    b = {"column": [0.5, 0.8, 0.9], "crossing": [0.5, 1.0, 1.5]}.get(weight)
    return cfg, GainSchedule(BREAKPOINTS, kp=kp, ki=ki, kd=kd, setpoint_weight=b)


# the scheduling variable: mostly a new value every tick, sometimes the same again, a bad reading
# or one beyond the tolerance
values = st.one_of(
    st.floats(0.66, 1.04),
    st.floats(0.66, 1.04),
    st.floats(0.66, 1.04),
    st.sampled_from([math.nan, math.inf, 0.5, 1.5, 0.7, 1.0]),
)
samples = st.tuples(
    st.floats(-2.0, 2.0),  # setpoint
    st.floats(-2.0, 2.0),  # measurement
    st.sampled_from([0.001, 0.002, 0.0007]),  # dt
    values,
    st.booleans(),  # the value as numpy's float64 (converted: the law's other path)
)


@settings(max_examples=150, deadline=None)
@given(config=configs(), seq=st.lists(samples, min_size=2, max_size=40), change=st.integers(0, 40))
def test_a_value_changing_every_tick_gives_what_the_retune_by_hand_gives(
    config: tuple[dict[str, Any], GainSchedule], seq: list, change: int
) -> None:
    cfg, schedule = config
    fast = PID(1.0, 0.5, 0.01, schedule=schedule, **cfg)
    byhand = PID(1.0, 0.5, 0.01, **cfg)
    faults = 0
    for k, (sp, y, dt, x, as_numpy) in enumerate(seq):
        if k == change:  # a setting changed between ticks is kept, the gains too
            fast.output_limits = byhand.output_limits = (-0.5, 0.5)
        gains = schedule.lookup(x)
        if gains is None:
            faults += 1
        else:
            kp, ki, kd, b = gains
            new = (kp, ki, kd, byhand.setpoint_weight if b is None else b)
            if new != (*byhand.tunings, byhand.setpoint_weight):  # (the same gains: no retune)
                byhand.tunings = (kp, ki, kd)
                byhand.setpoint_weight = new[3]
        u = fast.update(sp, y, dt, schedule_value=np.float64(x) if as_numpy else x)
        v = byhand.update(sp, y, dt)
        assert u == v, k
        assert fast.integral == byhand.integral, k
        assert fast.tunings == byhand.tunings and fast.setpoint_weight == byhand.setpoint_weight
        assert fast.components == byhand.components, k
        assert fast.fault_count == byhand.fault_count + faults
        if gains is None:
            assert fast.last_fault in (FAULT_SCHEDULE, FAULT_SCHEDULE_RANGE)


def test_the_fast_path_does_not_reselect_the_law() -> None:
    # a new value every tick re-seeds the integral in place: the law is not compiled again
    pid = PID(2.0, 1.0, 0.01, schedule=GainSchedule(BREAKPOINTS, kp=[3.0, 2.4, 2.0], ki=1.0))
    pid.update(1.0, 0.5, 0.001, schedule_value=1.0)
    cfg, cls = pid._cfg, type(pid)
    for k in range(1, 105):  # (0.688 at the end: clamped to the table, within its tolerance)
        pid.update(1.0, 0.5, 0.001, schedule_value=1.0 - 0.003 * k)
        assert pid._cfg is cfg and type(pid) is cls
    assert pid.tunings[0] == 3.0
    # back-calculation's 1 / Tt follows the gains (the same law, which reads it from _tt_inv)
    table = GainSchedule(BREAKPOINTS, kp=[3.0, 2.4, 2.0], ki=1.0)
    back = PID(2.0, 1.0, anti_windup="back_calculation", schedule=table)
    back.update(1.0, 0.5, 0.001, schedule_value=1.0)
    cfg, cls = back._cfg, type(back)
    back.update(1.0, 0.5, 0.001, schedule_value=0.7)
    assert back._cfg is cfg and type(back) is cls
    assert back._tt_inv == 1.0 / 3.0  # Ti = kp / ki
    assert back._tt_inv == back._law_settings()["tt_inv"]


def test_a_setting_changed_from_another_thread_is_kept_while_the_gains_change_every_tick() -> None:
    # the fast path never writes the law's settings tuple: a setter running in another thread
    # between (or during) scheduled updates is never undone, and 1 / Tt follows both
    table = GainSchedule(BREAKPOINTS, kp=[3.0, 2.4, 2.0], ki=[1.5, 1.2, 1.0], kd=0.01)
    pid = PID(2.0, 1.0, 0.01, anti_windup="back_calculation", schedule=table)
    stop = threading.Event()
    limits = [(-1.0, 1.0), (-2.0, 2.0)]

    def setter() -> None:
        k = 0
        while not stop.is_set():
            pid.output_limits = limits[k % 2]
            pid.tracking_time = [None, 0.5][k % 2]
            k += 1

    worker = threading.Thread(target=setter)
    worker.start()
    try:
        for k in range(20_000):
            pid.update(1.0, 0.5, 0.001, schedule_value=1.0 - 0.3 * (k % 1000) / 1000)
    finally:
        stop.set()
        worker.join()
    pid.update(1.0, 0.5, 0.001, schedule_value=0.8)  # (re-selects if the last change asked it)
    fresh = pid._law_settings()
    assert pid._cfg is not None
    assert pid._cfg[1:] == tuple(fresh[f] for f in law_for(pid._cfg[0]).fields)
    assert pid._tt_inv == fresh["tt_inv"]
    assert pid.output_limits == limits[0] or pid.output_limits == limits[1]


def test_the_general_law_takes_the_schedule_as_the_specialised_one_does() -> None:
    # the template run with its flags as variables (robustpid._law.reference) computes the fast
    # path exactly as the law specialised for the feature set does
    table = GainSchedule(BREAKPOINTS, kp=[3.0, 2.4, 2.0], ki=[1.5, 0.0, 1.0], kd=[0.0, 0.1, 0.05])
    options: dict[str, Any] = {
        "schedule": table,
        "anti_windup": "back_calculation",
        "output_limits": (-1.0, 1.0),
        "deadband": 0.05,
        "error_map": _squash,
        "setpoint_weight": 0.7,
    }
    fast = PID(2.0, 1.0, 0.01, **options)
    slow = PID(2.0, 1.0, 0.01, **options)
    feats = fast._features()
    assert {"sched", "back", "deadband", "emap", "weight"} <= feats
    general = reference(feats)
    for k in range(200):
        sp, y, x = 1.0 + 0.5 * math.sin(0.1 * k), 0.3 * math.cos(0.07 * k), 1.0 - 0.0015 * k
        slow._cfg = (feats, *(slow._law_settings()[f] for f in CFG_FIELDS))
        u = fast.update(sp, y, 0.001, schedule_value=x)
        v = general.update(slow, sp, y, 0.001, None, None, x)
        assert u == v and fast.integral == slow.integral, k
        assert fast.tunings == slow.tunings, k
