"""Log times in simulation time (recording/log_time.py) and ``bag info`` in rosbag2's layout,
on real MCAP files written by the library and read back by the command and by rosbags."""
from __future__ import annotations

import re
import struct
from pathlib import Path

from mcap.writer import Writer

from suspension_control.cli.bag import format_size, main
from suspension_control.recording import BagWriter, MessageDefinition, QosProfile
from suspension_control.recording.log_time import WALL_STAMP_WINDOW_NS, StampLogTime

from recording_helpers import MEASUREMENT, make_messages

WALL_NS = 1_800_000_000_000_000_000


def stamped(stamp_ns: int) -> bytes:
    """The first bytes of a little-endian CDR message whose first field is a std_msgs/Header."""
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return b"\x00\x01\x00\x00" + struct.pack("<iI", sec, nanosec) + b"\x00" * 8


def test_sim_stamps_are_log_times_and_the_rest_is_placed_at_the_sim_time_reached() -> None:
    clock = StampLogTime()
    # before any simulation time: a wall-stamped status and an unstamped message are held
    assert clock.log_time_ns(stamped(WALL_NS - 5), True, WALL_NS) is None
    assert clock.log_time_ns(b"\x00\x01\x00\x00\x07\x00\x00\x00", False, WALL_NS) is None
    assert clock.log_time_ns(stamped(0), True, WALL_NS) == 0  # t = 0 is a simulation time
    assert clock.log_time_ns(stamped(3_000_000), True, WALL_NS + 1) == 3_000_000
    assert clock.log_time_ns(stamped(2_000_000), True, WALL_NS + 2) == 2_000_000  # a late command: its own stamp
    assert clock.log_time_ns(b"\x00\x01\x00\x00", False, WALL_NS + 3) == 3_000_000   # the latest stamp
    assert clock.log_time_ns(stamped(WALL_NS + 4), True, WALL_NS + 4) == 3_000_000  # wall stamp: not sim time
    assert clock.log_time_ns(b"", False, WALL_NS + 5, clock_ns=9_000_000) == 9_000_000  # /clock when later
    assert clock.log_time_ns(stamped(WALL_NS - WALL_STAMP_WINDOW_NS - 1), True, WALL_NS) == \
        WALL_NS - WALL_STAMP_WINDOW_NS - 1  # a day away from the wall clock: simulation time


def test_held_messages_are_bounded() -> None:
    clock = StampLogTime(max_held=2)
    for item in ("a", "b"):
        assert clock.log_time_ns(b"", False, WALL_NS) is None
        clock.hold(item)
    assert clock.log_time_ns(b"", False, WALL_NS + 7) == WALL_NS + 7  # no simulation time: the receive time
    assert clock.take_held() == ["a", "b"] and clock.held == 0


def test_info_prints_rosbag2_fields_and_lists_unknown_schemas(tmp_path: Path, capsys) -> None:
    path = tmp_path / "mixed.mcap"
    messages = [m for m in make_messages(3) if m[0] == MEASUREMENT[0]]
    widget = MessageDefinition("acme_msgs/msg/Widget", "int32 x\n", "", False)  # not installed anywhere
    with BagWriter(path) as bag:
        bag.add_topic(MEASUREMENT[0], MEASUREMENT[1], [QosProfile(depth=100), QosProfile(reliability="best_effort")])
        bag.add_topic("/acme/widget", "acme_msgs/msg/Widget", definition=widget)
        for topic, data, _, stamp_ns in messages:
            bag.write(topic, data, stamp_ns)
        bag.write("/acme/widget", b"\x00\x01\x00\x00\x05\x00\x00\x00", 1_500_000)
    code = main(["info", str(path)])
    out = capsys.readouterr().out
    assert code == 0
    lines = out.splitlines()
    assert lines[:8] == [
        "Files:             mixed.mcap",
        f"Bag size:          {format_size(path.stat().st_size)}",
        "Storage id:        mcap",
        "ROS Distro:        jazzy",
        "Duration:          0.002000000s",
        lines[5], lines[6],
        "Messages:          4"]
    assert re.fullmatch(r"Start:             \w{3} [ \d]\d \d{4} \d\d:\d\d:\d\d\.000000000 \(0\.000000000\)", lines[5])
    assert lines[6].endswith(".002000000 (0.002000000)")
    assert lines[8] == ("Topic information: Topic: /acme/widget | Type: acme_msgs/msg/Widget | Count: 1 | "
                        "Serialization Format: cdr")
    assert lines[9] == " " * 21 + "Offered QoS: none recorded"
    assert lines[10] == (" " * 19 + f"Topic: {MEASUREMENT[0]} | Type: {MEASUREMENT[1]} | Count: 3 | "
                         "Serialization Format: cdr")
    assert lines[11].endswith("Offered QoS: reliable, volatile, history keep_last (depth 100), deadline inf, "
                              "lifespan inf, liveliness automatic (lease inf)")
    assert lines[12].endswith("Offered QoS: best_effort, volatile, history keep_last (depth 100), deadline inf, "
                              "lifespan inf, liveliness automatic (lease inf)")


def test_info_lists_a_channel_without_schema(tmp_path: Path, capsys) -> None:
    path = tmp_path / "no_schema.mcap"
    with open(path, "wb") as handle:
        writer = Writer(handle)
        writer.start(profile="ros2", library="test")
        channel = writer.register_channel("/opaque", "cdr", schema_id=0)
        for k in range(4):
            writer.add_message(channel, log_time=k * 1000, publish_time=k * 1000, data=b"\x00\x01\x00\x00")
        writer.finish()
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Topic: /opaque | Type: (no schema) | Count: 4 | Serialization Format: cdr" in out
    assert "ROS Distro:        unknown" in out and "Messages:          4" in out


def test_sizes_as_rosbag2() -> None:
    assert [format_size(n) for n in (0, 1023, 1024, 200170, 5 * 1024**3)] == \
        ["0 B", "1023 B", "1.0 KiB", "195.5 KiB", "5.0 GiB"]


def test_a_graph_without_simulation_time_is_logged_at_receive_times_once_the_hold_is_full() -> None:
    from suspension_control.recording.log_time import StampLogTime

    log = StampLogTime(max_held=2)
    no_header = b"\x00\x01\x00\x00" + bytes(8)
    times = []
    for k in range(6):
        receive = 10**18 + k
        placed = log.log_time_ns(no_header, False, receive)
        if placed is None:
            log.hold(k)
        else:
            times.append((k, placed))
    # The first two are held; from the third on, every message at its own receive time (no batches held again).
    assert log.receive_mode and [k for k in log.take_held()] == [0, 1]
    assert times == [(k, 10**18 + k) for k in range(2, 6)]
