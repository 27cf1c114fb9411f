"""The PID's settings record is the one source of every option (docs/develop.md, "How to add a
PID option"): the constructor, the attributes, the repr, the rules and the law's feature set and
settings all come from it, so an option added there and forgotten elsewhere fails here."""

from __future__ import annotations

import dataclasses
import inspect
import math
import typing
from typing import Any

import pytest

from robustpid import PID, GainSchedule, wrap_angle
from robustpid._law import CFG_FIELDS, FLAGS
from robustpid.pid import _FIELDS, _Setting, _Settings


def fake_clock() -> float:
    return 0.0


#: A controller the examples change one option of (with an integral: tracking_time counts).
BASE: dict[str, Any] = {"kp": 1.0, "ki": 1.0, "kd": 0.0}

#: For every option, a value other than its default (with the options it needs to be valid).
#: A new field without an entry here fails test_every_option_has_an_example.
EXAMPLES: dict[str, dict[str, Any]] = {
    "kp": {"kp": 2.0},
    "ki": {"ki": 0.5},
    "kd": {"kd": 0.1},
    "setpoint": {"setpoint": 1.5},
    "output_limits": {"output_limits": (-1.0, 2.0)},
    "anti_windup": {"anti_windup": "back_calculation"},
    "integral_limits": {"integral_limits": (-0.5, 0.5)},
    "tracking_time": {"tracking_time": 0.3},
    "derivative_on": {"derivative_on": "error"},
    "derivative_cutoff_hz": {"derivative_cutoff_hz": 20.0},
    "setpoint_weight": {"setpoint_weight": 0.5},
    "output_rate_limit": {"output_rate_limit": 10.0},
    "feedforward": {"feedforward": 0.25},
    "error_map": {"error_map": wrap_angle},
    "dt_policy": {"dt_policy": "nominal", "nominal_dt": 0.01},
    "nominal_dt": {"nominal_dt": 0.01},
    "dt_limits": {"dt_policy": "clamped", "dt_limits": (0.001, 0.02)},
    "max_dt": {"max_dt": 0.5},
    "starting_output": {"starting_output": 0.2},
    "deadband": {"deadband": 0.05},
    "direction": {"direction": "reverse"},
    "schedule": {"schedule": GainSchedule([0.0, 1.0], kp=[1.0, 2.0], ki=0.5)},
    "clock": {"clock": fake_clock},
}

#: Options the law does not read, and the slot the controller keeps each in instead.
NOT_READ_BY_THE_LAW = {"setpoint": "_setpoint", "clock": "_clock"}

#: A value each settable option refuses.
BAD: dict[str, Any] = {
    "output_limits": (1.0, 0.0),
    "anti_windup": "bogus",
    "integral_limits": "x",
    "tracking_time": -1.0,
    "derivative_cutoff_hz": 0.0,
    "output_rate_limit": math.nan,
    "feedforward": math.inf,
    "max_dt": True,
}

LIVE = [f.name for f in dataclasses.fields(_Settings) if f.metadata["live"]]
SHOWN = [f.name for f in dataclasses.fields(_Settings) if not f.metadata["live"]]
SETTABLE = [n for n in SHOWN if _FIELDS[n].metadata["settable"]]
FIXED = [n for n in SHOWN if not _FIELDS[n].metadata["settable"]]


def law_of(pid: PID) -> tuple[frozenset[str], dict[str, Any]]:
    # what the law is specialised for and what it reads
    return pid._features(), pid._law_settings()


def test_every_option_has_an_example() -> None:
    assert set(EXAMPLES) == set(_FIELDS)
    for name, kwargs in EXAMPLES.items():
        assert kwargs[name] != _FIELDS[name].default, name


def test_the_constructor_takes_exactly_the_record_fields_with_their_defaults() -> None:
    params = list(inspect.signature(PID).parameters.values())
    fields = dataclasses.fields(_Settings)
    assert [p.name for p in params] == [f.name for f in fields]
    for p, f in zip(params, fields, strict=True):
        default = inspect.Parameter.empty if f.default is dataclasses.MISSING else f.default
        assert p.default == default, f.name
        kind = (
            inspect.Parameter.KEYWORD_ONLY if f.kw_only else inspect.Parameter.POSITIONAL_OR_KEYWORD
        )
        assert p.kind == kind, f.name
    # and the defaults are what a controller built without the options has
    assert PID(1.0)._current() == _Settings(1.0)


def test_the_constructor_names_the_pid_in_a_wrong_call() -> None:
    with pytest.raises(TypeError, match=r"PID\.__init__\(\) got an unexpected keyword argument"):
        PID(1.0, output_limit=(0.0, 1.0))  # type: ignore[call-arg]
    with pytest.raises(TypeError, match=r"PID\.__init__\(\) missing 1 required"):
        PID()  # type: ignore[call-arg]


@pytest.mark.parametrize("name", SHOWN)
def test_every_option_is_an_attribute_of_the_type_the_record_declares(name: str) -> None:
    attr = vars(PID)[name]
    assert isinstance(attr, _Setting) and attr.name == name
    assert attr.__doc__, name  # from the field's rule
    declared = typing.get_args(attr.__orig_class__)[0]  # type: ignore[attr-defined]
    assert declared == typing.get_type_hints(_Settings)[name], name
    pid = PID(**{**BASE, **EXAMPLES[name]})
    assert getattr(pid, name) == EXAMPLES[name][name]


@pytest.mark.parametrize("name", LIVE)
def test_the_live_options_have_properties_of_their_own(name: str) -> None:
    # (the gains are published to the law from any thread, the setpoint is set every tick)
    assert isinstance(vars(PID)[name], property)
    pid = PID(**{**BASE, **EXAMPLES[name]})
    assert getattr(pid, name) == EXAMPLES[name][name]
    assert getattr(pid._current(), name) == EXAMPLES[name][name]


@pytest.mark.parametrize("name", list(_FIELDS))
def test_every_option_is_in_the_repr_and_round_trips(name: str) -> None:
    pid = PID(**{**BASE, **EXAMPLES[name]})
    text = repr(pid)
    assert f"{name}=" in text
    names = {"PID": PID, "GainSchedule": GainSchedule, "wrap_angle": wrap_angle}
    again = eval(text, {**names, "fake_clock": fake_clock})
    assert again._current() == pid._current()
    assert repr(again) == text


def test_the_repr_leaves_out_the_defaults() -> None:
    assert repr(PID(1.0)) == "PID(kp=1.0, ki=0.0, kd=0.0)"


@pytest.mark.parametrize("name", list(_FIELDS))
def test_every_option_reaches_the_law_or_is_declared_not_to(name: str) -> None:
    pid, base = PID(**{**BASE, **EXAMPLES[name]}), PID(**BASE)
    if name in NOT_READ_BY_THE_LAW:
        assert law_of(pid) == law_of(base), name
        slot = NOT_READ_BY_THE_LAW[name]
        assert getattr(pid, slot) != getattr(base, slot)
    else:
        assert law_of(pid) != law_of(base), name


def test_the_law_settings_and_features_are_the_templates() -> None:
    everything: dict[str, Any] = {}
    for kwargs in EXAMPLES.values():
        if "dt_policy" not in kwargs:
            everything.update(kwargs)
    settings = _Settings(**everything)
    assert tuple(settings.law_settings()) == CFG_FIELDS
    names = {flag.lower() for flag in FLAGS}
    assert settings.features() <= names
    for policy in ("dt_policy", "dt_limits"):
        assert _Settings(1.0, **EXAMPLES[policy]).features() <= names


@pytest.mark.parametrize("name", SETTABLE)
def test_setting_an_option_respecialises_the_law_as_a_new_controller(name: str) -> None:
    pid = PID(**BASE)
    pid.update(0.0, 0.0, 0.01)
    setattr(pid, name, EXAMPLES[name][name])
    fresh = PID(**{**BASE, **EXAMPLES[name]})
    assert type(pid) is type(fresh)
    assert pid._cfg == fresh._cfg and pid._features() == fresh._features()
    assert getattr(pid, name) == EXAMPLES[name][name]


@pytest.mark.parametrize("name", FIXED)
def test_a_fixed_option_is_refused_by_assignment_and_changed_only_through_the_record(
    name: str,
) -> None:
    pid = PID(**BASE)
    with pytest.raises(AttributeError, match=name):
        setattr(pid, name, EXAMPLES[name][name])
    assert pid._current() == PID(**BASE)._current()
    pid._configure(**EXAMPLES[name])
    pid.reset()  # (starting_output is where a reset starts from)
    fresh = PID(**{**BASE, **EXAMPLES[name]})
    assert type(pid) is type(fresh) and pid._cfg == fresh._cfg


@pytest.mark.parametrize("name", SETTABLE)
def test_the_constructor_and_the_setter_refuse_alike_and_a_refusal_changes_nothing(
    name: str,
) -> None:
    assert set(BAD) == set(SETTABLE)
    with pytest.raises((TypeError, ValueError)) as built:
        PID(**BASE, **{name: BAD[name]})
    pid = PID(**BASE)
    before = (repr(pid), pid._cfg)
    with pytest.raises(built.type) as assigned:
        setattr(pid, name, BAD[name])
    assert str(assigned.value) == str(built.value)
    assert (repr(pid), pid._cfg) == before


def test_the_live_setters_use_the_record_rules() -> None:
    pid = PID(**BASE)
    for name in LIVE:
        with pytest.raises(ValueError) as assigned:
            setattr(pid, name, math.inf)
        with pytest.raises(ValueError) as built:
            PID(**{**BASE, name: math.inf})
        assert str(assigned.value) == str(built.value), name


def test_new_gains_never_replace_the_record() -> None:
    # Only a setter replaces the record: gains published from one thread (picked up by the
    # update law) and a setting changed from another cannot undo each other.
    pid = PID(1.0, 1.0, output_limits=(-1.0, 1.0))
    pid.update(0.5, 0.0, 0.01)
    record = pid._settings
    pid.tunings = (2.0, 0.5, 0.1)
    pid.setpoint_weight = 0.5
    pid.update(0.5, 0.0, 0.01)
    assert pid._settings is record
    assert pid._gains == (2.0, 0.5, 0.1, 0.5) and "weight" in pid._features()
    pid.output_limits = (-2.0, 2.0)
    assert pid._gains == (2.0, 0.5, 0.1, 0.5) and pid._law_settings()["kp"] == 2.0
    assert repr(pid) == (
        "PID(kp=2.0, ki=0.5, kd=0.1, output_limits=(-2.0, 2.0), setpoint_weight=0.5)"
    )
