"""A Smith predictor against a PI on a process whose dead time equals its lag (L/T = 1).

Standard library only. The process is ``e^{-s} / (s + 1)`` (gain 1, time constant 1 s, dead time
1 s), run exactly at 100 Hz; a unit load enters at its input at ``t = 0``. Both controllers have
the same robustness, a maximum sensitivity Ms of 1.59:

- the SIMC PI, ``kp = 0.5``, ``Ti = 1 s`` (``robustpid.tuning.rules.simc``);
- a PI inside ``robustpid.SmithPredictor`` with the exact model, ``kp = 1.177``, ``Ti = 0.8 s``
  (tuned by ``benchmarks/bench_smith.py`` for the same Ms and the smallest load IAE).

Then the same with the process's dead time 20 % longer than the model's.

    python examples/smith_predictor.py
"""

from __future__ import annotations

import argparse
import math

from robustpid import PID, SmithPredictor

DT = 0.01  # [s]
GAIN, LAG, DELAY = 1.0, 1.0, 1.0  # the model: K, T [s], L [s]


def load_response(smith: bool, delay: float, seconds: float) -> tuple[float, float]:
    """The unit load response's IAE and peak, with or without the Smith predictor."""
    if smith:
        pid = PID(1.1771, 1.1771 / 0.8)
        controller = SmithPredictor(pid, GAIN, LAG, DELAY, DT)
    else:
        pid = PID(0.5, 0.5)
    line = [0.0] * round(delay / DT)  # the process's dead time, a whole number of steps
    decay = math.exp(-DT / LAG)
    y = iae = peak = 0.0
    for _ in range(round(seconds / DT)):
        u = controller.update(0.0, y, DT) if smith else pid.update(0.0, y, DT)
        line.append(u + 1.0)  # the load at the process input
        v = GAIN * line.pop(0)
        y = v + (y - v) * decay
        iae += abs(y) * DT
        peak = max(peak, abs(y))
    return iae, peak


def main(argv: list[str] | None = None) -> int:
    """Print the load IAE and peak of both loops, on the exact and a mismatched process."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated time [s]")
    args = parser.parse_args(argv)
    for label, delay in (("exact model", DELAY), ("dead time +20 %", 1.2 * DELAY)):
        for name, smith in (("SIMC PI", False), ("Smith predictor", True)):
            iae, peak = load_response(smith, delay, args.seconds)
            print(f"{label:<16} {name:<16} load IAE {iae:.3f}, peak {peak:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
