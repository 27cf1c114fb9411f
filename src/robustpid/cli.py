"""The ``robustpid`` command: parses, calls the library, prints or writes files. Nothing else.

The conventions of every sub-command (the framework is :mod:`robustpid._cliargs`):

- every option is checked when it is parsed, before any work: numbers are finite and within a
  stated range, output paths can be written, options that do not apply to a target are refused;
- a user error is one line on stderr and exit status 2, never a traceback;
- SIGINT (Ctrl-C) and SIGTERM end any command within a second with one line and exit status
  130 or 143 (a benchmark cancels its queued episodes and stops its worker processes);
- JSON written is standard: ``null`` and a ``<key>_reason`` where a figure does not exist;
- a check whose goal is not met exits 1 (each command's ``--help`` says its statuses).

``robustpid`` alone prints this help on stderr and exits 2 (no command is a usage error).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any, cast

from robustpid import _cliargs, _files
from robustpid._cliargs import (
    Parser,
    UsageError,
    distinct_outputs,
    image_file,
    number,
    output_dir,
    output_file,
)
from robustpid.bench import TARGETS
from robustpid.sim.rigs import RIGS

__all__ = ["build_parser", "main"]

#: ``sim --scenario``: the scenarios of every rig (today the quadrotor's).
SCENARIOS: tuple[str, ...] = tuple(
    dict.fromkeys(name for rig in RIGS.values() for name in rig.scenarios)
)
#: ``sim --seconds`` at least: a few ticks of the slowest default loop (the quadrotor's position
#: loop at 50 Hz), so that the metrics describe a closed loop.
SIM_MIN_SECONDS = 0.1
#: ``sim --seconds`` at most: an hour simulated. Every signal is recorded at the control rate
#: (the quadrotor's hour, extrapolated from a minute: about 2 GB and 5 minutes of one core).
SIM_MAX_SECONDS = 3600.0
#: Seeds are in ``0 .. 2**32 - 1`` (numpy's generators take non-negative integers).
SEED_MAX = 2**32 - 1
#: ``demo --setpoint`` [m]: from twice the 5 cm settling band to what the 15 s run can settle.
DEMO_SETPOINT_M = (0.1, 5.0)
#: ``demo --held`` at most [s]: the demo runs 15 s, so at least 5 s of flight after release.
DEMO_HELD_MAX_S = 10.0
#: Bounds of the benchmarks' counts (each a few hours of work at its maximum).
BENCH_MAX_EPISODES = 10_000
BENCH_MAX_CEILING_EPISODES = 1_000
BENCH_MAX_SEEDS = 1_000
BENCH_MAX_JOBS = 256


def _cmd_demo(args: argparse.Namespace) -> int:
    from robustpid.demo import format_results, run_demo

    print(f"Altitude hold of a Crazyflie-class quadrotor, setpoint {args.setpoint:g} m.")
    for held in args.held:
        what = "free take-off" if held == 0 else f"held on the ground for {held:g} s, then let go"
        print(f"\n{what}:\n")
        print(format_results(run_demo(setpoint=args.setpoint, held_s=held)))
    return 0


def _telemetry_file(text: str) -> str:
    # sim --record: an output_file whose suffix names the format
    path = output_file(text)
    if Path(path).suffix.lower() not in (".mcap", ".csv"):
        raise argparse.ArgumentTypeError(f"{text!r} must end in .mcap or .csv (the format)")
    return path


_telemetry_file.__name__ = "output_file"  # the kind of check, as argparse and the tests name it


def _cmd_sim(args: argparse.Namespace) -> int:
    distinct_outputs(args, "json", "plot", "record")
    mcap = ["mcap"] if args.record and args.record.lower().endswith(".mcap") else []
    _cliargs.require("numpy", *(["matplotlib"] if args.plot else []), *mcap)
    from robustpid.sim import PLANTS, default_simulator, result_metrics

    if args.list:
        print("\n".join(PLANTS))
        return 0
    if args.plant is None:
        raise UsageError(f"name a plant: {', '.join(PLANTS)}")
    if args.plant not in PLANTS:
        raise UsageError(f"unknown plant {args.plant!r}; choose from {', '.join(PLANTS)}")
    seconds = args.seconds
    if args.scenario is not None:
        if args.scenario not in RIGS[args.plant].scenarios:
            with_scenarios = " and the ".join(n for n, rig in RIGS.items() if rig.scenarios)
            raise UsageError(
                f"--scenario applies to the {with_scenarios} only, not to {args.plant}"
            )
        from robustpid.sim.vehicle_setups import quadrotor_scenario

        sim, x0, scenario_s = quadrotor_scenario(args.scenario, args.seed)
        seconds = scenario_s if seconds is None else seconds
    else:
        sim, x0 = default_simulator(args.plant, seed=args.seed)
    if args.record:
        result = _recorded_run(args, sim, x0, 10.0 if seconds is None else seconds)
    else:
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
        _cliargs.write_json(args.json, report)
    if args.plot:
        if args.plant == "quadrotor":
            from robustpid.plotting import plot_quadrotor

            plot_quadrotor(result, args.plot, title=f"quadrotor: {args.scenario or 'take-off'}")
        else:
            from robustpid.plotting import plot_result

            plot_result(result, args.plot)
    return 0


def _recorded_run(args: argparse.Namespace, sim: Any, x0: Any, seconds: float) -> Any:
    # sim --record: the run's PID loops to a telemetry file, written whole or not at all
    import dataclasses

    from robustpid.sim import CascadeLoop, PIDLoop
    from robustpid.telemetry import Recorder

    if not any(isinstance(c, (PIDLoop, CascadeLoop)) for c in sim.controllers):
        kinds = ", ".join(sorted({type(c).__name__ for c in sim.controllers}))
        raise UsageError(
            f"--record: the {args.plant} setup's controller ({kinds}) is not a PIDLoop or "
            "CascadeLoop, the loops the recorder knows"
        )
    rig = RIGS[args.plant]
    config = {
        "plant": args.plant,
        "scenario": args.scenario,
        "seed": args.seed,
        "seconds": seconds,
        "physics_hz": sim.physics_hz,
        "rig": dataclasses.asdict(rig) if dataclasses.is_dataclass(rig) else repr(rig),
    }
    # a simulation has no deadline: its ticks wait for the writer instead of being dropped
    with (
        _files.atomic_path(args.record) as tmp,
        Recorder(tmp, config=config, when_full="wait") as rec,
    ):
        return sim.run(seconds, x0, recorder=rec)


class _Progress:
    """``progress(done, total)`` on stderr for the benchmark's tasks.

    On a terminal, a tqdm bar (when tqdm is installed: ``robustpid[bench]``); elsewhere (a CI
    log, a file) or without tqdm, a plain line at each tenth of the work (no carriage-return
    frames).
    """

    def __init__(self, label: str, stream: IO[str] | None = None) -> None:
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self._tqdm: Any = None
        self._bar: Any = None
        self._next_tenth = 1
        isatty = getattr(self.stream, "isatty", None)
        if callable(isatty) and isatty():
            try:
                self._tqdm = importlib.import_module("tqdm").tqdm
            except ImportError:
                self._tqdm = None

    def __call__(self, done: int, total: int) -> None:
        """Report ``done`` of ``total`` tasks."""
        if self._tqdm is not None:
            if self._bar is None:
                self._bar = self._tqdm(
                    total=total, desc=self.label, unit="task", file=self.stream, leave=True
                )
            self._bar.update(done - self._bar.n)
            return
        tenth = 10 * done // total if total else 10
        if tenth >= self._next_tenth:
            self._next_tenth = tenth + 1
            print(f"{self.label}: {done}/{total} tasks done", file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar (if one was drawn)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _emit(args: argparse.Namespace, report: dict[str, Any], table: str) -> None:
    # a benchmark's table on stdout, its report as --json and the table as --markdown
    print(table)
    if args.json:
        _cliargs.write_json(args.json, report, _BENCH_REASONS)
    if args.markdown:
        _files.write_text(args.markdown, table + "\n")


#: Why a benchmark figure is null in the JSON.
_BENCH_REASONS = {
    "recovery_s": "never stayed within 0.1 m of the target for 1 s",
    "reach_s": "never reached the target",
}

#: Options of ``bench`` that apply to some targets only: dest -> (flag, targets, default).
_BENCH_TARGET_OPTIONS: dict[str, tuple[str, tuple[str, ...], object]] = {
    "episodes": ("--episodes", ("pendulum",), 50),
    "ceiling_episodes": ("--ceiling-episodes", ("pendulum",), 8),
    "jobs": ("--jobs", ("pendulum",), None),
    "quiet": ("--quiet", ("pendulum",), False),
    "seeds": ("--seeds", ("quadrotor",), 10),
}


def _cmd_bench(args: argparse.Namespace) -> int:
    _cliargs.per_target(args, args.target, _BENCH_TARGET_OPTIONS)
    distinct_outputs(args, "json", "markdown")
    needs = ["numpy", "scipy"] if args.target == "pendulum" else ["numpy"]
    _cliargs.require(*needs, *(["matplotlib"] if args.plots else []))
    plots = Path(args.plots) if args.plots else None
    if args.target == "pendulum":
        from robustpid.bench.pendulum import run_benchmark
        from robustpid.bench.report import format_table, plot_episode, plot_metrics

        print(
            f"Pendulum rig benchmark: {args.episodes} episodes of 30 s per controller, "
            + (
                f"push ceiling by bisection over {args.ceiling_episodes} episodes."
                if args.ceiling_episodes
                else "no push ceiling."
            ),
            file=sys.stderr,
        )
        progress = None if args.quiet else _Progress("robustpid bench")
        try:
            report = run_benchmark(
                args.episodes,
                jobs=args.jobs,
                ceiling_episodes=args.ceiling_episodes,
                progress=progress,
            )
        finally:
            if progress is not None:
                progress.close()
        _emit(args, report, format_table(report))
        if plots is not None:
            plots.mkdir(parents=True, exist_ok=True)
            written = [
                plot_episode(plots / "pendulum_episode.png"),
                plot_metrics(report, plots / "pendulum_metrics.png"),
            ]
            print(f"plots: {', '.join(map(str, written))}")
        return 0
    if args.target == "altitude":
        from robustpid.bench.altitude import format_altitude, run_altitude_bench

        report = run_altitude_bench(plots)
        _emit(args, report, format_altitude(report))
        if plots is not None:
            print(f"plots: {plots / 'altitude_windup.png'}, {plots / 'altitude_kick.png'}")
        return 0
    from robustpid.bench.quadrotor import format_quadrotor_bench, run_quadrotor_bench

    report = run_quadrotor_bench(args.seeds, plots=plots)
    _emit(args, report, format_quadrotor_bench(report))
    if plots is not None:
        print(f"plots: {', '.join(report['plots'])}")
    return 0


def _needs_analysis(args: argparse.Namespace) -> int:
    raise _cliargs.MissingExtraError(
        "needs numpy, scipy, control: " + _cliargs.install_hint(["numpy", "scipy", "control"])
    )


def _version() -> str:
    # the installed distribution's version; a checkout on sys.path: the package's own, if any
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("robustpid")
    except PackageNotFoundError:
        import robustpid

        return str(getattr(robustpid, "__version__", "unknown"))


class _VersionAction(argparse.Action):
    # like argparse's "version" action, but the version is looked up only when asked for
    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        kwargs.setdefault("help", "print the version and exit")
        super().__init__(
            option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, nargs=0, **kwargs
        )

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> None:
        print(f"robustpid {_version()}")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``robustpid`` command (standard library only)."""
    statuses = _cliargs.exit_statuses()
    parser = Parser(
        prog="robustpid",
        description="Production-grade PID control: demos, simulations, tuning and benchmarks.",
        epilog=(
            "Run 'robustpid COMMAND --help' for a command's options. Every option is checked "
            "before any work; a user error is one line on stderr. 'robustpid' alone prints this "
            "help on stderr and exits 2.\n\n"
            + _cliargs.exit_statuses(goal="a check's goal is NOT MET (loop-check, tune)")
        ),
    )
    parser.add_argument("--version", action=_VersionAction)
    # sub-parsers are Parsers too (argparse makes them of the parent's class)
    sub = cast(
        "argparse._SubParsersAction[argparse.ArgumentParser]",
        parser.add_subparsers(dest="command", metavar="COMMAND", title="commands"),
    )

    demo = sub.add_parser(
        "demo",
        help="a small closed-loop demo: the blocked-drone windup case",
        description=(
            "Altitude hold of a Crazyflie-class quadrotor (15 s, standard library only): the "
            "same gains with a textbook PID and with robustpid's anti-windup strategies, "
            "free and held on the ground for a while, then let go."
        ),
        epilog=_cliargs.exit_statuses(writes=False),
    )
    lo, hi = DEMO_SETPOINT_M
    demo.add_argument(
        "--setpoint",
        type=number(lo, hi),
        default=1.0,
        metavar="M",
        help=f"target height [m], {lo:g} to {hi:g}",
    )
    demo.add_argument(
        "--held",
        type=number(0.0, DEMO_HELD_MAX_S),
        nargs="+",
        default=[0.0, 5.0],
        metavar="S",
        help=f"times held on the ground [s], 0 to {DEMO_HELD_MAX_S:g}, one scenario each",
    )
    demo.set_defaults(func=_cmd_demo)

    sim = sub.add_parser(
        "sim",
        help="run a plant in closed loop with its default controller",
        description="Simulate a plant in closed loop with its default controller (needs "
        "robustpid[sim]; --plot needs robustpid[plot]).",
        epilog=statuses,
    )
    sim.add_argument("plant", nargs="?", help="plant name (see --list)")
    sim.add_argument("--list", action="store_true", help="name the plants and exit")
    sim.add_argument(
        "--seconds",
        type=number(SIM_MIN_SECONDS, SIM_MAX_SECONDS),
        default=None,
        metavar="S",
        help=f"simulated time [s], {SIM_MIN_SECONDS:g} to {SIM_MAX_SECONDS:g} "
        "(default: 10, or the scenario's)",
    )
    sim.add_argument(
        "--scenario",
        choices=SCENARIOS,
        default=None,
        help="a quadrotor demonstration: 1 m steps, a square path in a gust, a 30 degree tilt",
    )
    sim.add_argument(
        "--seed",
        type=number(0, SEED_MAX, integer=True),
        default=0,
        metavar="N",
        help=f"seed of noise and disturbances, 0 to {SEED_MAX}",
    )
    sim.add_argument("--plot", type=image_file, metavar="PATH", help="write a PNG of the traces")
    sim.add_argument("--json", type=output_file, metavar="PATH", help="write the figures as JSON")
    sim.add_argument(
        "--record",
        type=_telemetry_file,
        metavar="PATH",
        help="write every tick of the PID loops as telemetry, .mcap (JSON with schemas, "
        "Foxglove; needs robustpid[logs]) or .csv, the format from the suffix",
    )
    sim.set_defaults(func=_cmd_sim)

    from robustpid.realtime.command import register as register_loop_check

    register_loop_check(sub)

    if importlib.util.find_spec("numpy") is None:  # tuning needs numpy, scipy, python-control
        tune = sub.add_parser("tune", help="tune a plant's PID (needs robustpid[analysis])")
        tune.add_argument("rest", nargs=argparse.REMAINDER)
        tune.set_defaults(func=_needs_analysis)
    else:  # the parser alone loads no numpy: robustpid.tuning imports its parts when used
        from robustpid.tuning.command import register as register_tune

        register_tune(sub)

    bench = sub.add_parser(
        "bench",
        help="the control-quality benchmarks (default: pendulum)",
        description=(
            "The control-quality benchmarks: 'pendulum' (the controller-architecture table, "
            "in worker processes), 'altitude' (windup and derivative kick) and 'quadrotor' "
            "(waypoints in gusts). Needs robustpid[bench]. Options marked with a target apply "
            "to it only; given for another target they are refused."
        ),
        epilog=statuses,
    )
    bench.add_argument(
        "target",
        nargs="?",
        default=TARGETS[0],
        choices=TARGETS,
        help="which benchmark",
    )
    bench.add_argument(
        "--episodes",
        type=number(1, BENCH_MAX_EPISODES, integer=True),
        default=None,
        metavar="N",
        help=f"pendulum: episodes per controller, 1 to {BENCH_MAX_EPISODES} (default: 50)",
    )
    bench.add_argument(
        "--ceiling-episodes",
        type=number(0, BENCH_MAX_CEILING_EPISODES, integer=True),
        default=None,
        metavar="N",
        help="pendulum: episodes per push-ceiling step, 0 (skip the ceiling) to "
        f"{BENCH_MAX_CEILING_EPISODES} (default: 8)",
    )
    bench.add_argument(
        "--jobs",
        type=number(1, BENCH_MAX_JOBS, integer=True),
        default=None,
        metavar="N",
        help=f"pendulum: worker processes, 1 to {BENCH_MAX_JOBS} (default: one per core)",
    )
    bench.add_argument(
        "--quiet",
        action="store_true",
        default=None,
        help="pendulum: no progress (a bar on a terminal, a line per tenth elsewhere)",
    )
    bench.add_argument(
        "--seeds",
        type=number(1, BENCH_MAX_SEEDS, integer=True),
        default=None,
        metavar="N",
        help=f"quadrotor: seeds per gust level, 1 to {BENCH_MAX_SEEDS} (default: 10)",
    )
    bench.add_argument("--json", type=output_file, metavar="PATH", help="write the report as JSON")
    bench.add_argument(
        "--markdown", type=output_file, metavar="PATH", help="write the table as Markdown"
    )
    bench.add_argument(
        "--plots",
        type=output_dir,
        metavar="DIR",
        default="bench-plots",
        help="where the PNGs go ('' for none)",
    )
    bench.set_defaults(func=_cmd_bench)

    from robustpid.sweep.command import register as register_sweep

    register_sweep(sub)
    from robustpid.logs.command import register as register_analyze

    register_analyze(sub)
    return parser


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _ignore_signals() -> None:
    # the command is over: a repeated Ctrl-C must not interrupt the last line with a traceback
    try:
        for num in (signal.SIGINT, signal.SIGTERM):
            signal.signal(num, signal.SIG_IGN)
    except ValueError:  # not the main thread: nothing was installed either
        pass


def _missing_module(exc: ImportError) -> str:
    if isinstance(exc, _cliargs.MissingExtraError):
        return _one_line(exc)
    module = (exc.name or "").split(".")[0]
    if module:
        return f"needs {module}: {_cliargs.install_hint([module])}"
    return f"{_one_line(exc)}: {_cliargs.install_hint(['?'])}"


def _status(code: object) -> int:
    # SystemExit's code as an exit status (argparse: 0 for --help, 2 for an error)
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``robustpid`` command; returns the exit status.

    0: done; 1: a goal not met or an output not written; 2: a usage error (one line on stderr);
    130 / 143: interrupted by SIGINT / SIGTERM (one line on stderr).
    """
    prog = "robustpid"
    with _cliargs.interrupts():
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            if args.command is None:
                parser.print_help(sys.stderr)
                return _cliargs.EXIT_USAGE
            prog = f"robustpid {args.command}"
            return int(args.func(args))
        except SystemExit as exc:
            return _status(exc.code)
        except KeyboardInterrupt as exc:
            _ignore_signals()
            if isinstance(exc, _cliargs.Interrupted) and exc.signum != signal.SIGINT:
                print(f"{prog}: interrupted ({signal.Signals(exc.signum).name})", file=sys.stderr)
                return exc.exit_status
            print(f"{prog}: interrupted", file=sys.stderr)
            return 128 + signal.SIGINT
        except UsageError as exc:
            print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
            return _cliargs.EXIT_USAGE
        except ImportError as exc:  # an optional extra is not installed
            print(f"{prog}: {_missing_module(exc)}", file=sys.stderr)
            return _cliargs.EXIT_USAGE
        except ValueError as exc:  # the library refused a value the parser let through
            print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
            return _cliargs.EXIT_USAGE
        except BrokenPipeError:  # e.g. piped into head: not an error of ours
            _silence_stdout()
            return 0
        except OSError as exc:  # an output could not be written after all (disk full, ...)
            print(f"{prog}: {_one_line(exc)}", file=sys.stderr)
            return _cliargs.EXIT_FAILED


def _silence_stdout() -> None:
    # the reader is gone: point stdout at /dev/null so that the flush at exit does not fail
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


if __name__ == "__main__":
    sys.exit(main())
