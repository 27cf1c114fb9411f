"""The named plants tuned by documented methods: :func:`tune_plant`.

========== ======= ===========================================================================
plant      method  what it does
========== ======= ===========================================================================
pendulum   model   pole placement on ``I s^2 = m g l theta + tau`` (PD poles 15 rad/s, 0.7;
                   ``ki = kp wn / 10``): the benchmark's gains. Relay, step and manual are
                   refused: the plant is open-loop unstable (it falls between two relay
                   switches, or during a bump test; under P alone it is an undamped
                   oscillator that the motor lag destabilises).
altitude   model   pole placement on ``m s^2 + c s`` (4 rad/s, 0.8), hover thrust as
                   feed-forward, the vertical speed as the derivative.
altitude   step    bump test of the thrust about hover; FOPDT fit of the *vertical speed*
                   (``K = 1/c``, ``T = m/c``, ``L`` the motor lag); the same pole placement on
                   the identified ``m = T/K``, ``c = 1/K``.
altitude   relay   relay on the height about hover (5 % of hover thrust, hysteresis 3 noise
                   std), Tyreus–Luyben PID.
altitude   manual  the guided four steps on the simulation.
dc_motor   step    bump test of the voltage; FOPDT fit of the output speed; SIMC PI for the
                   speed loop (``tau_c = T/2``; the dead time is a fraction of a sample).
dc_motor   model   SIMC on the linearised speed model.
dc_motor   relay   relay on the output *position* (+-2 V, hysteresis 3 encoder counts),
                   Tyreus–Luyben PID for the position loop.
dc_motor   manual  the guided four steps on the position loop.
========== ======= ===========================================================================

Each result carries a :class:`~robustpid.tuning.report.RobustnessReport` on the plant's
linearised model (actuator lag and half a controller period of dead time included).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from robustpid.tuning.identify import fit_fopdt
from robustpid.tuning.loops import LoopSpec, plant_loop, step_test
from robustpid.tuning.manual import GuidedResult, guided_tuning
from robustpid.tuning.models import FOPDT, PIDGains
from robustpid.tuning.relay import RelayResult, relay_experiment
from robustpid.tuning.report import RobustnessReport, robustness_report
from robustpid.tuning.rules import (
    pole_placement_double_integrator,
    pole_placement_unstable_second_order,
    simc,
)

__all__ = ["METHODS", "PLANTS", "TuningResult", "UnsafeExperimentError", "tune_plant"]

PLANTS = ("pendulum", "altitude", "dc_motor")
METHODS = ("model", "relay", "step", "manual")


class UnsafeExperimentError(ValueError):
    """The experiment would endanger the plant (or cannot work on it); the message says why."""


@dataclass
class TuningResult:
    """Gains for a named plant, how they were found, and the robustness report."""

    plant: str
    method: str
    loop: str
    gains: PIDGains
    report: RobustnessReport
    details: dict[str, Any] = field(default_factory=dict)
    guided: GuidedResult | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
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
        raise UnsafeExperimentError(
            f"the relay experiment stopped without a limit cycle ({status})"
        )
    out: dict[str, Any] = {"relay": res.to_dict(), "ku": res.ku, "pu_s": res.pu}
    if not res.reliable:
        out["warning"] = (
            f"eps/a = {res.hysteresis_ratio:.2f} > 0.1: the cycle is not at the ultimate point, "
            "so ku and pu are not Ku and Pu (the gains are still those of the rule on this cycle)"
        )
    return out


def tune_plant(name: str, method: str = "model", *, seed: int = 0) -> TuningResult:
    """Tune the named plant's loop by ``method`` (see the module docstring's table).

    Parameters
    ----------
    name : {"pendulum", "altitude", "dc_motor"}
        The plant.
    method : {"model", "relay", "step", "manual"}
        How.
    seed : int
        Noise seed of the simulated experiments.

    Raises
    ------
    UnsafeExperimentError
        For an experiment the plant cannot take (any but ``"model"`` on the pendulum).
    """
    if name not in PLANTS:
        raise ValueError(f"unknown plant {name!r}; choose from {PLANTS}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {METHODS}")
    if name == "pendulum":
        return _pendulum(method)
    if name == "altitude":
        return _altitude(method, seed)
    return _dc_motor(method, seed)


def _pendulum(method: str) -> TuningResult:
    from robustpid.bench.pendulum import RIG

    if method != "model":
        why = {
            "relay": "a relay cannot hold an unstable plant: the pendulum falls between two "
            "switches (open-loop pole at +5.7 rad/s, doubling time 0.12 s)",
            "step": "an open-loop bump test of an unstable plant is a fall",
            "manual": "under P alone the pendulum is an undamped oscillator that the motor lag "
            "destabilises: the four-step procedure needs a P-stable plant",
        }[method]
        raise UnsafeExperimentError(f"pendulum: {why}; use --method model (pole placement)")
    spec = plant_loop("pendulum")
    p = RIG.params
    gains = pole_placement_unstable_second_order(p.inertia, p.mass * p.gravity * p.length)
    return TuningResult(
        "pendulum", "model", "angle", gains, _report(spec, gains),
        {"rule": "pole placement, PD poles at 15 rad/s, zeta 0.7, ki = kp wn / 10"},
    )  # fmt: skip


def _altitude(method: str, seed: int) -> TuningResult:
    from robustpid.plants import Altitude

    spec = plant_loop("altitude")
    p = Altitude().params
    details: dict[str, Any] = {}
    guided = None
    if method == "model":
        gains = pole_placement_double_integrator(p.mass, 4.0, 0.8, drag=0.0)
        details["rule"] = "pole placement on m s^2, 4 rad/s, zeta 0.8, ki = kp wn / 10"
    elif method == "step":
        speed = LoopSpec(**{**spec.__dict__, "measurement": "vz", "y0": 0.0, "sensors": None})
        data = step_test(speed, duration=15.0, seed=seed)
        fit = fit_fopdt(data.t, data.u, data.y)
        m = fit.model
        assert isinstance(m, FOPDT)
        mass, drag = m.time_constant / m.gain, 1.0 / m.gain
        gains = pole_placement_double_integrator(mass, 4.0, 0.8, drag=0.0)
        details.update(
            fopdt_vz={"K": m.gain, "T_s": m.time_constant, "L_s": m.delay},
            identified_mass_kg=mass,
            identified_drag_kg_s=drag,
            rule="FOPDT of the vertical speed -> m = T/K; pole placement 4 rad/s, zeta 0.8",
        )
    elif method == "relay":
        ex = relay_experiment(spec, max_time=60.0, seed=seed, tolerance=0.05)
        details.update(_relay_details(ex.result, ex.tuner.status))
        assert ex.result is not None
        gains = ex.result.gains("tyreus_luyben")
        details["rule"] = "relay on the height, Tyreus-Luyben PID"
    else:
        res = guided_tuning(spec, kp_start=p.mass, seed=seed)
        gains, guided = res.gains, res
        details["log"] = "; ".join(res.log)
    return TuningResult("altitude", method, "height", gains, _report(spec, gains), details, guided)


def _dc_motor(method: str, seed: int) -> TuningResult:
    details: dict[str, Any] = {}
    guided = None
    if method in ("step", "model"):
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
    spec = plant_loop("dc_motor_position")
    if method == "relay":
        ex = relay_experiment(spec, max_time=3.0, seed=seed)
        details.update(_relay_details(ex.result, ex.tuner.status))
        assert ex.result is not None
        gains = ex.result.gains("tyreus_luyben")
        details["rule"] = "relay on the position, Tyreus-Luyben PID"
    else:
        res = guided_tuning(spec, seed=seed)
        gains, guided = res.gains, res
        details["log"] = "; ".join(res.log)
    return TuningResult("dc_motor", method, "position", gains, _report(spec, gains), details,
                        guided)  # fmt: skip
