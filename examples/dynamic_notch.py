"""A gyro with a motor line that sweeps with the throttle: a static notch, and two dynamic ones.

Standard library only. A synthetic 1 kHz gyro (with 10 % dt jitter) reads a slow manoeuvre (a
2 Hz, 0.5 rad/s rate), a motor vibration line sweeping from 150 to 350 Hz (0.3 rad/s) and white
noise. Three filters clean it: a static Notch at 250 Hz, a DynamicNotch finding the line in the
gyro's spectrum, and a DynamicNotch told the motor frequency. Printed: the vibration left in
each (the rms of filtered minus true rate over the second half) and where each centre ended.

    python examples/dynamic_notch.py --seconds 4
"""

from __future__ import annotations

import argparse
import math
import random

from robustpid.filters import DynamicNotch, Notch


def main(argv: list[str] | None = None) -> int:
    """Filter the synthetic gyro for ``--seconds`` and print the residual vibration."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated time [s]")
    args = parser.parse_args(argv)

    rng = random.Random(0)
    static = Notch(250.0, 250.0 / 3.0)
    spectrum = DynamicNotch(100.0, 400.0, q=3.0, resolution_hz=20.0, initial_hz=250.0)
    motor = DynamicNotch(100.0, 400.0, q=3.0, initial_hz=250.0)
    t = phase = 0.0
    sums = {"no notch": 0.0, "static notch": 0.0, "spectrum": 0.0, "motor speed": 0.0}
    count = 0
    while t < args.seconds:
        dt = 0.001 * (1.0 + 0.1 * rng.uniform(-1.0, 1.0))
        t += dt
        motor_hz = 150.0 + 200.0 * t / args.seconds
        phase += 2.0 * math.pi * motor_hz * dt
        rate = 0.5 * math.sin(2.0 * math.pi * 2.0 * t)
        gyro = rate + 0.3 * math.sin(phase) + 0.01 * rng.gauss(0.0, 1.0)
        outs = {
            "no notch": gyro,
            "static notch": static.apply(gyro, dt),
            "spectrum": spectrum.apply(gyro, dt),
            "motor speed": motor.apply(gyro, dt, center_hz=motor_hz),
        }
        if t > 0.5 * args.seconds:
            count += 1
            for name, y in outs.items():
                sums[name] += (y - rate) ** 2
    print(f"line {150:.0f} -> {350:.0f} Hz in {args.seconds:g} s; vibration left, second half:")
    for name, total in sums.items():
        print(f"  {name:13s} {math.sqrt(total / max(count, 1)):.4f} rad/s rms")
    print(
        f"spectrum notch centre {spectrum.center_hz:.0f} Hz, motor notch centre "
        f"{motor.center_hz:.0f} Hz (line at {motor_hz:.0f} Hz)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
