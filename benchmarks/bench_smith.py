"""The Smith predictor against the best SIMC PI at the same Ms, on a FOPDT plant with L/T = 1.

Run ``python benchmarks/bench_smith.py [--json PATH] [--plots DIR]``.

**The plant**: ``K e^{-L s} / (T s + 1)`` with ``K = 1``, ``T = 1 s``, ``L = 1 s`` (L/T = 1), run
exactly at ``dt = 10 ms`` (the zero-order-hold response of the lag, the delay a whole number of
samples); a unit load step at the plant input (through the delay, as
:func:`robustpid.tuning.report.robustness_report` applies it).

**The PI**: :func:`robustpid.tuning.rules.simc` with its default ``tau_c = L`` (Skogestad's
tight tuning; for a FOPDT with a fixed Ms SIMC has no other free parameter), judged by
:func:`~robustpid.tuning.report.robustness_report` (its Ms on the exact frequency response).

**The Smith predictor**: :class:`robustpid.SmithPredictor` with the exact model around a PI
whose Ms, on the same plant, equals the SIMC loop's. The Smith loop's Ms is
``max |1 / (1 + L(j w))|`` of its open loop ``L = C G / (1 + C Gm (1 - e^{-Lm s}))`` (``C`` the
PI from :func:`~robustpid.tuning.report.controller_response`, ``G`` and ``Gm`` from
:meth:`~robustpid.tuning.models.Model.frequency_response`), on a grid dense enough for the
delay; ``kp`` is found by bisection for that Ms, for each integral time ``Ti`` on a grid, and
the ``Ti`` with the smallest load IAE is kept ("best at the same Ms"). ``Ti = T``, the
textbook choice (the PI cancels the model's lag), is shown too.

**Model error**: the plant's gain, time constant and delay, each 20 % above and below the
model's (the Smith predictor's model and both PIs unchanged): the load IAE and the Ms of each
loop on the changed plant (``None`` when the loop is unstable).
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import robustpid
from robustpid import PID, SmithPredictor
from robustpid.tuning.models import FOPDT, PIDGains
from robustpid.tuning.report import controller_response, robustness_report
from robustpid.tuning.rules import simc

PLANT = FOPDT(gain=1.0, time_constant=1.0, delay=1.0)
DT = 0.01  # [s]
DURATION = 60.0  # [s] of each load response
#: The plant errors of the robustness table: (name, gain, time constant, delay) factors.
ERRORS: tuple[tuple[str, float, float, float], ...] = (
    ("exact", 1.0, 1.0, 1.0),
    ("K +20 %", 1.2, 1.0, 1.0),
    ("K -20 %", 0.8, 1.0, 1.0),
    ("T +20 %", 1.0, 1.2, 1.0),
    ("T -20 %", 1.0, 0.8, 1.0),
    ("L +20 %", 1.0, 1.0, 1.2),
    ("L -20 %", 1.0, 1.0, 0.8),
)
_W = np.logspace(-3.0, 2.5, 30_000)  # [rad/s]: 0.13 rad of delay phase per step at the top


def _plant(factors: tuple[float, float, float]) -> FOPDT:
    k, t, d = factors
    return FOPDT(PLANT.gain * k, PLANT.time_constant * t, PLANT.delay * d)


def pi_ms(gains: PIDGains, plant: FOPDT) -> float:
    """Ms of the plain PI loop on ``plant`` (exact frequency response)."""
    loop = controller_response(gains, _W) * plant.model().frequency_response(_W)
    return float(np.max(1.0 / np.abs(1.0 + loop)))


def smith_ms(gains: PIDGains, plant: FOPDT, model: FOPDT = PLANT) -> float:
    """Ms of the Smith predictor loop (model ``model``) on ``plant``."""
    c = controller_response(gains, _W)
    g = plant.model().frequency_response(_W)
    gm_delayed = model.model().frequency_response(_W)
    gm = FOPDT(model.gain, model.time_constant, 0.0).model().frequency_response(_W)
    # u = C (r - y - Gm u + Gm_delayed u): the loop seen at the plant, L = C G / (1 + C (Gm - Gmd))
    loop = c * g / (1.0 + c * (gm - gm_delayed))
    return float(np.max(1.0 / np.abs(1.0 + loop)))


def simulate(
    controller: str,
    gains: PIDGains,
    plant: FOPDT = PLANT,
    *,
    load: float = 1.0,
    setpoint: float = 0.0,
    duration: float = DURATION,
    dt: float = DT,
    model: FOPDT = PLANT,
) -> tuple[np.ndarray, np.ndarray]:
    """The loop's response from rest: ``(t, y)``, the load (or setpoint) stepped at ``t = 0``.

    ``controller`` is ``"pi"`` (the PI alone) or ``"smith"`` (the PI in a Smith predictor with
    ``model``). The plant is exact for a delay that is a whole number of ``dt``.
    """
    n_delay = round(plant.delay / dt)
    if abs(n_delay * dt - plant.delay) > 1e-9:
        raise ValueError("the plant's delay must be a whole number of steps")
    pid = PID(gains.kp, gains.ki)
    smith = (
        SmithPredictor(pid, model.gain, model.time_constant, model.delay, dt)
        if controller == "smith"
        else None
    )
    decay = math.exp(-dt / plant.time_constant)
    line = [0.0] * n_delay
    x = 0.0
    n = round(duration / dt)
    ys = np.empty(n + 1)
    for k in range(n + 1):
        ys[k] = x
        u = smith.update(setpoint, x, dt) if smith is not None else pid.update(setpoint, x, dt)
        line.append(u + load)
        v = plant.gain * line.pop(0)
        x = v + (x - v) * decay
        if not math.isfinite(x) or abs(x) > 1e6:
            ys[k + 1 :] = math.inf
            break
    return np.arange(n + 1) * dt, ys


def load_iae(controller: str, gains: PIDGains, plant: FOPDT = PLANT) -> float | None:
    """IAE of the unit load response [output units s]; ``None`` if it grows without bound."""
    _, y = simulate(controller, gains, plant)
    if not np.all(np.isfinite(y)) or abs(y[-1]) > 0.01:
        return None
    return float(np.sum(np.abs(y)) * DT)


def tune_smith(target_ms: float, ti: float) -> PIDGains:
    """The Smith predictor's PI with integral time ``ti`` whose Ms is ``target_ms``."""
    lo, hi = 1e-3, 100.0  # kp bracket: Ms rises with kp
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if smith_ms(PIDGains.from_standard(mid, ti), PLANT) < target_ms:
            lo = mid
        else:
            hi = mid
    return PIDGains.from_standard(lo, ti, rule="smith")


def measure(ti_grid: Sequence[float] = (0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2)) -> dict[str, Any]:
    """The comparison: SIMC, the Smith predictor at the same Ms (Ti = T and the best Ti)."""
    gains_simc = simc(PLANT)
    report = robustness_report(PLANT.model(), gains_simc, sample_time=DT, duration=DURATION)
    target = report.ms
    candidates = []
    for ti in ti_grid:
        g = tune_smith(target, ti)
        candidates.append((load_iae("smith", g), ti, g))
    stable = [(iae, ti, g) for iae, ti, g in candidates if iae is not None]
    best = min(stable, key=lambda c: c[0])
    textbook = tune_smith(target, PLANT.time_constant)
    loops = {
        "simc_pi": ("pi", gains_simc),
        "smith_ti_T": ("smith", textbook),
        "smith_best": ("smith", best[2]),
    }
    rows = []
    for label, k, t, d in ERRORS:
        plant = _plant((k, t, d))
        row: dict[str, Any] = {"plant": label}
        for name, (kind, gains) in loops.items():
            iae = load_iae(kind, gains, plant)
            ms = pi_ms(gains, plant) if kind == "pi" else smith_ms(gains, plant)
            row[name] = {"load_iae": iae, "ms": ms if iae is not None else None}
        rows.append(row)
    return {
        "plant": {"gain": PLANT.gain, "time_constant": PLANT.time_constant, "delay": PLANT.delay},
        "dt": DT,
        "ms_target": target,
        "simc_report_load_iae": report.load["iae"],
        "gains": {name: {"kp": g.kp, "ki": g.ki, "ti": g.ti} for name, (_, g) in loops.items()},
        "ti_scan": [{"ti": ti, "load_iae": iae, "kp": g.kp} for iae, ti, g in candidates],
        "rows": rows,
    }


def _fmt(v: float | None, spec: str) -> str:
    return "unstable" if v is None else format(v, spec)


def format_table(report: dict[str, Any]) -> str:
    """The tables the README shows."""
    g = report["gains"]
    lines = [
        f"FOPDT K = 1, T = 1 s, L = 1 s; Ms of every loop on the exact plant: "
        f"{report['ms_target']:.3f}",
        f"{'loop':<12} {'kp':>7} {'Ti [s]':>7}",
    ]
    for name in ("simc_pi", "smith_ti_T", "smith_best"):
        lines.append(f"{name:<12} {g[name]['kp']:>7.4f} {g[name]['ti']:>7.3f}")
    lines.append("")
    lines.append(
        f"{'plant':<9} " + " ".join(f"{n + ' IAE':>15} {'Ms':>6}" for n in ("simc_pi", "smith_ti_T",
                                                                              "smith_best"))
    )  # fmt: skip
    for row in report["rows"]:
        cells = []
        for name in ("simc_pi", "smith_ti_T", "smith_best"):
            iae, ms = _fmt(row[name]["load_iae"], ".3f"), _fmt(row[name]["ms"], ".2f")
            cells.append(f"{iae:>15} {ms:>6}")
        lines.append(f"{row['plant']:<9} " + " ".join(cells))
    return "\n".join(lines)


def plot(report: dict[str, Any], directory: Path) -> Path:
    """Load and setpoint responses of the three loops on the exact plant."""
    from robustpid.plotting import pyplot

    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for name, kind in (("simc_pi", "pi"), ("smith_ti_T", "smith"), ("smith_best", "smith")):
        g = report["gains"][name]
        gains = PIDGains(g["kp"], g["ki"])
        t, y = simulate(kind, gains, duration=15.0)
        ax1.plot(t, y, label=f"{name} (kp {g['kp']:.3f}, Ti {g['ti']:.2f} s)")
        t, y = simulate(kind, gains, load=0.0, setpoint=1.0, duration=15.0)
        ax2.plot(t, y, label=name)
    ax1.set_title(f"Unit load step at the plant input (Ms = {report['ms_target']:.2f} each)")
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("output")
    ax1.legend(fontsize=8)
    ax2.set_title("Unit setpoint step")
    ax2.set_xlabel("time [s]")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "smith_predictor.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Run the comparison and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", default=None, help="write the figures to this JSON file")
    parser.add_argument("--plots", default=None, help="write the plot into this folder")
    args = parser.parse_args(argv)
    report = measure()
    print(f"robustpid {robustpid.__version__}: Smith predictor against SIMC at the same Ms")
    print(format_table(report))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    if args.plots:
        print(f"plot: {plot(report, Path(args.plots))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
