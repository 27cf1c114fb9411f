"""The registry of rigs: every name and number of a rig is written once, and every user reads it.

The command line's choices are the registries' (read back from the parser); the default setups,
the tuning experiments and the benchmarks carry the values of the rig they are built for: each
is built for a changed rig (its module's rig swapped for one with other numbers), so a number
restated as a literal keeps the old value and fails.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
from typing import Any

import pytest

import robustpid
from helpers import modules_loaded_by, third_party
from robustpid.plants import AltitudeParams, DCMotorParams
from robustpid.sim import rigs
from robustpid.sim.rigs import ALTITUDE, DC_MOTOR, PENDULUM, QUADROTOR, RIGS, loop_key

pytest.importorskip("numpy")

#: A pendulum rig with other numbers than the registry's, everywhere a user could restate one.
OTHER_PENDULUM = dataclasses.replace(
    PENDULUM,
    mass=0.6,
    length=0.25,
    torque_limit=1.5,
    motor_lag_s=0.004,
    encoder_counts=2048,
    gyro_noise=0.03,
    gyro_bias=0.02,
    physics_hz=4000.0,
    control_hz=500.0,
    setpoint_deg=4.0,
)
OTHER_ALTITUDE = dataclasses.replace(
    ALTITUDE,
    params=AltitudeParams(mass=0.03, thrust_max=0.7, motor_tau=0.02),
    physics_hz=2000.0,
    control_hz=200.0,
    range_noise=0.01,
)
OTHER_DC_MOTOR = dataclasses.replace(
    DC_MOTOR,
    params=DCMotorParams(gear_ratio=5.0),
    voltage_limit=24.0,
    encoder_counts=100,
    speed_noise=0.1,
    physics_hz=2000.0,
    control_hz=500.0,
    position_cutoff_hz=50.0,
)


def _subparser(name: str) -> argparse.ArgumentParser:
    from robustpid.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def _choices(parser: argparse.ArgumentParser, dest: str) -> tuple[str, ...]:
    action = next(a for a in parser._actions if a.dest == dest)
    assert action.choices is not None, dest
    return tuple(action.choices)


# --- the names -------------------------------------------------------------------------------


def test_every_cli_choice_is_the_registries() -> None:
    from robustpid.bench import TARGETS
    from robustpid.sim import PLANTS
    from robustpid.sim.vehicle_setups import SCENARIOS
    from robustpid.tuning import plants as tuning_plants

    tunable = tuple(name for name, rig in RIGS.items() if rig.loops)
    assert tunable and tunable == tuning_plants.PLANTS
    assert _choices(_subparser("tune"), "plant") == tunable
    several = [name for name in tunable if len(RIGS[name].loops) > 1]
    loops = tuple(lp.name for name in several for lp in RIGS[name].loops)
    assert loops and _choices(_subparser("tune"), "loop") == loops
    for name in tunable:
        assert tuning_plants.LOOPS[name] == tuple(lp.name for lp in RIGS[name].loops)

    scenarios = tuple(s for rig in RIGS.values() for s in rig.scenarios)
    assert scenarios and _choices(_subparser("sim"), "scenario") == scenarios == SCENARIOS
    assert tuple(RIGS) == PLANTS

    bench = _subparser("bench")
    assert _choices(bench, "target") == TARGETS
    assert set(TARGETS) <= set(RIGS)
    assert bench.get_default("target") == TARGETS[0]


def test_the_registry_names_every_plant_the_simulator_knows_once() -> None:
    from robustpid.sim import setups

    assert list(setups._SETUPS) == list(RIGS)
    for name, rig in RIGS.items():
        assert rig.name == name
        assert isinstance(rig, rigs.NamedRig)
        assert setups.default_simulator(name)[0].plant.name == rig.plant().name


def test_every_loop_names_signals_its_plant_has() -> None:
    for rig in RIGS.values():
        plant = rig.plant()
        assert len(set(rig.loop_names)) == len(rig.loops)
        for lp in rig.loops:
            assert lp.measurement in plant.output_names, (rig.name, lp)
            assert lp.command in plant.input_names, (rig.name, lp)
            assert lp.rate_output is None or lp.rate_output in plant.output_names
            assert rig.loop(lp.name) is lp
        if isinstance(rig, rigs.SimulatedRig):
            assert set(rig.actuators()) <= set(plant.input_names)
            assert set(rig.sensors()) <= set(plant.output_names)
        with pytest.raises(ValueError, match="no loop"):
            rig.loop("no_such_loop")


def test_every_loop_has_one_tuning_experiment() -> None:
    from robustpid.tuning import loops

    keys = [loop_key(name, lp.name) for name, rig in RIGS.items() for lp in rig.loops]
    assert sorted(loops._EXPERIMENTS) == sorted(
        (name, lp.name) for name, rig in RIGS.items() for lp in rig.loops
    )
    assert list(loops.LOOPS) == keys
    assert loop_key("dc_motor", "speed") == "dc_motor"
    assert loop_key("dc_motor", "position") == "dc_motor_position"
    with pytest.raises(ValueError, match="no loop"):
        loop_key("pendulum", "height")
    for key in keys:
        assert loops.plant_loop(key).name == key


def test_the_scenarios_are_the_quadrotor_rig_s() -> None:
    from robustpid.sim.vehicle_setups import SCENARIOS, quadrotor_scenario

    assert SCENARIOS is QUADROTOR.scenarios
    for name in SCENARIOS:
        sim, _, seconds = quadrotor_scenario(name)
        assert seconds > 0 and sim.plant.name == QUADROTOR.plant().name


def _loaded_by(statement: str) -> list[str]:
    # helpers.modules_loaded_by in a fresh isolated interpreter, on the robustpid under test
    # (not whichever one is installed)
    src = str(Path(robustpid.__file__).resolve().parents[1])
    return modules_loaded_by(f"import sys; sys.path.insert(0, {src!r}); {statement}")


@pytest.mark.parametrize(
    "statement",
    [
        "import robustpid.sim.rigs",
        "import robustpid.bench",
        "from robustpid.cli import build_parser; build_parser()",
    ],
)
def test_the_rigs_and_the_parser_load_no_third_party_module(statement: str) -> None:
    loaded = _loaded_by(statement)
    assert "robustpid.sim.rigs" in loaded
    assert third_party(loaded) == []


def test_every_sim_name_resolves_from_the_package() -> None:
    import importlib

    import robustpid.sim as sim

    for name in sim.__all__:
        module = importlib.import_module(f"robustpid.sim.{sim._EXPORTS[name]}")
        assert getattr(sim, name) is getattr(module, name)
    assert set(sim.__all__) == set(sim._EXPORTS) <= set(dir(sim))
    with pytest.raises(AttributeError):
        sim.no_such_name  # noqa: B018


# --- the numbers: each user built for a changed rig carries its values ------------------------


def _check_hardware(sim: Any, rig: Any, outputs: tuple[str, ...]) -> None:
    # the simulator carries the rig's plant, physics rate, actuators and the sensors of outputs
    assert sim.physics_hz == rig.physics_hz
    assert sim.plant.params == rig.plant().params
    for name, act in rig.actuators().items():
        got = sim.actuators[name]
        assert (got.lo, got.hi, got.lag_s) == (act.lo, act.hi, act.lag_s)
    expected = rig.sensors(outputs)
    assert set(sim.sensors) == set(expected)
    for name, sensor in expected.items():
        got = sim.sensors[name]
        assert (got.noise_std, got.bias, got.resolution) == (
            sensor.noise_std,
            sensor.bias,
            sensor.resolution,
        )


def _hardware(rig: Any) -> list[Any]:
    acts = [(a.lo, a.hi, a.lag_s) for a in rig.actuators().values()]
    sensors = [(s.noise_std, s.bias, s.resolution) for s in rig.sensors().values()]
    return [rig.physics_hz, rig.control_hz, rig.plant().params, *acts, *sensors]


def test_the_other_rigs_differ_where_they_are_checked() -> None:
    # the checks below would pass by accident if a changed number equalled the registry's
    for other, rig in (
        (OTHER_PENDULUM, PENDULUM),
        (OTHER_ALTITUDE, ALTITUDE),
        (OTHER_DC_MOTOR, DC_MOTOR),
    ):
        for mine, theirs in zip(_hardware(other), _hardware(rig), strict=True):
            assert mine != theirs
    for other, rig in ((OTHER_PENDULUM, PENDULUM), (OTHER_ALTITUDE, ALTITUDE)):
        assert other.pid_gains() != rig.pid_gains()
        assert other.setup_gains() != rig.setup_gains()


def test_the_setups_read_the_rig(monkeypatch: pytest.MonkeyPatch) -> None:
    from robustpid.sim import setups

    monkeypatch.setattr(setups, "PENDULUM", OTHER_PENDULUM)
    monkeypatch.setattr(setups, "ALTITUDE", OTHER_ALTITUDE)
    monkeypatch.setattr(setups, "DC_MOTOR", OTHER_DC_MOTOR)
    for name, rig, loop, gains in (
        ("pendulum", OTHER_PENDULUM, "angle", OTHER_PENDULUM.setup_gains()),
        ("altitude", OTHER_ALTITUDE, "height", OTHER_ALTITUDE.setup_gains()),
        ("dc_motor", OTHER_DC_MOTOR, "position", OTHER_DC_MOTOR.position_gains()),
    ):
        sim, _ = setups.default_simulator(name)
        lp = rig.loop(loop)
        _check_hardware(sim, rig, lp.outputs)
        (ctrl,) = sim.controllers
        assert (ctrl.name, ctrl.measurement, ctrl.command, ctrl.rate_output) == (
            lp.name,
            lp.measurement,
            lp.command,
            lp.rate_output,
        )
        assert ctrl.rate_hz == rig.control_hz
        assert ctrl.pid.tunings == gains
    lo, hi = setups.default_simulator("dc_motor")[0].controllers[0].pid.output_limits
    assert (lo, hi) == (-OTHER_DC_MOTOR.voltage_limit, OTHER_DC_MOTOR.voltage_limit)
    pid = setups.default_simulator("dc_motor")[0].controllers[0].pid
    assert pid.derivative_cutoff_hz == OTHER_DC_MOTOR.position_cutoff_hz
    pid = setups.default_simulator("pendulum")[0].controllers[0].pid
    assert pid.output_limits == (-OTHER_PENDULUM.torque_limit, OTHER_PENDULUM.torque_limit)
    pid = setups.default_simulator("altitude")[0].controllers[0].pid
    assert pid.output_limits == (0.0, OTHER_ALTITUDE.params.thrust_max)


def test_the_tuning_experiments_read_the_rig(monkeypatch: pytest.MonkeyPatch) -> None:
    from robustpid.tuning import loops

    monkeypatch.setattr(loops, "PENDULUM", OTHER_PENDULUM)
    monkeypatch.setattr(loops, "ALTITUDE", OTHER_ALTITUDE)
    monkeypatch.setattr(loops, "DC_MOTOR", OTHER_DC_MOTOR)
    for key, rig, loop in (
        ("pendulum", OTHER_PENDULUM, "angle"),
        ("altitude", OTHER_ALTITUDE, "height"),
        ("dc_motor", OTHER_DC_MOTOR, "speed"),
        ("dc_motor_position", OTHER_DC_MOTOR, "position"),
    ):
        spec = loops.plant_loop(key)
        lp = rig.loop(loop)
        assert (spec.measurement, spec.command, spec.rate_output) == (
            lp.measurement,
            lp.command,
            lp.rate_output,
        )
        assert (spec.rate_hz, spec.physics_hz) == (rig.control_hz, rig.physics_hz)
        assert spec.model is not None and spec.model.delay == 0.5 / rig.control_hz
        _check_hardware(spec.simulator([]), rig, lp.outputs)
    spec = loops.plant_loop("pendulum")
    assert spec.noise_std == OTHER_PENDULUM.encoder_resolution
    assert spec.step_size == math.radians(OTHER_PENDULUM.setpoint_deg)
    assert spec.output_limits == (-OTHER_PENDULUM.torque_limit, OTHER_PENDULUM.torque_limit)
    spec = loops.plant_loop("altitude")
    assert spec.noise_std == OTHER_ALTITUDE.range_noise
    assert spec.u0 == OTHER_ALTITUDE.params.hover_thrust
    assert spec.output_limits == (0.0, OTHER_ALTITUDE.params.thrust_max)
    spec = loops.plant_loop("dc_motor")
    assert spec.noise_std == OTHER_DC_MOTOR.speed_noise
    spec = loops.plant_loop("dc_motor_position")
    assert spec.noise_std == OTHER_DC_MOTOR.angle_resolution
    assert spec.derivative_cutoff_hz == OTHER_DC_MOTOR.position_cutoff_hz
    assert spec.output_limits == (-OTHER_DC_MOTOR.voltage_limit, OTHER_DC_MOTOR.voltage_limit)


def test_the_benchmarks_read_the_rig(monkeypatch: pytest.MonkeyPatch) -> None:
    from robustpid.bench import altitude, pendulum

    sched = pendulum.episode_schedule(0, OTHER_PENDULUM)
    for name in pendulum.CONTROLLERS:
        sim = pendulum.build_simulator(name, sched, seed=0, rig=OTHER_PENDULUM)
        _check_hardware(sim, OTHER_PENDULUM, PENDULUM.loop("angle").outputs)
        if name != "cascaded":  # the cascade's rates are its levels'
            assert sim.controllers[0].rate_hz == OTHER_PENDULUM.control_hz
    ctrl = pendulum.make_controller("anti_windup", lambda t: 0.0, OTHER_PENDULUM)
    assert ctrl.pid.tunings == OTHER_PENDULUM.pid_gains() == pendulum.pid_gains(OTHER_PENDULUM)

    monkeypatch.setattr(altitude, "RIG", OTHER_ALTITUDE)
    monkeypatch.setattr(altitude, "P", OTHER_ALTITUDE.params)
    _, res = altitude.derivative_kick("measurement")
    assert res.physics_hz == OTHER_ALTITUDE.physics_hz
    assert altitude._gains() == OTHER_ALTITUDE.pid_gains()
    t = res.t[res.t < 0.1]
    assert len(t) == round(0.1 * OTHER_ALTITUDE.control_hz)  # recorded at the control rate


# --- the gains: one design per rig, each user's numbers as before -----------------------------


def test_each_rig_s_gains_are_its_design() -> None:
    from robustpid.bench import altitude, pendulum
    from robustpid.tuning import tune_plant
    from robustpid.tuning.rules import (
        pole_placement_double_integrator,
        pole_placement_unstable_second_order,
    )

    p, d = PENDULUM.params, PENDULUM.design
    rule = pole_placement_unstable_second_order(p.inertia, p.mass * p.gravity * p.length)
    assert (d.wn, d.zeta, d.integral_factor) == (15.0, 0.7, 10.0)  # the rule's defaults
    assert PENDULUM.pid_gains() == rule.as_tuple() == pendulum.pid_gains()
    assert tune_plant("pendulum").gains.as_tuple() == PENDULUM.pid_gains()
    kp, ki, kd = PENDULUM.setup_gains()
    assert (kp, kd) == (rule.kp, rule.kd) and ki == PENDULUM.setup_ki != rule.ki

    m, d = ALTITUDE.params.mass, ALTITUDE.design
    rule = pole_placement_double_integrator(m, d.wn, d.zeta, d.integral_factor)
    assert ALTITUDE.pid_gains() == rule.as_tuple() == altitude._gains()
    assert tune_plant("altitude").gains.as_tuple() == ALTITUDE.pid_gains()
    kp, ki, kd = ALTITUDE.setup_gains()
    assert (kp, kd) == (rule.kp, rule.kd) and ki == ALTITUDE.setup_ki != rule.ki


def test_the_tuned_gains_follow_the_rig(monkeypatch: pytest.MonkeyPatch) -> None:
    from robustpid.tuning import loops, plants

    for module in (loops, plants):
        monkeypatch.setattr(module, "PENDULUM", OTHER_PENDULUM)
        monkeypatch.setattr(module, "ALTITUDE", OTHER_ALTITUDE)
    assert plants.tune_plant("pendulum").gains.as_tuple() == OTHER_PENDULUM.pid_gains()
    assert plants.tune_plant("altitude").gains.as_tuple() == OTHER_ALTITUDE.pid_gains()
