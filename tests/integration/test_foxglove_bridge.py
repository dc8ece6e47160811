"""The Foxglove bridge as a real process over DDS, read by a real WebSocket client.

- Channels: one per served topic, encoding ``cdr``, schema ``pkg/msg/Type`` in ``ros2msg``
  with the definition text the recorder writes; a topic of an unknown type is named in a
  log line and not served, the others are.
- Messages: a subscription receives binary frames (opcode 1, subscription id, log time,
  CDR payload) whose payload rclpy deserializes to the message this test published.
- Bad input: garbage on the socket (closed by the server), garbage frames (answered with an
  error status), after which a second client is still served; a port in use refuses the
  start in one line naming it, exit 2; Ctrl-C stops the bridge with exit 0.
"""
from __future__ import annotations

import asyncio
import json
import os
import re
import socket
import struct
import time
from typing import Iterator

import pytest

pytestmark = [pytest.mark.ros]

MEASUREMENT = f"/foxglove_test_{os.getpid()}/measurement"
UNKNOWN = f"/foxglove_test_{os.getpid()}/unknown"
UNKNOWN_TYPE = "no_such_msgs/msg/Nothing"
MEASUREMENT_TYPE = "suspension_msgs/msg/PlantMeasurement"
# The subprotocol foxglove-sdk 0.30 serves (the Foxglove app offers it).
SUBPROTOCOL = "foxglove.sdk.v1"
DEADLINE_S = 20.0  # a failure bound for every wait below, never a synchronisation


def bridge_cmd(*params: str) -> list[str]:
    return ["ros2", "run", "suspension_control", "foxglove_bridge", "--ros-args", "-p", "port:=0",
            *[arg for p in params for arg in ("-p", p)]]


def wait_for_port(proc) -> int:
    """The port the bridge logs once it serves (it was started with port 0: any free one)."""
    deadline = time.monotonic() + DEADLINE_S
    while True:
        found = re.search(r"on ws://127\.0\.0\.1:(\d+)", proc.output())
        if found:
            return int(found.group(1))
        assert proc.running() and time.monotonic() < deadline, proc.output()
        time.sleep(0.05)  # a poll period


class Publisher:
    """PlantMeasurement on MEASUREMENT from this process; keeps what it sent."""

    def __init__(self, context) -> None:
        from rclpy.node import Node

        from suspension_msgs.msg import PlantMeasurement
        from suspension_ros.qos import SAMPLE_QOS

        self.node = Node("foxglove_test_publisher", context=context)
        self.pub = self.node.create_publisher(PlantMeasurement, MEASUREMENT, SAMPLE_QOS)
        self.sent: dict[int, object] = {}

    def wait_matched(self, proc) -> None:
        deadline = time.monotonic() + DEADLINE_S
        while self.pub.get_subscription_count() < 1:
            assert proc.running() and time.monotonic() < deadline, proc.output()
            time.sleep(0.02)

    def publish(self, sequence: int) -> None:
        from suspension_msgs.msg import PlantMeasurement

        msg = PlantMeasurement()
        msg.header.stamp.sec, msg.header.stamp.nanosec = 12, sequence
        msg.header.frame_id = f"m{sequence}"
        msg.deflection_m = 1e-3 * sequence
        msg.sprung_accel_m_s2 = -0.5 * sequence
        self.sent[sequence] = msg
        self.pub.publish(msg)


@pytest.fixture
def publisher(rclpy_context) -> Iterator[Publisher]:
    pub = Publisher(rclpy_context)
    yield pub
    pub.node.destroy_node()


async def hello(url: str):
    """Connect; return the connection, serverInfo and the advertised channels."""
    import websockets

    ws = await websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None)
    info = json.loads(await asyncio.wait_for(ws.recv(), DEADLINE_S))
    assert info["op"] == "serverInfo", info
    advertise = json.loads(await asyncio.wait_for(ws.recv(), DEADLINE_S))
    assert advertise["op"] == "advertise", advertise
    return ws, info, advertise["channels"]


async def receive_messages(ws, channel_id: int, publisher: Publisher, first: int, count: int) -> list:
    """Subscribe to ``channel_id``, publish until ``count`` messages arrive; the decoded frames."""
    subscription_id = 40 + first
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": subscription_id,
                                                                     "channelId": channel_id}]}))
    frames, sequence = [], first
    deadline = time.monotonic() + DEADLINE_S
    while len(frames) < count:
        assert time.monotonic() < deadline, f"{len(frames)} of {count} messages within {DEADLINE_S} s"
        # The bridge's subscription matched the publisher, but the server may not yet have
        # processed the subscribe request: publish until messages come, then count them.
        publisher.publish(sequence)
        sequence += 1
        try:
            frame = await asyncio.wait_for(ws.recv(), 0.1)
        except asyncio.TimeoutError:
            continue
        if isinstance(frame, bytes):
            frames.append(frame)
    return frames


def decode(frame: bytes) -> tuple[int, int, object]:
    """A message-data frame: opcode 1, subscription id (uint32), log time (uint64 ns), CDR payload."""
    from rclpy.serialization import deserialize_message

    from suspension_msgs.msg import PlantMeasurement

    opcode, subscription_id, log_time_ns = struct.unpack_from("<BIQ", frame)
    assert opcode == 1, frame[:16]
    return subscription_id, log_time_ns, deserialize_message(frame[13:], PlantMeasurement)


def test_channels_schemas_and_messages(start_process, publisher) -> None:
    from suspension_control.recording import lookup_definition

    proc = start_process(bridge_cmd(f"topics:=['{MEASUREMENT}', '{UNKNOWN}']",
                                    f"types:=['{MEASUREMENT_TYPE}', '{UNKNOWN_TYPE}']"))
    port = wait_for_port(proc)
    assert re.search(rf"not serving {re.escape(UNKNOWN)} \({UNKNOWN_TYPE}\): unknown schema", proc.output())
    publisher.wait_matched(proc)

    async def run() -> tuple[list, list]:
        ws, info, channels = await hello(f"ws://127.0.0.1:{port}")
        try:
            assert info["name"] == "suspension_control"
            assert len(channels) == 1, channels
            channel = channels[0]
            before_ns = time.time_ns()
            frames = await receive_messages(ws, channel["id"], publisher, 0, 5)
            after_ns = time.time_ns()
        finally:
            await ws.close()
        return channels, [(before_ns, after_ns), frames]

    channels, (window, frames) = asyncio.run(run())
    channel = channels[0]
    assert (channel["topic"], channel["encoding"], channel["schemaName"], channel["schemaEncoding"]) == \
        (MEASUREMENT, "cdr", MEASUREMENT_TYPE, "ros2msg")
    assert channel["schema"] == lookup_definition(MEASUREMENT_TYPE).text
    assert "MSG: std_msgs/Header" in channel["schema"]
    from rclpy.serialization import serialize_message

    for frame in frames:
        subscription_id, log_time_ns, msg = decode(frame)
        assert subscription_id == 40
        assert window[0] <= log_time_ns <= window[1]  # the receive time (wall clock without sim time)
        sequence = msg.header.stamp.nanosec
        sent = publisher.sent[sequence]
        # The same message, the same length: the bytes may differ from serialize_message's only in the CDR
        # alignment padding (rclpy leaves the padding after the frame_id string uninitialized; checked).
        assert msg == sent and len(frame) - 13 == len(serialize_message(sent))
        assert msg.header.frame_id == f"m{sequence}" and msg.deflection_m == pytest.approx(1e-3 * sequence)
    assert proc.stop() == 0, proc.output()


def test_garbage_clients_leave_the_bridge_serving(start_process, publisher) -> None:
    proc = start_process(bridge_cmd(f"topics:=['{MEASUREMENT}']", f"types:=['{MEASUREMENT_TYPE}']"))
    port = wait_for_port(proc)
    publisher.wait_matched(proc)

    # Not even a WebSocket handshake: the server drops the connection.
    with socket.create_connection(("127.0.0.1", port), timeout=DEADLINE_S) as raw:
        raw.sendall(b"\x00\xffgarbage\r\n\r\n" * 8)
        answer = b""
        while chunk := raw.recv(4096):  # until the server closes (socket timeout: the failure bound)
            answer += chunk
        assert not answer or answer.startswith(b"HTTP/1.1 4"), answer

    async def run() -> None:
        ws, _, _ = await hello(f"ws://127.0.0.1:{port}")
        # Frames the protocol does not know: an error status for each, the connection kept.
        for garbage in ("{not json", b"\xff\x00\x01garbage"):
            await ws.send(garbage)
            status = json.loads(await asyncio.wait_for(ws.recv(), DEADLINE_S))
            assert status["op"] == "status" and status["level"] == 2 and "Invalid message" in status["message"]
        await ws.close()
        # A second client is served as the first would have been.
        ws, _, channels = await hello(f"ws://127.0.0.1:{port}")
        try:
            frames = await receive_messages(ws, channels[0]["id"], publisher, 1000, 3)
        finally:
            await ws.close()
        for frame in frames:
            _, _, msg = decode(frame)
            assert msg == publisher.sent[msg.header.stamp.nanosec]

    asyncio.run(run())
    assert proc.running(), proc.output()
    assert proc.stop() == 0, proc.output()


def test_port_in_use_refused_in_one_line(start_process) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = start_process(bridge_cmd(f"port:={port}"))  # the later -p port wins
        assert proc.wait(DEADLINE_S) == 2, proc.output()
    errors = [line for line in proc.output().splitlines() if "error" in line]
    assert len(errors) == 1, proc.output()
    assert f"parameter 'port': cannot serve on 127.0.0.1:{port}" in errors[0] and "in use" in errors[0]
    assert "Traceback" not in proc.output()


@pytest.mark.parametrize("layout, params", [("quarter_car.json", "bridge.yaml"),
                                            ("full_vehicle.json", "vehicle_bridge.yaml")])
def test_shipped_layouts_plot_fields_the_bridge_serves(config_dir, layout, params) -> None:
    """Every message path of a shipped layout: a topic of its params file and a field of that topic's type."""
    import yaml

    from suspension_control.recording import lookup_definition

    values = yaml.safe_load((config_dir / "nodes/foxglove" / params).read_text())["foxglove_bridge"]["ros__parameters"]
    types = dict(zip(values["topics"], values["types"]))
    panels = json.loads((config_dir / "foxglove" / layout).read_text())["configById"]
    paths = [p["value"] for panel in panels.values() for p in panel["paths"]]
    assert len(paths) >= 10
    for path in paths:
        topic, _, field = path.partition(".")
        assert topic in types, path
        own_fields = lookup_definition(types[topic]).text.split("=" * 80)[0]
        name = re.sub(r"\[\d+\]$", "", field)
        assert re.search(rf"^\S+(\[\])?\s+{name}\b", own_fields, re.M), path
