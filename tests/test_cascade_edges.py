"""The cascades at their edges: bad ticks, bad construction, and vehicles from elsewhere.

Each test here reproduces a defect of issue 11 (it failed before the fix): a bad ``dt`` added
into a slower level's interval, ``QuadrotorCascade`` summing negative ``dt``, constructors that
accepted ``None``, ``True``, NaN or a string, and ``rate_gains`` refusing a lag-free rotor.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robustpid import PID, Cascade, Level

DT = 0.001
NAN, INF = math.nan, math.inf

#: every kind of dt a tick must refuse (and count), never add into a slower level's interval
BAD_DTS = [NAN, INF, -INF, 0.0, -0.0, -DT, True, False, np.True_, "0.001", 1j]
BAD_DT_IDS = ["nan", "inf", "-inf", "zero", "-zero", "negative", "True", "False", "np.True_",
              "str", "complex"]  # fmt: skip


def two_level(outer_hz: float = 250.0) -> Cascade:
    outer = Level("outer", PID(2.0, 1.0, 0.05, output_limits=(-5.0, 5.0)), outer_hz)
    inner = Level("inner", PID(3.0, 10.0, 0.01, output_limits=(-3.0, 3.0)), 1000.0)
    return Cascade([outer, inner])


def state(c: Cascade) -> tuple[object, ...]:
    return tuple(
        (lv.ticks, lv.output, lv.pid.integral, lv.pid.fault_count, lv._dt_sum) for lv in c.levels
    )


# ------------------------------------------------------------------------ Cascade: a bad dt


@pytest.mark.parametrize("bad", BAD_DTS, ids=BAD_DT_IDS)
def test_a_bad_dt_is_a_fault_of_its_tick_only(bad: object) -> None:
    # GIVEN two cascades fed the same good ticks, one of them also one bad tick between two
    # ticks of its outer level (the outer level runs every 4th tick)
    ref, c = two_level(), two_level()
    for k in range(6):
        y = 0.01 * k
        ref.update(1.0, [y, 0.5 * y], dt=DT)
        c.update(1.0, [y, 0.5 * y], dt=DT)
    held = c.command
    # WHEN the bad tick comes
    out = c.update(1.0, [0.06, 0.03], dt=bad)  # type: ignore[arg-type]
    # THEN it returns the previous command, is counted, and changes nothing else
    assert out == held
    assert (c.fault_count, c.last_fault) == (1, "dt not finite and > 0")
    assert state(c) == state(ref)
    # and the outer level's next tick (two good ticks on) is accepted, with the same interval
    # as if the bad tick had never been called
    for k in range(6, 20):
        y = 0.01 * k
        assert c.update(1.0, [y, 0.5 * y], dt=DT) == ref.update(1.0, [y, 0.5 * y], dt=DT)
    assert all(lv.pid.fault_count == 0 for lv in c.levels)
    assert state(c) == state(ref)


def test_reset_clears_the_fault_counter() -> None:
    c = two_level()
    c.update(0.0, [0.0, 0.0], dt=NAN)
    assert c.fault_count == 1
    c.reset()
    assert (c.fault_count, c.last_fault) == (0, "")


def test_dt_none_is_the_nominal_period_not_a_fault() -> None:
    ref, c = two_level(), two_level()
    for _ in range(9):
        assert c.update(1.0, [0.0, 0.0]) == ref.update(1.0, [0.0, 0.0], dt=DT)
    assert c.fault_count == 0


# ---------------------------------------------------------------- Cascade: the per-tick lists


@pytest.mark.parametrize("rates", [[None], [0.0, None, 0.0], []], ids=["short", "long", "empty"])
def test_a_rates_list_of_the_wrong_length_is_a_value_error_naming_rates(rates: list) -> None:
    c = two_level()
    with pytest.raises(ValueError, match="rates"):
        c.update(1.0, [0.0, 0.0], rates, DT)
    assert all(lv.ticks == 0 for lv in c.levels)  # refused before anything ran


def test_a_measurements_list_of_the_wrong_length_is_a_value_error_naming_it() -> None:
    with pytest.raises(ValueError, match="measurements"):
        two_level().update(1.0, [0.0], dt=DT)
    with pytest.raises(TypeError, match="measurements"):
        two_level().update(1.0, 0.0, dt=DT)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="rates"):
        two_level().update(1.0, [0.0, 0.0], 0.0, dt=DT)  # type: ignore[arg-type]


# --------------------------------------------------------------------- Level: construction


@pytest.mark.parametrize(
    ("args", "kwargs", "error", "match"),
    [
        ((None, PID(1.0), 100.0), {}, TypeError, "name"),
        ((None, PID(1.0), True), {}, TypeError, "name"),
        ((3, PID(1.0), 100.0), {}, TypeError, "name"),
        (("", PID(1.0), 100.0), {}, ValueError, "name"),
        (("a", "pid", 100.0), {}, TypeError, "pid"),
        (("a", None, 100.0), {}, TypeError, "pid"),
        (("a", PID(1.0), True), {}, TypeError, "rate_hz"),
        (("a", PID(1.0), np.True_), {}, TypeError, "rate_hz"),
        (("a", PID(1.0), "100"), {}, TypeError, "rate_hz"),
        (("a", PID(1.0), None), {}, TypeError, "rate_hz"),
        (("a", PID(1.0), NAN), {}, ValueError, "rate_hz"),
        (("a", PID(1.0), INF), {}, ValueError, "rate_hz"),
        (("a", PID(1.0), 0.0), {}, ValueError, "rate_hz"),
        (("a", PID(1.0), -100.0), {}, ValueError, "rate_hz"),
        (("a", PID(1.0), 100.0), {"reverse": "no"}, TypeError, "reverse"),
        (("a", PID(1.0), 100.0), {"reverse": 1}, TypeError, "reverse"),
        (("a", PID(1.0), 100.0), {"reverse": None}, TypeError, "reverse"),
    ],
)
def test_level_refuses_bad_arguments_naming_them(
    args: tuple, kwargs: dict, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        Level(*args, **kwargs)


def test_level_accepts_numpy_numbers_and_flags() -> None:
    lv = Level("a", PID(1.0), np.float64(250.0), reverse=np.bool_(True))
    assert (lv.rate_hz, lv.reverse) == (250.0, True)
    assert type(lv.rate_hz) is float and type(lv.reverse) is bool


def test_a_levels_schedule_settings_are_read_only() -> None:
    # changing them after the cascade derived its schedule would silently do nothing
    c = two_level()
    outer = c.levels[0]
    for attr, value in [("rate_hz", 500.0), ("pid", PID(1.0)), ("name", "x"), ("reverse", True)]:
        with pytest.raises(AttributeError):
            setattr(outer, attr, value)
    assert outer.divider == 4


# ------------------------------------------------------------------- Cascade: construction


@pytest.mark.parametrize(
    ("levels", "error", "match"),
    [
        (["x"], TypeError, r"levels\[0\]"),
        ([Level("a", PID(1.0), 100.0), None], TypeError, r"levels\[1\]"),
        ("ab", TypeError, "levels"),
        (None, TypeError, "levels"),
        (3, TypeError, "levels"),
        ([], ValueError, "at least one level"),
        ([Level("a", PID(1.0), 100.0), Level("a", PID(1.0), 1000.0)], ValueError, "unique"),
    ],
    ids=["str-level", "None-level", "a-str", "None", "int", "empty", "same-name"],
)
def test_cascade_refuses_what_is_not_a_list_of_levels(
    levels: object, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        Cascade(levels)  # type: ignore[arg-type]


def test_a_level_serves_one_cascade_only() -> None:
    # a second cascade would overwrite the first one's schedule (the level's divider)
    fast = Level("fast", PID(1.0), 1000.0)
    slow = Level("slow", PID(1.0), 250.0)
    first = Cascade([slow, fast])
    with pytest.raises(ValueError, match="already belongs"):
        Cascade([slow])
    assert slow.divider == 4
    first.update(0.0, [0.0, 0.0], dt=DT)  # still runs as built


def test_a_refused_cascade_claims_none_of_its_levels() -> None:
    a, b = Level("a", PID(1.0), 300.0), Level("b", PID(1.0), 1000.0)
    with pytest.raises(ValueError, match="whole multiple"):
        Cascade([a, b])
    Cascade([Level("a2", PID(1.0), 250.0), b])  # b is free to serve another cascade


@pytest.mark.parametrize(
    ("direction", "error"),
    [(True, TypeError), (1.0, TypeError), ("1", TypeError), (None, TypeError), (2, ValueError),
     (-2, ValueError)],
)  # fmt: skip
def test_set_saturation_takes_minus_one_zero_or_one_only(
    direction: object, error: type[Exception]
) -> None:
    c = two_level()
    with pytest.raises(error, match="direction"):
        c.set_saturation(direction)  # type: ignore[arg-type]
    c.set_saturation(np.int64(-1))  # type: ignore[arg-type]


# =========================================================================== the quadrotor

# imported here, below the generic cascade's tests, to keep the two parts apart
from robustpid.controllers import (  # noqa: E402
    AttitudeControl,
    Mixer,
    PositionControl,
    QuadrotorCascade,
    RateControl,
    rate_gains,
)
from robustpid.plants.quadrotor import Quadrotor, QuadrotorParams  # noqa: E402

P = QuadrotorParams()
TILTED = (0.999, 0.03, -0.02, 0.01)  # a slightly tilted attitude (normalised by the laws)


def quad_tick(c: QuadrotorCascade, dt: object = DT) -> list[float]:
    # a vehicle away from its setpoint, tilted and turning, so every integrator moves
    return c.update(
        (0.3, -0.2, 1.2), 0.3, (0.0, 0.0, 1.0), (0.1, 0.0, -0.1), TILTED, (0.2, -0.1, 0.05),
        dt,  # type: ignore[arg-type]
    )  # fmt: skip


def quad_state(c: QuadrotorCascade) -> tuple[object, ...]:
    return (c.record(), c._pos_dt, c._att_dt, c._count, c.position_ticks, c.attitude_ticks)


@pytest.mark.parametrize("bad", BAD_DTS, ids=BAD_DT_IDS)
def test_quadrotor_cascade_counts_a_bad_dt_holds_and_never_sums_it(bad: object) -> None:
    # GIVEN two cascades fed the same ticks, one also a bad dt between two attitude ticks
    ref, c = QuadrotorCascade(), QuadrotorCascade()
    for _ in range(6):
        quad_tick(ref)
        held = quad_tick(c)
    # WHEN the bad tick comes THEN the previous rotor commands come back, counted, and
    # nothing else moves
    assert quad_tick(c, bad) == held
    assert (c.fault_count, c.last_fault) == (1, "dt not finite and > 0")
    assert quad_state(c) == quad_state(ref)
    # and the following ticks, over two position ticks, are those of the cascade that never
    # saw it: the slower laws integrate only the good ticks' dt
    for _ in range(45):
        assert quad_tick(c) == quad_tick(ref)
    assert quad_state(c) == quad_state(ref)
    assert all(pid.fault_count == 0 for pid in c.rate.pids)


def test_quadrotor_cascade_names_a_non_finite_input_and_reset_clears_the_count() -> None:
    c = QuadrotorCascade()
    held = quad_tick(c)
    assert c.update((0, 0, 1), 0.0, (0, 0, NAN), (0, 0, 0), TILTED, (0, 0, 0), DT) == held
    assert (c.fault_count, c.last_fault) == (1, "non-finite setpoint, estimate, attitude, gyro "
                                             "or feed-forward")  # fmt: skip
    c.reset()
    assert (c.fault_count, c.last_fault) == (0, "")


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("position", (0.0, 0.0), ValueError),
        ("attitude", (1.0, 0.0, 0.0), ValueError),
        ("gyro", None, TypeError),
        ("position_setpoint", "abc", TypeError),
        ("velocity", (0.0, "0", 0.0), TypeError),
        ("yaw_setpoint", "north", TypeError),
        ("velocity_feedforward", (0.0,), ValueError),
        ("acceleration_feedforward", 0.0, TypeError),
    ],
)
def test_quadrotor_cascade_names_an_input_of_the_wrong_shape(
    field: str, value: object, error: type[Exception]
) -> None:
    args = {
        "position_setpoint": (0.0, 0.0, 1.0),
        "yaw_setpoint": 0.0,
        "position": (0.0, 0.0, 1.0),
        "velocity": (0.0, 0.0, 0.0),
        "attitude": (1.0, 0.0, 0.0, 0.0),
        "gyro": (0.0, 0.0, 0.0),
        "dt": DT,
    }
    args[field] = value
    with pytest.raises(error, match=field):
        QuadrotorCascade().update(**args)  # type: ignore[arg-type]


# ------------------------------------------------------------------ construction, law by law


def _quad(**kw: object) -> None:
    QuadrotorCascade(**kw)  # type: ignore[arg-type]


def _pos(**kw: object) -> None:
    PositionControl(**kw)  # type: ignore[arg-type]


def _att(**kw: object) -> None:
    AttitudeControl(**kw)  # type: ignore[arg-type]


def _rate(**kw: object) -> None:
    RateControl(**kw)  # type: ignore[arg-type]


def _mixer(**kw: object) -> None:
    Mixer(**kw)  # type: ignore[arg-type]


def _params(**kw: object) -> QuadrotorParams:
    return QuadrotorParams(**kw)  # type: ignore[arg-type]


def _quad_with_params(**kw: object) -> None:
    QuadrotorCascade(_params(**kw))


def _mixer_with_params(**kw: object) -> None:
    Mixer(_params(**kw))


CONSTRUCTION = [
    # the cascade
    (_quad, {"params": "crazyflie"}, TypeError, "params"),
    # (bad parameters are refused by QuadrotorParams itself, before the cascade sees them)
    (_quad_with_params, {"kf": NAN}, ValueError, "kf"),
    (_quad_with_params, {"mass": -0.027}, ValueError, "mass"),
    (_quad_with_params, {"motor_tau": -0.03}, ValueError, "motor_tau"),
    (_quad, {"params": _params(mass=1.0)}, ValueError, "weight"),  # 4 rotors lift 0.64 N
    (_quad, {"rate_hz": True}, TypeError, "rate_hz"),
    (_quad, {"rate_hz": NAN}, ValueError, "rate_hz"),
    (_quad, {"rate_hz": INF}, ValueError, "rate_hz"),
    (_quad, {"attitude_hz": 0.0}, ValueError, "attitude_hz"),
    (_quad, {"position_hz": -50.0}, ValueError, "position_hz"),
    (_quad, {"position_hz": "50"}, TypeError, "position_hz"),
    (_quad, {"attitude_hz": 300.0}, ValueError, "divide"),
    (_quad, {"rate": AttitudeControl()}, TypeError, "rate"),
    (_quad, {"position": "pc"}, TypeError, "position"),
    (_quad, {"mixer": Mixer(_params(mass=0.03))}, ValueError, "mixer"),
    # position
    (_pos, {"mass": NAN}, ValueError, "mass"),
    (_pos, {"mass": True}, TypeError, "mass"),
    (_pos, {"gravity": -9.81}, ValueError, "gravity"),
    (_pos, {"position_gain_xy": NAN}, ValueError, "position_gain_xy"),
    (_pos, {"position_gain_z": -1.0}, ValueError, "position_gain_z"),
    (_pos, {"position_gain_z": "2"}, TypeError, "position_gain_z"),
    (_pos, {"velocity_gains_xy": (3.2, 0.8)}, ValueError, "velocity_gains_xy"),
    (_pos, {"velocity_gains_xy": "abc"}, TypeError, "velocity_gains_xy"),
    (_pos, {"velocity_gains_z": (5.0, NAN, 0.0)}, ValueError, r"velocity_gains_z\[1\]"),
    (_pos, {"velocity_gains_z": (5.0, 2.0, -1.0)}, ValueError, r"velocity_gains_z\[2\]"),
    (_pos, {"max_velocity_xy": 0.0}, ValueError, "max_velocity_xy"),
    (_pos, {"max_velocity_up": INF}, ValueError, "max_velocity_up"),
    (_pos, {"max_velocity_down": True}, TypeError, "max_velocity_down"),
    (_pos, {"max_acceleration_xy": -6.0}, ValueError, "max_acceleration_xy"),
    (_pos, {"max_tilt": True}, TypeError, "max_tilt"),
    (_pos, {"max_tilt": NAN}, ValueError, "max_tilt"),
    (_pos, {"max_tilt": 2.0}, ValueError, "max_tilt"),
    (_pos, {"thrust_limits": (0.05, 0.2)}, ValueError, "weight"),  # m g = 0.265 N
    (_pos, {"thrust_limits": (0.3, 0.5)}, ValueError, "weight"),
    (_pos, {"thrust_limits": (NAN, 0.5)}, ValueError, "thrust_limits"),
    (_pos, {"thrust_limits": (0.1, INF)}, ValueError, "thrust_limits"),
    (_pos, {"thrust_limits": (0.1,)}, TypeError, "thrust_limits"),
    (_pos, {"thrust_limits": (0.5, 0.1)}, ValueError, "thrust_limits"),
    (_pos, {"thrust_limits": (-0.1, 0.5)}, ValueError, "thrust_limits"),
    (_pos, {"thrust_limits": (None, 0.5)}, ValueError, "thrust_limits"),
    # attitude
    (_att, {"gains": (10.0, NAN, 4.0)}, ValueError, r"gains\[1\]"),
    (_att, {"gains": (10.0, 10.0)}, ValueError, "gains"),
    (_att, {"gains": (10.0, True, 4.0)}, TypeError, r"gains\[1\]"),
    (_att, {"max_rates": (1.0, 1.0, 0.0)}, ValueError, r"max_rates\[2\]"),
    (_att, {"max_rates": (1.0, INF, 1.0)}, ValueError, r"max_rates\[1\]"),
    (_att, {"yaw_weight": True}, TypeError, "yaw_weight"),
    (_att, {"yaw_weight": NAN}, ValueError, "yaw_weight"),
    (_att, {"yaw_weight": 0.0}, ValueError, "yaw_weight"),
    # rate
    (_rate, {"gains_roll": (NAN, 0.0, 0.0)}, ValueError, r"gains_roll\[0\]"),
    (_rate, {"gains_yaw": (1.0, 2.0)}, ValueError, "gains_yaw"),
    (_rate, {"gains_pitch": (-1e-3, 0.0, 0.0)}, ValueError, r"gains_pitch\[0\]"),
    (_rate, {"torque_limits": (0.01, 0.01, 0.0)}, ValueError, r"torque_limits\[2\]"),
    (_rate, {"torque_limits": (0.01, NAN, 0.01)}, ValueError, r"torque_limits\[1\]"),
    (_rate, {"torque_limits": True}, TypeError, "torque_limits"),
    (_rate, {"derivative_cutoff_hz": -1.0}, ValueError, "derivative_cutoff_hz"),
    # mixer
    (_mixer, {"params": "x"}, TypeError, "params"),
    (_mixer_with_params, {"torque_ratio": 0.0}, ValueError, "torque_ratio"),
    (_mixer_with_params, {"omega_max": INF}, ValueError, "omega_max"),
    (_mixer, {"airmode": "no"}, TypeError, "airmode"),
    (_mixer, {"airmode": 1}, TypeError, "airmode"),
    (_mixer, {"yaw_margin": NAN}, ValueError, "yaw_margin"),
    (_mixer, {"yaw_margin": -0.1}, ValueError, "yaw_margin"),
    (_mixer, {"yaw_margin": 2.0}, ValueError, "yaw_margin"),
]


@pytest.mark.parametrize(
    ("build", "kwargs", "error", "match"),
    CONSTRUCTION,
    ids=[f"{b.__name__[1:]}-{next(iter(k))}-{i}" for i, (b, k, _, _) in enumerate(CONSTRUCTION)],
)
def test_every_vehicle_constructor_refuses_bad_values_naming_them(
    build: object, kwargs: dict, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        build(**kwargs)  # type: ignore[operator]


SETTERS = [
    (lambda: PositionControl().set_saturation("no", 0), TypeError, "horizontal"),
    (lambda: PositionControl().set_saturation(False, 2), ValueError, "vertical"),
    (lambda: PositionControl().set_saturation(False, 0.5), TypeError, "vertical"),
    (lambda: PositionControl().set_max_tilt(-0.1), ValueError, "max_tilt"),
    (lambda: PositionControl().set_thrust_limits((0.1, 0.2)), ValueError, "weight"),
    (lambda: AttitudeControl().set_attitude_setpoint((INF, 0, 0, 0)), ValueError, r"attitude"),
    (lambda: AttitudeControl().set_attitude_setpoint((1, 0, 0)), ValueError, "attitude"),
    (lambda: AttitudeControl().set_attitude_setpoint((0, 0, 0, 0)), ValueError, "non-zero"),
    (lambda: AttitudeControl().set_attitude_setpoint("abcd"), TypeError, "attitude"),
    (lambda: AttitudeControl().set_attitude_setpoint((1, 0, 0, 0), NAN), ValueError, "yaw_rate"),
    (lambda: AttitudeControl().set_gains((1, 1, -1)), ValueError, r"gains\[2\]"),
    (lambda: AttitudeControl().set_max_rates(None), TypeError, "max_rates"),
    (lambda: AttitudeControl().set_yaw_weight(1.5), ValueError, "yaw_weight"),
    (lambda: RateControl().set_saturation(True, 0, 0), TypeError, "roll"),
    (lambda: RateControl().set_saturation(0, 2, 0), ValueError, "pitch"),
    (lambda: RateControl().set_saturation(0, 0, "1"), TypeError, "yaw"),
    (lambda: PositionControl().set_thrust_limits("0.1, 0.5"), TypeError, "thrust_limits"),
]


@pytest.mark.parametrize(("call", "error", "match"), SETTERS)
def test_every_vehicle_setter_refuses_bad_values_naming_them(
    call: object, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        call()  # type: ignore[operator]


def test_the_laws_accept_numpy_numbers() -> None:
    pc = PositionControl(np.float64(0.027), thrust_limits=np.array([0.1, 0.5]))
    assert pc.thrust_limits == (0.1, 0.5)
    att = AttitudeControl(gains=np.array([10.0, 10.0, 4.0]))
    att.set_attitude_setpoint(np.array([1.0, 0.0, 0.0, 0.0]))
    assert att.gains == (10.0, 10.0, 4.0)
    RateControl().set_saturation(np.int64(1), 0, 0)


# ---------------------------------------------------------- a bad sample fed to a law alone


def test_attitude_control_holds_its_rate_setpoint_on_a_non_finite_attitude() -> None:
    att = AttitudeControl()
    att.set_attitude_setpoint((0.9, 0.1, 0.0, 0.0))
    good = att.update((1.0, 0.0, 0.0, 0.0))
    assert att.update((NAN, 0.0, 0.0, 0.0)) == good
    assert att.update((1.0, INF, 0.0, 0.0)) == good
    assert att.fault_count == 2 and att.status.rate_setpoint == good
    assert all(math.isfinite(e) for e in att.status.error)


def test_the_mixer_holds_the_rotors_on_a_non_finite_demand_instead_of_cutting_them() -> None:
    mixer = Mixer()
    hover = mixer.update(4 * P.hover_thrust, 0.0, 0.0, 0.0)
    assert mixer.update(NAN, 0.0, 0.0, 0.0) == hover  # before: every rotor 0 rad/s
    assert mixer.update(0.3, INF, 0.0, 0.0) == hover
    assert (mixer.fault_count, mixer.last_fault[:10]) == (2, "non-finite")
    assert mixer.status.rotor_speeds == tuple(hover)


# ------------------------------------------------------------------ rate_gains at its edges


@pytest.mark.parametrize(
    ("args", "error", "match"),
    [
        ((0.0, 0.03, 70.0), ValueError, "inertia"),
        ((NAN, 0.03, 70.0), ValueError, "inertia"),
        ((P.ixx, -0.03, 70.0), ValueError, "motor_tau"),
        ((P.ixx, INF, 70.0), ValueError, "motor_tau"),
        ((P.ixx, 0.03, 0.0), ValueError, "bandwidth"),
        ((P.ixx, 0.03, True), TypeError, "bandwidth"),
        ((P.ixx, 0.03, "70"), TypeError, "bandwidth"),
        ((P.ixx, 0.03, 70.0, 0.0), ValueError, "zeta"),
        ((P.ixx, 0.03, 70.0, 0.7, -5.0), ValueError, "integral_ratio"),
        ((P.ixx, 0.03, 1e200), ValueError, "overflow"),
        # the gap: too low for the pair (needs >= 1/(2 * 0.7 * 0.005) = 143 rad/s), too high
        # to neglect the lag (needs <= 1/(6 * 0.005) = 33.3 rad/s)
        ((P.ixx, 0.005, 70.0), ValueError, "142.9 rad/s.*33.33 rad/s"),
    ],
)
def test_rate_gains_refuses_bad_arguments_naming_them(
    args: tuple, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        rate_gains(*args)


def test_rate_gains_for_a_lag_free_rotor_by_hand() -> None:
    # tau_m = 0: the plant is 1 / (J s); kp = J w makes the loop w / (s + w). With Förster's
    # Ixx = 16.571710e-6 kg m^2 and w = 70 rad/s: kp = 16.571710e-6 * 70 = 1.1600197e-3
    # N m s/rad, ki = 5 kp = 5.8000985e-3 N m/rad, kd = 0
    kp, ki, kd = rate_gains(16.571710e-6, 0.0, 70.0)
    assert kp == pytest.approx(1.1600197e-3, rel=1e-7)
    assert ki == pytest.approx(5.8000985e-3, rel=1e-7)
    assert kd == 0.0


@pytest.mark.parametrize("tau", [1e-3, 1e-5, 1e-7, 1e-9])
def test_rate_gains_tend_continuously_to_the_lag_free_ones(tau: float) -> None:
    kp0, ki0, kd0 = rate_gains(P.ixx, 0.0, 70.0)
    kp, ki, kd = rate_gains(P.ixx, tau, 70.0)
    # kp = J w (1 - w tau): off the lag-free gain by exactly w tau, which vanishes with tau
    assert kp / kp0 - 1.0 == pytest.approx(-70.0 * tau, rel=1e-6)
    assert ki / ki0 - 1.0 == pytest.approx(-70.0 * tau, rel=1e-6)
    assert kd == kd0 == 0.0


@pytest.mark.parametrize("tau", [0.0, 1e-4, 1e-3, 1.0 / (6.0 * 70.0)])
def test_a_fast_rotors_gains_put_a_closed_loop_pole_at_the_bandwidth(tau: float) -> None:
    # closed loop of J s (tau s + 1) with P on the error and D on the rate:
    # J tau s^2 + (J + kd) s + kp; one root at -w, the rotor's at least 5 w further left
    j, w = P.ixx, 70.0
    kp, _, kd = rate_gains(j, tau, w)
    roots = np.roots([j * tau, j + kd, kp]) if tau else np.roots([j + kd, kp])
    assert np.min(np.abs(roots + w)) < 1e-9 * w
    assert all(r.real <= -5.0 * w * (1 - 1e-9) for r in roots if abs(r + w) > 1e-6 * w)


def test_the_crazyflie_gains_are_still_the_pairs_formula_bit_for_bit() -> None:
    kp, ki, kd = rate_gains(P.ixx, P.motor_tau, 70.0)
    assert kp == P.ixx * P.motor_tau * 70.0 * 70.0
    assert kd == P.ixx * (2.0 * 0.7 * 70.0 * P.motor_tau - 1.0)
    assert ki == 5.0 * kp


def test_the_issues_reproduction_a_lag_free_vehicle_is_built() -> None:
    # before: "bandwidth too low for this rotor lag" at every bandwidth
    c = QuadrotorCascade(QuadrotorParams(motor_tau=0))
    # roll at 70 rad/s: kp = Ixx w = 16.571710e-6 * 70 = 1.1600197e-3 N m s/rad
    assert c.rate.pids[0].kp == pytest.approx(1.1600197e-3, rel=1e-7)
    for w in (1.0, 70.0, 1000.0):
        assert rate_gains(P.ixx, 0, w)[2] == 0.0


def test_a_cascade_for_a_lag_free_vehicle_is_built_and_flies() -> None:
    # GIVEN a cascade for a vehicle without rotor lag (as PyBullet's), flying a plant whose
    # rotors are nearly lag-free (2 ms, where the Crazyflie's take 30 ms)
    import dataclasses

    c = QuadrotorCascade(dataclasses.replace(P, motor_tau=0.0))
    assert all(pid.kd == 0.0 and pid.kp > 0.0 for pid in c.rate.pids)
    plant = Quadrotor(dataclasses.replace(P, motor_tau=0.002))
    x = plant.hover_state(1.0)
    w = [0.0] * 6
    worst_tilt = 0.0
    # WHEN it flies 0.5 m east and up
    for _ in range(4000):
        u = c.update((0.5, 0.0, 1.5), 0.0, x[0:3], x[3:6], x[6:10], x[10:13], DT)
        plant.step(0.0, x, u, w, DT)
        plant.post_step(x)
        worst_tilt = max(worst_tilt, 2.0 * math.asin(min(1.0, math.hypot(x[7], x[8]))))
    # THEN it arrives, level, without a fault
    assert math.dist(x[0:3], (0.5, 0.0, 1.5)) < 0.02
    assert math.hypot(*x[3:6]) < 0.02
    assert worst_tilt < math.radians(35.0)
    assert c.fault_count == 0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [({"omega_max": NAN}, ValueError, "omega_max"), ({"omega_max": 0.0}, ValueError, "omega_max"),
     ({"omega_max": True}, TypeError, "omega_max"), ({"title": 3}, TypeError, "title")],
)  # fmt: skip
def test_plot_quadrotor_checks_its_options_before_drawing(
    kwargs: dict, error: type[Exception], match: str, tmp_path: object
) -> None:
    from robustpid.plotting import plot_quadrotor

    with pytest.raises(error, match=match):
        plot_quadrotor(object(), tmp_path / "q.png", **kwargs)  # type: ignore[arg-type, operator]


@pytest.mark.parametrize("yaw", [INF, -INF, NAN])
def test_the_quaternion_helpers_give_nan_for_a_non_finite_yaw_instead_of_raising(
    yaw: float,
) -> None:
    from robustpid.controllers import attitude_from_thrust, yaw_quaternion

    assert all(math.isnan(v) for v in attitude_from_thrust((0.0, 0.0, 1.0), yaw))
    q = yaw_quaternion(yaw)
    assert math.isnan(q[0]) and math.isnan(q[3])


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0, 0.0), (2.0, 0.0, 0.0, 0.0), (1e-300, 0.0, 0.0, 0.0)])
def test_a_measured_attitude_that_is_not_a_unit_quaternion_is_a_fault(
    q: tuple[float, float, float, float],
) -> None:
    from robustpid.controllers import FAULT_ATTITUDE

    cascade = QuadrotorCascade()
    hover = [0.0, 0.0, 1.0]
    good = cascade.update(hover, 0.0, hover, [0.0] * 3, (1.0, 0.0, 0.0, 0.0), [0.0] * 3, 0.001)
    out = cascade.update(hover, 0.0, hover, [0.0] * 3, q, [0.0] * 3, 0.001)
    assert out == good and cascade.fault_count == 1 and cascade.last_fault == FAULT_ATTITUDE
    att = AttitudeControl()
    before = att.update((1.0, 0.0, 0.0, 0.0))
    assert att.update(q) == before and att.fault_count == 1
