"""Gain scheduling against battery sag: fixed gains vs gains scheduled on the thrust fraction.

Run ``python benchmarks/bench_schedule.py [--plot PATH] [--json PATH]``. A report, not a test:
it always exits with status 0 (``tests/test_schedule_figures.py`` pins the table it prints).

The rig is the altitude axis of ``robustpid.sim.rigs`` (a Crazyflie 2.x, thrust motors with
their lag and limit, the range sensor with its noise, a 100 Hz loop) with its battery sagging:
the thrust per command falls linearly by 30 % over the 60 s flight
(``AltitudeParams(battery_sag=0.3, sag_time=60)``). The loop is the rig's height PID
(``AltitudeRig.pid_gains``: PD poles at 4 rad/s, damping 0.8, ``ki = kp wn / 10``), hover
thrust as feed-forward, the vertical speed as the derivative's rate, the command inside
``0 .. thrust_max``. The flight takes off to 1 m and steps to 1.5 m and back early (at 10 and
15 s, 95 % thrust left) and late (at 50 and 55 s, 75 % left).

Three flights, seed 0 (the same sensor noise in each):

- ``no sag``: the fixed gains on a fresh battery, what the design gives;
- ``fixed``: the same gains with the battery sagging: the loop's gain falls with the thrust;
- ``scheduled``: ``PID(schedule=GainSchedule(...))`` on the thrust fraction ``f`` (what a
  flight controller estimates from the battery voltage; here the plant's own), the gains
  ``g / f`` at five breakpoints from 0.7 to 1, so that the loop gain stays the design's.

For each step: the IAE of the height error over the 5 s after it [m s], the overshoot [% of the
step], and the settling time into +-5 % of the step (2.5 cm, five times the sensor noise) [s],
from the true height.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve()
try:
    import robustpid
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(HERE.parents[1] / "src"))
    import robustpid

from robustpid import PID, GainSchedule  # noqa: E402
from robustpid.analysis import integral_errors, step_metrics  # noqa: E402
from robustpid.plants import AltitudeParams  # noqa: E402
from robustpid.sim import PIDLoop, SimResult  # noqa: E402
from robustpid.sim.parts import steps  # noqa: E402
from robustpid.sim.rigs import AltitudeRig  # noqa: E402

FLIGHT_S = 60.0  # [s]
SAG = 0.3  # the share of the thrust per command lost by the end of the flight
#: (time [s], height before [m], height after [m]) of each measured step
STEPS = ((10.0, 1.0, 1.5), (15.0, 1.5, 1.0), (50.0, 1.0, 1.5), (55.0, 1.5, 1.0))
WINDOW_S = 5.0  # [s] after each step
BAND = 0.05  # settling band, a fraction of the step
#: the schedule's breakpoints: the thrust fraction from the flat battery to the fresh one
BREAKPOINTS = (0.7, 0.775, 0.85, 0.925, 1.0)
CASES = ("no sag", "fixed", "scheduled")


def rig_for(case: str) -> AltitudeRig:
    """The altitude rig, with the battery sagging except in ``"no sag"``."""
    sag = 0.0 if case == "no sag" else SAG
    return AltitudeRig(params=AltitudeParams(battery_sag=sag, sag_time=FLIGHT_S))


def schedule_for(rig: AltitudeRig) -> GainSchedule:
    """The rig's height gains divided by the thrust fraction at each breakpoint."""
    kp, ki, kd = rig.pid_gains()
    return GainSchedule(
        BREAKPOINTS,
        kp=[kp / f for f in BREAKPOINTS],
        ki=[ki / f for f in BREAKPOINTS],
        kd=[kd / f for f in BREAKPOINTS],
    )


class ScheduledLoop(PIDLoop):
    """A :class:`robustpid.sim.PIDLoop` that gives its PID the thrust fraction each tick.

    Parameters
    ----------
    pid : PID
        A controller with a gain schedule over the thrust fraction.
    params : AltitudeParams
        The plant's parameters, whose ``thrust_fraction(t)`` stands for the battery monitor.
    **loop : Any
        The other arguments of :class:`robustpid.sim.PIDLoop`.
    """

    def __init__(self, pid: PID, params: AltitudeParams, **loop: Any) -> None:
        super().__init__(pid, **loop)
        self.params = params

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One PID update with the thrust fraction as the scheduling variable.

        Parameters
        ----------
        t : float
            Time of the tick [s].
        dt : float
            Time since the previous tick [s].
        y : sequence of float
            Measured outputs.
        u : list of float
            Commands.
        """
        sp = self.setpoint(t)
        m = y[self._iy]
        rate = None if self._ir is None else y[self._ir]
        x = self.params.thrust_fraction(t)
        u[self._iu] = self.pid.update(sp, m, dt, rate, schedule_value=x)
        self._last = (sp, m)


def setpoint_profile() -> Any:
    """Take off to 1 m, then the steps of :data:`STEPS`."""
    return steps((0.0, 1.0), *((t, after) for t, _, after in STEPS))


def fly(case: str, seed: int = 0) -> SimResult:
    """One flight of ``case`` (one of :data:`CASES`)."""
    rig = rig_for(case)
    loop = rig.loop("height")
    p = rig.params
    kwargs: dict[str, Any] = {
        "output_limits": (0.0, p.thrust_max),
        "feedforward": p.hover_thrust,
    }
    common: dict[str, Any] = {
        "measurement": loop.measurement,
        "command": loop.command,
        "setpoint": setpoint_profile(),
        "rate_hz": rig.control_hz,
        "rate_output": loop.rate_output,
        "name": loop.name,
    }
    ctrl: PIDLoop
    if case == "scheduled":
        pid = PID(*rig.pid_gains(), schedule=schedule_for(rig), **kwargs)
        ctrl = ScheduledLoop(pid, p, **common)
    else:
        ctrl = PIDLoop(PID(*rig.pid_gains(), **kwargs), **common)
    sim = rig.simulator([ctrl], outputs=loop.outputs, seed=seed, record_hz=rig.control_hz)
    return sim.run(FLIGHT_S, [0.0, 0.0])


def step_figures(result: SimResult) -> list[dict[str, float]]:
    """IAE [m s], overshoot [%] and settling time [s] of each step of :data:`STEPS`."""
    import numpy as np

    t = result.t
    z = result.state("z")
    sp = result.signals["height.setpoint"]
    out = []
    for start, before, after in STEPS:
        m = step_metrics(
            t,
            z,
            step=after - before,
            initial=before,
            start=start,
            stop=start + WINDOW_S,
            settling_band=BAND,
        )
        window = (t >= start) & (t < start + WINDOW_S)
        iae = integral_errors(np.asarray(sp[window] - z[window]), t=t[window]).iae
        out.append(
            {
                "t_s": start,
                "fraction": rig_for("fixed").params.thrust_fraction(start),
                "iae_m_s": float(iae),
                "overshoot_pct": float(m.overshoot_pct),
                "settling_s": float(m.settling_time),
            }
        )
    return out


def measure() -> dict[str, list[dict[str, float]]]:
    """The figures of every case."""
    return {case: step_figures(fly(case)) for case in CASES}


def table(figures: dict[str, list[dict[str, float]]]) -> str:
    """The figures as the Markdown table this benchmark prints."""
    cases = " / ".join(CASES)
    lines = [
        f"| step | thrust left | IAE [m s] {cases} | overshoot [%] {cases} "
        f"| settling 5 % [s] {cases} |",
        "|---|---:|---:|---:|---:|",
    ]
    for k, (start, before, after) in enumerate(STEPS):
        rows = [figures[c][k] for c in CASES]
        iae = " / ".join(f"{r['iae_m_s']:.3f}" for r in rows)
        over = " / ".join(f"{r['overshoot_pct']:.1f}" for r in rows)
        settle = " / ".join(f"{r['settling_s']:.2f}" for r in rows)
        left = f"{rows[1]['fraction'] * 100:.0f} %"
        lines.append(
            f"| {before:g} -> {after:g} m at {start:g} s | {left} | {iae} | {over} | {settle} |"
        )
    return "\n".join(lines)


def plot(results: dict[str, SimResult], path: Path) -> None:
    """The height through the early and the late steps, each case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    styles = {"no sag": ("0.6", "-"), "fixed": ("C3", "-"), "scheduled": ("C0", "--")}
    for ax, (lo, hi, title) in zip(
        axes,
        ((8.0, 20.0, "early: 95 % thrust left"), (48.0, 60.0, "late: 75 % thrust left")),
        strict=True,
    ):
        for case, res in results.items():
            window = (res.t >= lo) & (res.t < hi)
            color, style = styles[case]
            ax.plot(res.t[window], res.state("z")[window], style, color=color, label=case)
        first = results[CASES[0]]
        window = (first.t >= lo) & (first.t < hi)
        ax.plot(first.t[window], first.signals["height.setpoint"][window], ":", color="k", lw=1)
        ax.set_title(title)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("height [m]")
    axes[1].legend(loc="upper right")
    fig.suptitle(f"Crazyflie altitude, battery sag {SAG:.0%} of the thrust over {FLIGHT_S:g} s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table; optionally write the plot and the figures as JSON.

    Parameters
    ----------
    argv : sequence of str or None
        The command line (default ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, default=None, metavar="PATH", help="PNG to write")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="figures to write")
    args = parser.parse_args(argv)
    results = {case: fly(case) for case in CASES}
    figures = {case: step_figures(res) for case, res in results.items()}
    print(f"robustpid {robustpid.__version__}: altitude axis, battery sag {SAG:.0%}, seed 0\n")
    print(table(figures))
    if args.plot is not None:
        plot(results, args.plot)
        print(f"\nwrote {args.plot}")
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
