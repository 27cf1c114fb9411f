"""``robustpid sweep PLANT``: Monte-Carlo robustness and gain sweeps of the benchmark controllers.

Wire it into the ``robustpid`` parser with ``register(subparsers)``. The parser loads no
third-party module; the sweep imports numpy, scipy (and matplotlib, Dask) when it runs.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import math
import sys
import time
from typing import IO, Any

from robustpid import _cliargs
from robustpid._cliargs import (
    Examples,
    UsageError,
    number,
    output_dir,
    output_file,
    structured,
)
from robustpid.sim.rigs import RIGS
from robustpid.sweep import PLANTS

__all__ = ["register"]

#: Seeds are in ``0 .. 2**32 - 1`` (numpy's generators take non-negative integers).
SEED_MAX = 2**32 - 1
#: ``--episodes`` at most (:data:`robustpid.sweep.spec.MAX_EPISODES`).
MAX_EPISODES = 1_000_000
#: ``--episode-s`` bounds [s].
EPISODE_S = (1.0, 3600.0)
#: The most episodes of one sweep, all controllers and grid points together (each keeps a
#: small record in memory: about 10 million is a few GB).
MAX_TOTAL = 10_000_000
MAX_JOBS = 256
MAX_CHUNK = 100_000
#: The benchmark's controllers (as :data:`robustpid.bench.pendulum.CONTROLLERS`: the parser
#: loads no numpy, so they are named here; a test checks that the two agree).
CONTROLLERS = ("textbook", "anti_windup", "anti_windup_lowpass", "cascaded", "lqr")
BACKENDS = ("processes", "dask")


def _vary(text: str) -> Any:
    from robustpid.sweep.spec import parse_vary  # numpy: only when the option is given

    return parse_vary(text)


def _grid(text: str) -> Any:
    from robustpid.sweep.spec import parse_grid

    return parse_grid(text)


def _controllers(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(","))
    for n in names:
        if n not in CONTROLLERS:
            raise ValueError(f"unknown controller {n!r}; choose from {', '.join(CONTROLLERS)}")
    if len(set(names)) != len(names):
        raise ValueError(f"a controller is named twice in {text!r}")
    return names


def _scheduler(text: str) -> str:
    # a Dask scheduler's address: [PROTOCOL://]HOST:PORT
    rest = text.split("://", 1)[1] if "://" in text else text
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"expected a scheduler address like tcp://HOST:8786, got {text!r}")
    return text


class _Progress:
    """``progress(done, total)`` on stderr, with the rate and the time left.

    On a terminal, a tqdm bar (when tqdm is installed: ``robustpid[bench]``); elsewhere (a CI
    log, a file) or without tqdm, a plain line at each tenth of the work.
    """

    def __init__(self, label: str, stream: IO[str] | None = None) -> None:
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self._tqdm: Any = None
        self._bar: Any = None
        self._next_tenth = 1
        self._start = time.monotonic()
        isatty = getattr(self.stream, "isatty", None)
        if callable(isatty) and isatty():
            try:
                self._tqdm = importlib.import_module("tqdm").tqdm
            except ImportError:
                self._tqdm = None

    def __call__(self, done: int, total: int) -> None:
        if self._tqdm is not None:
            if self._bar is None:
                self._bar = self._tqdm(
                    total=total, desc=self.label, unit="episode", file=self.stream, leave=True
                )
            self._bar.update(done - self._bar.n)
            return
        tenth = 10 * done // total if total else 10
        if tenth >= self._next_tenth:
            self._next_tenth = tenth + 1
            took = time.monotonic() - self._start
            left = took * (total - done) / done if done else 0.0
            print(
                f"{self.label}: {done}/{total} episodes, {done / max(took, 1e-9):.1f}/s, "
                f"{left:.0f} s left",
                file=self.stream,
                flush=True,
            )

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _dask_hint() -> str:
    return "python3 -m pip install 'robustpid[cluster]' (from a checkout: '.[cluster]')"


def _cmd_sweep(args: argparse.Namespace) -> int:
    if args.plant not in PLANTS:
        raise UsageError(f"{args.plant} has no sweep engine yet; sweep one of: {', '.join(PLANTS)}")
    _cliargs.distinct_outputs(args, "json", "csv")
    varies = args.vary or []
    grids = args.grid or []
    for kind, items in (("--vary", varies), ("--grid", grids)):
        names = [item.name for item in items]
        if len(set(names)) != len(names):
            raise UsageError(f"{kind} names a field twice: {', '.join(names)}")
    backend = args.backend or ("dask" if args.scheduler else "processes")
    if args.scheduler and backend != "dask":
        raise UsageError("--scheduler applies to --backend dask only")
    if args.scheduler and args.jobs is not None:
        raise UsageError("--jobs sets the local workers; with --scheduler the cluster's run it")
    _cliargs.require("numpy", "scipy", *(["matplotlib"] if args.plots else []))
    if backend == "dask" and (
        importlib.util.find_spec("dask") is None or importlib.util.find_spec("distributed") is None
    ):
        raise _cliargs.MissingExtraError(f"--backend dask needs dask.distributed: {_dask_hint()}")

    from robustpid.bench.pendulum import GAIN_NAMES, RIG
    from robustpid.sweep.engine import batch_engine, make_tasks, run_tasks
    from robustpid.sweep.report import format_table, merge, summarize, write_csv

    gain_names = [g.name for g in grids]
    known = sorted({n for names in GAIN_NAMES.values() for n in names})
    for name in gain_names:
        if name not in known:
            raise UsageError(
                f"--grid: no controller has a setting {name!r}; choose from {', '.join(known)}"
            )
    if args.controllers is None:
        controllers = [c for c in CONTROLLERS if all(n in GAIN_NAMES[c] for n in gain_names)]
    else:
        controllers = list(args.controllers)
        for c in controllers:
            lacking = [n for n in gain_names if n not in GAIN_NAMES[c]]
            if lacking:
                raise UsageError(
                    f"--grid {', '.join(lacking)} is no setting of the {c} controller "
                    f"(its settings: {', '.join(GAIN_NAMES[c]) or 'none'})"
                )
    if not controllers:
        raise UsageError(f"no controller has every grid setting {', '.join(gain_names)}")
    points = math.prod(g.count for g in grids)
    total = len(controllers) * points * args.episodes
    if total > MAX_TOTAL:
        raise UsageError(
            f"{len(controllers)} controller(s) x {points} grid point(s) x {args.episodes} "
            f"episodes = {total} episodes, more than {MAX_TOTAL} in one sweep"
        )
    episode_s = RIG.episode_s if args.episode_s is None else args.episode_s
    tasks = make_tasks(controllers, args.episodes, args.seed, varies, grids)
    engine = "batch" if batch_engine() is not None else "scalar"
    where = args.scheduler or f"{backend}, {args.jobs or 'one per core'} workers"
    print(
        f"Sweep of the {args.plant} rig: {args.episodes} episodes of {episode_s:g} s x "
        f"{points} grid point(s) x {len(controllers)} controller(s) = {len(tasks)} episodes, "
        f"seed {args.seed}, {engine} engine on {where}.",
        file=sys.stderr,
    )
    progress = None if args.quiet else _Progress("robustpid sweep")
    try:
        results = run_tasks(
            tasks,
            rig=RIG,
            episode_s=episode_s,
            backend=backend,
            jobs=args.jobs,
            chunk=args.chunk,
            scheduler=args.scheduler,
            progress=progress,
        )
    finally:
        if progress is not None:
            progress.close()
    records = merge(tasks, results)
    report = summarize(
        records,
        plant=args.plant,
        episodes=args.episodes,
        seed=args.seed,
        episode_s=episode_s,
        varies=varies,
        grids=grids,
        engine=engine,
        backend=backend,
    )
    print(format_table(report))
    if args.json:
        _cliargs.write_json(args.json, report)
    if args.csv:
        write_csv(args.csv, records)
    if args.plots:
        from robustpid.sweep.plots import write_plots

        written = write_plots(records, args.plots, varies, grids)
        print(f"plots: {', '.join(map(str, written))}")
    return 0


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``sweep`` to the ``robustpid`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The parser's sub-commands.
    """
    sweep = subparsers.add_parser(
        "sweep",
        help="Monte-Carlo robustness and gain sweeps of the benchmark controllers",
        description=(
            "Run the benchmark's episodes many times over: rig fields drawn per episode "
            "(--vary), controller settings over a grid (--grid), on a local process pool or a "
            "Dask cluster; report per controller the median, 5th/95th percentile and worst of "
            "each metric, the share of episodes that fell and where the falls are in the "
            "varied fields. Deterministic for a seed whatever the backend and the chunking. "
            "Needs robustpid[bench]; --backend dask needs robustpid[cluster]."
        ),
        epilog=_cliargs.exit_statuses(),
    )
    sweep.add_argument(
        "plant", choices=tuple(RIGS), help=f"the rig (with a sweep engine: {', '.join(PLANTS)})"
    )
    sweep.add_argument(
        "--vary",
        action="append",
        type=structured(_vary, "vary"),
        choices=Examples("mass=0.4:0.6", "gyro_noise=normal:0.05:0.01"),
        metavar="NAME=LO:HI",
        help="draw a rig field per episode: NAME=LO:HI uniform, NAME=normal:MEAN:STD a normal "
        "truncated to the field's valid range; repeatable (fields: mass, length, friction, "
        "torque_limit, motor_lag_s, gyro_noise, gyro_bias, start_angle_deg, setpoint_deg, "
        "hold_deg, hold_s, fall_deg)",
    )
    sweep.add_argument(
        "--grid",
        action="append",
        type=structured(_grid, "grid"),
        choices=Examples("kp=5:20:16"),
        metavar="NAME=LO:HI:COUNT",
        help="sweep a controller setting over COUNT (1 to 1000) evenly spaced values > 0; "
        "repeatable, every combination runs the same episodes (settings: kp, ki, kd, "
        "derivative_cutoff_hz, rate_bandwidth, angle_bandwidth, max_rate)",
    )
    sweep.add_argument(
        "--episodes",
        type=number(1, MAX_EPISODES, integer=True),
        default=100,
        metavar="N",
        help=f"episodes per controller and grid point, 1 to {MAX_EPISODES}",
    )
    lo, hi = EPISODE_S
    sweep.add_argument(
        "--episode-s",
        type=number(lo, hi),
        default=None,
        metavar="S",
        help=f"an episode's length [s], {lo:g} to {hi:g} (default: the rig's, 30)",
    )
    sweep.add_argument(
        "--seed",
        type=number(0, SEED_MAX, integer=True),
        default=0,
        metavar="N",
        help=f"the sweep's seed, 0 to {SEED_MAX} (default: 0, the benchmark's episodes)",
    )
    sweep.add_argument(
        "--controllers",
        type=structured(_controllers, "controllers"),
        choices=Examples("cascaded,lqr"),
        default=None,
        metavar="NAME,...",
        help=f"among {', '.join(CONTROLLERS)} (default: all that have every --grid setting)",
    )
    sweep.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="where the chunks run: a local process pool, or Dask distributed (a local "
        "cluster, or --scheduler's) (default: processes, dask with --scheduler)",
    )
    sweep.add_argument(
        "--scheduler",
        type=structured(_scheduler, "scheduler"),
        choices=Examples("tcp://127.0.0.1:8786"),
        default=None,
        metavar="ADDRESS",
        help="a running Dask scheduler, [tcp://]HOST:PORT (implies --backend dask)",
    )
    sweep.add_argument(
        "--jobs",
        type=number(1, MAX_JOBS, integer=True),
        default=None,
        metavar="N",
        help=f"local worker processes, 1 to {MAX_JOBS} (default: one per core)",
    )
    sweep.add_argument(
        "--chunk",
        type=number(1, MAX_CHUNK, integer=True),
        default=None,
        metavar="N",
        help=f"episodes per chunk, 1 to {MAX_CHUNK} (default: four chunks per worker, at most "
        "500 episodes each)",
    )
    sweep.add_argument("--json", type=output_file, metavar="PATH", help="write the report as JSON")
    sweep.add_argument(
        "--csv", type=output_file, metavar="PATH", help="write one row per episode as CSV"
    )
    sweep.add_argument(
        "--plots", type=output_dir, metavar="DIR", default=None, help="where the PNGs go"
    )
    sweep.add_argument(
        "--quiet",
        action="store_true",
        help="no progress (a bar on a terminal, a line per tenth elsewhere)",
    )
    sweep.set_defaults(func=_cmd_sweep)
