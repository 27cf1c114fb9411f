"""The contract of the whole ``robustpid`` command, for every sub-command.

- every ``--help`` and ``-h`` works and shows the defaults and the exit statuses;
- every numeric option refuses -1, 0 (where 0 means nothing), NaN, infinity and a huge value at
  parse time: exit 2, one line on stderr, no traceback, no file written, no work done;
- an output path that cannot be written is refused before any work;
- options that do not apply to a benchmark target are refused, naming the targets they apply to;
- SIGINT (to the main process alone, as a supervisor sends it, or to the whole process group, as
  a terminal's Ctrl-C does) and SIGTERM end a command at once with 130 / 143 and one line, and
  no worker process of the benchmark outlives it;
- JSON is standard; install hints name the smallest extra; ``--version``; ``python -m``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from helpers import strict_json
from robustpid import _cliargs
from robustpid.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # the bench's default --plots folder is relative: keep it out of the checkout
    monkeypatch.chdir(tmp_path)


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any simulation or benchmark that starts fails the test: errors must come first."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("work started before the arguments were checked")

    pytest.importorskip("numpy")
    import robustpid.bench.altitude as altitude
    import robustpid.bench.pendulum as pendulum
    import robustpid.bench.quadrotor as quadrotor
    import robustpid.demo as demo
    import robustpid.sim as sim

    monkeypatch.setattr(pendulum, "run_benchmark", refuse)
    monkeypatch.setattr(altitude, "run_altitude_bench", refuse)
    monkeypatch.setattr(quadrotor, "run_quadrotor_bench", refuse)
    monkeypatch.setattr(demo, "run_demo", refuse)
    monkeypatch.setattr(sim.Simulator, "run", refuse)


def _one_line_error(err: str) -> str:
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


# --- --help ------------------------------------------------------------------------------------

COMMANDS = ["demo", "sim", "bench", "tune", "loop-check"]
OURS = ["demo", "sim", "bench"]


def _help_cases() -> Iterator[object]:
    for flag in ("--help", "-h"):
        yield pytest.param([flag], id=f"robustpid {flag}")
        for command in COMMANDS:
            yield pytest.param([command, flag], id=f"{command} {flag}")


@pytest.mark.parametrize("argv", list(_help_cases()))
def test_every_help_works(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert out.startswith("usage: robustpid")
    assert err == ""


@pytest.mark.parametrize("command", OURS)
def test_help_shows_defaults_and_exit_statuses(
    command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert "exit status:" in out and "130, 143" in out
    assert "(default: " in out


def test_robustpid_alone_lists_the_commands_and_exits_2(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main([]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    for command in COMMANDS:
        assert command in err
    assert "Traceback" not in err


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    from importlib.metadata import version

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"robustpid {version('robustpid')}"


def test_python_dash_m_robustpid() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    run = subprocess.run(
        [sys.executable, "-m", "robustpid", "--version"], capture_output=True, text=True, env=env
    )
    assert run.returncode == 0 and run.stdout.startswith("robustpid ")
    run = subprocess.run(
        [sys.executable, "-m", "robustpid"], capture_output=True, text=True, env=env
    )
    assert run.returncode == 2 and "bench" in run.stderr and run.stdout == ""


# --- numbers -----------------------------------------------------------------------------------

HUGE = ["1e308", "1" + "0" * 30]
BAD = ["-1", "nan", "inf", "-inf", *HUGE]
# (argv before the option, option, the values refused besides BAD, an output option or None)
NUMERIC = [
    (["demo"], "--setpoint", ["0", "1e-9"], None),
    (["demo"], "--held", ["15"], None),
    (["sim", "pendulum"], "--seconds", ["0", "1e-6", "3601", "1e9"], "--json"),
    (["sim", "pendulum"], "--seed", ["1.5", "-0.5"], "--json"),
    (["bench"], "--episodes", ["0", "2.5"], "--json"),
    (["bench"], "--ceiling-episodes", ["1.5"], "--json"),
    (["bench"], "--jobs", ["0", "-3"], "--json"),
    (["bench", "quadrotor"], "--seeds", ["0"], "--json"),
]


def _numeric_cases() -> Iterator[object]:
    for before, option, extra, out in NUMERIC:
        for value in BAD + extra:
            name = f"{' '.join(before)} {option} {value}"
            yield pytest.param(before, option, value, out, id=name)


@pytest.mark.parametrize(("before", "option", "value", "out"), list(_numeric_cases()))
def test_every_numeric_option_refuses_bad_values(
    before: list[str],
    option: str,
    value: str,
    out: str | None,
    tmp_path: Path,
    no_work: None,
    capsys: pytest.CaptureFixture[str],
) -> None:
    written = tmp_path / "out.json"
    argv = [*before, f"{option}={value}"]
    if out is not None:
        argv += [out, str(written)]
    assert main(argv) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert line.startswith(f"robustpid {before[0]}: error: ")
    assert option in line
    assert not written.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["demo", "--held", "0", "nan"],  # every value of a list
        ["demo", "--held"],
        ["sim", "pendulum", "--seconds", "ten"],
        ["bench", "--episodes", "1e3"],  # a count is an integer
    ],
)
def test_malformed_numbers_are_one_line(
    argv: list[str], no_work: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    _one_line_error(capsys.readouterr().err)


def test_the_accepted_edges_are_accepted(capsys: pytest.CaptureFixture[str]) -> None:
    # 0 where it means something: held 0 s, seed 0, no push ceiling
    assert main(["demo", "--held", "0", "--setpoint", "0.1"]) == 0
    assert "free take-off" in capsys.readouterr().out


# --- output paths ------------------------------------------------------------------------------


def _unwritable(tmp_path: Path) -> dict[str, Path]:
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    a_folder = tmp_path / "a_folder"
    a_folder.mkdir()
    return {
        "missing folder": tmp_path / "missing" / "out",
        "under a file": a_file / "out",
        "a folder": a_folder,
    }


@pytest.mark.parametrize("where", ["missing folder", "under a file", "a folder"])
@pytest.mark.parametrize(
    ("before", "option"),
    [
        (["sim", "pendulum"], "--json"),
        (["sim", "pendulum"], "--plot"),
        (["bench"], "--json"),
        (["bench"], "--markdown"),
        (["bench", "altitude"], "--json"),
        (["bench", "quadrotor"], "--markdown"),
    ],
)
def test_unwritable_output_file_is_refused_before_any_work(
    before: list[str],
    option: str,
    where: str,
    tmp_path: Path,
    no_work: None,
    capsys: pytest.CaptureFixture[str],
) -> None:
    paths = _unwritable(tmp_path)
    before_files = sorted(tmp_path.rglob("*"))
    assert main([*before, option, str(paths[where])]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert option in line
    assert sorted(tmp_path.rglob("*")) == before_files  # nothing written, no bench-plots/


@pytest.mark.parametrize("target", ["pendulum", "altitude", "quadrotor"])
def test_plots_folder_that_is_a_file_is_refused_before_any_work(
    target: str, tmp_path: Path, no_work: None, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "plots"
    a_file.write_text("x")
    assert main(["bench", target, "--plots", str(a_file)]) == 2
    assert "--plots" in _one_line_error(capsys.readouterr().err)
    assert a_file.read_text() == "x"


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root may write anywhere")
def test_read_only_folder_is_refused(
    tmp_path: Path, no_work: None, capsys: pytest.CaptureFixture[str]
) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["bench", "--json", str(ro / "r.json")]) == 2
        assert main(["bench", "--plots", str(ro / "plots")]) == 2
    finally:
        ro.chmod(0o700)
    assert not any(ro.iterdir())


# --- options that do not apply -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "option", "applies_to"),
    [
        (["bench", "altitude", "--episodes", "3"], "--episodes", "pendulum"),
        (["bench", "quadrotor", "--episodes", "3"], "--episodes", "pendulum"),
        (["bench", "altitude", "--jobs", "2"], "--jobs", "pendulum"),
        (["bench", "quadrotor", "--quiet"], "--quiet", "pendulum"),
        (["bench", "quadrotor", "--ceiling-episodes", "0"], "--ceiling-episodes", "pendulum"),
        (["bench", "--seeds", "3"], "--seeds", "quadrotor"),
        (["bench", "altitude", "--seeds", "3"], "--seeds", "quadrotor"),
        (["sim", "pendulum", "--scenario", "square"], "--scenario", "quadrotor"),
    ],
)
def test_options_that_do_not_apply_are_refused(
    argv: list[str],
    option: str,
    applies_to: str,
    no_work: None,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(argv) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert option in line and applies_to in line


def test_sim_without_a_plant_is_a_one_line_error(
    no_work: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sim"]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "pendulum" in line


def test_a_library_value_error_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import robustpid.demo as demo

    def refuse(**kwargs: object) -> None:
        raise ValueError("held_s must be\nsomething else")

    monkeypatch.setattr(demo, "run_demo", refuse)
    assert main(["demo"]) == 2
    assert _one_line_error(capsys.readouterr().err) == (
        "robustpid demo: error: held_s must be something else"
    )


# --- extras ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("modules", "extra"),
    [
        (["numpy"], "sim"),
        (["matplotlib"], "plot"),
        (["scipy"], "analysis"),
        (["numpy", "scipy", "control"], "analysis"),
        (["numpy", "scipy", "matplotlib"], "bench"),
        (["tqdm"], "bench"),
        (["mujoco"], "mujoco"),
        (["control", "mujoco"], "analysis,mujoco"),
        (["no_such_module"], "all"),
    ],
)
def test_install_hint_names_the_smallest_extra(modules: list[str], extra: str) -> None:
    assert f"'robustpid[{extra}]'" in _cliargs.install_hint(modules)


def test_extras_table_matches_pyproject() -> None:
    tomllib = pytest.importorskip("tomllib")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    for name, modules in _cliargs.EXTRAS.items():
        packages = {req.split(">")[0].split("=")[0].split("[")[0] for req in extras[name]}
        assert packages == set(modules), name


def test_a_missing_extra_is_named_before_any_work(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    no_work: None,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import importlib.util

    real = importlib.util.find_spec

    def find_spec(name: str, *args: object, **kwargs: object) -> object:
        return None if name == "matplotlib" else real(name, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    assert main(["sim", "pendulum", "--plot", str(tmp_path / "p.png")]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "matplotlib" in line and "'robustpid[plot]'" in line and "[all]" not in line
    assert main(["bench", "altitude", "--plots", str(tmp_path / "plots")]) == 2
    assert "'robustpid[plot]'" in _one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "plots").exists()


# --- JSON --------------------------------------------------------------------------------------


def test_json_has_null_and_a_reason_where_a_figure_does_not_exist(tmp_path: Path) -> None:
    np = pytest.importorskip("numpy")
    report = {
        "recovery_s": math.inf,
        "gain": np.float64("nan"),
        "count": np.int64(3),
        "ok": np.bool_(True),
        "rows": [{"x": -math.inf, "x_reason": "given"}, (1.0, math.nan)],
        "trace": np.array([1.0, np.inf]),
        "where": Path("a") / "b",
    }
    path = tmp_path / "r.json"
    _cliargs.write_json(path, report, {"recovery_s": "never recovered"})
    back = strict_json(path.read_text())
    assert back == {
        "recovery_s": None,
        "recovery_s_reason": "never recovered",
        "gain": None,
        "gain_reason": "not a number (NaN)",
        "count": 3,
        "ok": True,
        "rows": [{"x": None, "x_reason": "given"}, [1.0, None]],
        "trace": [1.0, None],
        "where": str(Path("a") / "b"),
    }
    with pytest.raises(TypeError):
        _cliargs.to_json({"f": object()})


def test_bench_median_that_does_not_exist_says_why() -> None:
    pytest.importorskip("numpy")
    from robustpid.bench.metrics import bootstrap_median

    stat = bootstrap_median([math.inf, math.inf, 1.0])
    assert stat["median"] is None and "never" in stat["reason"]
    strict_json(json.dumps(_cliargs.to_json(stat), allow_nan=False))


# --- progress ----------------------------------------------------------------------------------


def test_progress_off_a_terminal_is_a_few_plain_lines() -> None:
    from robustpid.cli import _Progress

    stream = io.StringIO()  # not a terminal
    progress = _Progress("robustpid bench", stream)
    for done in range(1, 259):
        progress(done, 258)
    progress.close()
    text = stream.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert 1 <= len(lines) <= 10
    assert lines[-1] == "robustpid bench: 258/258 tasks done"


def test_progress_on_a_terminal_is_a_bar() -> None:
    pytest.importorskip("tqdm")
    from robustpid.cli import _Progress

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal()
    progress = _Progress("robustpid bench", stream)
    for done in range(1, 11):
        progress(done, 10)
    progress.close()
    assert "10/10" in stream.getvalue() and "100%" in stream.getvalue()


@pytest.mark.slow
def test_bench_progress_in_a_log_has_no_carriage_returns(
    capsys: pytest.CaptureFixture[str],
) -> None:
    pytest.importorskip("scipy")
    argv = ["bench", "--episodes", "1", "--ceiling-episodes", "0", "--jobs", "1", "--plots", ""]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert "| Cascaded robust PID |" in out
    assert "\r" not in err
    assert "robustpid bench: 5/5 tasks done" in err


# --- signals -----------------------------------------------------------------------------------

#: How long a signalled command may take to exit here. The contract is one second; the bound
#: is generous for a loaded machine, and far below the minutes a drained queue took.
EXIT_BOUND_S = 10.0


def _children(pid: int) -> set[int]:
    kids: set[int] = set()
    for tid in os.listdir(f"/proc/{pid}/task"):
        with contextlib.suppress(OSError):
            kids |= {int(k) for k in Path(f"/proc/{pid}/task/{tid}/children").read_text().split()}
    return kids


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has ended (its parent is gone; init reaps it)


def _start(argv: list[str]) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.Popen(
        [sys.executable, "-m", "robustpid", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group: killpg reaches it and its workers only
    )


def _signal_and_wait(
    proc: subprocess.Popen[str], signum: int, group: bool
) -> tuple[int, str, float]:
    t0 = time.monotonic()
    if group:
        os.killpg(proc.pid, signum)
    else:
        os.kill(proc.pid, signum)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
    return proc.returncode, err, time.monotonic() - t0


def _wait_for_workers(proc: subprocess.Popen[str]) -> set[int]:
    workers: set[int] = set()
    deadline = time.monotonic() + 60
    while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
        workers |= _children(proc.pid)
        time.sleep(0.05)
    assert len(workers) >= 2, "the bench started no workers"
    time.sleep(1.0)  # episodes under way
    return workers | _children(proc.pid)


needs_proc = pytest.mark.skipif(
    not Path("/proc/self/task").exists(), reason="reads child processes from /proc"
)


@pytest.mark.slow
@needs_proc
@pytest.mark.parametrize(
    ("signum", "group", "status", "line"),
    [
        (signal.SIGINT, False, 130, "robustpid bench: interrupted"),
        (signal.SIGINT, True, 130, "robustpid bench: interrupted"),
        (signal.SIGTERM, False, 143, "robustpid bench: interrupted (SIGTERM)"),
    ],
    ids=["SIGINT to the main process", "Ctrl-C to the process group", "SIGTERM"],
)
def test_a_signal_ends_the_bench_and_its_workers(
    signum: int, group: bool, status: int, line: str
) -> None:
    pytest.importorskip("scipy")
    proc = _start(
        ["bench", "--episodes", "200", "--ceiling-episodes", "0", "--jobs", "2", "--plots", ""]
    )
    workers = _wait_for_workers(proc)
    code, err, took = _signal_and_wait(proc, signum, group)
    assert code == status, err
    assert took < EXIT_BOUND_S
    assert "Traceback" not in err
    assert err.splitlines()[-1] == line
    assert err.count("interrupted") == 1
    time.sleep(0.2)
    assert [w for w in workers if _running(w)] == []


@pytest.mark.slow
@needs_proc
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl(PR_SET_PDEATHSIG)")
def test_no_worker_outlives_a_killed_bench() -> None:
    # SIGKILL cannot be handled: the workers learn of it from the kernel (parent-death signal)
    pytest.importorskip("scipy")
    proc = _start(["bench", "--episodes", "200", "--ceiling-episodes", "0", "--jobs", "2"])
    try:
        workers = _wait_for_workers(proc)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=EXIT_BOUND_S) == -signal.SIGKILL
        deadline = time.monotonic() + EXIT_BOUND_S
        while any(_running(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert [w for w in workers if _running(w)] == []
    finally:  # whatever happened, leave nothing behind
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()


@pytest.mark.slow
@needs_proc
@pytest.mark.parametrize(("signum", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_ends_a_long_simulation(signum: int, status: int) -> None:
    pytest.importorskip("numpy")
    proc = _start(["sim", "pendulum", "--seconds", "3600"])
    time.sleep(2.0)  # past the imports, into the run
    assert proc.poll() is None
    code, err, took = _signal_and_wait(proc, signum, group=False)
    assert code == status, err
    assert took < EXIT_BOUND_S
    assert "Traceback" not in err
    assert err.splitlines() == [
        "robustpid sim: interrupted" + ("" if signum == signal.SIGINT else " (SIGTERM)")
    ]


def test_an_integer_bound_is_printed_exactly(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "pendulum", "--seed", str(2**32)]) == 2
    err = capsys.readouterr().err
    assert "must be <= 4294967295" in err, err  # not 4.29497e+09


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "altitude", "--json", "a.json", "--markdown", "a.json"],
        ["sim", "pendulum", "--json", "s.png", "--plot", "s.png"],
        ["sim", "pendulum", "--plot", "out"],
        ["sim", "pendulum", "--plot", "out.xyz"],
        ["tune", "dc_motor", "--plot", "out.xyz", "--json", "j.json"],
        ["loop-check", "--plot", "hist", "--json", "j.json"],
    ],
)
def test_a_plot_without_an_image_suffix_or_two_outputs_on_one_file_are_refused_first(
    argv: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # nothing ran, nothing was written


@pytest.mark.slow
@pytest.mark.parametrize(("signum", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_ends_a_long_analysis_and_leaves_no_file(
    signum: int, status: int, tmp_path: Path
) -> None:
    np = pytest.importorskip("numpy")
    n = 1_200_000  # 20 minutes of a 1 kHz loop: several seconds to read and analyse
    rng = np.random.default_rng(0)
    t = np.arange(n) * 1e-3
    sp = np.repeat(rng.uniform(-1.0, 1.0, n // 500), 500)
    y = np.cumsum(rng.normal(0.0, 1e-3, n))
    log = tmp_path / "long.csv"
    np.savetxt(
        log, np.c_[t, sp, y], delimiter=",", header="time_s,sp,meas", comments="", fmt="%.6f"
    )
    report = tmp_path / "report.json"
    columns = ["--time", "time_s", "--setpoint", "sp", "--measurement", "meas"]
    proc = _start(["analyze", str(log), *columns, "--json", str(report)])
    time.sleep(1.5)  # past the imports, into the reading
    assert proc.poll() is None
    code, err, took = _signal_and_wait(proc, signum, group=False)
    assert code == status, err
    assert took < EXIT_BOUND_S
    assert "Traceback" not in err
    assert err.splitlines()[-1].startswith("robustpid analyze: interrupted"), err
    assert not report.exists()
