"""The replay node over DDS: a bag written with the library, republished and received here.

Stated tolerance of the timing, measured at the receiver (DDS reception times, so DDS is
in it but not this process's executor): each message's arrival, relative to the first one, against its
recorded offset / rate: median error under 1 ms, 90 % of the messages within 10 ms (the
shared 2-core VM stalls for tens of ms now and then; the replay
keeps its absolute schedule and catches up), and the whole stream's duration within 3 %.
"""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros]

REPO = Path(__file__).resolve().parents[2]
PREFIX = f"/replay_test_{os.getpid()}"   # own topic names: no cross-talk with other sessions
MEAS, CMD, STATUS = (PREFIX + t for t in ("/measurement", "/force_command", "/controller_status"))


@pytest.fixture(scope="module")
def source_bag(tmp_path_factory) -> Path:
    """2 s of a 1 kHz lockstep-like stream: measurement at k ms, command 0.3 ms later, status at 10 Hz."""
    from suspension_control.recording import BagWriter, QosProfile
    from suspension_control.recording.cdr import MessageEncoder

    path = tmp_path_factory.mktemp("replay") / "source.mcap"
    encoder = MessageEncoder()
    t0 = 1_800_000_000_000_000_000
    with BagWriter(path) as bag:
        bag.add_topic(MEAS, "suspension_msgs/msg/PlantMeasurement", [QosProfile(depth=100)])
        bag.add_topic(CMD, "suspension_msgs/msg/ForceCommand", [QosProfile(depth=100)])
        bag.add_topic(STATUS, "suspension_msgs/msg/ControllerStatus", [QosProfile(depth=10)])
        for k in range(2000):
            stamp = {"sec": k // 1000, "nanosec": (k % 1000) * 1_000_000}
            bag.write(MEAS, encoder.serialize("suspension_msgs/msg/PlantMeasurement", {
                "header": {"stamp": stamp}, "sequence": k, "deflection_m": 1e-5 * k}), t0 + k * 1_000_000)
            bag.write(CMD, encoder.serialize("suspension_msgs/msg/ForceCommand", {
                "header": {"stamp": stamp}, "measurement_sequence": k, "force_n": float(k)}),
                t0 + k * 1_000_000 + 300_000)
            if k % 100 == 0:
                bag.write(STATUS, encoder.serialize("suspension_msgs/msg/ControllerStatus", {
                    "header": {"stamp": stamp}, "strategy": "lpv", "updates": k}), t0 + k * 1_000_000 + 400_000)
    return path


class Receiver:
    """Raw subscriptions of the replayed topics (and /clock); arrival (reception) times and bytes."""

    def __init__(self, context, clock: bool = False) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from suspension_msgs.msg import ControllerStatus, ForceCommand, PlantMeasurement

        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10000)
        self.node = Node("replay_receiver", context=context)
        self.got: list[tuple[str, int, bytes]] = []
        self.clock: list[int] = []
        for topic, cls in ((MEAS, PlantMeasurement), (CMD, ForceCommand), (STATUS, ControllerStatus)):
            # Arrival = the middleware's reception time of the sample (rmw received_timestamp),
            # not when this process's executor gets to the callback: at 2,000 messages/s that
            # Python queue lags by 1-2 ms on this VM, which is the receiver's delay, not replay's.
            self.node.create_subscription(
                cls, topic, lambda d, info, _t=topic: self.got.append((_t, info["received_timestamp"], d)), qos, raw=True)
        if clock:
            self.node.create_subscription(Clock, "/clock", lambda m: self.clock.append(
                m.clock.sec * 10**9 + m.clock.nanosec), 100)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self._running = False
        self._thread.join(2.0)
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def receiver(rclpy_context):
    node = Receiver(rclpy_context)
    yield node
    node.close()


def replay_cmd(bag: Path, *options: str) -> list[str]:
    return ["ros2", "run", "suspension_control", "replay", str(bag), "--wait-for-subscribers", "1", *options]


def _timing_errors(arrivals_ns: list[int], recorded_ns: list[int], rate: float) -> np.ndarray:
    arrived = (np.asarray(arrivals_ns) - arrivals_ns[0]) / 1e9
    expected = (np.asarray(recorded_ns) - recorded_ns[0]) / 1e9 / rate
    return arrived - expected


def test_replay_reproduces_the_stream(source_bag: Path, start_process, receiver) -> None:
    from rclpy.serialization import deserialize_message
    from suspension_msgs.msg import ControllerStatus, ForceCommand, PlantMeasurement

    from suspension_control.recording import read_bag

    proc = start_process(replay_cmd(source_bag), name="replay")
    assert proc.wait(timeout=60) == 0, proc.output()
    time.sleep(0.5)
    recorded = read_bag(source_bag, strict=True).messages
    assert "published 4020 messages" in proc.output()
    # Compared as values: the transport may drop the serializer's trailing alignment padding.
    for topic, cls in ((MEAS, PlantMeasurement), (CMD, ForceCommand), (STATUS, ControllerStatus)):
        sent = [deserialize_message(m.data, cls) for m in recorded if m.topic == topic]
        got = [deserialize_message(d, cls) for t, _, d in receiver.got if t == topic]
        assert got == sent, topic                        # every message, in order, same values
    # timing: measurements against their recorded receive times
    arrivals = [ns for t, ns, _ in receiver.got if t == MEAS]
    errors = _timing_errors(arrivals, [m.log_time_ns for m in recorded if m.topic == MEAS], 1.0)
    spread = np.percentile(np.abs(errors), [50, 90, 100])
    assert spread[0] < 1e-3 and spread[1] < 10e-3, spread
    duration = (arrivals[-1] - arrivals[0]) / 1e9
    assert duration == pytest.approx(1.999, rel=0.03)
    # Across topics (separate DDS writers) the arrival order follows the recorded one: no
    # message arrives after one recorded more than 5 ms later than itself.
    recorded_times = {t: [m.log_time_ns for m in recorded if m.topic == t] for t in (MEAS, CMD, STATUS)}
    seen = {t: 0 for t in recorded_times}
    in_arrival_order = []
    for topic, _, _ in receiver.got:
        in_arrival_order.append(recorded_times[topic][seen[topic]])
        seen[topic] += 1
    running_max = np.maximum.accumulate(in_arrival_order)
    assert np.max(running_max - np.asarray(in_arrival_order)) < 5_000_000


def test_rate_offset_and_topic_selection(source_bag: Path, start_process, receiver) -> None:
    proc = start_process(replay_cmd(source_bag, "--rate", "2", "--start-offset", "0.5", "--topics", MEAS),
                         name="replay")
    assert proc.wait(timeout=60) == 0, proc.output()
    time.sleep(0.5)
    assert {t for t, _, _ in receiver.got} == {MEAS}
    from rclpy.serialization import deserialize_message
    from suspension_msgs.msg import PlantMeasurement

    got = [deserialize_message(d, PlantMeasurement).sequence for t, _, d in receiver.got]
    assert got == list(range(500, 2000))                 # the first 0.5 s skipped, the rest in order
    arrivals = [ns for _, ns, _ in receiver.got]
    duration = (arrivals[-1] - arrivals[0]) / 1e9
    assert duration == pytest.approx(1.499 / 2, rel=0.03)


def test_clock_is_published_from_the_bag_time(source_bag: Path, start_process, rclpy_context) -> None:
    receiver = Receiver(rclpy_context, clock=True)
    try:
        proc = start_process(replay_cmd(source_bag, "--clock", "100", "--topics", STATUS), name="replay")
        assert proc.wait(timeout=60) == 0, proc.output()
        time.sleep(0.3)
        clock = np.asarray(receiver.clock)
    finally:
        receiver.close()
    t0 = 1_800_000_000_000_000_000
    assert clock.size >= 150                             # ~200 ticks at 100 Hz over 2 s
    assert np.all(np.diff(clock) > 0)
    assert t0 <= clock[0] < t0 + 50_000_000 and clock[-1] == pytest.approx(t0 + 1.9e9, abs=0.1e9)


def test_bad_input_is_reported(tmp_path: Path, start_process, source_bag: Path) -> None:
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"\x89MCAP0\r\n\x01\x05")
    for argv, message in (([str(broken)], "no MCAP record"), ([str(tmp_path / "none.mcap")], "cannot open"),
                          ([str(source_bag), "--topics", "/not/there"], "not in the bag"),
                          ([str(source_bag), "--rate", "0"], "rate")):
        proc = start_process(["ros2", "run", "suspension_control", "replay", *argv], name="bad")
        code = proc.wait(timeout=30)
        out = proc.output()
        assert code == 2 and message in out and "Traceback" not in out, out
