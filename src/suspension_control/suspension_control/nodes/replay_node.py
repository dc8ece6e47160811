"""Replay node: republish the topics of an MCAP bag with their recorded timing.

``ros2 run suspension_control replay run.mcap --rate 1 --topics /suspension/measurement``
publishes the recorded serialized messages at their log times (order and spacing divided by
``--rate``), optionally with ``/clock``. A bag of a lockstep run recorded with the recorder's
``log_time:=stamp`` (its default) is logged in simulation time, so at rate 1 it plays in
real time, whatever the speed of the run. Replaying only the
measurements drives a controller node open loop; record its commands with the recorder
to compare a new controller configuration with the recorded run. Its parameters are the
table :data:`PARAMETERS` (the command-line options set them too), all fixed at start.
"""
from __future__ import annotations

import argparse
import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

from suspension_control.recording import BagReadError, UnknownMessageTypeError, message_class, read_bag
from suspension_control.recording.playback import PlaybackError, ScheduledMessage, playback_schedule
from suspension_core.cli import (EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_input_file, check_params_files,
                                 one_line, print_error)
from suspension_core.parameters import ParameterError, ParameterSpec, ParameterTable
from suspension_ros.node_runner import run_node
from suspension_ros.parameters import declare_table, guard_changes

PROGRAM = "replay"
DELIVERY_TIMEOUT_S = 10.0  # after the last message: how long reliable subscribers may take to have it all

#: The replay's parameters (config/nodes/recording/replay.yaml; the command-line options set them too).
PARAMETERS = ParameterTable(PROGRAM, (
    ParameterSpec("bag_path", "", "MCAP file to replay (or the first argument)", runtime=False),
    ParameterSpec("rate", 1.0, "Playback speed factor (--rate)", 0.01, 100.0, runtime=False),
    ParameterSpec("start_offset_s", 0.0, "Skip this much of the beginning [s] (--start-offset)", 0.0, 1e6,
                  runtime=False),
    ParameterSpec("topics", [""], "Topics to replay ([''] = all) (--topics)", runtime=False),
    ParameterSpec("clock_hz", 0.0, "Publish /clock at this rate [Hz]; 0 = none (--clock)", 0.0, 10000.0,
                  runtime=False),
    ParameterSpec("clock_source", "log", "/clock time: the recorded log time (log, as rosbag2) or the latest header "
                  "stamp (header) (--clock-source)", choices=("log", "header"), runtime=False),
    ParameterSpec("qos_depth", 1000, "Keep-last depth of the publishers", 1, 100000, runtime=False),
    ParameterSpec("wait_for_subscribers", 0, "Wait until each publisher has this many subscribers "
                  "(--wait-for-subscribers)", 0, 100, runtime=False),
    ParameterSpec("startup_timeout_s", 10.0, "Longest wait for subscribers [s]", 0.0, 3600.0, runtime=False),
    ParameterSpec("start_delay_s", 0.5, "Pause before the first message [s] (--delay)", 0.0, 60.0, runtime=False),
))


@dataclass
class ReplaySummary:
    """What a replay published and how late (against its schedule)."""

    published: dict[str, int] = field(default_factory=dict)
    unacknowledged: list[str] = field(default_factory=list)  # topics a reliable subscriber did not get whole
    lateness_s: list[float] = field(default_factory=list)
    interrupted: bool = False
    span_s: float = 0.0  # wall-clock time from the first message sent to the last

    def format(self) -> str:
        """A few lines for a terminal."""
        total = sum(self.published.values())
        lines = [f"replay: published {total} messages in {self.span_s:.3f} s"
                 + (" (interrupted)" if self.interrupted else "")]
        lines += [f"  {topic}: {count}" for topic, count in sorted(self.published.items())]
        if self.lateness_s:
            late = np.asarray(self.lateness_s) * 1e3
            lines.append(f"  lateness against the recorded timing [ms]: p50 {np.percentile(late, 50):.3f}, "
                         f"p99 {np.percentile(late, 99):.3f}, max {late.max():.3f}")
        return "\n".join(lines)


class ReplayNode(Node):
    """Publishers for a bag's topics; :meth:`play` sends the messages. Parameters: :data:`PARAMETERS`.

    Raises
    ------
    UsageError, ParameterError
        An unknown parameter, a bad value, no bag or one that is not a readable file
        (exit code 2 in :func:`main`).
    BagReadError, PlaybackError
        The bag cannot be read, or holds nothing to replay with these parameters.
    """

    def __init__(self, node_name: str = PROGRAM, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = declare_table(self, PARAMETERS)
        if not p["bag_path"]:
            raise ParameterError("bag_path", "no bag given (this parameter or the first argument)")
        self.params = p
        check_input_file(p["bag_path"], "bag")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            self.bag = read_bag(p["bag_path"])
        for w in caught:
            self.get_logger().warning(str(w.message))
        topics = [t for t in p["topics"] if t]
        self.schedule: list[ScheduledMessage] = playback_schedule(
            self.bag, rate=float(p["rate"]), start_offset_s=float(p["start_offset_s"]), topics=topics or None)
        self._topic_publishers: dict[str, Any] = {}
        for name in sorted({s.message.topic for s in self.schedule}):
            info = self.bag.topics[name]
            try:
                cls = message_class(info.type_name)
            except UnknownMessageTypeError as exc:
                self.get_logger().error(f"not replaying {name}: {exc}")
                continue
            self._topic_publishers[name] = self.create_publisher(cls, name, self._qos_for(info))
        skipped = {s.message.topic for s in self.schedule} - set(self._topic_publishers)
        self.schedule = [s for s in self.schedule if s.message.topic not in skipped]
        self._clock_pub = self.create_publisher(Clock, "/clock", 10) if p["clock_hz"] > 0 else None
        guard_changes(self, PARAMETERS, p)  # all read-only: every change refused, naming it

    def _qos_for(self, info: Any) -> QoSProfile:
        offered = info.offered_qos[0] if info.offered_qos else None
        reliability = ReliabilityPolicy.BEST_EFFORT if offered and offered.reliability == "best_effort" \
            else ReliabilityPolicy.RELIABLE
        durability = DurabilityPolicy.TRANSIENT_LOCAL if offered and offered.durability == "transient_local" \
            else DurabilityPolicy.VOLATILE
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(self.params["qos_depth"]),
                          reliability=reliability, durability=durability)

    def _wait_for_subscribers(self) -> None:
        wanted = int(self.params["wait_for_subscribers"])
        deadline = time.monotonic() + float(self.params["startup_timeout_s"])
        while wanted and self.context.ok() and time.monotonic() < deadline:
            if all(pub.get_subscription_count() >= wanted for pub in self._topic_publishers.values()):
                return
            time.sleep(0.02)
        if wanted and self.context.ok():
            counts = {t: p.get_subscription_count() for t, p in self._topic_publishers.items()}
            self.get_logger().warning(f"starting without {wanted} subscribers on every topic: {counts}")

    def play(self) -> ReplaySummary:
        """Publish the schedule (blocking); returns when done or when the context shuts down."""
        summary = ReplaySummary({t: 0 for t in self._topic_publishers})
        self._wait_for_subscribers()
        _sleep_while_ok(self.context, float(self.params["start_delay_s"]))
        clock_period = 1.0 / self.params["clock_hz"] if self._clock_pub else float("inf")
        rate = float(self.params["rate"])
        begin_ns = (self.schedule[0].message.log_time_ns - int(self.schedule[0].offset_s * rate * 1e9)
                    if self.schedule else 0)
        header_clock = self.params["clock_source"] == "header"
        last_stamp_ns = self.schedule[0].message.publish_time_ns if self.schedule else 0
        start = time.monotonic()
        next_clock = 0.0 if self._clock_pub else float("inf")
        index = 0
        first_sent = 0.0
        while index < len(self.schedule):
            if not self.context.ok():
                summary.interrupted = True
                break
            item = self.schedule[index]
            now = time.monotonic() - start
            if next_clock <= item.offset_s and next_clock <= now:
                clock_ns = last_stamp_ns if header_clock else begin_ns + int(now * rate * 1e9)
                self._clock_pub.publish(_clock(clock_ns))  # type: ignore[union-attr]
                next_clock += clock_period
                continue
            wait = min(item.offset_s, next_clock) - now
            if wait > 0:
                time.sleep(min(wait, 0.05))  # short naps: a shutdown is seen within 50 ms
                continue
            self._topic_publishers[item.message.topic].publish(item.message.data)
            summary.published[item.message.topic] += 1
            summary.lateness_s.append(now - item.offset_s)
            first_sent = now if index == 0 else first_sent
            summary.span_s = now - first_sent
            last_stamp_ns = max(last_stamp_ns, item.message.publish_time_ns)
            index += 1
        if not summary.interrupted:
            # Published is not delivered: a subscriber behind at the end would lose the tail when
            # the publishers go away, so wait until the reliable ones have it all.
            summary.unacknowledged = sorted(
                topic for topic, pub in self._topic_publishers.items()
                if not pub.wait_for_all_acked(Duration(seconds=DELIVERY_TIMEOUT_S)))
        return summary


def _clock(ns: int) -> Clock:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    return msg


def _sleep_while_ok(context: Any, seconds: float) -> None:
    end = time.monotonic() + seconds
    while context.ok() and time.monotonic() < end:
        time.sleep(min(0.05, max(0.0, end - time.monotonic())))


def replay(bag_path: str, *, context: Any = None, **parameters: Any) -> ReplaySummary:
    """Replay ``bag_path`` from Python (rclpy must be initialized); keyword arguments are the
    node parameters (``rate``, ``start_offset_s``, ``topics``, ``clock_hz``, ...)."""
    overrides = [Parameter("bag_path", value=str(bag_path))] + [Parameter(k, value=v) for k, v in parameters.items()]
    node = ReplayNode(context=context, parameter_overrides=overrides)
    try:
        return node.play()
    finally:
        node.destroy_node()


def build_parser() -> argparse.ArgumentParser:
    """Command-line options (they override the node parameters)."""
    parser = argparse.ArgumentParser(prog="replay", description="Republish an MCAP bag with its recorded timing.")
    parser.add_argument("bag", nargs="?", help="the .mcap file")
    parser.add_argument("--rate", type=float, help="playback speed factor (default 1)")
    parser.add_argument("--start-offset", type=float, help="skip this many seconds of the beginning")
    parser.add_argument("--topics", nargs="+", help="topics to replay (default: all)")
    parser.add_argument("--clock", type=float, nargs="?", const=100.0, metavar="HZ",
                        help="publish /clock (default 100 Hz when given without a rate)")
    parser.add_argument("--clock-source", choices=("log", "header"), help="time /clock follows (default log)")
    parser.add_argument("--wait-for-subscribers", type=int, help="subscribers to wait for on every topic")
    parser.add_argument("--delay", type=float, help="pause before the first message [s]")
    return parser


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run suspension_control replay``; exit codes of :mod:`suspension_core.cli`."""
    argv = sys.argv if args is None else args
    try:
        check_params_files(argv)  # remove_ros_args parses them too, with a traceback for a bad one
        plain = remove_ros_args(argv)
    except UsageError as exc:
        print_error(PROGRAM, exc)
        return EXIT_USAGE
    except Exception as exc:  # RCLInvalidROSArgsError: a --ros-args list rcl cannot take
        print_error(PROGRAM, f"cannot parse the ROS arguments: {exc}")
        return EXIT_USAGE
    options = build_parser().parse_args(plain[1:])
    overrides = []
    for name, value in (("bag_path", options.bag), ("rate", options.rate), ("start_offset_s", options.start_offset),
                        ("topics", options.topics), ("clock_hz", options.clock),
                        ("clock_source", options.clock_source), ("wait_for_subscribers", options.wait_for_subscribers),
                        ("start_delay_s", options.delay)):
        if value is not None:
            overrides.append(Parameter(name, value=value))

    def make_node() -> ReplayNode:
        try:
            return ReplayNode(parameter_overrides=overrides)
        except (BagReadError, PlaybackError, UnknownMessageTypeError) as exc:  # bad input: refused, exit 2
            raise UsageError(one_line(exc)) from None

    def run(node: ReplayNode) -> int:
        try:
            summary = node.play()
        except (KeyboardInterrupt, ExternalShutdownException):
            print(f"{PROGRAM}: interrupted", flush=True)
            return EXIT_OK
        print(summary.format(), flush=True)
        if summary.unacknowledged:
            print_error(PROGRAM, f"not every message reached the subscribers of {', '.join(summary.unacknowledged)} "
                                 f"within {DELIVERY_TIMEOUT_S:g} s after the last one")
            return EXIT_FAILURE
        return EXIT_OK

    return run_node(PROGRAM, make_node, argv, run=run)


if __name__ == "__main__":
    sys.exit(main())
