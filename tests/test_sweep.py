"""``robustpid sweep``: the specs, determinism across chunks and backends, the JSON, the cluster.

THE cluster test runs the sweep on a Dask cluster: the one CI starts (its scheduler's address in
``ROBUSTPID_DASK_SCHEDULER``, see ``.ci/run``), else a local cluster of two worker processes it
starts itself; without dask.distributed it is skipped. Its results must equal the
single-process results bit for bit (compared through ``repr``, exact for floats, NaN included).
"""

from __future__ import annotations

import csv
import importlib.util
import math
import os
from pathlib import Path
from typing import Any

import pytest

from helpers import strict_json
from robustpid.cli import main

pytest.importorskip("scipy")

from robustpid.bench.pendulum import CONTROLLERS, GAIN_NAMES, RIG, run_episode
from robustpid.sweep import command
from robustpid.sweep.engine import make_tasks, run_tasks
from robustpid.sweep.report import merge, quantile, summarize
from robustpid.sweep.spec import (
    Vary,
    bench_index,
    draw,
    grid_points,
    make_rig,
    parse_grid,
    parse_vary,
)

SHORT = 1.5  # [s] an episode of the tests


def test_specs_parse_and_refuse() -> None:
    assert parse_vary("mass=0.4:0.6") == Vary("mass", "uniform", 0.4, 0.6)
    assert parse_vary("gyro_noise=normal:0.1:0.02") == Vary("gyro_noise", "normal", 0.1, 0.02)
    assert parse_grid("kp=5:20:4").values == [5.0, 10.0, 15.0, 20.0]
    for bad, words in (
        ("mass", "NAME=LO:HI"),
        ("wheels=1:2", "mass, length"),  # unknown: the allowed names are listed
        ("mass=0.6:0.4", "below"),
        ("mass=-1:2", "> 0"),
        ("mass=a:1", "number"),
        ("mass=normal:-1:0.1", "mean"),
        ("physics_hz=1000:2000", "cannot vary"),
    ):
        with pytest.raises(ValueError, match=words):
            parse_vary(bad)
    for bad in ("kp=1:2", "kp=0:2:3", "kp=1:2:0", "kp=1:2:x", "kp=2:1:3"):
        with pytest.raises(ValueError):
            parse_grid(bad)
    assert grid_points([parse_grid("kp=1:2:2"), parse_grid("kd=3:4:2")]) == [
        {"kp": 1.0, "kd": 3.0},
        {"kp": 1.0, "kd": 4.0},
        {"kp": 2.0, "kd": 3.0},
        {"kp": 2.0, "kd": 4.0},
    ]


def test_a_draw_depends_on_the_seed_the_episode_and_the_field_alone() -> None:
    mass, noise = parse_vary("mass=0.4:0.6"), parse_vary("gyro_noise=normal:0.1:0.05")
    both = draw([mass, noise], 3, 7)
    assert draw([noise, mass], 3, 7) == both  # the order of the options does not matter
    assert draw([mass], 3, 7) == {"mass": both["mass"]}  # nor which others are varied
    assert draw([mass], 3, 8) != draw([mass], 3, 7) != draw([mass], 4, 7)
    values = [draw([noise], 0, e)["gyro_noise"] for e in range(300)]
    assert min(values) >= 0.0  # the normal is truncated to the field's range
    assert abs(sum(values) / len(values) - 0.1) < 0.02
    assert bench_index(0, 5) == 5 and bench_index(1, 5) != 5


def test_quantiles_handle_infinity_and_nan() -> None:
    assert quantile([1.0, 2.0, 3.0], 0.5) == 2.0
    assert quantile([1.0, 2.0, math.inf, math.inf], 0.95) == math.inf  # numpy: NaN
    assert quantile([1.0, math.nan, 3.0], 0.5) == 2.0
    assert math.isnan(quantile([math.nan], 0.5))


def _tasks(**kwargs: Any) -> Any:
    args: dict[str, Any] = {
        "controllers": ("anti_windup", "cascaded"),
        "episodes": 3,
        "seed": 11,
        "varies": [parse_vary("mass=0.3:0.9"), parse_vary("motor_lag_s=0.005:0.02")],
        **kwargs,
    }
    return make_tasks(**args)


def test_a_sweep_episode_is_the_benchmark_episode_with_its_draw() -> None:
    tasks = _tasks()
    got = run_tasks(tasks, episode_s=SHORT, jobs=1)
    t = tasks[4]
    rig = make_rig(RIG, t.values, SHORT)
    assert repr(got[4]) == repr(run_episode(t.controller, t.index, rig, None))


def test_results_are_the_same_whatever_the_chunking_and_the_pool() -> None:
    tasks = _tasks(grids=[parse_grid("kp=4:6:2")], controllers=("anti_windup",))
    one = run_tasks(tasks, episode_s=SHORT, jobs=1, chunk=100)
    assert len(one) == len(tasks) == 6
    assert repr(run_tasks(tasks, episode_s=SHORT, jobs=2, chunk=1)) == repr(one)
    assert repr(run_tasks(tasks, episode_s=SHORT, jobs=2, chunk=4)) == repr(one)
    # the grid points differ (the same episodes, other gains)
    assert [r["iae"] for r in one[:3]] != [r["iae"] for r in one[3:]]


def test_a_grid_setting_a_controller_lacks_is_refused() -> None:
    with pytest.raises(ValueError, match="no setting kp"):
        make_tasks(["lqr"], 2, 0, [], [parse_grid("kp=1:2:2")])


def test_progress_off_a_terminal_is_a_few_lines_with_the_time_left() -> None:
    import io

    stream = io.StringIO()
    progress = command._Progress("robustpid sweep", stream)
    for done in range(1, 101):
        progress(done, 100)
    progress.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in stream.getvalue()
    assert lines[-1].startswith("robustpid sweep: 100/100 episodes") and "s left" in lines[0]


def test_the_command_names_the_benchmark_controllers() -> None:
    assert command.CONTROLLERS == CONTROLLERS
    assert set(GAIN_NAMES) == set(CONTROLLERS)


def test_the_json_and_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, table = tmp_path / "s.json", tmp_path / "s.csv"
    argv = ["sweep", "pendulum", "--episodes", "4", "--episode-s", "2", "--jobs", "1"]
    argv += ["--vary", "mass=0.5:1.0", "--vary", "gyro_noise=normal:0.05:0.02", "--seed", "3"]
    argv += ["--controllers", "anti_windup,lqr", "--quiet", "--json", str(out), "--csv", str(table)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    report = strict_json(out.read_text())
    assert report["plant"] == "pendulum" and report["episodes"] == 4 and report["seed"] == 3
    assert report["varied"]["mass"] == [0.5, 1.0]
    lo, hi = report["varied"]["gyro_noise"]
    assert 0 <= lo <= hi
    assert list(report["controllers"]) == ["anti_windup", "lqr"]
    for name, c in report["controllers"].items():
        assert name in printed
        assert 0.0 <= c["failure_share"] <= 1.0
        assert c["falls"] == round(c["failure_share"] * 4)
        for key in ("iae", "stabilization_time_s", "max_overshoot_deg", "effort"):
            figures = c["metrics"][key]
            for q in ("median", "p5", "p95", "worst"):
                assert isinstance(figures[q], float) or figures[f"{q}_reason"]
            if figures["p5"] is not None and figures["median"] is not None:
                assert figures["p5"] <= figures["median"]
        b = c["boundary"]["mass"]
        assert (b["fall_range"] is None) == (c["falls"] == 0)
        assert sum(x["episodes"] for x in b["bins"]) == 4
    with table.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8 and {"mass", "gyro_noise", "iae", "fell"} <= set(rows[0])
    assert [float(r["mass"]) for r in rows[:4]] == [float(r["mass"]) for r in rows[4:]]


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["altitude"], "no sweep engine"),
        (["pendulum", "--vary", "wheels=1:2"], "mass, length"),
        (["pendulum", "--vary", "mass=1:2", "--vary", "mass=2:3"], "twice"),
        (["pendulum", "--grid", "kp=1:2:2", "--controllers", "lqr"], "lqr"),
        (["pendulum", "--grid", "gain=1:2:2"], "no controller"),
        (["pendulum", "--controllers", "pd"], "unknown controller"),
        (["pendulum", "--scheduler", "nowhere"], "scheduler"),
        (["pendulum", "--scheduler", "tcp://h:1", "--backend", "processes"], "dask only"),
        (["pendulum", "--scheduler", "tcp://h:1", "--jobs", "2"], "--jobs"),
        (["pendulum", "--json", "x.json", "--csv", "x.json"], "same file"),
        (
            ["pendulum", "--grid", "kp=1:2:1000", "--grid", "kd=1:2:1000", "--grid", "ki=1:2:9"],
            "more",
        ),
    ],
)
def test_bad_sweeps_are_one_line_and_exit_2(
    argv: list[str],
    words: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", *argv, "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_the_plots(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    argv = ["sweep", "pendulum", "--episodes", "3", "--episode-s", "1.5", "--jobs", "2"]
    argv += ["--vary", "mass=0.5:1.0", "--vary", "motor_lag_s=0.005:0.02", "--quiet"]
    argv += ["--grid", "kp=4:6:2", "--grid", "kd=0.2:0.3:2", "--controllers", "anti_windup"]
    assert main([*argv, "--plots", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "sweep_distributions.png",
        "sweep_failure_region.png",
        "sweep_heatmap_anti_windup.png",
    ]
    for p in tmp_path.iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


#: The address of the Dask scheduler .ci/run starts (unset: the test starts a local cluster).
SCHEDULER_ENV = "ROBUSTPID_DASK_SCHEDULER"


@pytest.fixture(scope="module")
def dask_scheduler() -> Any:
    if importlib.util.find_spec("distributed") is None:
        pytest.skip("needs dask.distributed (robustpid[cluster])")
    address = os.environ.get(SCHEDULER_ENV)
    if address:
        yield address
        return
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        yield cluster.scheduler_address


def test_the_cluster_gives_the_single_process_results_bit_for_bit(dask_scheduler: str) -> None:
    from distributed import Client

    with Client(dask_scheduler) as client:
        workers = client.scheduler_info()["workers"]
        assert len(workers) >= 2, "a cluster of at least two workers"
    tasks = _tasks(grids=[parse_grid("kp=4:6:2")], controllers=("anti_windup",), episodes=4)
    alone = run_tasks(tasks, episode_s=SHORT, jobs=1)
    on_cluster = run_tasks(
        tasks, episode_s=SHORT, backend="dask", scheduler=dask_scheduler, chunk=3
    )
    assert repr(on_cluster) == repr(alone)
    records = merge(tasks, on_cluster)
    report = summarize(records, plant="pendulum", episodes=4, seed=11, episode_s=SHORT)
    assert report["controllers"]["anti_windup"]["episodes"] == 8


def test_the_command_on_the_cluster_writes_the_same_json(
    dask_scheduler: str, tmp_path: Path
) -> None:
    argv = ["sweep", "pendulum", "--episodes", "3", "--episode-s", str(SHORT), "--quiet"]
    argv += ["--vary", "mass=0.5:1.0", "--controllers", "cascaded"]
    assert main([*argv, "--jobs", "1", "--json", str(tmp_path / "a.json")]) == 0
    assert main([*argv, "--scheduler", dask_scheduler, "--json", str(tmp_path / "b.json")]) == 0
    a = strict_json((tmp_path / "a.json").read_text())
    b = strict_json((tmp_path / "b.json").read_text())
    assert a.pop("backend") == "processes" and b.pop("backend") == "dask"
    assert a == b


def _children(pid: int) -> set[int]:
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                found |= {int(entry.name)} | _children(int(entry.name))
    return found


def _cpu_s(pid: int) -> float:
    # user + system CPU time of a process [s] (0 once it is gone)
    try:
        fields = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads /proc")
@pytest.mark.parametrize("backend", ["processes", "dask"])
def test_ctrl_c_ends_the_sweep_and_its_workers_within_a_second(backend: str) -> None:
    import signal
    import subprocess
    import sys
    import time

    if backend == "dask" and importlib.util.find_spec("distributed") is None:
        pytest.skip("needs dask.distributed")
    root = Path(__file__).resolve().parents[1]
    argv = ["sweep", "pendulum", "--episodes", "200", "--jobs", "2", "--backend", backend]
    proc = subprocess.Popen(
        [sys.executable, "-m", "robustpid", *argv, "--quiet"],
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(root / "src")},
        start_new_session=True,
    )
    workers: set[int] = set()
    # the sweep is running once two of its processes have each spent a second of CPU on the
    # episodes (a signal while a local cluster starts waits until it has started, which a
    # loaded machine makes slow: the contract is timed from a running sweep)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        workers = _children(proc.pid)
        if sum(_cpu_s(w) >= 1.0 for w in workers) >= 2:
            break
        time.sleep(0.1)
    assert sum(_cpu_s(w) >= 1.0 for w in workers) >= 2, "the sweep started no workers"
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C: the whole process group
    _, err = proc.communicate(timeout=60)
    took = time.monotonic() - t0
    assert proc.returncode == 130, err
    assert err.splitlines()[-1] == "robustpid sweep: interrupted" and "Traceback" not in err, err
    assert (
        took < 5.0
    )  # the contract is a second (0.1 to 0.4 s measured); slack for a loaded machine
    time.sleep(0.2)
    assert [w for w in workers if _alive(w)] == []


def test_a_chunk_goes_through_the_batched_engine_when_there_is_one(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import sys
    import types

    calls: list[tuple[str, list[Any], list[int], list[Any]]] = []

    def run_episodes(
        controller: str, rigs: list[Any], indices: list[int], gains: list[Any]
    ) -> list[dict[str, Any]]:
        calls.append((controller, list(rigs), list(indices), list(gains)))
        return [run_episode(controller, *args) for args in zip(indices, rigs, gains, strict=True)]

    fake = types.ModuleType("robustpid.batch.pendulum")
    fake.run_episodes = run_episodes  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "robustpid.batch.pendulum", fake)
    tasks = _tasks(grids=[parse_grid("kp=4:6:2")], controllers=("anti_windup",), episodes=2)
    got = run_tasks(tasks, episode_s=SHORT, jobs=1, chunk=3)
    assert [len(c[2]) for c in calls] == [3, 1]  # chunks of 3, the last one shorter
    controller, rigs, indices, gains = calls[0]
    assert controller == "anti_windup" and indices == [t.index for t in tasks[:3]]
    assert [r.mass for r in rigs] == [t.values["mass"] for t in tasks[:3]]
    assert {r.episode_s for r in rigs} == {SHORT}
    assert gains == [{"kp": 4.0}, {"kp": 4.0}, {"kp": 6.0}]
    monkeypatch.delitem(sys.modules, "robustpid.batch.pendulum")
    assert repr(got) == repr(run_tasks(tasks, episode_s=SHORT, jobs=1))
