"""The ``robustpid`` command: parses, calls the library, prints or writes files. Nothing else."""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["main"]


def _cmd_demo(args: argparse.Namespace) -> int:
    from robustpid.demo import format_results, run_demo

    print(f"Altitude hold of a Crazyflie-class quadrotor, setpoint {args.setpoint:g} m.")
    for held in args.held:
        what = "free take-off" if held == 0 else f"held on the ground for {held:g} s, then let go"
        print(f"\n{what}:\n")
        print(format_results(run_demo(setpoint=args.setpoint, held_s=held)))
    return 0


def _cmd_sim(args: argparse.Namespace) -> int:
    from robustpid.sim import PLANTS, default_simulator, result_metrics

    if args.list or args.plant is None:
        print("\n".join(PLANTS))
        return 0 if args.list else 2
    seconds = args.seconds
    try:
        if args.scenario is not None:
            if args.plant != "quadrotor":
                raise ValueError("--scenario is for the quadrotor")
            from robustpid.sim.vehicle_setups import quadrotor_scenario

            sim, x0, scenario_s = quadrotor_scenario(args.scenario, args.seed)
            seconds = scenario_s if seconds is None else seconds
        else:
            sim, x0 = default_simulator(args.plant, seed=args.seed)
    except ValueError as exc:
        print(f"robustpid sim: {exc}", file=sys.stderr)
        return 2
    result = sim.run(10.0 if seconds is None else seconds, x0)
    report = {
        "plant": args.plant,
        "scenario": args.scenario,
        "simulated_s": result.simulated_s,
        "wall_s": result.wall_s,
        "realtime_factor": result.realtime_factor,
        "physics_hz": result.physics_hz,
        "seed": args.seed,
        "metrics": result_metrics(sim, result),
    }
    print(
        f"{args.plant}: {result.simulated_s:g} s simulated in {result.wall_s:.3f} s "
        f"({result.realtime_factor:.0f}x real time)"
    )
    for key, value in report["metrics"].items():
        print(f"  {key}: {value:.6g}" if isinstance(value, float) else f"  {key}: {value}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    if args.plot:
        if args.plant == "quadrotor":
            from robustpid.vehicles.plots import plot_quadrotor

            plot_quadrotor(result, args.plot, title=f"quadrotor: {args.scenario or 'take-off'}")
        else:
            from robustpid.plotting import plot_result

            plot_result(result, args.plot)
    return 0


def _progress(done: int, total: int) -> None:
    width = 40
    filled = int(width * done / total) if total else width
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
    if done >= total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _emit(
    args: argparse.Namespace,
    report: dict[str, Any],
    table: str,
    default: Callable[[Any], Any] | None = None,
) -> None:
    # a benchmark's table on stdout, and its report as --json and the table as --markdown
    print(table)
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=default) + "\n")
    if args.markdown:
        Path(args.markdown).write_text(table + "\n")


def _cmd_bench(args: argparse.Namespace) -> int:
    if args.target == "pendulum":
        from robustpid.bench.pendulum import run_benchmark
        from robustpid.bench.report import format_table, plot_episode, plot_metrics

        print(
            f"Pendulum rig benchmark: {args.episodes} episodes of 30 s per controller, "
            f"push ceiling by bisection over {args.ceiling_episodes} episodes.",
            file=sys.stderr,
        )
        report = run_benchmark(
            args.episodes,
            jobs=args.jobs,
            ceiling_episodes=args.ceiling_episodes,
            progress=None if args.quiet else _progress,
        )
        table = format_table(report)
        _emit(args, report, table)
        if args.plots:
            out = Path(args.plots)
            out.mkdir(parents=True, exist_ok=True)
            plot_episode(out / "pendulum_episode.png")
            plot_metrics(report, out / "pendulum_metrics.png")
            print(f"plots: {out / 'pendulum_episode.png'}, {out / 'pendulum_metrics.png'}")
        return 0
    if args.target == "altitude":
        from robustpid.bench.altitude import format_altitude, run_altitude_bench

        report = run_altitude_bench(args.plots or None)
        table = format_altitude(report)
        _emit(args, report, table, default=str)
        if args.plots:
            print(
                f"plots: {Path(args.plots) / 'altitude_windup.png'}, "
                f"{Path(args.plots) / 'altitude_kick.png'}"
            )
        return 0
    from robustpid.bench.quadrotor import format_quadrotor_bench, run_quadrotor_bench

    report = run_quadrotor_bench(args.seeds)
    table = format_quadrotor_bench(report)
    _emit(args, report, table)
    return 0


def _needs_extra(args: argparse.Namespace) -> int:
    raise ImportError(f"robustpid {args.command} needs the analysis extra")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``robustpid`` command."""
    parser = argparse.ArgumentParser(
        prog="robustpid", description="Production-grade PID control: demos and benchmarks."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="a small closed-loop demo: the blocked-drone windup case")
    demo.add_argument("--setpoint", type=float, default=1.0, help="target height [m]")
    demo.add_argument(
        "--held",
        type=float,
        nargs="+",
        default=[0.0, 5.0],
        help="times held on the ground [s], one scenario each (default: 0 5)",
    )
    demo.set_defaults(func=_cmd_demo)

    sim = sub.add_parser("sim", help="run a plant in closed loop with its default controller")
    sim.add_argument("plant", nargs="?", help="plant name (see --list)")
    sim.add_argument("--list", action="store_true", help="name the plants and exit")
    sim.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="simulated time [s] (default 10, or the scenario's)",
    )
    sim.add_argument(
        "--scenario",
        choices=["steps", "square", "tilt-recovery"],
        default=None,
        help="a quadrotor demonstration: 1 m steps, a square path in a gust, a 30 degree tilt",
    )
    sim.add_argument("--seed", type=int, default=0, help="seed of noise and disturbances")
    sim.add_argument("--plot", metavar="PATH", help="write a PNG of the traces")
    sim.add_argument("--json", metavar="PATH", help="write the figures as JSON")
    sim.set_defaults(func=_cmd_sim)

    from robustpid.realtime.command import register as register_loop_check

    register_loop_check(sub)

    if importlib.util.find_spec("numpy") is None:  # tuning needs numpy, scipy, python-control
        tune = sub.add_parser("tune", help="tune a plant's PID (needs robustpid[analysis])")
        tune.add_argument("rest", nargs=argparse.REMAINDER)
        tune.set_defaults(func=_needs_extra)
    else:  # the parser alone loads no numpy: robustpid.tuning imports its parts when used
        from robustpid.tuning.command import register as register_tune

        register_tune(sub)

    bench = sub.add_parser("bench", help="the control-quality benchmarks (default: pendulum)")
    bench.add_argument(
        "target",
        nargs="?",
        default="pendulum",
        choices=["pendulum", "altitude", "quadrotor"],
        help="which benchmark (default: pendulum)",
    )
    bench.add_argument("--episodes", type=int, default=50, help="episodes per controller")
    bench.add_argument("--seeds", type=int, default=10, help="quadrotor: seeds per gust level")
    bench.add_argument(
        "--ceiling-episodes", type=int, default=8, help="episodes per push-ceiling step (0: skip)"
    )
    bench.add_argument("--jobs", type=int, default=None, help="worker processes (default: all)")
    bench.add_argument("--json", metavar="PATH", help="write the report as JSON")
    bench.add_argument("--markdown", metavar="PATH", help="write the table as Markdown")
    bench.add_argument(
        "--plots", metavar="DIR", default="bench-plots", help="where the PNGs go ('' for none)"
    )
    bench.add_argument("--quiet", action="store_true", help="no progress bar")
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``robustpid`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except BrokenPipeError:  # e.g. piped into head: not an error of ours
        sys.stderr.close()
        return 0
    except ImportError as exc:  # an optional extra is not installed
        print(
            f"robustpid {args.command}: {exc}. Install the extras: "
            "python3 -m pip install 'robustpid[all]' (from a checkout: '.[all]')",
            file=sys.stderr,
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
