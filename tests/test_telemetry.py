"""Telemetry out: the recorder, the MCAP and CSV writers, and the simulator's and runner's hooks.

The files are read back with the ``mcap`` package's own readers and the standard ``csv``
module, never with robustpid's code, so a test fails when a file would not open elsewhere.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest

from robustpid import PID, Cascade, Level
from robustpid.telemetry import (
    CSV_HEADER,
    LOOP_TOPIC_PREFIX,
    SCHEMA_NAME,
    TICK_FIELDS,
    CsvWriter,
    McapWriter,
    Recorder,
    tick_json_schema,
)

mcap_reader = pytest.importorskip("mcap.reader")
from mcap.exceptions import McapError  # noqa: E402
from mcap.stream_reader import StreamReader  # noqa: E402

NAN = math.nan


# ----------------------------------------------------------------------------- reading back


def read_mcap(path: Path) -> tuple[dict[str, list[dict[str, Any]]], dict[str, Any], list[Any]]:
    """(ticks by topic, metadata by name, schemas) of a complete file, with the seeking reader."""
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        ticks: dict[str, list[dict[str, Any]]] = {}
        schemas = []
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema is not None
            schemas.append(schema)
            tick = json.loads(message.data)
            assert message.log_time == message.publish_time
            ticks.setdefault(channel.topic, []).append(tick)
            tick["_ns"] = message.log_time
            tick["_encoding"] = (channel.message_encoding, schema.encoding)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    return ticks, meta, schemas


def read_truncated_mcap(path: Path) -> tuple[list[Any], list[dict[str, Any]]]:
    """(schemas, ticks) of every record before a torn end, read in file order."""
    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    ticks = []
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                kind = type(record).__name__
                if kind == "Schema":
                    schemas[record.id] = record
                elif kind == "Channel":
                    channels[record.id] = record
                elif kind == "Message":
                    channel = channels[record.channel_id]
                    assert channel.schema_id in schemas
                    ticks.append(json.loads(record.data))
        except (McapError, EOFError, ValueError, struct_error()):
            pass  # the torn end
    return list(schemas.values()), ticks


def struct_error() -> type[Exception]:
    import struct

    return struct.error


def read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """(the comment lines, the rows as dicts) of a CSV telemetry file."""
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    comments = [ln.rstrip("\n") for ln in lines if ln.startswith("#")]
    body = "".join(ln for ln in lines if not ln.startswith("#"))
    rows = list(csv.DictReader(io.StringIO(body)))
    return comments, rows


def run_pid(rec: Recorder, n: int = 200, *, bad_at: int | None = None) -> PID:
    pid = PID(2.0, 1.0, 0.01, output_limits=(-1.0, 1.0))
    loop = rec.loop("speed", pid)
    for k in range(n):
        m = NAN if k == bad_at else 0.1 * math.sin(k / 10)
        pid.update(0.5, m, 0.001)
        loop.record(k * 0.001, 0.5, m, 0.001)
    return pid


# ----------------------------------------------------------------------------- round trips


def test_mcap_round_trip_has_every_tick_schema_and_config(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with Recorder(path, config={"rig": "bench", "kp": 2.0}) as rec:
        run_pid(rec, 300, bad_at=100)
    ticks, meta, schemas = read_mcap(path)
    assert list(ticks) == [LOOP_TOPIC_PREFIX + "speed"]
    rows = ticks["/robustpid/speed"]
    assert len(rows) == 300
    assert [r["t_s"] for r in rows] == pytest.approx([k * 0.001 for k in range(300)])
    assert [r["_ns"] for r in rows] == [round(k * 0.001 * 1e9) for k in range(300)]
    assert all(list(r)[: len(TICK_FIELDS)] == list(TICK_FIELDS) for r in rows)
    assert rows[0]["_encoding"] == ("json", "jsonschema")
    # the schema: named, JSON Schema of the fields
    assert {s.name for s in schemas} == {SCHEMA_NAME}
    schema = json.loads(schemas[0].data)
    assert schema == tick_json_schema()
    assert list(schema["properties"]) == list(TICK_FIELDS)
    # the bad sample: null, its fault named once, the count kept
    assert rows[100]["measurement"] is None
    assert rows[100]["fault"] == "non-finite setpoint or measurement"
    assert rows[100]["fault_count"] == 1
    assert rows[101]["fault"] == "" and rows[101]["fault_count"] == 1
    assert rows[99]["fault"] == "" and rows[99]["fault_count"] == 0
    # the terms add up to the command where nothing limits it
    free = [r for r in rows if not r["saturated"]]
    assert free
    for r in free:
        assert r["p"] + r["i"] + r["d"] + r["ff"] == pytest.approx(r["command"], abs=1e-12)
    config = json.loads(meta["robustpid"]["config"])
    assert config["rig"] == "bench"
    assert config["loops"]["speed"]["kp"] == 2.0
    assert config["loops"]["speed"]["output_limits"] == [-1.0, 1.0]
    assert meta["robustpid"]["version"]
    assert meta["robustpid.recorder"]["dropped"] == "0"


def test_csv_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    with Recorder(path, config={"rig": "bench"}) as rec:
        pid = run_pid(rec, 300, bad_at=100)
    comments, rows = read_csv(path)
    assert comments[0].startswith("# robustpid telemetry ")
    assert comments[1].startswith("# config: ")
    config = json.loads(comments[1][len("# config: ") :])
    assert config["rig"] == "bench" and config["loops"]["speed"]["ki"] == 1.0
    header = path.read_text().splitlines()[2]
    assert header == ",".join(CSV_HEADER)
    assert len(rows) == 300
    assert {r["loop"] for r in rows} == {"speed"}
    assert float(rows[299]["t_s"]) == pytest.approx(0.299)
    assert float(rows[299]["command"]) == pid.last_output
    assert rows[100]["measurement"] == ""
    assert rows[100]["fault"] == "non-finite setpoint or measurement"
    assert {r["saturated"] for r in rows} <= {"0", "1"}
    assert {r["slew_limited"] for r in rows} == {"0"}


def test_non_finite_values_are_null_and_empty(tmp_path: Path) -> None:
    tick = (0.0, 0.001, math.inf, NAN, 1.0, -math.inf, 0.0, 0.0, 1.0, True, False, "", 0)
    with McapWriter(tmp_path / "a.mcap") as w:
        w.write("x", tick)
    with CsvWriter(tmp_path / "a.csv") as c:
        c.write("x", tick)
    ticks, _, _ = read_mcap(tmp_path / "a.mcap")
    row = ticks["/robustpid/x"][0]
    assert row["setpoint"] is None and row["measurement"] is None and row["i"] is None
    assert row["p"] == 1.0 and row["saturated"] is True
    raw = (tmp_path / "a.mcap").read_bytes()
    assert b"NaN" not in raw and b"Infinity" not in raw
    _, rows = read_csv(tmp_path / "a.csv")
    assert rows[0]["setpoint"] == rows[0]["measurement"] == rows[0]["i"] == ""
    assert rows[0]["saturated"] == "1"


def test_numpy_numbers_are_written_as_plain_numbers(tmp_path: Path) -> None:
    np = pytest.importorskip("numpy")
    tick = (np.float64(0.5), 0.001, np.float32(1.5), 2, 1.0, 0.0, 0.0, 0.0, 1.0)
    flags = (np.bool_(True), False, "", np.int64(2))
    with McapWriter(tmp_path / "n.mcap") as w:
        w.write("x", (*tick, *flags))
    with CsvWriter(tmp_path / "n.csv") as c:
        c.write("x", (*tick, *flags))
    ticks, _, _ = read_mcap(tmp_path / "n.mcap")
    row = ticks["/robustpid/x"][0]
    assert (row["t_s"], row["setpoint"], row["measurement"]) == (0.5, 1.5, 2.0)
    assert row["saturated"] is True and row["fault_count"] == 2
    _, rows = read_csv(tmp_path / "n.csv")
    assert (rows[0]["t_s"], rows[0]["setpoint"], rows[0]["saturated"]) == ("0.5", "1.5", "1")


def test_a_recorder_left_open_is_finished_at_exit(tmp_path: Path) -> None:
    path = tmp_path / "open.mcap"
    code = textwrap.dedent(
        f"""
        from robustpid import PID
        from robustpid.telemetry import Recorder
        rec = Recorder({str(path)!r})
        pid = PID(1.0)
        loop = rec.loop("x", pid)
        for k in range(50):
            pid.update(1.0, 0.0, 0.001)
            loop.record(k * 0.001, 1.0, 0.0, 0.001)
        """
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=60)
    ticks, meta, _ = read_mcap(path)  # the seeking reader: the file has its summary
    assert len(ticks["/robustpid/x"]) == 50
    assert meta["robustpid.recorder"]["written"] == "50"


def test_a_non_finite_time_keeps_the_previous_log_time(tmp_path: Path) -> None:
    base = (0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, False, "", 0)
    with McapWriter(tmp_path / "a.mcap") as w:
        for t in (0.5, NAN, -1.0, 0.75):
            w.write("x", (t, *base))
    ticks, _, _ = read_mcap(tmp_path / "a.mcap")
    assert [r["_ns"] for r in ticks["/robustpid/x"]] == [500_000_000] * 3 + [750_000_000]
    assert [r["t_s"] for r in ticks["/robustpid/x"]] == [0.5, None, -1.0, 0.75]


# ----------------------------------------------------------------------------- cascades


def test_a_cascade_records_each_level_at_its_rate_with_its_summed_dt(tmp_path: Path) -> None:
    angle = Level("angle", PID(4.0, output_limits=(-2.0, 2.0)), 250.0)
    rate = Level("rate", PID(0.3, 2.0, output_limits=(-1.0, 1.0)), 1000.0)
    cascade = Cascade([angle, rate])
    path = tmp_path / "c.mcap"
    with Recorder(path) as rec:
        for k in range(40):
            dt = 0.001 if k != 10 else NAN  # a refused tick: no level runs, nothing recorded
            cascade.update(0.1, [0.01 * k, 0.0], dt=dt)
            rec.record_cascade(k * 0.001, cascade, dt, prefix="att")
    ticks, meta, _ = read_mcap(path)
    assert set(ticks) == {"/robustpid/att.angle", "/robustpid/att.rate"}
    outer, inner = ticks["/robustpid/att.angle"], ticks["/robustpid/att.rate"]
    assert len(inner) == 39 == rate.ticks
    assert len(outer) == angle.ticks == 10
    assert [r["dt_s"] for r in inner] == [0.001] * 39
    # the outer level's dt: four fast ticks (the first one the fast tick itself), as the
    # cascade summed them for its PID
    assert outer[0]["dt_s"] == pytest.approx(0.001)
    assert [r["dt_s"] for r in outer[1:]] == pytest.approx([0.004] * 9)
    assert outer[-1]["command"] == angle.output
    assert inner[-1]["setpoint"] == rate.setpoint
    config = json.loads(meta["robustpid"]["config"])
    assert set(config["loops"]) == {"att.angle", "att.rate"}


# ----------------------------------------------------------------------------- the buffer


class BlockingCsv(CsvWriter):
    """A CSV writer whose first write blocks until released: a writer that falls behind."""

    def __init__(self, path: Path) -> None:
        import threading

        self.entered = threading.Event()
        self.release = threading.Event()
        super().__init__(path)

    def _write(self, loop: str, tick: tuple[Any, ...]) -> None:
        if not self.entered.is_set():
            self.entered.set()
            assert self.release.wait(10.0)
        super()._write(loop, tick)


def test_the_buffer_is_bounded_and_drops_the_oldest_with_a_count(tmp_path: Path) -> None:
    writer = BlockingCsv(tmp_path / "b.csv")
    rec = Recorder(writer, capacity=100)
    pid = PID(1.0)
    loop = rec.loop("x", pid)
    pid.update(0.0, 0.0, 0.001)
    loop.record(0.0, 0.0, 0.0, 0.001)
    assert writer.entered.wait(10.0)  # the thread is stuck in its first write
    for k in range(1, 1001):
        pid.update(0.0, 0.0, 0.001)
        loop.record(k * 0.001, 0.0, 0.0, 0.001)
        assert rec.pending <= 100
    assert rec.recorded == 1001
    writer.release.set()
    rec.close()
    assert rec.written == 101
    assert rec.dropped == 900
    _, rows = read_csv(tmp_path / "b.csv")
    times = [float(r["t_s"]) for r in rows]
    # the first tick was being written; then the newest 100 were kept, the oldest dropped
    assert times == pytest.approx([0.0] + [k * 0.001 for k in range(901, 1001)])


class FailingCsv(CsvWriter):
    """A CSV writer whose disk fills after ``ok`` ticks."""

    def __init__(self, path: Path, ok: int) -> None:
        self.ok = ok
        super().__init__(path)

    def _write(self, loop: str, tick: tuple[Any, ...]) -> None:
        if self.ok <= 0:
            raise OSError(28, "No space left on device")
        self.ok -= 1
        super()._write(loop, tick)


def test_a_failing_writer_never_reaches_the_tick_and_close_says_so(tmp_path: Path) -> None:
    rec = Recorder(FailingCsv(tmp_path / "f.csv", ok=30))
    pid = run_pid(rec, 100)
    assert rec.flush(5.0) is False  # the error is known by now
    loop = rec.loop("speed", pid)
    for k in range(100):  # recording goes on, the ticks are counted as dropped
        loop.record(1.0 + k * 0.001, 0.5, 0.0, 0.001)
    with pytest.raises(OSError, match="No space left on device"):
        rec.close()
    assert rec.written == 30 and rec.dropped == 170
    _, rows = read_csv(tmp_path / "f.csv")
    assert len(rows) == 30


def test_close_returns_while_another_thread_still_records(tmp_path: Path) -> None:
    import threading

    rec = Recorder(tmp_path / "busy.mcap", capacity=50)
    pid = PID(1.0)
    loop = rec.loop("x", pid)
    stop = threading.Event()

    def busy() -> None:
        k = 0
        while not stop.is_set():
            loop.record(k * 0.001, 0.0, 0.0, 0.001)
            k += 1

    worker = threading.Thread(target=busy)
    worker.start()
    try:
        time.sleep(0.1)
        closer = threading.Thread(target=rec.close)
        closer.start()
        closer.join(20.0)
        assert not closer.is_alive()  # the writer's thread does not chase the producer
    finally:
        stop.set()
        worker.join()
    ticks, _, _ = read_mcap(tmp_path / "busy.mcap")
    assert len(ticks["/robustpid/x"]) == rec.written > 0


def test_when_full_wait_loses_nothing_from_a_producer_faster_than_the_writer(
    tmp_path: Path,
) -> None:
    with Recorder(tmp_path / "w.csv", capacity=64, when_full="wait") as rec:
        pid = run_pid(rec, 3000)  # a tight loop: far faster than the writer
    assert (rec.recorded, rec.written, rec.dropped) == (3000, 3000, 0)
    _, rows = read_csv(tmp_path / "w.csv")
    assert [float(r["t_s"]) for r in rows] == pytest.approx([k * 0.001 for k in range(3000)])
    assert float(rows[-1]["command"]) == pid.last_output
    with pytest.raises(ValueError, match="when_full"):
        Recorder(tmp_path / "x.csv", when_full="block")


def test_close_flushes_and_is_idempotent_and_a_context_manager(tmp_path: Path) -> None:
    path = tmp_path / "c.csv"
    rec = Recorder(path, flush_s=3600.0)
    with rec:
        run_pid(rec, 50)
        assert rec.flush()
        _, rows = read_csv(path)
        assert len(rows) == 50  # flushed while the recorder is open
        run_pid_more = rec.loop("speed", rec._loops["speed"].pid)
        run_pid_more.record(1.0, 0.0, 0.0, 0.001)
    assert rec.closed
    rec.close()
    _, rows = read_csv(path)
    assert len(rows) == 51


# ----------------------------------------------------------------------------- bad arguments


def test_bad_arguments_raise_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="writer must be"):
        Recorder(123)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="suffix"):
        Recorder(tmp_path / "x.txt")
    with pytest.raises(ValueError, match="capacity"):
        Recorder(tmp_path / "x.csv", capacity=0)
    with pytest.raises(TypeError, match="capacity"):
        Recorder(tmp_path / "x.csv", capacity=1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="flush_s"):
        Recorder(tmp_path / "x.csv", flush_s=0.0)
    with pytest.raises(ValueError, match="flush_s"):
        Recorder(tmp_path / "x.csv", flush_s=math.nan)
    with pytest.raises(TypeError, match="config"):
        Recorder(tmp_path / "x.csv", config={"f": object()})
    with pytest.raises(TypeError, match="config"):
        Recorder(tmp_path / "x.csv", config=[1, 2])  # type: ignore[arg-type]
    with CsvWriter(tmp_path / "y.csv") as given, pytest.raises(ValueError, match="to the writer"):
        Recorder(given, config={"a": 1})
    with pytest.raises(ValueError, match="is closed"):
        Recorder(given)
    with pytest.raises(ValueError, match=r"writes a \.mcap file"):
        McapWriter(tmp_path / "x.csv")
    with pytest.raises(ValueError, match=r"writes a \.csv file"):
        CsvWriter(tmp_path / "x.mcap")
    with pytest.raises(ValueError, match="folder"):
        (tmp_path / "d.csv").mkdir()
        CsvWriter(tmp_path / "d.csv")
    with pytest.raises(TypeError, match="path"):
        CsvWriter(None)  # type: ignore[arg-type]
    with pytest.raises(FileNotFoundError):
        CsvWriter(tmp_path / "missing" / "x.csv")
    with pytest.raises(TypeError, match="chunk_bytes"):
        McapWriter(tmp_path / "z.mcap", chunk_bytes=1e6)  # type: ignore[arg-type]
    with Recorder(tmp_path / "ok.csv") as rec:
        with pytest.raises(ValueError, match="loop name"):
            rec.loop("a b", PID(1.0))
        with pytest.raises(ValueError, match="loop name"):
            rec.loop("", PID(1.0))
        with pytest.raises(TypeError, match="loop name"):
            rec.loop(3, PID(1.0))  # type: ignore[arg-type]
        with pytest.raises(TypeError, match="pid must be"):
            rec.loop("x", "pid")  # type: ignore[arg-type]
        rec.loop("x", PID(1.0))
        with pytest.raises(ValueError, match="another PID"):
            rec.record("x", 0.0, PID(1.0), 0.0, 0.0, 0.001)
        with pytest.raises(TypeError, match="cascade must be"):
            rec.cascade(PID(1.0))  # type: ignore[arg-type]
    with CsvWriter(tmp_path / "w.csv") as w:
        with pytest.raises(ValueError, match="13 values"):
            w.write("x", (0.0, 1.0))
        with pytest.raises(ValueError, match="loop name"):
            w.write("a/b", (0.0,) * 9 + (False, False, "", 0))
    with pytest.raises(ValueError, match="closed"):
        w.write("x", (0.0,) * 9 + (False, False, "", 0))


def test_values_that_are_not_numbers_become_null_without_stopping_the_writer(
    tmp_path: Path,
) -> None:
    path = tmp_path / "n.mcap"
    with Recorder(path) as rec:
        pid = PID(1.0)
        loop = rec.loop("x", pid)
        pid.update(0.0, 0.0, 0.001)
        loop.record("soon", None, "a", 0.001)  # type: ignore[arg-type]
        loop.record(0.002, 1.0, 2.0, 0.001)
    assert rec.error is None
    ticks, _, _ = read_mcap(path)
    rows = ticks["/robustpid/x"]
    assert [r["t_s"] for r in rows] == [None, 0.002]
    assert rows[0]["setpoint"] is None and rows[1]["measurement"] == 2.0


# ----------------------------------------------------------------------------- SIGKILL

CHILD = """
import sys, time
from robustpid import PID
from robustpid.telemetry import Recorder

path = sys.argv[1]
pid = PID(2.0, 1.0, 0.01, output_limits=(-1.0, 1.0))
rec = Recorder(path, config={{"rig": "child"}}, flush_s=0.05)
loop = rec.loop("rate", pid)
period = 0.001
t0 = time.perf_counter()
k = 0
told = False
while True:
    deadline = t0 + k * period
    while time.perf_counter() < deadline:
        time.sleep(max(0.0, min(deadline - time.perf_counter(), 0.0005)))
    m = 0.001 * k
    pid.update(1.0, m, period)
    loop.record(k * period, 1.0, m, period)
    k += 1
    if not told and k == {ticks}:
        assert rec.flush(5.0)   # every tick so far is in the file ...
        print(k, flush=True)    # ... and the parent kills the process a moment later
        told = True
"""


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".mcap", ".csv"])
def test_a_killed_recording_is_readable_up_to_its_last_flush(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"killed{suffix}"
    child = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(CHILD.format(ticks=300)), str(path)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    try:
        assert child.stdout is not None
        flushed = int(child.stdout.readline())
        time.sleep(0.3)  # more ticks, more flushes, then the kill lands anywhere
        child.send_signal(signal.SIGKILL)
        child.wait(10.0)
    finally:
        child.kill()
        child.wait(10.0)
        if child.stdout is not None:
            child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    assert flushed == 300
    if suffix == ".mcap":
        with open(path, "rb") as f, pytest.raises(Exception):  # noqa: B017 - no summary
            list(mcap_reader.make_reader(f).iter_messages())
        schemas, ticks = read_truncated_mcap(path)
        assert [s.name for s in schemas] == [SCHEMA_NAME]
        assert json.loads(schemas[0].data)["properties"].keys() == set(TICK_FIELDS)
        times = [t["t_s"] for t in ticks]
        fields = list(ticks[0])
        assert fields == list(TICK_FIELDS)
    else:
        comments, rows = read_csv(path)
        assert json.loads(comments[1][len("# config: ") :])["rig"] == "child"
        text = path.read_text()
        complete = text[: text.rfind("\n") + 1]
        _, rows = read_csv_text(complete)
        times = [float(r["t_s"]) for r in rows]
    assert len(times) >= flushed
    assert times == pytest.approx([k * 0.001 for k in range(len(times))])


def read_csv_text(text: str) -> tuple[list[str], list[dict[str, str]]]:
    lines = text.splitlines(keepends=True)
    comments = [ln.rstrip("\n") for ln in lines if ln.startswith("#")]
    body = "".join(ln for ln in lines if not ln.startswith("#"))
    return comments, list(csv.DictReader(io.StringIO(body)))


# ----------------------------------------------------------------------------- the hooks


def test_the_simulator_records_its_pid_loop_at_the_controller_rate(tmp_path: Path) -> None:
    from robustpid.sim import default_simulator

    sim, x0 = default_simulator("altitude", seed=3)
    plain = sim.run(0.5, x0)
    path = tmp_path / "sim.mcap"
    with Recorder(path) as rec:
        recorded = sim.run(0.5, x0, recorder=rec)
    # the run is the same with telemetry
    assert plain.signals.keys() == recorded.signals.keys()
    for key in plain.signals:
        assert (plain.signals[key] == recorded.signals[key]).all(), key
    (loop,) = sim.controllers
    ticks, meta, _ = read_mcap(path)
    rows = ticks[f"/robustpid/{loop.name}"]
    every = round(sim.physics_hz / loop.rate_hz)
    n = 0.5 * loop.rate_hz + 1
    assert len(rows) == n
    assert [r["t_s"] for r in rows] == pytest.approx([k / loop.rate_hz for k in range(len(rows))])
    assert [r["dt_s"] for r in rows] == pytest.approx([every / sim.physics_hz] * len(rows))
    # the simulator's own record at its controller rate is the same ticks
    step = round(recorded.signals[f"{loop.name}.setpoint"].size / len(rows))
    for field, signal_name in (("setpoint", "setpoint"), ("measurement", "measurement")):
        sig = recorded.signals[f"{loop.name}.{signal_name}"][::step]
        assert [r[field] for r in rows] == pytest.approx(list(sig))
    assert [r["command"] for r in rows] == pytest.approx(
        list(recorded.signals[f"{loop.name}.command"][::step])
    )
    assert json.loads(meta["robustpid"]["config"])["loops"][loop.name]["kp"] == loop.pid.kp


def test_the_simulator_records_each_level_of_a_cascade_loop(tmp_path: Path) -> None:
    from robustpid.sim import CascadeLoop, default_simulator

    sim, x0 = default_simulator("cartpole")
    (loop,) = sim.controllers
    assert isinstance(loop, CascadeLoop)
    path = tmp_path / "cart.csv"
    with Recorder(path) as rec:
        sim.run(0.2, x0, recorder=rec)
    _, rows = read_csv(path)
    by_loop: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        by_loop.setdefault(r["loop"], []).append(r)
    levels = loop.cascade.levels
    assert set(by_loop) == {f"{loop.name}.{lv.name}" for lv in levels}
    for lv in levels:
        got = by_loop[f"{loop.name}.{lv.name}"]
        assert len(got) == lv.ticks == round(0.2 * lv.rate_hz) + 1
        dts = [float(r["dt_s"]) for r in got[1:]]
        assert dts == pytest.approx([1.0 / lv.rate_hz] * len(dts))


def test_the_simulator_refuses_a_recorder_that_is_not_one(tmp_path: Path) -> None:
    from robustpid.sim import default_simulator

    sim, x0 = default_simulator("dc_motor")
    with pytest.raises(TypeError, match="recorder must be"):
        sim.run(0.01, x0, recorder="run.mcap")  # type: ignore[arg-type]
    rec = Recorder(tmp_path / "r.csv")
    rec.close()
    with pytest.raises(ValueError, match="closed"):
        sim.run(0.01, x0, recorder=rec)


def test_the_loop_runner_records_with_the_measured_dt(tmp_path: Path) -> None:
    from helpers import FakeClock, fake_runner

    clock = FakeClock()
    inner = PID(1.0, 0.5, output_limits=(-1.0, 1.0))
    outer = PID(2.0, output_limits=(-3.0, 3.0))
    given: dict[str, list[float]] = {"inner": [], "outer": []}
    state = {"sp": 0.0}

    def outer_step(dt: float) -> None:
        given["outer"].append(dt)
        state["sp"] = outer.update(1.0, 0.2, dt)
        runner.record("outer", outer, 1.0, 0.2)

    def step(dt: float) -> None:
        given["inner"].append(dt)
        inner.update(state["sp"], 0.1, dt)
        runner.record("inner", inner, state["sp"], 0.1)
        clock.advance(0.0002 if len(given["inner"]) % 7 else 0.0015)  # an overrun now and then

    path = tmp_path / "rt.mcap"
    with Recorder(path) as rec:
        runner = fake_runner(clock, step, substeps=[(outer_step, 4)], recorder=rec)
        assert runner.recorder is rec
        runner.run(0.1)
    ticks, _, _ = read_mcap(path)
    for name in ("inner", "outer"):
        rows = ticks[f"/robustpid/{name}"]
        assert [r["dt_s"] for r in rows] == given[name]
        assert rows[0]["t_s"] == 0.0
        times = [r["t_s"] for r in rows]
        assert times == sorted(times)
    wakes = list(runner.log.wake_s())
    inner_t = [r["t_s"] for r in ticks["/robustpid/inner"]]
    assert inner_t == pytest.approx([w - wakes[0] for w in wakes])


def test_the_loop_runner_without_a_recorder_refuses_record() -> None:
    from helpers import FakeClock, fake_runner
    from robustpid.realtime import LoopRunner

    with pytest.raises(TypeError, match="recorder must be"):
        LoopRunner(100.0, lambda dt: None, recorder="x.csv")  # type: ignore[arg-type]
    runner = fake_runner(FakeClock(), lambda dt: None)
    assert runner.recorder is None
    with pytest.raises(RuntimeError, match="recorder"):
        runner.record("x", PID(1.0), 0.0, 0.0)


# ----------------------------------------------------------------------------- the command line


def test_sim_record_writes_the_format_of_the_suffix(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from robustpid.cli import main

    mcap_path, csv_path = tmp_path / "motor.mcap", tmp_path / "motor.csv"
    assert main(["sim", "dc_motor", "--seconds", "0.2", "--record", str(mcap_path)]) == 0
    assert main(["sim", "dc_motor", "--seconds", "0.2", "--record", str(csv_path)]) == 0
    ticks, meta, _ = read_mcap(mcap_path)
    (topic,) = ticks
    config = json.loads(meta["robustpid"]["config"])
    assert config["plant"] == "dc_motor" and config["rig"]["physics_hz"] > 0
    loop = topic[len(LOOP_TOPIC_PREFIX) :]
    assert loop in config["loops"]
    _, rows = read_csv(csv_path)
    assert [float(r["command"]) for r in rows] == [t["command"] for t in ticks[topic]]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["motor.csv", "motor.mcap"]
    capsys.readouterr()
    # a setup without a PID loop, a suffix that names no format: one line, status 2, no file
    assert main(["sim", "quadrotor", "--seconds", "0.2", "--record", str(tmp_path / "q.mcap")]) == 2
    assert main(["sim", "dc_motor", "--record", str(tmp_path / "m.txt")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "PIDLoop" in err[0] and ".mcap or .csv" in err[1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["motor.csv", "motor.mcap"]
