"""robustpid.tuning.tune_for: the crossover and phase margin asked, checked by the robustness
report; the limits that stop a request; the rigs' loops closed with the gains."""

from __future__ import annotations

import inspect
import json
import math
import pickle
import re
from pathlib import Path

import pytest

pytest.importorskip("scipy")
pytest.importorskip("control")

import control
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robustpid import PID
from robustpid.tuning import (
    FOPDT,
    IPDT,
    Design,
    InfeasibleDesignError,
    Model,
    model_loop,
    plant_loop,
    robustness_report,
    run_pid,
    tune_for,
)
from robustpid.tuning.loops import LOOPS
from robustpid.tuning.tunefor import FORMS, LIMITS, MAX_LEAD_DEG, ms_limit

WC_TOL = 0.05  # the tolerances: 5 % on the crossover, 2 deg on the phase margin
PM_TOL = 2.0


def closed_loop_poles(design: Design) -> list[complex]:
    # the closed loop's poles, computed here from the gains (the delay as a Pade approximant)
    assert design.model is not None
    s = control.tf("s")
    tf = 0.0 if design.d_cutoff_hz is None else 1.0 / (2 * math.pi * design.d_cutoff_hz)
    c = design.kp + design.ki / s + design.kd * s / (tf * s + 1.0)
    if design.ki == 0 and design.kd == 0:
        c = control.tf([design.kp], [1.0])
    loop = c * design.model.lti(6)
    return list(control.poles(control.feedback(loop, 1)))


def loop_at(design: Design, w: float) -> complex:
    # C(j w) G(j w), computed here from the gains and the model's exact frequency response
    assert design.model is not None
    s = 1j * w
    tf = 0.0 if design.d_cutoff_hz is None else 1.0 / (2 * math.pi * design.d_cutoff_hz)
    c = design.kp + design.ki / s + design.kd * s / (tf * s + 1.0)
    return complex(c * design.model.frequency_response(w))


def check_meets(design: Design, wc: float, pm: float) -> None:
    # the robustness report's figures are the request's, the loop equation holds at wc, and
    # the closed loop is stable
    assert design.crossover_rad_s == pytest.approx(wc, rel=WC_TOL)
    assert abs(design.phase_margin_deg - pm) <= PM_TOL
    lw = loop_at(design, wc)
    assert abs(lw) == pytest.approx(1.0, rel=1e-6)
    assert math.degrees(math.atan2(lw.imag, lw.real)) == pytest.approx(-180 + pm, abs=1e-6)
    assert max(p.real for p in closed_loop_poles(design)) < 0
    span = 10 * max(design.model.delay, 1e-3)  # short time responses: only the figures count
    report = robustness_report(
        design.model, design.gains(), derivative_cutoff_hz=design.d_cutoff_hz, duration=span
    )
    assert design.report(duration=span).ms == report.ms
    assert report.stable
    assert report.crossover_rad_s == pytest.approx(design.crossover_rad_s, rel=1e-9)
    assert report.ms == pytest.approx(design.ms, rel=1e-9)


# --- the rigs' loops -------------------------------------------------------------------------

RIG_REQUESTS = [
    ("pendulum", 20.0, 60.0, "pid"),
    ("pendulum", 12.0, 45.0, "pid"),
    ("pendulum", 18.0, 50.0, "pd"),
    ("altitude", 3.0, 60.0, "pid"),
    ("altitude", 0.1, 50.0, "pi"),
    ("dc_motor", 100.0, 60.0, "pi"),
    ("dc_motor", 150.0, 70.0, "pid"),
    ("dc_motor_position", 50.0, 60.0, "pid"),
    ("dc_motor_position", 40.0, 55.0, "pd"),
]


def test_every_rig_loop_is_covered():
    assert {name for name, *_ in RIG_REQUESTS} == set(LOOPS)


@pytest.mark.parametrize(("name", "wc", "pm", "form"), RIG_REQUESTS)
def test_rig_loops_get_the_crossover_and_margin_asked(name, wc, pm, form):
    design = tune_for(name, bandwidth_rad_s=wc, phase_margin_deg=pm, form=form)
    check_meets(design, wc, pm)
    assert design.form == form
    spec = plant_loop(name)
    assert design.output_limits == spec.output_limits
    assert (design.ki > 0) == (form in ("pi", "pid"))
    assert (design.kd > 0) == (form in ("pd", "pid"))


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_the_fastest_crossover_meets_every_limit_and_the_ms_rule(name):
    design = tune_for(name)
    check_meets(design, design.requested_crossover_rad_s, 60.0)
    assert design.ms <= ms_limit(60.0)
    assert design.ki > 0
    assert "crossover chosen" in design.notes[0]
    # a crossover a little faster breaks a limit, or a rule of the choice (Ms, the lead)
    faster = design.requested_crossover_rad_s * 1.05
    try:
        other = tune_for(name, bandwidth_rad_s=faster)
    except InfeasibleDesignError:
        return
    assert other.ms > ms_limit(60.0) or any(f"than {MAX_LEAD_DEG:g} deg" in n for n in other.notes)


def test_the_pendulum_stays_up_and_follows_its_step_with_the_gains():
    # the nonlinear rig (motor lag, torque limit, encoder, gyro as the derivative), closed by
    # the rig's own loop with the design's gains: the sign conventions are the rig's
    spec = plant_loop("pendulum")
    design = tune_for(spec, bandwidth_rad_s=20.0)
    run = run_pid(spec, design.gains(), derivative_cutoff_hz=design.d_cutoff_hz, duration=3.0)
    theta = run.output(spec.measurement)
    assert not run.diverged
    assert max(abs(x) for x in theta) < math.radians(10)
    assert theta[-1] == pytest.approx(spec.step_size, abs=0.1 * spec.step_size)


def test_the_dc_motor_speed_loop_settles_on_the_nonlinear_rig():
    spec = plant_loop("dc_motor")
    design = tune_for(spec, bandwidth_rad_s=100.0, form="pi")
    run = run_pid(spec, design.gains(), duration=0.2)
    speed = run.output(spec.measurement)
    assert speed[-1] == pytest.approx(spec.step_size, rel=0.05)


# --- FOPDTs and other models -------------------------------------------------------------------


def check_fopdt(plant: FOPDT, wc: float, pm: float, form: str) -> None:
    # met within the tolerances where feasible; else the limit named is the one that stops it,
    # and the nearest feasible crossover named meets the request
    try:
        design = tune_for(plant, bandwidth_rad_s=wc, phase_margin_deg=pm, form=form)
    except InfeasibleDesignError as err:
        delay_lag = math.degrees(wc * plant.delay)
        if err.limit == "delay":
            # an FOPDT's lag is under 90 deg: the rest, past the form's lead, is the delay's
            top = 84.0 if form == "pid" else 0.0
            assert delay_lag >= 180.0 - pm - 90.0 + top - 1e-6
        else:
            # too little lag (a slow crossover), the loop gain crossing 1 again, or an Ms above
            # the ceiling (much lead: the loop comes close to -1 beyond the crossover)
            assert err.limit in ("phase", "stability", "robustness")
        if err.max_bandwidth_rad_s is not None:
            assert err.max_bandwidth_rad_s < wc
            wc = err.max_bandwidth_rad_s
        else:
            assert err.min_bandwidth_rad_s is not None and err.min_bandwidth_rad_s > wc
            wc = err.min_bandwidth_rad_s
        design = tune_for(plant, bandwidth_rad_s=wc, phase_margin_deg=pm, form=form)
    check_meets(design, wc, pm)


@pytest.mark.parametrize(
    ("plant", "wc", "pm", "form"),
    [
        (FOPDT(2.0, 1.0, 0.1), 3.0, 60.0, "pid"),
        (FOPDT(0.5, 10.0, 1.0), 0.8, 45.0, "pid"),
        (FOPDT(5.0, 0.2, 0.01), 20.0, 65.0, "pi"),
        (FOPDT(1.0, 1.0, 1.0), 5.0, 60.0, "pid"),  # the delay stops it
        (FOPDT(1.0, 1.0, 0.2), 0.05, 60.0, "pi"),  # too slow: too little lag for 60 deg
    ],
    ids=str,
)
def test_fopdts_get_the_crossover_and_margin_asked(plant, wc, pm, form):
    check_fopdt(plant, wc, pm, form)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    gain=st.floats(0.05, 20.0),
    time_constant=st.floats(0.05, 20.0),
    ratio=st.floats(0.01, 3.0),  # L / T
    share=st.floats(0.05, 1.0),  # the crossover as a share of 2 / L (the delay lags 115 deg)
    pm=st.floats(30.0, 75.0),
    form=st.sampled_from(["pid", "pi"]),
)
def test_fopdts_get_the_crossover_and_margin_asked_wherever_feasible(
    gain, time_constant, ratio, share, pm, form
):
    delay = ratio * time_constant
    check_fopdt(FOPDT(gain, time_constant, delay), share * 2.0 / delay, pm, form)


def test_a_python_control_transfer_function_works():
    g = control.tf([2.0], [1.0, 3.0, 2.0])  # 2 / ((s + 1)(s + 2))
    design = tune_for(g, bandwidth_rad_s=3.0, phase_margin_deg=55.0)
    check_meets(design, 3.0, 55.0)
    ss = tune_for(control.ss(g), bandwidth_rad_s=3.0, phase_margin_deg=55.0)
    assert ss.kp == pytest.approx(design.kp, rel=1e-6)
    assert ss.ki == pytest.approx(design.ki, rel=1e-6)


def test_an_ipdt_and_a_model_work():
    check_meets(tune_for(IPDT(1.5, 0.2), bandwidth_rad_s=1.0), 1.0, 60.0)
    m = Model((1.0,), (1.0, 0.0, 0.0), 0.01)  # a double integrator needs the derivative's lead
    check_meets(tune_for(m, bandwidth_rad_s=5.0, form="pd"), 5.0, 60.0)
    with pytest.raises(InfeasibleDesignError) as err:
        tune_for(m, bandwidth_rad_s=5.0, form="pi")
    assert err.value.limit == "phase"


def test_the_p_form_places_the_crossover_and_says_what_margin_it_gets():
    plant = FOPDT(1.0, 1.0, 0.2)
    design = tune_for(plant, bandwidth_rad_s=2.0, form="p")
    assert design.ki == design.kd == 0 and design.d_cutoff_hz is None
    assert design.crossover_rad_s == pytest.approx(2.0, rel=WC_TOL)
    expected = 180 - math.degrees(math.atan(2.0) + 0.4)
    assert design.phase_margin_deg == pytest.approx(expected, abs=PM_TOL)
    assert any("form p sets only the gain" in n for n in design.notes)
    # with no bandwidth asked: the fastest crossover with at least the margin asked and the
    # Ms rule (here the Ms rule stops it first: Ms 1.9 at 65 deg, the delay's gain margin)
    fastest = tune_for(plant, form="p", phase_margin_deg=60.0)
    assert fastest.phase_margin_deg >= 60.0 - PM_TOL
    assert fastest.ms <= ms_limit(60.0)
    assert "robustness" in fastest.notes[0]
    loose = tune_for(plant, form="p", phase_margin_deg=30.0)  # Ms limit 2.3 for 30 deg
    assert loose.crossover_rad_s > fastest.crossover_rad_s
    # the unstable pendulum cannot be held by P alone
    with pytest.raises(InfeasibleDesignError) as err:
        tune_for("pendulum", form="p")
    assert err.value.limit == "phase"


# --- the limits ------------------------------------------------------------------------------


def test_an_unstable_pole_needs_a_faster_crossover():
    with pytest.raises(InfeasibleDesignError, match="unstable pole") as err:
        tune_for("pendulum", bandwidth_rad_s=3.0)
    e = err.value
    assert e.limit == "unstable pole" and e.max_bandwidth_rad_s is None
    assert e.min_bandwidth_rad_s is not None and 5.6 < e.min_bandwidth_rad_s < 15.0
    assert "smallest feasible crossover" in str(e)
    check_meets(tune_for("pendulum", bandwidth_rad_s=e.min_bandwidth_rad_s * 1.01),
                e.min_bandwidth_rad_s * 1.01, 60.0)  # fmt: skip


def test_the_delay_stops_a_fast_crossover_and_names_the_largest_feasible():
    plant = FOPDT(1.0, 1.0, 1.0)
    with pytest.raises(InfeasibleDesignError, match="delay") as err:
        tune_for(plant, bandwidth_rad_s=5.0)
    top = err.value.max_bandwidth_rad_s
    assert err.value.limit == "delay" and top is not None and 1.0 < top < 5.0
    assert f"{top:.4g} rad/s" in str(err.value)
    check_meets(tune_for(plant, bandwidth_rad_s=top), top, 60.0)
    with pytest.raises(InfeasibleDesignError):
        tune_for(plant, bandwidth_rad_s=top * 1.1)


def test_the_sample_rate_stops_a_crossover_near_nyquist():
    with pytest.raises(InfeasibleDesignError, match="Nyquist") as err:
        tune_for("dc_motor", bandwidth_rad_s=400.0, form="pi")
    assert err.value.limit == "sample rate"
    # a model given a rate: the same limit; without one, none
    plant = FOPDT(1.0, 0.1, 0.0)
    with pytest.raises(InfeasibleDesignError) as err2:
        tune_for(plant, bandwidth_rad_s=100.0, rate_hz=100.0)
    assert err2.value.limit == "sample rate"
    assert tune_for(plant, bandwidth_rad_s=100.0).crossover_rad_s == pytest.approx(100, rel=0.05)
    # with no bandwidth asked, a lag without delay crosses over at the sample-rate limit
    top = tune_for(plant, rate_hz=100.0)
    assert top.requested_crossover_rad_s == pytest.approx(0.1 * math.pi * 100.0)
    assert "(sample rate:" in top.notes[0]
    # the derivative filter is clipped to a quarter of the rate
    d = tune_for(plant, bandwidth_rad_s=30.0, rate_hz=100.0)
    assert d.d_cutoff_hz == pytest.approx(25.0)


def test_the_actuator_stops_a_crossover_whose_step_saturates():
    with pytest.raises(InfeasibleDesignError, match="output limits") as err:
        tune_for("dc_motor", bandwidth_rad_s=250.0, form="pi")
    e = err.value
    assert e.limit == "actuator"
    assert e.max_bandwidth_rad_s is not None and 100.0 < e.max_bandwidth_rad_s < 250.0
    # the largest feasible one keeps the command for the rig's step inside the limits
    spec = plant_loop("dc_motor")
    design = tune_for(spec, bandwidth_rad_s=e.max_bandwidth_rad_s, form="pi")
    assert design.kp * spec.step_size <= spec.output_limits[1]
    # a smaller step is allowed faster
    assert tune_for(spec, bandwidth_rad_s=250.0, form="pi", step=5.0).kp > 0


def test_the_error_survives_pickling_with_its_figures():
    with pytest.raises(InfeasibleDesignError) as err:
        tune_for(FOPDT(1.0, 1.0, 1.0), bandwidth_rad_s=5.0)
    back = pickle.loads(pickle.dumps(err.value))
    assert isinstance(back, ValueError) and str(back) == str(err.value)
    assert (back.limit, back.max_bandwidth_rad_s) == ("delay", err.value.max_bandwidth_rad_s)


def test_no_limit_means_a_bandwidth_must_be_given():
    with pytest.raises(ValueError, match="nothing in the model limits"):
        tune_for(FOPDT(1.0, 1.0, 0.0))


def test_every_limit_named_is_documented():
    assert {"delay", "unstable pole", "actuator", "sample rate", "phase"} <= set(LIMITS)


# --- the design --------------------------------------------------------------------------------


def test_the_design_pastes_into_a_pid_and_into_json():
    design = tune_for("altitude", bandwidth_rad_s=3.0)
    kw = design.pid_kwargs()
    assert kw["output_limits"] == plant_loop("altitude").output_limits
    assert kw["feedforward"] == pytest.approx(plant_loop("altitude").u0)
    pid = PID(**kw)
    assert pid.tunings == pytest.approx((design.kp, design.ki, design.kd))
    text = str(design)
    assert text.startswith("PID(kp=")
    pasted = eval(text, {"PID": PID})  # the line a user pastes
    assert pasted.tunings == pytest.approx(pid.tunings, rel=1e-5)
    assert pasted.derivative_cutoff_hz == pytest.approx(design.d_cutoff_hz, rel=1e-5)
    assert pasted.output_limits == pid.output_limits
    data = json.loads(json.dumps(design.to_dict(), allow_nan=False))
    assert data["kp"] == design.kp and data["pid_kwargs"]["kd"] == design.kd
    assert tune_for("dc_motor", bandwidth_rad_s=100.0, form="pi").to_dict()["d_cutoff_hz"] is None


def test_a_reverse_acting_loop_is_designed_on_the_negated_model():
    # a process whose output falls as the command rises, in a loop that negates the signals
    # (the rigs' loops do it for a reverse-acting loop): the gains are positive and hold it
    spec = model_loop(Model((-2.0,), (0.05, 1.0), 0.002), rate_hz=1000.0)
    spec.reverse = True
    design = tune_for(spec, bandwidth_rad_s=60.0, form="pi")
    assert design.kp > 0 and design.ki > 0
    assert design.model is not None and design.model.num[0] > 0
    check_meets(design, 60.0, 60.0)
    run = run_pid(spec, design.gains(), duration=0.5)
    assert run.output(spec.measurement)[-1] == pytest.approx(spec.step_size, rel=0.02)
    # the same model given alone: the same gains, for a reverse-acting PID
    alone = tune_for(spec.model, bandwidth_rad_s=60.0, form="pi", output_limits=(-5.0, 1.0))
    assert alone.direction == "reverse" and alone.pid_kwargs()["direction"] == "reverse"
    assert (alone.kp, alone.ki) == pytest.approx((design.kp, design.ki), rel=1e-9)
    assert alone.output_limits == (-5.0, 1.0)  # the actuator's, as given
    assert str(alone).endswith('output_limits=(-5.0, 1.0), direction="reverse")')
    assert design.direction == "direct"  # the rig's loop negates the signals itself
    if "direction" in inspect.signature(PID).parameters:  # the PID's reverse action
        direct = model_loop(spec.model, rate_hz=1000.0)
        run = run_pid(direct, alone.gains(), duration=0.5, direction="reverse")
        assert run.output(direct.measurement)[-1] == pytest.approx(direct.step_size, rel=0.02)


def test_a_reverse_acting_model_s_actuator_limit_is_in_the_actuator_s_frame():
    # a positive step of a negative-gain process needs a negative command
    with pytest.raises(InfeasibleDesignError, match=r"span \[-") as err:
        tune_for(FOPDT(-2.0, 1.0, 0.1), bandwidth_rad_s=3.0, output_limits=(0.0, 10.0))
    assert err.value.limit == "actuator" and "output limits (0, 10)" in str(err.value)


# --- arguments ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"bandwidth_rad_s": 0.0}, ValueError, "bandwidth_rad_s"),
        ({"bandwidth_rad_s": -1.0}, ValueError, "bandwidth_rad_s"),
        ({"bandwidth_rad_s": math.inf}, ValueError, "bandwidth_rad_s"),
        ({"bandwidth_rad_s": math.nan}, ValueError, "bandwidth_rad_s"),
        ({"bandwidth_rad_s": "3"}, TypeError, "bandwidth_rad_s"),
        ({"bandwidth_rad_s": True}, TypeError, "bandwidth_rad_s"),
        ({"phase_margin_deg": 0.0}, ValueError, "phase_margin_deg"),
        ({"phase_margin_deg": 90.0}, ValueError, "phase_margin_deg"),
        ({"phase_margin_deg": -10.0}, ValueError, "phase_margin_deg"),
        ({"phase_margin_deg": math.nan}, ValueError, "phase_margin_deg"),
        ({"phase_margin_deg": None}, TypeError, "phase_margin_deg"),
        ({"form": "PID"}, ValueError, "form"),
        ({"form": "pidf"}, ValueError, "form"),
        ({"form": 1}, ValueError, "form"),
        ({"rate_hz": 0.0}, ValueError, "rate_hz"),
        ({"rate_hz": math.inf}, ValueError, "rate_hz"),
        ({"output_limits": (1.0, -1.0)}, ValueError, "output_limits"),
        ({"output_limits": "wide"}, TypeError, "output_limits"),
        ({"step": 0.0}, ValueError, "step"),
        ({"step": math.nan}, ValueError, "step"),
    ],
)
def test_bad_arguments_are_refused_with_their_name(kwargs, error, match):
    args = {"bandwidth_rad_s": 2.0, **kwargs}
    with pytest.raises(error, match=match):
        tune_for(FOPDT(1.0, 1.0, 0.1), **args)


@pytest.mark.parametrize(
    ("model", "error", "match"),
    [
        (3.0, TypeError, "model must be"),
        (None, TypeError, "model must be"),
        ("no_such_rig", ValueError, "unknown loop"),
        (control.tf([1.0], [1.0, 1.0], 0.01), ValueError, "continuous-time"),
        (control.ss([[-1.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]]), ValueError, "single-input"),
        (Model((1.0,), (1.0, math.inf)), ValueError, "finite"),
    ],
)
def test_bad_models_are_refused(model, error, match):
    with pytest.raises(error, match=match):
        tune_for(model, bandwidth_rad_s=1.0)


def test_the_docstring_examples_run():
    import doctest

    from robustpid.tuning import tunefor

    result = doctest.testmod(tunefor, verbose=False)
    assert result.attempted >= 4 and result.failed == 0


def test_forms_are_the_documented_ones():
    assert FORMS == ("p", "pi", "pd", "pid")


# --- the figures of the tuning guide ---------------------------------------------------------

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guides" / "tuning.md"


def _guide_section() -> str:
    text = GUIDE.read_text()
    return text[text.index("## Placing the crossover: tune_for") :]


def test_the_guides_table_is_what_tune_for_gives():
    rows = re.findall(
        r"^\| (\w+) \| ([\d.]+) rad/s \| ([\d.]+) \| ([\w ]+) \|$", _guide_section(), re.M
    )
    assert {r[0] for r in rows} == set(LOOPS)
    for name, wc, ms, stop in rows:
        design = tune_for(name)
        assert f"{design.crossover_rad_s:.3g}" == wc
        assert f"{design.ms:.2f}" == ms
        assert design.notes[0].startswith(
            f"crossover chosen: the fastest that meets every limit ({stop}:"
        )


def test_the_guides_other_figures_are_what_tune_for_gives():
    section = " ".join(_guide_section().split())
    plant = FOPDT(gain=2.0, time_constant=1.0, delay=0.1)
    design = tune_for(plant, bandwidth_rad_s=3.0, phase_margin_deg=60)
    assert f"print(design) # {design} " in section
    with pytest.raises(InfeasibleDesignError) as err:
        tune_for("pendulum", bandwidth_rad_s=3.0)
    low = err.value.min_bandwidth_rad_s
    assert low is not None and f"needs at least {low:.2g} rad/s" in section
    with pytest.raises(InfeasibleDesignError, match=re.escape("Ms would be 157 at 19.7 rad/s")):
        tune_for(plant, bandwidth_rad_s=19.7)
    assert "at 19.7 rad/s would have Ms 157" in section
