"""Conversions from other simulators' conventions, each checked against a hand computation."""

from __future__ import annotations

import doctest
import math
import random

import pytest
from hypothesis import given
from hypothesis import strategies as st

import robustpid.controllers as controllers
import robustpid.controllers.quadrotor.conventions as conventions
from helpers import unit_quaternions
from robustpid.controllers import (
    RAD_S_PER_RPM,
    RPM_PER_RAD_S,
    QuadrotorCascade,
    body_rates_from_world,
    coefficient_per_rad_s2,
    coefficient_per_rpm2,
    drag_torque_from_rpm,
    quadrotor_params_from_rpm,
    quaternion_from_xyzw,
    quaternion_to_xyzw,
    rad_s_to_rpm,
    rpm_to_rad_s,
    thrust_from_rpm,
    world_rates_from_body,
)
from robustpid.plants.quadrotor import Quadrotor, QuadrotorParams

NAN, INF = math.nan, math.inf
S = math.sqrt(0.5)  # cos 45 deg = sin 45 deg = 0.70710678...
YAW_90 = (S, 0.0, 0.0, S)  # scalar first: cos(90/2), 0, 0, sin(90/2) about z
ROLL_90 = (S, S, 0.0, 0.0)  # 90 degrees about body x


def test_quadrotor_params_is_exported_from_controllers() -> None:
    assert controllers.QuadrotorParams is QuadrotorParams
    assert "QuadrotorParams" in controllers.__all__


def test_every_name_in_all_is_there() -> None:
    for name in controllers.__all__:
        assert hasattr(controllers, name), name


def test_the_modules_examples_hold() -> None:
    result = doctest.testmod(conventions, verbose=False)
    assert result.attempted >= 5 and result.failed == 0


# --------------------------------------------------------------------------- quaternions


def test_a_90_degree_yaw_from_scalar_last() -> None:
    # By hand: a yaw of 90 degrees about z is q = (cos 45, 0, 0, sin 45). Scalar last, as
    # PyBullet returns it: (x, y, z, w) = (0, 0, 0.7071, 0.7071); ours puts w first.
    assert quaternion_from_xyzw((0.0, 0.0, S, S)) == YAW_90
    # a quaternion with four different components shows the order: (x, y, z, w) = (1, 2, 3, 4)
    assert quaternion_from_xyzw((1.0, 2.0, 3.0, 4.0)) == (4.0, 1.0, 2.0, 3.0)
    assert quaternion_to_xyzw((4.0, 1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0, 4.0)


def test_the_project_convention_is_scalar_first() -> None:
    # the plant's own rotation matrix for YAW_90: body x (1, 0, 0) goes to world y (north)
    plant = Quadrotor()
    x = plant.hover_state()
    x[6:10] = list(quaternion_from_xyzw((0.0, 0.0, S, S)))
    r = plant.rotation(x)
    assert [r[0][0], r[1][0], r[2][0]] == pytest.approx([0.0, 1.0, 0.0], abs=1e-15)


def test_a_nan_sample_is_passed_on_but_a_wrong_shape_is_an_error() -> None:
    w, x, y, z = quaternion_from_xyzw((NAN, 0.0, 0.0, 1.0))
    assert (w, y, z) == (1.0, 0.0, 0.0) and math.isnan(x)
    with pytest.raises(ValueError, match="quaternion"):
        quaternion_from_xyzw((0.0, 0.0, 1.0))
    with pytest.raises(TypeError, match="quaternion"):
        quaternion_from_xyzw("0001")
    with pytest.raises(TypeError, match=r"quaternion\[3\]"):
        quaternion_to_xyzw((1.0, 0.0, 0.0, "0"))
    with pytest.raises(TypeError, match=r"quaternion\[0\]"):
        quaternion_to_xyzw((True, 0.0, 0.0, 0.0))


# ---------------------------------------------------------------------- angular velocity


def test_world_angular_velocity_to_body_rates_by_hand() -> None:
    # Yawed 90 degrees: body x points north (world +y), body y west (world -x), body z up.
    # A turn about the world's east axis (1, 0, 0) is then about the body's -y: (0, -1, 0);
    # about north (0, 1, 0) it is about body +x; about up, body +z.
    assert body_rates_from_world((1.0, 0.0, 0.0), YAW_90) == pytest.approx((0, -1, 0), abs=1e-15)
    assert body_rates_from_world((0.0, 2.0, 0.0), YAW_90) == pytest.approx((2, 0, 0), abs=1e-15)
    assert body_rates_from_world((0.0, 0.0, 3.0), YAW_90) == pytest.approx((0, 0, 3), abs=1e-15)
    # Rolled 90 degrees about body x: body y points up (world +z), body z south (world -y).
    # A turn about the world's up axis is about the body's +y.
    assert body_rates_from_world((0.0, 0.0, 1.0), ROLL_90) == pytest.approx((0, 1, 0), abs=1e-15)
    assert body_rates_from_world((0.0, 1.0, 0.0), ROLL_90) == pytest.approx((0, 0, -1), abs=1e-15)


def test_body_and_world_rates_are_inverse_and_agree_with_the_plant() -> None:
    rng = random.Random(11)
    plant = Quadrotor()
    x = plant.hover_state()
    for _ in range(50):
        q = [rng.gauss(0.0, 1.0) for _ in range(4)]
        n = math.sqrt(sum(v * v for v in q))
        w_body = [rng.uniform(-5.0, 5.0) for _ in range(3)]
        x[6:10] = [v / n for v in q]
        r = plant.rotation(x)  # body to world
        w_world = [sum(r[i][j] * w_body[j] for j in range(3)) for i in range(3)]
        # a non-unit attitude is normalised (an estimator's slightly off quaternion)
        assert body_rates_from_world(w_world, [2.0 * v for v in q]) == pytest.approx(w_body)
        assert world_rates_from_body(w_body, q) == pytest.approx(w_world)


RATES = st.tuples(*[st.floats(-20.0, 20.0, allow_nan=False) for _ in range(3)])


@given(q=unit_quaternions(), w=RATES)
def test_for_any_attitude_the_rate_conversions_are_inverse_and_q_is_minus_q(
    q: tuple[float, float, float, float], w: tuple[float, float, float]
) -> None:
    world = world_rates_from_body(w, q)
    assert body_rates_from_world(world, q) == pytest.approx(w, abs=1e-9)
    assert math.fsum(v * v for v in world) == pytest.approx(math.fsum(v * v for v in w))
    assert world_rates_from_body(w, [-v for v in q]) == pytest.approx(world, abs=1e-12)
    assert quaternion_from_xyzw(quaternion_to_xyzw(q)) == q


def test_a_bad_attitude_sample_gives_nan_rates_that_the_cascade_counts() -> None:
    for attitude in [(0.0, 0.0, 0.0, 0.0), (NAN, 0.0, 0.0, 1.0), (INF, 0.0, 0.0, 0.0)]:
        assert all(math.isnan(v) for v in body_rates_from_world((0.1, 0.0, 0.0), attitude))
        assert all(math.isnan(v) for v in world_rates_from_body((0.1, 0.0, 0.0), attitude))
    c = QuadrotorCascade()
    gyro = body_rates_from_world((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    c.update((0, 0, 1), 0.0, (0, 0, 1), (0, 0, 0), (1, 0, 0, 0), gyro, 0.001)
    assert c.fault_count == 1


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: body_rates_from_world((1.0, 0.0), YAW_90), ValueError, "angular_velocity"),
        (lambda: body_rates_from_world(1.0, YAW_90), TypeError, "angular_velocity"),
        (lambda: body_rates_from_world((1.0, 0.0, 0.0), (1.0, 0.0, 0.0)), ValueError, "attitude"),
        (lambda: world_rates_from_body((1.0, "0", 0.0), YAW_90), TypeError, r"body_rates\[1\]"),
        (lambda: world_rates_from_body((1.0, 0.0, 0.0), None), TypeError, "attitude"),
    ],
)
def test_rates_of_the_wrong_shape_are_errors_naming_them(
    call: object, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        call()  # type: ignore[operator]


# ---------------------------------------------------------------------------- rotor speeds


def test_rpm_and_rad_s_by_hand() -> None:
    # 1 RPM = 2 pi / 60 rad/s = 0.1047197551 rad/s; 30 000 RPM = 1000 pi = 3141.592654 rad/s
    assert math.isclose(RAD_S_PER_RPM, 0.1047197551, rel_tol=1e-9)
    assert rpm_to_rad_s(30000.0) == pytest.approx(3141.592654, rel=1e-9)
    # the Crazyflie's hover speed 1862 rad/s is 1862 * 60 / (2 pi) = 17 780.8 RPM
    assert rad_s_to_rpm(1862.0) == pytest.approx(17780.8, rel=1e-5)
    assert math.isclose(RPM_PER_RAD_S * RAD_S_PER_RPM, 1.0, rel_tol=1e-15)
    assert rad_s_to_rpm(rpm_to_rad_s(12345.0)) == pytest.approx(12345.0, rel=1e-15)
    assert math.isnan(rpm_to_rad_s(NAN))  # a sample: passed on
    for bad in ("100", True, None):
        with pytest.raises(TypeError):
            rpm_to_rad_s(bad)  # type: ignore[arg-type]
        with pytest.raises(TypeError):
            rad_s_to_rpm(bad)  # type: ignore[arg-type]


def test_a_crazyflie_like_kf_per_rpm2_by_hand() -> None:
    # kf = 3.16e-10 N/RPM^2. F = kf rpm^2 and rpm = w 60 / (2 pi), so per (rad/s)^2 the
    # coefficient is kf (30 / pi)^2 = 3.16e-10 * 91.189065 = 2.8815745e-8 N/(rad/s)^2.
    kf = coefficient_per_rad_s2(3.16e-10)
    assert kf == pytest.approx(2.8815745e-8, rel=1e-7)
    assert coefficient_per_rpm2(kf) == pytest.approx(3.16e-10, rel=1e-15)
    # At 15 000 RPM: F = 3.16e-10 * 15000^2 = 3.16e-10 * 2.25e8 = 0.0711 N; the same from
    # rad/s: 15 000 RPM = 1570.7963 rad/s, and 2.8815745e-8 * 1570.7963^2 = 0.0711 N.
    assert thrust_from_rpm(15000.0, 3.16e-10) == pytest.approx(0.0711, rel=1e-12)
    assert kf * rpm_to_rad_s(15000.0) ** 2 == pytest.approx(0.0711, rel=1e-12)
    # km = 7.94e-12 N m/RPM^2: at 15 000 RPM the drag torque is 7.94e-12 * 2.25e8
    # = 1.7865e-3 N m
    assert drag_torque_from_rpm(15000.0, 7.94e-12) == pytest.approx(1.7865e-3, rel=1e-12)


def test_params_from_rpm_coefficients_by_hand() -> None:
    # kf as above; torque_ratio = km / kf = 7.94e-12 / 3.16e-10 = 0.0251266 m (the RPM factor
    # cancels); omega_max = 30 000 RPM = 3141.592654 rad/s; then kf omega_max^2 = thrust at
    # 30 000 RPM = 3.16e-10 * 9e8 = 0.2844 N per rotor
    p = quadrotor_params_from_rpm(3.16e-10, 7.94e-12, 30000.0, motor_tau=0.0, arm=0.0397)
    assert p.kf == pytest.approx(2.8815745e-8, rel=1e-7)
    assert p.torque_ratio == pytest.approx(0.0251266, rel=1e-6)
    assert p.omega_max == pytest.approx(3141.592654, rel=1e-9)
    assert p.thrust_max == pytest.approx(0.2844, rel=1e-12)
    assert p.km == pytest.approx(coefficient_per_rad_s2(7.94e-12), rel=1e-12)
    assert (p.motor_tau, p.arm, p.mass) == (0.0, 0.0397, QuadrotorParams().mass)
    # and a cascade flies it (no rotor lag: the lag-free rate gains)
    c = QuadrotorCascade(p)
    assert all(pid.kd == 0.0 for pid in c.rate.pids)


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: coefficient_per_rad_s2(0.0), ValueError, "per_rpm2"),
        (lambda: coefficient_per_rad_s2(NAN), ValueError, "per_rpm2"),
        (lambda: coefficient_per_rad_s2(-3e-10), ValueError, "per_rpm2"),
        (lambda: coefficient_per_rad_s2("3e-10"), TypeError, "per_rpm2"),
        (lambda: coefficient_per_rpm2(INF), ValueError, "per_rad_s2"),
        (lambda: thrust_from_rpm(-100.0, 3e-10), ValueError, "rpm"),
        (lambda: thrust_from_rpm(100.0, 0.0), ValueError, "kf_per_rpm2"),
        (lambda: thrust_from_rpm(True, 3e-10), TypeError, "rpm"),
        (lambda: drag_torque_from_rpm(100.0, -1.0), ValueError, "km_per_rpm2"),
        (lambda: quadrotor_params_from_rpm(3e-10, 0.0, 2e4), ValueError, "km_per_rpm2"),
        (lambda: quadrotor_params_from_rpm(3e-10, 8e-12, INF), ValueError, "max_rpm"),
        (lambda: quadrotor_params_from_rpm(NAN, 8e-12, 2e4), ValueError, "per_rpm2"),
        (lambda: quadrotor_params_from_rpm(3e-10, 8e-12, 2e4, kf=1e-8), TypeError, "kf"),
        (lambda: quadrotor_params_from_rpm(3e-10, 8e-12, 2e4, massa=1.0), TypeError, "massa"),
    ],
)
def test_rotor_parameters_are_checked_in_full(
    call: object, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        call()  # type: ignore[operator]


def test_nan_rpm_is_passed_on() -> None:
    assert math.isnan(thrust_from_rpm(NAN, 3e-10))
    assert math.isnan(drag_torque_from_rpm(NAN, 8e-12))
