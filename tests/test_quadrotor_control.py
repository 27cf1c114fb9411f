"""The 6-DOF quadrotor cascade: each level alone, their frequency separation, and flights."""

from __future__ import annotations

import math
import random

import pytest

from helpers import unit_quaternion
from robustpid import PID
from robustpid.controllers import (
    AttitudeControl,
    Mixer,
    PositionControl,
    QuadrotorCascade,
    RateControl,
    attitude_from_thrust,
    quaternion_multiply,
    rate_gains,
    tilt_of,
    yaw_quaternion,
)
from robustpid.plants.quadrotor import Quadrotor, QuadrotorParams

np = pytest.importorskip("numpy")

P = QuadrotorParams()
H = 1e-3  # [s]


def fly(cascade, x, seconds, setpoint=(0.0, 0.0, 1.0), yaw=0.0, each=None):
    """Close the cascade on the plant (exact sensors), calling ``each(k, x, cascade, u)``."""
    plant = Quadrotor()
    w = [0.0] * 6
    for k in range(round(seconds / H)):
        u = cascade.update(setpoint, yaw, x[0:3], x[3:6], x[6:10], x[10:13], H)
        if each is not None:
            each(k, x, cascade, u)
        plant.step(0.0, x, u, w, H)
        plant.post_step(x)
    return x


# -- mixer -------------------------------------------------------------------------------


def test_mixer_reproduces_the_plants_allocation_when_nothing_saturates():
    plant, mixer = Quadrotor(), Mixer()
    demand = (0.3, 2e-4, -1e-4, 5e-5)
    assert mixer.allocate(*demand) == pytest.approx(plant.mix(*demand), rel=1e-12)
    mixer.update(*demand)
    assert mixer.saturation == (0, 0, 0, 0)
    assert mixer.achieved() == pytest.approx(demand, rel=1e-9)


def test_mixer_keeps_roll_and_pitch_before_collective_at_full_thrust():
    # GIVEN a demand for nearly full collective with a large roll and pitch torque
    mixer = Mixer()
    top = 4 * P.thrust_max
    demand = (0.95 * top, 4e-3, -3e-3, 0.0)
    # WHEN it is allocated
    mixer.update(*demand)
    t, tx, ty, _ = mixer.achieved()
    # THEN the torques are delivered in full, the collective gave way, and it says so
    assert tx == pytest.approx(demand[1], rel=1e-9) and ty == pytest.approx(demand[2], rel=1e-9)
    assert t < demand[0] - 1e-3
    assert mixer.saturation[0] == 1 and mixer.saturation[1:3] == (0, 0)
    assert all(0.0 <= f <= P.thrust_max + 1e-15 for f in mixer.status.rotor_thrusts)


def test_mixer_sacrifices_yaw_first():
    mixer = Mixer()
    demand = (0.5 * 4 * P.thrust_max, 3e-3, 0.0, 5e-3)  # far more yaw than the rotors can give
    mixer.update(*demand)
    t, tx, _, tz = mixer.achieved()
    assert tx == pytest.approx(demand[1], rel=1e-9)
    assert t == pytest.approx(demand[0], rel=1e-6)
    assert 0.0 < tz < demand[3] and mixer.saturation == (0, 0, 0, 1)


def test_mixer_commands_never_leave_the_rotor_range():
    mixer = Mixer()
    rng = random.Random(4)
    for _ in range(3000):
        demand = (
            rng.uniform(-0.2, 1.0),
            rng.uniform(-0.03, 0.03),
            rng.uniform(-0.03, 0.03),
            rng.uniform(-0.01, 0.01),
        )
        w = mixer.update(*demand)
        assert all(0.0 <= v <= P.omega_max for v in w)
        f = mixer.status.rotor_thrusts
        assert all(0.0 <= v <= P.thrust_max for v in f)


# -- rate level ---------------------------------------------------------------------------


def test_rate_loop_tracks_a_roll_rate_step():
    # GIVEN the rate loop alone on the plant at hover (collective held at m g)
    plant, rate, mixer = Quadrotor(), RateControl(), Mixer()
    x = plant.hover_state(5.0)
    w = [0.0] * 6
    rates = []
    for _ in range(600):
        tau = rate.update((1.0, 0.0, 0.0), x[10:13], H)
        u = mixer.update(P.mass * P.gravity, *tau)
        plant.step(0.0, x, u, w, H)
        plant.post_step(x)
        rates.append(x[10])
    # THEN it rises to 90 % within 40 ms (poles at 70 rad/s), overshoots by little more than the
    # linear design's 10 % (the trim integral's zero) and settles
    rise = next(k for k, r in enumerate(rates) if r > 0.9) * H
    assert rise < 0.04
    assert max(rates) < 1.15
    assert rates[-1] == pytest.approx(1.0, abs=0.03)
    assert abs(x[11]) < 0.05 and abs(x[12]) < 0.05


def test_rate_integrator_does_not_wind_while_the_mixer_is_saturated_that_way():
    rate = RateControl()
    rate.set_saturation(1, 0, 0)
    for _ in range(500):
        rate.update((2.0, 0.0, 0.0), (0.0, 0.0, 0.0), H)
    assert rate.status.i[0] == 0.0
    rate.set_saturation(0, 0, 0)
    rate.update((2.0, 0.0, 0.0), (0.0, 0.0, 0.0), H)
    assert rate.status.i[0] > 0.0


def test_rate_gains_place_the_documented_poles():
    kp, ki, kd = rate_gains(P.ixx, P.motor_tau, 70.0)
    assert kp == pytest.approx(2.436e-3, rel=1e-3) and kd == pytest.approx(3.215e-5, rel=1e-3)
    assert ki == pytest.approx(5 * kp)
    with pytest.raises(ValueError):
        rate_gains(P.ixx, P.motor_tau, 10.0)


# -- attitude level ------------------------------------------------------------------------


def _conj(q):
    return (q[0], -q[1], -q[2], -q[3])


def _z_axis(q):
    w, x, y, z = q
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


def reference_error(q, qd, yaw_weight):
    """PX4's description taken literally, in the world frame (the twin of the fast form)."""
    ez, ezd = _z_axis(q), _z_axis(qd)
    dot = sum(a * b for a, b in zip(ez, ezd, strict=True))
    c = (ez[1] * ezd[2] - ez[2] * ezd[1], ez[2] * ezd[0] - ez[0] * ezd[2],
         ez[0] * ezd[1] - ez[1] * ezd[0])  # fmt: skip
    n = math.sqrt((1 + dot) ** 2 + sum(v * v for v in c))
    q_red = ((1 + dot) / n, c[0] / n, c[1] / n, c[2] / n)
    qd_red = quaternion_multiply(q_red, q)
    mix = quaternion_multiply(_conj(qd_red), qd)
    mw, mz = (mix[0], mix[3]) if mix[0] >= 0 else (-mix[0], -mix[3])
    mw = math.cos(yaw_weight * math.acos(min(mw, 1.0)))
    mz = math.sin(yaw_weight * math.asin(max(-1.0, min(1.0, mz))))
    qe = quaternion_multiply(_conj(q), quaternion_multiply(qd_red, (mw, 0.0, 0.0, mz)))
    s = 2.0 if qe[0] >= 0 else -2.0
    return (s * qe[1], s * qe[2], s * qe[3])


@pytest.mark.parametrize("yaw_weight", [0.4, 1.0])
def test_attitude_error_equals_the_world_frame_description(yaw_weight):
    rng = random.Random(7)
    att = AttitudeControl(yaw_weight=yaw_weight)
    for _ in range(500):
        q, qd = unit_quaternion(rng), unit_quaternion(rng)
        if sum(a * b for a, b in zip(_z_axis(q), _z_axis(qd), strict=True)) < -0.99:
            continue
        att.set_attitude_setpoint(qd)
        assert att.error(q) == pytest.approx(reference_error(q, qd, yaw_weight), abs=1e-9)


def test_attitude_error_prioritises_tilt_over_yaw():
    att = AttitudeControl()  # yaw weight 0.4
    qd = quaternion_multiply(yaw_quaternion(2.5), (math.cos(0.15), math.sin(0.15), 0.0, 0.0))
    att.set_attitude_setpoint(qd)
    ex, ey, ez = att.error((1.0, 0.0, 0.0, 0.0))
    tilt_part = math.hypot(ex, ey)
    assert tilt_part == pytest.approx(2 * math.sin(0.15), rel=1e-6)  # the whole 0.3 rad tilt
    assert abs(ez) < 0.4 * 2.5 + 1e-6  # only a share of the 2.5 rad yaw


def test_yaw_error_is_wrapped_across_pi():
    # GIVEN heading +3.0 rad and a setpoint of -3.0 rad (0.28 rad away, through +-pi)
    att = AttitudeControl(yaw_weight=1.0)
    att.set_attitude_setpoint(yaw_quaternion(-3.0))
    ez = att.error(yaw_quaternion(3.0))[2]
    # THEN the error is the short way, positive
    assert ez == pytest.approx(2 * math.sin(math.pi - 3.0), abs=1e-9)  # 2 sin(angle / 2)
    # AND in flight the vehicle turns through pi, never back through 0
    c = QuadrotorCascade()
    x = Quadrotor().hover_state(1.0)
    x[6:10] = list(yaw_quaternion(3.0))
    yaws = []

    def each(k, x, c, u):
        w, _, _, z = x[6:10]
        yaws.append(2 * math.atan2(z, w))

    fly(c, x, 3.0, setpoint=(0.0, 0.0, 1.0), yaw=-3.0, each=each)
    wrapped = [math.remainder(y, 2 * math.pi) for y in yaws]
    assert all(abs(y) > 2.8 for y in wrapped)  # never near 0
    assert math.remainder(wrapped[-1] + 3.0, 2 * math.pi) == pytest.approx(0.0, abs=0.02)


def test_attitude_loop_levels_the_vehicle_from_a_tilt():
    # the attitude and rate levels alone (collective m g / cos tilt), from 30 deg
    plant = Quadrotor()
    att, rate, mixer = AttitudeControl(), RateControl(), Mixer()
    x = plant.hover_state(5.0)
    x[6:10] = [math.cos(math.radians(15)), math.sin(math.radians(15)), 0.0, 0.0]
    w = [0.0] * 6
    tilts = []
    sp = (0.0, 0.0, 0.0)
    for k in range(600):
        if k % 4 == 0:
            sp = att.update(x[6:10])
        tau = rate.update(sp, x[10:13], H)
        mixer.update(P.mass * P.gravity / max(math.cos(tilt_of(x[6:10])), 0.5), *tau)
        plant.step(0.0, x, mixer._w, w, H)
        plant.post_step(x)
        tilts.append(math.degrees(tilt_of(x[6:10])))
    first_below = next(k for k, t in enumerate(tilts) if t < 3.0) * H
    assert first_below < 0.3  # the tilt loop at 14 rad/s
    assert max(tilts[400:]) < 1.0  # then the trim integral's slow tail (its zero at 5 rad/s)
    assert max(tilts) <= 30.0 + 1e-6  # no overshoot beyond the start


def test_attitude_from_thrust_points_the_body_z_along_the_thrust():
    rng = random.Random(2)
    for _ in range(200):
        f = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.1, 1))
        yaw = rng.uniform(-4, 4)
        q = attitude_from_thrust(f, yaw)
        n = math.sqrt(sum(v * v for v in f))
        assert _z_axis(q) == pytest.approx([v / n for v in f], abs=1e-12)
        # the body x axis lies in the heading's vertical plane
        w, x, y, z = q
        bx = (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y))
        assert -math.sin(yaw) * bx[0] + math.cos(yaw) * bx[1] == pytest.approx(0.0, abs=1e-12)


# -- position level -------------------------------------------------------------------------


def test_position_control_all_zero_case_is_hover_thrust():
    pc = PositionControl()
    f = pc.update((0.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.02)
    assert f == pytest.approx((0.0, 0.0, P.mass * P.gravity))
    assert pc.status.saturation == (0, 0, 0)


def test_position_control_limits_velocity_tilt_and_thrust():
    pc = PositionControl()
    pc.update((10.0, 10.0, 1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.02)
    st = pc.status
    assert math.hypot(*st.velocity_setpoint[:2]) == pytest.approx(pc.max_velocity_xy)
    fx, fy, fz = st.thrust_vector
    assert math.atan2(math.hypot(fx, fy), fz) <= pc.max_tilt + 1e-12
    assert math.sqrt(fx * fx + fy * fy + fz * fz) <= pc.thrust_limits[1] + 1e-12
    pc.update((0.0, 0.0, 50.0), (0.0, 0.0, 1.0), (0.0, 0.0, -5.0), 0.02)
    assert pc.status.thrust_vector[2] == pytest.approx(pc.thrust_limits[1])
    assert pc.status.saturation[2] == 1


def test_new_thrust_limits_move_the_vertical_acceleration_limits_with_them():
    pc = PositionControl()
    m, g = pc.mass, pc.gravity
    lo, hi = pc.thrust_limits
    assert pc.vz_pid.output_limits == pytest.approx((lo / m - g, hi / m - g))
    pc.set_thrust_limits((0.1, 0.4))
    assert pc.vz_pid.output_limits == pytest.approx((0.1 / m - g, 0.4 / m - g))
    # a full climb now asks for no more than the new maximum
    pc.update((0.0, 0.0, 50.0), (0.0, 0.0, 1.0), (0.0, 0.0, -5.0), 0.02)
    assert pc.status.thrust_vector[2] == pytest.approx(0.4)
    assert pc.vz_pid.last_output <= 0.4 / m - g + 1e-12


def test_velocity_integrator_does_not_wind_while_the_collective_is_cut():
    pc = PositionControl()
    pc.set_saturation(False, 1)  # the mixer could not give more collective
    for _ in range(100):
        pc.update((0.0, 0.0, 1.2), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.02)
    assert pc.vz_pid.integral == 0.0
    pc.update((1.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.02)
    before = pc.vx_pid.integral
    pc.set_saturation(True, 0)  # the tilt is saturated: x may not grow the way it pushes
    for _ in range(100):
        pc.update((1.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.02)
    assert pc.vx_pid.integral == before


def test_position_loop_reaches_a_1_m_step_without_overshoot():
    x = Quadrotor().hover_state(1.0)
    fly(QuadrotorCascade(), x, 4.0, setpoint=(1.0, 0.0, 1.0))
    assert x[0] == pytest.approx(1.0, abs=0.01)
    assert abs(x[1]) < 0.01 and x[2] == pytest.approx(1.0, abs=0.01)


# -- frequency separation ---------------------------------------------------------------------


def test_frequency_separation_on_the_linearised_crazyflie():
    control = pytest.importorskip("control")
    s = control.tf("s")
    tau = P.motor_tau
    delay = control.tf(*control.pade(1e-3, 2))
    hold = control.tf(*control.pade(1e-2, 2))  # 50 Hz position loop: half a period and more
    c = QuadrotorCascade()
    roll = c.rate.pids[0]
    wf = 2 * math.pi * 100.0
    plant = 1 / (P.ixx * s * (tau * s + 1))
    c_sp = roll.kp + roll.ki / s
    c_fb = c_sp + roll.kd * s * wf / (s + wf)
    rate_cl = control.minreal(c_sp * plant * delay / (1 + c_fb * plant * delay), verbose=False)
    ka = c.attitude.gains[0]
    att_cl = control.minreal(ka * rate_cl / s / (1 + ka * rate_cl / s), verbose=False)
    pos = c.position
    kv, ki = pos.vx_pid.kp, pos.vx_pid.ki
    cv = kv + ki / s
    p_of_a = att_cl * hold / s**2  # small tilts: the acceleration follows its setpoint
    kp = pos.position_gain_xy
    pos_cl = control.minreal(
        cv * kp * p_of_a / (1 + cv * p_of_a * s + cv * kp * p_of_a), verbose=False
    )
    bw = [control.bandwidth(sys) for sys in (rate_cl, att_cl, pos_cl)]
    for sys in (rate_cl, att_cl, pos_cl):
        assert all(p.real < 0 for p in control.poles(sys))
    assert bw[2] > 1.5  # [rad/s] a real position loop
    assert bw[0] >= 5 * bw[1] and bw[1] >= 5 * bw[2], bw


def test_frequency_separation_measured_on_the_nonlinear_vehicle():
    # rise times (10 -> 90 %) of each level's own step: each inner at least 5x faster
    plant = Quadrotor()

    def rise(values, target):
        lo = next(k for k, v in enumerate(values) if v >= 0.1 * target)
        hi = next(k for k, v in enumerate(values) if v >= 0.9 * target)
        return (hi - lo) * H

    # rate: 0.5 rad/s roll-rate step
    rate, mixer = RateControl(), Mixer()
    x = plant.hover_state(5.0)
    rates = []
    for _ in range(200):
        mixer.update(P.mass * P.gravity, *rate.update((0.5, 0.0, 0.0), x[10:13], H))
        plant.step(0.0, x, mixer._w, [0.0] * 6, H)
        rates.append(x[10])
    # attitude: 0.1 rad roll step
    att, rate, mixer = AttitudeControl(), RateControl(), Mixer()
    att.set_attitude_setpoint((math.cos(0.05), math.sin(0.05), 0.0, 0.0))
    x = plant.hover_state(5.0)
    rolls, sp = [], (0.0, 0.0, 0.0)
    for k in range(800):
        if k % 4 == 0:
            sp = att.update(x[6:10])
        mixer.update(P.mass * P.gravity, *rate.update(sp, x[10:13], H))
        plant.step(0.0, x, mixer._w, [0.0] * 6, H)
        rolls.append(2 * math.atan2(x[7], x[6]))
    # position: 0.1 m step (small, so no limit is reached)
    xs = []
    x = plant.hover_state(1.0)
    fly(
        QuadrotorCascade(),
        x,
        4.0,
        setpoint=(0.1, 0.0, 1.0),
        each=lambda k, x, c, u: xs.append(x[0]),
    )
    t_rate, t_att, t_pos = rise(rates, 0.5), rise(rolls, 0.1), rise(xs, 0.1)
    assert 5 * t_rate <= t_att and 5 * t_att <= t_pos, (t_rate, t_att, t_pos)


# -- no derivative kick -------------------------------------------------------------------------


def test_a_position_step_gives_no_derivative_kick_at_any_level():
    # GIVEN a settled hover, WHEN the position setpoint steps by 1 m, THEN no D term jumps on
    # the tick of the step: every D acts on a measurement (velocity PIDs have none, the rate
    # PIDs differentiate the gyro), so it can only follow the vehicle's motion
    def peak_d_jump(cascade):
        x = Quadrotor().hover_state(1.0)
        fly(cascade, x, 0.5)
        jumps = []
        prev = [pid.components.d for pid in cascade.rate.pids]

        def each(k, x, c, u):
            d = [pid.components.d for pid in c.rate.pids]
            jumps.append(max(abs(a - b) for a, b in zip(d, prev, strict=True)))
            prev[:] = d

        fly(cascade, x, 0.1, setpoint=(1.0, 1.0, 2.0), each=each)
        return max(jumps[:2]), cascade  # the step's tick and the next

    jump, c = peak_d_jump(QuadrotorCascade())
    tau_max = c.rate.torque_limits[0]
    assert jump < 0.01 * tau_max
    assert all(pid.kd == 0.0 for pid in (c.position.vx_pid, c.position.vy_pid, c.position.vz_pid))
    # the same cascade with the textbook D on the rate error does kick: the test can fail
    textbook = QuadrotorCascade()
    textbook.rate.pids = tuple(
        PID(p.kp, p.ki, p.kd, output_limits=p.output_limits, derivative_on="error",
            derivative_cutoff_hz=100.0)
        for p in textbook.rate.pids
    )  # fmt: skip
    kick, _ = peak_d_jump(textbook)
    assert kick > 0.05 * tau_max


# -- flights ------------------------------------------------------------------------------------


def test_waypoint_reached_and_held_within_10_cm_under_a_gust_and_commands_in_range():
    from robustpid.sim import Simulator
    from robustpid.sim.vehicle_setups import QuadrotorCascadeLoop, _gusts, _quadrotor_sensors

    plant = Quadrotor()
    ctrl = QuadrotorCascadeLoop(plant, (1.0, -0.5, 1.5))
    sim = Simulator(
        plant,
        [ctrl],
        sensors=_quadrotor_sensors(),
        disturbances=_gusts(plant, 1.0, 0.0),
        seed=3,
        record_hz=1000.0,  # every command
    )
    result = sim.run(10.0, plant.hover_state(1.0))
    late = result.t >= 4.0
    err = np.sqrt(
        (result.state("x") - 1.0) ** 2 + (result.state("y") + 0.5) ** 2
        + (result.state("z") - 1.5) ** 2
    )  # fmt: skip
    assert np.max(err[late]) < 0.10  # [m] the stated hold error in a 1 m/s rms gust
    assert np.all((result.u >= 0.0) & (result.u <= plant.params.omega_max))


@pytest.mark.parametrize("name", ["steps", "square", "tilt-recovery"])
def test_scenarios_fly_without_crash(name):
    from robustpid.sim.vehicle_setups import quadrotor_scenario

    sim, x0, seconds = quadrotor_scenario(name, seed=1, record_hz=1000.0)
    result = sim.run(seconds, x0)
    m = sim.controllers[0].metrics(result)  # type: ignore[attr-defined]
    assert set(m) >= {
        "rms_position_error_m", "max_position_error_m", "final_position_error_m",
        "max_tilt_deg", "motor_saturation_share", "crashed",
    }  # fmt: skip
    assert m["crashed"] is False
    assert np.all((result.u >= 0.0) & (result.u <= P.omega_max))
    if name == "steps":
        assert m["final_position_error_m"] < 0.02 and m["max_tilt_deg"] < 30.0
    elif name == "square":
        assert m["rms_position_error_m"] < 0.12 and m["max_position_error_m"] < 0.3
    else:
        assert m["max_tilt_deg"] == pytest.approx(30.0, abs=1.5)
        late = result.t > 1.0
        qx, qy = result.state("qx"), result.state("qy")
        assert np.degrees(np.max(2 * np.arcsin(np.hypot(qx, qy)[late]))) < 2.0
        assert m["final_position_error_m"] < 0.05


def test_crash_is_detected():
    from robustpid.sim.vehicle_setups import quadrotor_scenario

    sim, x0, _ = quadrotor_scenario("tilt-recovery")
    x0[6:10] = [0.0, 1.0, 0.0, 0.0]  # upside down at 1 m: it cannot recover in time
    result = sim.run(1.5, x0)
    assert sim.controllers[0].metrics(result)["crashed"] is True  # type: ignore[attr-defined]


def test_plot_quadrotor_writes_a_png(tmp_path):
    pytest.importorskip("matplotlib")
    from robustpid.plotting import plot_quadrotor
    from robustpid.sim.vehicle_setups import quadrotor_scenario

    sim, x0, _ = quadrotor_scenario("tilt-recovery")
    out = plot_quadrotor(sim.run(1.0, x0), tmp_path / "q.png")
    assert out.stat().st_size > 10_000


@pytest.mark.slow
def test_bench_reports_every_condition():
    from robustpid.bench.quadrotor import format_quadrotor_bench, run_quadrotor_bench

    report = run_quadrotor_bench(seeds=1)
    assert len(report["rows"]) == 3 and all(r["crashes"] == 0 for r in report["rows"])
    table = format_quadrotor_bench(report)
    assert table.count("\n|") == 5


# ----------------------------------------------------------------------------- review fixes


def test_mixer_gives_up_yaw_not_roll_or_pitch_when_they_fit() -> None:
    from robustpid.controllers import Mixer

    m = Mixer()
    m.update(0.18, 0.006, 0.003, -0.0015)  # roll and pitch fit on their own; yaw cannot
    _, tx, ty, tz = m.achieved()
    assert tx == pytest.approx(0.006, rel=1e-9)
    assert ty == pytest.approx(0.003, rel=1e-9)
    assert -0.0015 < tz <= 0.0
    assert all(0.0 <= f <= m.thrust_max for f in m.status.rotor_thrusts)


def test_one_non_finite_sample_keeps_the_last_rotor_commands() -> None:
    from robustpid.controllers import QuadrotorCascade

    c = QuadrotorCascade()
    hover = ((0.0, 0.0, 1.0), 0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    for _ in range(20):
        w = c.update(*hover, (0.0, 0.0, 0.0), 1e-3)
    nan = float("nan")
    assert c.update(*hover[:4], (nan, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1e-3) == w
    assert c.update(hover[0], nan, *hover[2:], (0.0, 0.0, 0.0), 1e-3) == w
    assert c.update(*hover, (0.0, float("inf"), 0.0), 1e-3) == w
    assert c.fault_count == 3
    assert min(w) > 1000.0  # the motors were not cut


def test_a_ground_strike_between_recorded_samples_is_a_crash() -> None:
    from robustpid.sim.vehicle_setups import QuadrotorCascadeLoop

    plant = Quadrotor()
    loop = QuadrotorCascadeLoop(plant, (0.0, 0.0, 1.0))
    loop.reset()
    y = [0.0] * len(plant.output_names)
    y[6] = 1.0  # level
    u = [0.0] * 4
    y[2] = 0.5
    loop.step(0.0, 1e-3, y, u)  # airborne
    y[2] = 0.0
    loop.step(1e-3, 1e-3, y, u)  # back on the ground for one tick
    assert loop._crashed


def test_the_position_rate_must_divide_the_attitude_rate() -> None:
    from robustpid.controllers import QuadrotorCascade

    with pytest.raises(ValueError, match="attitude rate"):
        QuadrotorCascade(attitude_hz=250.0, position_hz=200.0)
    with pytest.raises(ValueError):
        QuadrotorCascade(attitude_hz=250.0, position_hz=500.0)
    QuadrotorCascade(attitude_hz=250.0, position_hz=50.0)


def test_acceleration_feedforward_keeps_the_square_corners_tight() -> None:
    from robustpid.sim import result_metrics
    from robustpid.sim.vehicle_setups import quadrotor_scenario

    sim, x0, seconds = quadrotor_scenario("square", 0, gust_sigma=0.0)
    m = result_metrics(sim, sim.run(seconds, x0))
    # without the trajectory's acceleration fed forward the corners overshot by 0.12 m
    assert m["max_position_error_m"] < 0.05
    assert not m["crashed"]


def test_the_attitude_rate_limit_stops_the_horizontal_integrators_winding() -> None:
    from robustpid.controllers import QuadrotorCascade

    c = QuadrotorCascade()
    tilted = (math.cos(0.5), math.sin(0.5), 0.0, 0.0)  # rolled by 1 rad: far from level
    for _ in range(40):  # two position ticks
        c.update(
            (0.0, 0.0, 1.0), 0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), tilted, (0.0, 0.0, 0.0), 1e-3
        )
    assert any(c.attitude.status.saturated[:2])
    assert c.position._below_xy
