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


def test_a_non_finite_time_keeps_the_previous_log_time(tmp_path: Path) -> None:
    base = (0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, False, "", 0)
    with McapWriter(tmp_path / "a.mcap") as w:
        for t in (0.5, NAN, -1.0, 0.75):
            w.write("x", (t, *base))
    ticks, _, _ = read_mcap(tmp_path / "a.mcap")
    assert [r["_ns"] for r in ticks["/robustpid/x"]] == [500_000_000] * 3 + [750_000_000]
    assert [r["t_s"] for r in ticks["/robustpid/x"]] == [0.5, None, -1.0, 0.75]
