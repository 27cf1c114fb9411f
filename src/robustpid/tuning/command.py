"""``robustpid tune PLANT --method model|relay|step|manual``: the CLI's tuning sub-command.

:mod:`robustpid.cli` calls :func:`register` with its sub-parsers; this module only parses,
calls :func:`robustpid.tuning.tune_plant`, prints and writes files. It imports only the
standard library: the parser is built for every ``robustpid`` command.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from typing import Any

from robustpid._cliargs import (
    UsageError,
    distinct_outputs,
    image_file,
    number,
    output_dir,
    output_file,
    write_json,
)
from robustpid.sim.rigs import RIGS

__all__ = ["EXIT_FAILED", "EXIT_TUNED", "register"]

# The plants and loops, from the rigs (robustpid.sim.rigs loads no third-party package): the
# rigs that offer a loop, as robustpid.tuning.plants.PLANTS, and the loops of those that offer
# more than one (--loop). The methods, rules and seed range are robustpid.tuning's, which loads
# numpy: this module repeats them and a test checks that they agree.
_PLANTS = tuple(name for name, rig in RIGS.items() if rig.loops)
_MULTI_LOOP = tuple(name for name in _PLANTS if len(RIGS[name].loops) > 1)
_LOOPS = tuple(dict.fromkeys(lp for name in _MULTI_LOOP for lp in RIGS[name].loop_names))
_METHODS = ("model", "relay", "step", "manual")
_RULES = ("amigo", "tyreus_luyben", "tyreus_luyben_pi", "ziegler_nichols", "ziegler_nichols_pi")
_RELAY_RULE = "tyreus_luyben"
_MAX_SEED = 2**32 - 1

#: Exit statuses of ``tune`` (also in its ``--help``).
EXIT_TUNED = 0
EXIT_FAILED = 1

_EPILOG = (
    f"exit status: {EXIT_TUNED} tuned, the closed loop stable on the linearised model and (for "
    f"--method manual) the procedure's criteria met; {EXIT_FAILED} it ran but a criterion is "
    "NOT MET: the closed loop is unstable or manual's step-4 offset criterion failed (stderr "
    "says which; the gains are still printed and written), or the relay found no limit cycle "
    "(nothing written); 2 a usage error, or an experiment the loop cannot take (nothing run); "
    "130 or 143 interrupted by Ctrl-C or SIGTERM (nothing written). The DC motor has two "
    "loops: --loop speed (the default for model and step) and --loop position (the default, "
    "and the only one, for relay and manual)."
)


def _steps_dir(plot: str) -> Path:
    # where --method manual puts its four step plots, beside --plot
    path = Path(plot)
    return path.with_suffix("").with_name(path.stem + "-steps")


def _loops_text() -> str:
    # "the dc_motor (speed or position)": the plants with a choice of loop, and their loops
    return " and ".join(
        f"the {name} ({' or '.join(RIGS[name].loop_names)})" for name in _MULTI_LOOP
    )


def _check(args: argparse.Namespace) -> None:
    # the options that do not apply, found before any work
    if args.loop is not None and args.plant not in _MULTI_LOOP:
        raise UsageError(f"--loop is for {_loops_text()}; {args.plant} has one loop")
    if args.rule is not None and args.method != "relay":
        raise UsageError(
            f"--rule is the relay's rule (--method relay), not for --method {args.method}"
        )
    if args.seed is not None and args.method == "model":
        raise UsageError("--seed is the noise of the experiments; --method model runs none")
    distinct_outputs(args, "json", "plot")
    if args.plot is not None:
        if args.method == "manual":
            try:
                output_dir(str(_steps_dir(args.plot)))
            except argparse.ArgumentTypeError as exc:
                raise UsageError(f"--plot: the step plots' folder: {exc}") from None
        if importlib.util.find_spec("matplotlib") is None:
            raise ImportError("--plot needs matplotlib: pip install 'robustpid[plot]'")


def _cmd_tune(args: argparse.Namespace) -> int:
    from robustpid.logs.command import tune_log_command, uses_log

    if uses_log(args):  # tune from a flight log: --log (robustpid.logs)
        return tune_log_command(args)
    _check(args)
    from robustpid.tuning.plants import (
        ExperimentFailedError,
        UnsafeExperimentError,
        check_experiment,
        default_loop,
        describe_loop,
        tune_plant,
    )

    loop = args.loop if args.loop is not None else default_loop(args.plant, args.method)
    seed = 0 if args.seed is None else args.seed
    try:
        check_experiment(args.plant, args.method, loop)
        print(
            f"tuning the {args.plant}'s {loop} loop ({describe_loop(args.plant, loop)}) by "
            f"--method {args.method}...",
            file=sys.stderr,
            flush=True,
        )
        result = tune_plant(args.plant, args.method, seed=seed, loop=loop, rule=args.rule)
    except UnsafeExperimentError as exc:
        print(f"robustpid tune: {exc}", file=sys.stderr)
        return 2
    except ExperimentFailedError as exc:
        print(f"robustpid tune: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(result.format())
    if args.json:
        write_json(args.json, result.to_dict())
    if args.plot:
        from robustpid.tuning.plotting import plot_guided, plot_report

        plot_report(result.report, args.plot, f"{result.plant} {result.method}:")
        if result.guided is not None:
            plot_guided(result.guided, _steps_dir(args.plot))
    problems = result.problems
    for problem in problems:
        print(f"robustpid tune: {problem}", file=sys.stderr)
    return EXIT_FAILED if problems else EXIT_TUNED


def register(subparsers: Any) -> None:
    """Add ``tune`` to the ``robustpid`` command's sub-parsers.

    The handler, ``args.func(args)``, returns the exit status (:data:`EXIT_TUNED`,
    :data:`EXIT_FAILED`, or 2 for an experiment the loop cannot take) and raises
    :class:`robustpid._cliargs.UsageError` for an option that does not apply, before any work.
    """
    tune = subparsers.add_parser(
        "tune",
        help="tune a plant's PID (relay, bump test, guided manual or model)",
        description=(
            "Tune a named plant's loop in simulation and judge the gains on its linearised "
            "model (margins, Ms, bandwidth, step and load responses)."
        ),
        epilog=_EPILOG,
    )
    tune.add_argument("plant", nargs="?", choices=_PLANTS, help="the plant (or --log)")
    tune.add_argument(
        "--method",
        choices=_METHODS,
        default="model",
        help=(
            "how: model (a rule on the plant's model), relay (relay auto-tune), step (bump test "
            "and a fitted model), manual (the guided four steps); relay, step and manual are "
            "refused on the unstable pendulum (default: %(default)s)"
        ),
    )
    tune.add_argument(
        "--loop",
        choices=_LOOPS,
        default=None,
        help=(
            f"{' and '.join(_MULTI_LOOP)} only: the {' or the '.join(_LOOPS)} loop (default: "
            "speed for model and step, position for relay and manual, the only loop they can "
            "tune)"
        ),
    )
    tune.add_argument(
        "--rule",
        choices=_RULES,
        default=None,
        help=(
            "relay only: the rule from the relay's Ku and Pu; Ziegler-Nichols is flagged "
            f"aggressive (default: {_RELAY_RULE}, the PID these integrating loops need)"
        ),
    )
    tune.add_argument(
        "--seed",
        type=number(0, _MAX_SEED, integer=True),
        default=None,
        help=(
            f"noise seed of the experiments (relay, step, manual), 0 to {_MAX_SEED} (default: 0)"
        ),
    )
    tune.add_argument(
        "--plot",
        type=image_file,
        metavar="PATH",
        help=(
            "PNG of the step and load responses (needs matplotlib); --method manual adds one "
            "per step in the folder STEM-steps beside it (m.png: m-steps)"
        ),
    )
    tune.add_argument(
        "--json", type=output_file, metavar="PATH", help="write gains and report as JSON"
    )
    from robustpid.logs.command import add_log_options

    add_log_options(tune)
    tune.set_defaults(func=_cmd_tune)
