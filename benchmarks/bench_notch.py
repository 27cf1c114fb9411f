"""Cost of one tick of the dynamic notch [us] at 1 kHz, against a plain Notch in the same run.

Run ``python benchmarks/bench_notch.py [--samples N] [--json PATH]``. A report, not a test: it
always exits with status 0.

Every contender filters the same pre-generated gyro-like signal (a 250 Hz line sweeping +-40 Hz,
plus noise) at ``dt = 1 ms`` with 5 % jitter. Contenders are timed interleaved round-robin, each
repeat on a fresh instance with the garbage collector off, and the best repeat is kept (noise on
a shared machine only slows a run down). The figures include the Python loop and the call.

Contenders: (a) :class:`robustpid.filters.Notch` at a fixed centre; (b) DynamicNotch from the
motor speed (``center_hz=`` each tick), one stage; (c) the same with three harmonics; (d)
DynamicNotch from the spectrum with 13 bins (200 .. 450 Hz at 20 Hz: bench_vibration.py's); (e)
the spectrum with 21 bins (100 .. 400 Hz, the default resolution); (f) with 40 bins.
Target: at most 20 us per tick for the standard-library form.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import platform
import random
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve()
try:
    import robustpid  # noqa: F401
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(HERE.parents[1] / "src"))

from robustpid.filters import DynamicNotch, Notch  # noqa: E402

TARGET_US = 20.0


def _signal(n: int) -> tuple[list[float], list[float], list[float]]:
    rng = random.Random(0)
    xs, dts, fs = [], [], []
    phase = 0.0
    for k in range(n):
        dt = 1e-3 * (1.0 + 0.05 * rng.uniform(-1.0, 1.0))
        f = 250.0 + 40.0 * math.sin(2.0 * math.pi * 0.5 * k * 1e-3)
        phase += 2.0 * math.pi * f * dt
        xs.append(math.sin(phase) + 0.1 * rng.gauss(0.0, 1.0))
        dts.append(dt)
        fs.append(f)
    return xs, dts, fs


def _runners() -> dict[str, Callable[[list[float], list[float], list[float]], float]]:
    def notch(xs: list[float], dts: list[float], fs: list[float]) -> float:
        apply = Notch(250.0, 250.0 / 3.0).apply
        t0 = time.perf_counter()
        for x, dt in zip(xs, dts, strict=True):
            apply(x, dt)
        return time.perf_counter() - t0

    def motor(harmonics: int) -> Callable[[list[float], list[float], list[float]], float]:
        def run(xs: list[float], dts: list[float], fs: list[float]) -> float:
            apply = DynamicNotch(100.0, 400.0, harmonics=harmonics).apply
            t0 = time.perf_counter()
            for x, dt, f in zip(xs, dts, fs, strict=True):
                apply(x, dt, center_hz=f)
            return time.perf_counter() - t0

        return run

    def spectrum(
        lo: float, hi: float, resolution: float
    ) -> Callable[[list[float], list[float], list[float]], float]:
        def run(xs: list[float], dts: list[float], fs: list[float]) -> float:
            apply = DynamicNotch(lo, hi, resolution_hz=resolution).apply
            t0 = time.perf_counter()
            for x, dt in zip(xs, dts, strict=True):
                apply(x, dt)
            return time.perf_counter() - t0

        return run

    return {
        "(a) Notch, fixed centre": notch,
        "(b) DynamicNotch, motor speed, 1 stage": motor(1),
        "(c) DynamicNotch, motor speed, 3 harmonics": motor(3),
        "(d) DynamicNotch, spectrum, 13 bins": spectrum(200.0, 450.0, 20.0),
        "(e) DynamicNotch, spectrum, 21 bins": spectrum(100.0, 400.0, 15.0),
        "(f) DynamicNotch, spectrum, 40 bins": spectrum(100.0, 400.0, 300.0 / 39.0),
    }


def measure(samples: int = 5000, repeats: int = 5) -> dict[str, float]:
    """Best time per tick [us] of each contender."""
    xs, dts, fs = _signal(samples)
    runners = _runners()
    names = list(runners)
    best = dict.fromkeys(names, math.inf)
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for r in range(repeats):
            order = names[r % len(names) :] + names[: r % len(names)]
            for name in order:
                best[name] = min(best[name], runners[name](xs, dts, fs) / samples * 1e6)
    finally:
        if gc_was:
            gc.enable()
    return best


def main() -> int:
    """Time the contenders and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=5000)
    parser.add_argument("--json", type=Path, default=None, metavar="PATH")
    args = parser.parse_args()
    best = measure(args.samples)
    base = best["(a) Notch, fixed centre"]
    print(f"Python {platform.python_version()}, {args.samples} ticks at 1 kHz (5 % jitter)\n")
    print("| contender | us per tick | vs Notch | target | verdict |")
    print("|---|---:|---:|---:|---|")
    rows: dict[str, Any] = {}
    for name, us in best.items():
        verdict = "met" if us <= TARGET_US else "MISSED"
        print(f"| {name} | {us:.2f} | {us / base:.1f}x | {TARGET_US:g} | {verdict} |")
        rows[name] = {"us_per_tick": us, "ratio_to_notch": us / base}
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
