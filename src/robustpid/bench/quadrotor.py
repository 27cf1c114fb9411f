"""The quadrotor benchmark: waypoint tracking under gusts, over several seeds.

Each episode flies the ``square`` scenario of
:func:`robustpid.sim.vehicle_setups.quadrotor_scenario` (1 m sides at up to 0.5 m/s, 2 s at
each corner, 21 s) under the full
cascade, in a horizontal gust of the condition's strength (Gauss-Markov, 2 s correlation, in x
and y); the seed draws the gust and the sensor noise. Per episode:

- ``rms_position_error_m``, ``max_position_error_m``: the distance between position and
  setpoint over the whole run [m];
- ``settling_time_s``: after the setpoint stops on each corner, the time until the position
  error falls within :data:`SETTLE_TOLERANCE_M` and stays there until the setpoint moves on
  (the dwell's length if it never does); the episode's median over the corners [s];
- ``crashed``: as the controller's metrics define it.

Reported: the median over episodes with a 95 % percentile-bootstrap interval
(:func:`robustpid.bench.metrics.bootstrap_median`), and the number of crashes.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robustpid import _validate
from robustpid._files import atomic_path
from robustpid.analysis.samples import settling_after_events
from robustpid.bench.metrics import bootstrap_median

if TYPE_CHECKING:
    from robustpid.sim.core import SimResult

__all__ = ["CONDITIONS", "SETTLE_TOLERANCE_M", "format_quadrotor_bench", "run_quadrotor_bench"]

#: Gust strengths of the table's rows [m/s rms].
CONDITIONS: tuple[float, ...] = (0.0, 1.0, 2.0)
#: The settling band [m].
SETTLE_TOLERANCE_M = 0.1

_METRICS = ("rms_position_error_m", "max_position_error_m", "settling_time_s")


def _settling(t: np.ndarray, err: np.ndarray, arrivals: list[float], dwell: float) -> float:
    # within the band until the dwell ends (the sample at its end excluded), 0 if inside all the
    # dwell; the dwell's length for a corner where it never settles
    times = settling_after_events(
        t,
        err,
        arrivals,
        band=SETTLE_TOLERANCE_M,
        window=dwell,
        include_end=False,
        zero_if_inside=True,
    )
    return float(np.median([dwell if math.isinf(s) else s for s in times]))


def _position_error(result: SimResult, name: str) -> np.ndarray:
    return np.sqrt(
        sum((result.signals[f"{name}.{a}_sp"] - result.state(a)) ** 2 for a in ("x", "y", "z"))
    )


def _episode(sigma: float, seed: int) -> tuple[dict[str, Any], SimResult]:
    from robustpid.sim.vehicle_setups import quadrotor_scenario, square_path

    sim, x0, seconds = quadrotor_scenario("square", seed, gust_sigma=sigma)
    result = sim.run(seconds, x0)
    ctrl = sim.controllers[0]
    m = ctrl.metrics(result)  # type: ignore[attr-defined]
    err = _position_error(result, ctrl.name)
    path = square_path()
    dwell = path.end - path.arrivals[-1]
    return {
        "rms_position_error_m": m["rms_position_error_m"],
        "max_position_error_m": m["max_position_error_m"],
        "settling_time_s": _settling(result.t, err, path.arrivals, dwell),
        "crashed": bool(m["crashed"]),
        "wall_s": result.wall_s,
    }, result


def run_quadrotor_bench(seeds: int = 10, plots: str | Path | None = None) -> dict[str, Any]:
    """Run every condition of :data:`CONDITIONS` over ``seeds`` episodes.

    Parameters
    ----------
    seeds : int
        Episodes per condition (seeds ``0 .. seeds - 1``, the same for every condition).
    plots : str, Path or None
        A folder (created if needed) for the PNGs of seed 0: ``quadrotor_gusts.png`` (the paths
        seen from above and the position error, every gust level) and ``quadrotor_gust_G.png``
        per gust level ``G`` (positions, tilt and rotor commands); ``None``: no plots.

    Returns
    -------
    dict
        ``{"scenario": ..., "seeds": n, "settle_tolerance_m": ..., "rows": [{"gust_rms_m_s":
        sigma, "rms_position_error_m": {"median", "lo", "hi"}, "max_position_error_m": {...},
        "settling_time_s": {...}, "crashes": k, "episodes": n}, ...], "wall_s": ...}``, and
        ``"plots"``: the files written (when ``plots`` is given).
    """
    seeds = _validate.integer("seeds", seeds, minimum=1)
    wall0 = time.perf_counter()
    rows = []
    firsts: dict[float, SimResult] = {}
    for sigma in CONDITIONS:
        episodes = []
        for seed in range(seeds):
            figures, result = _episode(sigma, seed)
            episodes.append(figures)
            if seed == 0:
                firsts[sigma] = result
        row: dict[str, Any] = {"gust_rms_m_s": sigma}
        for key in _METRICS:
            row[key] = bootstrap_median([e[key] for e in episodes])
        row["crashes"] = sum(e["crashed"] for e in episodes)
        row["episodes"] = len(episodes)
        rows.append(row)
    report: dict[str, Any] = {
        "scenario": "square: 1 m sides at up to 0.5 m/s, 2 s at each corner, gust in x and y",
        "seeds": seeds,
        "settle_tolerance_m": SETTLE_TOLERANCE_M,
        "rows": rows,
        "wall_s": time.perf_counter() - wall0,
    }
    if plots is not None:
        report["plots"] = [str(p) for p in _plot(Path(plots), firsts)]
    return report


def _plot(out: Path, runs: dict[float, SimResult]) -> list[Path]:
    from robustpid.plotting import plot_quadrotor, pyplot

    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    fig, (top, err_ax) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1, 1.6]})
    for k, (sigma, res) in enumerate(runs.items()):
        name = next(key[:-5] for key in res.signals if key.endswith(".x_sp"))
        if k == 0:
            top.plot(res.signals[f"{name}.x_sp"], res.signals[f"{name}.y_sp"], "k--", lw=1.0)
        top.plot(res.state("x"), res.state("y"), lw=1.1, label=f"gust {sigma:g} m/s rms")
        err_ax.plot(res.t, _position_error(res, name), lw=1.0, label=f"gust {sigma:g} m/s rms")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("seen from above (dashed: the setpoint)", fontsize=10)
    top.legend(fontsize=8)
    top.grid(alpha=0.3)
    err_ax.axhline(SETTLE_TOLERANCE_M, color="k", ls=":", lw=0.8)
    err_ax.set_xlabel("time [s]")
    err_ax.set_ylabel("position error [m]")
    err_ax.set_title(
        f"distance to the setpoint (dotted: the {100 * SETTLE_TOLERANCE_M:.0f} cm band)",
        fontsize=10,
    )
    err_ax.legend(fontsize=8)
    err_ax.grid(alpha=0.3)
    fig.suptitle("Quadrotor waypoint tracking in gusts: the square, seed 0")
    fig.tight_layout()
    overview = out / "quadrotor_gusts.png"
    with atomic_path(overview) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    written = [overview]
    for sigma, res in runs.items():
        air = "still air" if sigma == 0 else f"a {sigma:g} m/s rms gust"
        title = f"quadrotor: the square in {air}, seed 0"
        written.append(plot_quadrotor(res, out / f"quadrotor_gust_{sigma:g}.png", title=title))
    return written


def _cell(stat: dict[str, float | None], digits: int) -> str:
    med, lo, hi = stat["median"], stat["lo"], stat["hi"]
    if med is None or not math.isfinite(med):
        return "n/a"
    if lo is None or hi is None:
        return f"{med:.{digits}f}"
    return f"{med:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def format_quadrotor_bench(report: dict[str, Any]) -> str:
    """The report of :func:`run_quadrotor_bench` as a markdown table (median [95 % CI])."""
    lines = [
        f"Quadrotor waypoint tracking ({report['scenario']}); median [95 % bootstrap CI] over "
        f"{report['seeds']} seeds; settling to {100 * report['settle_tolerance_m']:.0f} cm.",
        "",
        "| gust [m/s rms] | RMS error [m] | max error [m] | settling [s] | crashes |",
        "|---:|---:|---:|---:|---:|",
    ]
    for row in report["rows"]:
        lines.append(
            f"| {row['gust_rms_m_s']:.1f} | {_cell(row['rms_position_error_m'], 3)} "
            f"| {_cell(row['max_position_error_m'], 3)} | {_cell(row['settling_time_s'], 2)} "
            f"| {row['crashes']}/{row['episodes']} |"
        )
    return "\n".join(lines)
