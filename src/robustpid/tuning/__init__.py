"""Tuning without shaking the hardware apart: relay auto-tune, model-based rules, guided tuning.

Needs the ``analysis`` extra (numpy, scipy, python-control; scipy and python-control are
imported only by the functions that use them).

- :mod:`~robustpid.tuning.relay`: relay experiment with hysteresis and bounded amplitude,
  as a step function for a live loop (:class:`RelayTuner`) and a simulator controller
  (:class:`RelayLoop`, :func:`relay_experiment`);
- :mod:`~robustpid.tuning.identify`: FOPDT / IPDT fits of a bump test;
- :mod:`~robustpid.tuning.fromlog`: the plant identified from a loop's log, gains and reports;
- :mod:`~robustpid.tuning.rules`: AMIGO, SIMC, lambda, Tyreus–Luyben, Ziegler–Nichols
  (flagged aggressive), pole placement;
- :mod:`~robustpid.tuning.report`: margins, Ms, bandwidth, step and load responses;
- :mod:`~robustpid.tuning.manual`: the four-step guided procedure;
- :mod:`~robustpid.tuning.plants`: :func:`tune_plant` for the pendulum, altitude and DC motor;
- :mod:`~robustpid.tuning.tunefor`: :func:`tune_for`, gains that place the gain crossover and
  the phase margin.
"""

from typing import TYPE_CHECKING

from robustpid import _lazy

if TYPE_CHECKING:
    from robustpid.tuning.fromlog import (
        IdentifiedModel,
        LogTuning,
        identify_from_log,
        tune_from_log,
    )
    from robustpid.tuning.identify import Fit, fit_fopdt, fit_ipdt
    from robustpid.tuning.loops import (
        LinearPlant,
        LoopSpec,
        OpenLoopStep,
        linear_model,
        model_loop,
        plant_loop,
        run_pid,
        step_test,
    )
    from robustpid.tuning.manual import GuidedResult, guided_tuning, interactive_tuning
    from robustpid.tuning.models import FOPDT, IPDT, Model, PIDGains, ultimate_point
    from robustpid.tuning.plants import (
        ExperimentFailedError,
        TuningResult,
        UnsafeExperimentError,
        tune_plant,
    )
    from robustpid.tuning.relay import RelayLoop, RelayResult, RelayTuner, relay_experiment
    from robustpid.tuning.report import RobustnessReport, robustness_report
    from robustpid.tuning.rules import (
        PROMISED_MS,
        amigo,
        lambda_tuning,
        model_rule,
        pole_placement_double_integrator,
        pole_placement_unstable_second_order,
        simc,
        ultimate_rule,
    )
    from robustpid.tuning.tunefor import Design, InfeasibleDesignError, tune_for

# name -> submodule: the names are imported when first used, so that ``robustpid tune``'s
# parser (robustpid.tuning.command, standard library) does not load numpy for every command
_EXPORTS = {
    "IdentifiedModel": "fromlog",
    "LogTuning": "fromlog",
    "identify_from_log": "fromlog",
    "tune_from_log": "fromlog",
    "Fit": "identify",
    "fit_fopdt": "identify",
    "fit_ipdt": "identify",
    "LinearPlant": "loops",
    "LoopSpec": "loops",
    "OpenLoopStep": "loops",
    "linear_model": "loops",
    "model_loop": "loops",
    "plant_loop": "loops",
    "run_pid": "loops",
    "step_test": "loops",
    "GuidedResult": "manual",
    "guided_tuning": "manual",
    "interactive_tuning": "manual",
    "FOPDT": "models",
    "IPDT": "models",
    "Model": "models",
    "PIDGains": "models",
    "ultimate_point": "models",
    "ExperimentFailedError": "plants",
    "TuningResult": "plants",
    "UnsafeExperimentError": "plants",
    "tune_plant": "plants",
    "RelayLoop": "relay",
    "RelayResult": "relay",
    "RelayTuner": "relay",
    "relay_experiment": "relay",
    "RobustnessReport": "report",
    "robustness_report": "report",
    "PROMISED_MS": "rules",
    "amigo": "rules",
    "lambda_tuning": "rules",
    "model_rule": "rules",
    "pole_placement_double_integrator": "rules",
    "pole_placement_unstable_second_order": "rules",
    "simc": "rules",
    "ultimate_rule": "rules",
    "Design": "tunefor",
    "InfeasibleDesignError": "tunefor",
    "tune_for": "tunefor",
}


__getattr__, __dir__ = _lazy.exports(__name__, _EXPORTS, globals())


__all__ = [
    "FOPDT",
    "IPDT",
    "PROMISED_MS",
    "Design",
    "ExperimentFailedError",
    "Fit",
    "GuidedResult",
    "IdentifiedModel",
    "InfeasibleDesignError",
    "LinearPlant",
    "LogTuning",
    "LoopSpec",
    "Model",
    "OpenLoopStep",
    "PIDGains",
    "RelayLoop",
    "RelayResult",
    "RelayTuner",
    "RobustnessReport",
    "TuningResult",
    "UnsafeExperimentError",
    "amigo",
    "fit_fopdt",
    "fit_ipdt",
    "guided_tuning",
    "identify_from_log",
    "interactive_tuning",
    "lambda_tuning",
    "linear_model",
    "model_loop",
    "model_rule",
    "plant_loop",
    "pole_placement_double_integrator",
    "pole_placement_unstable_second_order",
    "relay_experiment",
    "robustness_report",
    "run_pid",
    "simc",
    "step_test",
    "tune_for",
    "tune_from_log",
    "tune_plant",
    "ultimate_point",
    "ultimate_rule",
]
