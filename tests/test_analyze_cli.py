"""``robustpid analyze LOG`` and ``robustpid tune --log``: the command lines, on logs the tests
write and on the real PX4 logs of ``../shared`` (skipped without them).
"""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pyulog")
pytest.importorskip("mcap")
pytest.importorskip("scipy")

import logfiles
from helpers import strict_json
from robustpid.cli import main
from test_logs import shared_log

TAU_S = 0.05  # the simulated loop's time constant (logfiles.simulated_loop)


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    status = main(argv)
    out, err = capsys.readouterr()
    return status, out, err


def one_line_error(status: int, err: str, *words: str) -> None:
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in lines[0], (word, err)


# ---------------------------------------------------------------------- the simulated logs


def test_our_mcap_gives_the_step_response_json_and_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = logfiles.write_our_mcap(tmp_path / "run.mcap", seconds=30.0)
    out_json, out_png = tmp_path / "a.json", tmp_path / "a.png"
    status, out, err = run(
        ["analyze", str(log), "--json", str(out_json), "--plot", str(out_png)], capsys
    )
    assert status == 0, err
    report = strict_json(out_json.read_text())
    assert report["format"] == "mcap" and list(report["axes"]) == ["roll_rate"]
    roll = report["axes"]["roll_rate"]
    assert roll["excited"] is True, roll["reason"]
    assert roll["rise_time_s"] == pytest.approx(logfiles.true_rise_time(TAU_S), rel=0.15)
    assert roll["overshoot_pct"] is not None or roll["overshoot_pct_reason"]
    sr = roll["step_response"]
    assert len(sr["t_s"]) == len(sr["y"]) == len(sr["spread"]) > 10
    # the estimate follows the true response 1 - exp(-t / tau) (one sample of delay)
    t = np.asarray(sr["t_s"])
    truth = np.where(t >= 2e-3, 1 - np.exp(-(t - 2e-3) / TAU_S), 0.0)
    assert np.sqrt(np.mean((np.asarray(sr["y"]) - truth) ** 2)) < 0.05
    assert roll["gains"] == {"kp": 0.15, "ki": 0.2, "kd": 0.003}
    assert roll["gaps"]["setpoint"]["count"] == 0
    assert "roll_rate: step response" in out
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("unit", ["s", "us"])
def test_a_csv_from_another_tool_with_its_columns_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], unit: str
) -> None:
    t, sp, y, _ = logfiles.simulated_loop(seconds=30.0)
    scale, name = (1.0, "time_s") if unit == "s" else (1e6, "time_us")
    rows = [f"{name},sp,meas"] + [
        f"{x * scale!r},{a!r},{b!r}"
        for x, a, b in zip(t.tolist(), sp.tolist(), y.tolist(), strict=True)
    ]
    log = tmp_path / "other.csv"
    log.write_text("\n".join(rows) + "\n")
    out_json = tmp_path / "o.json"
    argv = ["analyze", str(log), "--time", name, "--setpoint", "sp", "--measurement", "meas"]
    status, _, err = run([*argv, "--json", str(out_json)], capsys)
    assert status == 0, err
    report = strict_json(out_json.read_text())
    assert report["format"] == "csv"
    loop = report["axes"]["loop"]
    assert loop["excited"] is True
    assert loop["rise_time_s"] == pytest.approx(logfiles.true_rise_time(TAU_S), rel=0.15)
    assert loop["rate_hz"] == pytest.approx(500.0, rel=1e-6)


def test_one_loop_of_our_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = logfiles.write_our_csv(tmp_path / "run.csv", seconds=20.0)
    out_json = tmp_path / "c.json"
    status, _out, err = run(
        ["analyze", str(log), "--axis", "pitch_rate", "--json", str(out_json)], capsys
    )
    assert status == 0, err
    report = strict_json(out_json.read_text())
    assert list(report["axes"]) == ["pitch_rate"] and report["axes"]["pitch_rate"]["excited"]
    status, _, err = run(["analyze", str(log), "--axis", "yaw_rate"], capsys)
    one_line_error(status, err, "no loop 'yaw_rate'", "pitch_rate, roll_rate")


def test_a_bench_ulog_gives_no_step_response_and_says_why(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = logfiles.px4_log(tmp_path / "bench.ulg", armed=False, motors_us=900)
    out_json = tmp_path / "b.json"
    status, out, err = run(["analyze", str(log), "--json", str(out_json)], capsys)
    assert status == 0, err
    report = strict_json(out_json.read_text())
    assert list(report["axes"]) == ["roll", "pitch", "yaw"]
    for axis in report["axes"].values():
        assert axis["excited"] is False and axis["step_response"] is None
        assert "never armed" in axis["reason"] and "900" in axis["reason"]
        for key in ("rise_time_s", "overshoot_pct", "settling_time_s"):
            assert axis[key] is None and axis[f"{key}_reason"] == axis["reason"]
        assert axis["flying"] is False and axis["evidence"]["flight"]["armed_share"] == 0.0
    assert out.count("never armed") == 3


# ---------------------------------------------------------------------------- bad input


def test_bad_files_are_one_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = logfiles.px4_log(tmp_path / "f.ulg", armed=True, motors_us=1500)
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(good.read_bytes()[:40])
    one_line_error(*run(["analyze", str(cut)], capsys)[::2], "cut.ulg")
    junk = tmp_path / "junk.bin"
    junk.write_bytes(bytes(range(256)) * 8)
    one_line_error(*run(["analyze", str(junk)], capsys)[::2], "unknown log format")
    one_line_error(*run(["analyze", str(tmp_path / "none.ulg")], capsys)[::2], "no such file")
    csv = tmp_path / "x.csv"
    csv.write_text("t,a,b\n0,1,2\n1,2,3\n")
    one_line_error(
        *run(["analyze", str(csv), "--setpoint", "a", "--measurement", "c"], capsys)[::2],
        "no column 'c'",
    )
    one_line_error(*run(["analyze", str(csv)], capsys)[::2], "--setpoint COL --measurement COL")
    one_line_error(*run(["analyze", str(good), "--time", "t"], capsys)[::2], "--time", "ulog")
    one_line_error(
        *run(["analyze", str(good), "--setpoint", "a", "--measurement", "b"], capsys)[::2],
        "--setpoint",
        "no signal 'a'",
    )
    one_line_error(*run(["analyze"], capsys)[::2], "name the log")
    one_line_error(*run(["analyze", str(good), "--axis", "roll-rate"], capsys)[::2], "axis")
    one_line_error(*run(["analyze", str(good), "--axis", "roll_rate"], capsys)[::2], "roll_rate")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.ulg", "f.ulg", "junk.bin", "x.csv"]


def test_any_logs_signals_named_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # another recorder's MCAP: JSON channels on an epoch clock, the loop's signals named
    import json

    from mcap.writer import Writer

    t, sp, y, _ = logfiles.simulated_loop(seconds=20.0)
    path = tmp_path / "theirs.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        schema = w.register_schema("Rate", "jsonschema", b"{}")
        cmd = w.register_channel("/cmd/rate", "json", schema)
        imu = w.register_channel("/imu", "json", schema)
        for k in range(t.size):
            ns = 1_700_000_000_000_000_000 + round(t[k] * 1e9)
            w.add_message(cmd, ns, json.dumps({"roll": sp[k]}).encode(), ns)
            w.add_message(imu, ns, json.dumps({"gyro": {"x": y[k]}}).encode(), ns)
        w.finish()
    out_json = tmp_path / "m.json"
    argv = ["analyze", str(path), "--setpoint", "cmd/rate.roll", "--measurement", "imu.gyro.x"]
    status, _, err = run([*argv, "--json", str(out_json)], capsys)
    assert status == 0, err
    loop = strict_json(out_json.read_text())["axes"]["loop"]
    assert loop["sources"] == {"setpoint": "cmd/rate.roll", "measurement": "imu.gyro.x"}
    assert loop["excited"] is True
    assert loop["rise_time_s"] == pytest.approx(logfiles.true_rise_time(TAU_S), rel=0.15)
    status, _, err = run(["analyze", str(path)], capsys)
    one_line_error(status, err, "no loop found")


def test_the_formats_of_the_command_are_the_librarys() -> None:
    from robustpid.logs import FORMATS
    from robustpid.logs.command import FORMATS as CLI_FORMATS

    assert CLI_FORMATS == FORMATS


# ------------------------------------------------------------------- the real PX4 logs


@pytest.mark.slow  # about 5 s: 17,000 gyro samples read, analysed and plotted
def test_analyze_the_bench_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_json, out_png = tmp_path / "s.json", tmp_path / "s.png"
    argv = ["analyze", str(shared_log("sample.ulg")), "--json", str(out_json)]
    status, out, err = run([*argv, "--plot", str(out_png)], capsys)
    assert status == 0, err
    report = strict_json(out_json.read_text())
    for name, axis in report["axes"].items():
        assert axis["excited"] is False and axis["step_response"] is None, name
        assert "never armed" in axis["reason"] and "900 to 900 us" in axis["reason"]
        assert "setpoint" in axis["evidence"]["estimate"] or axis["evidence"]["estimate"]
    assert out_png.stat().st_size > 10_000
    # the guide quotes the roll line as printed
    guide = (Path(__file__).resolve().parents[1] / "docs" / "guides" / "logs.md").read_text()
    blocks = [b.split("```", 1)[0] for b in guide.split("```text\n")[1:]]
    (quoted,) = [b for b in blocks if b.startswith("roll: ")]
    (printed,) = [line for line in out.splitlines() if line.startswith("roll: ")]
    assert " ".join(quoted.split()) == printed


def test_analyze_the_short_flight(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_json = tmp_path / "e.json"
    argv = ["analyze", str(shared_log("sample_px4_events.ulg")), "--json", str(out_json)]
    status, _out, err = run(argv, capsys)
    assert status == 0, err
    report = strict_json(out_json.read_text())
    for name, axis in report["axes"].items():
        assert axis["excited"] is False and axis["step_response"] is None, name
        assert axis["flying"] is True
        assert "armed" in axis["reason"] and "motor" in axis["reason"]  # the flight's figures
        assert axis["evidence"]["estimate"]  # the excitation's figures
    # the guide's figures: the roll rate setpoint's std 0.01 rad/s, about 3 x the gyro's noise
    roll = report["axes"]["roll"]["evidence"]["estimate"]
    assert round(roll["setpoint_std"], 2) == 0.01
    assert 2.5 < roll["setpoint_std"] / roll["noise_std"] < 3.5


# ------------------------------------------------------------------------ tune --log


class _Tuning:
    def __init__(self, refused: str | None) -> None:
        self.refused = refused

    def format(self) -> str:
        return "proposed kp=1"

    def to_dict(self) -> dict[str, Any]:
        return {"refused": self.refused, "kp": float("nan")}


@pytest.fixture
def fake_fromlog(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    calls: list[Any] = []
    module = types.ModuleType("robustpid.tuning.fromlog")

    def tune_from_log(signals: Any, *, gains: Any = None, model: str = "auto") -> _Tuning:
        calls.append((signals, gains))
        return _Tuning("the vehicle never armed" if signals.flying is False else None)

    module.tune_from_log = tune_from_log  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "robustpid.tuning.fromlog", module)
    return calls


def test_tune_log_hands_the_loop_and_the_gains_over(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fake_fromlog: list[Any]
) -> None:
    log = logfiles.px4_log(tmp_path / "f.ulg", armed=True, motors_us=1500)
    out_json = tmp_path / "t.json"
    argv = ["tune", "--log", str(log), "--axis", "pitch", "--gains", "kp=0.2,kd=0.001"]
    status, out, err = run([*argv, "--json", str(out_json)], capsys)
    assert status == 0, err
    (signals, gains), *_ = fake_fromlog
    assert signals.axis == "pitch" and gains == {"kp": 0.2, "kd": 0.001}
    assert "proposed kp=1" in out
    assert strict_json(out_json.read_text()) == {
        "refused": None,
        "kp": None,
        "kp_reason": ("not a number (NaN)"),
    }
    bench = logfiles.px4_log(tmp_path / "b.ulg", armed=False, motors_us=900)
    status, _, err = run(["tune", "--log", str(bench)], capsys)
    assert status == 1 and "refused: the vehicle never armed" in err
    assert fake_fromlog[-1][0].axis == "roll" and fake_fromlog[-1][1] is None
    # a CSV from another tool, its columns named
    t, sp, y, _ = logfiles.simulated_loop(seconds=5.0)
    csv = tmp_path / "other.csv"
    rows = zip(t.tolist(), sp.tolist(), y.tolist(), strict=True)
    csv.write_text("t_s,sp,y\n" + "".join(f"{a},{b},{c}\n" for a, b, c in rows))
    argv = ["tune", "--log", str(csv), "--setpoint", "sp", "--measurement", "y"]
    status, _, err = run(argv, capsys)
    assert status == 0, err
    assert fake_fromlog[-1][0].sources == {"setpoint": "sp", "measurement": "y"}
    status, _, err = run(["tune", "--log", str(csv)], capsys)
    one_line_error(status, err, "--setpoint COL --measurement COL")


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["tune"], ["name a plant", "--log"]),
        (["tune", "dc_motor", "--log", "x.ulg"], ["not both"]),
        (["tune", "dc_motor", "--gains", "kp=1"], ["--gains", "--log only"]),
        (["tune", "dc_motor", "--axis", "roll"], ["--axis", "--log only"]),
        (["tune", "--log", "x.ulg", "--method", "relay"], ["--method relay"]),
        (["tune", "--log", "x.ulg", "--seed", "3"], ["--seed"]),
        (["tune", "--log", "x.ulg", "--gains", "kp=-1"], ["gains", ">= 0"]),
        (["tune", "--log", "x.ulg", "--gains", "kq=1"], ["gains", "kq=1"]),
        (["tune", "--log", "x.ulg", "--gains", "kp=1,kp=2"], ["twice"]),
        (["tune", "--log", "missing.ulg"], ["no such file"]),
        (["tune", "dc_motor", "--setpoint", "sp"], ["--setpoint", "--log only"]),
    ],
)
def test_tune_log_refuses_what_does_not_apply(
    argv: list[str], words: list[str], capsys: pytest.CaptureFixture[str], fake_fromlog: list[Any]
) -> None:
    one_line_error(*run(argv, capsys)[::2], *words)
    assert fake_fromlog == []


def test_the_help_gives_the_defaults_and_exit_statuses(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(["analyze", "--help"], capsys)
    assert status == 0 and err == ""
    flat = " ".join(out.split())
    assert "(default: all)" in flat and "exit status:" in flat and "130, 143" in flat
    assert "cannot be read" in flat
    status, out, _ = run(["tune", "--help"], capsys)
    flat = " ".join(out.split())
    assert status == 0 and "--log LOG" in flat and "--log only" in flat
