"""Closed-loop simulation: the multi-rate simulator, hardware parts, the rigs and ready-made setups.

Needs numpy (``pip install 'robustpid[sim]'``). The names are imported from their submodules
when first used: the rigs (:mod:`robustpid.sim.rigs`) and the hardware parts load no
third-party package, so the command line builds its choices from :data:`RIGS` without numpy.
"""

from typing import TYPE_CHECKING

from robustpid import _lazy

if TYPE_CHECKING:
    from robustpid.sim.core import (
        CascadeLoop,
        Controller,
        PIDLoop,
        SimResult,
        SimulationDivergedError,
        Simulator,
        metrics_of,
        result_metrics,
    )
    from robustpid.sim.parts import (
        Actuator,
        Disturbance,
        Gust,
        Hold,
        Kick,
        RandomKicks,
        Sensor,
        StepDisturbance,
    )
    from robustpid.sim.rigs import RIGS
    from robustpid.sim.setups import PLANTS, default_simulator, simulate

# name -> submodule
_EXPORTS = {
    "CascadeLoop": "core",
    "Controller": "core",
    "PIDLoop": "core",
    "SimResult": "core",
    "SimulationDivergedError": "core",
    "Simulator": "core",
    "metrics_of": "core",
    "result_metrics": "core",
    "Actuator": "parts",
    "Disturbance": "parts",
    "Gust": "parts",
    "Hold": "parts",
    "Kick": "parts",
    "RandomKicks": "parts",
    "Sensor": "parts",
    "StepDisturbance": "parts",
    "RIGS": "rigs",
    "PLANTS": "setups",
    "default_simulator": "setups",
    "simulate": "setups",
}


__getattr__, __dir__ = _lazy.exports(__name__, _EXPORTS, globals())


__all__ = [
    "PLANTS",
    "RIGS",
    "Actuator",
    "CascadeLoop",
    "Controller",
    "Disturbance",
    "Gust",
    "Hold",
    "Kick",
    "PIDLoop",
    "RandomKicks",
    "Sensor",
    "SimResult",
    "SimulationDivergedError",
    "Simulator",
    "StepDisturbance",
    "default_simulator",
    "metrics_of",
    "result_metrics",
    "simulate",
]
