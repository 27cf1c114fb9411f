"""Gain scheduling on the battery voltage: a Crazyflie's height loop as its battery sags.

Standard library only. As the battery discharges, the motors give less thrust per command (here
30 % less by the end of the flight), so the loop's gain falls with it. The scheduled controller
reads the battery voltage each tick and takes gains from a table over it (the design's gains
divided by the thrust fraction, which goes as the voltage squared), changed without a bump. Two
bad readings of the voltage monitor (a NaN, and 0 V from a loose connector) hold the last gains
and count a fault; the command goes on. Both loops fly the same flight: take off to 1 m, then
a step to 1.5 m near the end, and the example prints each one's overshoot of that step.

    python examples/gain_schedule.py --seconds 40
"""

from __future__ import annotations

import argparse
import math

from robustpid import PID, GainSchedule
from robustpid.plants import Altitude, AltitudeParams

PHYSICS_DT = 0.001  # [s]
CONTROL_EVERY = 10  # physics steps per control tick (100 Hz)
FULL_V = 4.2  # [V] a charged 1-cell battery


def voltage(params: AltitudeParams, t: float) -> float:
    """The battery voltage at ``t`` [V]: thrust per command goes as the voltage squared."""
    return FULL_V * math.sqrt(params.thrust_fraction(t))


def design_gains(params: AltitudeParams) -> tuple[float, float, float]:
    """PD poles at 4 rad/s, damping 0.8, on ``m s^2``, and ``ki = kp wn / 10``."""
    wn, zeta, m = 4.0, 0.8, params.mass
    kp = m * wn * wn
    return kp, kp * wn / 10.0, 2.0 * zeta * wn * m


def schedule(params: AltitudeParams) -> GainSchedule:
    """The design's gains divided by the thrust fraction, over the voltage."""
    kp, ki, kd = design_gains(params)
    volts = [3.4, 3.6, 3.8, 4.0, 4.2]
    scale = [(FULL_V / v) ** 2 for v in volts]
    return GainSchedule(
        volts,
        kp=[kp * s for s in scale],
        ki=[ki * s for s in scale],
        kd=[kd * s for s in scale],
        tolerance=0.1,  # a reading more than 0.1 V outside 3.4 .. 4.2 V is a bad one
    )


def fly(seconds: float, scheduled: bool) -> tuple[float, PID]:
    """One flight; returns the overshoot of the last step [% of the step] and the PID."""
    params = AltitudeParams(battery_sag=0.3, sag_time=seconds)
    plant = Altitude(params)
    pid = PID(
        *design_gains(params),
        output_limits=(0.0, params.thrust_max),
        feedforward=params.hover_thrust,
        schedule=schedule(params) if scheduled else None,
    )
    step_at = seconds - 8.0
    x = [0.0, 0.0]
    thrust = 0.0
    peak = -math.inf
    for k in range(round(seconds / PHYSICS_DT)):
        t = k * PHYSICS_DT
        if k % CONTROL_EVERY == 0:
            setpoint = 1.5 if t >= step_at else 1.0
            dt = CONTROL_EVERY * PHYSICS_DT
            if scheduled:
                v = voltage(params, t)
                if k == 5000:
                    v = math.nan  # the monitor's glitch
                elif k == 6000:
                    v = 0.0  # a loose connector
                thrust = pid.update(setpoint, x[0], dt, x[1], schedule_value=v)
            else:
                thrust = pid.update(setpoint, x[0], dt, x[1])
        plant.step(t, x, [thrust], [0.0], PHYSICS_DT)
        plant.post_step(x)
        if t >= step_at:
            peak = max(peak, x[0])
    return (peak - 1.5) / 0.5 * 100.0, pid


def main() -> None:
    """Fly both loops and print what each did."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seconds", type=float, default=40.0, help="flight time [s], 15 .. 3600 (default 40)"
    )
    args = parser.parse_args()
    seconds = args.seconds
    if not 15.0 <= seconds <= 3600.0:
        parser.error(f"--seconds must be in 15 .. 3600, got {seconds!r}")
    fixed, _ = fly(seconds, scheduled=False)
    sched, pid = fly(seconds, scheduled=True)
    kp, ki, kd = pid.tunings
    print(f"battery sag 30 % over {seconds:g} s; step 1 -> 1.5 m at {seconds - 8.0:g} s")
    print(f"fixed gains:     overshoot {fixed:.1f} %")
    print(f"scheduled gains: overshoot {sched:.1f} % (kp={kp:.3f}, ki={ki:.3f}, kd={kd:.4f})")
    print(f"bad voltage readings held the gains: {pid.fault_count} faults ({pid.last_fault})")


if __name__ == "__main__":
    main()
