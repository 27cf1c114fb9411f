"""How good was a response: one definition of each figure, with its band and hold as parameters.

- :mod:`~robustpid.analysis.samples` (standard library): settling after events
  (:func:`settling_after_events`), settling in a window (:func:`settling_time`), the overshoot
  past a target (:func:`overshoot`), and the windows events make (:func:`event_windows`);
- :mod:`~robustpid.analysis.closedloop` (numpy, scipy): a closed loop judged from its log: the
  step response by windowed deconvolution (:func:`estimate_step_response`, which refuses a
  log that does not excite the loop) and the loop's health (:func:`loop_report`);
- :mod:`~robustpid.analysis.response` (numpy): step metrics (:func:`step_metrics`: rise time,
  peak, overshoot, undershoot, settling, final value), disturbance metrics, IAE/ISE/ITAE
  (:func:`integral_errors`), tracking error (:func:`tracking_error`), overshoot after events
  and oscillation windows.

The simulator scores its runs with these, as do the benchmarks, the tuning reports and the
demo; each passes its own band, hold and window. The conventions (times, bands, what "never
settles" returns, non-finite samples) are written in each submodule's docstring. The names are
imported when first used, so the standard-library half loads without numpy.
"""

from typing import TYPE_CHECKING

from robustpid import _lazy

if TYPE_CHECKING:
    from robustpid.analysis.closedloop import (
        DerivativeNoise,
        LoopReport,
        StepEstimate,
        estimate_step_response,
        loop_report,
        measurement_noise,
    )
    from robustpid.analysis.response import (
        DisturbanceMetrics,
        IntegralErrors,
        StepMetrics,
        TrackingError,
        disturbance_metrics,
        final_value,
        first_hold_after_events,
        integral_errors,
        oscillation_count,
        overshoot_after_events,
        step_metrics,
        tracking_error,
    )
    from robustpid.analysis.samples import (
        HOLD_SLACK_S,
        event_windows,
        overshoot,
        settling_after_events,
        settling_time,
    )

# name -> submodule
_EXPORTS = {
    "DerivativeNoise": "closedloop",
    "LoopReport": "closedloop",
    "StepEstimate": "closedloop",
    "estimate_step_response": "closedloop",
    "loop_report": "closedloop",
    "measurement_noise": "closedloop",
    "DisturbanceMetrics": "response",
    "IntegralErrors": "response",
    "StepMetrics": "response",
    "TrackingError": "response",
    "disturbance_metrics": "response",
    "final_value": "response",
    "first_hold_after_events": "response",
    "integral_errors": "response",
    "oscillation_count": "response",
    "overshoot_after_events": "response",
    "step_metrics": "response",
    "tracking_error": "response",
    "HOLD_SLACK_S": "samples",
    "event_windows": "samples",
    "overshoot": "samples",
    "settling_after_events": "samples",
    "settling_time": "samples",
}


__getattr__, __dir__ = _lazy.exports(__name__, _EXPORTS, globals())


__all__ = [
    "HOLD_SLACK_S",
    "DerivativeNoise",
    "DisturbanceMetrics",
    "IntegralErrors",
    "LoopReport",
    "StepEstimate",
    "StepMetrics",
    "TrackingError",
    "disturbance_metrics",
    "estimate_step_response",
    "event_windows",
    "final_value",
    "first_hold_after_events",
    "integral_errors",
    "loop_report",
    "measurement_noise",
    "oscillation_count",
    "overshoot",
    "overshoot_after_events",
    "settling_after_events",
    "settling_time",
    "step_metrics",
    "tracking_error",
]
