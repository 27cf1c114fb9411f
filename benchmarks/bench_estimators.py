"""The pendulum angle PID's D path: the rate from the RateEstimator, differences, the gyro.

Run ``python benchmarks/bench_estimators.py [--episodes N] [--json PATH] [--plots DIR]``.

The rig is the pendulum benchmark's (``robustpid.sim.rigs.RIG``: a 4096-count encoder on the
angle, a gyro with 0.05 rad/s of noise and a 0.01 rad/s bias, control at 1 kHz), and so are the
episodes (``robustpid.bench.pendulum.episode_schedule``: setpoint steps, pushes and the obstacle
hold, the same seeds for every source). The controller is the benchmark's ``anti_windup`` PID
(the rig's gains, output limits at the torque limit, clamp anti-windup) with its derivative
taken from a rate given as ``measurement_rate``, so ``D = -kd * rate`` for every source:

- ``differences``: ``(theta[k] - theta[k-1]) / dt`` of the encoder (what the PID does on its own);
- ``differences_lp20``: the same through a 20 Hz :class:`robustpid.LowPass` (the benchmark's
  ``anti_windup_lowpass``);
- ``gyro``: the gyro's rate (noise and bias included);
- ``estimator_*``: :class:`robustpid.filters.RateEstimator` on the encoder at a few bandwidths
  (critically damped).

For each source: the rate error against the true rate (the plant's state at the tick), as the
rms over the quiet samples (not within 0.25 s after a push or a setpoint step, nor during the
hold and 0.5 s after it: the noise) and over every sample but the hold's (noise and lag: the
hold moves the angle in one step, which no rate follows); the D term's noise,
``kd`` times the quiet rms [N m]; and the closed-loop figures of the benchmark, the IAE of the
angle error [rad s] and the effort (the integral of ``|torque|``) [N m s], medians over the
episodes.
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
from robustpid import PID, LowPass
from robustpid.analysis import integral_errors
from robustpid.bench.pendulum import Schedule, episode_schedule
from robustpid.filters import RateEstimator
from robustpid.plants.base import Plant
from robustpid.sim import Hold, Kick
from robustpid.sim.rigs import RIG, PendulumRig
from robustpid.sim.setups import steps as piecewise_constant

#: The rate sources compared, in the table's order.
SOURCES: tuple[str, ...] = (
    "differences",
    "differences_lp20",
    "gyro",
    "estimator_10hz",
    "estimator_20hz",
    "estimator_40hz",
)


def make_rate_source(name: str, rig: PendulumRig = RIG) -> Any:
    """A function ``(angle, gyro, dt) -> rate`` for the source ``name``."""
    if name == "gyro":
        return lambda angle, gyro, dt: gyro
    if name.startswith("differences"):
        lp = LowPass(20.0) if name == "differences_lp20" else None
        last = [math.nan]

        def differences(angle: float, gyro: float, dt: float) -> float:
            prev, last[0] = last[0], angle
            rate = 0.0 if prev != prev else (angle - prev) / dt
            return rate if lp is None else lp.apply(rate, dt)

        return differences
    est = RateEstimator(float(name.split("_")[1].removesuffix("hz")))
    return lambda angle, gyro, dt: est.update(angle, dt)


class RateSourceLoop:
    """The angle PID with its derivative from a rate source (the simulator's record protocol).

    Parameters
    ----------
    source : str
        One of :data:`SOURCES`.
    setpoint : callable
        The angle setpoint [rad] as a function of time [s].
    rig : PendulumRig
        The rig.
    """

    record_names: tuple[str, ...] = ("setpoint", "rate", "command")

    def __init__(self, source: str, setpoint: Any, rig: PendulumRig = RIG) -> None:
        self.source = source
        self.rig = rig
        self.name = source
        self.rate_hz = rig.control_hz
        self.setpoint = setpoint
        self._ix = self._iw = self._iu = 0
        self.reset()

    def bind(self, plant: Plant) -> None:
        """Find the encoder's and the gyro's outputs and the torque input.

        Parameters
        ----------
        plant : Plant
            The pendulum.
        """
        loop = self.rig.loop("angle")
        self._ix = plant.index("output", loop.measurement)
        self._iw = plant.index("output", loop.rate_output or "omega")
        self._iu = plant.index("input", loop.command)

    def reset(self) -> None:
        """A fresh PID and rate source."""
        kp, ki, kd = self.rig.pid_gains()
        lim = self.rig.torque_limit
        self.pid = PID(kp, ki, kd, output_limits=(-lim, lim))
        self.rate = make_rate_source(self.source, self.rig)
        self._last = (0.0, 0.0, 0.0)

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One tick: the rate from the source, then the PID.

        Parameters
        ----------
        t : float
            Time of the tick [s].
        dt : float
            Time since the previous tick [s].
        y : sequence of float
            Measured outputs.
        u : list of float
            Commands; the torque is written.
        """
        sp = self.setpoint(t)
        angle = y[self._ix]
        rate = self.rate(angle, y[self._iw], dt)
        cmd = self.pid.update(sp, angle, dt, measurement_rate=rate)
        u[self._iu] = cmd
        self._last = (sp, rate, cmd)

    def record(self) -> Sequence[float]:
        """Setpoint, the rate used, command."""
        return self._last


def _quiet(t: np.ndarray, schedule: Schedule, rig: PendulumRig) -> np.ndarray:
    keep = np.ones(t.size, dtype=bool)
    for event in [s for s, _ in schedule.steps] + [p for p, _ in schedule.pushes]:
        keep &= ~((t >= event) & (t < event + 0.25))
    keep &= ~((t >= schedule.hold_start) & (t < schedule.hold_start + rig.hold_s + 0.5))
    keep &= t >= 0.5  # the start's transient
    return keep


def run_source(source: str, index: int, rig: PendulumRig = RIG) -> dict[str, Any]:
    """One episode with one rate source: the rate error and the closed-loop figures."""
    sched = episode_schedule(index, rig)
    sp = piecewise_constant((0.0, 0.0), *sched.steps)
    disturbances: list[Any] = [
        Kick("omega", [t for t, _ in sched.pushes], [d for _, d in sched.pushes]),
        Hold("theta", math.radians(rig.hold_deg), sched.hold_start, rig.hold_s, "omega"),
    ]
    sim = rig.simulator(
        [RateSourceLoop(source, sp, rig)],
        disturbances=disturbances,
        seed=index,
        record_hz=rig.control_hz,
    )
    res = sim.run(rig.episode_s, [sched.start_angle, 0.0])
    t = res.t
    err = res.signals[f"{source}.rate"] - res.state("omega")
    quiet = _quiet(t, sched, rig)
    held = (t >= sched.hold_start) & (t < sched.hold_start + rig.hold_s + 0.5)
    moving = (t >= 0.5) & ~held
    e = res.signals[f"{source}.setpoint"] - res.state("theta")
    dt = 1.0 / rig.control_hz
    return {
        "source": source,
        "episode": index,
        "rate_rms_quiet": float(np.sqrt(np.mean(err[quiet] ** 2))),
        "rate_rms_all": float(np.sqrt(np.mean(err[moving] ** 2))),
        "iae": integral_errors(e, dt=dt).iae,
        "effort": integral_errors(res.u_applied[:, 0], dt=dt).iae,
        "_trace": (t, res.signals[f"{source}.rate"], res.state("omega")),
    }


def measure(
    episodes: int = 3, sources: Sequence[str] = SOURCES, rig: PendulumRig = RIG
) -> dict[str, Any]:
    """Every source on ``episodes`` episodes: the medians, and one trace per source for a plot."""
    kd = rig.pid_gains()[2]
    rows = []
    traces = {}
    for source in sources:
        runs = [run_source(source, i, rig) for i in range(episodes)]
        traces[source] = runs[0]["_trace"]
        quiet = float(np.median([r["rate_rms_quiet"] for r in runs]))
        rows.append(
            {
                "source": source,
                "rate_rms_quiet_rad_s": quiet,
                "rate_rms_all_rad_s": float(np.median([r["rate_rms_all"] for r in runs])),
                "d_noise_n_m": kd * quiet,
                "iae_rad_s": float(np.median([r["iae"] for r in runs])),
                "effort_n_m_s": float(np.median([r["effort"] for r in runs])),
            }
        )
    return {"episodes": episodes, "kd": kd, "rows": rows, "traces": traces}


def format_table(report: dict[str, Any]) -> str:
    """The table the README shows."""
    lines = [
        f"{'rate source':<26} {'rate rms quiet':>14} {'rate rms all':>12} {'D noise':>9} "
        f"{'IAE':>8} {'effort':>8}",
        f"{'':<26} {'[rad/s]':>14} {'[rad/s]':>12} {'[N m]':>9} {'[rad s]':>8} {'[N m s]':>8}",
    ]
    for r in report["rows"]:
        lines.append(
            f"{r['source']:<26} {r['rate_rms_quiet_rad_s']:>14.4f} {r['rate_rms_all_rad_s']:>12.4f}"
            f" {r['d_noise_n_m']:>9.4f} {r['iae_rad_s']:>8.4f} {r['effort_n_m_s']:>8.3f}"
        )
    return "\n".join(lines)


def plot(report: dict[str, Any], directory: Path) -> Path:
    """The rate error of each source around a push, and the rms bars."""
    from robustpid.plotting import pyplot

    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    sched = episode_schedule(0)
    t_push = sched.pushes[1][0] if len(sched.pushes) > 1 else sched.pushes[0][0]
    shown = ("differences", "differences_lp20", "gyro", "estimator_20hz")
    for source in shown:
        t, rate, true = report["traces"][source]
        window = (t >= t_push - 0.1) & (t < t_push + 0.4)
        ax1.plot(t[window] - t_push, (rate - true)[window], lw=0.8, label=source)
    ax1.set_ylim(-2.0, 2.0)
    ax1.set_xlabel("time from the push [s]")
    ax1.set_ylabel("rate error (rate used - true rate) [rad/s]")
    ax1.set_title("Error of the rate on the D path around a push (episode 0)")
    ax1.legend(fontsize=8)
    rows = report["rows"]
    names = [r["source"] for r in rows]
    y = np.arange(len(rows))
    ax2.barh(y - 0.2, [r["rate_rms_quiet_rad_s"] for r in rows], 0.4, label="quiet (noise)")
    ax2.barh(y + 0.2, [r["rate_rms_all_rad_s"] for r in rows], 0.4, label="all (noise + lag)")
    ax2.set_yticks(y, names, fontsize=8)
    ax2.set_xlabel("rms rate error [rad/s]")
    ax2.set_title(f"Rate error, median of {report['episodes']} episodes")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "estimators_rate.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Run the comparison and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3, help="episodes per source")
    parser.add_argument("--json", default=None, help="write the figures to this JSON file")
    parser.add_argument("--plots", default=None, help="write the plot into this folder")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    report = measure(args.episodes)
    print(f"robustpid {robustpid.__version__}: pendulum rig, {args.episodes} episodes per source")
    print(format_table(report))
    if args.json:
        data = {k: v for k, v in report.items() if k != "traces"}
        Path(args.json).write_text(json.dumps(data, indent=2) + "\n")
    if args.plots:
        print(f"plot: {plot(report, Path(args.plots))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
