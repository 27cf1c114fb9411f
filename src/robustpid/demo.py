"""A small closed-loop demonstration: altitude hold of a nano-quadrotor, held down, then let go.

Standard library only: the :class:`~robustpid.plants.Altitude` plant (a Crazyflie 2.x's
vertical axis, RK4 at 1 kHz) behind its motors (thrust saturated to 0 .. 0.639 N, then a 30 ms
first-order lag: a :class:`~robustpid.LowPass` at ``1 / (2 pi tau)``, exact for the held
command), the controller at 100 Hz with the command held in between.

The scenario is a blocked drone (the anti-windup scenario of the write-up this project started
from: a robust PID with a benchmark table measured on an unpublished pendulum rig): the setpoint
is 1 m, a hand holds the vehicle on the ground for the first seconds, then lets go. An
unprotected integral winds up while it is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from robustpid import _validate
from robustpid.analysis.samples import overshoot, settling_time
from robustpid.filters import LowPass
from robustpid.pid import PID
from robustpid.plants.altitude import Altitude, AltitudeParams

__all__ = ["AltitudeParams", "DemoResult", "run_demo", "simulate_altitude"]


@dataclass(frozen=True)
class DemoResult:
    """What one controller did in the demo scenario."""

    name: str
    overshoot_m: float  # largest height above the setpoint after release [m]
    settle_s: float  # time after release until |z - setpoint| stays below 5 cm [s] (inf: never)
    peak_command_n: float  # largest thrust command [N]
    final_error_m: float  # |z - setpoint| at the end [m]


def simulate_altitude(
    pid: PID,
    *,
    setpoint: float = 1.0,
    held_s: float = 3.0,
    seconds: float = 15.0,
    physics_hz: int = 1000,
    control_hz: int = 100,
    params: AltitudeParams | None = None,
) -> tuple[list[float], list[float], list[float]]:
    """Run ``pid`` on the altitude plant and return the time, height and command samples.

    Parameters
    ----------
    pid : PID
        Any controller with ``update(setpoint, measurement, dt)``, output in newtons of thrust.
    setpoint : float
        Target height [m].
    held_s : float
        For this long the vehicle is held on the ground [s].
    seconds : float
        Simulated duration [s].
    physics_hz, control_hz : int
        RK4 rate and controller rate [Hz]; ``physics_hz`` must be a multiple of ``control_hz``.
    params : AltitudeParams or None
        Plant parameters; ``None`` uses the defaults.

    Returns
    -------
    (list of float, list of float, list of float)
        Time [s], height [m] and thrust command [N], one sample per controller tick.
    """
    p = params or AltitudeParams()
    setpoint = _validate.finite("setpoint", setpoint)
    held_s = _validate.nonnegative("held_s", held_s)
    seconds = _validate.positive("seconds", seconds)
    physics_hz = _validate.integer("physics_hz", physics_hz, minimum=1)
    control_hz = _validate.integer("control_hz", control_hz, minimum=1)
    if physics_hz % control_hz:
        raise ValueError("physics_hz must be an integer multiple of control_hz")
    plant = Altitude(p)
    motors = LowPass(1.0 / (2.0 * math.pi * p.motor_tau), initial=0.0)
    top = p.thrust_max
    h = 1.0 / physics_hz
    sub = physics_hz // control_hz
    dt = 1.0 / control_hz
    x = [0.0, 0.0]
    no_wind = [0.0]
    ts: list[float] = []
    zs: list[float] = []
    us: list[float] = []
    for k in range(int(seconds * control_hz)):
        t = k * dt
        u = pid.update(setpoint, x[0], dt)
        ts.append(t)
        zs.append(x[0])
        us.append(u)
        command = [0.0]
        held = min(max(u, 0.0), top)
        for _ in range(sub):
            command[0] = motors.apply(held, h)
            plant.step(t, x, command, no_wind, h)
            plant.post_step(x)  # the ground
            if t < held_s:  # held on the ground by a hand
                x[0] = x[1] = 0.0
    return ts, zs, us


def _summarise(
    name: str, ts: list[float], zs: list[float], us: list[float], sp: float, held: float
) -> DemoResult:
    # from the release: the height past the setpoint, and until |z - sp| stays below 5 cm
    over = overshoot(ts, zs, sp, initial=0.0, start=held)
    settle = settling_time(ts, zs, band=0.05, target=sp, start=held, inclusive=False)
    return DemoResult(name, over, settle, max(us), abs(zs[-1] - sp))


def demo_controllers(params: AltitudeParams | None = None) -> dict[str, PID]:
    """The demo's controllers, all with the same gains, tuned for the default plant.

    The gains place the linearised closed loop at about 4 rad/s with damping 0.8
    (``kp = m w^2``, ``kd = 2 zeta w m``), with a small integral (``Ti`` about 5 s). The textbook
    PID differentiates the error and has no limits and no anti-windup; without feed-forward its
    integral must build up the hover thrust, with it the integral winds up while held. The
    robustpid PIDs differentiate the measurement through a 10 Hz low-pass, know the thrust
    range, add the hover thrust as feed-forward and limit the thrust slew to 5 N/s.
    """
    p = params or AltitudeParams()
    w, zeta = 4.0, 0.8
    kp, kd, ki = p.mass * w * w, 2 * zeta * w * p.mass, 0.08
    hover = p.hover_thrust
    controllers = {
        "textbook PID": PID(kp, ki, kd, anti_windup="none", derivative_on="error"),
        "textbook PID + hover feed-forward": PID(
            kp, ki, kd, anti_windup="none", derivative_on="error", feedforward=hover
        ),
    }
    for strategy in ("clamp", "conditional", "back_calculation"):
        controllers[f"robustpid, anti_windup={strategy}"] = PID(
            kp,
            ki,
            kd,
            anti_windup=strategy,
            output_limits=(0.0, p.thrust_max),
            feedforward=hover,
            derivative_cutoff_hz=10.0,
            output_rate_limit=5.0,
        )
    return controllers


#: The demo's simulated time [s].
DEMO_SECONDS = 15.0


def run_demo(setpoint: float = 1.0, held_s: float = 3.0) -> list[DemoResult]:
    """Run every demo controller on the blocked-drone scenario and summarise each.

    Parameters
    ----------
    setpoint : float
        Target height [m], finite and > 0.
    held_s : float
        How long the vehicle is held on the ground [s], >= 0 and shorter than the run
        (:data:`DEMO_SECONDS`).
    """
    setpoint = _validate.positive("setpoint", setpoint)
    held_s = _validate.nonnegative("held_s", held_s)
    if held_s >= DEMO_SECONDS:
        raise ValueError(f"held_s must be < {DEMO_SECONDS:g} s (the run's length), got {held_s!r}")
    results = []
    for name, pid in demo_controllers().items():
        ts, zs, us = simulate_altitude(pid, setpoint=setpoint, held_s=held_s, seconds=DEMO_SECONDS)
        results.append(_summarise(name, ts, zs, us, setpoint, held_s))
    return results


def format_results(results: list[DemoResult]) -> str:
    """The demo's results as a Markdown table."""
    lines = [
        "| controller | overshoot after release | settling to 5 cm | peak command | final error |",
        "|---|---:|---:|---:|---:|",
    ]
    for r in results:
        settle = "never" if math.isinf(r.settle_s) else f"{r.settle_s:.2f} s"
        lines.append(
            f"| {r.name} | {r.overshoot_m * 100:.1f} cm | {settle} | "
            f"{r.peak_command_n:.3f} N | {r.final_error_m * 100:.2f} cm |"
        )
    return "\n".join(lines)
