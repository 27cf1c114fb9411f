"""robustpid.logs: the readers on files the tests write, resampling, dropouts, PX4's loops.

The real PX4 logs of ``../shared/data/ulog`` are read where they are (skipped without them).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyulog")
pytest.importorskip("mcap")

import logfiles
from robustpid.logs import (
    FORMATS,
    LogError,
    Signal,
    SignalTable,
    detect_format,
    flight_evidence,
    loop_names,
    loop_signals,
    quaternion_to_euler,
    read_log,
)

SHARED_ULOG = (
    Path(os.environ.get("ROBUSTPID_SHARED", Path(__file__).resolve().parents[2] / "shared"))
    / "data"
    / "ulog"
)


def shared_log(name: str) -> Path:
    path = SHARED_ULOG / name
    if not path.exists():
        pytest.skip("../shared/data/ulog is not beside this checkout")
    return path


# ------------------------------------------------------------------------- the table


def test_a_signal_refuses_times_that_go_back_or_lengths_that_differ() -> None:
    with pytest.raises(ValueError, match="non-decreasing"):
        Signal("x", np.array([0.0, 2.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="same length"):
        Signal("x", np.array([0.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        Signal("x", np.array([0.0, np.nan]), np.zeros(2))
    s = Signal("x", [0.0, 1.0, 1.0, 2.0], [1, 2, 3, np.nan])  # equal times are allowed
    assert s.t_s.dtype == np.float64 and len(s.finite()) == 2  # merged, NaN dropped


def _table(**series: tuple[np.ndarray, np.ndarray]) -> SignalTable:
    return SignalTable("csv", "t.csv", {k: Signal(k, t, v) for k, (t, v) in series.items()})


def test_resampling_matches_an_analytic_signal_and_never_extrapolates() -> None:
    rng = np.random.default_rng(1)
    # 1 kHz with jitter, and a second signal that starts later and ends earlier
    t1 = np.sort(np.arange(0.0, 5.0, 1e-3) + rng.uniform(-2e-4, 2e-4, 5000))
    t2 = np.arange(0.7, 4.2, 2e-3)
    f = lambda t: np.sin(2 * np.pi * 3.0 * t)  # noqa: E731
    table = _table(a=(t1, f(t1)), b=(t2, np.cos(t2)))
    t, v = table.resample(["a", "b"], 200.0)
    assert t[0] >= 0.7 and t[-1] <= t2[-1] + 1e-12  # inside both spans
    assert np.allclose(np.diff(t), 1 / 200.0)
    # linear interpolation's bound: h^2 / 8 max|f''| with h <= 1.4 ms
    bound = (1.4e-3) ** 2 / 8 * (2 * np.pi * 3.0) ** 2
    assert np.max(np.abs(v["a"] - f(t))) < bound
    assert np.max(np.abs(v["b"] - np.cos(t))) < (2e-3) ** 2 / 8
    # the default rate is the fastest signal's
    t_default, _ = table.resample(["a", "b"])
    assert abs(1 / np.median(np.diff(t_default)) - 1000.0) < 5
    # a window cuts it; a window outside the data is refused
    t_cut, _ = table.resample(["a"], 100.0, start_s=1.0, stop_s=2.0)
    assert t_cut[0] == pytest.approx(1.0) and t_cut[-1] <= 2.0
    with pytest.raises(ValueError, match="share no time span"):
        table.resample(["a"], 100.0, start_s=6.0)
    with pytest.raises(KeyError, match="no signal 'c'"):
        table.resample(["c"])


def test_resampling_leaves_out_nan_samples() -> None:
    t = np.arange(0.0, 1.0, 0.01)
    v = 2.0 * t
    v[40:45] = np.nan
    out_t, out = _table(a=(t, v)).resample(["a"], 50.0)
    assert np.all(np.isfinite(out["a"]))
    assert np.allclose(out["a"], 2.0 * out_t)  # a straight line interpolates exactly


def test_the_gap_report_counts_the_dropouts_their_longest_and_their_share() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    keep = ~(((t > 2.0) & (t < 2.5)) | ((t > 6.0) & (t < 6.2)))
    table = _table(a=(t[keep], np.zeros(keep.sum())))
    report = table.gaps("a")
    assert report.count == 2
    assert report.median_dt_s == pytest.approx(0.01)
    assert report.longest_s == pytest.approx(0.51, abs=0.011)
    assert report.share == pytest.approx((0.51 + 0.21) / 9.99, abs=0.003)
    assert "2 dropout(s)" in report.format()
    json.dumps(report.to_dict(), allow_nan=False)
    assert table.gaps("a", factor=100.0).count == 0
    with pytest.raises(ValueError, match="factor"):
        table.gaps("a", factor=0.5)


# ----------------------------------------------------------------------- detection


def test_the_format_is_told_by_the_files_content(tmp_path: Path) -> None:
    ulog = logfiles.px4_log(tmp_path / "flight.bin", armed=True, motors_us=1500)
    mcap = logfiles.write_our_mcap(tmp_path / "run.dat", seconds=1.0)
    csv = tmp_path / "data.log"
    csv.write_text("t,a\n0,1\n1,2\n")
    assert detect_format(ulog) == "ulog"  # by the magic bytes, whatever the name
    assert detect_format(mcap) == "mcap"
    assert detect_format(csv) == "csv"
    junk = tmp_path / "junk.ulg"
    junk.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(LogError, match="unknown log format"):
        detect_format(junk)
    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    with pytest.raises(LogError, match="empty"):
        read_log(empty)
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "missing.ulg")
    with pytest.raises(ValueError, match="fmt"):
        read_log(csv, fmt="xls")
    assert set(FORMATS) == {"ulog", "mcap", "rosbag2", "csv"}


# ----------------------------------------------------------------------------- ULog


def test_ulog_topics_instances_arrays_and_parameters(tmp_path: Path) -> None:
    table = read_log(logfiles.px4_log(tmp_path / "f.ulg", armed=True, motors_us=1500))
    assert table.format == "ulog"
    assert "vehicle_angular_velocity.xyz[2]" in table  # an array field, indexed
    assert "sensor_gyro.x" in table and "sensor_gyro[1].x" in table  # two instances
    assert table.params["MC_ROLLRATE_P"] == pytest.approx(0.15)
    assert table.params["SYS_AUTOSTART"] == 4001.0  # an integer parameter
    rates = table["vehicle_rates_setpoint.roll"]
    assert rates.t_s[0] == pytest.approx(0.0) and rates.duration_s == pytest.approx(20.0, 0.01)


def test_a_truncated_ulog_is_a_one_line_error(tmp_path: Path) -> None:
    path = logfiles.px4_log(tmp_path / "f.ulg", armed=True, motors_us=1500)
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(path.read_bytes()[:30])  # the header and a part of the first message
    with pytest.raises(LogError) as info:
        read_log(cut)
    assert "cut.ulg" in str(info.value) and "\n" not in str(info.value)


def test_px4_rate_loop_gains_scale_p_i_d_by_k(tmp_path: Path) -> None:
    table = read_log(logfiles.px4_log(tmp_path / "f.ulg", armed=True, motors_us=1500))
    loop = loop_signals(table, "roll")
    assert loop.sources == {
        "setpoint": "vehicle_rates_setpoint.roll",
        "measurement": "vehicle_angular_velocity.xyz[0]",
    }
    # output = K (P e + I int e + D de) + FF sp, K = 2 in this log
    assert loop.gains == pytest.approx({"kp": 0.3, "ki": 0.4, "kd": 0.006, "kff": 0.0}, rel=1e-6)
    assert loop.units == "rad/s" and loop.rate_hz == pytest.approx(250.0, rel=1e-3)
    assert loop_signals(table, "pitch").gains == pytest.approx({"kp": 0.14})
    assert loop_names(table)[:3] == ["roll", "pitch", "yaw"]
    with pytest.raises(ValueError, match=r"no loop 'roll_rate'.*roll, pitch, yaw"):
        loop_signals(table, "roll_rate")


def test_px4_attitude_loops_from_quaternions(tmp_path: Path) -> None:
    table = read_log(logfiles.px4_log(tmp_path / "f.ulg", armed=True, motors_us=1500))
    roll = loop_signals(table, "roll_angle")
    assert roll.units == "rad" and roll.gains == pytest.approx({"kp": 6.5})
    assert roll.sources == {
        "setpoint": "vehicle_attitude_setpoint.roll",
        "measurement": "vehicle_attitude.roll",
    }
    assert np.allclose(roll.measurement, 0.1 * np.sin(roll.t_s), atol=1e-6)
    assert np.allclose(roll.setpoint, 0.1 * np.sin(roll.t_s + 0.05), atol=1e-6)
    yaw = loop_signals(table, "yaw_angle")  # 1.5 turns: unwrapped, no jump at +-pi
    assert np.allclose(yaw.measurement, 3 * np.pi * yaw.t_s / 20.0, atol=1e-5)
    assert "roll_angle" in loop_names(table)


def test_a_vehicle_that_never_armed_did_not_fly(tmp_path: Path) -> None:
    table = read_log(logfiles.px4_log(tmp_path / "bench.ulg", armed=False, motors_us=900))
    flying, reason, evidence, window = flight_evidence(table)
    assert flying is False and window is None
    assert "never armed" in reason and "900" in reason
    assert evidence["armed_share"] == 0.0 and evidence["motors_at_minimum_share"] == 1.0
    loop = loop_signals(table, "roll")
    assert loop.flying is False and loop.flying_reason == reason


def test_armed_with_idle_motors_did_not_fly_and_a_flight_is_seen(tmp_path: Path) -> None:
    idle = read_log(logfiles.px4_log(tmp_path / "idle.ulg", armed=True, motors_us=1000))
    flying, reason, _, _ = flight_evidence(idle)
    assert flying is False and "minimum" in reason
    flew = read_log(logfiles.px4_log(tmp_path / "flew.ulg", armed=True, motors_us=1450))
    flying, reason, evidence, window = flight_evidence(flew)
    assert flying is True and "armed 100%" in reason and "1450" in reason
    assert window is not None and window[1] - window[0] > 19.0
    assert evidence["motors_running_share"] == pytest.approx(1.0, abs=0.01)


def test_quaternions_to_euler_angles() -> None:
    def q(axis: str, angle: float) -> list[float]:
        c, s = math.cos(angle / 2), math.sin(angle / 2)
        return {"x": [c, s, 0, 0], "y": [c, 0, s, 0], "z": [c, 0, 0, s]}[axis]

    assert quaternion_to_euler(np.array(q("x", 0.3))) == pytest.approx([0.3, 0, 0], abs=1e-12)
    assert quaternion_to_euler(np.array(q("y", -0.4))) == pytest.approx([0, -0.4, 0], abs=1e-12)
    assert quaternion_to_euler(np.array(q("z", 2.5))) == pytest.approx([0, 0, 2.5], abs=1e-12)
    # yaw then roll (Z-Y-X): the product q_z * q_x
    w1, x1, y1, z1 = q("z", 0.7)
    w2, x2, y2, z2 = q("x", 0.2)
    prod = [
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ]
    assert quaternion_to_euler(2.0 * np.array(prod)) == pytest.approx([0.2, 0, 0.7], abs=1e-12)


# ----------------------------------------------------------------------------- MCAP


def test_our_mcap_gives_each_loop_its_tick_fields_and_the_config(tmp_path: Path) -> None:
    table = read_log(logfiles.write_our_mcap(tmp_path / "run.mcap", seconds=2.0))
    assert table.format == "mcap"
    for f in ("setpoint", "measurement", "command", "p", "d", "saturated", "fault_count"):
        assert f"robustpid/roll_rate.{f}" in table
    assert "robustpid/roll_rate.fault" not in table  # a string
    d = table["robustpid/roll_rate.d"]
    assert np.isnan(d.values[5]) and np.isfinite(np.delete(d.values, 5)).all()  # null -> NaN
    sp = table["robustpid/roll_rate.setpoint"]
    t, setpoint, _, _ = logfiles.simulated_loop(seconds=2.0)
    assert np.allclose(sp.t_s, t) and np.allclose(sp.values, setpoint)  # at the ticks' t_s
    assert json.loads(table.metadata["config"]) == logfiles.CONFIG
    loop = loop_signals(table, "roll_rate")
    assert loop.gains == {"kp": 0.15, "ki": 0.2, "kd": 0.003}
    assert loop.command is not None and loop.flying is None
    assert loop_names(table) == ["roll_rate"]


def test_others_json_channels_are_flattened_and_other_encodings_skipped(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "theirs.mcap"
    start = 1_700_000_000_000_000_000  # epoch nanoseconds, as most recorders write
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        js = w.register_schema("Imu", "jsonschema", b"{}")
        imu = w.register_channel("/imu", "json", js)
        pb = w.register_schema("Pose", "protobuf", b"\x00")
        pose = w.register_channel("/pose", "protobuf", pb)
        for k in range(100):
            msg = {
                "angular_velocity": {"x": 0.01 * k, "y": -0.01 * k, "z": 0.0},
                "covariance": [1.0, 2.0, 3.0],
                "frame": "imu_link",
                "ok": True,
            }
            ns = start + k * 10_000_000
            w.add_message(imu, log_time=ns, publish_time=ns, data=json.dumps(msg).encode())
            w.add_message(pose, log_time=ns, publish_time=ns, data=b"\x08\x01")
        w.finish()
    table = read_log(path)
    x = table["imu.angular_velocity.x"]
    assert x.t_s[0] == 0.0 and x.t_s[-1] == pytest.approx(0.99)
    assert np.allclose(x.values, 0.01 * np.arange(100))
    assert "imu.covariance[2]" in table and table["imu.ok"].values[0] == 1.0
    assert "imu.frame" not in table  # a string
    assert not any(n.startswith("pose") for n in table.signals)
    assert any("/pose skipped" in n and "protobuf" in n for n in table.notes)


def test_a_killed_writers_mcap_reads_up_to_its_last_complete_chunk(tmp_path: Path) -> None:
    path = logfiles.write_our_mcap(tmp_path / "run.mcap", seconds=4.0, chunk_size=20_000)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    table = read_log(cut)
    sp = table["robustpid/roll_rate.setpoint"]
    assert 0.5 < sp.duration_s < 3.5  # some of the run, not all of it
    assert any("ends inside a record" in n for n in table.notes)
    head = tmp_path / "head.mcap"
    head.write_bytes(data[:30])
    with pytest.raises(LogError, match=r"head\.mcap"):
        read_log(head)


# ---------------------------------------------------------------------------- ROS 2


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_ros2_bag_gives_numeric_fields_at_the_header_stamps(tmp_path: Path, storage: str) -> None:
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    Imu = store.types["sensor_msgs/msg/Imu"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    Quat = store.types["geometry_msgs/msg/Quaternion"]
    Vec = store.types["geometry_msgs/msg/Vector3"]
    Float = store.types["std_msgs/msg/Float64"]
    bag = tmp_path / "bag"
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(bag, version=8, storage_plugin=plugin) as writer:
        imu = writer.add_connection("/imu", Imu.__msgtype__, typestore=store)
        cmd = writer.add_connection("/cmd", Float.__msgtype__, typestore=store)
        for k in range(50):
            stamp = 1000 * 10**9 + k * 20_000_000  # 50 Hz, on the sensor's clock
            msg = Imu(
                header=Header(stamp=Time(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id="i"),
                orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.zeros(9),
                angular_velocity=Vec(x=0.1 * k, y=0.0, z=-0.1 * k),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=Vec(x=0.0, y=0.0, z=9.81),
                linear_acceleration_covariance=np.zeros(9),
            )
            received = 5 * 10**9 + k * 20_000_000 + 3_000_000
            writer.write(imu, received, store.serialize_cdr(msg, Imu.__msgtype__))
            writer.write(cmd, received, store.serialize_cdr(Float(data=2.0 * k), Float.__msgtype__))
    assert detect_format(bag) == "rosbag2"
    table = read_log(bag)
    assert table.format == "rosbag2"
    w = table["imu.angular_velocity.z"]
    assert np.allclose(w.values, -0.1 * np.arange(50))
    assert np.allclose(np.diff(w.t_s), 0.02)  # the header stamps' spacing
    assert "imu.orientation_covariance[8]" in table and "cmd.data" in table
    assert any("header stamps" in n for n in table.notes)
    # a bag's .db3 or .mcap with its metadata.yaml beside it is the bag, read as the bag
    (storage_file,) = bag.glob("*.db3" if storage == "sqlite3" else "*.mcap")
    assert detect_format(storage_file) == "rosbag2"
    assert np.allclose(read_log(storage_file)["cmd.data"].values, 2.0 * np.arange(50))


# ------------------------------------------------------------------------------ CSV


def _their_csv(path: Path, unit: str) -> Path:
    t, sp, y, _ = logfiles.simulated_loop(seconds=2.0, rate_hz=200.0)
    scale = {"s": 1.0, "us": 1e6}[unit]
    name = {"s": "time", "us": "timestamp"}[unit]
    offset = 12.5 if unit == "s" else 1_700_000_000_000_000
    rows = [f"{name},rate_sp,gyro,label"]
    rows += [
        f"{offset + x * scale!r},{a!r},{b!r},ok"
        for x, a, b in zip(t.tolist(), sp.tolist(), y.tolist(), strict=True)
    ]
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("unit", ["s", "us"])
def test_csv_time_in_seconds_or_microseconds(tmp_path: Path, unit: str) -> None:
    path = _their_csv(tmp_path / f"log_{unit}.csv", unit)
    table = read_log(path, setpoint="rate_sp", measurement="gyro")
    t, sp, y, _ = logfiles.simulated_loop(seconds=2.0, rate_hz=200.0)
    gyro = table["gyro"]
    assert np.allclose(gyro.t_s, t, atol=1e-6) and np.allclose(gyro.values, y)
    assert table.metadata["time_unit"] == unit
    assert "label" not in table and any("'label' is not numeric" in n for n in table.notes)
    loop = loop_signals(table, "loop")
    assert loop.sources == {"setpoint": "rate_sp", "measurement": "gyro"}
    assert np.allclose(loop.setpoint, sp[: loop.setpoint.size], atol=1e-9)
    assert loop_names(table) == ["loop"]


def test_csv_time_unit_from_its_step_and_a_named_column(tmp_path: Path) -> None:
    path = tmp_path / "x.csv"
    path.write_text("clock,a\n" + "".join(f"{1000 + 2000 * k},{k}\n" for k in range(20)))
    table = read_log(path, time="clock")  # no unit in the name: a step of 2000 is microseconds
    assert np.allclose(np.diff(table["a"].t_s), 2e-3)
    assert any("median step" in n for n in table.notes)
    ms = read_log(path, time="clock", time_unit="ms")
    assert np.allclose(np.diff(ms["a"].t_s), 2.0)


def test_a_missing_csv_column_is_named_with_the_columns_there(tmp_path: Path) -> None:
    path = _their_csv(tmp_path / "log.csv", "s")
    with pytest.raises(LogError, match=r"no column 'roll' \(columns: time, rate_sp, gyro"):
        read_log(path, setpoint="roll", measurement="gyro")
    with pytest.raises(ValueError, match="CSV options"):
        read_log(logfiles.write_our_mcap(tmp_path / "r.mcap", seconds=0.5), time="t")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,a\n0,1\n1,2,3\n2,3\n")
    with pytest.raises(LogError, match="row 3 has 3 cells"):
        read_log(bad)


def test_our_telemetry_csv_is_split_into_its_loops(tmp_path: Path) -> None:
    table = read_log(logfiles.write_our_csv(tmp_path / "run.csv", seconds=1.0))
    assert table.format == "csv"
    assert loop_names(table) == ["pitch_rate", "roll_rate"]
    t, sp, _, _ = logfiles.simulated_loop(seconds=1.0)
    pitch = table["robustpid/pitch_rate.setpoint"]
    assert np.allclose(pitch.t_s, t) and np.allclose(pitch.values, 0.5 * sp)
    assert np.isnan(table["robustpid/roll_rate.d"].values[5])  # an empty cell
    assert table.metadata["version"] == "0.0.test"
    assert loop_signals(table, "roll_rate").gains == {"kp": 0.15, "ki": 0.2, "kd": 0.003}


# ------------------------------------------------------------------ the real PX4 logs


def test_the_bench_log_never_armed_and_its_motors_sat_at_900_us() -> None:
    table = read_log(shared_log("sample.ulg"))
    assert table.format == "ulog" and table.params["MC_ROLLRATE_P"] == pytest.approx(0.14)
    loop = loop_signals(table, "roll")
    assert loop.sources["measurement"] == "sensor_combined.gyro_rad[0]"  # an older log
    assert loop.flying is False and "never armed" in loop.flying_reason
    assert loop.evidence["armed_share"] == 0.0
    assert loop.evidence["motor_min"] == loop.evidence["motor_max"] == 900.0
    assert np.std(loop.setpoint) > 0.1  # the sticks moved the rate setpoint


def test_the_short_flight_flew_and_its_rate_setpoint_hardly_moves() -> None:
    table = read_log(shared_log("sample_px4_events.ulg"))
    loop = loop_signals(table, "roll")
    assert loop.sources["measurement"] == "vehicle_angular_velocity.xyz[0]"
    assert loop.flying is True
    assert 0.3 < float(loop.evidence["armed_share"]) < 0.7  # type: ignore[arg-type]
    assert float(loop.evidence["motor_max"]) > 0.5  # type: ignore[arg-type]
    assert np.std(loop.setpoint) < 0.02  # roll rate setpoint std ~0.01 rad/s in flight
    att = loop_signals(table, "roll_angle")
    assert att.units == "rad" and np.max(np.abs(att.measurement)) < 0.2


# ------------------------------------------------------- telemetry's own writers, read back


@pytest.mark.parametrize("suffix", [".mcap", ".csv"])
def test_telemetrys_own_files_read_back_with_gains_and_limits(tmp_path: Path, suffix: str) -> None:
    from robustpid import PID
    from robustpid.logs import analyze_log
    from robustpid.telemetry import Recorder

    path = tmp_path / f"run{suffix}"
    rate, tau = 500.0, 0.05
    _, sp, _, _ = logfiles.simulated_loop(seconds=20.0, rate_hz=rate)
    pid = PID(4.0, 60.0, 0.0, output_limits=(-3.0, 3.0), derivative_cutoff_hz=50.0)
    y, a = 0.0, math.exp(-1.0 / (rate * tau))
    with Recorder(path, config={"rig": "first-order"}) as rec:
        loop = rec.loop("speed", pid)
        for k, target in enumerate(sp.tolist()):
            u = pid.update(target, y, 1.0 / rate)
            loop.record(k / rate, target, y, 1.0 / rate)
            y = a * y + (1 - a) * u  # a first-order plant of unit gain
    table = read_log(path)
    assert table.format == suffix[1:] and loop_names(table) == ["speed"]
    signals = loop_signals(table, "speed")
    assert signals.gains == {"kp": 4.0, "ki": 60.0, "kd": 0.0, "d_cutoff_hz": 50.0}
    assert signals.limits == (-3.0, 3.0)
    assert np.allclose(signals.setpoint, sp[: signals.setpoint.size])
    report, _ = analyze_log(table)
    speed = report["axes"]["speed"]
    assert speed["excited"] is True, speed["reason"]
    assert 0.0 <= speed["report"]["saturation_share"] < 0.5  # the limits came from the config


def test_bad_arguments_are_refused_by_name(tmp_path: Path) -> None:
    from robustpid.logs import analyze_log

    for bad in (3, None, ""):
        with pytest.raises(TypeError, match="path must be"):
            read_log(bad)  # type: ignore[arg-type]
    path = _their_csv(tmp_path / "log.csv", "s")
    with pytest.raises(TypeError, match="setpoint must be a column"):
        read_log(path, setpoint=1, measurement="gyro")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="time_unit"):
        read_log(path, time_unit="min")
    table = read_log(path, setpoint="rate_sp", measurement="gyro")
    with pytest.raises(TypeError, match="axes must be a sequence"):
        analyze_log(table, "loop")
    with pytest.raises(TypeError, match="axis"):
        loop_signals(table, 3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rate_hz"):
        loop_signals(table, "loop", rate_hz=-1.0)
    with pytest.raises(ValueError, match="name both"):
        loop_signals(table, "x", setpoint="rate_sp")
