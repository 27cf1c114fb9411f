"""The estimators of robustpid.filters on simulated sensors: a rate, an angle, an attitude.

Standard library only. A pendulum-like angle swings as ``0.3 sin(2 pi 0.7 t)`` rad, read at
1 kHz by a 4096-count encoder (rounded to the nearest count), a gyro with 0.05 rad/s of noise and
a 0.01 rad/s bias, and an accelerometer's tilt with 0.02 rad of noise:

- the rate of the encoder's angle by finite differences and by a 20 Hz ``RateEstimator``;
- the angle from the noisy tilt and the biased gyro by a ``ComplementaryFilter`` (0.2 s), with
  and without its bias estimate;
- the attitude of a body turning at a constant rate about a tilted axis by an
  ``AttitudeComplementaryFilter``, against the analytic rotation.

    python examples/estimators.py --seconds 10
"""

from __future__ import annotations

import argparse
import math
import random

from robustpid.filters import AttitudeComplementaryFilter, ComplementaryFilter, RateEstimator

DT = 0.001  # [s] the sensors' period (1 kHz)
COUNT = 2.0 * math.pi / 4096  # [rad] one encoder count


def rms(values: list[float]) -> float:
    """The root mean square of ``values``."""
    return math.sqrt(sum(v * v for v in values) / len(values))


def tilt_deg(q: tuple[float, float, float, float]) -> float:
    """The angle between the body's up and the world's up [deg]."""
    _, x, y, _ = q
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))))


def main(argv: list[str] | None = None) -> int:
    """Run the three estimators for ``--seconds`` and print their errors."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated time [s]")
    args = parser.parse_args(argv)
    rng = random.Random(1)
    w = 2.0 * math.pi * 0.7  # [rad/s]

    rate_est = RateEstimator(bandwidth_hz=20.0)
    plain = ComplementaryFilter(time_constant=0.2)
    debiased = ComplementaryFilter(time_constant=0.2, bias_time_constant=2.0)
    err_diff, err_est, err_plain, err_debiased = [], [], [], []
    previous = None
    n = round(args.seconds / DT)
    for k in range(n):
        t = k * DT
        angle, rate = 0.3 * math.sin(w * t), 0.3 * w * math.cos(w * t)
        encoder = round(angle / COUNT) * COUNT
        gyro = rate + 0.01 + rng.gauss(0.0, 0.05)
        tilt = angle + rng.gauss(0.0, 0.02)
        diff = 0.0 if previous is None else (encoder - previous) / DT
        previous = encoder
        estimate = rate_est.update(encoder, DT)
        a_plain = plain.update(tilt, gyro, DT)
        a_debiased = debiased.update(tilt, gyro, DT)
        if t >= 5.0 or (t >= 1.0 and args.seconds < 6.0):  # after the start's transients
            err_diff.append(diff - rate)
            err_est.append(estimate - rate)
            err_plain.append(a_plain - angle)
            err_debiased.append(a_debiased - angle)
    print(f"rate rms error: differences {rms(err_diff):.4f} rad/s, "
          f"RateEstimator {rms(err_est):.4f} rad/s")  # fmt: skip
    print(f"angle rms error: complementary {rms(err_plain):.5f} rad, "
          f"with bias estimate {rms(err_debiased):.5f} rad (gyro bias estimated "
          f"{debiased.bias:.4f} rad/s)")  # fmt: skip

    # the attitude: a constant body rate about a tilted axis (gyro only: the exact rotation),
    # then 2 s at rest with the accelerometer showing level: the tilt relaxes with tau = 0.5 s
    omega = (0.4, -0.3, 0.8)  # [rad/s]
    f = AttitudeComplementaryFilter(time_constant=0.5, initial=(1.0, 0.0, 0.0, 0.0))
    speed = math.sqrt(sum(c * c for c in omega))
    seconds = min(args.seconds, 5.0)
    for _ in range(round(seconds / DT)):
        f.update(None, omega, DT)
    h = 0.5 * speed * seconds
    truth = (math.cos(h), *(math.sin(h) * c / speed for c in omega))
    sign = 1.0 if sum(a * b for a, b in zip(f.quaternion, truth, strict=True)) >= 0 else -1.0
    off = max(abs(a - sign * b) for a, b in zip(f.quaternion, truth, strict=True))
    tilt = tilt_deg(f.quaternion)
    print(f"attitude after {seconds:g} s at a constant rate: {off:.1e} from the analytic "
          f"quaternion; roll {math.degrees(f.roll):.2f} deg, pitch {math.degrees(f.pitch):.2f} "
          "deg")  # fmt: skip
    for _ in range(2000):
        f.update((0.0, 0.0, 9.80665), (0.0, 0.0, 0.0), DT)
    print(f"after 2 s at rest, level: tilt {tilt_deg(f.quaternion):.3f} deg "
          f"(from {tilt:.2f} deg)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
