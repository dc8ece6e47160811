"""The replay node over DDS: a bag written with the library, republished and received here.

Asserted: every message, in order, with its recorded bytes' values; the topic selection and
the start offset; the order across topics at the receiver; /clock in bag time. Not asserted
here: how close the arrivals are to the recorded timing. That is wall-clock time, which a
loaded machine stretches; bench/replay.py measures it (beside a bare publisher loop in the
same run), and tests/unit/recording/test_bag_files.py checks the schedule the node follows
(offsets / rate).
"""
from __future__ import annotations

import os
import threading
import time
from typing import Callable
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
        if clock:  # deep: a stalled executor here must not drop ticks
            self.node.create_subscription(Clock, "/clock", lambda m: self.clock.append(
                m.clock.sec * 10**9 + m.clock.nanosec), 10000)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running:
            self.executor.spin_once(timeout_sec=0.05)

    def wait_until(self, condition: Callable[[], bool], what: str, timeout_s: float = 60.0) -> None:
        """Wait until ``condition()`` holds (the replay has exited: only delivery is awaited)."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                counts = {t: sum(1 for topic, _, _ in self.got if topic == t) for t in (MEAS, CMD, STATUS)}
                pytest.fail(f"{what}: not after {timeout_s} s; received {counts}, {len(self.clock)} /clock ticks")
            time.sleep(0.02)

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
    # Waits for this receiver however long discovery takes on a loaded machine (the node's
    # default gives up after 10 s and starts anyway).
    return ["ros2", "run", "suspension_control", "replay", str(bag), "--wait-for-subscribers", "1", *options,
            "--ros-args", "-p", "startup_timeout_s:=300.0"]


def test_replay_reproduces_the_stream(source_bag: Path, start_process, receiver) -> None:
    from rclpy.serialization import deserialize_message
    from suspension_msgs.msg import ControllerStatus, ForceCommand, PlantMeasurement

    from suspension_control.recording import read_bag

    proc = start_process(replay_cmd(source_bag), name="replay")
    assert proc.wait(timeout=120) == 0, proc.output()
    assert "published 4020 messages" in proc.output(), proc.output()
    receiver.wait_until(lambda: len(receiver.got) >= 4020, "all 4020 messages received")
    recorded = read_bag(source_bag, strict=True).messages
    # Compared as values: the transport may drop the serializer's trailing alignment padding.
    for topic, cls in ((MEAS, PlantMeasurement), (CMD, ForceCommand), (STATUS, ControllerStatus)):
        sent = [deserialize_message(m.data, cls) for m in recorded if m.topic == topic]
        got = [deserialize_message(d, cls) for t, _, d in receiver.got if t == topic]
        assert got == sent, topic                        # every message, in order, same values
    # Across topics (separate DDS writers) the arrival order follows the recorded one: no
    # message arrives after one recorded more than 5 ms later than itself. Arrival is the
    # middleware's reception time (the order this process's executor takes the topics in is
    # its own); the 5 ms are of recorded time, so load does not widen them: the node
    # publishes in schedule order, from one thread.
    recorded_times = {t: [m.log_time_ns for m in recorded if m.topic == t] for t in (MEAS, CMD, STATUS)}
    seen = {t: 0 for t in recorded_times}
    in_arrival_order = []
    numbered = []
    for topic, ns, _ in receiver.got:                    # per topic, the executor keeps the order
        numbered.append((ns, recorded_times[topic][seen[topic]]))
        seen[topic] += 1
    for _, recorded_ns in sorted(numbered):
        in_arrival_order.append(recorded_ns)
    running_max = np.maximum.accumulate(in_arrival_order)
    assert np.max(running_max - np.asarray(in_arrival_order)) < 5_000_000


def test_rate_offset_and_topic_selection(source_bag: Path, start_process, receiver) -> None:
    proc = start_process(replay_cmd(source_bag, "--rate", "2", "--start-offset", "0.5", "--topics", MEAS),
                         name="replay")
    assert proc.wait(timeout=120) == 0, proc.output()
    assert "published 1500 messages" in proc.output(), proc.output()
    receiver.wait_until(lambda: len(receiver.got) >= 1500, "all 1500 messages received")
    assert {t for t, _, _ in receiver.got} == {MEAS}
    from rclpy.serialization import deserialize_message
    from suspension_msgs.msg import PlantMeasurement

    got = [deserialize_message(d, PlantMeasurement).sequence for t, _, d in receiver.got]
    assert got == list(range(500, 2000))                 # the first 0.5 s skipped, the rest in order


def test_clock_is_published_from_the_bag_time(source_bag: Path, start_process, rclpy_context) -> None:
    t0 = 1_800_000_000_000_000_000
    receiver = Receiver(rclpy_context, clock=True)
    try:
        proc = start_process(replay_cmd(source_bag, "--clock", "100", "--topics", STATUS), name="replay")
        assert proc.wait(timeout=120) == 0, proc.output()
        # The last tick is due at 1.89 s of bag time (the last message at 1.9 s); its value,
        # the replay's time of publishing, is never earlier (later on a loaded machine).
        receiver.wait_until(lambda: len(receiver.got) >= 20 and receiver.clock and max(receiver.clock) >= t0 + 1.89e9,
                            "the last /clock tick and the 20 status messages received")
        clock = np.asarray(receiver.clock)
    finally:
        receiver.close()
    assert clock.size >= 150                             # one tick per 10 ms up to 1.9 s: ~190
    assert np.all(np.diff(clock) > 0)
    assert t0 <= clock[0] and clock[-1] >= t0 + 1.89e9  # bag time, from its first message on


def test_bad_input_is_reported(tmp_path: Path, start_process, source_bag: Path) -> None:
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"\x89MCAP0\r\n\x01\x05")
    for argv, message in (([str(broken)], "no MCAP record"), ([str(tmp_path / "none.mcap")], "none.mcap: No such file"),
                          ([str(source_bag), "--topics", "/not/there"], "not in the bag"),
                          ([str(source_bag), "--rate", "0"], "rate")):
        proc = start_process(["ros2", "run", "suspension_control", "replay", *argv], name="bad")
        code = proc.wait(timeout=30)
        out = proc.output()
        assert code == 2 and message in out and "Traceback" not in out, out
