"""The real-time runtime: a fixed-rate loop with the true dt, low jitter, measured and reported.

The only layer of robustpid that reads a clock. Standard library only (the optional histogram of
``loop-check`` imports matplotlib when it is drawn).

- :class:`LoopRunner`: a step function at a fixed rate on absolute deadlines, with the measured
  dt, multi-rate sub-steps, skip-don't-burst overruns (and, with ``rephase_after``, a new phase
  after a late tick), a failsafe run exactly once on every way out (the end of the run,
  ``stop()``, SIGINT/SIGTERM, an exception, the watchdog), a process that ends within a second
  of a signal when its step hangs, and :class:`LoopStats` at the end.
- :class:`RealtimeProfile`: timer slack, spin finish, CPU pinning, SCHED_FIFO and the GC;
  :func:`apply_profile` applies one for a loop of your own.
- :class:`NaiveLoop` and :func:`loop_check`: the measurement behind ``robustpid loop-check``
  (the runner, the naive loop and the floor, taking turns).
"""

from robustpid.realtime.check import (
    BLOCK_S,
    FLOOR_SPIN_FRACTION,
    MIN_BLOCK_PERIODS,
    LoopCheckResult,
    NaiveLoop,
    format_loop_check,
    loop_check,
    pid_plant_step,
    plot_dt_histogram,
)
from robustpid.realtime.profile import (
    CONTROL_FIFO_PRIORITY,
    CONTROL_REPHASE_AFTER,
    CONTROL_REPHASE_MIN_SPIN_S,
    CONTROL_SPIN_S,
    AppliedProfile,
    RealtimeError,
    RealtimeProfile,
    RealtimeWarning,
    apply_profile,
    get_timer_slack_ns,
    set_timer_slack_ns,
)
from robustpid.realtime.runner import (
    FAILSAFE_REASONS,
    SIGNAL_EXIT_S,
    SIGNAL_GRACE_S,
    LoopRunner,
    Step,
)
from robustpid.realtime.stats import (
    DEFAULT_STALL_S,
    STOP_REASONS,
    Distribution,
    LoopStats,
    TickLog,
    distribution,
    loop_stats,
    percentile,
)

__all__ = [
    "BLOCK_S",
    "CONTROL_FIFO_PRIORITY",
    "CONTROL_REPHASE_AFTER",
    "CONTROL_REPHASE_MIN_SPIN_S",
    "CONTROL_SPIN_S",
    "DEFAULT_STALL_S",
    "FAILSAFE_REASONS",
    "FLOOR_SPIN_FRACTION",
    "MIN_BLOCK_PERIODS",
    "SIGNAL_EXIT_S",
    "SIGNAL_GRACE_S",
    "STOP_REASONS",
    "AppliedProfile",
    "Distribution",
    "LoopCheckResult",
    "LoopRunner",
    "LoopStats",
    "NaiveLoop",
    "RealtimeError",
    "RealtimeProfile",
    "RealtimeWarning",
    "Step",
    "TickLog",
    "apply_profile",
    "distribution",
    "format_loop_check",
    "get_timer_slack_ns",
    "loop_check",
    "loop_stats",
    "percentile",
    "pid_plant_step",
    "plot_dt_histogram",
    "set_timer_slack_ns",
]
