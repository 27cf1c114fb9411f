"""Logs in: PX4 ULog, MCAP, ROS 2 bags and CSV read into one signal table, and the loops in it.

- :func:`read_log` reads a log (the format detected from the file) into a :class:`SignalTable`
  of :class:`Signal` series, with the log's parameters and metadata;
  :meth:`SignalTable.resample` puts signals on one uniform grid, :meth:`SignalTable.gaps` reports
  a signal's dropouts (:class:`GapReport`);
- :func:`loop_signals` takes one control loop out of a table (:class:`LoopSignals`: setpoint,
  measurement and command on one grid, the gains, and whether the vehicle flew, with the
  evidence); it knows PX4's rate and attitude loops and robustpid's own telemetry;
- :func:`analyze_log` judges each loop of a log: the closed-loop step response estimated from
  the data (:mod:`robustpid.analysis.closedloop`), or why none can be had.

Needs ``robustpid[logs]`` (numpy; pyulog, mcap and rosbags are imported by their readers).
"""

from typing import TYPE_CHECKING

from robustpid import _lazy

if TYPE_CHECKING:
    from robustpid.logs.analyze import analyze_log, analyze_loop
    from robustpid.logs.loops import (
        ATTITUDE_AXES,
        RATE_AXES,
        LoopSignals,
        flight_evidence,
        loop_names,
        loop_signals,
        quaternion_to_euler,
    )
    from robustpid.logs.readers import LogError, detect_format, read_log
    from robustpid.logs.table import FORMATS, GapReport, Signal, SignalTable

# name -> submodule: imported when first used (the command line's parser imports
# robustpid.logs.command, which must load no numpy)
_EXPORTS = {
    "analyze_log": "analyze",
    "analyze_loop": "analyze",
    "ATTITUDE_AXES": "loops",
    "RATE_AXES": "loops",
    "LoopSignals": "loops",
    "flight_evidence": "loops",
    "loop_names": "loops",
    "loop_signals": "loops",
    "quaternion_to_euler": "loops",
    "LogError": "readers",
    "detect_format": "readers",
    "read_log": "readers",
    "FORMATS": "table",
    "GapReport": "table",
    "Signal": "table",
    "SignalTable": "table",
}


__getattr__, __dir__ = _lazy.exports(__name__, _EXPORTS, globals())


__all__ = [
    "ATTITUDE_AXES",
    "FORMATS",
    "RATE_AXES",
    "GapReport",
    "LogError",
    "LoopSignals",
    "Signal",
    "SignalTable",
    "analyze_log",
    "analyze_loop",
    "detect_format",
    "flight_evidence",
    "loop_names",
    "loop_signals",
    "quaternion_to_euler",
    "read_log",
]
