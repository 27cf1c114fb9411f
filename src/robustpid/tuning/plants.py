"""The named plants tuned by documented methods: :func:`tune_plant`.

========== ======== ======= ==================================================================
plant      loop     method  what it does
========== ======== ======= ==================================================================
pendulum   angle    model   pole placement on ``I s^2 = m g l theta + tau`` (PD poles 15 rad/s,
                            0.7; ``ki = kp wn / 10``): the benchmark's gains. Relay, step and
                            manual are refused: the plant is open-loop unstable (it falls
                            between two relay switches, or during a bump test; under P alone
                            it is an undamped oscillator that the motor lag destabilises).
altitude   height   model   pole placement on ``m s^2 + c s`` (4 rad/s, 0.8), hover thrust as
                            feed-forward, the vertical speed as the derivative.
altitude   height   step    bump test of the thrust about hover; FOPDT fit of the *vertical
                            speed* (``K = 1/c``, ``T = m/c``, ``L`` the motor lag); the same
                            pole placement on the identified ``m = T/K``, ``c = 1/K``.
altitude   height   relay   relay on the height about hover (5 % of hover thrust, hysteresis
                            3 noise std), Tyreus–Luyben PID (``rule``).
altitude   height   manual  the guided four steps on the simulation.
dc_motor   speed    step    bump test of the voltage; FOPDT fit of the output speed; SIMC PI
                            (``tau_c = T/2``; the dead time is a fraction of a sample).
dc_motor   speed    model   SIMC on the linearised speed model.
dc_motor   speed    relay   refused: the speed loop has no phase crossover of its own (a lag
                            without dead time), so the relay's cycle is two samples long, set
                            by the sampling, and says nothing about the motor.
dc_motor   speed    manual  refused: under P alone the speed loop does not overshoot until
                            ``kp`` nears the sampling limit (measured: Ms 4.2, step 4 not met).
dc_motor   position step    bump test of the voltage; IPDT fit of the output angle (the
                            mechanical lag as dead time); AMIGO PID.
dc_motor   position model   AMIGO PID on the linearised model as an IPDT (``K`` the speed
                            gain, ``L`` its time constant plus half a sample).
dc_motor   position relay   relay on the output *position* (+-2 V, hysteresis 3 encoder
                            counts), Tyreus–Luyben PID (``rule``).
dc_motor   position manual  the guided four steps on the position loop.
========== ======== ======= ==================================================================

The DC motor's default loop is the speed loop for ``model`` and ``step`` and the position loop
for ``relay`` and ``manual`` (the only one they can tune): :func:`default_loop`.

The relay's default rule here is the Tyreus–Luyben *PID*, not the library's default of
:meth:`~robustpid.tuning.relay.RelayResult.gains` (AMIGO's PI rule when the gain ratio is
known, else the Tyreus–Luyben PI rule; both PI rules for self-regulating processes): both loops
the relay tunes here are integrating with a lag (the height is nearly a double integrator), and
a PI rule gives them no phase lead. Measured on them (``tests/test_tuning.py``): the
Tyreus–Luyben PID gives Ms 1.43 (height) and 1.08 (position); AMIGO PI (kappa = 0) leaves the
height loop unstable and gives the position loop Ms 1.60; the Tyreus–Luyben PI rule gives 9.6
and 1.56.

Each result carries a :class:`~robustpid.tuning.report.RobustnessReport` on the plant's
linearised model (actuator lag and half a controller period of dead time included).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from robustpid._validate import choice, integer
from robustpid.sim.rigs import ALTITUDE, DC_MOTOR, PENDULUM, RIGS
from robustpid.tuning.identify import fit_fopdt, fit_ipdt
from robustpid.tuning.loops import LoopSpec, plant_loop, step_test
from robustpid.tuning.manual import GuidedResult, guided_tuning
from robustpid.tuning.models import FOPDT, IPDT, PIDGains
from robustpid.tuning.relay import RelayResult, relay_experiment
from robustpid.tuning.report import RobustnessReport, robustness_report
from robustpid.tuning.rules import (
    ULTIMATE_RULES,
    amigo,
    pole_placement_double_integrator,
    pole_placement_unstable_second_order,
    simc,
)

__all__ = [
    "LOOPS",
    "METHODS",
    "PLANTS",
    "RELAY_RULE",
    "ExperimentFailedError",
    "TuningResult",
    "UnsafeExperimentError",
    "check_experiment",
    "default_loop",
    "describe_loop",
    "tune_plant",
]

#: The plants tuned: the rigs of :data:`robustpid.sim.rigs.RIGS` that offer a loop.
PLANTS: tuple[str, ...] = tuple(name for name, rig in RIGS.items() if rig.loops)
METHODS = ("model", "relay", "step", "manual")
#: The loops of each plant; the first is the default (see :func:`default_loop`).
LOOPS: dict[str, tuple[str, ...]] = {name: RIGS[name].loop_names for name in PLANTS}
#: The relay's rule when none is given (see the module docstring for why not the library's).
RELAY_RULE = "tyreus_luyben"
#: The largest seed (numpy's seeds are any int >= 0; the CLI keeps to 32 bits).
MAX_SEED = 2**32 - 1

# the methods a loop cannot take, and why (checked before any experiment)
_REFUSED = {
    ("dc_motor", "speed", "relay"): (
        "the speed loop is a lag without dead time, with no phase crossover of its own: the "
        f"relay's cycle is two samples long, set by the {DC_MOTOR.control_hz / 1000:g} kHz "
        "sampling, and its Ku and Pu say nothing about the motor; use --method step or model, "
        "or --loop position"
    ),
    ("dc_motor", "speed", "manual"): (
        "under P alone the speed loop does not overshoot until kp nears the sampling limit, so "
        "the four-step procedure ends near instability (measured: Ms 4.2, its step 4 not met); "
        "use --method step or model, or --loop position"
    ),
}


class UnsafeExperimentError(ValueError):
    """The experiment would endanger the plant (or cannot work on it); the message says why."""


class ExperimentFailedError(RuntimeError):
    """The experiment ran and gave nothing to tune from (e.g. no relay limit cycle)."""


def default_loop(name: str, method: str) -> str:
    """The loop :func:`tune_plant` tunes when none is given.

    The plant's only loop; for the DC motor the speed loop, except for ``relay`` and
    ``manual``, which can tune only the position loop.
    """
    choice("name", name, PLANTS)
    choice("method", method, METHODS)
    loops = LOOPS[name]
    usable = [lp for lp in loops if (name, lp, method) not in _REFUSED]
    return usable[0] if usable else loops[0]


def describe_loop(name: str, loop: str) -> str:
    """``"output speed [rad/s] -> voltage [V]"``: what the loop regulates and drives."""
    choice("name", name, PLANTS)
    choice("loop", loop, LOOPS[name])
    return RIGS[name].loop(loop).signals


@dataclass
class TuningResult:
    """Gains for a named plant, how they were found, and the robustness report.

    Attributes
    ----------
    plant : str
        The named plant tuned.
    method : str
        How the gains were found (``"model"``, ``"step"``, ``"relay"``, ``"manual"``).
    loop : str
        The loop tuned (``"angle"``, ``"height"``, ``"speed"``, ``"position"``).
    gains : PIDGains
        The gains.
    report : RobustnessReport
        Margins and step figures of the gains on the loop's linear model.
    details : dict
        What the experiment found (fitted model, relay figures, warnings), for the report.
    guided : GuidedResult or None
        The guided procedure's trials (``method="manual"``), else ``None``.
    """

    plant: str
    method: str
    loop: str
    gains: PIDGains
    report: RobustnessReport
    details: dict[str, Any] = field(default_factory=dict)
    guided: GuidedResult | None = None

    @property
    def problems(self) -> list[str]:
        """What makes the result a failure (empty: none).

        The closed loop on the linearised model is unstable; or the guided procedure's final
        criterion (stable, offset removed) is not met. A warning in :attr:`details` (e.g. a
        relay cycle off the ultimate point) is not a failure.
        """
        out = []
        if not self.report.stable:
            out.append("the closed loop on the linearised model is UNSTABLE")
        g = self.guided
        if g is not None and not g.criteria_met:
            offset = g.chosen[4].metrics["offset"]
            out.append(
                "the guided procedure's step-4 criterion is NOT MET "
                + (
                    "(its last trial did not settle)"
                    if not g.stable
                    else f"(offset {100 * offset:.2f} % > {100 * g.offset_tolerance:g} %)"
                )
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (``None`` with a reason where a figure does not exist)."""
        return {
            "plant": self.plant,
            "method": self.method,
            "loop": self.loop,
            "gains": self.gains.to_dict(),
            "report": self.report.to_dict(),
            "details": self.details,
        }

    def format(self) -> str:
        """Text for a terminal."""
        head = f"{self.plant} ({self.loop} loop), method {self.method}"
        extra = [f"  {k}: {v}" for k, v in self.details.items() if not isinstance(v, dict)]
        return "\n".join([head, *extra, self.report.format()])


def _report(spec: LoopSpec, gains: PIDGains) -> RobustnessReport:
    assert spec.model is not None
    return robustness_report(
        spec.model,
        gains,
        derivative_cutoff_hz=spec.derivative_cutoff_hz,
        sample_time=1.0 / spec.rate_hz,
        step_size=spec.step_size,
        load_size=spec.load_size,
    )


def _relay_details(res: RelayResult | None, status: str) -> dict[str, Any]:
    if res is None:
        raise ExperimentFailedError(
            f"the relay experiment stopped without a limit cycle ({status})"
        )
    out: dict[str, Any] = {"relay": res.to_dict(), "ku": res.ku, "pu_s": res.pu}
    if not res.reliable:
        out["warning"] = (
            f"eps/a = {res.hysteresis_ratio:.2f} > 0.1: the cycle is not at the ultimate point, "
            "so ku and pu are not Ku and Pu (the gains are still those of the rule on this cycle)"
        )
    return out


_RULE_NAMES = {
    "amigo": "AMIGO PI (kappa = 0: an integrating loop)",
    "tyreus_luyben": "Tyreus-Luyben PID",
    "tyreus_luyben_pi": "Tyreus-Luyben PI",
    "ziegler_nichols": "Ziegler-Nichols PID",
    "ziegler_nichols_pi": "Ziegler-Nichols PI",
}


def _relay_gains(spec: LoopSpec, res: RelayResult, rule: str) -> PIDGains:
    # every loop the relay tunes here is integrating: its gain ratio kappa is 0
    assert spec.model is not None and spec.model.integrating
    return res.gains(rule, process_gain=math.inf)


def tune_plant(
    name: str,
    method: str = "model",
    *,
    seed: int = 0,
    loop: str | None = None,
    rule: str | None = None,
) -> TuningResult:
    """Tune the named plant's loop by ``method`` (see the module docstring's table).

    Parameters
    ----------
    name : {"pendulum", "altitude", "dc_motor"}
        The plant.
    method : {"model", "relay", "step", "manual"}
        How.
    seed : int
        Noise seed of the simulated experiments, 0 to 2**32 - 1 (``model`` runs none).
    loop : str or None
        One of ``LOOPS[name]``; ``None``: :func:`default_loop`.
    rule : str or None
        The relay's rule, one of :data:`~robustpid.tuning.rules.ULTIMATE_RULES` (``None``:
        :data:`RELAY_RULE`); only with ``method="relay"``.

    Raises
    ------
    ValueError
        For an unknown name, method, loop or rule, a rule without the relay, or a bad seed.
    UnsafeExperimentError
        For an experiment the loop cannot take (any but ``"model"`` on the pendulum; the relay
        and the guided procedure on the DC motor's speed loop), before any experiment.
    ExperimentFailedError
        When the relay found no limit cycle.
    """
    choice("name", name, PLANTS)
    choice("method", method, METHODS)
    seed = integer("seed", seed, minimum=0, maximum=MAX_SEED)
    loop = default_loop(name, method) if loop is None else choice("loop", loop, LOOPS[name])
    if rule is not None:
        choice("rule", rule, ULTIMATE_RULES)
        if method != "relay":
            raise ValueError(f"rule is the relay's (method 'relay'), not for method {method!r}")
    check_experiment(name, method, loop)
    relay_rule = RELAY_RULE if rule is None else rule
    if name == "pendulum":
        return _pendulum(method)
    if name == "altitude":
        return _altitude(method, seed, relay_rule)
    if loop == "speed":
        return _dc_motor_speed(method, seed)
    return _dc_motor_position(method, seed, relay_rule)


def check_experiment(name: str, method: str, loop: str | None = None) -> None:
    """Refuse, before any work, an experiment the loop cannot take (see the module docstring).

    Raises
    ------
    UnsafeExperimentError
        With the reason: relay, step or manual on the pendulum; relay or manual on the DC
        motor's speed loop.
    ValueError
        For an unknown name, method or loop.
    """
    choice("name", name, PLANTS)
    choice("method", method, METHODS)
    loop = default_loop(name, method) if loop is None else choice("loop", loop, LOOPS[name])
    if name == "pendulum" and method != "model":
        p = PENDULUM.params
        pole = math.sqrt(p.gravity / p.length)  # [rad/s] the open-loop unstable pole
        why = {
            "relay": "a relay cannot hold an unstable plant: the pendulum falls between two "
            f"switches (open-loop pole at +{pole:.1f} rad/s, doubling time "
            f"{math.log(2) / pole:.2f} s)",
            "step": "an open-loop bump test of an unstable plant is a fall",
            "manual": "under P alone the pendulum is an undamped oscillator that the motor lag "
            "destabilises: the four-step procedure needs a P-stable plant",
        }[method]
        raise UnsafeExperimentError(f"pendulum: {why}; use --method model (pole placement)")
    refused = _REFUSED.get((name, loop, method))
    if refused is not None:
        raise UnsafeExperimentError(f"{name} {loop} loop, method {method}: {refused}")


def _pendulum(method: str) -> TuningResult:
    assert method == "model"
    spec = plant_loop("pendulum")
    rig = PENDULUM
    d = rig.design  # the rig's design, as its benchmark applies it (PendulumRig.pid_gains)
    gains = pole_placement_unstable_second_order(
        rig.params.inertia, rig.stiffness, d.wn, d.zeta, d.integral_factor
    )
    return TuningResult(
        "pendulum", "model", "angle", gains, _report(spec, gains),
        {"rule": f"pole placement, PD poles at {d.wn:g} rad/s, zeta {d.zeta:g}, "
                 f"ki = kp wn / {d.integral_factor:g}"},
    )  # fmt: skip


def _altitude(method: str, seed: int, rule: str) -> TuningResult:
    spec = plant_loop("altitude")
    p = ALTITUDE.params
    d = ALTITUDE.design  # the rig's design, as its benchmark applies it (AltitudeRig.pid_gains)
    details: dict[str, Any] = {}
    guided = None
    if method == "model":
        gains = pole_placement_double_integrator(p.mass, d.wn, d.zeta, d.integral_factor)
        details["rule"] = (
            f"pole placement on m s^2, {d.wn:g} rad/s, zeta {d.zeta:g}, "
            f"ki = kp wn / {d.integral_factor:g}"
        )
    elif method == "step":
        speed = LoopSpec(**{**spec.__dict__, "measurement": "vz", "y0": 0.0, "sensors": None})
        data = step_test(speed, duration=15.0, seed=seed)
        fit = fit_fopdt(data.t, data.u, data.y)
        m = fit.model
        assert isinstance(m, FOPDT)
        mass, drag = m.time_constant / m.gain, 1.0 / m.gain
        gains = pole_placement_double_integrator(mass, d.wn, d.zeta, d.integral_factor)
        details.update(
            fopdt_vz={"K": m.gain, "T_s": m.time_constant, "L_s": m.delay},
            identified_mass_kg=mass,
            identified_drag_kg_s=drag,
            rule=(
                f"FOPDT of the vertical speed -> m = T/K; pole placement {d.wn:g} rad/s, "
                f"zeta {d.zeta:g}"
            ),
        )
    elif method == "relay":
        ex = relay_experiment(spec, max_time=60.0, seed=seed, tolerance=0.05)
        details.update(_relay_details(ex.result, ex.tuner.status))
        assert ex.result is not None
        gains = _relay_gains(spec, ex.result, rule)
        details["rule"] = f"relay on the height, {_RULE_NAMES[rule]}"
    else:
        res = guided_tuning(spec, kp_start=p.mass, seed=seed)
        gains, guided = res.gains, res
        details["log"] = "; ".join(res.log)
        details["criteria_met"] = res.criteria_met
    return TuningResult("altitude", method, "height", gains, _report(spec, gains), details, guided)


def _dc_motor_speed(method: str, seed: int) -> TuningResult:
    details: dict[str, Any] = {}
    spec = plant_loop("dc_motor")
    if method == "step":
        data = step_test(spec, duration=0.3, seed=seed)
        fit = fit_fopdt(data.t, data.u, data.y)
        assert isinstance(fit.model, FOPDT)
        m = fit.model
    else:
        assert spec.model is not None
        model = spec.model
        m = FOPDT(model.static_gain, model.den[0] / model.den[1], 0.0)
    # the zero-order hold adds half a sample of dead time to what the fit sees
    m = FOPDT(m.gain, m.time_constant, m.delay + 0.5 / spec.rate_hz)
    gains = simc(m, tau_c=0.5 * m.time_constant)
    details.update(
        fopdt_speed={"K": m.gain, "T_s": m.time_constant, "L_s": m.delay},
        rule="SIMC PI, tau_c = T/2",
    )
    return TuningResult("dc_motor", method, "speed", gains, _report(spec, gains), details)


#: The position bump test's length [s]: at the 1 V bump the output turns about 0.64 rad,
#: inside the loop's 1 rad safe deviation.
_POSITION_BUMP_S = 0.2


def _dc_motor_position(method: str, seed: int, rule: str) -> TuningResult:
    details: dict[str, Any] = {}
    guided = None
    spec = plant_loop("dc_motor_position")
    if method in ("step", "model"):
        if method == "step":
            data = step_test(spec, duration=_POSITION_BUMP_S, seed=seed)
            fit = fit_ipdt(data.t, data.u, data.y)
            assert isinstance(fit.model, IPDT)
            m = fit.model
            what = "IPDT fit of the angle's bump test"
        else:
            assert spec.model is not None
            num, den = spec.model.num, spec.model.den  # K / (s (T s + 1)), as K/T / (s^2 + s/T)
            # the mechanical lag T taken as dead time (it is short beside the integrator)
            m = IPDT(num[-1] / den[1], den[0] / den[1])
            what = "the linearised model as an IPDT (the lag T as dead time)"
        # the zero-order hold adds half a sample of dead time to what the fit sees
        m = IPDT(m.gain, m.delay + 0.5 / spec.rate_hz)
        gains = amigo(m, derivative=True)
        details.update(
            ipdt_position={"K": m.gain, "L_s": m.delay},
            rule=f"{what}; AMIGO PID",
        )
    elif method == "relay":
        ex = relay_experiment(spec, max_time=3.0, seed=seed)
        details.update(_relay_details(ex.result, ex.tuner.status))
        assert ex.result is not None
        gains = _relay_gains(spec, ex.result, rule)
        details["rule"] = f"relay on the position, {_RULE_NAMES[rule]}"
    else:
        res = guided_tuning(spec, seed=seed)
        gains, guided = res.gains, res
        details["log"] = "; ".join(res.log)
        details["criteria_met"] = res.criteria_met
    return TuningResult("dc_motor", method, "position", gains, _report(spec, gains), details,
                        guided)  # fmt: skip
