"""The command-line contract of ``robustpid tune`` and ``robustpid loop-check``.

Every ``--help`` works and shows the defaults and the exit statuses; every numeric option and
output path is checked at parse time (exit 2, one line, no traceback, no file written, no work
started); an option that does not apply is refused; JSON is standard; the exit status says
whether a goal or criterion was met; Ctrl-C is not swallowed and leaves no half-written file.

The work (``loop_check``, ``tune_plant``) is replaced by a stand-in wherever the test is about
the command line, so that a check that came too late fails at once instead of running for
minutes (``loop-check --rate 1e-6`` would wait 11.6 days). Two kinds of runs:

- ``run_main``: the ``robustpid`` entry point as it is (``robustpid.cli.main``);
- ``run_contract``: the same entry point, named for the tests of the one-line contract
  (a :class:`~robustpid._cliargs.UsageError` printed as one line, exit 2).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from helpers import FakeClock, strict_json
from robustpid.realtime import command as loop_command
from robustpid.tuning import command as tune_command

Run = tuple[int, str, str]  # exit status, stdout, stderr


def _status(code: object) -> int:
    return code if isinstance(code, int) else (0 if code is None else 2)


def _capture(fn: Callable[[], int | None]) -> Run:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = fn()
        except SystemExit as exc:
            status = _status(exc.code)
    return _status(status), out.getvalue(), err.getvalue()


def run_main(argv: list[str]) -> Run:
    """``robustpid ARGV`` through the entry point as it is today."""
    from robustpid.cli import main

    return _capture(lambda: main(argv))


def run_contract(argv: list[str]) -> Run:
    """``robustpid ARGV`` through the entry point (a UsageError is one line and exit 2)."""
    return run_main(argv)


class WorkStartedError(AssertionError):
    """The command began its work although its options should have been refused."""


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make any start of the real work fail the test at once."""

    def refuse(*args: object, **kwargs: object) -> Any:
        raise WorkStartedError(f"work started with {args} {kwargs}")

    import robustpid.tuning.plants as plants

    monkeypatch.setattr(loop_command, "loop_check", refuse)
    monkeypatch.setattr(plants, "tune_plant", refuse)


def assert_usage_error(run: Run, *words: str, one_line: bool = True) -> None:
    status, out, err = run
    assert status == 2, (status, out, err)
    assert "Traceback" not in err and "Traceback" not in out
    lines = err.strip().splitlines()
    assert lines, "no message"
    if one_line:
        assert len(lines) == 1, err
    for word in words:
        assert word in lines[-1], (word, err)


# ----------------------------------------------------------------------------- --help


@pytest.mark.parametrize("flag", ["-h", "--help"])
@pytest.mark.parametrize(
    "argv",
    [
        ["loop-check"],
        ["tune"],
        *(["tune", plant] for plant in ("pendulum", "altitude", "dc_motor")),
        *(["tune", "dc_motor", "--method", m] for m in ("model", "relay", "step", "manual")),
    ],
    ids=" ".join,
)
def test_help_of_every_sub_command_prints_the_defaults_and_exit_statuses(
    argv: list[str], flag: str, no_work: None
) -> None:
    for run in (run_main, run_contract):
        status, out, err = run([*argv, flag])
        assert status == 0, err
        assert "Traceback" not in err and out.startswith("usage: robustpid")
        flat = " ".join(out.split())
        assert "exit status:" in flat and "NOT MET" in flat
        assert "(default:" in flat


def test_help_shows_each_default() -> None:
    _, tune, _ = run_main(["tune", "--help"])
    flat = " ".join(tune.split())
    assert "(default: model)" in flat and "(default: 0)" in flat
    assert "(default: tyreus_luyben" in flat and "(default: speed for model and step" in flat
    _, check, _ = run_main(["loop-check", "--help"])
    flat = " ".join(check.split())
    for shown in ("(default: 1000)", "(default: 10)", "(default: 200)", "(default: 50)"):
        assert shown in flat, shown
    assert "90% of one core" in flat  # the % that used to crash the help


# ----------------------------------------------------------------------------- numbers

BAD_NUMBERS = {
    ("loop-check", "--rate"): ["-1", "0", "nan", "inf", "1e300", "1e-6", "200000"],
    ("loop-check", "--seconds"): ["-1", "0", "nan", "inf", "1e300", "7200"],
    ("loop-check", "--spin-us"): ["-1", "nan", "inf", "1e300"],
    ("loop-check", "--pin"): ["-1", "nan", "inf", "1e300", "0.5"],
    ("loop-check", "--fifo"): ["-1", "0", "nan", "inf", "1e300", "100"],
    ("tune", "--seed"): ["-1", "nan", "inf", "1e300", str(2**64), "1.5"],
}
_CASES = [(cmd, opt, value) for (cmd, opt), values in BAD_NUMBERS.items() for value in values]


def _argv(command: str, option: str, value: str, out: Path) -> list[str]:
    if command == "tune":
        return ["tune", "dc_motor", "--method", "relay", f"{option}={value}", "--json", str(out)]
    return ["loop-check", f"{option}={value}", "--json", str(out)]


@pytest.mark.parametrize(("command", "option", "value"), _CASES, ids=lambda x: str(x))
def test_every_bad_number_is_refused_at_parse_time(
    command: str, option: str, value: str, tmp_path: Path, no_work: None
) -> None:
    out = tmp_path / "out.json"
    argv = _argv(command, option, value, out)
    assert_usage_error(run_contract(argv), option)
    # the entry point as it is: exit 2 and no traceback (its parser adds a usage block)
    assert_usage_error(run_main(argv), option, one_line=False)
    assert not out.exists()


def test_the_seed_and_cpu_bounds_are_inclusive(no_work: None) -> None:
    from robustpid.cli import build_parser

    parser = build_parser()
    top = str(2**32 - 1)
    assert parser.parse_args(["tune", "dc_motor", "--method", "step", "--seed", top]).seed == int(
        top
    )
    assert parser.parse_args(["loop-check", "--pin", "0", "--rate", "1"]).pin == 0
    assert parser.parse_args(["loop-check", "--rate", "100000"]).rate == 100000.0


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["loop-check", "--seconds", "0.01"], ["--seconds", "50"]),  # 10 periods at 1 kHz
        (["loop-check", "--rate", "1", "--seconds", "10"], ["--seconds", "50"]),
        (["loop-check", "--spin-us", "1000"], ["--spin-us", "period"]),  # a whole period
        (["loop-check", "--rate", "5000", "--spin-us", "300"], ["--spin-us", "period"]),
    ],
)
def test_loop_check_refuses_options_that_contradict_each_other(
    argv: list[str], words: list[str], no_work: None
) -> None:
    assert_usage_error(run_contract(argv), *words)


# ----------------------------------------------------------------------------- output paths


def _bad_paths(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "a_folder").mkdir()
    return {
        "missing folder": str(tmp_path / "missing" / "out.x"),
        "a folder": str(tmp_path / "a_folder"),
        "empty": "",
    }


@pytest.mark.parametrize("which", ["missing folder", "a folder", "empty"])
@pytest.mark.parametrize("option", ["--json", "--plot"])
@pytest.mark.parametrize(
    "command", [["loop-check"], ["tune", "dc_motor", "--method", "step"]], ids=" ".join
)
def test_an_unwritable_output_path_is_refused_before_any_work(
    command: list[str], option: str, which: str, tmp_path: Path, no_work: None
) -> None:
    path = _bad_paths(tmp_path)[which]
    before = sorted(tmp_path.rglob("*"))
    argv = [*command, option, path]
    assert_usage_error(run_contract(argv), option)
    assert_usage_error(run_main(argv), option, one_line=False)
    assert sorted(tmp_path.rglob("*")) == before  # nothing written


def test_the_step_plots_folder_of_manual_is_checked_before_any_work(
    tmp_path: Path, no_work: None
) -> None:
    (tmp_path / "p-steps").write_text("a file where the folder goes")
    argv = ["tune", "dc_motor", "--method", "manual", "--plot", str(tmp_path / "p.png")]
    assert_usage_error(run_contract(argv), "--plot", "p-steps")


def test_json_and_plot_may_not_name_the_same_file(tmp_path: Path, no_work: None) -> None:
    same = str(tmp_path / "x.png")
    for command in (["loop-check"], ["tune", "dc_motor", "--method", "step"]):
        assert_usage_error(run_contract([*command, "--json", same, "--plot", same]), "same file")


# ----------------------------------------------------------------------------- options


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["tune", "pendulum", "--loop", "speed"], ["--loop", "pendulum"]),
        (["tune", "altitude", "--loop", "position"], ["--loop", "altitude"]),
        (["tune", "dc_motor", "--method", "step", "--rule", "amigo"], ["--rule", "step"]),
        (["tune", "altitude", "--rule", "ziegler_nichols"], ["--rule", "model"]),
        (["tune", "dc_motor", "--seed", "3"], ["--seed", "model"]),
        (["tune", "pendulum", "--seed", "0"], ["--seed", "model"]),
    ],
)
def test_an_option_that_does_not_apply_is_refused(
    argv: list[str], words: list[str], no_work: None
) -> None:
    assert_usage_error(run_contract(argv), *words)


def test_an_option_that_does_not_apply_is_refused_by_the_entry_point(no_work: None) -> None:
    assert_usage_error(run_main(["tune", "pendulum", "--loop", "speed"]), "--loop")


@pytest.mark.parametrize(
    ("loop", "method"), [("speed", "relay"), ("speed", "manual")], ids=lambda x: str(x)
)
def test_a_loop_a_method_cannot_tune_is_refused_with_the_reason(
    loop: str, method: str, no_work: None
) -> None:
    argv = ["tune", "dc_motor", "--loop", loop, "--method", method]
    for run in (run_main, run_contract):
        status, _, err = run(argv)
        assert status == 2 and "Traceback" not in err
        assert err.count("\n") == 1 and "speed loop" in err and "--loop position" in err


def test_the_tuned_loop_is_said_before_the_work(monkeypatch: pytest.MonkeyPatch) -> None:
    import robustpid.tuning.plants as plants

    said: list[str] = []

    def record(*args: object, **kwargs: object) -> Any:
        said.append(sys.stderr.getvalue())  # type: ignore[union-attr]
        return _fake_result(True, 1.0)

    monkeypatch.setattr(plants, "tune_plant", record)
    for argv, loop in (
        (["tune", "dc_motor", "--method", "step"], "speed loop"),
        (["tune", "dc_motor", "--method", "relay"], "position loop"),
        (["tune", "dc_motor", "--loop", "position"], "position loop"),
        (["tune", "altitude"], "height loop"),
    ):
        status, _, err = run_main(argv)
        assert status == 0, err
        assert loop in said[-1], said[-1]


def test_the_parser_knows_the_library_s_choices() -> None:
    from robustpid.tuning import plants, rules

    assert tune_command._PLANTS == plants.PLANTS
    assert tune_command._METHODS == plants.METHODS
    dc_loops = plants.LOOPS["dc_motor"]
    assert dc_loops == tune_command._LOOPS
    assert tune_command._RULES == rules.ULTIMATE_RULES
    assert tune_command._RELAY_RULE == plants.RELAY_RULE
    assert tune_command._MAX_SEED == plants.MAX_SEED


# ----------------------------------------------------------------------------- JSON


def _fake_result(stable: bool, settling: float) -> Any:
    import numpy as np

    from robustpid.tuning.models import PIDGains
    from robustpid.tuning.plants import TuningResult
    from robustpid.tuning.report import RobustnessReport

    gains = PIDGains(1.0, 0.5, 0.0, "test")
    report = RobustnessReport(
        gains=gains,
        stable=stable,
        gain_margin=math.inf,
        gain_reduction_margin=0.0,
        phase_margin_deg=60.0,
        crossover_rad_s=1.0,
        ms=1.2,
        ms_frequency_rad_s=2.0,
        bandwidth_rad_s=math.nan,
        step={"rise_time_s": 1.0, "overshoot_pct": 0.0, "settling_time_s": settling,
              "steady_state_error": 0.0},
        load={"peak": 0.1, "peak_time_s": 1.0, "settling_time_s": 3.0, "iae": 0.2},
        t=np.linspace(0.0, 10.0, 11),
    )  # fmt: skip
    return TuningResult("altitude", "relay", "height", gains, report,
                        {"ku": math.inf, "nested": {"x": math.nan}})  # fmt: skip


def test_tune_writes_standard_json_with_null_and_a_reason(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import robustpid.tuning.plants as plants

    monkeypatch.setattr(plants, "tune_plant", lambda *a, **k: _fake_result(True, math.inf))
    out = tmp_path / "t.json"
    status, _, err = run_main(["tune", "altitude", "--method", "relay", "--json", str(out)])
    assert status == 0, err
    data = strict_json(out.read_text())
    report = data["report"]
    assert report["gain_margin"] is None and report["step"]["settling_time_s"] is None
    assert report["bandwidth_rad_s"] is None and report["phase_margin_deg"] == 60.0
    assert "phase crossover" in report["null_reasons"]["gain_margin"]
    assert "settled" in report["null_reasons"]["step.settling_time_s"]
    assert data["details"]["ku"] is None and data["details"]["nested"]["x"] is None
    assert data["details"]["ku_reason"] == "infinite"  # the one JSON writer's reason beside it
    assert data["details"]["nested"]["x_reason"] == "not a number (NaN)"


def test_the_report_dict_is_standard_json_and_unchanged_when_every_figure_exists() -> None:
    report = _fake_result(True, math.inf).report
    text = json.dumps(report.to_dict(), allow_nan=False)
    assert "null_reasons" in text
    report.gain_margin, report.bandwidth_rad_s = 3.0, 4.0
    report.step["settling_time_s"] = 5.0
    assert "null_reasons" not in report.to_dict()


@pytest.mark.slow
def test_altitude_manual_writes_standard_json_and_exits_1_when_its_criterion_is_not_met(
    tmp_path: Path,
) -> None:
    pytest.importorskip("control")
    out = tmp_path / "m.json"
    status, stdout, err = run_main(["tune", "altitude", "--method", "manual", "--json", str(out)])
    assert "NOT MET" in stdout  # the offset criterion of step 4, with the default seed
    assert status == tune_command.EXIT_FAILED and "NOT MET" in err and "Traceback" not in err
    data = strict_json(out.read_text())  # Infinity before
    assert data["details"]["criteria_met"] is False
    assert data["report"]["step"]["settling_time_s"] is None
    assert "settled" in data["report"]["null_reasons"]["step.settling_time_s"]


# ----------------------------------------------------------------------------- exit status


def test_tune_exits_1_when_the_closed_loop_is_unstable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import robustpid.tuning.plants as plants

    for stable, expected in ((False, 1), (True, 0)):
        monkeypatch.setattr(plants, "tune_plant", lambda *a, s=stable, **k: _fake_result(s, 1.0))
        status, _, err = run_main(["tune", "altitude", "--method", "relay"])
        assert status == expected, err
        assert ("UNSTABLE" in err) == (not stable)


@pytest.mark.parametrize(("late_s", "expected"), [(500e-6, 1), (0.0, 0)])
def test_loop_check_exits_1_when_a_goal_is_not_met(
    late_s: float, expected: int, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from robustpid.realtime import RealtimeProfile
    from robustpid.realtime.check import loop_check

    def simulated(rate: float, seconds: float, **kwargs: Any) -> Any:
        clock = FakeClock(read_cost=1e-6, oversleep=late_s, strict=False)
        kwargs["profile"] = RealtimeProfile.off()  # nothing applied to this process
        return loop_check(rate, seconds, clock=clock, sleep=clock.sleep, cpu_clock=clock,
                          **kwargs)  # fmt: skip

    monkeypatch.setattr(loop_command, "loop_check", simulated)
    out = tmp_path / "c.json"
    status, stdout, err = run_main(["loop-check", "--seconds", "0.2", "--json", str(out)])
    assert ("NOT MET" in stdout) == bool(expected), stdout
    assert status == expected, err
    strict_json(out.read_text())


# ----------------------------------------------------------------------------- Ctrl-C


def test_ctrl_c_inside_the_tuning_reaches_the_entry_point_and_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("control")
    import robustpid.tuning.manual as manual

    real = manual.run_pid
    calls = [0]

    def interrupted(*args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if calls[0] == 3:  # in the middle of the guided procedure's trials
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(manual, "run_pid", interrupted)
    out, plot = tmp_path / "t.json", tmp_path / "t.png"
    argv = ["tune", "dc_motor", "--method", "manual", "--json", str(out), "--plot", str(plot)]
    status, _, err = run_main(argv)  # not swallowed: the entry point turns it into exit 130
    assert status == 130
    assert err.strip().splitlines()[-1].endswith("interrupted"), err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_write_leaves_no_file_and_no_temporary(tmp_path: Path) -> None:
    # the one atomic writer of every JSON and PNG of tune, loop-check, sim and bench
    from robustpid._files import atomic_path

    atomic: Callable[[str], contextlib.AbstractContextManager[str]] = atomic_path
    target = tmp_path / "out.json"
    with pytest.raises(KeyboardInterrupt), atomic(str(target)) as tmp:
        Path(tmp).write_text('{"half": ')
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    # an existing file stays whole until the new one is complete, then is replaced
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic(str(target)) as tmp:
        Path(tmp).write_text("new, half")
        raise KeyboardInterrupt
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]
    with atomic(str(target)) as tmp:
        Path(tmp).write_text("new")
    assert target.read_text() == "new" and list(tmp_path.iterdir()) == [target]
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0o600


@pytest.mark.parametrize(
    ("args", "expected", "name"),
    [(("SIGTERM",), 143, "SIGTERM"), (("SIGINT",), 130, "SIGINT"), ((), 130, "SIGINT")],
)
def test_loop_check_exits_128_plus_the_signal_that_ended_it(
    args: tuple[str, ...],
    expected: int,
    name: str,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
) -> None:
    def stopped(*a: object, **k: object) -> Any:
        raise KeyboardInterrupt(*args)  # as loop_check does, naming the signal

    monkeypatch.setattr(loop_command, "loop_check", stopped)
    out = tmp_path / "c.json"
    status, _, err = run_main(["loop-check", "--json", str(out)])
    assert status == expected
    assert err.strip().splitlines()[-1] == f"robustpid loop-check: interrupted ({name})"
    assert not out.exists()
