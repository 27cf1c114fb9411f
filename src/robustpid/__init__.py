"""robustpid: production-grade PID control of physical systems.

The top level is the control law and its parts; it imports nothing outside the standard library.
"""

from robustpid.cascade import Cascade, Level
from robustpid.filters import (
    LowPass,
    Notch,
    SlewLimiter,
    cutoff_from_alpha,
    cutoff_from_euler_time_constant,
    cutoff_from_time_constant,
    lowpass_alpha,
    wrap_angle,
)
from robustpid.pid import ANTI_WINDUP_STRATEGIES, DT_POLICIES, PID, PIDComponents
from robustpid.schedule import GainSchedule
from robustpid.smith import SmithPredictor

__all__ = [
    "ANTI_WINDUP_STRATEGIES",
    "DT_POLICIES",
    "PID",
    "Cascade",
    "GainSchedule",
    "Level",
    "LowPass",
    "Notch",
    "PIDComponents",
    "SlewLimiter",
    "SmithPredictor",
    "__version__",
    "cutoff_from_alpha",
    "cutoff_from_euler_time_constant",
    "cutoff_from_time_constant",
    "lowpass_alpha",
    "wrap_angle",
]

__version__ = "0.1.0"
