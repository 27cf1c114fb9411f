"""The telemetry files: MCAP (JSON messages with a JSON Schema, chunked) and CSV.

A writer takes ticks in :data:`~robustpid.telemetry.schema.TICK_FIELDS` order, one loop at a
time, and writes them on the caller's thread: a real-time loop does not call it, the
:class:`~robustpid.telemetry.Recorder`'s background thread does. The file is created when the
writer is built (a bad path fails there); its header and the run's configuration are written
before the first tick, so a configuration may be completed (:meth:`TelemetryWriter.update_config`)
until then.

Both files are readable up to what was last flushed when the process is killed: the MCAP file
is a sequence of complete chunks (each :meth:`TelemetryWriter.flush` ends the chunk in progress;
a reader that reads records in order, such as ``mcap``'s ``StreamReader``, gets every record
before the torn end), the CSV file a sequence of complete lines but maybe the last.
Non-finite numbers are ``null`` in MCAP (JSON has no NaN) and an empty cell in CSV.
"""

from __future__ import annotations

import csv
import json
import math
import os
import threading
from collections.abc import Mapping, Sequence
from typing import IO, Any

from robustpid import __version__, _validate
from robustpid.telemetry.schema import (
    CSV_HEADER,
    LOOP_TOPIC_PREFIX,
    SCHEMA_NAME,
    TICK_FIELDS,
    check_loop_name,
    config_json,
    tick_json_schema,
)

__all__ = [
    "DEFAULT_CHUNK_BYTES",
    "METADATA_NAME",
    "SUFFIXES",
    "CsvWriter",
    "McapWriter",
    "TelemetryWriter",
    "open_writer",
]

#: The name of the MCAP metadata record that holds the run's configuration and the version.
METADATA_NAME = "robustpid"
#: The name of the MCAP metadata record a :class:`~robustpid.telemetry.Recorder` adds when it
#: closes: how many ticks it recorded, wrote and dropped.
SUMMARY_NAME = "robustpid.recorder"
#: An MCAP chunk is ended when its uncompressed size passes this [bytes], or at each flush.
DEFAULT_CHUNK_BYTES = 256 * 1024
#: The file suffixes :func:`open_writer` knows, and the writer of each.
SUFFIXES = (".mcap", ".csv")

_N_FLOATS = 9  # t_s ... command
_MAX_NS = 2**64 - 1


def _number(value: object) -> float | None:
    # a float field's value as a float, None when it is not a finite number (never raises)
    if value.__class__ is float:
        return value if value - value == 0.0 else None
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        return None
    return v if math.isfinite(v) else None


def normalised(tick: Sequence[object]) -> tuple[Any, ...]:
    """A tick as the files hold it: floats (``None`` when not finite), bools, str, int.

    Parameters
    ----------
    tick : sequence
        The values of :data:`TICK_FIELDS`, in that order.

    Raises
    ------
    ValueError
        If it does not have one value per field.
    """
    if len(tick) != len(TICK_FIELDS):
        raise ValueError(
            f"a tick has {len(TICK_FIELDS)} values ({', '.join(TICK_FIELDS)}), got {len(tick)}"
        )
    number = _number
    t, dt, sp, m, p, i, d, ff, u, sat, slew, fault, count = tick
    if count.__class__ is not int:
        try:
            count = int(count)  # type: ignore[call-overload]
        except (TypeError, ValueError, OverflowError):
            count = 0
    if fault.__class__ is not str:
        fault = "" if fault is None else str(fault)
    return (
        *(number(t), number(dt), number(sp), number(m), number(p), number(i), number(d)),
        *(number(ff), number(u), bool(sat), bool(slew), fault, count),
    )


# one tick's JSON message, the fields in their order (the values formatted by _tick_json)
_JSON = (
    "{"
    + ",".join(f'"{name}":%d' if name == "fault_count" else f'"{name}":%s' for name in TICK_FIELDS)
    + "}"
)


def _tick_json(tick: tuple[Any, ...]) -> bytes:
    # a normalised tick as compact JSON (repr of a finite float is a JSON number)
    cells = ["null" if v is None else repr(v) for v in tick[:_N_FLOATS]]
    fault = tick[11]
    return (
        _JSON
        % (
            *cells,
            "true" if tick[9] else "false",
            "true" if tick[10] else "false",
            json.dumps(fault) if fault else '""',
            tick[12],
        )
    ).encode()


class TelemetryWriter:
    """What both writers share: the file, the configuration, the lazy header, closing.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write (created, or truncated); its folder must exist.
    config : mapping or None
        The run's configuration (gains, limits, rig, ...): JSON data with string keys,
        non-finite numbers written as ``null``.

    Raises
    ------
    TypeError
        If ``path`` is not a path, or ``config`` not JSON data.
    ValueError
        If ``path`` is a folder, or its suffix is not the writer's.
    OSError
        If the file cannot be created.
    """

    #: The file suffix this writer writes (checked: the format is named by the suffix).
    suffix = ""

    def __init__(
        self, path: str | os.PathLike[str], *, config: Mapping[str, Any] | None = None
    ) -> None:
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a file path (str), got {path!r} ({type(path).__name__})")
        text = os.fspath(path)
        if not isinstance(text, str) or not text:
            raise ValueError(f"path must be a non-empty file path, got {path!r}")
        if os.path.isdir(text):
            raise ValueError(f"path {text!r} is a folder, not a file")
        if self.suffix and os.path.splitext(text)[1].lower() != self.suffix:
            raise ValueError(
                f"path {text!r}: a {type(self).__name__} writes a {self.suffix} file, "
                f"name it ...{self.suffix}"
            )
        self._config: dict[str, Any] = json.loads(config_json(config))
        self.path = text
        self._lock = threading.Lock()  # the start against update_config
        self._started = False
        self._closed = False
        self._open()

    # ---------------------------------------------------------------- subclasses

    def _open(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _start(self, config: str) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _write(self, loop: str, tick: tuple[Any, ...]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _flush(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _finish(self, summary: Mapping[str, str]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    # ---------------------------------------------------------------- public

    @property
    def config(self) -> dict[str, Any]:
        """The run's configuration as it is (or will be) written (a copy)."""
        return json.loads(json.dumps(self._config))  # type: ignore[no-any-return]

    @property
    def started(self) -> bool:
        """Whether the header and the configuration have been written."""
        return self._started

    def update_config(self, key: str, value: object) -> bool:
        """Set ``config[key] = value`` if the configuration is not written yet.

        Parameters
        ----------
        key : str
            The entry.
        value : object
            JSON data (non-finite numbers become ``null``).

        Returns
        -------
        bool
            Whether it will be in the file (``False``: the header was already written).
        """
        _validate.name("config key", key)
        entry = json.loads(config_json({key: value}))[key]
        with self._lock:
            if self._started:
                return False
            self._config[key] = entry
            return True

    def _begin(self) -> None:
        with self._lock:
            if self._started:
                return
            self._started = True
            text = config_json(self._config)
        self._start(text)

    def write(self, loop: str, tick: Sequence[object]) -> None:
        """Write one tick of one loop.

        Parameters
        ----------
        loop : str
            The loop's name (letters, digits, ``_`` and ``.``).
        tick : sequence
            The values of :data:`TICK_FIELDS`, in that order; a float field that is not a finite
            number is written as null (MCAP) or an empty cell (CSV).

        Raises
        ------
        ValueError
            If the writer is closed, the name is not a loop's name, or the tick has the wrong
            number of values.
        """
        if self._closed:
            raise ValueError(f"{type(self).__name__} of {self.path!r} is closed")
        if not self._started:
            self._begin()
        self._write(loop, normalised(tick))

    def flush(self) -> None:
        """Put everything written so far into the file (MCAP: end the chunk in progress)."""
        if self._closed:
            return
        if not self._started:
            self._begin()
        self._flush()

    def close(self, summary: Mapping[str, object] | None = None) -> None:
        """Finish the file (MCAP: its summary and footer) and close it; again: nothing.

        Parameters
        ----------
        summary : mapping or None
            Figures of the recording (ticks recorded, dropped), kept in an MCAP file as the
            metadata record ``"robustpid.recorder"`` (values as strings); a CSV file has no
            place for them after its rows.
        """
        if self._closed:
            return
        if not self._started:
            self._begin()
        self._closed = True
        self._finish({str(k): str(v) for k, v in (summary or {}).items()})

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed

    def __enter__(self) -> TelemetryWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.path!r})"


class McapWriter(TelemetryWriter):
    """Telemetry as an MCAP file: one JSON channel per loop, with a JSON Schema Foxglove opens.

    Profile ``""``; each loop on the topic ``/robustpid/<loop>``, message encoding ``"json"``,
    schema ``"robustpid.LoopTick"`` (encoding ``"jsonschema"``, :func:`tick_json_schema`); each
    message's log and publish time ``round(t_s * 1e9)`` ns (a tick whose time is not a finite
    number >= 0 keeps its loop's previous time, so the times never go back). The configuration
    is the metadata record ``"robustpid"``: ``{"config": "<json>", "version": "<robustpid
    version>"}``. Chunked and compressed (zstd); each :meth:`flush` ends the chunk in
    progress, so a killed process leaves every chunk before its last flush readable.

    Needs the ``mcap`` package (``pip install 'robustpid[logs]'``).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mcap`` file to write.
    config : mapping or None
        The run's configuration (see :class:`TelemetryWriter`).
    chunk_bytes : int
        End a chunk when its uncompressed size passes this [bytes] (4 KiB to 64 MiB).

    Raises
    ------
    ImportError
        Without the ``mcap`` package (the message says what to install).
    """

    suffix = ".mcap"

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        config: Mapping[str, Any] | None = None,
        chunk_bytes: int = DEFAULT_CHUNK_BYTES,
    ) -> None:
        self._chunk_bytes = _validate.integer(
            "chunk_bytes", chunk_bytes, minimum=4096, maximum=64 * 1024 * 1024
        )
        try:
            from mcap.writer import CompressionType, Writer
        except ImportError as exc:
            raise ImportError(
                "McapWriter needs the mcap package: pip install 'robustpid[logs]'"
            ) from exc
        self._writer_class = Writer
        self._compression = CompressionType.ZSTD
        self._channels: dict[str, list[int]] = {}  # loop -> [channel id, sequence, last ns]
        super().__init__(path, config=config)

    def _open(self) -> None:
        self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed by close()
        try:
            self._mcap = self._writer_class(
                self._file, chunk_size=self._chunk_bytes, compression=self._compression
            )
        except Exception:
            self._file.close()
            raise

    def _start(self, config: str) -> None:
        mcap = self._mcap
        mcap.start(profile="", library=f"robustpid {__version__}")
        mcap.add_metadata(METADATA_NAME, {"config": config, "version": __version__})
        schema = json.dumps(tick_json_schema(), separators=(",", ":")).encode()
        self._schema_id = mcap.register_schema(SCHEMA_NAME, "jsonschema", schema)

    def _channel(self, loop: str) -> list[int]:
        check_loop_name(loop)
        cid = self._mcap.register_channel(LOOP_TOPIC_PREFIX + loop, "json", self._schema_id)
        entry = self._channels[loop] = [cid, 0, 0]
        return entry

    def _write(self, loop: str, tick: tuple[Any, ...]) -> None:
        entry = self._channels.get(loop)
        if entry is None:
            entry = self._channel(loop)
        t = tick[0]
        ns = entry[2]
        if t is not None and t >= 0.0:
            ns = min(max(round(t * 1e9), ns), _MAX_NS)
        entry[2] = ns
        self._mcap.add_message(
            entry[0], log_time=ns, data=_tick_json(tick), publish_time=ns, sequence=entry[1]
        )
        entry[1] += 1

    def _flush(self) -> None:
        self._mcap.flush()  # type: ignore[no-untyped-call]

    def _finish(self, summary: Mapping[str, str]) -> None:
        try:
            if summary:
                self._mcap.add_metadata(SUMMARY_NAME, dict(summary))
            self._mcap.finish()  # type: ignore[no-untyped-call]
        finally:
            self._file.close()


class CsvWriter(TelemetryWriter):
    """Telemetry as a CSV file: two comment lines, a header row, one row per loop per tick.

    The first lines are ``# robustpid telemetry <version>`` and ``# config: <one-line JSON>``;
    then the header ``loop,t_s,dt_s,...,fault_count`` (:data:`CSV_HEADER`) and the rows, with
    ``saturated`` and ``slew_limited`` as 0/1 and a non-finite number as an empty cell. Each
    :meth:`flush` hands the rows to the operating system: a killed process leaves every
    complete line readable (only the last may be cut).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.csv`` file to write.
    config : mapping or None
        The run's configuration (see :class:`TelemetryWriter`).
    """

    suffix = ".csv"

    def _open(self) -> None:
        self._file: IO[str] = open(  # noqa: SIM115 - closed by close()
            self.path, "w", newline="", encoding="utf-8"
        )
        self._rows = csv.writer(self._file, lineterminator="\n")

    def _start(self, config: str) -> None:
        self._file.write(f"# robustpid telemetry {__version__}\n# config: {config}\n")
        self._rows.writerow(CSV_HEADER)

    def _write(self, loop: str, tick: tuple[Any, ...]) -> None:
        check_loop_name(loop)
        cells: list[object] = ["" if v is None else repr(v) for v in tick[:_N_FLOATS]]
        cells += [int(tick[9]), int(tick[10]), tick[11], tick[12]]
        self._rows.writerow([loop, *cells])

    def _flush(self) -> None:
        self._file.flush()

    def _finish(self, summary: Mapping[str, str]) -> None:
        self._file.close()


def open_writer(
    path: str | os.PathLike[str], *, config: Mapping[str, Any] | None = None
) -> TelemetryWriter:
    """The writer that ``path``'s suffix names: :class:`McapWriter` or :class:`CsvWriter`.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    config : mapping or None
        The run's configuration.

    Raises
    ------
    ValueError
        For another suffix.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file path (str), got {path!r} ({type(path).__name__})")
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix == ".mcap":
        return McapWriter(path, config=config)
    if suffix == ".csv":
        return CsvWriter(path, config=config)
    raise ValueError(
        f"path {os.fspath(path)!r}: the format is named by the suffix, one of {', '.join(SUFFIXES)}"
    )
