"""Telemetry out: per tick per loop, the PID's terms and flags, to MCAP or CSV files.

A :class:`Recorder` takes one cheap call per tick per loop (an append to a bounded buffer; a
background thread writes the file) and hands the ticks to a :class:`McapWriter` (JSON messages
with a JSON Schema, one channel per loop, which Foxglove and the ``mcap`` tools open) or a
:class:`CsvWriter`. One file per run, the run's configuration in it. The
:class:`~robustpid.sim.Simulator` (``run(..., recorder=...)``) and the
:class:`~robustpid.realtime.LoopRunner` (``recorder=...``) record through it.

The fields of a tick are :data:`TICK_FIELDS`; the MCAP topics are :data:`LOOP_TOPIC_PREFIX`
and the loop's name; the schema is :data:`SCHEMA_NAME`. Standard library only; the MCAP writer
needs ``mcap`` (``pip install 'robustpid[logs]'``), imported when one is built.
"""

from robustpid.telemetry.recorder import (
    DEFAULT_CAPACITY,
    DEFAULT_FLUSH_S,
    WHEN_FULL,
    CascadeChannel,
    LoopChannel,
    Recorder,
    pid_settings,
)
from robustpid.telemetry.schema import (
    CSV_HEADER,
    LOOP_TOPIC_PREFIX,
    SCHEMA_NAME,
    TICK_FIELDS,
    tick_json_schema,
)
from robustpid.telemetry.writers import (
    METADATA_NAME,
    CsvWriter,
    McapWriter,
    TelemetryWriter,
    open_writer,
)

__all__ = [
    "CSV_HEADER",
    "DEFAULT_CAPACITY",
    "DEFAULT_FLUSH_S",
    "LOOP_TOPIC_PREFIX",
    "METADATA_NAME",
    "SCHEMA_NAME",
    "TICK_FIELDS",
    "WHEN_FULL",
    "CascadeChannel",
    "CsvWriter",
    "LoopChannel",
    "McapWriter",
    "Recorder",
    "TelemetryWriter",
    "open_writer",
    "pid_settings",
    "tick_json_schema",
]
