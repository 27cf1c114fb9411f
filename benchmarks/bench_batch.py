"""Cost of a BatchPID update per controller [ns], against a bare numpy PID and N scalar PIDs.

Run ``python benchmarks/bench_batch.py [--quick] [--json PATH]``. It is a report, not a test: it
always exits with status 0, and prints whether each target of the batch controller was met.

Every contender advances its controllers through the same pre-generated measurements (a noisy
sine per row, a different phase in each row, around the setpoint) with ``dt = 1 ms``. The
contenders are timed in one process, interleaved round-robin (the first one rotates at each
repeat), each repeat on a fresh instance with the garbage collector off, and the best repeat is
kept: on a shared machine the minimum is the figure that noise can only inflate.

Contenders:

(a) a bare numpy clamp PID at N = 10,000: the fewest array operations a PID with output limits
    and a clamped integral can take (no fault handling, no copy of the inputs, no options): the
    baseline of the ratios;
(b) ``BatchPID`` at N = 10,000 with output limits and clamp anti-windup (the defaults);
(c) ``BatchPID`` at N = 10,000 with every option of ``benchmarks/bench_update.py``'s row (f) on
    (back-calculation, integral limits, derivative low-pass, slew limit, feed-forward, setpoint
    weight, stall detection, clamped dt policy);
(d) N = 1,000 scalar ``PID``s (output limits and clamp), one ``update`` each per step;
(e) ``BatchPID`` at N = 1,000 in the configuration of (d), whose commands it is checked to
    equal, bit for bit, below the table;
(a2) the bare numpy PID of (a) at N = 1,000: at this size every numpy call costs about a
    microsecond whatever it computes, so (a2) against (d) is the most any numpy form of the law
    could gain over the scalar PIDs here (shown for information).

Targets: (b) <= 10 ns per controller-update, (c) <= 25 ns, and (e) >= 30 times faster than (d).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve()

try:
    import robustpid
except ImportError:  # run from a checkout without installing: use the src layout next door
    sys.path.insert(0, str(HERE.parents[1] / "src"))
    import robustpid

from robustpid.batch import BatchPID  # noqa: E402 (after the path is set)

KP, KI, KD = 2.0, 1.0, 0.1
LIMITS = (-1.0, 1.0)
SETPOINT = 0.5
DT = 1e-3  # [s]
BIG, SMALL = 10_000, 1_000  # controllers
EVERY_OPTION: dict[str, Any] = {
    "output_limits": LIMITS,
    "anti_windup": "back_calculation",
    "integral_limits": (-1.0, 1.0),
    "derivative_cutoff_hz": 50.0,
    "output_rate_limit": 1000.0,
    "feedforward": 0.1,
    "setpoint_weight": 0.8,
    "max_dt": 0.1,
    "dt_policy": "clamped",
    "dt_limits": (0.0005, 0.002),
}
#: the targets: (b) and (c) in ns per controller-update at most, (e) a speed-up at least
TARGETS = {"b": 10.0, "c": 25.0, "e": 30.0}


class NumpyClampPID:
    """The bare numpy PID of row (a): P, I clamped to the headroom, D on measurement, limits.

    Parameters
    ----------
    n : int
        The number of controllers.
    """

    def __init__(self, n: int) -> None:
        self.integral = np.zeros(n)
        self.prev: np.ndarray | None = None

    def update(self, setpoint: float, measurement: np.ndarray, dt: float) -> np.ndarray:
        """One step of every controller.

        Parameters
        ----------
        setpoint : float
            The target.
        measurement : numpy.ndarray
            The measured values.
        dt : float
            The time step [s].
        """
        lo, hi = LIMITS
        error = setpoint - measurement
        prev = measurement if self.prev is None else self.prev
        pd = KP * error + KD * ((prev - measurement) / dt)
        self.prev = measurement
        integral = self.integral + KI * error * dt
        np.maximum(integral, lo - pd, out=integral)
        np.minimum(integral, hi - pd, out=integral)
        self.integral = integral
        u = pd + integral
        np.maximum(u, lo, out=u)
        np.minimum(u, hi, out=u)
        return u


class ScalarPIDs:
    """Row (d): ``n`` scalar PIDs, each updated with its own measurement.

    Parameters
    ----------
    n : int
        The number of controllers.
    """

    def __init__(self, n: int) -> None:
        self.pids = [robustpid.PID(KP, KI, KD, output_limits=LIMITS) for _ in range(n)]

    def update(self, setpoint: float, measurement: list[float], dt: float) -> list[float]:
        """One step of every controller.

        Parameters
        ----------
        setpoint : float
            The target.
        measurement : list of float
            The measured values, one per controller.
        dt : float
            The time step [s].
        """
        return [pid.update(setpoint, m, dt) for pid, m in zip(self.pids, measurement, strict=True)]


@dataclass(frozen=True)
class Contender:
    """One row of the table: how to build it, how many controllers, and its inputs' form."""

    key: str
    label: str
    make: Callable[[], Any]
    n: int
    lists: bool = False  # the scalar PIDs take Python lists


def measurements(n: int, steps: int, seed: int = 1) -> list[np.ndarray]:
    """``steps`` arrays of ``n`` measurements: a noisy 1 Hz sine per row, phases spread."""
    rng = np.random.default_rng(seed)
    phase = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    w = 2.0 * math.pi * 1.0
    return [
        SETPOINT + 1.5 * np.sin(w * k * DT + phase) + rng.normal(0.0, 0.02, n) for k in range(steps)
    ]


def contenders() -> list[Contender]:
    """The rows of the table."""
    return [
        Contender("a", f"bare numpy clamp PID, N = {BIG:,}", lambda: NumpyClampPID(BIG), BIG),
        Contender(
            "b",
            f"BatchPID, limits + clamp, N = {BIG:,}",
            lambda: BatchPID(KP, KI, KD, n=BIG, output_limits=LIMITS),
            BIG,
        ),
        Contender(
            "c",
            f"BatchPID, every option on, N = {BIG:,}",
            lambda: BatchPID(KP, KI, KD, n=BIG, **EVERY_OPTION),
            BIG,
        ),
        Contender(
            "d", f"{SMALL:,} scalar PIDs, limits + clamp", lambda: ScalarPIDs(SMALL), SMALL, True
        ),
        Contender(
            "e",
            f"BatchPID, limits + clamp, N = {SMALL:,}",
            lambda: BatchPID(KP, KI, KD, n=SMALL, output_limits=LIMITS),
            SMALL,
        ),
        Contender(
            "a2", f"bare numpy clamp PID, N = {SMALL:,}", lambda: NumpyClampPID(SMALL), SMALL
        ),
    ]


def _run_once(row: Contender, inputs: Sequence[Any]) -> int:
    """Time one fresh instance through ``inputs`` [ns in total]."""
    obj = row.make()
    update = obj.update
    gc_was_on = gc.isenabled()
    gc.disable()
    try:
        t0 = time.perf_counter_ns()
        for m in inputs:
            update(SETPOINT, m, DT)
        return time.perf_counter_ns() - t0
    finally:
        if gc_was_on:
            gc.enable()


def benchmark(rows: list[Contender], steps: int, repeats: int) -> dict[str, float]:
    """Best ns per controller-update of each row, over ``repeats`` interleaved rounds."""
    inputs: dict[str, Sequence[Any]] = {}
    for row in rows:
        arrays = measurements(row.n, steps)
        inputs[row.key] = [a.tolist() for a in arrays] if row.lists else arrays
        _run_once(row, inputs[row.key][: min(steps, 50)])  # warm up
    best = {row.key: math.inf for row in rows}
    for rep in range(repeats):
        start = rep % len(rows)
        for row in [*rows[start:], *rows[:start]]:
            ns = _run_once(row, inputs[row.key]) / (steps * row.n)
            best[row.key] = min(best[row.key], ns)
    return best


def same_commands(steps: int) -> bool:
    """Whether (e) returns exactly the commands of (d), step by step, over ``steps`` steps."""
    arrays = measurements(SMALL, steps)
    batch = BatchPID(KP, KI, KD, n=SMALL, output_limits=LIMITS)
    scalar = ScalarPIDs(SMALL)
    for m in arrays:
        if not np.array_equal(
            batch.update(SETPOINT, m, DT), scalar.update(SETPOINT, m.tolist(), DT)
        ):
            return False
    return True


def report(
    rows: Sequence[Contender],
    best: dict[str, float],
    same: bool,
    checked: int,
    steps: int,
    repeats: int,
) -> dict[str, Any]:
    """Print the markdown table and the verdicts; return the same figures for ``--json``."""
    base = best["a"]
    print(
        f"Python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}: "
        f"best of {repeats} x {steps} steps, dt = {DT} s\n"
    )
    print("| contender | ns per controller-update | ratio to (a) |")
    print("|---|---:|---:|")
    results = []
    for row in rows:
        ns = best[row.key]
        print(f"| ({row.key}) {row.label} | {ns:.2f} | {ns / base:.2f}x |")
        results.append(
            {"key": row.key, "contender": row.label, "n": row.n, "ns": ns, "ratio_to_a": ns / base}
        )
    print()
    print(f"(e) equals (d), bit for bit, over {checked} steps: {'yes' if same else 'NO'}")
    speedup = best["d"] / best["e"]
    ceiling = best["d"] / best["a2"]
    verdicts = {
        "b": best["b"] <= TARGETS["b"],
        "c": best["c"] <= TARGETS["c"],
        "e": speedup >= TARGETS["e"],
    }
    shown = {"b": f"{best['b']:.2f} ns", "c": f"{best['c']:.2f} ns", "e": f"{speedup:.1f}x"}
    rules = {"b": "<= 10 ns", "c": "<= 25 ns", "e": ">= 30x (d)"}
    for key in ("b", "c", "e"):
        print(f"Target ({key}) {rules[key]}: {shown[key]}, {'MET' if verdicts[key] else 'MISSED'}")
    print(f"(for scale: the bare numpy PID at N = {SMALL:,}, (a2), is {ceiling:.1f}x (d))")
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "steps": steps,
        "repeats": repeats,
        "dt": DT,
        "results": results,
        "speedup_e_over_d": speedup,
        "speedup_a2_over_d": ceiling,
        "same_commands_e_d": same,
        "targets": {
            "b_max_ns": {"target": TARGETS["b"], "met": verdicts["b"]},
            "c_max_ns": {"target": TARGETS["c"], "met": verdicts["c"]},
            "e_min_speedup": {"target": TARGETS["e"], "met": verdicts["e"]},
        },
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="fewer steps and repeats (a smoke run)"
    )
    parser.add_argument(
        "--json", type=Path, default=None, help="also write the figures to this file"
    )
    args = parser.parse_args(argv)
    steps, repeats = (20, 2) if args.quick else (200, 7)
    rows = contenders()
    best = benchmark(rows, steps, repeats)
    checked = min(steps, 100)
    figures = report(rows, best, same_commands(checked), checked, steps, repeats)
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
