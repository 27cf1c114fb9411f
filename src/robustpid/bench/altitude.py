"""Altitude benchmarks: the windup catastrophe and the derivative kick, on a Crazyflie 2.x.

**Windup**: from the ground, the setpoint is 20 m: the vehicle climbs at full thrust for seconds
while the error is large. Every controller has the same gains, from robustpid.tuning's pole
placement on ``m s^2`` (``kp = m w^2``, ``kd = 2 zeta w m``, ``ki = kp w / 10`` with
``w = 4 rad/s``, ``zeta = 0.8``) and hover-thrust feed-forward; the
thrust is limited to 0 .. 0.639 N with a 30 ms motor lag. Reported per anti-windup strategy:
overshoot above the target [m] and recovery time, from first reaching the target until the height
stays within +-0.1 m for 1 s [s].

**Derivative kick**: hovering at 1 m, the setpoint steps to 2 m. Reported: the peak command of
the PID [N] (before the motors' limit) with the derivative on the error and on the measurement,
unfiltered, no slew limit: the kick is ``kd * step / dt``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from robustpid._files import atomic_path
from robustpid.analysis.samples import overshoot, settling_after_events
from robustpid.pid import ANTI_WINDUP_STRATEGIES, PID
from robustpid.plotting import pyplot
from robustpid.sim import PIDLoop, SimResult
from robustpid.sim.rigs import ALTITUDE
from robustpid.sim.setups import steps

__all__ = ["derivative_kick", "format_altitude", "run_altitude_bench", "windup_climb"]

#: The rig: a Crazyflie 2.x's vertical axis, its motors and its 100 Hz loop.
RIG = ALTITUDE
P = RIG.params


def _gains() -> tuple[float, float, float]:
    # the rig's design (AltitudeRig.pid_gains): w = 4 rad/s, zeta = 0.8, ki = kp w / 10
    return RIG.pid_gains()


def _simulate(pid: PID, setpoint: Any, seconds: float, x0: list[float]) -> SimResult:
    loop = RIG.loop("height")
    ctrl = PIDLoop(pid, loop.measurement, loop.command, setpoint, rate_hz=RIG.control_hz,
                   name=loop.name)  # fmt: skip
    # the height is read ideally: the windup and the kick are the law's, not the sensor's
    sim = RIG.simulator([ctrl], outputs=())
    return sim.run(seconds, x0, u0=[P.hover_thrust] if x0[0] > 0 else None)


def windup_climb(
    strategy: str, target: float = 20.0, seconds: float = 40.0
) -> tuple[dict[str, float], SimResult]:
    """Climb to ``target`` [m] with anti-windup ``strategy``; the figures and the run."""
    kp, ki, kd = _gains()
    pid = PID(kp, ki, kd, anti_windup=strategy, feedforward=P.hover_thrust)
    if strategy != "none":
        pid.output_limits = (0.0, P.thrust_max)
    res = _simulate(pid, target, seconds, [0.0, 0.0])
    z, t = res.state("z"), res.t
    reached = np.flatnonzero(z >= target)
    if len(reached) == 0:
        return {"overshoot_m": 0.0, "recovery_s": math.inf, "reach_s": math.inf}, res
    t0 = t[reached[0]]
    (recovery,) = settling_after_events(t, z - target, [t0], band=0.1, hold=1.0)
    return {
        "overshoot_m": overshoot(t, z, target, initial=0.0),
        "recovery_s": float(recovery),
        "reach_s": float(t0),
    }, res


def derivative_kick(derivative_on: str) -> tuple[dict[str, float], SimResult]:
    """A 1 m setpoint step at hover with the derivative on ``"error"`` or ``"measurement"``."""
    kp, ki, kd = _gains()
    pid = PID(kp, ki, kd, derivative_on=derivative_on, feedforward=P.hover_thrust)
    res = _simulate(pid, steps((0.0, 1.0), (1.0, 2.0)), 4.0, [1.0, 0.0])
    cmd = res.signals["height.command"]
    after = res.t >= 1.0
    return {
        "peak_command_n": float(np.max(cmd[after])),
        "peak_command_ratio_to_max_thrust": float(np.max(cmd[after]) / P.thrust_max),
    }, res


def run_altitude_bench(plots: str | Path | None = None) -> dict[str, Any]:
    """Both experiments; writes ``altitude_windup.png`` and ``altitude_kick.png`` to ``plots``."""
    windup = {}
    runs = {}
    for s in ANTI_WINDUP_STRATEGIES:
        windup[s], runs[s] = windup_climb(s)
    kick = {}
    kick_runs = {}
    for on in ("error", "measurement"):
        kick[on], kick_runs[on] = derivative_kick(on)
    if plots is not None:
        _plot(Path(plots), runs, kick_runs)
    return {"windup": windup, "derivative_kick": kick, "params": P.__dict__}


def format_altitude(report: dict[str, Any]) -> str:
    """Both tables in Markdown."""
    lines = [
        "| anti_windup | overshoot above 20 m | recovery (within 0.1 m for 1 s) |",
        "|---|---:|---:|",
    ]
    for s, r in report["windup"].items():
        rec = "never" if math.isinf(r["recovery_s"]) else f"{r['recovery_s']:.1f} s"
        lines.append(f"| {s} | {r['overshoot_m']:.2f} m | {rec} |")
    lines += [
        "",
        "| derivative on | peak command on a 1 m step | x max thrust |",
        "|---|---:|---:|",
    ]
    for on, r in report["derivative_kick"].items():
        lines.append(
            f"| {on} | {r['peak_command_n']:.3f} N | {r['peak_command_ratio_to_max_thrust']:.1f} |"
        )
    return "\n".join(lines)


def _plot(out: Path, runs: dict[str, SimResult], kick_runs: dict[str, SimResult]) -> None:
    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    for s, res in runs.items():
        a1.plot(res.t, res.state("z"), lw=1.1, label=s)
        a2.plot(res.t, res.u_applied[:, 0], lw=0.9, label=s)
    a1.axhline(20.0, color="k", ls="--", lw=0.8)
    a1.set_ylabel("height [m]")
    a1.legend(title="anti_windup", fontsize=8)
    a1.grid(alpha=0.3)
    a2.set_ylabel("thrust [N]")
    a2.set_xlabel("time [s]")
    a2.grid(alpha=0.3)
    fig.suptitle("Windup: a climb to 20 m at full thrust (Crazyflie 2.x)")
    fig.tight_layout()
    with atomic_path(out / "altitude_windup.png") as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    fig, (b1, b2) = plt.subplots(2, 1, sharex=True, figsize=(9, 5))
    for on, res in kick_runs.items():
        b1.plot(res.t, res.signals["height.command"], lw=1.0, label=f"derivative on {on}")
        b2.plot(res.t, res.state("z"), lw=1.0, label=f"derivative on {on}")
    b1.axhline(P.thrust_max, color="k", ls=":", lw=0.8)
    b1.set_ylabel("PID command [N]")
    b1.set_yscale("symlog", linthresh=1.0)
    b1.legend(fontsize=8)
    b1.grid(alpha=0.3)
    b2.set_ylabel("height [m]")
    b2.set_xlabel("time [s]")
    b2.grid(alpha=0.3)
    fig.suptitle("Derivative kick: a 1 m setpoint step at hover (dotted: max thrust)")
    fig.tight_layout()
    with atomic_path(out / "altitude_kick.png") as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
