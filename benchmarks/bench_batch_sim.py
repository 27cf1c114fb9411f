"""Batched pendulum rig against the scalar simulator: episode-seconds per wall second, one core.

Run ``python benchmarks/bench_batch_sim.py [--episodes N] [--scalar K] [--seconds S]
[--controllers a,b] [--json PATH]``. A report, not a test: it always exits with status 0.

For each benchmark controller, in one run and side by side: ``K`` scalar episodes
(:func:`robustpid.bench.pendulum.run_episode`, one after another) and ``N`` batched episodes
(:func:`robustpid.batch.pendulum.run_episodes` in one chunk), each the whole episode: its
schedule, the simulation at 2 kHz physics and 1 kHz control, and its metrics. The throughput is
episode-seconds (the rig's ``episode_s`` per episode) per wall second; the ratio is batched over
scalar. Issue 13's target at N = 1,000: >= 50x (aim 200x). The scalar simulator alone (its
``Simulator.run``, without the metrics) is printed as well, for reference.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve()
try:
    import robustpid.bench.pendulum as bp
    from robustpid.batch.pendulum import run_episodes
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(HERE.parents[1] / "src"))
    import robustpid.bench.pendulum as bp
    from robustpid.batch.pendulum import run_episodes

TARGET = 50.0
AIM = 200.0


def scalar(controller: str, rig: bp.Rig, episodes: int) -> dict[str, float]:
    """Episode-seconds per wall second of ``episodes`` scalar episodes (and of their runs)."""
    wall = sim_wall = 0.0
    for i in range(episodes):
        t0 = time.perf_counter()
        bp.run_episode(controller, i, rig)
        wall += time.perf_counter() - t0
        sched = bp.episode_schedule(i, rig)
        sim = bp.build_simulator(controller, sched, seed=i, rig=rig)
        sim_wall += sim.run(rig.episode_s, [sched.start_angle, 0.0]).wall_s
    return {
        "episode_s_per_s": episodes * rig.episode_s / wall,
        "simulator_episode_s_per_s": episodes * rig.episode_s / sim_wall,
    }


def batched(controller: str, rig: bp.Rig, episodes: int) -> dict[str, float]:
    """Episode-seconds per wall second of ``episodes`` batched episodes in one chunk."""
    t0 = time.perf_counter()
    run_episodes(controller, [rig] * episodes, list(range(episodes)), chunk=episodes)
    wall = time.perf_counter() - t0
    return {"episode_s_per_s": episodes * rig.episode_s / wall, "wall_s": wall}


def main() -> int:
    """Measure each controller and print a table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000, help="batched episodes (1000)")
    parser.add_argument("--scalar", type=int, default=4, help="scalar episodes (4)")
    parser.add_argument("--seconds", type=float, default=None, help="episode length [s] (30)")
    parser.add_argument("--controllers", default=",".join(bp.CONTROLLERS))
    parser.add_argument("--json", type=Path, default=None, metavar="PATH")
    args = parser.parse_args()
    rig = bp.RIG if args.seconds is None else dataclasses.replace(bp.RIG, episode_s=args.seconds)
    print(
        f"Python {platform.python_version()}, pendulum rig, {rig.episode_s:g} s episodes, "
        f"{args.episodes} batched, {args.scalar} scalar, one core\n"
    )
    print(
        "| controller | scalar episode-s/s (simulator alone) | batched episode-s/s | ratio "
        "| target | verdict |"
    )
    print("|---|---:|---:|---:|---:|---|")
    rows = {}
    for controller in args.controllers.split(","):
        s = scalar(controller, rig, args.scalar)
        b = batched(controller, rig, args.episodes)
        ratio = b["episode_s_per_s"] / s["episode_s_per_s"]
        verdict = "aim met" if ratio >= AIM else ("met" if ratio >= TARGET else "MISSED")
        rows[controller] = {"scalar": s, "batched": b, "ratio": ratio, "target": TARGET}
        print(
            f"| {controller} | {s['episode_s_per_s']:.0f} ({s['simulator_episode_s_per_s']:.0f})"
            f" | {b['episode_s_per_s']:.0f} | {ratio:.1f}x | {TARGET:.0f}x | {verdict} |"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
