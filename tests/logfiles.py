"""Logs the tests of robustpid.logs write themselves, and a stand-in for the closed-loop estimator.

- :func:`write_ulog`: a PX4 ULog file written byte by byte from its specification (header,
  formats, parameters, subscriptions, data), so that the ULog reader is tested on files whose
  content is known;
- :func:`simulated_loop`: a first-order closed loop driven by random setpoint steps, with its
  true step response known (1 - exp(-t / tau));
- :func:`write_our_mcap`, :func:`write_our_csv`: robustpid's telemetry in its file formats
  (the topics, schema name, metadata record and CSV header of :mod:`robustpid.telemetry`),
  written by hand with the ``mcap`` package and ``csv``, with a null sample in it.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np

from robustpid.telemetry import LOOP_TOPIC_PREFIX, METADATA_NAME, SCHEMA_NAME, TICK_FIELDS

ULOG_MAGIC = b"ULog\x01\x12\x35"

# ----------------------------------------------------------------------------------- ULog

_CTYPES = {"uint64_t": "Q", "float": "f", "uint8_t": "B", "int32_t": "i", "uint16_t": "H"}


def _msg(kind: bytes, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), kind[0]) + payload


def write_ulog(
    path: Path,
    topics: dict[tuple[str, int], tuple[list[tuple[str, str]], list[tuple[Any, ...]]]],
    params: dict[str, float] | None = None,
    start_us: int = 1_000_000,
) -> Path:
    """Write a ULog file: ``{(topic, multi_id): ([(ctype, field), ...], rows)}``.

    Every topic's first field must be ``("uint64_t", "timestamp")``; array fields are written
    as ``("float[3]", "xyz")`` and their row values as tuples.
    """
    out = bytearray(ULOG_MAGIC + b"\x01" + struct.pack("<Q", start_us))
    # flag bits: no incompatible flags, no appended data
    out += _msg(b"B", bytes(8) + bytes(8) + bytes(24))
    formats: dict[str, list[tuple[str, str]]] = {}
    for (name, _), (fields, _) in topics.items():
        formats[name] = fields
    for name, fields in formats.items():
        text = f"{name}:" + "".join(f"{ctype} {fname};" for ctype, fname in fields)
        out += _msg(b"F", text.encode())
    for key, value in (params or {}).items():
        is_int = isinstance(value, int) and not isinstance(value, bool)
        key_text = f"{'int32_t' if is_int else 'float'} {key}".encode()
        packed = struct.pack("<i", value) if is_int else struct.pack("<f", value)
        out += _msg(b"P", bytes([len(key_text)]) + key_text + packed)
    msg_ids = {}
    for i, (name, multi) in enumerate(topics):
        msg_ids[(name, multi)] = i
        out += _msg(b"A", struct.pack("<BH", multi, i) + name.encode())
    for key, (fields, rows) in topics.items():
        fmt = "<"
        for ctype, _ in fields:
            base, _, count = ctype.partition("[")
            n = int(count.rstrip("]")) if count else 1
            fmt += _CTYPES[base] * n
        for row in rows:
            flat: list[Any] = []
            for value in row:
                flat.extend(value if isinstance(value, tuple) else (value,))
            out += _msg(b"D", struct.pack("<H", msg_ids[key]) + struct.pack(fmt, *flat))
    path.write_bytes(bytes(out))
    return path


def _q_yaw_roll(yaw: float, roll: float) -> tuple[float, float, float, float]:
    # q_z(yaw) * q_x(roll), scalar first (Z-Y-X Euler angles: yaw, pitch 0, roll)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return (cy * cr, cy * sr, sy * sr, sy * cr)


def px4_log(
    path: Path,
    *,
    armed: bool,
    motors_us: float,
    seconds: float = 20.0,
    seed: int = 0,
) -> Path:
    """A PX4-like ULog: rate setpoint and body rates of a first-order loop, arming, motors.

    Holds a second gyro instance (``sensor_gyro`` multi 0 and 1), the array field
    ``vehicle_angular_velocity.xyz``, the rate parameters with their K gain, and
    ``vehicle_status.arming_state`` (2 armed, 1 not) and ``actuator_outputs`` at ``motors_us``.
    """
    t, sp, y, _ = simulated_loop(seconds=seconds, rate_hz=250.0, seed=seed)
    start = 1_000_000
    stamps = [start + round(x * 1e6) for x in t]
    pairs = list(zip(stamps, sp.tolist(), y.tolist(), strict=True))
    rates = [(s, a, 0.5 * a, -0.2 * a) for s, a, _ in pairs]
    gyro = [(s, (b, 0.5 * b, -0.2 * b)) for s, _, b in pairs]
    status = [(start + k * 500_000, 2 if armed else 1) for k in range(int(seconds * 2))]
    outputs = [
        (start + k * 20_000, (motors_us,) * 4 + (0.0,) * 4) for k in range(int(seconds * 50))
    ]
    raw = [(s, 0.01 * k, 0.02 * k) for k, s in enumerate(stamps[::25])]
    # attitude at 50 Hz: roll 0.1 sin(t) under a yaw that turns 1.5 times (through +-pi)
    att, att_sp = [], []
    for k in range(int(seconds * 50)):
        tk = k / 50.0
        stamp = start + round(tk * 1e6)
        yaw = 3 * math.pi * tk / seconds
        att.append((stamp, _q_yaw_roll(yaw, 0.1 * math.sin(tk))))
        att_sp.append((stamp, _q_yaw_roll(yaw, 0.1 * math.sin(tk + 0.05))))
    topics = {
        ("vehicle_rates_setpoint", 0): (
            [("uint64_t", "timestamp"), ("float", "roll"), ("float", "pitch"), ("float", "yaw")],
            rates,
        ),
        ("vehicle_angular_velocity", 0): ([("uint64_t", "timestamp"), ("float[3]", "xyz")], gyro),
        ("vehicle_status", 0): ([("uint64_t", "timestamp"), ("uint8_t", "arming_state")], status),
        ("actuator_outputs", 0): ([("uint64_t", "timestamp"), ("float[8]", "output")], outputs),
        ("sensor_gyro", 0): ([("uint64_t", "timestamp"), ("float", "x"), ("float", "y")], raw),
        ("sensor_gyro", 1): ([("uint64_t", "timestamp"), ("float", "x"), ("float", "y")], raw),
        ("vehicle_attitude", 0): ([("uint64_t", "timestamp"), ("float[4]", "q")], att),
        ("vehicle_attitude_setpoint", 0): (
            [("uint64_t", "timestamp"), ("float[4]", "q_d")],
            att_sp,
        ),
    }
    params = {
        "MC_ROLLRATE_P": 0.15,
        "MC_ROLLRATE_I": 0.2,
        "MC_ROLLRATE_D": 0.003,
        "MC_ROLLRATE_FF": 0.0,
        "MC_ROLLRATE_K": 2.0,
        "MC_PITCHRATE_P": 0.14,
        "MC_ROLL_P": 6.5,
        "SYS_AUTOSTART": 4001,
    }
    return write_ulog(path, topics, params, start_us=start)


# ------------------------------------------------------------------------- a simulated loop


def simulated_loop(
    *, seconds: float = 30.0, rate_hz: float = 500.0, tau_s: float = 0.05, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A first-order closed loop y' = (sp - y) / tau, setpoint in random steps held 0.1-0.6 s.

    Returns ``(t, setpoint, measurement, command)``; the command is the error times 2.
    """
    rng = np.random.default_rng(seed)
    n = int(seconds * rate_hz)
    dt = 1.0 / rate_hz
    t = np.arange(n) * dt
    sp = np.zeros(n)
    k = 0
    while k < n:
        hold = int(rng.uniform(0.1, 0.6) * rate_hz)
        sp[k : k + hold] = rng.uniform(-1.0, 1.0)
        k += hold
    y = np.zeros(n)
    a = math.exp(-dt / tau_s)
    for j in range(1, n):
        y[j] = a * y[j - 1] + (1 - a) * sp[j - 1]
    return t, sp, y, 2.0 * (sp - y)


def true_rise_time(tau_s: float) -> float:
    """The 10-90 % rise time of 1 - exp(-t / tau) (plus the one-sample delay of the loop)."""
    return tau_s * math.log(9.0)


# ----------------------------------------------------------------- robustpid's telemetry

CONFIG = {"rig": "test", "loops": {"roll_rate": {"kp": 0.15, "ki": 0.2, "kd": 0.003}}}


def _ticks(
    loop: str, t: np.ndarray, sp: np.ndarray, y: np.ndarray, u: np.ndarray
) -> list[dict[str, Any]]:
    dt = float(t[1] - t[0])
    ticks = []
    for j in range(t.size):
        ticks.append(
            {
                "t_s": float(t[j]),
                "dt_s": dt,
                "setpoint": float(sp[j]),
                "measurement": float(y[j]),
                "p": float(u[j]),
                "i": 0.0,
                "d": None if j == 5 else 0.0,  # a non-finite D written as null
                "ff": 0.0,
                "command": float(u[j]),
                "saturated": bool(abs(u[j]) > 1.9),
                "slew_limited": False,
                "fault": "",
                "fault_count": 0,
            }
        )
    return ticks


def write_our_mcap(path: Path, *, seconds: float = 30.0, chunk_size: int = 1 << 20) -> Path:
    """robustpid's MCAP telemetry of one loop ``roll_rate`` (a simulated first-order loop)."""
    from mcap.writer import Writer

    t, sp, y, u = simulated_loop(seconds=seconds)
    schema = {"type": "object", "properties": {f: {} for f in TICK_FIELDS}}
    with open(path, "wb") as fh:
        writer = Writer(fh, chunk_size=chunk_size)
        writer.start(profile="", library="tests")
        sid = writer.register_schema(
            name=SCHEMA_NAME, encoding="jsonschema", data=json.dumps(schema).encode()
        )
        cid = writer.register_channel(
            topic=f"{LOOP_TOPIC_PREFIX}roll_rate", message_encoding="json", schema_id=sid
        )
        writer.add_metadata(METADATA_NAME, {"config": json.dumps(CONFIG), "version": "0.0.test"})
        for tick in _ticks("roll_rate", t, sp, y, u):
            ns = round(tick["t_s"] * 1e9)
            writer.add_message(cid, log_time=ns, publish_time=ns, data=json.dumps(tick).encode())
        writer.finish()
    return path


def write_our_csv(path: Path, *, seconds: float = 30.0) -> Path:
    """robustpid's CSV telemetry: two loops, ``roll_rate`` and ``pitch_rate``."""
    t, sp, y, u = simulated_loop(seconds=seconds)
    lines = ["# robustpid telemetry 0.0.test", f"# config: {json.dumps(CONFIG)}"]
    lines.append("loop," + ",".join(TICK_FIELDS))
    for loop, scale in (("roll_rate", 1.0), ("pitch_rate", 0.5)):
        for tick in _ticks(loop, t, scale * sp, scale * y, scale * u):
            cells = []
            for f in TICK_FIELDS:
                v = tick[f]
                cells.append("" if v is None else str(int(v)) if isinstance(v, bool) else str(v))
            lines.append(loop + "," + ",".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path
