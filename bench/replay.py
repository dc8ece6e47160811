#!/usr/bin/env python3
"""Replay timing benchmark: how close the replay node's stream arrives to the recorded timing.

    source ros2_ws/env.sh
    python bench/replay.py                 # 3 rounds at rate 1
    python bench/replay.py --rate 2 --rounds 5

The bag: 2 s of a 1 kHz lockstep-like stream (measurement at k ms, command 0.3 ms later,
status at 10 Hz; 4,020 messages), written with the project's BagWriter. Each round plays
it twice to a receiver in this process (raw subscriptions; arrival = the middleware's
reception timestamp, so this process's executor is not in the figure):

- baseline: a bare publisher process, the same schedule (playback_schedule), the same
  publishers and QoS, sleeping to the same absolute deadlines: what any Python publisher
  gets from this machine and DDS at this moment;
- replay: ``ros2 run suspension_control replay`` (the node, its default parameters).

Figures per case, over the measurements of every round: the error of each arrival,
relative to the first one, against its recorded offset / rate (p50, p90, p99, max of
the absolute error, ms), and the stream's duration against the recorded one / rate.
Interleaved rounds, so that a noisy moment hits both cases alike. The integration test
(tests/integration/test_replay.py) checks the content and order; the timing is here
because load stretches it.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from suspension_control.experiment import claim_domain_id

REPO = Path(__file__).resolve().parents[1]
PREFIX = "/replay_bench"
MEAS, CMD, STATUS = (PREFIX + t for t in ("/measurement", "/force_command", "/controller_status"))
MESSAGES = 4020


def write_bag(path: Path) -> Path:
    """The 2 s source stream (see the module docstring)."""
    from suspension_control.recording import BagWriter, QosProfile
    from suspension_control.recording.cdr import MessageEncoder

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


def bare_publisher(bag_path: str, rate: float) -> None:
    """Child mode (the baseline): publish the bag's schedule from a plain loop, sleeping to each deadline."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from suspension_control.recording import message_class, read_bag
    from suspension_control.recording.playback import playback_schedule

    rclpy.init()
    node = rclpy.create_node("replay_bench_baseline")
    bag = read_bag(bag_path)
    schedule = playback_schedule(bag, rate=rate)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)  # the replay node's, for these topics
    pubs = {name: node.create_publisher(message_class(info.type_name), name, qos) for name, info in bag.topics.items()}
    deadline = time.monotonic() + 120.0
    while any(p.get_subscription_count() < 1 for p in pubs.values()) and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.5)  # the replay node's default start delay
    start = time.monotonic()
    for item in schedule:
        wait = start + item.offset_s - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        pubs[item.message.topic].publish(item.message.data)
    print(f"published {len(schedule)} messages", flush=True)
    node.destroy_node()
    rclpy.shutdown()


class Receiver:
    """Raw subscriptions of the three topics; (topic, reception time ns) of every message."""

    def __init__(self, context: object) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from suspension_msgs.msg import ControllerStatus, ForceCommand, PlantMeasurement

        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10000)
        self.node = Node("replay_bench_receiver", context=context)
        self.got: list[tuple[str, int]] = []
        for topic, cls in ((MEAS, PlantMeasurement), (CMD, ForceCommand), (STATUS, ControllerStatus)):
            self.node.create_subscription(
                cls, topic, lambda _d, info, _t=topic: self.got.append((_t, info["received_timestamp"])), qos, raw=True)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running:
            self.executor.spin_once(timeout_sec=0.05)

    def take(self, count: int, timeout_s: float = 60.0) -> list[tuple[str, int]]:
        """Wait for ``count`` messages, return them and start over."""
        deadline = time.monotonic() + timeout_s
        while len(self.got) < count and time.monotonic() < deadline:
            time.sleep(0.02)
        got, self.got = self.got, []
        return got

    def close(self) -> None:
        self._running = False
        self._thread.join(2.0)
        self.executor.shutdown()
        self.node.destroy_node()


def timing(got: list[tuple[str, int]], recorded_ns: list[int], rate: float) -> tuple[np.ndarray, float]:
    """Arrival errors [s] of the measurements (relative to the first) and the duration ratio."""
    arrivals = np.asarray([ns for topic, ns in got if topic == MEAS], dtype=np.int64)
    if arrivals.size != len(recorded_ns):
        raise RuntimeError(f"received {arrivals.size} of {len(recorded_ns)} measurements")
    recorded = np.asarray(recorded_ns, dtype=np.int64)
    arrived = (arrivals - arrivals[0]) / 1e9
    expected = (recorded - recorded[0]) / 1e9 / rate
    return arrived - expected, float(arrived[-1] / expected[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rate", type=float, default=1.0, help="playback rate (default 1)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds, each one baseline and one replay (default 3)")
    parser.add_argument("--bare-publisher", metavar="BAG", help=argparse.SUPPRESS)
    options = parser.parse_args()
    if options.bare_publisher:
        bare_publisher(options.bare_publisher, options.rate)
        return

    import rclpy
    from rclpy.context import Context

    from suspension_control.recording import read_bag

    domain = claim_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    receiver = Receiver(context)
    cases = {
        "baseline (bare publisher loop)": lambda bag: [sys.executable, __file__, "--bare-publisher", str(bag),
                                                        "--rate", str(options.rate)],
        "replay node": lambda bag: ["ros2", "run", "suspension_control", "replay", str(bag), "--rate",
                                    str(options.rate), "--wait-for-subscribers", "1",
                                    "--ros-args", "-p", "startup_timeout_s:=120.0"],
    }
    errors: dict[str, list[np.ndarray]] = {label: [] for label in cases}
    ratios: dict[str, list[float]] = {label: [] for label in cases}
    try:
        with tempfile.TemporaryDirectory() as folder:
            bag = write_bag(Path(folder) / "source.mcap")
            recorded = [m.log_time_ns for m in read_bag(bag).messages if m.topic == MEAS]
            for _ in range(options.rounds):
                for label, argv in cases.items():
                    out = subprocess.run(argv(bag), env=env, capture_output=True, text=True, timeout=300)
                    if out.returncode != 0 or f"published {MESSAGES} messages" not in out.stdout:
                        raise RuntimeError(f"{label} failed (exit {out.returncode}):\n{out.stdout}\n{out.stderr}")
                    error, ratio = timing(receiver.take(MESSAGES), recorded, options.rate)
                    errors[label].append(error)
                    ratios[label].append(ratio)
    finally:
        receiver.close()
        rclpy.shutdown(context=context)

    load = os.getloadavg()[0]
    print(f"replay timing at rate {options.rate:g}: {options.rounds} rounds x {MESSAGES} messages "
          f"(2,000 measurements each), load average {load:.2f} on {os.cpu_count()} cores")
    print(f"  {'case':32s} {'|error| p50':>12s} {'p90':>8s} {'p99':>8s} {'max':>8s}   duration / recorded")
    for label in cases:
        e = np.abs(np.concatenate(errors[label])) * 1e3
        p50, p90, p99 = np.percentile(e, [50, 90, 99])
        spread = ", ".join(f"{r:.4f}" for r in ratios[label])
        print(f"  {label:32s} {p50:9.3f} ms {p90:8.3f} {p99:8.3f} {e.max():8.3f}   {spread}")


if __name__ == "__main__":
    main()
