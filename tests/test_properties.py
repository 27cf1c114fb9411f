"""Properties over random configurations and input sequences, and the twin cross-check."""

from __future__ import annotations

import math
import random
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robustpid import PID, wrap_angle
from robustpid._law import CFG_FIELDS, _source, law_for, reference
from twin import TwinPID

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
moderate = st.floats(min_value=-3.0, max_value=3.0)
gain = st.floats(min_value=0.0, max_value=20.0)
dt_st = st.floats(min_value=1e-4, max_value=0.05)
anything = st.one_of(
    finite,
    st.just(math.nan),
    st.just(math.inf),
    st.just(-math.inf),
)


@st.composite
def configs(draw: st.DrawFn) -> dict[str, Any]:
    # limits small beside the errors, so that saturation and anti-windup are exercised often
    lo = draw(st.floats(min_value=-5.0, max_value=0.0))
    hi = draw(st.floats(min_value=0.0, max_value=5.0))
    cfg: dict[str, Any] = {
        "kp": draw(gain),
        "ki": draw(gain),
        "kd": draw(st.floats(min_value=0.0, max_value=1.0)),
        "output_limits": (lo, hi) if draw(st.booleans()) else (None, None),
        "anti_windup": draw(st.sampled_from(["none", "clamp", "conditional", "back_calculation"])),
        "derivative_on": draw(st.sampled_from(["measurement", "error"])),
        "setpoint_weight": draw(st.sampled_from([1.0, 0.5, 0.0])),
        "feedforward": draw(st.floats(min_value=-5.0, max_value=5.0)),
    }
    if draw(st.booleans()):
        cfg["derivative_cutoff_hz"] = draw(st.floats(min_value=0.5, max_value=200.0))
    if draw(st.booleans()):
        cfg["output_rate_limit"] = draw(st.floats(min_value=0.1, max_value=1e3))
    if draw(st.booleans()):
        ilim = draw(st.floats(min_value=0.1, max_value=30.0))
        cfg["integral_limits"] = (-ilim, ilim)
    if draw(st.booleans()):
        cfg["tracking_time"] = draw(st.floats(min_value=0.01, max_value=2.0))
    if draw(st.booleans()):
        cfg["error_map"] = wrap_angle
    if draw(st.booleans()):
        cfg["max_dt"] = draw(st.floats(min_value=0.005, max_value=0.05))
    if draw(st.booleans()):
        cfg["deadband"] = draw(st.floats(min_value=0.0, max_value=1.0))
    if draw(st.booleans()):
        cfg["direction"] = "reverse"
    policy = draw(st.sampled_from(["measured", "nominal", "clamped"]))
    # (max_dt below nominal_dt or the dt_limits maximum is refused: a normal tick would stall)
    top = cfg.get("max_dt", 0.05)
    if policy == "nominal":
        cfg["dt_policy"] = policy
        cfg["nominal_dt"] = draw(st.floats(min_value=1e-4, max_value=top))
    elif policy == "clamped":
        cfg["dt_policy"] = policy
        cfg["dt_limits"] = (0.001, min(0.02, top))
    return cfg


samples = st.lists(
    st.tuples(moderate, moderate, dt_st, st.one_of(st.none(), moderate)), min_size=1, max_size=80
)
dirty_samples = st.lists(
    st.tuples(anything, anything, st.one_of(dt_st, anything)), min_size=1, max_size=60
)

SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(cfg=configs(), seq=samples)
def test_specialised_law_agrees_with_the_literal_twin(cfg: dict[str, Any], seq: list) -> None:
    pid = PID(**cfg)
    twin = TwinPID(**cfg)
    for sp, y, dt, rate in seq:
        u = pid.update(sp, y, dt, measurement_rate=rate)
        v = twin.update(sp, y, dt, rate)
        assert u == pytest.approx(v, rel=1e-9, abs=1e-9)
        assert pid.integral == pytest.approx(twin.integral, rel=1e-9, abs=1e-9)


@SETTINGS
@given(cfg=configs(), seq=samples, new=st.tuples(gain, gain, gain))
def test_retune_agrees_with_the_twin(cfg: dict[str, Any], seq: list, new: tuple) -> None:
    pid = PID(**cfg)
    twin = TwinPID(**cfg)
    half = len(seq) // 2
    for i, (sp, y, dt, rate) in enumerate(seq):
        if i == half:
            pid.tunings = new
            twin.retune(*new)
        assert pid.update(sp, y, dt, measurement_rate=rate) == pytest.approx(
            twin.update(sp, y, dt, rate), rel=1e-9, abs=1e-9
        )


@SETTINGS
@given(cfg=configs(), seq=dirty_samples)
def test_output_is_always_finite_and_inside_the_limits(cfg: dict[str, Any], seq: list) -> None:
    pid = PID(**cfg)
    lo, hi = pid.output_limits
    for sp, y, dt in seq:
        u = pid.update(sp, y, dt)
        assert math.isfinite(u)
        assert lo is None or u >= lo
        assert hi is None or u <= hi
        for value in pid.components[:5]:
            assert math.isfinite(value)
        assert math.isfinite(pid.integral)


@SETTINGS
@given(cfg=configs(), seq=samples)
def test_slew_never_exceeds_rate_times_dt(cfg: dict[str, Any], seq: list) -> None:
    cfg["output_rate_limit"] = cfg.get("output_rate_limit", 10.0)
    cfg.pop("max_dt", None)
    pid = PID(**cfg)
    prev = pid.last_output
    for sp, y, dt, rate in seq:
        u = pid.update(sp, y, dt, measurement_rate=rate)
        assert abs(u - prev) <= cfg["output_rate_limit"] * dt * (1 + 1e-9) + 1e-12
        prev = u


@SETTINGS
@given(cfg=configs(), before=dirty_samples, after=samples)
def test_reset_equals_new(cfg: dict[str, Any], before: list, after: list) -> None:
    used = PID(**cfg)
    for sp, y, dt in before:
        used.update(sp, y, dt)
    used.reset()
    new = PID(**cfg)
    for sp, y, dt, rate in after:
        assert used.update(sp, y, dt, measurement_rate=rate) == new.update(
            sp, y, dt, measurement_rate=rate
        )


@SETTINGS
@given(cfg=configs(), seq=samples, bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_one_bad_sample_changes_nothing(cfg: dict[str, Any], seq: list, bad: float) -> None:
    clean = PID(**cfg)
    hit = PID(**cfg)
    for i, (sp, y, dt, rate) in enumerate(seq):
        if i == len(seq) // 2:
            assert hit.update(sp, bad, dt) == hit.last_output
        assert hit.update(sp, y, dt, measurement_rate=rate) == clean.update(
            sp, y, dt, measurement_rate=rate
        )
    assert hit.fault_count == 1


FEATURES = [
    "emap",
    "weight",
    "derr",
    "filter",
    "slew",
    "stall",
    "ilim",
    "deadband",
    "reverse",
    "manual",
    "hold",
    "seed",
]
STRATEGIES = {None: "none", "clamp": "clamp", "cond": "conditional", "back": "back_calculation"}
# samples (setpoint, measurement, dt, measurement_rate): a stall (dt > max_dt), a measured rate,
# saturation both ways; a track() report after the second
LAW_SAMPLES = [
    (1.0, 0.2, 0.01, None),
    (1.0, 0.4, 0.013, 0.5),
    (0.5, 0.9, 0.08, None),
    (-3.0, 2.5, 0.004, None),
    (1.0, 1.0, 0.01, -2.0),
    (2.0, -1.0, 0.03, None),
]


def _pid_with(feats: frozenset[str]) -> PID:
    # a controller whose feature set is ``feats``
    aw = next((f for f in ("clamp", "cond", "back") if f in feats), None)
    kw: dict[str, Any] = {
        "output_limits": (-1.0, 1.5),
        "feedforward": 0.1,
        "anti_windup": STRATEGIES[aw],
        "error_map": wrap_angle if "emap" in feats else None,
        "setpoint_weight": 0.5 if "weight" in feats else 1.0,
        "derivative_on": "error" if "derr" in feats else "measurement",
        "derivative_cutoff_hz": 20.0 if "filter" in feats else None,
        "output_rate_limit": 30.0 if "slew" in feats else None,
        "max_dt": 0.05 if "stall" in feats else None,
        "integral_limits": (-0.8, 0.8) if "ilim" in feats else (None, None),
        "starting_output": 0.3 if "seed" in feats else None,
        "deadband": 0.15 if "deadband" in feats else 0.0,
        "direction": "reverse" if "reverse" in feats else "direct",
    }
    if "nominal" in feats:
        kw.update(dt_policy="nominal", nominal_dt=0.01)
    if "clamped" in feats:
        kw.update(dt_policy="clamped", dt_limits=(0.005, 0.02))
    pid = PID(2.0, 1.5, 0.05, setpoint=1.0, **kw)
    if "hold" in feats:
        pid.integrator_hold = True
    if "manual" in feats:
        pid.set_auto_mode(False, 0.2)
    assert pid._features() == feats
    return pid


def _state(pid: PID) -> dict[str, Any]:
    names = {n for c in type(pid).__mro__ for n in getattr(c, "__slots__", ())} - {"_cfg"}
    return {n: getattr(pid, n) for n in sorted(names) if hasattr(pid, n)}


def _feature_sets(per_group: int, seed: int = 12) -> list[frozenset[str]]:
    # every dt policy and anti-windup strategy, each with ``per_group`` random option sets
    rng = random.Random(seed)
    out = []
    for aw in STRATEGIES:
        for policy in (None, "nominal", "clamped"):
            for mask in rng.sample(range(1 << len(FEATURES)), per_group):
                feats = {f for i, f in enumerate(FEATURES) if mask >> i & 1}
                if aw:
                    feats |= {"aw", aw}
                if policy:
                    feats.add(policy)
                out.append(frozenset(feats))
    return out


@pytest.mark.parametrize("call", [False, True], ids=["update", "call"])
def test_every_specialised_law_agrees_with_the_general_law(call: bool) -> None:
    # the template run with its flags as variables is the reference: each specialisation (192
    # of the 12,288 feature sets, every strategy and dt policy) must compute exactly what it does
    for feats in _feature_sets(16, seed=12 + call):
        src, fields = _source(feats | {"call"} if call else feats)
        compile(src, "<test>", "exec")
        law = law_for(feats)
        assert law.fields == fields and set(fields) <= set(CFG_FIELDS)
        fast, slow = _pid_with(feats), _pid_with(feats)
        assert type(fast)._law is law.update  # type: ignore[attr-defined]
        for i, (sp, y, dt, rate) in enumerate(LAW_SAMPLES):
            # (the feature set changes on the way: the seed is used up, a stall holds)
            now = slow._features()
            general = reference(now)
            slow._cfg = (now, *(slow._law_settings()[f] for f in CFG_FIELDS))
            if call:
                fast.setpoint = slow.setpoint = sp
                u = fast(y, dt, rate)
                v = general.call(slow, y, dt, rate)
            else:
                u = fast.update(sp, y, dt, rate)
                v = general.update(slow, sp, y, dt, rate)
            assert u == v, (sorted(feats), i)
            assert _state(fast) == _state(slow), (sorted(feats), i)
            if i == 1:
                fast.track(u - 0.25)
                slow.track(v - 0.25)


def test_the_general_law_reads_every_setting_and_retunes_like_the_specialised_one() -> None:
    feats = frozenset({"aw", "back", "filter", "slew"})
    general = reference(feats)
    assert general.fields == CFG_FIELDS
    pid = PID(
        1.0,
        2.0,
        0.1,
        anti_windup="back_calculation",
        derivative_cutoff_hz=10.0,
        output_rate_limit=5.0,
        output_limits=(-1.0, 1.0),
    )
    twin = TwinPID(
        1.0,
        2.0,
        0.1,
        anti_windup="back_calculation",
        derivative_cutoff_hz=10.0,
        output_rate_limit=5.0,
        output_limits=(-1.0, 1.0),
    )
    for k, (sp, y, dt, rate) in enumerate(LAW_SAMPLES[:2] * 3):
        if k == 3:
            pid.tunings = (2.0, 1.0, 0.0)
            twin.retune(2.0, 1.0, 0.0)
        else:
            pid._cfg = (pid._features(), *(pid._law_settings()[f] for f in CFG_FIELDS))
        # (after a retune the general law finds no settings: it re-seeds and runs the new law)
        u = general.update(pid, sp, y, dt, rate)
        assert u == pytest.approx(twin.update(sp, y, dt, rate), rel=1e-12, abs=1e-12)
