"""The ``loop-check`` sub-command: parses, calls :func:`loop_check`, prints and writes files.

Wire it into the ``robustpid`` parser with ``register(subparsers)``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings

from robustpid.realtime.check import (
    BLOCK_S,
    FLOOR_SPIN_FRACTION,
    format_loop_check,
    loop_check,
    plot_dt_histogram,
)
from robustpid.realtime.profile import (
    CONTROL_FIFO_PRIORITY,
    CONTROL_REPHASE_AFTER,
    CONTROL_SPIN_S,
    RealtimeError,
    RealtimeProfile,
    RealtimeWarning,
)

__all__ = ["register"]


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be finite and > 0, got {text!r}")
    return value


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"must be finite and >= 0, got {text!r}")
    return value


def _cpu(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a CPU number: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"a CPU number is >= 0, got {text!r}")
    return value


def _priority(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a priority: {text!r}") from None
    if not 1 <= value <= 99:
        raise argparse.ArgumentTypeError(f"a SCHED_FIFO priority is in 1..99, got {text!r}")
    return value


def _cmd_loop_check(args: argparse.Namespace) -> int:
    if args.pin is not None:
        if not hasattr(os, "sched_getaffinity"):
            print("robustpid loop-check: --pin needs os.sched_setaffinity (Linux)", file=sys.stderr)
            return 2
        allowed = sorted(os.sched_getaffinity(0))
        if args.pin not in allowed:
            print(
                f"robustpid loop-check: --pin {args.pin}: this process may use CPUs {allowed}",
                file=sys.stderr,
            )
            return 2
    if args.no_fifo:
        priority = None
    elif args.fifo is not None:
        priority = args.fifo
    else:
        priority = CONTROL_FIFO_PRIORITY
    profile = RealtimeProfile.control(
        spin_s=args.spin_us / 1e6,
        cpus=None if args.pin is None else (args.pin,),
        fifo_priority=priority,
        strict=args.fifo is not None,  # asked for explicitly: no silent fallback
    )
    loops = "the runner and the naive loop" if args.no_floor else "the runner, naive loop and floor"
    print(
        f"measuring {loops}, {args.seconds:g} s each at {args.rate:g} Hz, taking turns...",
        file=sys.stderr,
        flush=True,
    )
    try:
        with warnings.catch_warnings():
            # what could not be applied is printed with the report, as a note
            warnings.simplefilter("ignore", RealtimeWarning)
            result = loop_check(args.rate, args.seconds, profile=profile, floor=not args.no_floor)
    except RealtimeError as exc:
        print(f"robustpid loop-check: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("robustpid loop-check: interrupted", file=sys.stderr)
        return 130
    print(format_loop_check(result))
    status = 0
    if args.json is not None:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(result.to_json(), f, indent=2)
            f.write("\n")
        print(f"wrote {args.json}")
    if args.plot is not None:
        try:
            plot_dt_histogram(result, args.plot)
        except ImportError as exc:
            print(f"robustpid loop-check: {exc}", file=sys.stderr)
            status = 1
        else:
            print(f"wrote {args.plot}")
    return status


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``loop-check`` sub-command to the ``robustpid`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``parser.add_subparsers()`` returned. The handler is stored as ``func`` in the
        parsed namespace: ``args.func(args)`` runs it and returns the exit status.
    """
    p = subparsers.add_parser(
        "loop-check",
        help="measure the real-time loop runner beside a naive time.sleep loop",
        description=(
            "Run a PID on a simulated plant in the real-time loop runner, in a naive "
            "'step(dt); time.sleep(period)' loop and in the floor (the runner spinning "
            f"{FLOOR_SPIN_FRACTION:.0%} of each period, which shows the pauses of the host), "
            f"taking turns in blocks of {BLOCK_S:g} s so that all meet the same host noise, and "
            "print the jitter of each. The runner uses the real-time profile recommended for "
            "control loops: absolute deadlines, restarted after a tick later than "
            f"{CONTROL_REPHASE_AFTER:g} period, 1 ns timer slack, the GC paused, a "
            f"{CONTROL_SPIN_S * 1e6:g} us spin finish and SCHED_FIFO priority "
            f"{CONTROL_FIFO_PRIORITY} where permitted."
        ),
    )
    p.add_argument(
        "--rate", type=_positive_float, default=1000.0, help="loop rate [Hz] (default %(default)g)"
    )
    p.add_argument(
        "--seconds",
        type=_positive_float,
        default=10.0,
        help="how long each loop runs [s] (default %(default)g)",
    )
    p.add_argument(
        "--pin", type=_cpu, default=None, metavar="CPU", help="pin the runner to this CPU"
    )
    fifo = p.add_mutually_exclusive_group()
    fifo.add_argument(
        "--fifo",
        type=_priority,
        nargs="?",
        const=CONTROL_FIFO_PRIORITY,
        default=None,
        metavar="PRIORITY",
        help=(
            "insist on SCHED_FIFO for the runner, at PRIORITY (default %(const)s): fail if it is "
            "not permitted (it needs root, CAP_SYS_NICE or ulimit -r). Without this option the "
            "runner tries SCHED_FIFO and falls back to the normal scheduler with a note"
        ),
    )
    fifo.add_argument(
        "--no-fifo",
        action="store_true",
        help="run the runner under the normal scheduler",
    )
    p.add_argument(
        "--spin-us",
        type=_non_negative_float,
        default=CONTROL_SPIN_S * 1e6,
        metavar="US",
        help=(
            "spin finish of the runner [us] (default %(default)g; 0: sleep only). "
            "Costs about US x rate of one core"
        ),
    )
    p.add_argument(
        "--no-floor",
        action="store_true",
        help=f"skip the floor (it costs {FLOOR_SPIN_FRACTION:.0%} of one core while it runs)",
    )
    p.add_argument("--json", default=None, metavar="PATH", help="write the figures as JSON")
    p.add_argument(
        "--plot",
        default=None,
        metavar="PATH",
        help="write a histogram of dt (needs matplotlib: pip install 'robustpid[plot]')",
    )
    p.set_defaults(func=_cmd_loop_check)
