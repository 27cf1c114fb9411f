"""``robustpid analyze LOG``: the closed-loop step response of each loop of a flight log.

:mod:`robustpid.cli` calls :func:`register` with its sub-parsers; ``robustpid tune --log`` calls
:func:`run_tune_log`. This module only parses, calls :mod:`robustpid.logs` (which detects the
format and judges each loop), prints and writes files. It imports only the standard library at
load: the parser is built for every ``robustpid`` command.
"""

from __future__ import annotations

import argparse
import re
import sys
import textwrap
from pathlib import Path
from typing import Any

from robustpid._cliargs import (
    Examples,
    UsageError,
    distinct_outputs,
    exit_statuses,
    image_file,
    output_file,
    require,
    structured,
    write_json,
)

__all__ = [
    "AXES",
    "FORMATS",
    "add_log_options",
    "parse_gains",
    "plot_analysis",
    "register",
    "run_tune_log",
    "tune_log_command",
    "uses_log",
]

#: ``--axis``: PX4's rate loops, or all the loops of the log.
AXES = ("roll", "pitch", "yaw", "all")
#: ``--format``: the log formats (as :data:`robustpid.logs.FORMATS`; a test checks they agree).
FORMATS = ("ulog", "mcap", "rosbag2", "csv")
#: ``--time-unit``: the units of a CSV's time column.
TIME_UNITS = ("s", "ms", "us", "ns")
#: A loop's name (robustpid's telemetry: [A-Za-z0-9_.]+).
_LOOP_NAME = re.compile(r"[A-Za-z0-9_.]+")
#: The gains ``--gains`` takes.
GAIN_NAMES = ("kp", "ki", "kd", "kff")


def _axis(text: str) -> str:
    if not _LOOP_NAME.fullmatch(text):
        raise ValueError(
            f"{text!r} is not a loop: roll, pitch, yaw, all, roll_angle, ..., or a robustpid "
            "loop's name (letters, digits, _ and .)"
        )
    return text


def parse_gains(text: str) -> dict[str, float]:
    """``"kp=0.15,ki=0.2,kd=0.003"`` as a dict of finite gains >= 0 (kp, ki, kd, kff).

    Parameters
    ----------
    text : str
        Comma-separated ``NAME=VALUE`` pairs, each name at most once.

    Returns
    -------
    dict of str to float
        The gains given.

    Raises
    ------
    ValueError
        For an unknown or repeated name, or a value that is not a finite number >= 0.
    """
    import math

    gains: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        name = name.strip()
        if not sep or name not in GAIN_NAMES:
            raise ValueError(
                f"{part.strip()!r}: give NAME=VALUE with NAME in {', '.join(GAIN_NAMES)}"
            )
        if name in gains:
            raise ValueError(f"{name} is given twice")
        try:
            x = float(value)
        except ValueError:
            raise ValueError(f"{name}: {value.strip()!r} is not a number") from None
        if not math.isfinite(x) or x < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {value.strip()}")
        gains[name] = x
    return gains


def _read(args: argparse.Namespace) -> Any:
    # the log, its format detected (robustpid.logs raises LogError, a one-line ValueError)
    require("numpy")
    from robustpid.logs import read_log

    csv_options = {
        "time": getattr(args, "time", None),
        "time_unit": getattr(args, "time_unit", None),
        "setpoint": getattr(args, "setpoint", None),
        "measurement": getattr(args, "measurement", None),
        "command": getattr(args, "command_column", None),
    }
    given = {k: v for k, v in csv_options.items() if v is not None}
    path = Path(args.log)
    if not path.exists():
        raise UsageError(f"{args.log}: no such file")
    fmt = getattr(args, "format", None)
    if not given:
        return read_log(path, fmt=fmt)
    from robustpid.logs import detect_format

    actual = fmt or detect_format(path)
    if actual == "csv":
        return read_log(path, fmt="csv", **given)
    # another format: the time is the log's own; the loop's signals are named by the options
    timing = [k for k in ("time", "time_unit") if k in given]
    if timing:
        flags = ", ".join("--" + k.replace("_", "-") for k in timing)
        raise UsageError(f"{flags}: CSV options, but {path.name} is {actual}")
    table = read_log(path, fmt=actual)
    for role, name in given.items():
        if name not in table:
            try:
                table[name]
            except KeyError as exc:
                raise UsageError(f"--{role}: {exc.args[0]}") from None
        table.metadata[role] = name
    return table


def _axes(args: argparse.Namespace, table: Any) -> list[str] | None:
    # --axis all: the log's loops (analyze_log's default); a named one must be in the log
    from robustpid.logs import loop_names

    names = loop_names(table)
    if args.axis == "all":
        if not names:
            raise UsageError(_no_loop(table))
        if "setpoint" in table.metadata and "measurement" in table.metadata:
            return ["loop"]  # the signals named on the command line
        return None
    if args.axis not in names:
        if not names:
            raise UsageError(_no_loop(table))
        raise UsageError(f"{table.source} has no loop {args.axis!r}; it has {', '.join(names)}")
    return [args.axis]


def _no_loop(table: Any) -> str:
    if table.format == "csv":
        return (
            f"{table.source}: name the loop's columns with --setpoint COL --measurement COL "
            f"(columns: {', '.join(table.names())})"
        )
    return f"{table.source}: no loop found (no PX4 rate setpoint, no robustpid loop)"


def _fmt(x: object, unit: str, scale: float = 1.0) -> str:
    return "n/a" if x is None else f"{float(x) * scale:.3g}{unit}"  # type: ignore[arg-type]


def _summary_lines(report: dict[str, Any]) -> list[str]:
    lines = []
    for axis, entry in report["axes"].items():
        if entry.get("excited"):
            lines.append(
                f"{axis}: step response from {entry.get('windows', 0)} windows: rise "
                f"{_fmt(entry.get('rise_time_s'), ' s')}, overshoot "
                f"{_fmt(entry.get('overshoot_pct'), ' %')}, settling "
                f"{_fmt(entry.get('settling_time_s'), ' s')}"
            )
            if entry.get("reason"):
                lines.append(f"  caveat: {entry['reason']}")
        else:
            lines.append(f"{axis}: {entry.get('reason')}")
        est = entry.get("evidence", {}).get("estimate") or {}
        if est:
            shown = ", ".join(
                f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in est.items()
            )
            lines.append(f"  evidence: {shown}")
        window = (entry.get("evidence", {}).get("flight") or {}).get("analysed_s")
        if window:
            lines.append(f"  analysed: the flight, {window[0]:.1f} s to {window[1]:.1f} s")
        for role, gap in (entry.get("gaps") or {}).items():
            if gap.get("count"):
                lines.append(
                    f"  dropouts of the {role} ({gap['name']}): {gap['count']} longer than "
                    f"{gap['factor']:g} x its median interval, the longest "
                    f"{1e3 * gap['longest_s']:.3g} ms, {100 * gap['share']:.2g}% of the time"
                )
    return lines


def _cmd_analyze(args: argparse.Namespace) -> int:
    distinct_outputs(args, "json", "plot")
    require("numpy", "scipy", *(["matplotlib"] if args.plot else []))
    from robustpid.logs import analyze_log

    if args.log is None:
        raise UsageError("name the log to analyse")
    table = _read(args)
    span = table.log_span_s
    print(
        f"{table.source}: {table.format}, {len(table.signals)} signals"
        + (f", {span[1] - span[0]:.1f} s" if span else "")
    )
    for note in table.notes:
        print(f"  note: {note}")
    report, loops = analyze_log(table, _axes(args, table))
    for line in _summary_lines(report):
        print(line)
    if args.json:
        write_json(args.json, report)
    if args.plot:
        plot_analysis(report, loops, args.plot)
        print(f"plot: {args.plot}")
    return 0


def plot_analysis(report: dict[str, Any], loops: dict[str, Any], path: str) -> None:
    """Per loop, a row: the setpoint and measurement traces, and the estimated step response.

    The step response is drawn with its spread band (one standard deviation over the windows);
    where there is none, the panel says why.

    Parameters
    ----------
    report : dict
        :func:`robustpid.logs.analyze_log`'s report.
    loops : dict of str to LoopSignals
        The loops it read.
    path : str
        The image to write.
    """
    import numpy as np

    from robustpid._files import atomic_path
    from robustpid.plotting import pyplot

    plt = pyplot()
    axes_names = list(report["axes"])
    rows = max(1, len(axes_names))
    fig, grid = plt.subplots(
        rows, 2, figsize=(12, 3.2 * rows), squeeze=False, gridspec_kw={"width_ratios": [2, 1]}
    )
    for row, name in enumerate(axes_names):
        entry = report["axes"][name]
        trace, step = grid[row]
        loop = loops.get(name)
        unit = f" [{loop.units}]" if loop is not None and loop.units else ""
        if loop is not None:
            src = loop.sources
            trace.plot(loop.t_s, loop.setpoint, lw=0.8, label=f"setpoint ({src['setpoint']})")
            trace.plot(
                loop.t_s, loop.measurement, lw=0.8, label=f"measurement ({src['measurement']})"
            )
            trace.legend(loc="upper right", fontsize=7)
        window = (entry.get("evidence", {}).get("flight") or {}).get("analysed_s")
        during = f" (the flight, {window[0]:.1f} to {window[1]:.1f} s)" if window else ""
        trace.set_title(f"{name}: setpoint and measurement{during}", fontsize=9)
        trace.set_xlabel("time [s]")
        trace.set_ylabel(name + unit)
        trace.grid(alpha=0.3)
        sr = entry.get("step_response")
        if sr:
            t = np.asarray(sr["t_s"])
            y = np.asarray(sr["y"])
            s = np.asarray(sr["spread"])
            step.fill_between(t, y - s, y + s, alpha=0.3, label="spread (1 std over windows)")
            step.plot(t, y, lw=1.5, label=f"estimate ({entry.get('windows', 0)} windows)")
            step.axhline(1.0, color="k", lw=0.6, ls="--")
            step.set_ylim(min(-0.1, float(np.min(y - s))), max(1.5, float(np.max(y + s))))
            step.legend(loc="lower right", fontsize=7)
            step.set_title(
                f"step response: rise {_fmt(entry.get('rise_time_s'), ' s')}, overshoot "
                f"{_fmt(entry.get('overshoot_pct'), ' %')}",
                fontsize=9,
            )
        else:
            step.set_axis_off()
            why = textwrap.fill(str(entry.get("reason")), 60)
            step.text(0.0, 1.0, why, va="top", ha="left", fontsize=7, transform=step.transAxes)
            step.set_title(f"{name}: no step response", fontsize=9)
        step.set_xlabel("time after the step [s]")
        step.grid(alpha=0.3)
    fig.suptitle(f"{report['source']} ({report['format']})", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format=Path(path).suffix.lstrip(".").lower() or "png")
    plt.close(fig)


def _csv_options(parser: argparse.ArgumentParser, only: str) -> None:
    # the columns of a CSV from another tool (``only``: "--log only, " where they are optional)
    parser.add_argument(
        "--time", metavar="COL", help=f"{only}CSV: the time column (default: detected)"
    )
    parser.add_argument(
        "--time-unit",
        choices=TIME_UNITS,
        default=None,
        help=f"{only}CSV: the time column's unit (default: from its name, else from its step)",
    )
    parser.add_argument(
        "--setpoint",
        metavar="COL",
        help=f"{only}the setpoint: a CSV's column, or any log's signal (imu.angular_velocity.x)",
    )
    parser.add_argument(
        "--measurement", metavar="COL", help=f"{only}the measurement: a column or a signal"
    )
    parser.add_argument(
        "--command",
        dest="command_column",
        metavar="COL",
        help=f"{only}the controller's output: a column or a signal",
    )


def register(subparsers: Any) -> None:
    """Add ``analyze`` to the ``robustpid`` command's sub-parsers.

    The handler, ``args.func(args)``, returns 0 when the log was read and judged (a loop without
    a step response is a finding, said with its reason), and raises
    :class:`robustpid._cliargs.UsageError` or a one-line ``ValueError`` for a file that cannot
    be read (exit status 2).
    """
    cmd = subparsers.add_parser(
        "analyze",
        help="judge the loops of a flight log: step response from the data (needs robustpid[logs])",
        description=(
            "Read a flight log (PX4 ULog, MCAP, a ROS 2 bag or CSV; the format detected from the "
            "file) and estimate each loop's closed-loop step response from its setpoint and "
            "measurement, with its rise time, overshoot and settling time. A loop the log cannot "
            "judge (the vehicle never armed, the motors idle, a setpoint that does not excite "
            "the loop) gets no step response and the reason, with the evidence."
        ),
        epilog=exit_statuses()
        + "\n\nA log that cannot be read (missing, truncated, of no known format, without a "
        "column named) is a usage error, status 2. A loop without a step response is a finding, "
        "said with its reason: status 0.",
    )
    cmd.add_argument(
        "log", nargs="?", help="the log: a .ulg, an .mcap, a ROS 2 bag folder, or a .csv"
    )
    cmd.add_argument(
        "--axis",
        type=structured(_axis, "axis"),
        choices=Examples(*AXES),
        default="all",
        metavar="AXIS",
        help=(
            "roll, pitch or yaw (PX4's rate loops), roll_angle, pitch_angle, yaw_angle (its "
            "attitude loops), a loop's name in robustpid's telemetry, or all (PX4: the three "
            "rate loops; robustpid: every loop)"
        ),
    )
    cmd.add_argument(
        "--format", choices=FORMATS, default=None, help="the log's format (default: detected)"
    )
    _csv_options(cmd, "")
    cmd.add_argument(
        "--plot",
        type=image_file,
        metavar="PATH",
        help="image of each loop's traces and step response with its spread (needs matplotlib)",
    )
    cmd.add_argument(
        "--json", type=output_file, metavar="PATH", help="write the figures and evidence as JSON"
    )
    cmd.set_defaults(func=_cmd_analyze)


# ------------------------------------------------------------------- robustpid tune --log


def add_log_options(tune: argparse.ArgumentParser) -> None:
    """Add ``--log``, ``--axis`` and ``--gains`` to the ``tune`` sub-parser.

    Parameters
    ----------
    tune : argparse.ArgumentParser
        The ``tune`` sub-parser (:mod:`robustpid.tuning.command`).
    """
    tune.add_argument(
        "--log",
        metavar="LOG",
        help=(
            "tune from a flight log instead of a plant (a .ulg, an .mcap, a ROS 2 bag or a "
            "CSV): identify the plant from the closed-loop data with the "
            "controller's gains, propose gains and judge both sets; exit status 1, with the "
            "reason, when the log cannot identify it (not flown, not excited)"
        ),
    )
    tune.add_argument(
        "--axis",
        dest="log_axis",
        type=structured(_axis, "axis"),
        choices=Examples("roll", "pitch", "yaw"),
        default=None,
        metavar="AXIS",
        help="--log only: the loop, roll, pitch or yaw (PX4's rate loops) or a robustpid loop "
        "(default: roll, or the log's only loop)",
    )
    tune.add_argument(
        "--gains",
        type=structured(parse_gains, "gains"),
        choices=Examples("kp=0.15,ki=0.2,kd=0.003"),
        default=None,
        metavar="kp=..,ki=..,kd=..",
        help="--log only: the controller's gains during the log (default: the log's parameters "
        "or configuration)",
    )
    _csv_options(tune, "--log only: ")


#: ``tune``'s options that apply to --log only: dest -> flag
_LOG_OPTIONS = {
    "log_axis": "--axis",
    "gains": "--gains",
    "time": "--time",
    "time_unit": "--time-unit",
    "setpoint": "--setpoint",
    "measurement": "--measurement",
    "command_column": "--command",
}
_LOG_DESTS = ("log", *_LOG_OPTIONS)


def uses_log(args: argparse.Namespace) -> bool:
    """Whether a ``tune`` command line is about a log (``--log``, its options, or no plant).

    Parameters
    ----------
    args : argparse.Namespace
        ``tune``'s parsed arguments.
    """
    if any(getattr(args, k, None) is not None for k in _LOG_DESTS):
        return True
    # no plant: a log's tuning (which asks for --log), unless another mode of tune has no plant
    # either (the tuning page's --fopdt model)
    return (
        args.plant is None
        and getattr(args, "fopdt", None) is None
        and not getattr(args, "web", False)
    )


def tune_log_command(args: argparse.Namespace) -> int:
    """``tune`` with ``--log``: refuse the plant's options, then :func:`run_tune_log`.

    Parameters
    ----------
    args : argparse.Namespace
        ``tune``'s parsed arguments.

    Raises
    ------
    UsageError
        For no plant and no ``--log``, a plant with ``--log``, ``--axis``/``--gains`` without
        ``--log``, or an option of the plant's tuning given with ``--log``.
    """
    if args.log is None:
        if args.plant is None:
            raise UsageError("name a plant, or a flight log with --log LOG")
        given = next(f for d, f in _LOG_OPTIONS.items() if getattr(args, d, None) is not None)
        raise UsageError(f"{given} applies to --log only, not to a plant ({args.plant})")
    if args.plant is not None:
        raise UsageError(f"name a plant ({args.plant}) or --log, not both")
    for dest in ("web", "fopdt"):  # the tuning page's options, where tune has them
        if getattr(args, dest, None) not in (None, False):
            raise UsageError(f"--{dest} is for a plant's loop, not for --log")
    for dest, flag in (
        ("loop", "--loop"),
        ("rule", "--rule"),
        ("seed", "--seed"),
        ("plot", "--plot"),
    ):
        if getattr(args, dest, None) is not None:
            raise UsageError(f"{flag} is for tuning a plant, not for --log")
    if getattr(args, "method", "model") != "model":
        raise UsageError(f"--method {args.method} runs an experiment on a plant, not for --log")
    return run_tune_log(args)


def run_tune_log(args: argparse.Namespace) -> int:
    """``robustpid tune --log LOG --axis AXIS [--gains ...]``: tune one loop from its log.

    Reads the log, takes the loop (:func:`robustpid.logs.loop_signals`), and hands it with the
    gains (``--gains``, else the log's) to :func:`robustpid.tuning.fromlog.tune_from_log`, which
    identifies the plant, proposes gains and judges both sets.

    Parameters
    ----------
    args : argparse.Namespace
            ``log``, ``log_axis`` (``None``: roll, or the log's only loop), ``gains`` (a dict or
        ``None``) and ``json``.

    Returns
    -------
    int
        0 when gains are proposed; 1 when the tuning refused (the reason on stderr).
    """
    distinct_outputs(args, "json")
    require("numpy", "scipy", "control")
    from robustpid.logs import loop_names, loop_signals
    from robustpid.tuning.fromlog import tune_from_log

    table = _read(args)
    axis = getattr(args, "log_axis", None)
    names = loop_names(table)
    if axis is None:
        axis = "roll" if "roll" in names or len(names) != 1 else names[0]
    if axis not in names:
        raise UsageError(
            f"{table.source} has no loop {axis!r}; it has {', '.join(names)}"
            if names
            else _no_loop(table)
        )
    loop = loop_signals(table, axis)
    print(
        f"tuning the {axis} loop of {table.source} ({loop.sources['setpoint']} against "
        f"{loop.sources['measurement']}, {loop.t_s.size} samples at {loop.rate_hz:.4g} Hz)...",
        file=sys.stderr,
        flush=True,
    )
    result = tune_from_log(loop, gains=args.gains)
    print(result.format())
    if args.json:
        write_json(args.json, result.to_dict())
    if result.refused:
        print(f"robustpid tune: refused: {result.refused}", file=sys.stderr)
        return 1
    return 0
