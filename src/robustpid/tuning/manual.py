"""Guided manual tuning in four steps, automatic on a simulation or interactive.

The steps are the manual procedure of the write-up this project started from (a robust PID
with a benchmark table measured on an unpublished pendulum rig):

1. ``ki = kd = 0``: a P controller at a small ``kp``.
2. Raise ``kp`` (x1.25 a trial) until a setpoint step *slightly overshoots*: an overshoot of
   at least ``overshoot_target`` (default 5 %) without diverging (a lightly damped plant,
   e.g. a mass with little drag, overshoots at any ``kp``: then the first ``kp`` stays).
3. Raise ``kd`` (``Td = kd / kp`` x1.5 a trial, from a hundredth of the time to peak) until the
   overshoot is at most ``damped_overshoot`` (2 %); if it stops improving, keep the best.
4. Raise ``ki`` (``Ti = kp / ki`` from 20 times the settling scale, /1.5 a trial) until the
   *offset* is gone: after a load step half-way through the trial, the mean error over the
   last tenth of the trial is at most ``offset_tolerance`` (1 %) of the setpoint step; the
   smallest such ``ki`` wins.

A trial *diverges* when the measurement leaves ``safe_deviation`` from the operating point or
strays more than 2.5 setpoint steps from the setpoint, or is not finite; it *oscillates* when
the error, its linear trend removed, still swings by more than 10 % of the step (peak to
peak) over the last fifth of the trial (of its first half in step 4, and of the second).
Steps 3 and 4 accept only trials that neither diverge nor oscillate, so the procedure ends on
a stable loop. :func:`guided_tuning` runs the procedure on a simulated loop
(:class:`~robustpid.tuning.loops.LoopSpec`) and keeps every trial for the plots;
:func:`interactive_tuning` walks an operator through the same steps on a live loop, asking
questions through an injectable ``ask`` (default :func:`input`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustpid import analysis
from robustpid.tuning.loops import LoopSpec, run_pid
from robustpid.tuning.models import PIDGains, ultimate_point

__all__ = ["GuidedResult", "Trial", "guided_tuning", "interactive_tuning", "trial_metrics"]


@dataclass
class Trial:
    """One closed-loop trial: the gains, its figures and its traces."""

    step: int
    gains: PIDGains
    metrics: dict[str, float]
    t: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    setpoint: np.ndarray = field(repr=False)


@dataclass
class GuidedResult:
    """The outcome: the final gains, the chosen trial of each step and every trial.

    Attributes
    ----------
    gains : PIDGains
        The final gains.
    chosen : dict of int to Trial
        The trial kept at each step of the procedure (1 to 4).
    trials : list of Trial
        Every trial, in the order run.
    log : list of str
        What each step did, one line a decision.
    offset_tolerance : float
        Largest remaining offset, as a fraction of the setpoint step, that step 4 accepts.
    """

    gains: PIDGains
    chosen: dict[int, Trial]
    trials: list[Trial]
    log: list[str]

    offset_tolerance: float = 0.01

    @property
    def stable(self) -> bool:
        """Whether the final trial settled (neither diverged nor oscillating)."""
        m = self.chosen[4].metrics
        return not (m["diverged"] or m["oscillating"])

    @property
    def criteria_met(self) -> bool:
        """Whether the final trial is stable and removed the offset (step 4's criterion)."""
        return self.stable and self.chosen[4].metrics["offset"] <= self.offset_tolerance


def trial_metrics(
    t: np.ndarray,
    y: np.ndarray,
    sp: np.ndarray,
    step: float,
    step_at: float,
    safe_deviation: float,
    load_at: float | None = None,
) -> dict[str, float]:
    """The figures of a trial.

    ``overshoot_pct`` [% of ``step``] and ``time_to_peak_s`` [s] of the setpoint step (before
    ``load_at``), ``offset`` (mean error over the last tenth, as a fraction of ``step``),
    ``diverged`` and ``oscillating`` (1.0 or 0.0; see the module docstring).
    """
    y0 = float(sp[0])
    end = load_at if load_at is not None else float(t[-1]) + 1.0
    sel = (t >= step_at) & (t < end)
    err = sp - y
    finite = bool(np.all(np.isfinite(y)))
    diverged = (
        not finite
        or float(np.max(np.abs(y - y0))) > safe_deviation
        or float(np.max(np.abs(err))) > 2.5 * abs(step)
    )
    swings = []
    for stop in (end, float(t[-1]) + 1.0) if load_at is not None else (end,):
        start = step_at + 0.8 * (min(stop, float(t[-1])) - step_at)
        sel_p = (t >= start) & (t < stop)
        part, tp_ = err[sel_p], t[sel_p]
        if part.size > 3 and np.all(np.isfinite(part)):
            # a slow monotonic approach is not an oscillation: remove the linear trend
            part = part - np.polyval(np.polyfit(tp_, part, 1), tp_)
            swings.append(float(np.ptp(part)) / abs(step))
    oscillating = finite and bool(swings) and max(swings) > 0.10
    if finite and np.any(sel):
        # the step from y0 by `step` at step_at, up to the load
        m = analysis.step_metrics(t, y, step=step, initial=y0, start=step_at, stop=end)
        over, to_peak = m.overshoot_pct, m.peak_time
    else:  # a diverged trial overshoots without bound; its peak is not looked for
        over = math.inf
        to_peak = float(t[sel][0] - step_at) if np.any(sel) else math.nan
    offset = abs(analysis.final_value(err, tail=0.1)) / abs(step) if finite else math.inf
    return {
        "overshoot_pct": over,
        "time_to_peak_s": to_peak,
        "offset": offset,
        "diverged": float(diverged),
        "oscillating": float(oscillating),
    }


def _default_kp(spec: LoopSpec) -> float:
    m = spec.model
    if m is None:
        return 1e-3
    if m.den[-1] * m.num[-1] < 0:  # an unstable pole: start just above the balancing gain
        return 1.05 * abs(m.den[-1] / m.num[-1])
    try:
        ku, _ = ultimate_point(m)
        return 0.05 * ku
    except ValueError:
        return 0.05 / abs(complex(m.frequency_response(1.0)[()]))


def guided_tuning(
    spec: LoopSpec,
    *,
    kp_start: float | None = None,
    overshoot_target: float = 5.0,
    damped_overshoot: float = 2.0,
    offset_tolerance: float = 0.01,
    max_trials: int = 30,
    seed: int = 0,
) -> GuidedResult:
    """Run the four steps on the simulated loop ``spec`` (criteria in the module docstring).

    The procedure assumes a plant that a P controller holds (stable, or integrating with some
    damping); an unstable plant such as the inverted pendulum is an undamped oscillator under
    P alone, which the actuator lag destabilises: tune it on a model instead.

    Parameters
    ----------
    spec : LoopSpec
        The loop; its ``step_size``, ``duration``, ``load_size`` and ``safe_deviation`` shape
        the trials.
    kp_start : float or None
        The first ``kp`` [input/output]; default 5 % of the model's ultimate gain (just above
        the balancing gain for an unstable plant).
    overshoot_target, damped_overshoot : float
        The criteria of steps 2 and 3 [% of the step].
    offset_tolerance : float
        Step 4's criterion [fraction of the step].
    max_trials : int
        Per step.
    seed : int
        Noise seed of every trial.
    """
    step_at = 0.05 * spec.duration
    trials: list[Trial] = []
    log: list[str] = []

    def trial(step: int, g: PIDGains, load: bool = False) -> Trial:
        load_at = 0.5 * spec.duration if load else None
        res = run_pid(spec, g, step_at=step_at, load_at=load_at, seed=seed)
        t, y = res.t, res.signals["loop.measurement"]
        sp = res.signals["loop.setpoint"]
        m = trial_metrics(t, y, sp, spec.step_size, step_at, spec.safe_deviation, load_at)
        if res.diverged:  # the run stopped where the plant's state left the finite numbers
            m["diverged"] = 1.0
        tr = Trial(step, g, m, t, y, sp)
        trials.append(tr)
        return tr

    # step 1: P only
    kp = kp_start if kp_start is not None else _default_kp(spec)
    first = trial(1, PIDGains(kp, rule="manual: step 1"))
    log.append(f"step 1: ki = kd = 0, kp = {kp:.4g}")
    chosen = {1: first}

    # step 2: kp until a slight overshoot
    current = first
    seen_stable = not (current.metrics["diverged"] or current.metrics["oscillating"])
    for _ in range(max_trials):
        m = current.metrics
        if not m["diverged"] and m["overshoot_pct"] >= overshoot_target:
            break
        if (m["diverged"] or m["oscillating"]) and seen_stable:  # too far: back one notch
            kp /= 1.25
            current = trial(2, PIDGains(kp, rule="manual: step 2"))
            break
        kp *= 1.25
        current = trial(2, PIDGains(kp, rule="manual: step 2"))
        m = current.metrics
        seen_stable = seen_stable or not (m["diverged"] or m["oscillating"])
    chosen[2] = current
    log.append(
        f"step 2: kp = {kp:.4g} (overshoot {current.metrics['overshoot_pct']:.1f} %, "
        f"criterion >= {overshoot_target:g} %)"
    )

    # step 3: kd until damped
    tp = current.metrics["time_to_peak_s"]
    tp = tp if math.isfinite(tp) and tp > 0 else 0.1 * spec.duration
    td = 0.01 * tp
    best = current
    for _ in range(max_trials):
        cand = trial(3, PIDGains(kp, 0.0, kp * td, "manual: step 3"))
        td *= 1.5
        m = cand.metrics
        if m["diverged"] or (m["oscillating"] and best.step == 3):
            break
        if m["oscillating"]:
            continue
        if m["overshoot_pct"] < best.metrics["overshoot_pct"] or best.step != 3:
            best = cand
        if m["overshoot_pct"] <= damped_overshoot:
            break
        if m["overshoot_pct"] > best.metrics["overshoot_pct"] + 1.0:
            break  # more D makes it worse
    chosen[3] = best
    kd = best.gains.kd
    log.append(
        f"step 3: kd = {kd:.4g} (overshoot {best.metrics['overshoot_pct']:.1f} %, "
        f"criterion <= {damped_overshoot:g} %)"
    )

    # step 4: the smallest ki that removes the offset
    ti = 20.0 * max(tp, 1e-6) * 5.0
    last: Trial | None = None
    for _ in range(max_trials):
        cand = trial(4, PIDGains(kp, kp / ti, kd, "manual: step 4"), load=True)
        m = cand.metrics
        if m["diverged"] or m["oscillating"]:
            break
        # the offset need not fall monotonically with ki: keep the best trial so far
        if last is None or m["offset"] < last.metrics["offset"]:
            last = cand
        if m["offset"] <= offset_tolerance:
            break
        ti /= 1.5
    if last is None:
        last = trial(4, PIDGains(kp, 0.0, kd, "manual: step 4"), load=True)
    chosen[4] = last
    met = last.metrics["offset"] <= offset_tolerance
    log.append(
        f"step 4: ki = {last.gains.ki:.4g} (offset {100 * last.metrics['offset']:.2f} % of the "
        f"step after a load, criterion <= {100 * offset_tolerance:g} %"
        + ("" if met else ": NOT MET, the best trial is kept")
        + ")"
    )
    g = last.gains
    final = PIDGains(g.kp, g.ki, g.kd, "manual", ("guided four-step procedure on the simulation",))
    return GuidedResult(final, chosen, trials, log, offset_tolerance)


def interactive_tuning(
    apply: Callable[[PIDGains], Any],
    *,
    kp_start: float,
    td_start: float,
    ti_start: float,
    ask: Callable[[str], str] = input,
    say: Callable[[str], Any] = print,
    max_trials: int = 30,
) -> PIDGains:
    """Walk an operator through the four steps on a live loop.

    Each proposal is sent to the loop with ``apply(gains)`` (e.g. ``pid.tunings = g.as_tuple()``,
    bumpless); the operator steps the setpoint, watches, and answers ``y`` (criterion met),
    ``n`` (not yet), or ``b`` (too far: go back one notch and finish the step). ``q`` stops
    and returns the gains so far.

    Parameters
    ----------
    apply : callable
        ``apply(PIDGains)``: put the gains on the loop.
    kp_start : float
        A ``kp`` surely too small [input/output].
    td_start, ti_start : float
        The first ``Td`` (surely too small) and ``Ti`` (surely too long) [s].
    ask, say : callable
        Question and message functions (default :func:`input` and :func:`print`).
    max_trials : int
        Per step.

    Returns
    -------
    PIDGains
        The gains applied last.
    """
    gains = PIDGains(kp_start, rule="manual: step 1")
    apply(gains)
    say(f"Step 1: ki = kd = 0, kp = {kp_start:.4g}. Step the setpoint and watch.")
    steps: list[tuple[str, str, Callable[[PIDGains, float], PIDGains], float, float]] = [
        ("2", "Does a setpoint step overshoot slightly (a small bounce)?",
         lambda g, x: PIDGains(x, 0.0, 0.0, "manual: step 2"), kp_start, 1.25),
        ("3", "Is the bounce damped (no visible overshoot)?",
         lambda g, x: PIDGains(g.kp, 0.0, g.kp * x, "manual: step 3"), td_start, 1.5),
        ("4", "Is the steady offset gone (after a load or a step)?",
         lambda g, x: PIDGains(g.kp, g.kp / x, g.kd, "manual: step 4"), ti_start, 1.0 / 1.5),
    ]  # fmt: skip
    for label, question, make, start, factor in steps:
        value = start
        prev = gains
        gains = make(prev, value)
        if label != "2":
            apply(gains)
        for _ in range(max_trials):
            answer = ask(f"Step {label}: {question} [y/n/b/q] ").strip().lower()
            if answer == "q":
                say("Stopped; keeping the gains so far.")
                return gains
            if answer == "y":
                break
            if answer == "b":
                value /= factor
                gains = make(prev, value)
                apply(gains)
                break
            value *= factor
            gains = make(prev, value)
            apply(gains)
            say(f"  kp = {gains.kp:.4g}, ki = {gains.ki:.4g}, kd = {gains.kd:.4g}")
        say(f"Step {label} done: kp = {gains.kp:.4g}, ki = {gains.ki:.4g}, kd = {gains.kd:.4g}")
    return PIDGains(gains.kp, gains.ki, gains.kd, "manual", ("interactive four-step procedure",))
