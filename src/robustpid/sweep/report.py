"""The sweep's report: distributions, failure share, failure boundary, grid, table and CSV.

Per controller, over all its episodes (every grid point): the median, 5th and 95th percentile
and worst value of each benchmark metric (:data:`METRICS`; higher is worse for each), the
failure share (episodes that fell), and the failure boundary in each varied field: the range of
the field's values over which falls occurred, and the failure share in :data:`BINS` equal-width
bins of the field (its marginal failure curve). With a grid, per grid point the failure share and
the median IAE, and the best point (fewest falls, then lowest median IAE).

A figure that does not exist (a percentile of an infinite IAE, a fall range without falls) is
``None`` with a ``<key>_reason`` beside it.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from robustpid import _files
from robustpid.sweep.engine import Task
from robustpid.sweep.spec import Grid, Vary

__all__ = ["BINS", "METRICS", "format_table", "merge", "quantile", "summarize", "write_csv"]

#: The benchmark metrics summarised (:func:`robustpid.bench.pendulum.run_episode`).
METRICS = (
    "iae",
    "stabilization_time_s",
    "release_recovery_s",
    "max_overshoot_deg",
    "oscillation_incidents",
    "effort",
    "saturated_share",
)
#: Bins of a varied field in its failure curve.
BINS = 10

#: Why a metric's value is infinite in an episode.
_INFINITE = {
    "iae": "episodes that fell have an infinite IAE",
    "stabilization_time_s": "episodes that never settled have an infinite stabilization time",
    "release_recovery_s": "episodes that never recovered have an infinite recovery time",
}


def merge(tasks: Sequence[Task], results: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One record per episode: the task (controller, episode, values, gains) and its metrics.

    Parameters
    ----------
    tasks : sequence of Task
        The episodes, in order.
    results : sequence of mapping
        Their metrics (:func:`robustpid.sweep.engine.run_tasks`), in the same order.
    """
    if len(tasks) != len(results):
        raise ValueError(f"{len(tasks)} tasks but {len(results)} results")
    records = []
    for task, result in zip(tasks, results, strict=True):
        record: dict[str, Any] = {
            "controller": task.controller,
            "episode": task.episode,
            "bench_episode": task.index,
            "point": task.point,
            "values": dict(task.values),
            "gains": dict(task.gains),
        }
        for key in ("fell", *METRICS):
            record[key] = result[key]
        records.append(record)
    return records


def quantile(values: Sequence[float], q: float) -> float:
    """The ``q`` quantile of ``values`` (linear between order statistics; infinity-safe).

    Between a finite and an infinite neighbour the quantile is infinite (numpy would give NaN
    between two infinities). NaN values are left out; none left: NaN.

    Parameters
    ----------
    values : sequence of float
        The sample.
    q : float
        The quantile, 0 to 1.
    """
    x = np.sort(np.asarray([v for v in values if not math.isnan(v)], dtype=float))
    if len(x) == 0:
        return math.nan
    pos = q * (len(x) - 1)
    lo, hi = math.floor(pos), math.ceil(pos)
    if lo == hi or x[lo] == x[hi]:
        return float(x[lo])
    if math.isinf(x[hi]):
        return math.inf
    return float(x[lo] + (pos - lo) * (x[hi] - x[lo]))


def _distribution(key: str, values: Sequence[float]) -> dict[str, Any]:
    kept = [float(v) for v in values if not math.isnan(float(v))]
    out: dict[str, Any] = {}
    if not kept:
        for name in ("median", "p5", "p95", "worst"):
            out[name] = None
            out[f"{name}_reason"] = "no episode has this figure (no event to judge)"
        return out
    figures = {
        "median": quantile(kept, 0.5),
        "p5": quantile(kept, 0.05),
        "p95": quantile(kept, 0.95),
        "worst": max(kept),
    }
    infinite = sum(math.isinf(v) for v in kept)
    for name, value in figures.items():
        if math.isinf(value):
            out[name] = None
            why = _INFINITE.get(key, "infinite in some episodes")
            out[f"{name}_reason"] = f"infinite: {why} ({infinite} of {len(kept)})"
        else:
            out[name] = value
    if len(kept) < len(values):
        out["episodes_without"] = len(values) - len(kept)
    return out


def _boundary(
    mine: Sequence[Mapping[str, Any]], vary: Vary, span: Sequence[float]
) -> dict[str, Any]:
    values = np.array([r["values"][vary.name] for r in mine], dtype=float)
    fell = np.array([bool(r["fell"]) for r in mine])
    out: dict[str, Any] = {}
    if fell.any():
        out["fall_range"] = [float(values[fell].min()), float(values[fell].max())]
    else:
        out["fall_range"] = None
        out["fall_range_reason"] = "no episode fell"
    lo, hi = float(span[0]), float(span[1])  # the uniform range, or the values drawn
    edges = np.linspace(lo, hi, BINS + 1) if hi > lo else np.array([lo, hi])
    which = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, len(edges) - 2)
    bins = []
    for b in range(len(edges) - 1):
        inside = which == b
        count = int(inside.sum())
        entry: dict[str, Any] = {
            "low": float(edges[b]),
            "high": float(edges[b + 1]),
            "episodes": count,
            "failure_share": float(fell[inside].mean()) if count else None,
        }
        if not count:
            entry["failure_share_reason"] = "no episode drew a value in this bin"
        bins.append(entry)
    out["bins"] = bins
    return out


def _grid(mine: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    points: dict[int, list[Mapping[str, Any]]] = {}
    for r in mine:
        points.setdefault(r["point"], []).append(r)
    rows = []
    for point, rs in sorted(points.items()):
        iae = quantile([r["iae"] for r in rs], 0.5)
        row: dict[str, Any] = {
            "point": point,
            "gains": dict(rs[0]["gains"]),
            "episodes": len(rs),
            "failure_share": sum(bool(r["fell"]) for r in rs) / len(rs),
            "iae_median": iae if math.isfinite(iae) else None,
        }
        if not math.isfinite(iae):
            row["iae_median_reason"] = "infinite: half the episodes or more fell"
        rows.append(row)
    return rows


def summarize(
    records: Sequence[Mapping[str, Any]],
    *,
    plant: str,
    episodes: int,
    seed: int,
    episode_s: float,
    varies: Sequence[Vary] = (),
    grids: Sequence[Grid] = (),
    engine: str = "scalar",
    backend: str = "processes",
) -> dict[str, Any]:
    """The JSON-ready report of a sweep.

    Parameters
    ----------
    records : sequence of mapping
        The episodes (:func:`merge`).
    plant : str
        The rig's name.
    episodes : int
        Episodes per controller and grid point.
    seed : int
        The sweep's seed.
    episode_s : float
        The episodes' length [s].
    varies : sequence of Vary
        The varied fields.
    grids : sequence of Grid
        The grid axes.
    engine : str
        Which episode engine ran (``"batch"`` or ``"scalar"``).
    backend : str
        Which backend ran the chunks.
    """
    varied: dict[str, list[float]] = {}
    for v in varies:
        if v.distribution == "uniform":
            varied[v.name] = [v.a, v.b]
        else:
            drawn = [r["values"][v.name] for r in records]
            varied[v.name] = [min(drawn), max(drawn)] if drawn else [v.a, v.a]
    controllers: dict[str, Any] = {}
    for name in dict.fromkeys(r["controller"] for r in records):
        mine = [r for r in records if r["controller"] == name]
        falls = sum(bool(r["fell"]) for r in mine)
        entry: dict[str, Any] = {
            "episodes": len(mine),
            "falls": falls,
            "failure_share": falls / len(mine),
            "metrics": {key: _distribution(key, [r[key] for r in mine]) for key in METRICS},
        }
        if varies:
            entry["boundary"] = {v.name: _boundary(mine, v, varied[v.name]) for v in varies}
        if grids:
            rows = _grid(mine)
            entry["grid"] = rows
            best = min(
                rows,
                key=lambda r: (
                    r["failure_share"],
                    math.inf if r["iae_median"] is None else r["iae_median"],
                ),
            )
            entry["best"] = {k: best[k] for k in ("gains", "failure_share", "iae_median")}
        controllers[name] = entry
    return {
        "plant": plant,
        "episodes": episodes,
        "seed": seed,
        "episode_s": episode_s,
        "engine": engine,
        "backend": backend,
        "varied": varied,
        "distributions": {v.name: v.describe() for v in varies},
        "grid": {g.name: [g.low, g.high, g.count] for g in grids},
        "controllers": controllers,
    }


def _fig(value: Any) -> str:
    if value is None:
        return "inf"
    return f"{value:.3g}"


def format_table(report: Mapping[str, Any]) -> str:
    """The report as a plain-text table: per controller the falls and the metrics' spread.

    Parameters
    ----------
    report : mapping
        From :func:`summarize`.
    """
    head = ["controller", "episodes", "fell", "IAE median", "p5", "p95", "worst"]
    head += ["settle s median", "overshoot deg median", "effort median"]
    rows = []
    for name, c in report["controllers"].items():
        m = c["metrics"]
        iae = m["iae"]
        row = [name, str(c["episodes"]), f"{100 * c['failure_share']:.1f} %"]
        row += [_fig(iae[q]) for q in ("median", "p5", "p95", "worst")]
        row += [_fig(m[k]["median"]) for k in ("stabilization_time_s", "max_overshoot_deg")]
        row.append(_fig(m["effort"]["median"]))
        rows.append(row)
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    lines = [
        "  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip()
        for r in [head, *rows]
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    for name, c in report["controllers"].items():
        for field, b in c.get("boundary", {}).items():
            lo, hi = report["varied"][field]
            if b["fall_range"] is None:
                lines.append(f"{name}: no fall over {field} {lo:.4g} .. {hi:.4g}")
                continue
            shares = " ".join(
                "-" if x["failure_share"] is None else f"{100 * x['failure_share']:.0f}"
                for x in b["bins"]
            )
            first, last = b["fall_range"]
            lines.append(
                f"{name}: falls at {field} {first:.4g} .. {last:.4g}; failure share [%] in "
                f"tenths of {lo:.4g} .. {hi:.4g}: {shares}"
            )
        if "best" in c:
            best = c["best"]
            gains = ", ".join(f"{k}={v:.4g}" for k, v in best["gains"].items())
            lines.append(
                f"{name}: best grid point {gains}: fell {100 * best['failure_share']:.1f} %, "
                f"median IAE {_fig(best['iae_median'])}"
            )
    return "\n".join(lines)


def write_csv(path: str | os.PathLike[str], records: Sequence[Mapping[str, Any]]) -> None:
    """One row per episode: controller, episode, varied values, gains, metrics.

    Infinite metrics are written ``inf`` (what Python's ``float()`` and numpy read back).

    Parameters
    ----------
    path : str or path-like
        The CSV file (whole or absent, also when interrupted).
    records : sequence of mapping
        The episodes (:func:`merge`).
    """
    values = list(dict.fromkeys(k for r in records for k in r["values"]))
    gains = list(dict.fromkeys(k for r in records for k in r["gains"]))
    head = ["controller", "episode", "bench_episode", "point", *values, *gains, "fell", *METRICS]
    with _files.atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(head)
        for r in records:
            writer.writerow(
                [r["controller"], r["episode"], r["bench_episode"], r["point"]]
                + [repr(r["values"].get(k, "")) for k in values]
                + [repr(r["gains"].get(k, "")) for k in gains]
                + [int(bool(r["fell"]))]
                + [repr(float(r[k])) for k in METRICS]
            )
