"""Foxglove bridge: the graph's topics served live over the Foxglove WebSocket protocol.

``ros2 run suspension_control foxglove_bridge`` subscribes (raw, serialized) to the
configured topics and serves them on ``ws://127.0.0.1:8765`` with the foxglove-sdk
WebSocket server, as the ROS foxglove_bridge does: one channel per topic, message
encoding ``cdr``, schema encoding ``ros2msg`` with the full message definition (the text
the recorder writes into a bag, :func:`suspension_control.recording.lookup_definition`),
and each message's CDR bytes forwarded unchanged with its log time (the receive time; the
node's clock with ``use_sim_time``, which the server then also broadcasts as its time).

A topic whose type has no installed definition, or whose type cannot be imported, is not
served: it is named in one log line and the others go on. The bridge only reads; it never
publishes into the graph. Its parameters are the table :data:`PARAMETERS`
(config/nodes/foxglove/bridge.yaml for the quarter car, vehicle_bridge.yaml for the full
vehicle; docs/foxglove.md).

A port that cannot be bound (in use, or not permitted) refuses the start in one line
naming it, exit code 2: like an output file that exists, the fix is another value of a
parameter.
"""
from __future__ import annotations

import sys
import time
from typing import Any, Optional

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from suspension_control.recording import UnknownMessageTypeError, lookup_definition, message_class
from suspension_control.recording.definitions import topic_types
from suspension_core.cli import UsageError, one_line
from suspension_core.parameters import ParameterSpec, ParameterTable
from suspension_ros.discovery import take_known_types
from suspension_ros.node_runner import run_node
from suspension_ros.parameters import declare_table

PROGRAM = "foxglove_bridge"
DEFAULT_TOPICS = ["/suspension/measurement", "/suspension/force_command", "/suspension/controller_status"]
DEFAULT_TYPES = ["suspension_msgs/msg/PlantMeasurement", "suspension_msgs/msg/ForceCommand",
                 "suspension_msgs/msg/ControllerStatus"]
DISCOVERY_PERIOD_S = 0.5   # how often topics still waiting for their type are looked up in the graph
TIME_PERIOD_S = 0.05       # how often the sim time is broadcast (use_sim_time only)

#: The bridge's parameters (config/nodes/foxglove/bridge.yaml sets them).
PARAMETERS = ParameterTable(PROGRAM, (
    ParameterSpec("topics", DEFAULT_TOPICS, "Topics to serve (at least one, none empty, no duplicate)",
                  runtime=False),
    ParameterSpec("types", DEFAULT_TYPES, "Message type per topic (pkg/msg/Type); '' = discover from the graph "
                  "once a publisher appears ([] = every one discovered)", runtime=False),
    ParameterSpec("host", "127.0.0.1", "Address the WebSocket server binds to", runtime=False),
    ParameterSpec("port", 8765, "WebSocket port (0 = any free port, logged)", 0, 65535, runtime=False),
    ParameterSpec("qos_depth", 100, "Keep-last depth of the reliable subscriptions", 1, 100000, runtime=False),
    ParameterSpec("server_name", "suspension_control", "Server name shown by the Foxglove app", runtime=False),
))


class FoxgloveBridge(Node):
    """Serve topics over the Foxglove WebSocket protocol. Parameters: :data:`PARAMETERS`.

    Attributes
    ----------
    port : int
        The port the server listens on (the one chosen when the parameter is 0).
    skipped : dict
        Topic -> why it is not served (unknown type or definition).

    Raises
    ------
    UsageError, ParameterError
        A bad parameter, or a port that cannot be bound (exit code 2 in :func:`main`).
    """

    def __init__(self, node_name: str = PROGRAM, **kwargs: Any) -> None:
        import foxglove
        from foxglove.websocket import Capability

        super().__init__(node_name, **kwargs)
        p = declare_table(self, PARAMETERS)
        topics = list(p["topics"])
        self._pending_types = dict(zip(topics, topic_types(topics, list(p["types"]))))
        self._qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                               depth=int(p["qos_depth"]), durability=DurabilityPolicy.VOLATILE)
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._foxglove = foxglove
        # A context of its own: channels reach this server only (and a test process may hold several).
        self._fox_context = foxglove.Context()
        host, port = p["host"], int(p["port"])
        try:
            self._fox_server = foxglove.start_server(
                name=p["server_name"], host=host, port=port, context=self._fox_context,
                capabilities=[Capability.Time] if self._sim_time else [])
        except Exception as exc:  # FoxgloveError (a RuntimeError): bind failed, bad address
            raise UsageError(f"parameter 'port': cannot serve on {host}:{port}: {one_line(exc)} "
                             "(another bridge running? choose another with -p port:=N)") from None
        self.port = int(self._fox_server.port)
        self._fox_channels: dict[str, Any] = {}
        self._raw_subscriptions: dict[str, Any] = {}
        self.skipped: dict[str, str] = {}
        self._subscribe_known()
        self.create_timer(DISCOVERY_PERIOD_S, self._subscribe_known)
        if self._sim_time:
            self.create_timer(TIME_PERIOD_S, self._broadcast_time)
        waiting = f" (waiting for the type of {list(self._pending_types)})" if self._pending_types else ""
        self.get_logger().info(f"serving {self.served_topics} on ws://{host}:{self.port}{waiting}")

    def _subscribe_known(self) -> None:
        """Subscribe to every pending topic whose type is given or now known from the graph."""
        newly_skipped = []
        for topic, type_name in take_known_types(self, self._pending_types, "serving"):
            try:
                cls = message_class(type_name)
                definition = lookup_definition(type_name)
            except UnknownMessageTypeError as exc:
                self.skipped[topic] = one_line(exc)
                newly_skipped.append(f"{topic} ({type_name})")
                continue
            schema = self._foxglove.Schema(name=definition.type_name, encoding="ros2msg",
                                           data=definition.text.encode("utf-8"))
            channel = self._foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._fox_context)
            self._fox_channels[topic] = channel
            self._raw_subscriptions[topic] = self.create_subscription(
                cls, topic, lambda data, _c=channel: self._forward(_c, data), self._qos, raw=True)
        if newly_skipped:
            reasons = "; ".join(self.skipped[t.split(" ")[0]] for t in newly_skipped)
            self.get_logger().error(f"not serving {', '.join(newly_skipped)}: unknown schema ({reasons})")

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds if self._sim_time else time.time_ns()

    def _forward(self, channel: Any, data: bytes) -> None:
        try:
            channel.log(data, log_time=self._now_ns())
        except Exception as exc:  # noqa: BLE001 - never let an exception escape a callback
            self.get_logger().error(f"message on {channel.topic()} not forwarded: {exc}", throttle_duration_sec=1.0)

    def _broadcast_time(self) -> None:
        if self._fox_server is not None:
            self._fox_server.broadcast_time(self._now_ns())

    @property
    def served_topics(self) -> list[str]:
        """The topics with a channel (subscribed and advertised)."""
        return list(self._fox_channels)

    def stop(self) -> None:
        """Stop the server and close the channels; idempotent (:func:`run_node` calls it at shutdown)."""
        server: Optional[Any] = getattr(self, "_fox_server", None)
        if server is None:
            return
        self._fox_server = None
        for channel in self._fox_channels.values():
            channel.close()
        server.stop()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run suspension_control foxglove_bridge``; exit codes of :mod:`suspension_core.cli`."""
    return run_node(PROGRAM, FoxgloveBridge, args)


if __name__ == "__main__":
    sys.exit(main())
