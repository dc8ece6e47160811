"""Recorder node: raw (CDR) subscriptions of chosen topics written to an MCAP bag.

``ros2 run suspension_control recorder --ros-args -p output_path:=run.mcap`` records the
measurement, command and status topics (config/nodes/recording/recorder.yaml) as rosbag2
would: the bag opens in ``ros2 bag``, Foxglove and rosbags. It stops on Ctrl-C, SIGTERM,
or after ``stop_after_idle_s`` without messages, and prints the messages per topic.
:func:`record` does the same from Python. The file is written in place under its final
name, so a recorder killed hard leaves every complete chunk readable.

It publishes its progress (``suspension_msgs/RecorderProgress`` on ``progress_topic``):
the messages written per topic, each time their total crosses a multiple of
``progress_every_messages``, at every 0.1 s tick, and once with ``stopped`` true when it
stops writing. A lockstep plant paces itself on it, so that no sample can be lost in a
queue before it reaches the bag. A write that fails (disk full) stops the recording: the
bag is closed valid with the messages that reached the file, the progress says
``stopped`` with ``write_errors`` > 0, and the recorder exits 1 with one line.

Its parameters are the table :data:`PARAMETERS` (declared, checked at start and at run
time, and shown in docs/recording-analysis.md from it); only ``stop_after_idle_s`` and
``flush_interval_s`` may change while it records.
"""
from __future__ import annotations

import array
import signal
import sys
import threading
import time
from datetime import datetime, timezone
from typing import Any, Optional, Sequence

from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from suspension_control.recording import (BagSummary, BagWriteError, BagWriteFailed, BagWriter, QosProfile,
                                          UnknownMessageTypeError, lookup_definition, message_class)
from suspension_control.recording.definitions import topic_types
from suspension_control.recording.log_time import LOG_TIME_SOURCES, StampLogTime
from suspension_control.recording.mcap_file import COMPRESSIONS
from suspension_core.cli import EXIT_FAILURE, EXIT_OK, check_output_file, one_line, print_error
from suspension_core.parameters import ParameterError, ParameterSpec, ParameterTable
from suspension_msgs.msg import RecorderProgress
from suspension_ros.executors import EXECUTOR_KINDS, make_executor
from suspension_ros.discovery import take_known_types
from suspension_ros.node_runner import run_node
from suspension_ros.parameters import declare_table, guard_changes
from suspension_ros.qos import PROGRESS_QOS

PROGRAM = "recorder"
DEFAULT_TOPICS = ["/suspension/measurement", "/suspension/force_command", "/suspension/controller_status"]
DEFAULT_TYPES = ["suspension_msgs/msg/PlantMeasurement", "suspension_msgs/msg/ForceCommand",
                 "suspension_msgs/msg/ControllerStatus"]
DEFAULT_PROGRESS_TOPIC = "/suspension/recorder_progress"
TICK_PERIOD_S = 0.1
STOPPED_ACK_TIMEOUT_S = 1.0  # how long the last progress message may take to be acknowledged

#: The recorder's parameters (config/nodes/recording/recorder.yaml sets them).
PARAMETERS = ParameterTable(PROGRAM, (
    ParameterSpec("output_path", "", "Output .mcap file ('' = run_<UTC time>.mcap)", runtime=False),
    ParameterSpec("overwrite", False, "Replace an existing output file (otherwise: refused, exit 2)", runtime=False),
    ParameterSpec("topics", DEFAULT_TOPICS, "Topics to record (at least one, none empty, no duplicate)",
                  runtime=False),
    ParameterSpec("types", DEFAULT_TYPES, "Message type per topic (pkg/msg/Type); '' = discover from the graph "
                  "once a publisher appears ([] = every one discovered)", runtime=False),
    ParameterSpec("qos_depth", 1000, "Keep-last depth of the reliable subscriptions", 1, 100000, runtime=False),
    ParameterSpec("stop_after_idle_s", 0.0, "Stop after this long without messages once some arrived [s]; "
                  "0 = never", 0.0, 86400.0),
    ParameterSpec("flush_interval_s", 0.5, "Close the open chunk at least this often [s] (bounds the loss on a "
                  "hard kill); 0 = by size only", 0.0, 60.0),
    ParameterSpec("compression", "zstd", "Chunk compression", choices=tuple(COMPRESSIONS), runtime=False),
    ParameterSpec("executor", "events", "rclpy executor: 'events' (EventsExecutor, about 3x cheaper per message) "
                  "or 'single' (SingleThreadedExecutor)", choices=EXECUTOR_KINDS, runtime=False),
    ParameterSpec("chunk_size_bytes", 1024 * 1024, "Uncompressed chunk size [bytes]", 1024, 1 << 30, runtime=False),
    ParameterSpec("progress_topic", DEFAULT_PROGRESS_TOPIC, "RecorderProgress topic (lockstep flow control); "
                  "'' = do not publish progress", runtime=False),
    ParameterSpec("progress_every_messages", 100, "Publish progress each time the messages written cross a "
                  "multiple of this (and every 0.1 s)", 1, 1_000_000, runtime=False),
    ParameterSpec("log_time", "stamp", "Log time of a message: its header stamp in simulation time, else the "
                  "simulation time reached (stamp), or the receive time on the node clock, as rosbag2 (receive)",
                  choices=LOG_TIME_SOURCES, runtime=False),
))


def qos_from_rclpy(profile: Any) -> QosProfile:
    """Convert an rclpy QoSProfile (an offered profile) to the core's QosProfile."""
    def ns(duration: Any) -> int:
        return int(duration.nanoseconds)

    def name(policy: Any) -> str:
        return policy.name.lower()

    return QosProfile(history=name(profile.history), depth=int(profile.depth),
                      reliability=name(profile.reliability), durability=name(profile.durability),
                      deadline_ns=ns(profile.deadline), lifespan_ns=ns(profile.lifespan),
                      liveliness=name(profile.liveliness),
                      liveliness_lease_duration_ns=ns(profile.liveliness_lease_duration),
                      avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


class RecorderNode(Node):
    """Record topics to an MCAP bag. Parameters: :data:`PARAMETERS`.

    Raises
    ------
    UsageError, ParameterError
        An unknown parameter, a bad value, an unknown message type, an output that cannot
        be written (exit code 2 in :func:`main`).
    """

    def __init__(self, node_name: str = PROGRAM, executor: Any = None, **kwargs: Any) -> None:
        # executor: a composed graph's (ros2 run suspension_control compose), which spins this
        # node among the others; the recorder needs nothing of it.
        super().__init__(node_name, **kwargs)
        p = declare_table(self, PARAMETERS)
        topics = list(p["topics"])
        types = topic_types(topics, list(p["types"]))
        for type_name in types:  # fail now, not at the first message, on a type that is not installed
            if type_name:
                try:
                    lookup_definition(type_name)
                    message_class(type_name)
                except UnknownMessageTypeError as exc:
                    raise ParameterError("types", one_line(exc)) from None
        output = p["output_path"] or datetime.now(timezone.utc).strftime("run_%Y%m%d_%H%M%S.mcap")
        check_output_file(output, "parameter 'output_path':")  # before any subscription
        self._stop_after_idle_s = float(p["stop_after_idle_s"])
        try:
            self._bag = BagWriter(output, overwrite=bool(p["overwrite"]), compression=p["compression"],
                                  chunk_size_bytes=int(p["chunk_size_bytes"]),
                                  flush_interval_s=float(p["flush_interval_s"]))
        except BagWriteError as exc:  # an existing file without overwrite, a file that cannot be created
            raise ParameterError("output_path", one_line(exc)) from None
        self.executor_kind = p["executor"]  # the executor spin_recorder uses
        self._qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                               depth=int(p["qos_depth"]), durability=DurabilityPolicy.VOLATILE)
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        # log_time stamp: simulation time from the messages (recording/log_time.py says why not /clock)
        self._stamp_time = StampLogTime() if p["log_time"] == "stamp" else None
        self._header_first: dict[str, bool] = {}
        self._pending_types = {t: ty for t, ty in zip(topics, types)}
        self._raw_subscriptions: dict[str, Any] = {}
        self._registered: set[str] = set()
        self._topics = topics
        self._topic_index = {t: i for i, t in enumerate(topics)}
        self._written = [0] * len(topics)   # messages the bag accepted, per topic
        self._written_total = 0
        self._last_message = 0.0
        self._total_at_tick = 0             # messages written at the last tick, and
        self._idle_ticks = 0                # ticks in a row since then without a new one
        self.write_errors = 0               # messages received but not in the bag
        self.failure: BagWriteFailed | None = None
        self.done = False
        self.stop_reason = ""
        # Progress: one message object, filled in place (cheap enough for every 100 messages).
        self._progress_every = int(p["progress_every_messages"])
        self._progress_pub = None
        self._stopped_sent = False
        if p["progress_topic"]:
            self._progress_pub = self.create_publisher(RecorderProgress, p["progress_topic"], PROGRESS_QOS)
            self._progress = RecorderProgress(bag_path=str(self._bag.path), topics=topics)
        guard_changes(self, PARAMETERS, p, self._apply_changes)
        self._subscribe_known()
        self.create_timer(TICK_PERIOD_S, self._tick)
        self.get_logger().info(f"recording {topics} to {self._bag.path}")

    # -- parameters -------------------------------------------------------------------
    def _apply_changes(self, changes: dict[str, Any]) -> Optional[str]:
        """A run-time change the table accepted (``stop_after_idle_s``, ``flush_interval_s``): applied."""
        for name, value in changes.items():
            if name == "stop_after_idle_s":
                self._stop_after_idle_s = float(value)
            elif name == "flush_interval_s":
                self._bag.flush_interval_s = float(value)
        return None

    # -- subscriptions ----------------------------------------------------------------
    def _subscribe_known(self) -> None:
        for topic, type_name in take_known_types(self, self._pending_types, "recording"):
            try:
                cls = message_class(type_name)
                self._header_first[topic] = lookup_definition(type_name).header_first
            except UnknownMessageTypeError as exc:
                self.get_logger().error(f"not recording {topic}: {exc}")
                continue
            self._raw_subscriptions[topic] = self.create_subscription(
                cls, topic, lambda data, _t=topic, _ty=type_name: self._on_message(_t, _ty, data),
                self._qos, raw=True)

    def _on_message(self, topic: str, type_name: str, data: bytes) -> None:
        if self.failure is not None:  # stopped writing; the spin loop ends at its next turn
            self.write_errors += 1
            return
        receive_ns = time.time_ns()
        if self._stamp_time is None:  # as rosbag2: the node clock (/clock with use_sim_time)
            log_ns = self.get_clock().now().nanoseconds if self._sim_time else receive_ns
        else:
            clock_ns = self.get_clock().now().nanoseconds if self._sim_time else 0
            log_ns = self._stamp_time.log_time_ns(data, self._header_first[topic], receive_ns, clock_ns)
            if log_ns is None:  # before any simulation time: written with the first one
                self._stamp_time.hold((topic, type_name, data, receive_ns))
                return
            if self._stamp_time.held:  # at the first simulation time, or each at its own receive time
                self._write_held(None if self._stamp_time.receive_mode else log_ns)
        self._write(topic, type_name, data, log_ns)

    def _write_held(self, log_ns: int | None) -> None:
        """Write the messages held before the first simulation time at ``log_ns`` (None: their receive time)."""
        assert self._stamp_time is not None
        for topic, type_name, data, receive_ns in self._stamp_time.take_held():
            if self.failure is not None:
                self.write_errors += 1
                continue
            self._write(topic, type_name, data, receive_ns if log_ns is None else log_ns)

    def _write(self, topic: str, type_name: str, data: bytes, log_ns: int) -> None:
        try:
            if topic not in self._registered:
                self._bag.add_topic(topic, type_name, self._offered_qos(topic))
                self._registered.add(topic)
            self._bag.write(topic, data, log_ns)
        except BagWriteFailed as exc:  # the bag closed itself valid; this message is not in it
            self.write_errors += 1
            self._stop_after_failure(exc)
            return
        except Exception as exc:  # noqa: BLE001 - never let an exception escape a callback
            # (e.g. the bag closed under us at shutdown): report, count, go on.
            self.write_errors += 1
            self.get_logger().error(f"message on {topic} not recorded: {exc}", throttle_duration_sec=1.0)
            return
        self._written[self._topic_index[topic]] += 1
        self._written_total += 1
        self._last_message = time.monotonic()
        if self._progress_pub is not None and self._written_total % self._progress_every == 0:
            self._publish_progress()

    def _stop_after_failure(self, failure: BagWriteFailed) -> None:
        """A write failed: count what the bag lost, say so on the progress topic, stop."""
        self.failure = failure
        self.write_errors += failure.accepted - failure.kept  # accepted, then lost with their chunks
        self.stop_reason = "write failed"
        self.done = True
        self._publish_progress(stopped=True)

    def _publish_progress(self, stopped: bool = False) -> None:
        """Publish the messages written per topic (once closed: what the file holds)."""
        if self._progress_pub is None or self._stopped_sent:
            return
        msg = self._progress
        now_ns = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now_ns, 1_000_000_000)
        if stopped:
            held = self._bag.summary().message_counts
            msg.messages_written = array.array("Q", [held.get(t, 0) for t in self._topics])
        else:
            msg.messages_written = array.array("Q", self._written)
        subscriptions = self._raw_subscriptions
        msg.publishers_matched = array.array("I", [subscriptions[t].get_publisher_count() if t in subscriptions else 0
                                                   for t in self._topics])
        msg.write_errors = self.write_errors
        msg.stopped = stopped
        if stopped:
            self._stopped_sent = True
            if not self.context.ok():
                return
            try:
                self._progress_pub.publish(msg)
                # The last word must reach a plant waiting on it before this process goes.
                self._progress_pub.wait_for_all_acked(Duration(seconds=STOPPED_ACK_TIMEOUT_S))
            except Exception as exc:  # noqa: BLE001 - shutting down: the bag is closed already
                self.get_logger().warning(f"last progress message not sent: {exc}")
            return
        self._progress_pub.publish(msg)

    def _offered_qos(self, topic: str) -> list[QosProfile]:
        try:
            return [qos_from_rclpy(info.qos_profile) for info in self.get_publishers_info_by_topic(topic)]
        except Exception as exc:  # the graph query is informative only; never lose the message for it
            self.get_logger().warning(f"offered QoS of {topic} unknown: {exc}")
            return []

    def _tick(self) -> None:
        if self.failure is not None:
            return
        self._subscribe_known()
        try:
            self._bag.flush_if_due()
        except BagWriteFailed as exc:
            self._stop_after_failure(exc)
            return
        self._publish_progress()
        # Idle = this many ticks in a row without a new message, not only the clock: after a
        # stall (SIGSTOP, a paused VM) the first tick runs before the queued messages, and
        # must not end a recording that still has them to write.
        if self._written_total != self._total_at_tick:
            self._total_at_tick, self._idle_ticks = self._written_total, 0
        else:
            self._idle_ticks += 1
        if self._stop_after_idle_s > 0 and self._written_total \
                and self._idle_ticks >= max(1, round(self._stop_after_idle_s / TICK_PERIOD_S)) \
                and time.monotonic() - self._last_message >= self._stop_after_idle_s:
            self.stop_reason = f"no message for {self._stop_after_idle_s:g} s"
            self.done = True

    # -- closing ----------------------------------------------------------------------
    @property
    def bag(self) -> BagWriter:
        """The bag being written."""
        return self._bag

    def close(self) -> BagSummary:
        """Stop recording, close the bag, publish the last progress (stopped); idempotent.

        Returns what the bag holds. A failed last write is kept in :attr:`failure` (the bag
        is closed valid all the same).
        """
        for sub in self._raw_subscriptions.values():
            self.destroy_subscription(sub)
        self._raw_subscriptions.clear()
        if self._stamp_time is not None and self._stamp_time.held and not self._bag.closed:
            self._write_held(self._stamp_time.sim_time_ns)  # no simulation time came: at their receive time
        try:
            custom = {"recorder": "suspension_control recorder"}
            if self.write_errors:  # received, not written (analyze reports such a bag incomplete)
                custom["write_errors"] = str(self.write_errors)
            summary = self._bag.close(custom)
        except BagWriteFailed as exc:
            self._stop_after_failure(exc)
            summary = self._bag.summary()
        self._publish_progress(stopped=True)
        return summary

    def report(self, summary: BagSummary) -> int:
        """Print how the recording ended (one line and the messages per topic); the exit code."""
        if self.failure is not None:
            print_error(PROGRAM, self.failure)
            return EXIT_FAILURE
        print(f"{PROGRAM}: {self.stop_reason or 'stopped'}\n{summary.format()}", flush=True)
        if self.write_errors:
            print_error(PROGRAM, f"{self.bag.path}: {self.write_errors} messages could not be written "
                                 "(see the log)")
            return EXIT_FAILURE
        return EXIT_OK

    def finish(self) -> int:
        """In a composed graph, once its run has ended: close the bag and report; the exit code."""
        return self.report(self.close())


def spin_recorder(node: RecorderNode, duration_s: float | None = None,
                  stop_event: threading.Event | None = None) -> BagSummary:
    """Spin ``node`` until it stops by itself, ``duration_s`` passes, ``stop_event`` is set or
    the context shuts down (Ctrl-C, SIGTERM); then close the bag and return its summary."""
    executor = make_executor(node.context, node.executor_kind)
    executor.add_node(node)
    deadline = None if duration_s is None else time.monotonic() + duration_s
    try:
        while node.context.ok() and not node.done:
            if stop_event is not None and stop_event.is_set():
                break
            if deadline is not None and time.monotonic() >= deadline:
                break
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.1)
        summary = node.close()
    return summary


def record(output_path: str, topics: Sequence[str] = tuple(DEFAULT_TOPICS),
           types: Sequence[str] | None = None, *, duration_s: float | None = None,
           stop_after_idle_s: float = 0.0, stop_event: threading.Event | None = None,
           context: Any = None, **parameters: Any) -> BagSummary:
    """Record ``topics`` to ``output_path`` from Python (rclpy must be initialized).

    Stops after ``duration_s``, after ``stop_after_idle_s`` without messages, when
    ``stop_event`` is set, or on shutdown. Extra keyword arguments are recorder parameters
    (``qos_depth``, ``overwrite``, ...). Returns the messages per topic.
    """
    from rclpy.parameter import Parameter

    values = {"output_path": str(output_path), "topics": list(topics),
              "types": list(types) if types is not None else [""] * len(topics),
              "stop_after_idle_s": float(stop_after_idle_s), **parameters}
    node = RecorderNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    try:
        return spin_recorder(node, duration_s, stop_event)
    finally:
        node.destroy_node()


def _stop_on_signals(stop: threading.Event) -> None:
    """Ctrl-C and SIGTERM set ``stop``: the recorder then closes its bag and says so on the
    progress topic while ROS is still up (rclpy's own handlers would shut ROS down first)."""
    def handler(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run suspension_control recorder``; exit codes of :mod:`suspension_core.cli`."""
    stop = threading.Event()

    def make_node() -> RecorderNode:
        _stop_on_signals(stop)  # rclpy's own handlers are off (below)
        return RecorderNode()

    def run(node: RecorderNode) -> int:
        return node.report(spin_recorder(node, stop_event=stop))

    return run_node(PROGRAM, make_node, args, run=run,
                    init_options={"signal_handler_options": SignalHandlerOptions.NO})


if __name__ == "__main__":
    sys.exit(main())
