"""Jitter of a 1 kHz loop for each way of waiting: the measurement behind the runner's defaults.

Run ``python benchmarks/bench_loop.py [--rate HZ] [--seconds S] [--rounds N] [--only NAME...]
[--json PATH]``. It
is a report, not a test: it always exits with status 0.

Every configuration runs the same step (``robustpid.realtime.pid_plant_step``: a PID on a
simulated first-order plant) for ``--seconds``; the configurations are interleaved round-robin
(the first one rotates at each round) so that the machine's noise, which comes and goes, is shared
between them, and the table shows the median over the rounds of each figure (with the spread,
min-max, of the one that decides: dev p99 excluding stalls). The configurations:

- naive: ``step(dt); time.sleep(period)``;
- deadlines, slack 50 us: absolute deadlines and ``time.sleep``, the kernel's default timer slack;
- deadlines, slack 1 ns: the same with ``prctl(PR_SET_TIMERSLACK, 1)`` (the library default);
- + spin N us: the last N us of each period spun on the clock, + SCHED_FIFO (when permitted,
  else the row says so);
- + rephase 0.1: the schedule restarted after a tick later than 0.1 period; this is
  ``RealtimeProfile.control()``, what ``loop-check`` runs; then the same with a 100 us spin,
  without SCHED_FIFO, and pinned to the last CPU;
- floor: the same spinning 90 % of each period, which leaves only the pauses of the process;
- busy-wait: spinning the whole period under the normal scheduler.

The GC is paused in all runner configurations (it costs nothing). See the module docstring of
``robustpid.realtime.stats`` for the definitions of the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve()

try:
    import robustpid
except ImportError:  # run from a checkout without installing: use the src layout next door
    sys.path.insert(0, str(HERE.parents[1] / "src"))
    import robustpid

from robustpid.realtime import (  # noqa: E402 - after the sys.path fallback
    LoopRunner,
    LoopStats,
    NaiveLoop,
    RealtimeProfile,
    RealtimeWarning,
    pid_plant_step,
)


def configurations(rate_hz: float) -> dict[str, RealtimeProfile | None]:
    """Name -> runner profile (``None``: the naive loop)."""
    period = 1.0 / rate_hz
    last_cpu = max(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    grid = RealtimeProfile()  # absolute deadlines, the grid kept after a late tick
    configs: dict[str, RealtimeProfile | None] = {
        "naive time.sleep": None,
        "deadlines, slack 50 us": replace(grid, timer_slack_ns=None),
        "deadlines, slack 1 ns": grid,
        "+ spin 100 us": replace(grid, spin_s=100e-6),
        "+ spin 200 us": replace(grid, spin_s=200e-6),
        "+ spin 200 us + FIFO": replace(grid, spin_s=200e-6, fifo_priority=50),
        "+ rephase 0.1 (loop-check)": RealtimeProfile.control(),
        "loop-check, spin 100 us": RealtimeProfile.control(spin_s=100e-6),
        "loop-check, no FIFO": RealtimeProfile.control(fifo_priority=None),
    }
    if last_cpu is not None:
        configs[f"loop-check + CPU {last_cpu}"] = RealtimeProfile.control(cpus=(last_cpu,))
    configs["floor: loop-check, spin 90 %"] = RealtimeProfile.control(spin_s=0.9 * period)
    configs["busy-wait, normal scheduler"] = RealtimeProfile(spin_s=period)
    return configs


def run_one(rate_hz: float, seconds: float, profile: RealtimeProfile | None) -> LoopStats:
    step, _ = pid_plant_step()
    if profile is None:
        return NaiveLoop(rate_hz, step).run(seconds)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RealtimeWarning)
        return LoopRunner(rate_hz, step, profile=profile, handle_signals=False).run(seconds)


FIGURES = (
    ("served", lambda s: s.served_fraction, "{:.3f}"),
    ("dt p50", lambda s: s.dt.p50, "{:,.1f}"),
    ("late p50", lambda s: s.lateness.p50, "{:,.1f}"),
    ("late p90", lambda s: s.lateness.p90, "{:,.1f}"),
    ("dev p99", lambda s: s.dev.p99, "{:,.0f}"),
    ("dev p99 excl", lambda s: s.dev_excl_stalls.p99, "{:,.0f}"),
    ("stalls", lambda s: s.stalls, "{:.0f}"),
    ("overruns", lambda s: s.overruns, "{:.0f}"),
    ("rephases", lambda s: s.rephases, "{:.0f}"),
    ("CPU %", lambda s: s.cpu_percent, "{:.1f}"),
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rate", type=float, default=1000.0, help="loop rate [Hz]")
    parser.add_argument("--seconds", type=float, default=3.0, help="per run [s]")
    parser.add_argument("--rounds", type=int, default=5, help="runs of each configuration")
    parser.add_argument("--json", default=None, help="write the medians and all runs as JSON")
    parser.add_argument(
        "--only", nargs="+", default=None, help="run the configurations whose name contains one"
    )
    args = parser.parse_args(argv)

    configs = configurations(args.rate)
    if args.only:
        configs = {k: v for k, v in configs.items() if any(o in k for o in args.only)}
    names = list(configs)
    runs: dict[str, list[LoopStats]] = {name: [] for name in names}
    notes: dict[str, set[str]] = {name: set() for name in names}
    total = args.rounds * len(names) * args.seconds
    print(
        f"{len(names)} configurations x {args.rounds} rounds x {args.seconds:g} s "
        f"at {args.rate:g} Hz: about {total:.0f} s",
        file=sys.stderr,
        flush=True,
    )
    for r in range(args.rounds):
        order = names[r % len(names) :] + names[: r % len(names)]
        for name in order:
            stats = run_one(args.rate, args.seconds, configs[name])
            runs[name].append(stats)
            notes[name].update(stats.notes)

    print(
        f"robustpid {robustpid.__version__}, Python {platform.python_version()}, "
        f"{platform.system()} {platform.release()}, {os.cpu_count()} CPUs; {args.rate:g} Hz, "
        f"median of {args.rounds} runs of {args.seconds:g} s (figures in us unless said)\n"
    )
    header = ["configuration"] + [f[0] for f in FIGURES] + ["excl min-max"]
    table = []
    medians: dict[str, dict[str, float]] = {}
    for name in names:
        row = [name]
        medians[name] = {}
        for label, get, fmt in FIGURES:
            values = [float(get(s)) for s in runs[name]]
            med = statistics.median(values)
            medians[name][label] = med
            row.append(fmt.format(med))
        excl = [s.dev_excl_stalls.p99 for s in runs[name]]
        row.append(f"{min(excl):,.0f}-{max(excl):,.0f}")
        table.append(row)
    widths = [max(len(str(r[i])) for r in [header, *table]) for i in range(len(header))]
    print(
        "  ".join(
            h.ljust(widths[0]) if i == 0 else h.rjust(widths[i]) for i, h in enumerate(header)
        )
    )
    for row in table:
        print(
            "  ".join(
                c.ljust(widths[0]) if i == 0 else c.rjust(widths[i]) for i, c in enumerate(row)
            )
        )
    for name in names:
        for note in sorted(notes[name]):
            print(f"note ({name}): {note}")
    if args.json:
        out: dict[str, Any] = {
            "rate_hz": args.rate,
            "seconds": args.seconds,
            "rounds": args.rounds,
            "medians": medians,
            "runs": {
                name: [{**s.summary(), "rephases": s.rephases} for s in runs[name]]
                for name in names
            },
        }
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
