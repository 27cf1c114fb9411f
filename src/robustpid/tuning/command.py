"""``robustpid tune PLANT --method model|relay|step|manual``: the CLI's tuning sub-command.

:mod:`robustpid.cli` calls :func:`register` with its sub-parsers; this module only parses,
calls :func:`robustpid.tuning.tune_plant`, prints and writes files. It imports only the
standard library: the parser is built for every ``robustpid`` command.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import re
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


def _fopdt(text: str) -> tuple[float, float, float]:
    # --fopdt K,T,L: three finite numbers, K > 0, T > 0, L >= 0
    parts = text.split(",")
    try:
        k, tc, dead = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected K,T,L (gain, time constant [s], dead time [s]), got {text!r}"
        ) from None
    if not all(map(math.isfinite, (k, tc, dead))) or k <= 0 or tc <= 0 or dead < 0:
        raise argparse.ArgumentTypeError(
            f"K and T must be finite and > 0, L finite and >= 0; got {text!r}"
        )
    return k, tc, dead


def _host(text: str) -> str:
    # --host: an IP address or a host name, nothing else
    if not re.fullmatch(r"[A-Za-z0-9.:-]{1,253}", text) or text.startswith("-"):
        raise argparse.ArgumentTypeError(f"not a host name or address: {text!r}")
    return text


def _cmd_web(args: argparse.Namespace) -> int:
    # --web: the tuning page (robustpid.web) for the plant's loop or the --fopdt model
    for name in ("method", "rule", "seed", "plot", "json"):
        if getattr(args, name) not in (None, "model"):
            raise UsageError(f"--{name} is not for --web (the page tunes with tune_for)")
    from robustpid._cliargs import require

    require("numpy", "scipy", "control", "starlette", "uvicorn", "plotly")
    from robustpid.tuning.loops import LOOPS
    from robustpid.web import fopdt_target, plant_target, serve

    if args.fopdt is not None:
        target = fopdt_target(*args.fopdt)
    else:
        from robustpid.sim.rigs import loop_key

        loop = args.loop if args.loop is not None else RIGS[args.plant].loop_names[0]
        key = loop_key(args.plant, loop)
        if key not in LOOPS:  # pragma: no cover - the parser offers the rigs' loops
            raise UsageError(f"no {loop} loop on the {args.plant}")
        target = plant_target(key)
    return serve(target, host=args.host, port=args.port, open_browser=not args.no_browser)


def _cmd_tune(args: argparse.Namespace) -> int:
    from robustpid.logs.command import tune_log_command, uses_log

    if uses_log(args):  # tune from a flight log: --log (robustpid.logs)
        return tune_log_command(args)

    if args.plant is None and args.fopdt is None:
        raise UsageError("name a plant, or give --fopdt K,T,L with --web")
    if args.fopdt is not None and (args.plant is not None or not args.web):
        raise UsageError("--fopdt is the model of the page: use it with --web and no plant")
    if not args.web and (args.no_browser or args.port is not None or args.host is not None):
        raise UsageError("--no-browser, --port and --host are for --web")
    if args.web:
        args.host = "127.0.0.1" if args.host is None else args.host
        args.port = 0 if args.port is None else args.port
        return _cmd_web(args)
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
    tune.add_argument(
        "plant", nargs="?", choices=_PLANTS, help="the plant (none with --log or --fopdt)"
    )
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
    web = tune.add_argument_group("the tuning page (needs robustpid[web])")
    web.add_argument(
        "--web",
        action="store_true",
        help="open the tuning page in the browser: sliders, plots, pin and export",
    )
    web.add_argument(
        "--fopdt",
        type=_fopdt,
        metavar="K,T,L",
        help="with --web and no plant: the FOPDT K e^(-L s)/(T s + 1), T and L in seconds",
    )
    web.add_argument("--no-browser", action="store_true", help="print the URL, open no browser")
    web.add_argument(
        "--port",
        type=number(0, 65535, integer=True),
        default=None,
        help="TCP port of the page, 0 to 65535; 0 picks a free one (default: 0)",
    )
    web.add_argument(
        "--host",
        type=_host,
        default=None,
        help="address to listen on; anything but this machine's loopback warns "
        "(default: 127.0.0.1)",
    )

    from robustpid.logs.command import add_log_options

    add_log_options(tune)
    tune.set_defaults(func=_cmd_tune)
