"""The sweep's plots: metric distributions, the failure region, and gain-gain heat maps."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robustpid._files import atomic_path
from robustpid.plotting import pyplot
from robustpid.sweep.spec import Grid, Vary, grid_points

__all__ = ["plot_distributions", "plot_failure_region", "plot_heatmap", "write_plots"]


def _save(fig: Any, path: str | Path) -> Path:
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=100)
    pyplot().close(fig)
    return out


def _by_controller(records: Sequence[Mapping[str, Any]]) -> dict[str, list[Mapping[str, Any]]]:
    out: dict[str, list[Mapping[str, Any]]] = {}
    for r in records:
        out.setdefault(r["controller"], []).append(r)
    return out


def plot_distributions(records: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Box plots per controller of IAE, stabilization time, overshoot and effort; falls as bars.

    Episodes that fell (infinite IAE) or never settled are left out of a box and counted in
    its label.

    Parameters
    ----------
    records : sequence of mapping
        The sweep's episodes (:func:`robustpid.sweep.report.merge`).
    path : str or Path
        The image file.
    """
    plt = pyplot()
    groups = _by_controller(records)
    names = list(groups)
    panels = [
        ("iae", "IAE [deg s]", math.degrees(1.0)),
        ("stabilization_time_s", "stabilization time [s]", 1.0),
        ("max_overshoot_deg", "max overshoot [deg]", 1.0),
        ("effort", "effort [N m s]", 1.0),
    ]
    fig, axes = plt.subplots(1, len(panels) + 1, figsize=(17, 4.0))
    for ax, (key, title, scale) in zip(axes, panels, strict=False):
        data, labels = [], []
        for name in names:
            x = np.array([r[key] for r in groups[name]], dtype=float) * scale
            finite = x[np.isfinite(x)]
            data.append(finite if len(finite) else np.array([np.nan]))
            left = len(x) - len(finite)
            labels.append(f"{name}\n({left} left out)" if left else name)
        ax.boxplot(data, whis=(5, 95), showfliers=True, flierprops={"markersize": 2})
        ax.set_xticks(range(1, len(names) + 1), labels, rotation=35, ha="right", fontsize=7)
        ax.set_title(title + "\nbox: quartiles, whiskers: 5-95 %", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    ax = axes[-1]
    shares = [100 * np.mean([bool(r["fell"]) for r in groups[n]]) for n in names]
    ax.bar(range(len(names)), shares, color="tab:red")
    ax.set_xticks(range(len(names)), names, rotation=35, ha="right", fontsize=7)
    ax.set_title("episodes that fell [%]", fontsize=9)
    ax.set_ylim(0, max(100.0, *shares) if shares else 100.0)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_failure_region(
    records: Sequence[Mapping[str, Any]], varies: Sequence[Vary], path: str | Path
) -> Path:
    """Where the falls are in the varied fields, one panel per controller.

    Two or more fields: the first two as a scatter of the episodes, coloured by the share of
    the episode's runs (grid points) that fell; one field: the failure share in ten bins of it.

    Parameters
    ----------
    records : sequence of mapping
        The sweep's episodes.
    varies : sequence of Vary
        The varied fields (at least one).
    path : str or Path
        The image file.
    """
    if not varies:
        raise ValueError("a failure region needs at least one varied field")
    plt = pyplot()
    groups = _by_controller(records)
    fig, axes = plt.subplots(
        1, len(groups), figsize=(3.6 * len(groups) + 0.6, 3.6), squeeze=False, sharey=True
    )
    for ax, (name, mine) in zip(axes[0], groups.items(), strict=True):
        fell = np.array([bool(r["fell"]) for r in mine])
        x = np.array([r["values"][varies[0].name] for r in mine])
        if len(varies) >= 2:
            # per episode, the share of its runs (grid points) that fell: 0 or 1 without a grid
            runs: dict[int, list[bool]] = {}
            where: dict[int, tuple[float, float]] = {}
            for r in mine:
                runs.setdefault(r["episode"], []).append(bool(r["fell"]))
                where[r["episode"]] = (r["values"][varies[0].name], r["values"][varies[1].name])
            keys = sorted(runs)
            px = np.array([where[k][0] for k in keys])
            py = np.array([where[k][1] for k in keys])
            ps = np.array([100 * np.mean(runs[k]) for k in keys])
            dots = ax.scatter(px, py, s=10, c=ps, cmap="coolwarm", vmin=0, vmax=100)
            ax.set_ylabel(varies[1].name)
        else:
            edges = np.linspace(x.min(), x.max(), 11) if x.max() > x.min() else np.array([x[0]] * 2)
            which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
            share = [
                100 * fell[which == b].mean() if (which == b).any() else np.nan
                for b in range(len(edges) - 1)
            ]
            centers = 0.5 * (edges[:-1] + edges[1:])
            width = (edges[1] - edges[0]) if len(edges) > 2 else 1.0
            ax.bar(centers, share, width=0.9 * width, color="tab:red")
            ax.set_ylim(0, 100)
            ax.set_ylabel("episodes that fell [%]")
        ax.set_xlabel(varies[0].name)
        ax.set_title(f"{name}: {fell.sum()} of {len(fell)} fell", fontsize=9)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    if len(varies) >= 2:
        fig.colorbar(dots, ax=list(axes[0]), label="fell [% of its runs]")
    return _save(fig, path)


def plot_heatmap(
    records: Sequence[Mapping[str, Any]], grids: Sequence[Grid], controller: str, path: str | Path
) -> Path:
    """Median IAE and the failure share over two grid axes, for one controller.

    Parameters
    ----------
    records : sequence of mapping
        The sweep's episodes.
    grids : sequence of Grid
        The grid axes (exactly two: the first along x).
    controller : str
        The controller shown.
    path : str or Path
        The image file.
    """
    if len(grids) != 2:
        raise ValueError(f"a heat map needs two grid axes, got {len(grids)}")
    plt = pyplot()
    gx, gy = grids
    mine = [r for r in records if r["controller"] == controller]
    points = grid_points(grids)  # gx slow, gy fast
    iae = np.full((gy.count, gx.count), np.nan)
    falls = np.full((gy.count, gx.count), np.nan)
    for p in range(len(points)):
        rs = [r for r in mine if r["point"] == p]
        if not rs:
            continue
        i, j = divmod(p, gy.count)
        e = np.array([r["iae"] for r in rs], dtype=float)
        med = float(np.median(e))
        iae[j, i] = math.degrees(med) if math.isfinite(med) else np.nan
        falls[j, i] = 100 * np.mean([bool(r["fell"]) for r in rs])
    xs, ys = np.array(gx.values), np.array(gy.values)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, data, title, cmap in (
        (axes[0], iae, "median IAE [deg s] (white: half or more fell)", "viridis"),
        (axes[1], falls, "episodes that fell [%]", "Reds"),
    ):
        mesh = ax.pcolormesh(xs, ys, data, shading="nearest", cmap=cmap)
        fig.colorbar(mesh, ax=ax)
        ax.set_xlabel(gx.name)
        ax.set_ylabel(gy.name)
        ax.set_title(f"{controller}: {title}", fontsize=9)
    fewest = np.where(falls == np.nanmin(falls), iae, np.nan)  # the report's best point
    if np.isfinite(fewest).any():
        row, col = (int(k) for k in np.unravel_index(np.nanargmin(fewest), iae.shape))
        for ax in axes:
            ax.plot(xs[col], ys[row], marker="*", color="white", markeredgecolor="k", markersize=12)
    fig.tight_layout()
    return _save(fig, path)


def write_plots(
    records: Sequence[Mapping[str, Any]],
    folder: str | Path,
    varies: Sequence[Vary] = (),
    grids: Sequence[Grid] = (),
) -> list[Path]:
    """Every plot that applies, into ``folder`` (created): the paths written.

    ``sweep_distributions.png`` always; ``sweep_failure_region.png`` with varied fields;
    ``sweep_heatmap_<controller>.png`` per controller with exactly two grid axes.

    Parameters
    ----------
    records : sequence of mapping
        The sweep's episodes.
    folder : str or Path
        Where the PNGs go.
    varies : sequence of Vary
        The varied fields.
    grids : sequence of Grid
        The grid axes.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = [plot_distributions(records, out / "sweep_distributions.png")]
    if varies:
        written.append(plot_failure_region(records, varies, out / "sweep_failure_region.png"))
    if len(grids) == 2:
        for name in dict.fromkeys(r["controller"] for r in records):
            written.append(plot_heatmap(records, grids, name, out / f"sweep_heatmap_{name}.png"))
    return written
