"""Judge the loops of a log: the closed-loop step response from the data, or why none can be had.

:func:`analyze_loop` first asks the log whether the vehicle flew (:attr:`LoopSignals.flying`:
a bench log that never armed gives no step response, whatever its setpoint did), then estimates
the step response from the setpoint and the measurement
(:func:`robustpid.analysis.closedloop.estimate_step_response`), which says itself when the
setpoint did not excite the loop; :func:`analyze_log` does it for each loop of a log. The results
are plain data (dicts, lists, floats, ``None`` with a ``*_reason`` beside it) ready for JSON.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from robustpid.logs.loops import ATTITUDE_AXES, RATE_AXES, LoopSignals, loop_names, loop_signals
from robustpid.logs.table import SignalTable

__all__ = ["analyze_log", "analyze_loop"]

_FIGURES = ("rise_time_s", "overshoot_pct", "settling_time_s")


def _finite_or_none(x: object) -> float | None:
    if x is None:
        return None
    try:
        v = float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _plain(value: object) -> Any:
    # numpy arrays and scalars, dataclasses and mappings as lists, floats and dicts
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        to_dict = getattr(value, "to_dict", None)
        if callable(to_dict):
            return _plain(to_dict())
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def analyze_loop(
    loop: LoopSignals,
    *,
    window_s: float | None = None,
    horizon_s: float | None = None,
) -> dict[str, Any]:
    """The step response of one loop estimated from its log, or the reason there is none.

    Parameters
    ----------
    loop : LoopSignals
        The loop (:func:`robustpid.logs.loop_signals`).
    window_s, horizon_s : float or None
        Passed to :func:`robustpid.analysis.closedloop.estimate_step_response` (its window and
        the step response's length [s]; ``None``: its defaults).

    Returns
    -------
    dict
        ``excited`` (bool) and ``reason`` (why not, or a caveat); ``rise_time_s``,
        ``overshoot_pct``, ``settling_time_s`` (``None`` with a ``*_reason`` where a figure
        cannot be had); ``step_response`` (``t_s``, ``y``, ``spread``, or ``None``);
        ``windows``; ``flying`` and ``flying_reason``; ``evidence`` (the flight's and the
        estimate's figures: excitation, coherence); ``report`` (tracking error, dt jitter,
        saturation: :func:`robustpid.analysis.closedloop.loop_report`); ``gains``, ``sources``,
        ``units``, ``samples``, ``rate_hz``, ``span_s``.
    """
    from robustpid.analysis.closedloop import (  # type: ignore[import-not-found]
        estimate_step_response,
        loop_report,
    )

    out: dict[str, Any] = {
        "sources": dict(loop.sources),
        "units": loop.units,
        "gains": dict(loop.gains),
        "samples": int(loop.t_s.size),
        "rate_hz": _finite_or_none(loop.rate_hz),
        "span_s": [float(loop.t_s[0]), float(loop.t_s[-1])] if loop.t_s.size else None,
        "flying": loop.flying,
        "flying_reason": loop.flying_reason,
    }
    evidence: dict[str, Any] = {"flight": _plain(loop.evidence)}
    estimate = None
    estimate_error = None
    try:
        estimate = estimate_step_response(
            loop.t_s, loop.setpoint, loop.measurement, window_s=window_s, horizon_s=horizon_s
        )
    except ValueError as exc:  # too short a log, a flat trace: the estimator says why
        estimate_error = " ".join(str(exc).split())
    if estimate is not None:
        evidence["estimate"] = _plain(estimate.evidence)
    out["evidence"] = evidence
    if loop.flying is False:
        excited = False
        reason = f"no step response: {loop.flying_reason}"
        why = estimate.reason if estimate is not None else estimate_error
        if why:
            reason += f"; and {why[0].lower() + why[1:]}"
    elif estimate is None:
        excited = False
        reason = f"no step response: {estimate_error}"
    else:
        excited = bool(estimate.excited)
        reason = estimate.reason
        if not excited:
            why = reason or "the estimator found the loop not excited"
            if why.lower().startswith("no step response"):
                why = why.split(":", 1)[-1].strip()
            reason = f"no step response: {why[0].lower() + why[1:]}"
            if loop.flying:  # the vehicle flew: say so, with the figures, beside the reason
                reason += f"; {loop.flying_reason}"
    out["excited"] = excited
    out["reason"] = reason
    if excited and estimate is not None:
        out["windows"] = int(estimate.windows)
        out["step_response"] = {
            "t_s": _plain(np.asarray(estimate.t_s)),
            "y": _plain(np.asarray(estimate.y)),
            "spread": _plain(np.asarray(estimate.spread)),
        }
        for key in _FIGURES:
            value = _finite_or_none(getattr(estimate, key))
            out[key] = value
            if value is None:
                out[f"{key}_reason"] = f"the estimated step response gives no {key} figure"
    else:
        out["windows"] = int(estimate.windows) if estimate is not None else 0
        out["step_response"] = None
        out["step_response_reason"] = reason
        for key in _FIGURES:
            out[key] = None
            out[f"{key}_reason"] = reason
    try:
        report = loop_report(loop.t_s, loop.setpoint, loop.measurement, command=loop.command)
        out["report"] = _plain(report)
    except ValueError as exc:
        out["report"] = None
        out["report_reason"] = " ".join(str(exc).split())
    return out


def analyze_log(
    table: SignalTable,
    axes: Sequence[str] | None = None,
    *,
    window_s: float | None = None,
    horizon_s: float | None = None,
) -> tuple[dict[str, Any], dict[str, LoopSignals]]:
    """Every loop of a log judged by :func:`analyze_loop`, and the dropouts of its signals.

    Parameters
    ----------
    table : SignalTable
        The log (:func:`robustpid.logs.read_log`).
    axes : sequence of str or None
        The loops (``"roll"``, a robustpid loop's name, ...); ``None``: PX4's three rate loops,
        or every loop of robustpid's telemetry, or a CSV's named loop.
    window_s, horizon_s : float or None
        Passed to the estimator (:func:`analyze_loop`).

    Returns
    -------
    tuple of (dict, dict of str to LoopSignals)
        The report: ``format``, ``source``, ``notes`` (what the reader skipped), ``axes`` (per
        loop: :func:`analyze_loop`'s dict, with ``gaps``, the dropouts of its setpoint and
        measurement; or ``excited`` false and a ``reason`` for a loop the log does not hold);
        and the loops that could be read, by name (to plot them).

    Raises
    ------
    ValueError
        For a log with no loop to analyse and none named.
    """
    if axes is None:
        names = loop_names(table)
        axes = [a for a in names if a in RATE_AXES] or [a for a in names if a not in ATTITUDE_AXES]
        if not axes:
            raise ValueError(
                f"{table.source}: no loop to analyse (a PX4 rate loop, a robustpid loop, or a "
                "CSV's --setpoint and --measurement columns)"
            )
    result: dict[str, Any] = {
        "format": table.format,
        "source": table.source,
        "notes": list(table.notes),
        "axes": {},
    }
    loops: dict[str, LoopSignals] = {}
    for axis in axes:
        try:
            loop = loop_signals(table, axis)
        except ValueError as exc:
            result["axes"][axis] = {
                "excited": False,
                "reason": f"no step response: {' '.join(str(exc).split())}",
                "step_response": None,
                **{key: None for key in _FIGURES},
            }
            continue
        entry = analyze_loop(loop, window_s=window_s, horizon_s=horizon_s)
        entry["gaps"] = {
            role: table.gaps(name).to_dict(max_intervals=10)
            for role, name in loop.sources.items()
            if name in table
        }
        result["axes"][axis] = entry
        loops[axis] = loop
    return result, loops
