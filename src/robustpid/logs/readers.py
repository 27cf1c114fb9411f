"""The log readers: PX4 ULog, MCAP, ROS 2 bags and CSV, each into one :class:`SignalTable`.

:func:`read_log` detects the format from the file itself (:func:`detect_format`: ULog's and
MCAP's magic bytes, a ROS 2 bag's ``metadata.yaml``, CSV text) and calls its reader. The readers
import their library when called (``pyulog``, ``mcap``, ``rosbags``: ``robustpid[logs]``).

Names and times, the same for every format:

- a signal is ``"topic.field"``, the topic without its leading ``/``; nested fields are joined
  by dots (``"imu.angular_velocity.x"``) and array elements indexed (``"xyz[0]"``); the second
  instance of a PX4 topic is ``"topic[1].field"``;
- robustpid's own telemetry (MCAP channels ``/robustpid/<loop>``, or a robustpid CSV) gives
  ``"robustpid/<loop>.<field>"`` for the numeric tick fields, at the ticks' own ``t_s``;
- other logs' times are seconds from the log's first timestamp (ULog: its start; MCAP and
  ROS 2: the earliest message; CSV: the first row).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from robustpid.logs.table import FORMATS, SignalTable, _table_from

__all__ = ["LogError", "detect_format", "read_log"]

#: The first bytes of a ULog file ("ULog", then 0x01 0x12 0x35).
ULOG_MAGIC = b"ULog\x01\x12\x35"
#: The first bytes of an MCAP file.
MCAP_MAGIC = b"\x89MCAP0\r\n"
#: The first bytes of an SQLite 3 database (a ROS 2 bag's ``.db3``).
SQLITE_MAGIC = b"SQLite format 3\x00"
#: The prefix of robustpid's loop channels in MCAP and of its signals' names.
LOOP_TOPIC_PREFIX = "/robustpid/"
#: The longest array a message field may hold to be read element by element (an image is not).
MAX_ARRAY = 64
#: The tick fields of robustpid's telemetry that are not series (read as the time or skipped).
_TICK_SKIP = ("t_s", "fault")


class LogError(ValueError):
    """A file that cannot be read as a log: its message is one line, naming the file."""


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def detect_format(path: str | os.PathLike[str]) -> str:
    """The format of ``path`` from its content: ``"ulog"``, ``"mcap"``, ``"rosbag2"``, ``"csv"``.

    A ROS 2 bag is a folder with a ``metadata.yaml``, or a ``.db3`` or ``.mcap`` file with one
    beside it; ULog and MCAP are told by their magic bytes; CSV is text with a header row.

    Parameters
    ----------
    path : str or os.PathLike
        The file or bag folder.

    Returns
    -------
    str
        One of :data:`~robustpid.logs.table.FORMATS`.

    Raises
    ------
    LogError
        For a path that does not exist, an empty file or a format none of the readers knows.
    """
    p = Path(path)
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return "rosbag2"
        raise LogError(f"{p.name}: a folder without metadata.yaml is not a ROS 2 bag")
    if not p.is_file():
        raise LogError(f"{p}: no such file")
    with open(p, "rb") as fh:
        head = fh.read(4096)
    if not head:
        raise LogError(f"{p.name}: the file is empty")
    beside = (p.parent / "metadata.yaml").is_file()
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if head.startswith(MCAP_MAGIC):
        return "rosbag2" if beside else "mcap"
    if head.startswith(SQLITE_MAGIC):
        if beside:
            return "rosbag2"
        raise LogError(
            f"{p.name}: an SQLite file without the metadata.yaml of a ROS 2 bag beside it"
        )
    if head.startswith(b"ULog"):
        raise LogError(f"{p.name}: a ULog header of an unknown version")
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 4:  # not merely a character cut at the end of the block
            raise LogError(
                f"{p.name}: unknown log format (not ULog, MCAP, a ROS 2 bag or CSV text)"
            ) from None
        text = head[: exc.start].decode("utf-8")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if lines and ("," in lines[0] or "\t" in lines[0] or ";" in lines[0]):
        return "csv"
    raise LogError(f"{p.name}: unknown log format (text, but no CSV header row)")


def read_log(
    path: str | os.PathLike[str],
    *,
    fmt: str | None = None,
    time: str | None = None,
    time_unit: str | None = None,
    setpoint: str | None = None,
    measurement: str | None = None,
    command: str | None = None,
) -> SignalTable:
    """Read a log into a :class:`SignalTable`; the format is detected unless given.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.ulg``, an ``.mcap``, a ROS 2 bag (its folder, or its ``.db3``/``.mcap``) or a CSV.
    fmt : str or None
        Force the format (``"ulog"``, ``"mcap"``, ``"rosbag2"``, ``"csv"``); ``None`` detects it.
    time : str or None
        CSV only: the time column (``None``: detected by name, else the first column).
    time_unit : str or None
        CSV only: the time column's unit, ``"s"``, ``"ms"``, ``"us"`` or ``"ns"``; ``None``:
        from its name (``t_us``, ``timestamp`` are microseconds) or, failing that, from its
        median step (10 or more: microseconds, as no log samples that slowly in seconds).
    setpoint, measurement, command : str or None
        CSV only: the columns of a loop's setpoint, measurement and command, kept in
        ``metadata`` for :func:`robustpid.logs.loop_signals`; each must exist.

    Returns
    -------
    SignalTable
        The log's signals, parameters and metadata.

    Raises
    ------
    LogError
        A one-line reason (a :class:`ValueError`) for a file that cannot be read: a missing
        file, an unknown format, a truncated or damaged file, a column that is not there.
    ValueError
        For a bad ``fmt`` or ``time_unit``, or CSV options given for another format.
    """
    if fmt is None:
        fmt = detect_format(path)
    elif fmt not in FORMATS:
        raise ValueError(f"fmt must be one of {', '.join(FORMATS)} or None, got {fmt!r}")
    if time_unit is not None and time_unit not in _UNITS:
        raise ValueError(f"time_unit must be one of {', '.join(_UNITS)} or None, got {time_unit!r}")
    columns = {"time": time, "setpoint": setpoint, "measurement": measurement, "command": command}
    given = [k for k, v in columns.items() if v is not None] + (["time_unit"] if time_unit else [])
    if fmt != "csv" and given:
        raise ValueError(f"{', '.join(given)}: CSV options, but {Path(path).name} is {fmt}")
    p = Path(path)
    if not p.exists():
        raise LogError(f"{p}: no such file")
    if fmt == "csv":
        return _read_csv(p, time_unit=time_unit, **columns)
    reader: Callable[[Path], SignalTable] = {
        "ulog": _read_ulog,
        "mcap": _read_mcap,
        "rosbag2": _read_rosbag2,
    }[fmt]
    return reader(p)


# --------------------------------------------------------------------------------- ULog


def _read_ulog(path: Path) -> SignalTable:
    from pyulog import ULog  # type: ignore[import-untyped]  # robustpid[logs]

    try:
        ulog = ULog(str(path))
    except Exception as exc:  # pyulog raises whatever its parsing met
        raise LogError(f"{path.name}: not a readable ULog file ({_one_line(exc)})") from None
    start = ulog.start_timestamp
    series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    unset: dict[str, int] = {}
    for data in ulog.data_list:
        fields = data.data
        if "timestamp" not in fields or not len(fields["timestamp"]):
            continue
        stamp = np.asarray(fields["timestamp"], dtype=np.float64)
        keep = stamp > 0  # a message published before its timestamp was set
        topic = data.name if data.multi_id == 0 else f"{data.name}[{data.multi_id}]"
        if not keep.all():
            unset[topic] = int((~keep).sum())
        t = (stamp[keep] - start) * 1e-6
        for key, values in fields.items():
            if key.startswith("timestamp") or key.startswith("_padding"):
                continue
            arr = np.asarray(values)
            if arr.dtype.kind not in "biuf":
                continue
            series[f"{topic}.{key}"] = (t, arr[keep].astype(np.float64))
    if not series:
        raise LogError(f"{path.name}: a ULog file without data (truncated after its header?)")
    params = {k: float(v) for k, v in ulog.initial_parameters.items()}
    notes = [
        f"{topic}: {count} message(s) with timestamp 0 left out" for topic, count in unset.items()
    ]
    changed = sorted({name for _, name, _ in ulog.changed_parameters})
    if changed:
        shown = ", ".join(changed[:8]) + (", ..." if len(changed) > 8 else "")
        notes.append(
            f"{len(changed)} parameter(s) changed during the log ({shown}); params holds "
            "their initial values"
        )
    dropouts = getattr(ulog, "dropouts", [])
    if dropouts:
        total = sum(d.duration for d in dropouts)
        notes.append(f"the logger dropped data {len(dropouts)} time(s), {total} ms in all")
    metadata = {k: str(v) for k, v in ulog.msg_info_dict.items() if isinstance(v, (str, int))}
    # the logger's own span: a topic may carry a stale timestamp from before logging began
    metadata["log_span_s"] = f"0,{(ulog.last_timestamp - start) * 1e-6!r}"
    return _table_from("ulog", path.name, series, params=params, metadata=metadata, notes=notes)


# --------------------------------------------------------------------------------- MCAP


def _flatten(prefix: str, value: object, out: dict[str, float]) -> None:
    # JSON (or a message's) numbers under dotted names, arrays indexed: a.b[0].c
    if isinstance(value, (bool, int, float)):
        out[prefix] = float(value)
    elif value is None:
        out[prefix] = math.nan  # a null sample: present, not a number (robustpid writes NaN so)
    elif isinstance(value, dict):
        for key, item in value.items():
            _flatten(f"{prefix}.{key}", item, out)
    elif isinstance(value, list) and len(value) <= MAX_ARRAY:
        for i, item in enumerate(value):
            _flatten(f"{prefix}[{i}]", item, out)


class _Series:
    # per signal name: the times [ns] and values as they arrive
    def __init__(self) -> None:
        self.t: dict[str, list[int]] = defaultdict(list)
        self.v: dict[str, list[float]] = defaultdict(list)

    def add(self, t_ns: int, values: dict[str, float]) -> None:
        for name, x in values.items():
            self.t[name].append(t_ns)
            self.v[name].append(x)

    def arrays(self, origin_ns: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {
            n: (
                (np.asarray(self.t[n], dtype=np.int64) - origin_ns).astype(np.float64) * 1e-9,
                np.asarray(self.v[n], dtype=np.float64),
            )
            for n in self.t
        }

    def first(self) -> int | None:
        return min((ts[0] for ts in self.t.values() if ts), default=None)


def _mcap_records(path: Path) -> Iterator[Any]:
    from mcap.stream_reader import StreamReader  # robustpid[logs]

    with open(path, "rb") as fh:
        yield from StreamReader(fh).records


def _read_mcap(path: Path) -> SignalTable:
    from mcap.records import Channel, Message, Metadata, Schema

    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    skipped: dict[str, str] = {}
    bad_messages: dict[str, int] = defaultdict(int)
    metadata: dict[str, str] = {}
    ours = _Series()
    theirs = _Series()
    messages = 0
    truncated: str | None = None
    try:
        for record in _mcap_records(path):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Metadata):
                if record.name == "robustpid":
                    metadata.update(record.metadata)
                else:
                    for key, val in record.metadata.items():
                        metadata[f"{record.name}.{key}"] = val
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    continue
                topic = channel.topic
                if channel.message_encoding != "json":
                    skipped.setdefault(topic, channel.message_encoding or "no encoding")
                    continue
                try:
                    msg = json.loads(record.data)
                except (ValueError, UnicodeDecodeError):
                    bad_messages[topic] += 1
                    continue
                if not isinstance(msg, dict):
                    bad_messages[topic] += 1
                    continue
                messages += 1
                name = topic.lstrip("/")
                if topic.startswith(LOOP_TOPIC_PREFIX):
                    t_s = msg.get("t_s")
                    if isinstance(t_s, (int, float)) and math.isfinite(t_s):
                        t_ns = round(float(t_s) * 1e9)
                    else:
                        t_ns = record.log_time
                    flat: dict[str, float] = {}
                    for key, val in msg.items():
                        if key not in _TICK_SKIP:
                            _flatten(f"{name}.{key}", val, flat)
                    ours.add(t_ns, flat)
                else:
                    flat = {}
                    for key, val in msg.items():
                        _flatten(f"{name}.{key}", val, flat)
                    theirs.add(record.log_time, flat)
    except Exception as exc:  # the stream ended inside a record, or a record is damaged
        truncated = _one_line(exc)
    if messages == 0:
        if truncated is not None:
            raise LogError(f"{path.name}: not a readable MCAP file ({truncated})")
        if skipped:
            encodings = ", ".join(sorted(set(skipped.values())))
            raise LogError(
                f"{path.name}: no JSON-encoded channel to read ({len(skipped)} channel(s) in "
                f"{encodings})"
            )
        raise LogError(f"{path.name}: an MCAP file without messages")
    notes = []
    if truncated is not None:
        notes.append(
            f"the file ends inside a record ({truncated}): read up to its last complete one"
        )
    for topic, enc in sorted(skipped.items()):
        notes.append(f"channel {topic} skipped: message encoding {enc!r}, not JSON")
    for topic, count in sorted(bad_messages.items()):
        notes.append(f"channel {topic}: {count} message(s) that are not a JSON object skipped")
    series = ours.arrays(0)
    first = theirs.first()
    if first is not None:
        series.update(theirs.arrays(first))
    return _table_from("mcap", path.name, series, metadata=metadata, notes=notes)


# --------------------------------------------------------------------------------- ROS 2


def _message_numbers(prefix: str, msg: object, out: dict[str, float]) -> None:
    # a deserialised ROS message's numeric fields (header aside), nested and indexed
    fields = getattr(msg, "__dataclass_fields__", None)
    if fields is None:
        return
    for key in fields:
        if key == "header" or key.startswith("_"):
            continue
        val = getattr(msg, key)
        name = f"{prefix}.{key}"
        if isinstance(val, (bool, int, float, np.number)):
            out[name] = float(val)
        elif isinstance(val, np.ndarray):
            if val.dtype.kind in "biuf" and 0 < val.size <= MAX_ARRAY:
                for i, x in enumerate(val.reshape(-1)):
                    out[f"{name}[{i}]"] = float(x)
        elif hasattr(val, "__dataclass_fields__"):
            _message_numbers(name, val, out)


def _stamp_ns(msg: object) -> int | None:
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is None:
        return None
    sec, nsec = getattr(stamp, "sec", None), getattr(stamp, "nanosec", None)
    if sec is None or nsec is None or (sec == 0 and nsec == 0):
        return None
    return int(sec) * 1_000_000_000 + int(nsec)


def _read_rosbag2(path: Path) -> SignalTable:
    from rosbags.rosbag2 import Reader  # robustpid[logs]
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    bag = path if path.is_dir() else path.parent
    store = get_typestore(Stores.LATEST)
    series = _Series()
    notes: list[str] = []
    unknown: dict[str, str] = {}
    try:
        with Reader(bag) as reader:
            usable = []
            for conn in reader.connections:
                if conn.msgtype not in store.types:
                    msgdef = getattr(conn, "msgdef", None)
                    data = getattr(msgdef, "data", None)
                    try:
                        store.register(get_types_from_msg(str(data), conn.msgtype))
                    except Exception:
                        unknown[conn.topic] = conn.msgtype
                        continue
                usable.append(conn)
            stamped: set[str] = set()
            for conn, t_ns, raw in reader.messages(connections=usable):
                try:
                    msg = store.deserialize_cdr(raw, conn.msgtype)
                except Exception:
                    unknown.setdefault(conn.topic, conn.msgtype)
                    continue
                flat: dict[str, float] = {}
                _message_numbers(conn.topic.lstrip("/"), msg, flat)
                stamp = _stamp_ns(msg)
                if stamp is not None:
                    stamped.add(conn.topic)
                series.add(t_ns if stamp is None else stamp, flat)
    except LogError:
        raise
    except Exception as exc:  # rosbags' ReaderError, a damaged database, a bad metadata.yaml
        raise LogError(f"{path.name}: not a readable ROS 2 bag ({_one_line(exc)})") from None
    for topic, msgtype in sorted(unknown.items()):
        notes.append(f"topic {topic} skipped: message type {msgtype} could not be decoded")
    if stamped:
        notes.append(
            f"times of {', '.join(sorted(stamped))} from the messages' header stamps, the "
            "others' from the bag's receive times"
        )
    first = series.first()
    if first is None:
        raise LogError(f"{path.name}: a ROS 2 bag without numeric message fields to read")
    return _table_from("rosbag2", path.name, series.arrays(first), notes=notes)


# --------------------------------------------------------------------------------- CSV

_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
_TIME_NAMES = ("t_s", "time_s", "t", "time", "timestamp", "t_us", "time_us", "timestamp_us")
_UNIT_OF_NAME = [
    (re.compile(r"(^|[^a-z])(us|usec|micros|µs)\W*$"), "us"),
    (re.compile(r"(^|[^a-z])(ns|nsec|nanos)\W*$"), "ns"),
    (re.compile(r"(^|[^a-z])(ms|msec|millis)\W*$"), "ms"),
    (re.compile(r"(^|[^a-z])(s|sec|secs|seconds)\W*$"), "s"),
    (re.compile(r"^timestamp$"), "us"),  # PX4's and many loggers' microseconds
]


def _unit_from_name(column: str) -> str | None:
    low = column.strip().lower()
    for pattern, unit in _UNIT_OF_NAME:
        if pattern.search(low):
            return unit
    return None


def _float(cell: str) -> float:
    cell = cell.strip()
    if not cell:
        return math.nan
    low = cell.lower()
    if low in ("true", "false"):
        return float(low == "true")
    return float(cell)


def _read_csv(
    path: Path,
    *,
    time: str | None,
    time_unit: str | None,
    setpoint: str | None,
    measurement: str | None,
    command: str | None,
) -> SignalTable:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise LogError(f"{path.name}: not a text (UTF-8) CSV file") from None
    comments = []
    lines = text.splitlines()
    body_start = 0
    while body_start < len(lines) and (
        lines[body_start].startswith("#") or not lines[body_start].strip()
    ):
        comments.append(lines[body_start])
        body_start += 1
    body = "\n".join(lines[body_start:])
    try:
        dialect: Any = csv.Sniffer().sniff(body[:4096], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    rows = list(csv.reader(io.StringIO(body), dialect))
    rows = [r for r in rows if r]
    if not rows:
        raise LogError(f"{path.name}: a CSV file without a header row")
    header = [h.strip() for h in rows[0]]
    data = rows[1:]
    if not data:
        raise LogError(f"{path.name}: a CSV file with a header and no rows")
    width = len(header)
    short = next((i for i, r in enumerate(data) if len(r) != width), None)
    if short is not None:
        if short == len(data) - 1:  # a last line cut off (a writer killed mid-row): drop it
            data = data[:-1]
        else:
            raise LogError(
                f"{path.name}: row {short + 2 + body_start} has {len(data[short])} cells, the "
                f"header {width}"
            )
        if not data:
            raise LogError(f"{path.name}: a CSV file whose only row is incomplete")
    metadata: dict[str, str] = {}
    for line in comments:
        if line.startswith("# config:"):
            metadata["config"] = line[len("# config:") :].strip()
        elif line.startswith("# robustpid telemetry"):
            metadata["version"] = line[len("# robustpid telemetry") :].strip()
    for col in (time, setpoint, measurement, command):
        if col is not None and col not in header:
            raise LogError(f"{path.name}: no column {col!r} (columns: {', '.join(header)})")
    if "loop" in header and "t_s" in header and time is None:
        return _read_our_csv(path, header, data, metadata)
    return _read_other_csv(
        path, header, data, metadata, time, time_unit, setpoint, measurement, command
    )


def _columns(
    path: Path, header: list[str], data: list[list[str]], skip: set[str]
) -> tuple[dict[str, np.ndarray], list[str]]:
    # each numeric column as float64 (empty cells NaN); the names of the others
    out: dict[str, np.ndarray] = {}
    other = []
    for j, name in enumerate(header):
        if name in skip:
            continue
        try:
            out[name] = np.array([_float(r[j]) for r in data], dtype=np.float64)
        except ValueError:
            other.append(name)
    return out, other


def _read_our_csv(
    path: Path, header: list[str], data: list[list[str]], metadata: dict[str, str]
) -> SignalTable:
    cols, other = _columns(path, header, data, {"loop", "fault"})
    if "t_s" not in cols:
        raise LogError(f"{path.name}: the t_s column is not numeric")
    j = header.index("loop")
    loops = np.array([r[j].strip() for r in data])
    series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for loop in dict.fromkeys(loops.tolist()):
        rows = loops == loop
        t = cols["t_s"][rows]
        for name, values in cols.items():
            if name not in ("t_s",):
                series[f"robustpid/{loop}.{name}"] = (t, values[rows])
    notes = [f"column {c!r} is not numeric, skipped" for c in other]
    return _table_from("csv", path.name, series, metadata=metadata, notes=notes)


def _read_other_csv(
    path: Path,
    header: list[str],
    data: list[list[str]],
    metadata: dict[str, str],
    time: str | None,
    time_unit: str | None,
    setpoint: str | None,
    measurement: str | None,
    command: str | None,
) -> SignalTable:
    cols, other = _columns(path, header, data, set())
    if time is None:
        by_name = [h for h in header if h.strip().lower() in _TIME_NAMES and h in cols]
        time = by_name[0] if by_name else header[0]
    if time not in cols:
        raise LogError(f"{path.name}: the time column {time!r} is not numeric")
    for role, col in (("setpoint", setpoint), ("measurement", measurement), ("command", command)):
        if col is not None and col not in cols:
            raise LogError(f"{path.name}: the {role} column {col!r} is not numeric")
    raw_t = cols.pop(time)
    good = np.isfinite(raw_t)
    if not good.any():
        raise LogError(f"{path.name}: the time column {time!r} holds no number")
    unit = time_unit or _unit_from_name(time)
    notes = [f"column {c!r} is not numeric, skipped" for c in other]
    if unit is None:
        steps = np.diff(np.unique(raw_t[good]))
        step = float(np.median(steps)) if steps.size else 1.0
        unit = "us" if step >= 10.0 else "s"
        notes.append(
            f"time column {time!r}: unit {unit} from its median step {step:g} (name it with "
            "--time-unit to be sure)"
        )
    t = (raw_t - raw_t[good][0]) * _UNITS[unit]
    series = {name: (t, values) for name, values in cols.items()}
    metadata = dict(metadata, time=time, time_unit=unit)
    for role, col in (("setpoint", setpoint), ("measurement", measurement), ("command", command)):
        if col is not None:
            metadata[role] = col
    return _table_from("csv", path.name, series, metadata=metadata, notes=notes)
