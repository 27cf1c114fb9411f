"""Every deterministic figure the README prints is rerun here and compared as the README prints it.

Tables that a command prints (``robustpid bench``, ``bench altitude``, ``bench quadrotor``,
``demo --held 5``) are produced again through the functions the command calls and formatted by
the command's own formatter; the README must hold those lines exactly. Figures the README rounds
(the quadrotor scenarios, the tuning results, figures quoted in prose) must equal a fresh value
rounded to the digits the README prints. Machine-dependent timings (``bench_update``,
``bench_sim``, ``loop-check``) are not pinned here.

The pendulum benchmark is the README's main table: it runs in full (50 episodes per controller
and the push ceilings, two worker processes), about 40 s on two cores.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.slow  # reruns every benchmark the README quotes

pytest.importorskip("numpy")

README = Path(__file__).resolve().parents[1] / "README.md"
TEXT = README.read_text()
LINES = TEXT.splitlines()
#: The README's prose with every run of white space made one space (sentences wrap anywhere).
FLAT = " ".join(TEXT.split())


def cli_defaults(*command: str) -> Any:
    """The options ``robustpid COMMAND`` runs with when none is given."""
    from robustpid import _cliargs
    from robustpid.cli import _BENCH_TARGET_OPTIONS, build_parser

    args = build_parser().parse_args(list(command))
    if args.command == "bench":  # its per-target options are filled in by the command
        _cliargs.per_target(args, args.target, _BENCH_TARGET_OPTIONS)
    return args


def readme_block(fresh: list[str]) -> list[str]:
    """The README's lines from the first occurrence of ``fresh[0]``, as many as ``fresh`` has."""
    assert fresh[0] in LINES, f"the README has no line {fresh[0]!r} (the command's first line)"
    start = LINES.index(fresh[0])
    return LINES[start : start + len(fresh)]


def assert_block(fresh_table: str) -> None:
    """The README holds the command's table exactly, line for line."""
    fresh = fresh_table.splitlines()
    assert readme_block(fresh) == fresh


def assert_prose(sentence: str) -> None:
    """The README says ``sentence`` (white space normalised)."""
    flat = " ".join(sentence.split())
    assert flat in FLAT, f"the README does not say {flat!r}"


def rounded_as(text: str, value: float, scale: float = 1.0) -> None:
    """``text`` (the README's figure, e.g. ``"0.296"``, ``"18.0°"``, ``"0.04 %"``) is ``value``.

    The figure must be ``value * scale`` rounded to the decimals the README prints.
    """
    m = re.match(r"\s*(-?\d+(?:\.(\d+))?)", text)
    assert m is not None, f"no figure in {text!r}"
    digits = len(m.group(2) or "")
    assert m.group(1) == f"{value * scale:.{digits}f}", (text, value * scale)


def table_rows(header_start: str) -> list[list[str]]:
    """The cells of the README table whose header line starts with ``header_start``."""
    (start,) = [i for i, line in enumerate(LINES) if line.startswith(header_start)]
    rows = []
    for line in LINES[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def cells(table: str) -> dict[str, list[str]]:
    """A formatted markdown table's body rows as ``{first cell: [cells...]}``."""
    out = {}
    for line in table.splitlines()[2:]:
        row = [c.strip() for c in line.strip().strip("|").split("|")]
        out[row[0]] = row
    return out


# --- robustpid bench (the pendulum rig) ---------------------------------------------------


@pytest.fixture(scope="module")
def pendulum_report() -> dict[str, Any]:
    from robustpid.bench.pendulum import run_benchmark

    args = cli_defaults("bench")  # 50 episodes, 8 per push-ceiling step
    return run_benchmark(args.episodes, jobs=2, ceiling_episodes=args.ceiling_episodes)


def test_pendulum_benchmark_table_is_the_commands_output(pendulum_report: dict[str, Any]) -> None:
    from robustpid.bench.report import format_table

    assert_block(format_table(pendulum_report))


def test_pendulum_benchmark_prose(pendulum_report: dict[str, Any]) -> None:
    from robustpid.bench.pendulum import RIG
    from robustpid.bench.report import format_table

    rows = cells(format_table(pendulum_report))
    cascaded = rows["Cascaded robust PID"]
    settle = cascaded[1].split(" [")[0]
    overshoot = cascaded[2].split("° [")[0]
    by_name = {r["controller"]: r for r in pendulum_report["rows"]}
    iae_cascaded = by_name["cascaded"]["iae"]["median"]
    iae_lqr = by_name["lqr"]["iae"]["median"]
    share = by_name["cascaded"]["push_ceiling_share"]
    assert_prose(
        f"PID settles in {settle} (the write-up: 1.8 s) with {overshoot} degree of overshoot "
        f"(2 degrees), no incident, no fall, an IAE {100 * (1 - iae_cascaded / iae_lqr):.0f} % "
        f"below the LQR's and a push ceiling of {100 * share:.0f} % of the physical limit."
    )
    assert cascaded[3] == "0" and cascaded[5] == f"0/{pendulum_report['episodes']}"
    assert_prose(
        f"physical limit ({RIG.physical_push_limit:.2f} rad/s: what +-{RIG.torque_limit:g} N m "
        "can stop at all)"
    )
    assert_prose(f"Medians over the {pendulum_report['episodes']} episodes")


def test_pendulum_rig_description() -> None:
    from robustpid.bench.pendulum import RIG

    r = RIG
    args = cli_defaults("bench")
    assert_prose(
        f"a {r.mass:g} kg point mass at {r.length:.2f} m on a pivot, friction {r.friction:g} "
        f"N m s/rad, a motor of +-{r.torque_limit:g} N m with a {1000 * r.motor_lag_s:g} ms lag, "
        f"a {r.encoder_counts}-count encoder, a gyro with {r.gyro_noise:g} rad/s noise and "
        f"{r.gyro_bias:g} rad/s bias, physics at {r.physics_hz / 1000:g} kHz and control at "
        f"{r.control_hz / 1000:g} kHz. Each of {args.episodes} episodes ({r.episode_s:g} s, the "
        f"same seeds for every controller) starts within +-{r.start_angle_deg:g} degrees, steps "
        f"the setpoint between 0 and +-{r.setpoint_deg:g} degrees, pushes the pendulum with "
        f"angular-velocity kicks of {r.push_rad_s[0]:g} to {r.push_rad_s[1]:g} rad/s every "
        f"{r.push_interval_s[0]:g} to {r.push_interval_s[1]:g} s, and once holds it at "
        f"{r.hold_deg:g} degrees for {r.hold_s:g} s"
    )
    assert_prose(f"*falls*, beyond {r.fall_deg:g} degrees")
    assert_prose(f"from upright that every one of {args.ceiling_episodes} episodes survives")


# --- robustpid bench altitude ---------------------------------------------------------------


def test_altitude_benchmark_tables_and_prose() -> None:
    from robustpid.bench.altitude import format_altitude, run_altitude_bench

    table = format_altitude(run_altitude_bench(None))
    assert_block(table)
    windup = cells(table.split("\n\n")[0])
    kick = cells(table.split("\n\n")[1])
    none, clamp, cond, back = (
        windup[s] for s in ("none", "clamp", "conditional", "back_calculation")
    )
    assert clamp[1:] == cond[1:]
    assert_prose(
        f"agrees on a 20 m climb at full thrust: clamp and conditional recover in {clamp[2]}, "
        f"back_calculation in {back[2]}, no anti-windup (none) in {none[2]}."
    )
    assert_prose(
        f"(overshoot {none[1]} and {none[2]} to recover without anti-windup; {clamp[1]} and "
        f"{clamp[2]} with clamp,"
    )
    assert_prose(
        f"the derivative kick ({kick['error'][1]}, {kick['error'][2]} times the maximum thrust, "
        f"on a 1 m step with D on the error; {kick['measurement'][1]} on the measurement)"
    )


# --- robustpid demo --held 5 -----------------------------------------------------------------


def test_demo_table_and_prose() -> None:
    from robustpid.demo import format_results, run_demo

    setpoint = cli_defaults("demo").setpoint
    table = format_results(run_demo(setpoint=setpoint, held_s=5.0))  # `robustpid demo --held 5`
    assert_block(table)
    rows = cells(table)
    clamp = rows["robustpid, anti_windup=clamp"]
    cond = rows["robustpid, anti_windup=conditional"]
    back = rows["robustpid, anti_windup=back_calculation"]
    textbook = rows["textbook PID"]
    assert clamp[1:3] == cond[1:3]
    assert textbook[2] == "never"
    assert_prose(
        f"After 5 s held on the ground, clamp and conditional overshoot by {clamp[1]} and settle "
        f"in {clamp[2]}, back calculation by {back[1]} and {back[2]} (its tracking lets the "
        f"integral run ahead while saturated), the textbook PID by {textbook[1]} without ever "
        "settling."
    )


# --- robustpid sim quadrotor --scenario NAME --------------------------------------------------


@pytest.mark.parametrize("scenario", ["steps", "square", "tilt-recovery"])
def test_quadrotor_scenario_row(scenario: str, tmp_path: Path) -> None:
    from robustpid.cli import main

    out = tmp_path / "s.json"
    assert main(["sim", "quadrotor", "--scenario", scenario, "--json", str(out)]) == 0
    m = json.loads(out.read_text())["metrics"]
    (row,) = [r for r in table_rows("| scenario (seed 0) |") if r[0].startswith(f"`{scenario}`")]
    _, rms, peak, final, tilt, saturation, crashed = row
    rounded_as(rms, m["rms_position_error_m"])
    rounded_as(peak, m["max_position_error_m"])
    rounded_as(final, m["final_position_error_m"])
    rounded_as(tilt, m["max_tilt_deg"])
    if saturation == "0":
        assert m["motor_saturation_share"] == 0
    else:
        assert saturation.endswith("%")
        rounded_as(saturation, m["motor_saturation_share"], 100.0)
    assert crashed == ("yes" if m["crashed"] else "no")


def test_acceleration_feedforward_figures() -> None:
    from robustpid.sim import result_metrics
    from robustpid.sim.vehicle_setups import quadrotor_scenario, square_path

    path = square_path()
    peaks = []
    for with_acceleration in (True, False):
        sim, x0, seconds = quadrotor_scenario("square", 0, gust_sigma=0.0)
        if not with_acceleration:  # the path's (position, velocity), its acceleration dropped
            sim.controllers[0].setpoint = lambda t: path(t)[:2]  # type: ignore[attr-defined]
        peaks.append(result_metrics(sim, sim.run(seconds, x0))["max_position_error_m"])
    assert_prose(
        f"the corners overshot by {100 * peaks[1]:.0f} cm in still air ({peaks[1]:.2f} m of "
        f"largest error on seed 0, against {peaks[0]:.2f} m with it;"
    )


# --- robustpid bench quadrotor ---------------------------------------------------------------


def test_quadrotor_benchmark_table() -> None:
    from robustpid.bench.quadrotor import format_quadrotor_bench, run_quadrotor_bench

    report = run_quadrotor_bench(cli_defaults("bench", "quadrotor").seeds)
    lines = format_quadrotor_bench(report).splitlines()
    table = "\n".join(lines[lines.index("") + 1 :])  # the caption line is said in prose
    assert_block(table)
    assert_prose(
        f"`robustpid bench quadrotor` flies the square under gusts over {report['seeds']} seeds"
    )
    assert_prose(f"settling is to {100 * report['settle_tolerance_m']:.0f} cm after each corner")


def test_quadrotor_cascade_bandwidths() -> None:
    control = pytest.importorskip("control")
    from robustpid.controllers import QuadrotorCascade
    from robustpid.plants.quadrotor import QuadrotorParams

    # the linearised Crazyflie, as derived in robustpid.controllers.quadrotor: the roll rate
    # loop (1 ms of delay), the tilt loop around it, the position loop around that (50 Hz)
    p = QuadrotorParams()
    s = control.tf("s")
    delay = control.tf(*control.pade(1e-3, 2))
    hold = control.tf(*control.pade(1e-2, 2))
    c = QuadrotorCascade()
    roll = c.rate.pids[0]
    wf = 2 * math.pi * 100.0
    plant = 1 / (p.ixx * s * (p.motor_tau * s + 1))
    c_sp = roll.kp + roll.ki / s
    c_fb = c_sp + roll.kd * s * wf / (s + wf)
    rate_cl = control.minreal(c_sp * plant * delay / (1 + c_fb * plant * delay), verbose=False)
    ka = c.attitude.gains[0]
    att_cl = control.minreal(ka * rate_cl / s / (1 + ka * rate_cl / s), verbose=False)
    cv = c.position.vx_pid.kp + c.position.vx_pid.ki / s
    p_of_a = att_cl * hold / s**2
    kp = c.position.position_gain_xy
    pos_cl = control.minreal(
        cv * kp * p_of_a / (1 + cv * p_of_a * s + cv * kp * p_of_a), verbose=False
    )
    rate, tilt, pos = (float(control.bandwidth(g)) for g in (rate_cl, att_cl, pos_cl))
    assert_prose(
        f"closed-loop bandwidths of {rate:.0f}, {tilt:.1f} and {pos:.1f} rad/s (ratios "
        f"{rate / tilt:.1f} and {tilt / pos:.1f};"
    )
    assert_prose(
        f"`PositionControl` (position P -> velocity PID -> thrust vector, hover thrust as "
        f"feed-forward, tilt and thrust limits, {c.position_hz:g} Hz), `AttitudeControl`"
    )
    assert_prose(f"body-rate limits, {c.attitude_hz:g} Hz), `RateControl` (PIDs on the")
    assert_prose(f"gyro, {c.rate_hz / 1000:g} kHz) and a `Mixer`")


# --- robustpid tune ------------------------------------------------------------------------


def test_tuning_table() -> None:
    pytest.importorskip("control")
    from robustpid.tuning.plants import default_loop, tune_plant

    # a row per plant, and per loop of the DC motor: "dc_motor, `--loop speed` (the default
    # for model, step)"
    rows: dict[tuple[str, str | None], list[str]] = {}
    for r in table_rows("| plant | method | result (on the linearised model) |"):
        plant = r[0].split(",")[0]
        loop = re.search(r"`--loop (\w+)` \(the default for ([\w, ]+)\)", r[0])
        if loop is not None:
            for method in loop.group(2).split(", "):  # the defaults it states are the CLI's
                assert default_loop(plant, method) == loop.group(1), r[0]
        rows[(plant, loop and loop.group(1))] = r
    assert len(rows) == 4
    for plant, loop_name, method in (
        ("pendulum", None, "model"),
        ("altitude", None, "step"),
        ("dc_motor", "speed", "step"),
        ("dc_motor", "position", "step"),
    ):
        row = rows[(plant, loop_name)]
        res = tune_plant(plant, method, loop=loop_name)
        m = re.search(r"Ms (\S+), PM (\S+)°$", row[2])
        assert m is not None, row
        rounded_as(m.group(1), res.report.ms)
        rounded_as(m.group(2), res.report.phase_margin_deg)
        if loop_name == "speed":
            k = re.search(r"K (\S+), T (\S+) ms", row[1])
            assert k is not None, row
            fopdt = res.details["fopdt_speed"]
            rounded_as(k.group(1), fopdt["K"])
            rounded_as(k.group(2), fopdt["T_s"], 1000.0)


def test_tuning_figures_measured_on_the_test_plants() -> None:
    pytest.importorskip("control")
    from robustpid.tuning import (
        FOPDT,
        Model,
        fit_fopdt,
        model_loop,
        model_rule,
        relay_experiment,
        robustness_report,
        step_test,
        ultimate_point,
        ultimate_rule,
    )

    # the plants and experiments of tests/test_tuning.py
    plants = [FOPDT(2.0, 1.0, 0.3), FOPDT(0.5, 3.0, 1.0), FOPDT(1.0, 0.5, 0.05)]
    fit_error = 0.0
    for plant in plants:
        for seed in (0, 1):
            spec = model_loop(plant.model(), rate_hz=200.0, noise_std=0.02 * plant.gain)
            data = step_test(spec, duration=10 * plant.time_constant + plant.delay, seed=seed)
            fit = fit_fopdt(data.t, data.u, data.y).model
            for got, true in zip(
                (fit.gain, fit.time_constant, fit.delay),
                (plant.gain, plant.time_constant, plant.delay),
                strict=True,
            ):
                fit_error = max(fit_error, abs(got / true - 1))
    relay_error, peak_low = 0.0, []
    relay_plants = [
        FOPDT(2.0, 1.0, 0.3).model(),
        FOPDT(1.0, 2.0, 1.0).model(),
        Model((2.0,), (1.0, 3.0, 3.0, 1.0), 0.2, "third order"),
    ]
    for model in relay_plants:
        ku, pu = ultimate_point(model)
        spec = model_loop(model, noise_std=0.005)
        ex = relay_experiment(
            spec, amplitude=1.0, max_time=40.0, target_amplitude=0.5, max_relay_amplitude=50.0
        )
        r = ex.result
        assert r is not None
        relay_error = max(relay_error, abs(r.ku / ku - 1), abs(r.pu / pu - 1))
        peak_low.append(1 - r.ku_peak / ku)
    ms = {}
    for rule in ("amigo_pi", "simc"):
        worst = 0.0
        for plant in plants:
            gains = model_rule(plant, rule)
            cutoff = None if gains.kd == 0 else 10.0 / (2 * math.pi * gains.td)
            rep = robustness_report(plant.model(), gains, derivative_cutoff_hz=cutoff)
            worst = max(worst, rep.ms)
        ms[rule] = worst
    plant = plants[0]
    ku, pu = ultimate_point(plant.model())
    zn = ultimate_rule(ku, pu, "ziegler_nichols")
    ms_zn = robustness_report(
        plant.model(), zn, derivative_cutoff_hz=10.0 / (2 * math.pi * zn.td)
    ).ms
    # bounds as the README states them: the smallest whole percent, or hundredth, above
    assert_prose(
        f"FOPDT parameters within {math.ceil(100 * fit_error):d} % under 2 % noise; relay Ku and "
        f"Pu within {math.ceil(100 * relay_error):d} % of the exact phase crossover (the "
        f"textbook peak amplitude would put Ku {100 * min(peak_low):.0f}-"
        f"{100 * max(peak_low):.0f} % low on these plants"
    )
    assert_prose(
        f"AMIGO PI Ms <= {math.ceil(100 * ms['amigo_pi']) / 100:.2f}, SIMC <= "
        f"{math.ceil(100 * ms['simc']) / 100:.2f}, Ziegler–Nichols {ms_zn:.1f}."
    )


# --- the 15-line example's vehicle ------------------------------------------------------------


def test_altitude_example_uses_the_crazyflie_of_the_plants() -> None:
    from robustpid.plants import AltitudeParams

    p = AltitudeParams()
    assert (
        f"MASS, G, THRUST_MAX = {p.mass:g}, {p.gravity:g}, {p.thrust_max:g}  # kg, m/s^2, N "
        "(a Crazyflie 2.x)"
    ) in LINES


def test_the_pid_in_15_lines_is_15_lines() -> None:
    (title,) = [line for line in LINES if line.startswith("## The PID in ")]
    first_block = TEXT.split("```python\n", 1)[1].split("```", 1)[0]
    assert title.startswith(f"## The PID in {len(first_block.splitlines())} lines:")


# --- porting a filter: the conversions' example ----------------------------------------------


def test_filter_conversion_figures() -> None:
    from robustpid import (
        cutoff_from_alpha,
        cutoff_from_euler_time_constant,
        cutoff_from_time_constant,
        lowpass_alpha,
    )

    dt, tau = 0.01, 0.02
    exact = cutoff_from_time_constant(tau)
    euler = cutoff_from_euler_time_constant(tau, dt)
    assert cutoff_from_alpha(1 / 3, dt) == pytest.approx(euler, rel=1e-12)
    assert lowpass_alpha(euler, dt) == pytest.approx(dt / (tau + dt), rel=1e-12)
    assert_prose(
        f"at `dt = 0.01 s`, `tau = 0.02 s` the textbook alpha is {dt / (tau + dt):.3f}, the exact "
        f"one {lowpass_alpha(exact, dt):.3f}."
    )
    (row_exact, row_euler, row_alpha) = table_rows("| you have | call | example:")
    assert row_exact[2] == f"{exact:.2f} Hz (alpha {lowpass_alpha(exact, dt):.3f})"
    assert row_euler[2] == (
        f"{euler:.2f} Hz (alpha {lowpass_alpha(euler, dt):.3f}; exactly the filter of "
        f"`tau_s = {1 / (2 * math.pi * euler):.4f}`)"
    )
    assert row_alpha[2] == f"`alpha = 1/3`: {cutoff_from_alpha(1 / 3, dt):.2f} Hz"
    assert_prose(
        f"(at 1 ms the same {euler:.2f} Hz gives alpha {lowpass_alpha(euler, 0.001):.4f}, where "
        f"`dt / (tau + dt)` would give {0.001 / (tau + 0.001):.4f})."
    )
