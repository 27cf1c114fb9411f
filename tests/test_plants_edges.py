"""Edges of the plants and the simulator: every parameter validated, divergence stopped.

Each plant's parameter dataclass refuses, at construction, every value outside its physical
range (NaN and infinity included) with an error naming ``<Class>.<field>``; every part of the
simulator refuses bad settings with an error naming the parameter; a run whose plant state turns
NaN or infinite stops with :class:`robustpid.sim.SimulationDivergedError` (or, when asked,
returns the run so far marked ``diverged``), and no metric is NaN.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pickle
import subprocess
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest

import robustpid.sim as rsim
from robustpid import PID, Cascade, Level
from robustpid.controllers import WaypointPath
from robustpid.plants import (
    Altitude,
    AltitudeParams,
    CartPole,
    CartPoleParams,
    DCMotor,
    DCMotorParams,
    Pendulum,
    PendulumParams,
    PlanarQuadrotor,
    PlanarQuadrotorParams,
    Plant,
    Quadrotor,
    QuadrotorParams,
    check_plant,
)
from robustpid.sim import (
    Actuator,
    CascadeLoop,
    Gust,
    Hold,
    Kick,
    PIDLoop,
    RandomKicks,
    Sensor,
    Simulator,
    StepDisturbance,
    default_simulator,
    result_metrics,
    simulate,
)
from robustpid.sim.parts import steps
from robustpid.sim.vehicle_setups import QuadrotorCascadeLoop, quadrotor_scenario

NAN, INF = math.nan, math.inf

# ------------------------------------------------------------------------------ plant params

#: The allowed range of every field of every plant's parameter dataclass.
RULES: dict[type, dict[str, str]] = {
    PendulumParams: {
        "mass": "positive",
        "length": "positive",
        "friction": "nonnegative",
        "gravity": "nonnegative",
    },
    CartPoleParams: {
        "cart_mass": "positive",
        "pole_mass": "positive",
        "half_length": "positive",
        "gravity": "nonnegative",
        "cart_friction": "nonnegative",
    },
    AltitudeParams: {
        "mass": "positive",
        "gravity": "nonnegative",
        "drag": "nonnegative",
        "thrust_max": "positive",
        "motor_tau": "nonnegative",
        "battery_sag": "share",
        "sag_time": "positive",
    },
    PlanarQuadrotorParams: {
        "mass": "positive",
        "inertia": "positive",
        "arm": "positive",
        "gravity": "nonnegative",
        "drag": "nonnegative",
        "thrust_max": "positive",
        "motor_tau": "nonnegative",
    },
    DCMotorParams: {
        "inertia": "positive",
        "friction": "nonnegative",
        "k": "positive",
        "resistance": "positive",
        "inductance": "optional_positive",
        "gear_ratio": "positive",
        "efficiency": "fraction",
        "load_inertia": "nonnegative",
    },
    QuadrotorParams: {
        "mass": "positive",
        "gravity": "nonnegative",
        "ixx": "positive",
        "iyy": "positive",
        "izz": "positive",
        "arm": "positive",
        "kf": "positive",
        "torque_ratio": "positive",
        "omega_max": "positive",
        "motor_tau": "nonnegative",
        "drag_xy": "nonnegative",
        "drag_z": "nonnegative",
    },
}

BAD_VALUES = {
    "positive": (NAN, INF, -INF, 0.0, -1.0),
    "nonnegative": (NAN, INF, -INF, -1e-9),
    "optional_positive": (NAN, INF, 0.0, -1.0),
    "fraction": (NAN, INF, 0.0, -0.1, 1.5),
    "share": (NAN, INF, -1e-9, 1.0, 1.5),  # [0, 1)
}
#: Values at the edge of each range that must stay accepted.
EDGE_VALUES = {
    "nonnegative": (0.0,),
    "optional_positive": (None,),
    "fraction": (1.0,),
    "share": (0.0, 0.999),
}

VALUE_CASES = [
    pytest.param(cls, field, bad, id=f"{cls.__name__}.{field}={bad}")
    for cls, fields in RULES.items()
    for field, rule in fields.items()
    for bad in BAD_VALUES[rule]
]
TYPE_CASES = [
    pytest.param(cls, field, bad, id=f"{cls.__name__}.{field}={bad!r}")
    for cls, fields in RULES.items()
    for field, rule in fields.items()
    for bad in (("1.0", True) if rule == "optional_positive" else ("1.0", True, None))
]
EDGE_CASES = [
    pytest.param(cls, field, ok, id=f"{cls.__name__}.{field}={ok}")
    for cls, fields in RULES.items()
    for field, rule in fields.items()
    for ok in EDGE_VALUES.get(rule, ())
]


def test_the_rules_cover_every_field_of_every_plant_parameter_class() -> None:
    for cls, fields in RULES.items():
        assert [f.name for f in dataclasses.fields(cls)] == list(fields), cls.__name__


@pytest.mark.parametrize(("cls", "field", "bad"), VALUE_CASES)
def test_a_parameter_outside_its_range_is_refused_by_name(cls: type, field: str, bad: Any) -> None:
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field}"):
        cls(**{field: bad})


@pytest.mark.parametrize(("cls", "field", "bad"), TYPE_CASES)
def test_a_parameter_that_is_not_a_number_is_a_type_error(cls: type, field: str, bad: Any) -> None:
    with pytest.raises(TypeError, match=rf"{cls.__name__}\.{field}"):
        cls(**{field: bad})


@pytest.mark.parametrize(("cls", "field", "ok"), EDGE_CASES)
def test_the_edge_of_each_range_is_allowed(cls: type, field: str, ok: Any) -> None:
    assert getattr(cls(**{field: ok}), field) == ok


def test_dataclasses_replace_validates_too() -> None:
    with pytest.raises(ValueError, match=r"DCMotorParams\.resistance"):
        dataclasses.replace(DCMotorParams(), resistance=0.0)  # was a ZeroDivisionError
    with pytest.raises(ValueError, match=r"QuadrotorParams\.motor_tau"):
        dataclasses.replace(QuadrotorParams(), motor_tau=-1.0)


def test_dc_motor_params_that_used_to_divide_by_zero_or_run_to_nan() -> None:
    for field in ("resistance", "gear_ratio", "efficiency"):
        with pytest.raises(ValueError, match=field):
            DCMotorParams(**{field: 0.0})
    for field in ("inertia", "friction", "k", "resistance"):
        with pytest.raises(ValueError, match=field):
            DCMotorParams(**{field: -1.0})


def test_a_rigid_body_inertia_must_satisfy_the_triangle_inequality() -> None:
    with pytest.raises(ValueError, match="izz"):
        QuadrotorParams(ixx=1e-5, iyy=1e-5, izz=3e-5)
    QuadrotorParams(ixx=1e-5, iyy=2e-5, izz=3e-5)  # a flat plate: the equality holds


def test_numbers_are_stored_as_floats() -> None:
    p = PendulumParams(mass=np.float32(0.5), length=1)
    assert type(p.mass) is float and type(p.length) is float and p.length == 1.0


@pytest.mark.parametrize(
    "plant", [Pendulum, CartPole, Altitude, PlanarQuadrotor, DCMotor, Quadrotor], ids=str
)
def test_a_plant_wants_its_own_parameter_class(plant: Callable[[Any], Plant]) -> None:
    with pytest.raises(TypeError, match="params"):
        plant(PendulumParams() if plant is not Pendulum else CartPoleParams())


def test_initial_and_hover_states_refuse_bad_heights() -> None:
    for plant in (PlanarQuadrotor(), Quadrotor()):
        for bad in (NAN, INF, -1.0):
            with pytest.raises(ValueError, match="height"):
                plant.hover_state(bad)  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="torque_limit"):
        Pendulum().max_recoverable_kick(NAN)
    with pytest.raises(ValueError, match="voltage"):
        DCMotorParams().steady_speed(INF)


# --------------------------------------------------------------------- rotors without lag


def test_a_quadrotor_without_rotor_lag_is_a_valid_plant() -> None:
    plant = Quadrotor(QuadrotorParams(motor_tau=0.0))
    assert len(plant.state_names) == 13 and len(plant.initial_state()) == 13
    check_plant(plant)
    # the rotors are their saturated commands: hover holds, the outputs show the clipping
    x = plant.hover_state(1.0)
    u = plant.hover_input()
    for _ in range(1000):
        plant.step(0.0, x, u, [0.0] * 6, 1e-3)
        plant.post_step(x)
    assert x[2] == pytest.approx(1.0, abs=1e-9)
    top = plant.params.omega_max
    y = plant.outputs(0.0, x, [-5.0, 1e9, 100.0, 0.0])
    assert y[-4:] == [0.0, top, 100.0, 0.0]


def test_without_lag_the_quadrotor_is_the_limit_of_a_short_lag() -> None:
    # the same rotor command step with a 20 us lag and with none: the attitude rates agree to
    # the lag's share of the run
    u = [1500.0, 1800.0, 1500.0, 1800.0]  # a yaw torque
    finals = []
    for tau in (2e-5, 0.0):
        plant = Quadrotor(QuadrotorParams(motor_tau=tau))
        x = plant.hover_state(1.0)
        if tau:
            x[13:17] = u
        for _ in range(20000):
            plant.step(0.0, x, u, [0.0] * 6, 1e-5)
            plant.post_step(x)
        finals.append(x[12])
    assert finals[1] != 0.0
    assert finals[0] == pytest.approx(finals[1], rel=1e-3)


# ------------------------------------------------------------------------------ sim parts


def cascade() -> Cascade:
    return Cascade([Level("angle", PID(1.0), 100.0), Level("rate", PID(1.0), 100.0)])


class Dummy:
    """A controller that does nothing."""

    record_names: tuple[str, ...] = ()

    def __init__(self, rate_hz: float = 100.0, name: str = "dummy") -> None:
        self.rate_hz, self.name = rate_hz, name

    def bind(self, plant: Plant) -> None:
        pass

    def reset(self) -> None:
        pass

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        pass

    def record(self) -> tuple[float, ...]:
        return ()


def pid_loop(**kw: Any) -> PIDLoop:
    return PIDLoop(PID(1.0), "theta", "torque", **kw)


def sim(**kw: Any) -> Simulator:
    return Simulator(Pendulum(), [], **kw)


# (what, call, exception, the parameter named in the message)
SIM_CASES: list[tuple[str, Callable[[], object], type, str]] = [
    ("physics_hz=inf", lambda: sim(physics_hz=INF), ValueError, "physics_hz"),
    ("physics_hz=nan", lambda: sim(physics_hz=NAN), ValueError, "physics_hz"),
    ("physics_hz='1000'", lambda: sim(physics_hz="1000"), TypeError, "physics_hz"),
    ("record_hz=0", lambda: sim(record_hz=0.0), ValueError, "record_hz"),
    ("record_hz=nan", lambda: sim(record_hz=NAN), ValueError, "record_hz"),
    ("seed=-1", lambda: sim(seed=-1), ValueError, "seed"),
    ("seed=1.5", lambda: sim(seed=1.5), TypeError, "seed"),
    ("plant", lambda: Simulator("pendulum", []), TypeError, "plant"),  # type: ignore[arg-type]
    ("controllers=obj", lambda: Simulator(Pendulum(), [object()]), TypeError, "Controller"),
    ("controller rate 0", lambda: Simulator(Pendulum(), [Dummy(0.0)]), ValueError, "rate_hz"),
    ("controller rate inf", lambda: Simulator(Pendulum(), [Dummy(INF)]), ValueError, "rate_hz"),
    ("same names", lambda: Simulator(Pendulum(), [Dummy(), Dummy()]), ValueError, "dummy"),
    ("actuator kind", lambda: sim(actuators={"torque": 1.0}), TypeError, "actuators"),
    ("sensor kind", lambda: sim(sensors={"theta": None}), TypeError, "sensors"),
    ("disturbance kind", lambda: sim(disturbances=[1.0]), TypeError, "disturbances"),
    ("PIDLoop rate_hz=0", lambda: pid_loop(rate_hz=0.0), ValueError, "rate_hz"),
    ("PIDLoop rate_hz=inf", lambda: pid_loop(rate_hz=INF), ValueError, "rate_hz"),
    ("PIDLoop rate_hz=True", lambda: pid_loop(rate_hz=True), TypeError, "rate_hz"),
    ("PIDLoop setpoint=nan", lambda: pid_loop(setpoint=NAN), ValueError, "setpoint"),
    ("PIDLoop setpoint arity", lambda: pid_loop(setpoint=lambda a, b: 0.0), TypeError, "setpoint"),
    ("PIDLoop feedforward=inf", lambda: pid_loop(feedforward=INF), ValueError, "feedforward"),
    ("PIDLoop name", lambda: pid_loop(name=3), TypeError, "name"),
    ("PIDLoop pid", lambda: PIDLoop(1.0, "theta", "torque"), TypeError, "pid"),  # type: ignore[arg-type]
    ("PIDLoop measurement", lambda: PIDLoop(PID(1.0), None, "torque"), TypeError, "measurement"),  # type: ignore[arg-type]
    (
        "CascadeLoop str",
        lambda: CascadeLoop(cascade(), "th", "torque"),
        TypeError,
        "measurements",
    ),
    (
        "CascadeLoop rates",
        lambda: CascadeLoop(cascade(), ["theta", "omega"], "torque", rates=[None]),
        ValueError,
        "rate",
    ),
    ("CascadeLoop cascade", lambda: CascadeLoop(PID(1.0), ["x"], "u"), TypeError, "cascade"),
    ("Actuator limits nan", lambda: Actuator(limits=(NAN, 1.0)), ValueError, "limits"),
    ("Actuator limits str", lambda: Actuator(limits="ab"), TypeError, "limits"),  # type: ignore[arg-type]
    ("Actuator lag nan", lambda: Actuator(lag_s=NAN), ValueError, "lag_s"),
    ("Actuator lag -1", lambda: Actuator(lag_s=-1.0), ValueError, "lag_s"),
    ("Actuator rate_limit inf", lambda: Actuator(rate_limit=INF), ValueError, "rate_limit"),
    ("Actuator dead_zone nan", lambda: Actuator(dead_zone=NAN), ValueError, "dead_zone"),
    ("Actuator reset nan", lambda: Actuator().reset(NAN), ValueError, "value"),
    ("Sensor noise nan", lambda: Sensor(noise_std=NAN), ValueError, "noise_std"),
    ("Sensor bias inf", lambda: Sensor(bias=INF), ValueError, "bias"),
    ("Sensor resolution 0", lambda: Sensor(resolution=0.0), ValueError, "resolution"),
    ("Sensor delay 1.5", lambda: Sensor(delay_samples=1.5), TypeError, "delay_samples"),  # type: ignore[arg-type]
    ("Sensor rate inf", lambda: Sensor(rate_hz=INF), ValueError, "rate_hz"),
    ("Step value nan", lambda: StepDisturbance("torque", NAN), ValueError, "value"),
    ("Step window", lambda: StepDisturbance("torque", 1.0, 2.0, 1.0), ValueError, "end"),
    ("Step start nan", lambda: StepDisturbance("torque", 1.0, NAN), ValueError, "start"),
    ("Step channel", lambda: StepDisturbance(0, 1.0), TypeError, "channel"),  # type: ignore[arg-type]
    ("Gust sigma nan", lambda: Gust("torque", NAN, 1.0), ValueError, "sigma"),
    ("Gust tau inf", lambda: Gust("torque", 1.0, INF), ValueError, "tau"),
    ("Gust gain nan", lambda: Gust("torque", 1.0, 1.0, gain=NAN), ValueError, "gain"),
    ("Dryden airspeed 0", lambda: Gust.dryden("f", 1.0, 10.0, 0.0), ValueError, "airspeed"),
    ("Kick times nan", lambda: Kick("omega", [NAN], [1.0]), ValueError, "times"),
    ("Kick deltas inf", lambda: Kick("omega", [1.0], [INF]), ValueError, "deltas"),
    ("Kick lengths", lambda: Kick("omega", [1.0, 2.0], [1.0]), ValueError, "length"),
    ("Kick times str", lambda: Kick("omega", "12", [1.0, 2.0]), TypeError, "times"),
    (
        "RandomKicks interval 0",
        lambda: RandomKicks("omega", (1.0, 2.0), (0.0, 0.0)),
        ValueError,
        "interval",
    ),
    (
        "RandomKicks magnitude nan",
        lambda: RandomKicks("omega", (NAN, 2.0), (1.0, 2.0)),
        ValueError,
        "magnitude",
    ),
    (
        "RandomKicks magnitude reversed",
        lambda: RandomKicks("omega", (2.0, 1.0), (1.0, 2.0)),
        ValueError,
        "magnitude",
    ),
    ("Hold duration 0", lambda: Hold("theta", 0.0, 1.0, 0.0), ValueError, "duration"),
    ("Hold value nan", lambda: Hold("theta", NAN, 1.0, 1.0), ValueError, "value"),
    ("steps()", lambda: steps(), ValueError, "steps"),
    ("steps twice", lambda: steps((0.0, 1.0), (0.0, 2.0)), ValueError, "two values"),
    ("steps nan", lambda: steps((0.0, NAN)), ValueError, "value"),
    ("default_simulator seed", lambda: default_simulator("pendulum", seed=-1), ValueError, "seed"),
    (
        "default_simulator setpoint",
        lambda: default_simulator("pendulum", setpoint=NAN),
        ValueError,
        "setpoint",
    ),
    ("default_simulator plant", lambda: default_simulator(3), ValueError, "plant"),  # type: ignore[arg-type]
    ("simulate seconds nan", lambda: simulate("pendulum", NAN), ValueError, "seconds"),
    ("simulate seconds -1", lambda: simulate("pendulum", -1.0), ValueError, "seconds"),
    ("WaypointPath nan", lambda: WaypointPath([(0.0, 0.0, NAN)]), ValueError, "waypoints"),
    ("WaypointPath none", lambda: WaypointPath([]), ValueError, "waypoints"),
    ("WaypointPath dwell", lambda: WaypointPath([(0, 0, 1)], dwell=NAN), ValueError, "dwell"),
    (
        "QuadrotorCascadeLoop setpoint",
        lambda: QuadrotorCascadeLoop(Quadrotor(), (NAN, 0.0, 1.0)),
        ValueError,
        "setpoint",
    ),
    (
        "QuadrotorCascadeLoop yaw",
        lambda: QuadrotorCascadeLoop(Quadrotor(), (0.0, 0.0, 1.0), yaw=INF),
        ValueError,
        "yaw",
    ),
    ("scenario seed", lambda: quadrotor_scenario("steps", seed=-1), ValueError, "seed"),
    (
        "scenario gust",
        lambda: quadrotor_scenario("steps", gust_sigma=INF),
        ValueError,
        "gust_sigma",
    ),
]


@pytest.mark.parametrize(
    ("call", "exc", "named"), [pytest.param(c, e, n, id=w) for w, c, e, n in SIM_CASES]
)
def test_every_sim_part_refuses_bad_settings_by_name(
    call: Callable[[], object], exc: type, named: str
) -> None:
    with pytest.raises(exc, match=named):
        call()


RUN_CASES: list[tuple[str, dict[str, Any], type, str]] = [
    ("seconds=-1", {"seconds": -1.0}, ValueError, "seconds"),
    ("seconds=nan", {"seconds": NAN}, ValueError, "seconds"),
    ("seconds=inf", {"seconds": INF}, ValueError, "seconds"),
    ("seconds='1'", {"seconds": "1"}, TypeError, "seconds"),
    ("x0 nan", {"seconds": 0.1, "x0": [NAN, 0.0]}, ValueError, "theta"),
    ("x0 inf", {"seconds": 0.1, "x0": [0.0, INF]}, ValueError, "omega"),
    ("x0 short", {"seconds": 0.1, "x0": [0.0]}, ValueError, "x0"),
    ("x0 str", {"seconds": 0.1, "x0": "ab"}, TypeError, "x0"),
    ("u0 nan", {"seconds": 0.1, "u0": [NAN]}, ValueError, "torque"),
    ("u0 long", {"seconds": 0.1, "u0": [0.0, 0.0]}, ValueError, "u0"),
    ("on_divergence", {"seconds": 0.1, "on_divergence": "go on"}, ValueError, "on_divergence"),
]


@pytest.mark.parametrize(
    ("kw", "exc", "named"), [pytest.param(k, e, n, id=w) for w, k, e, n in RUN_CASES]
)
def test_run_refuses_bad_arguments_by_name(kw: dict[str, Any], exc: type, named: str) -> None:
    with pytest.raises(exc, match=named):
        Simulator(Pendulum(), [pid_loop()]).run(**kw)


def test_run_of_zero_seconds_is_the_initial_row() -> None:
    res = Simulator(Pendulum(), [pid_loop(setpoint=0.1)]).run(0.0, [0.2, 0.0])
    assert res.t.tolist() == [0.0] and res.x.tolist() == [[0.2, 0.0]]
    assert res.signals["pid.setpoint"].tolist() == [0.1]


def test_an_initial_state_that_is_not_finite_is_refused() -> None:
    class NanStart(Pendulum):
        def initial_state(self) -> list[float]:
            return [NAN, 0.0]

    with pytest.raises(ValueError, match="initial_state"):
        Simulator(NanStart(), []).run(0.1)


def test_an_actuator_lag_of_zero_is_no_lag() -> None:
    act = Actuator(limits=(-1.0, 1.0), lag_s=0.0)
    assert act.lag_s is None and act.apply(0.5, 1e-3) == 0.5 and act.apply(3.0, 1e-3) == 1.0
    # so a plant without motor lag gets its default loop
    p = PlanarQuadrotorParams(motor_tau=0.0)
    assert Actuator(limits=(0.0, p.thrust_max), lag_s=p.motor_tau).apply(1.0, 1e-3) == 1.0


def test_kicks_given_out_of_order_are_applied_in_time_order() -> None:
    kick = Kick("omega", [0.2, 0.1], [1.0, 2.0])
    assert kick.times == [0.1, 0.2] and kick.deltas == [2.0, 1.0]
    res = Simulator(Pendulum(), [], disturbances=[kick]).run(0.15, [0.0, 0.0])
    assert res.state("omega")[-1] == pytest.approx(2.0, abs=0.1)


def test_a_record_that_does_not_match_record_names_is_named() -> None:
    class Liar(Dummy):
        record_names = ("a", "b")

        def record(self) -> tuple[float, ...]:
            return (1.0,)

    with pytest.raises(ValueError, match="liar"):
        Simulator(Pendulum(), [Liar(name="liar")]).run(0.05)


# ------------------------------------------------------------------------------ divergence


class Blowup(Plant):
    """``dx/dt = x^2``: from 1 at t = 0 it reaches infinity at t = 1 s."""

    name = "blowup"
    state_names = ("x", "v")
    input_names = ("u",)
    disturbance_names = ()
    output_names = ("x",)

    def initial_state(self) -> list[float]:
        return [1.0, 0.0]

    def derivatives(
        self, t: float, x: Sequence[float], u: Sequence[float], w: Sequence[float]
    ) -> list[float]:
        return [x[0] * x[0], 0.0]

    def outputs(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        return [x[0]]


def blowup_sim(**kw: Any) -> Simulator:
    loop = PIDLoop(PID(1.0), "x", "u", setpoint=0.0, rate_hz=100.0, name="loop")
    return Simulator(Blowup(), [loop], physics_hz=1000.0, **kw)


def test_a_state_that_turns_non_finite_stops_the_run_with_time_and_names() -> None:
    with pytest.raises(rsim.SimulationDivergedError, match=r"t = 1\.0\d* s.*x=") as info:
        blowup_sim().run(3.0)
    err = info.value
    assert isinstance(err, ValueError)
    assert 1.0 <= err.t <= 1.1 and err.names == ("x",) and not math.isfinite(err.state[0])
    assert "v=" not in str(err).split("inputs")[0]  # only the non-finite components
    partial = err.result
    assert partial.diverged and partial.diverged_at == err.t
    assert np.all(np.isfinite(partial.x)) and partial.t[-1] < err.t
    again = pickle.loads(pickle.dumps(err))  # a process pool sends it back
    assert str(again) == str(err) and again.t == err.t and again.names == err.names


def test_on_divergence_stop_returns_the_run_so_far_marked_diverged() -> None:
    sim = blowup_sim()
    res = sim.run(3.0, on_divergence="stop")
    assert res.diverged and res.diverged_at is not None and 1.0 <= res.diverged_at <= 1.1
    assert "diverged" in (res.divergence or "")
    assert np.all(np.isfinite(res.x)) and len(res.t) < 3.0 * 100
    metrics = result_metrics(sim, res)
    assert metrics["diverged_at_s"] == res.diverged_at
    assert metrics["loop.rms_error"] is None and metrics["loop.final_abs_error"] is None
    json.dumps(metrics, allow_nan=False)  # standard JSON
    assert rsim.metrics_of(res, "loop")["rms_error"] is None


def test_divergence_is_caught_between_recorded_rows_and_without_controllers() -> None:
    # recording at 10 Hz, no controller: the check runs at every recorded row
    res = Simulator(Blowup(), [], physics_hz=1000.0, record_hz=10.0).run(2.0, on_divergence="stop")
    assert res.diverged and np.all(np.isfinite(res.x)) and res.t[-1] <= 1.0


def test_an_unstable_loop_that_overflows_inside_a_step_is_divergence() -> None:
    # a far too high gain and no torque limit: the angle overflows inside an RK4 stage, where
    # math.sin(inf) used to end the run with a bare "ValueError: math domain error"
    sim, x0 = default_simulator("pendulum")
    sim.controllers[0].pid = PID(1e6)  # type: ignore[attr-defined]
    wild = Simulator(sim.plant, sim.controllers, physics_hz=2000.0, sensors=sim.sensors)
    with pytest.raises(rsim.SimulationDivergedError, match="pendulum step raised") as info:
        wild.run(5.0, x0)
    assert isinstance(info.value.__cause__, ValueError) and info.value.t < 1.0
    res = wild.run(5.0, x0, on_divergence="stop")
    assert res.diverged and np.all(np.isfinite(res.x))


def test_a_large_but_finite_state_is_not_divergence() -> None:
    class Big(Blowup):
        def initial_state(self) -> list[float]:
            return [1e308, 1e308]

        def derivatives(
            self, t: float, x: Sequence[float], u: Sequence[float], w: Sequence[float]
        ) -> list[float]:
            return [0.0, 0.0]

    res = Simulator(Big(), []).run(0.01)
    assert not res.diverged and res.x[-1].tolist() == [1e308, 1e308]


def test_metrics_of_a_non_finite_signal_are_none_with_the_reason() -> None:
    loop = PIDLoop(PID(1.0), "theta", "torque", setpoint=lambda t: NAN if t > 0.05 else 0.0)
    sim = Simulator(Pendulum(), [loop])
    res = sim.run(0.1, [0.0, 0.0])
    assert not res.diverged
    metrics = result_metrics(sim, res)
    assert metrics["pid.rms_error"] is None and "pid.rms_error" in metrics["undefined"]
    json.dumps(metrics, allow_nan=False)


def test_a_run_that_does_not_diverge_has_the_same_metrics_keys_as_before() -> None:
    sim, x0 = default_simulator("pendulum")
    res = sim.run(0.5, x0)
    assert not res.diverged and res.divergence is None
    assert list(result_metrics(sim, res)) == [
        "angle.rms_error",
        "angle.max_abs_error",
        "angle.final_abs_error",
        "angle.saturated_share",
    ]


# ------------------------------------------------------------------------------ check_plant


class Gain(Plant):
    """``dv/dt = u / params.mass - params.drag v``, parameters in a dataclass."""

    name = "gain"
    state_names = ("x", "v")
    input_names = ("u",)
    output_names = ("x",)

    @dataclasses.dataclass(frozen=True)
    class Params:
        mass: float = 1.0
        drag: float = 0.1
        label: str = "a cart"

    def __init__(self, params: Gain.Params | None = None) -> None:
        self.params = params or Gain.Params()

    def derivatives(
        self, t: float, x: Sequence[float], u: Sequence[float], w: Sequence[float]
    ) -> list[float]:
        p = self.params
        return [x[1], u[0] / p.mass - p.drag * x[1]]

    def outputs(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        return [x[0]]


def test_check_plant_passes_a_good_user_plant() -> None:
    check_plant(Gain())


def test_check_plant_names_a_non_finite_parameter() -> None:
    # a NaN drag is invisible at rest and in the samples' derivatives only as NaN: the check
    # names the parameter first
    with pytest.raises(AssertionError, match=r"params\.drag = nan"):
        check_plant(Gain(Gain.Params(drag=NAN)))


def test_check_plant_reports_a_derivative_that_raises() -> None:
    with pytest.raises(AssertionError, match="ZeroDivisionError"):
        check_plant(Gain(Gain.Params(mass=0.0)))


def test_check_plant_tries_the_initial_state_itself() -> None:
    class Singular(Gain):
        # 0/0 exactly at rest: the random samples around it never land there
        def derivatives(
            self, t: float, x: Sequence[float], u: Sequence[float], w: Sequence[float]
        ) -> list[float]:
            return [x[1], x[1] / abs(x[1]) if x[1] else NAN]

    with pytest.raises(AssertionError, match=r"non-finite dv/dt = nan at the finite state"):
        check_plant(Singular())


def test_check_plant_refuses_a_non_finite_initial_state() -> None:
    class Start(Gain):
        def initial_state(self) -> list[float]:
            return [0.0, INF]

    with pytest.raises(AssertionError, match=r"initial_state is not finite: v=inf"):
        check_plant(Start())


def test_check_plant_arguments() -> None:
    with pytest.raises(TypeError, match="plant"):
        check_plant("pendulum")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="samples"):
        check_plant(Gain(), samples=0)


def test_check_plant_also_checks_under_python_o() -> None:
    code = (
        "from robustpid.plants import Pendulum, check_plant\n"
        "class Broken(Pendulum):\n"
        "    def step(self, t, x, u, w, h):\n"
        "        super().step(t, x, u, w, h * 1.001)\n"
        "check_plant(Broken())\n"
    )
    proc = subprocess.run(
        [sys.executable, "-O", "-c", code], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode != 0 and "disagrees" in proc.stderr


# ------------------------------------------------------------------------------ mujoco


@pytest.mark.mujoco
def test_mujoco_timesteps_are_validated_by_name() -> None:
    pytest.importorskip("mujoco")
    from robustpid.sim.mujoco_bridge import mujoco_pendulum, pendulum_mjcf

    with pytest.raises(ValueError, match="physics_hz"):
        mujoco_pendulum(physics_hz=INF)
    with pytest.raises(ValueError, match="timestep"):
        pendulum_mjcf(timestep=NAN)
    plant = mujoco_pendulum()
    with pytest.raises(ValueError, match="timestep"):
        plant.set_timestep(0.0)


def test_linearize_and_the_signal_lookups_name_what_is_wrong() -> None:
    from robustpid.plants import linearize

    with pytest.raises(ValueError, match="theta"):
        linearize(Pendulum(), [NAN, 0.0], [0.0])
    with pytest.raises(ValueError, match="eps"):
        linearize(Pendulum(), [0.0, 0.0], [0.0], eps=0.0)
    with pytest.raises(ValueError, match="kind"):
        Pendulum().index("sensor", "theta")
    res = Simulator(Pendulum(), []).run(0.01)
    with pytest.raises(ValueError, match=r"no state 'phi'.*theta"):
        res.state("phi")


def test_runs_that_could_never_finish_are_refused_up_front() -> None:
    with pytest.raises(ValueError, match="physics steps"):
        Simulator(Pendulum(), []).run(1e9)
    kicks = RandomKicks("omega", (1.0, 2.0), (1e-6, 1e-6))  # a million kicks a second
    with pytest.raises(ValueError, match="shorter than the physics step"):
        Simulator(Pendulum(), [], disturbances=[kicks]).run(1.0)


def test_a_sensor_passes_a_reading_it_cannot_quantise() -> None:
    enc = Sensor(resolution=1e-300)
    enc.reset(np.random.default_rng(0), 3)
    assert enc.read(0.0, 1e10) == 1e10 and math.isnan(enc.read(0.0, NAN))


def test_a_rotor_lag_too_short_for_the_physics_step_is_named() -> None:
    plant = Quadrotor(QuadrotorParams(motor_tau=1e-4))
    sim = Simulator(plant, [], physics_hz=1000.0)
    with pytest.raises(rsim.SimulationDivergedError, match="too long for motor_tau") as info:
        sim.run(0.1, plant.hover_state(1.0))
    assert isinstance(info.value.__cause__, ValueError)
    Simulator(plant, [], physics_hz=10000.0).run(0.01, plant.hover_state(1.0))  # fine at 10 kHz


def test_the_cascade_flies_a_quadrotor_without_rotor_lag() -> None:
    from robustpid.controllers import QuadrotorCascade

    plant = Quadrotor(QuadrotorParams(motor_tau=0.0))
    # the default cascade (tuned for a 30 ms lag) has only more phase margin without it
    loop = QuadrotorCascadeLoop(
        plant, (0.5, -0.5, 1.5), cascade=QuadrotorCascade(QuadrotorParams())
    )
    sim = Simulator(plant, [loop], physics_hz=1000.0, record_hz=250.0)
    res = sim.run(6.0, plant.hover_state(1.0))
    metrics = result_metrics(sim, res)
    assert not metrics["crashed"] and metrics["final_position_error_m"] < 0.01
