"""What one tick of one loop is, in a telemetry file: the fields, their JSON Schema, the names.

Standard library only. A *loop* is one PID with a name (``pid``, ``roll_rate``,
``altitude.velocity``: letters, digits, ``_`` and ``.``); per tick it has the fields of
:data:`TICK_FIELDS`, in that order. The MCAP writer puts each loop on the topic
``LOOP_TOPIC_PREFIX + loop`` with the schema :data:`SCHEMA_NAME` (:func:`tick_json_schema`);
the CSV writer writes one row per loop per tick.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any

__all__ = [
    "CSV_HEADER",
    "LOOP_TOPIC_PREFIX",
    "SCHEMA_NAME",
    "TICK_FIELDS",
    "check_loop_name",
    "config_json",
    "tick_json_schema",
]

#: The fields of one tick of one loop, in the order every file writes them.
TICK_FIELDS: tuple[str, ...] = (
    "t_s",
    "dt_s",
    "setpoint",
    "measurement",
    "p",
    "i",
    "d",
    "ff",
    "command",
    "saturated",
    "slew_limited",
    "fault",
    "fault_count",
)

#: An MCAP topic is this prefix and the loop's name (``/robustpid/roll_rate``).
LOOP_TOPIC_PREFIX = "/robustpid/"

#: The name of the JSON Schema of :data:`TICK_FIELDS` in an MCAP file.
SCHEMA_NAME = "robustpid.LoopTick"

#: The header row of a CSV telemetry file: the loop's name, then :data:`TICK_FIELDS`.
CSV_HEADER: tuple[str, ...] = ("loop", *TICK_FIELDS)

_FLOAT_FIELDS = TICK_FIELDS[:9]
_LOOP_NAME = re.compile(r"[A-Za-z0-9_.]+")

_DESCRIPTIONS = {
    "t_s": "time of the tick [s]",
    "dt_s": "the interval given to the PID's update [s]",
    "setpoint": "the setpoint [measurement units]",
    "measurement": "the measurement [measurement units]",
    "p": "proportional term [command units]",
    "i": "integral term [command units]",
    "d": "derivative term [command units]",
    "ff": "feed-forward term [command units]",
    "command": "the command returned, after the limits and the slew limit [command units]",
    "saturated": "the command was held at a bound (an output limit or the slew limit)",
    "slew_limited": "the slew limit changed the command",
    "fault": "the fault of this tick's sample (the PID's last_fault), or empty when none",
    "fault_count": "the PID's fault count after this tick",
}


def tick_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of one tick's message, named :data:`SCHEMA_NAME`.

    The float fields are typed ``"number"`` alone, not ``["number", "null"]``: a non-finite
    value is written as ``null`` (JSON has no NaN), which the descriptions say, and a single
    type is what viewers that build their field list from the schema (Foxglove) read.
    """
    props: dict[str, Any] = {}
    for name in TICK_FIELDS:
        if name in _FLOAT_FIELDS:
            kind = "number"
            note = " (null when not finite)"
        elif name in ("saturated", "slew_limited"):
            kind, note = "boolean", ""
        elif name == "fault":
            kind, note = "string", ""
        else:
            kind, note = "integer", ""
        props[name] = {"type": kind, "description": _DESCRIPTIONS[name] + note}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": SCHEMA_NAME,
        "description": "One tick of one robustpid control loop",
        "type": "object",
        "properties": props,
        "required": list(TICK_FIELDS),
    }


def check_loop_name(name: object) -> str:
    """Return ``name`` if it is a loop's name: letters, digits, ``_`` and ``.``, not empty.

    Parameters
    ----------
    name : object
        The proposed name.

    Raises
    ------
    TypeError
        If it is not a string.
    ValueError
        If it is empty or holds another character.
    """
    if not isinstance(name, str):
        raise TypeError(f"loop name must be a str, got {name!r} ({type(name).__name__})")
    if not _LOOP_NAME.fullmatch(name):
        raise ValueError(
            f"loop name must be letters, digits, '_' and '.' (at least one), got {name!r}"
        )
    return name


def _plain(value: object, where: str) -> Any:
    # value as standard JSON data: non-finite floats -> None, tuples -> lists, keys -> str
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: keys must be strings, got {k!r}")
            out[k] = _plain(v, f"{where}[{k!r}]")
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if hasattr(value, "__float__") and not isinstance(value, complex):  # numpy scalars
        if getattr(getattr(value, "dtype", None), "kind", None) == "b":
            return bool(value)
        if getattr(getattr(value, "dtype", None), "kind", None) in ("i", "u"):
            return int(value)  # type: ignore[call-overload]
        return _plain(float(value), where)
    raise TypeError(
        f"{where} must be JSON data (numbers, strings, bools, None, lists, dicts), got "
        f"{value!r} ({type(value).__name__})"
    )


def config_json(config: Mapping[str, Any] | None) -> str:
    """A run's configuration as one line of standard JSON (non-finite numbers as ``null``).

    Parameters
    ----------
    config : mapping or None
        Gains, limits, rig, ...: JSON data with string keys; ``None`` is ``{}``.

    Raises
    ------
    TypeError
        If ``config`` is not a mapping, or holds something that is not JSON data.
    """
    if config is None:
        config = {}
    if not isinstance(config, Mapping):
        raise TypeError(f"config must be a mapping (a dict) or None, got {config!r}")
    return json.dumps(_plain(config, "config"), allow_nan=False, separators=(",", ":"))
