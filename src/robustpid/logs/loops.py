"""A control loop out of a log: its series on one grid, its gains, the evidence of flight.

The setpoint, measurement and command on one uniform grid, the controller's gains, and the
evidence whether the vehicle flew.

:func:`loop_signals` knows three kinds of log:

- **PX4 ULog**: the rate loops ``roll``, ``pitch``, ``yaw`` (``vehicle_rates_setpoint`` against
  ``vehicle_angular_velocity.xyz[i]``, or ``sensor_combined.gyro_rad[i]``, or
  ``vehicle_attitude``'s body rates on older logs), the attitude loops ``roll_angle``,
  ``pitch_angle``, ``yaw_angle`` (``vehicle_attitude_setpoint`` against ``vehicle_attitude``,
  quaternions turned into Euler angles), the gains from the parameters (``MC_ROLLRATE_P/I/D/FF``
  with the gain ``MC_ROLLRATE_K`` that scales P, I and D; ``MC_ROLL_P``) and the evidence of
  flight: the arming state (``vehicle_status.arming_state``, 2 is armed), the motor outputs
  (``actuator_outputs.output[i]`` in microseconds, ``actuator_motors.control[i]`` from 0 to 1) and
  the land detector;
- **robustpid's telemetry** (MCAP or CSV): a loop by its name, the gains from the run's
  configuration;
- **any other table**: the setpoint and measurement signals named (a CSV's columns, given to
  :func:`~robustpid.logs.read_log`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustpid.logs.table import Signal, SignalTable
from robustpid.telemetry import LOOP_TOPIC_PREFIX

__all__ = [
    "ATTITUDE_AXES",
    "RATE_AXES",
    "LoopSignals",
    "flight_evidence",
    "loop_names",
    "loop_signals",
    "quaternion_to_euler",
]

#: PX4's rate loops, in the order of its vectors (x, y, z).
RATE_AXES = ("roll", "pitch", "yaw")
#: PX4's attitude loops.
ATTITUDE_AXES = ("roll_angle", "pitch_angle", "yaw_angle")
#: ``vehicle_status.arming_state`` when armed (PX4: 2, in the old and the new numbering).
PX4_ARMED = 2
#: A PWM output at or below this [us] is at its minimum (PX4 disarmed 900, minimum 1000).
PWM_IDLE_US = 1000.0
#: A PWM output channel that never reaches this [us] is not a motor (an unused output is 0).
PWM_CHANNEL_US = 800.0
#: A normalised motor command at or below this (0 to 1) is at its minimum.
MOTOR_IDLE = 0.05
#: The least share of the log with the motors above their minimum to count as a flight.
FLYING_MIN_SHARE = 0.05

_PARAM_AXIS = {"roll": "ROLL", "pitch": "PITCH", "yaw": "YAW"}


@dataclass(frozen=True)
class LoopSignals:
    """One loop of a log on one uniform grid, with its gains and the evidence of flight.

    Parameters
    ----------
    axis : str
        The loop: ``"roll"`` (PX4's roll rate loop), ``"roll_angle"``, or a robustpid loop name.
    t_s : numpy.ndarray
        The grid [s], uniform.
    setpoint : numpy.ndarray
        The setpoint on the grid.
    measurement : numpy.ndarray
        The measurement on the grid.
    command : numpy.ndarray or None
        The controller's output on the grid, where the log has it.
    gains : dict of str to float
        ``kp``, ``ki``, ``kd``, ``kff`` where known (PX4: from the parameters, P, I and D
        scaled by ``MC_*RATE_K``), and ``d_cutoff_hz`` from robustpid's own logs.
    sources : dict of str to str
        The signal each series came from (``"setpoint"`` -> ``"vehicle_rates_setpoint.roll"``).
    units : str
        The setpoint's and measurement's unit (``"rad/s"``, ``"rad"``, or ``""`` unknown).
    evidence : dict of str to object
        Why ``flying`` is what it is: arming share, motor output range and the share of time at
        the minimum, the land detector's in-air share, the analysed window.
    flying : bool or None
        Whether the vehicle flew in the log, ``None`` where the log cannot tell.
    flying_reason : str
        One sentence with the figures.
    limits : tuple of (float, float) or None
        The command's limits where known (robustpid: the PID's ``output_limits``; PX4: the
        normalised torque setpoint's -1 to 1).
    """

    axis: str
    t_s: np.ndarray
    setpoint: np.ndarray
    measurement: np.ndarray
    command: np.ndarray | None
    gains: dict[str, float]
    sources: dict[str, str] = field(default_factory=dict)
    units: str = ""
    evidence: dict[str, object] = field(default_factory=dict)
    flying: bool | None = None
    flying_reason: str = ""
    limits: tuple[float, float] | None = None

    @property
    def rate_hz(self) -> float:
        """The grid's rate [Hz]."""
        return 1.0 / float(self.t_s[1] - self.t_s[0]) if self.t_s.size > 1 else math.nan


def quaternion_to_euler(q: np.ndarray) -> np.ndarray:
    """Roll, pitch and yaw [rad] (Z-Y-X, Tait-Bryan) of unit quaternions ``(w, x, y, z)``.

    Parameters
    ----------
    q : numpy.ndarray
        Shape ``(..., 4)``, scalar first (PX4's ``q[0]`` is w); normalised here.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 3)``: roll in ``[-pi, pi]``, pitch in ``[-pi/2, pi/2]``, yaw in ``[-pi, pi]``.
    """
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def loop_names(table: SignalTable) -> list[str]:
    """The loops :func:`loop_signals` can give for this table.

    Parameters
    ----------
    table : SignalTable
        A log.

    Returns
    -------
    list of str
        PX4: the rate axes it holds, then the attitude axes; robustpid telemetry: its loops;
        first ``"loop"`` where the table's metadata names a ``"setpoint"`` and a
        ``"measurement"`` signal (a CSV read with its columns named); otherwise none.
    """
    named = ["loop"] if "setpoint" in table.metadata and "measurement" in table.metadata else []
    ours = _our_loops(table)
    if ours:
        return named + ours
    if table.format == "ulog":
        found = [a for a in RATE_AXES if _rate_sources(table, a) is not None]
        found += [a for a in ATTITUDE_AXES if _attitude_available(table)]
        return named + found
    return named


#: robustpid's loops' signals: "robustpid/<loop>.<field>" (the MCAP topic without its "/")
_OURS = LOOP_TOPIC_PREFIX.lstrip("/")


def _our_loops(table: SignalTable) -> list[str]:
    loops = []
    for name in table.signals:
        if name.startswith(_OURS) and name.endswith(".setpoint"):
            loops.append(name[len(_OURS) : -len(".setpoint")])
    return sorted(loops)


def loop_signals(
    table: SignalTable,
    axis: str,
    *,
    rate_hz: float | None = None,
    setpoint: str | None = None,
    measurement: str | None = None,
    command: str | None = None,
) -> LoopSignals:
    """One loop of a log, resampled onto one uniform grid, with its gains and flight evidence.

    Parameters
    ----------
    table : SignalTable
        A log (:func:`robustpid.logs.read_log`).
    axis : str
        PX4: ``"roll"``, ``"pitch"``, ``"yaw"`` (rate loops) or ``"roll_angle"``,
        ``"pitch_angle"``, ``"yaw_angle"``; robustpid telemetry: a loop's name; a CSV read with
        its columns named: any label (``"loop"``).
    rate_hz : float or None
        The grid's rate [Hz]; ``None``: the measurement's median rate.
    setpoint, measurement, command : str or None
        Name the signals yourself (any table): these win over what the log's kind implies.

    Returns
    -------
    LoopSignals
        The loop; on a PX4 log with arming or motor data, ``flying`` says whether the vehicle
        flew and the grid covers the flight only.

    Raises
    ------
    ValueError
        For a loop the table does not hold (naming those it does), or signals that share no
        time span.
    """
    if not isinstance(axis, str) or not axis:
        raise TypeError(f"axis must be a loop's name (str), got {axis!r}")
    sources: dict[str, str]
    units = ""
    gains: dict[str, float] = {}
    limits: tuple[float, float] | None = None
    derived: dict[str, Signal] = {}
    if setpoint is not None or measurement is not None:
        if setpoint is None or measurement is None:
            raise ValueError("setpoint and measurement: name both signals, or neither")
        sources = {"setpoint": setpoint, "measurement": measurement}
        if command is not None:
            sources["command"] = command
    elif axis in _our_loops(table):
        prefix = f"{_OURS}{axis}."
        sources = {"setpoint": prefix + "setpoint", "measurement": prefix + "measurement"}
        if prefix + "command" in table:
            sources["command"] = prefix + "command"
        gains, limits = _config_gains(table.metadata.get("config"), axis)
    elif table.format == "ulog" and axis in RATE_AXES:
        found = _rate_sources(table, axis)
        if found is None:
            raise ValueError(
                f"{table.source}: no rate setpoint and body rate for {axis} (needs "
                "vehicle_rates_setpoint and vehicle_angular_velocity or sensor_combined)"
            )
        sources = found
        units = "rad/s"
        gains = _px4_rate_gains(table.params, axis)
        limits = (-1.0, 1.0) if "command" in sources else None  # normalised torque
    elif table.format == "ulog" and axis in ATTITUDE_AXES:
        derived = _attitude_signals(table, axis)
        sources = {k: s.name for k, s in derived.items()}
        units = "rad"
        p = table.params.get(f"MC_{_PARAM_AXIS[axis.split('_')[0]]}_P")
        gains = {"kp": float(p)} if p is not None else {}
    elif "setpoint" in table.metadata and "measurement" in table.metadata:
        sources = {
            r: table.metadata[r]
            for r in ("setpoint", "measurement", "command")
            if r in table.metadata
        }
    else:
        available = loop_names(table)
        raise ValueError(
            f"{table.source}: no loop {axis!r}; "
            + (f"it holds {', '.join(available)}" if available else _how_to_name(table))
        )
    made = {s.name for s in derived.values()}
    for role, name in sources.items():
        if name not in table and name not in made:
            raise ValueError(f"{table.source}: no signal {name!r} for the {role}")
    view = SignalTable(
        table.format, table.source, {**table.signals, **{s.name: s for s in derived.values()}}
    )
    evidence: dict[str, object] = {}
    flying: bool | None = None
    flying_reason = "the log holds no arming state or motor outputs to tell whether it flew"
    start = stop = None
    if table.format == "ulog":
        flying, flying_reason, evidence, window = flight_evidence(table)
        if flying and window is not None:
            start, stop = window
            evidence["analysed_s"] = [start, stop]
    if rate_hz is None:
        dt = view[sources["measurement"]].median_dt_s()
        rate_hz = 1.0 / dt if dt else None
    t, values = view.resample(sources.values(), rate_hz, start_s=start, stop_s=stop)
    cmd = values[sources["command"]] if "command" in sources else None
    return LoopSignals(
        axis=axis,
        t_s=t,
        setpoint=values[sources["setpoint"]],
        measurement=values[sources["measurement"]],
        command=cmd,
        gains=gains,
        sources=sources,
        units=units,
        evidence=evidence,
        flying=flying,
        flying_reason=flying_reason,
        limits=limits,
    )


def _how_to_name(table: SignalTable) -> str:
    if table.format == "csv":
        return "name its columns with --setpoint COL --measurement COL (setpoint=, measurement=)"
    return "name the signals with setpoint= and measurement="


# --------------------------------------------------------------------------------- PX4


def _rate_sources(table: SignalTable, axis: str) -> dict[str, str] | None:
    i = RATE_AXES.index(axis)
    sp = f"vehicle_rates_setpoint.{axis}"
    if sp not in table:
        return None
    for meas in (
        f"vehicle_angular_velocity.xyz[{i}]",
        f"sensor_combined.gyro_rad[{i}]",
        f"vehicle_attitude.{axis}speed",
    ):
        if meas in table:
            break
    else:
        return None
    out = {"setpoint": sp, "measurement": meas}
    for cmd in (f"vehicle_torque_setpoint.xyz[{i}]", f"actuator_controls_0.control[{i}]"):
        if cmd in table:
            out["command"] = cmd
            break
    return out


def _px4_rate_gains(params: Mapping[str, float], axis: str) -> dict[str, float]:
    # PX4's rate controller: output = K (P e + I integral(e) + D de/dt) + FF setpoint
    name = f"MC_{_PARAM_AXIS[axis]}RATE_"
    k = float(params.get(name + "K", 1.0))
    gains = {}
    for key, param in (("kp", "P"), ("ki", "I"), ("kd", "D")):
        if name + param in params:
            gains[key] = k * float(params[name + param])
    if name + "FF" in params:
        gains["kff"] = float(params[name + "FF"])
    return gains


def _attitude_available(table: SignalTable) -> bool:
    has_q = all(f"vehicle_attitude.q[{i}]" in table for i in range(4))
    has_sp = all(f"vehicle_attitude_setpoint.q_d[{i}]" in table for i in range(4)) or (
        "vehicle_attitude_setpoint.roll_body" in table
    )
    return has_q and has_sp


def _attitude_signals(table: SignalTable, axis: str) -> dict[str, Signal]:
    if not _attitude_available(table):
        raise ValueError(
            f"{table.source}: no attitude setpoint and attitude for {axis} (needs "
            "vehicle_attitude_setpoint and vehicle_attitude.q)"
        )
    j = ATTITUDE_AXES.index(axis)
    name = axis.split("_")[0]

    def euler(topic: str, field_: str) -> Signal:
        parts = [table[f"{topic}.{field_}[{i}]"] for i in range(4)]
        t = parts[0].t_s
        angle = quaternion_to_euler(np.stack([p.values for p in parts], axis=-1))[:, j]
        if j == 2:
            angle = np.unwrap(angle)  # yaw: no jump at +-pi inside the grid
        return Signal(f"{topic}.{name}", t, angle)

    measured = euler("vehicle_attitude", "q")
    if all(f"vehicle_attitude_setpoint.q_d[{i}]" in table for i in range(4)):
        wanted = euler("vehicle_attitude_setpoint", "q_d")
    else:
        body = table[f"vehicle_attitude_setpoint.{name}_body"]
        values = np.unwrap(body.values) if j == 2 else body.values
        wanted = Signal(f"vehicle_attitude_setpoint.{name}", body.t_s, values)
    return {"setpoint": wanted, "measurement": measured}


def _held_share(sig: Signal, predicate: np.ndarray, span: tuple[float, float]) -> float:
    # the share of the span for which the held (zero-order) value satisfies the predicate
    t = np.clip(np.append(sig.t_s, span[1]), span[0], span[1])
    dur = np.diff(t)
    total = span[1] - span[0]
    return float(dur[predicate].sum() / total) if total > 0 else float(predicate.mean())


def _intervals(sig: Signal, predicate: np.ndarray, end_s: float) -> Iterator[tuple[float, float]]:
    # the intervals over which the held value satisfies the predicate (the last one to end_s)
    t = sig.t_s
    for i in np.flatnonzero(predicate):
        yield float(t[i]), float(t[i + 1]) if i + 1 < t.size else max(float(t[i]), end_s)


def flight_evidence(
    table: SignalTable,
) -> tuple[bool | None, str, dict[str, object], tuple[float, float] | None]:
    """Whether a PX4 log's vehicle flew: from its arming state, motor outputs and land detector.

    Parameters
    ----------
    table : SignalTable
        A ULog's table.

    Returns
    -------
    tuple
        ``(flying, reason, evidence, window)``: ``flying`` is ``False`` when the vehicle never
        armed or its motors stayed at their minimum, ``True`` when it armed and the motors ran
        above their minimum for at least :data:`FLYING_MIN_SHARE` of the log, ``None`` without
        the data; ``reason`` one sentence with the figures; ``evidence`` the figures; ``window``
        the flight's first and last time [s] (armed with the motors running, and in the air
        where the land detector says so), or ``None``.
    """
    span = table.log_span_s or (0.0, 0.0)
    ev: dict[str, object] = {"log_s": span[1] - span[0]}
    facts: list[str] = []
    armed_share: float | None = None
    armed_window: list[tuple[float, float]] = []
    if "vehicle_status.arming_state" in table:
        status = table["vehicle_status.arming_state"]
        armed = status.values == PX4_ARMED
        armed_share = _held_share(status, armed, span)
        states = sorted({int(x) for x in status.values if np.isfinite(x)})
        ev["arming_states"] = states
        ev["armed_share"] = armed_share
        ev["arming_messages"] = len(status)
        armed_window = list(_intervals(status, armed, span[1]))
        facts.append(
            f"armed {100 * armed_share:.0f}% of the {span[1] - span[0]:.0f} s log "
            f"(vehicle_status.arming_state took {states} in {len(status)} messages; 2 is armed)"
        )
    elif "actuator_armed.armed" in table:
        arm = table["actuator_armed.armed"]
        armed = arm.values > 0.5
        armed_share = _held_share(arm, armed, span)
        ev["armed_share"] = armed_share
        armed_window = list(_intervals(arm, armed, span[1]))
        facts.append(f"armed {100 * armed_share:.0f}% of the log (actuator_armed.armed)")
    motors = _motor_evidence(table, span)
    running_window: list[tuple[float, float]] = []
    if motors is not None:
        ev.update(motors["evidence"])
        facts.append(motors["fact"])
        running_window = motors["running"]
    in_air: list[tuple[float, float]] = []
    if "vehicle_land_detected.landed" in table:
        land = table["vehicle_land_detected.landed"]
        air = land.values < 0.5
        share = _held_share(land, air, span)
        ev["in_air_share"] = share
        in_air = list(_intervals(land, air, span[1]))
        facts.append(f"in the air {100 * share:.0f}% of the log (vehicle_land_detected)")
    if armed_share is None and motors is None:
        return (
            None,
            "the log holds no arming state or motor outputs to tell whether it flew",
            ev,
            None,
        )
    reason = "; ".join(facts)
    if armed_share is not None and armed_share == 0.0:
        return False, f"the vehicle never armed: {reason}", ev, None
    if motors is not None and motors["running_share"] < FLYING_MIN_SHARE:
        return False, f"the motors stayed at their minimum: {reason}", ev, None
    if in_air and "in_air_share" in ev and ev["in_air_share"] == 0.0:
        return False, f"the land detector never saw it in the air: {reason}", ev, None
    pieces = in_air or running_window or armed_window
    window = (min(a for a, _ in pieces), max(b for _, b in pieces)) if pieces else None
    if armed_window and window is not None:
        lo = max(window[0], min(a for a, _ in armed_window))
        hi = min(window[1], max(b for _, b in armed_window))
        window = (lo, hi) if hi > lo else window
    return True, f"it flew: {reason}", ev, window


def _motor_evidence(table: SignalTable, span: tuple[float, float]) -> dict[str, Any] | None:
    # actuator_motors (0..1, NaN unused) or actuator_outputs (PWM [us], 0 unused)
    names = [n for n in table.names("actuator_motors.control[")]
    sigs = [table[n] for n in names if np.isfinite(table[n].values).any()]
    sigs = [s for s in sigs if np.nanmax(s.values) > 0 or np.nanmin(s.values) < 0] or sigs[:0]
    if sigs:
        return _motors(sigs, span, MOTOR_IDLE, "actuator_motors.control", "", 3)
    names = [n for n in table.names("actuator_outputs.output[")]
    sigs = [table[n] for n in names if np.nanmax(table[n].values, initial=0.0) >= PWM_CHANNEL_US]
    if sigs:
        return _motors(sigs, span, PWM_IDLE_US, "actuator_outputs.output", " us", 0)
    return None


def _motors(
    sigs: list[Signal], span: tuple[float, float], idle: float, what: str, unit: str, digits: int
) -> dict[str, Any]:
    # on the first signal's times: running = the mean of the channels above the idle value
    t = sigs[0].t_s
    stack = np.stack([np.interp(t, s.t_s, np.nan_to_num(s.values)) for s in sigs])
    mean = stack.mean(axis=0)
    running = mean > idle
    ref = Signal(sigs[0].name, t, mean)
    running_share = _held_share(ref, running, span)
    at_min = float(np.mean(np.all(stack <= idle, axis=0)))
    lo, hi = float(np.nanmin(stack)), float(np.nanmax(stack))
    fact = (
        f"{len(sigs)} motor outputs ({what}) from {lo:.{digits}f} to {hi:.{digits}f}{unit}, all at "
        f"their minimum (<= {idle:g}{unit}) in {100 * at_min:.0f}% of {t.size} samples"
    )
    return {
        "evidence": {
            "motor_signal": what,
            "motor_channels": len(sigs),
            "motor_min": lo,
            "motor_max": hi,
            "motor_idle_threshold": idle,
            "motors_at_minimum_share": at_min,
            "motors_running_share": running_share,
        },
        "fact": fact,
        "running_share": running_share,
        "running": list(_intervals(ref, running, span[1])),
    }


# --------------------------------------------------------------------------------- ours


def _config_gains(
    config: str | None, loop: str
) -> tuple[dict[str, float], tuple[float, float] | None]:
    # the loop's kp/ki/kd (and kff) and output_limits from robustpid's configuration JSON: the
    # dict named after the loop, or whose "name" is the loop; else the only dict with gains
    if not config:
        return {}, None
    try:
        data = json.loads(config)
    except ValueError:
        return {}, None
    found: list[tuple[bool, dict[str, Any]]] = []

    def walk(node: object, key: str | None) -> None:
        if isinstance(node, dict):
            if any(g in node for g in ("kp", "ki", "kd")):
                named = key == loop or node.get("name") == loop or node.get("loop") == loop
                found.append((named, node))
            for k, v in node.items():
                walk(v, str(k))
        elif isinstance(node, list):
            for v in node:
                walk(v, key)

    walk(data, None)
    named = [d for ok, d in found if ok]
    chosen = named[0] if named else (found[0][1] if len(found) == 1 else None)
    if chosen is None:
        return {}, None
    out = {}
    # (the D filter's cutoff too: tune_from_log judges the current gains with it)
    names = {
        "kp": "kp",
        "ki": "ki",
        "kd": "kd",
        "kff": "kff",
        "d_cutoff_hz": "derivative_cutoff_hz",
    }
    for key, name in names.items():
        val = chosen.get(name)
        if isinstance(val, (int, float)) and not isinstance(val, bool) and math.isfinite(val):
            out[key] = float(val)
    lim = chosen.get("output_limits")
    limits = None
    if isinstance(lim, list) and len(lim) == 2 and all(isinstance(x, (int, float)) for x in lim):
        lo, hi = float(lim[0]), float(lim[1])
        limits = (lo, hi) if math.isfinite(lo) and math.isfinite(hi) and hi > lo else None
    return out, limits
