"""The cost of telemetry per tick: a 1 kHz PID loop with the recorder beside the same without.

Run ``python benchmarks/bench_telemetry.py [--seconds S] [--rounds N] [--json PATH]``. It is a
report, not a test: it always exits with status 0.

Each configuration runs the same step (a PID on a simulated first-order plant, as
``robustpid loop-check`` does) in a :class:`~robustpid.realtime.LoopRunner` at 1 kHz for
``--seconds``, and the runner measures each tick's work (the step's wall time, from its wake-up
to its return). The configurations are interleaved round-robin, so the machine's noise is shared
between them:

- no telemetry: the step alone;
- MCAP: the step, then ``LoopChannel.record`` of its PID, a ``Recorder`` writing an MCAP file
  from its thread meanwhile;
- CSV: the same to a CSV file;
- MCAP, runner.record: the runner built with ``recorder=`` and the step calling
  ``LoopRunner.record(name, pid, ...)``, which adds the tick's time and dt and looks the loop up
  by its name on every tick (the convenient way, two calls more).

The table gives, per configuration, the median and the 99th percentile of the work per tick
over all the rounds' ticks, the 99th percentile of the wake-up's lateness (the median over
the rounds: the writer's thread holds the interpreter while it writes, and a tick that
wakes then waits for it), and the overhead: the median's excess over the run without telemetry
in the same round (the median over the rounds, with the spread min-max). Then, to separate the
call from the writer thread's competition for the interpreter, the cost of one call in a tight
loop (the best of 5 repeats, per call).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import timeit
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve()

try:
    import robustpid
except ImportError:  # run from a checkout without installing: use the src layout next door
    sys.path.insert(0, str(HERE.parents[1] / "src"))
    import robustpid

from robustpid import PID  # noqa: E402 - after the sys.path fallback
from robustpid.realtime import LoopRunner, RealtimeProfile  # noqa: E402
from robustpid.telemetry import Recorder  # noqa: E402

RATE_HZ = 1000.0
TARGET_US = 5.0  # the bound on the overhead per tick
_TAU_S = 0.05  # the plant's time constant [s]

CONFIGS = ("no telemetry", "MCAP", "CSV", "MCAP, runner.record")


def plant_loop() -> tuple[PID, Callable[[float], tuple[float, float]]]:
    """A PID on a first-order plant: ``tick(dt) -> (setpoint, measurement)`` after its update."""
    pid = PID(2.0, 20.0, 0.01, output_limits=(-5.0, 5.0), derivative_cutoff_hz=100.0)
    update = pid.update
    exp = math.exp
    y = [0.0]

    def tick(dt: float) -> tuple[float, float]:
        m = y[0]
        u = update(1.0, m, dt)
        y[0] = m + (u - m) * (1.0 - exp(-dt / _TAU_S))
        return 1.0, m

    return pid, tick


def run_one(
    config: str, seconds: float, folder: Path
) -> tuple[list[float], list[float], dict[str, Any]]:
    """The work and the lateness per tick [s] of one run, and the recorder's figures."""
    pid, tick = plant_loop()
    recorder: Recorder | None = None
    if config == "no telemetry":

        def step(dt: float) -> None:
            tick(dt)

    else:
        suffix = ".csv" if config == "CSV" else ".mcap"
        recorder = Recorder(folder / f"run{suffix}", config={"bench": config})
        channel = recorder.loop("pid", pid)
        record = channel.record
        t = [0.0]

        if config == "MCAP, runner.record":

            def step(dt: float) -> None:
                sp, m = tick(dt)
                runner.record("pid", pid, sp, m)

        else:

            def step(dt: float) -> None:
                sp, m = tick(dt)
                t[0] += dt
                record(t[0], sp, m, dt)

    runner = LoopRunner(
        RATE_HZ,
        step,
        profile=RealtimeProfile(),
        handle_signals=False,
        recorder=recorder if config == "MCAP, runner.record" else None,
    )
    stats = runner.run(seconds)
    work = list(runner.log.work_s())
    late = list(runner.log.lateness_s())
    figures: dict[str, Any] = {"ticks": stats.ticks}
    if recorder is not None:
        recorder.close()
        figures.update(
            recorded=recorder.recorded, written=recorder.written, dropped=recorder.dropped
        )
    return work, late, figures


def call_cost_us(folder: Path, repeats: int = 5, number: int = 20_000) -> dict[str, float]:
    """The cost of one call [us] in a tight loop: the update alone, and with the record."""
    pid, tick = plant_loop()
    with Recorder(folder / "tight.mcap", capacity=number * repeats + 16) as rec:
        channel = rec.loop("pid", pid)
        record = channel.record

        def alone() -> None:
            tick(0.001)

        def recorded() -> None:
            sp, m = tick(0.001)
            record(0.0, sp, m, 0.001)

        out = {}
        for name, fn in (("update", alone), ("update + record", recorded)):
            best = min(timeit.repeat(fn, number=number, repeat=repeats))
            out[name] = best / number * 1e6
    out["record"] = out["update + record"] - out["update"]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="per run [s] (default 1)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds (default 3)")
    parser.add_argument("--json", type=Path, default=None, help="write the figures as JSON")
    args = parser.parse_args(argv)
    work: dict[str, list[float]] = {c: [] for c in CONFIGS}
    late: dict[str, list[float]] = {c: [] for c in CONFIGS}  # p99 of each run
    medians: dict[str, list[float]] = {c: [] for c in CONFIGS}
    figures: dict[str, list[dict[str, Any]]] = {c: [] for c in CONFIGS}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for r in range(args.rounds):
            order = CONFIGS[r % len(CONFIGS) :] + CONFIGS[: r % len(CONFIGS)]
            for config in order:
                w, lt, f = run_one(config, args.seconds, folder)
                work[config] += w
                lt.sort()
                late[config].append(lt[min(len(lt) - 1, int(0.99 * len(lt)))])
                medians[config].append(statistics.median(w))
                figures[config].append(f)
        tight = call_cost_us(folder)
    base = medians["no telemetry"]
    rows = []
    print(
        f"robustpid {robustpid.__version__}: telemetry at {RATE_HZ:g} Hz, "
        f"{args.rounds} rounds of {args.seconds:g} s per configuration (work per tick)\n"
    )
    head = f"{'configuration':<20} {'median us':>10} {'p99 us':>8} {'overhead us':>12}"
    print(f"{head} {'range':>14} {'late p99 us':>12}")  # lateness: median of the runs' p99
    for config in CONFIGS:
        w = sorted(work[config])
        med = statistics.median(w) * 1e6
        p99 = w[min(len(w) - 1, int(0.99 * len(w)))] * 1e6
        over = [(m - b) * 1e6 for m, b in zip(medians[config], base, strict=True)]
        o = statistics.median(over)
        spread = f"{min(over):.2f}..{max(over):.2f}"
        drops = sum(f.get("dropped", 0) for f in figures[config])
        late99 = statistics.median(late[config]) * 1e6
        print(
            f"{config:<20} {med:>10.2f} {p99:>8.2f} {o:>12.2f} {spread:>14} {late99:>12.1f}"
            + (f"  (dropped {drops})" if config != "no telemetry" else "")
        )
        rows.append(
            {
                "configuration": config,
                "median_us": med,
                "p99_us": p99,
                "overhead_us": o,
                "overhead_range_us": [min(over), max(over)],
                "lateness_p99_us": late99,
                "dropped": drops,
                "runs": figures[config],
            }
        )
    print(
        f"\none call, tight loop (best of 5): update {tight['update']:.2f} us, "
        f"update + record {tight['update + record']:.2f} us, record {tight['record']:.2f} us"
    )
    worst = max(r["overhead_us"] for r in rows)
    verdict = "holds" if worst <= TARGET_US else "does NOT hold"
    print(f"target: overhead <= {TARGET_US:g} us per tick: {verdict} (worst {worst:.2f} us)")
    if args.json:
        args.json.write_text(
            json.dumps({"rate_hz": RATE_HZ, "configurations": rows, "tight_us": tight}, indent=2)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
