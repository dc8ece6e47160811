"""suspension_ros.wire and the nodes' serialized samples against rclpy's own CDR.

What the plant node publishes (measurement, clock), what the controller node publishes
(command) and what each decodes from the other are checked against ``serialize_message``
and ``deserialize_message``: the same bytes but for the alignment padding (rclpy leaves it
uninitialized, the packed bytes have zeros), and rclpy reads the packed bytes back to the
message with the same values.
"""
from __future__ import annotations

import importlib
import math
from types import MethodType, SimpleNamespace

import numpy as np
import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")
msgs = pytest.importorskip("suspension_msgs.msg")
from builtin_interfaces.msg import Time  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from quarter_car_sim.pacing import Sample  # noqa: E402
from quarter_car_sim.plant import PlantState  # noqa: E402
from suspension_core.cdr_layout import PRIMITIVES, build_layout, rosidl_fields, rosidl_resolver  # noqa: E402
from suspension_ros.wire import ENCAPSULATION, Unpacker, message_struct  # noqa: E402

serialize, deserialize = rclpy_serialization.serialize_message, rclpy_serialization.deserialize_message
RESOLVE = rosidl_resolver(importlib.import_module)


def _value_bytes(message) -> list[int]:
    """The byte positions of ``message``'s serialization that hold values (not alignment padding)."""
    fields = rosidl_fields(type(message))
    lengths = {}
    if hasattr(message, "header"):
        lengths["header.frame_id"] = len(message.header.frame_id.encode())
    if hasattr(message, "vertex_weights"):
        lengths["vertex_weights"] = len(message.vertex_weights)
    layout = build_layout(fields, RESOLVE, lengths)
    positions = list(range(4))
    for f in layout.fields:
        size = f.count + 1 if f.kind == "string" else f.count * PRIMITIVES[f.ros_type][1]
        positions += range(f.offset, f.offset + size)
    return positions


def _rosbags_decode(data: bytes, message_class):
    """``data`` decoded by rosbags (the reader of bags outside ROS), from the installed definition."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from suspension_control.recording.definitions import lookup_definition, types_from_schema

    type_name = f"{message_class.__module__.split('.')[0]}/msg/{message_class.__name__}"
    store = get_typestore(Stores.EMPTY)
    store.register(types_from_schema(get_types_from_msg, lookup_definition(type_name).text, type_name))
    return store.deserialize_cdr(data, type_name)


def assert_same_cdr(packed: bytes, message) -> None:
    """The value bytes of rclpy's serialization, up to the last field (what is sent), readable by rosbags."""
    reference = serialize(message)
    positions = _value_bytes(message)
    assert len(packed) == positions[-1] + 1 <= len(reference)
    assert [packed[i] for i in positions] == [reference[i] for i in positions]
    _assert_same_values(message, deserialize(packed, type(message)))
    _assert_same_values(message, _rosbags_decode(packed, type(message)))


def _assert_same_values(message, decoded, where: str = "") -> None:
    """Every field of a rclpy ``message`` equals its rosbags-decoded counterpart (NaN equals NaN)."""
    for name in message.get_fields_and_field_types():
        expected, got = getattr(message, name), getattr(decoded, name)
        if hasattr(expected, "get_fields_and_field_types"):
            _assert_same_values(expected, got, f"{where}{name}.")
        elif isinstance(expected, str):
            assert got == expected, where + name
        else:
            same = np.array_equal(np.asarray(got, dtype=float), np.asarray(expected, dtype=float), equal_nan=True)
            assert same, (where + name, got, expected)


def _measurement(frame_id: str = "mujoco", k: int = 1234567) -> "msgs.PlantMeasurement":
    m = msgs.PlantMeasurement()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
    m.header.frame_id = frame_id
    m.sequence = k
    m.deflection_m, m.deflection_rate_m_s, m.sprung_accel_m_s2 = -0.0123, 0.456, -7.89
    m.sprung_height_m, m.unsprung_height_m, m.road_height_m, m.tire_force_n = 0.01, -0.02, -0.04, 4321.5
    m.wheel_in_contact = True
    m.applied_force_n = -1500.25
    m.actuator_power_w, m.damper_level = 12.5, 0.25
    m.travel_min_m, m.travel_max_m = -0.08, 0.09
    m.flags = msgs.PlantMeasurement.FLAG_FAILSAFE_ACTIVE | msgs.PlantMeasurement.FLAG_END_STOP
    return m


@pytest.mark.parametrize("frame_id", ["mujoco", "two_dof", ""])
def test_the_plant_publishes_rclpys_measurement_and_clock(frame_id: str) -> None:
    from quarter_car_sim.nodes import plant_graph, plant_node

    expected = _measurement(frame_id)
    published: list[bytes] = []
    clocks: list[bytes] = []
    encoded = frame_id.encode()
    node = SimpleNamespace(
        dt_ns=1_000_000, _clock_subscribed=True, _clock_pub=SimpleNamespace(publish=clocks.append),
        _meas_pub=SimpleNamespace(publish=published.append), _frame_id=encoded, _frame_id_length=len(encoded) + 1,
        _pack_measurement=message_struct(msgs.PlantMeasurement, {"header.frame_id": len(encoded)})[0].pack,
        _travel_m=(expected.travel_min_m, expected.travel_max_m))
    for method in ("_measurement_bytes", "_publish_clock"):  # what PlantNode.publish calls of its base
        setattr(node, method, MethodType(getattr(plant_graph.PlantGraph, method), node))
    state = PlantState(0.0, expected.deflection_m, expected.deflection_rate_m_s, expected.sprung_accel_m_s2,
                       expected.sprung_height_m, expected.unsprung_height_m, expected.road_height_m,
                       expected.tire_force_n, True, True)
    plant_node.PlantNode.publish(node, expected.sequence, Sample(state, expected.applied_force_n, failsafe=True,
                                                                   power_w=12.5, damper_level=0.25))
    assert_same_cdr(published[0], expected)
    assert_same_cdr(clocks[0], Clock(clock=expected.header.stamp))
    node._clock_subscribed = False  # nobody subscribes: no clock
    plant_node.PlantNode.publish(node, expected.sequence, Sample(state, expected.applied_force_n, failsafe=True,
                                                                   power_w=12.5, damper_level=0.25))
    assert len(clocks) == 1 and len(published) == 2


@pytest.mark.parametrize("weights", [[], [0.25, 0.75], [0.2, 0.3, 0.5]])
def test_the_controller_publishes_rclpys_command(weights: list[float]) -> None:
    from suspension_control.nodes import controller_node

    published: list[bytes] = []
    strategy = SimpleNamespace(rho=math.nan if not weights else 0.375, alpha=weights)
    node = SimpleNamespace(
        runtime=SimpleNamespace(step=lambda *args: -987.5, strategy=strategy, failsafe=bool(weights),
                                settings=SimpleNamespace(failsafe_damping_n_s_m=1500.0)),
        _pack_command={}, compute_statistics=SimpleNamespace(record=lambda *args: None),
        _command_pub=SimpleNamespace(publish=published.append))
    controller_node.ControllerNode._answer(node, 4242, 4, 242_000_000, 0.01, 0.2, -3.0, False, 0)
    expected = msgs.ForceCommand(measurement_sequence=4242, force_n=-987.5, rho=strategy.rho,
                                 vertex_weights=weights, failsafe=bool(weights), damping_n_s_m=math.nan,
                                 damper_current_a=math.nan)   # an active strategy: no damper command
    expected.header.stamp.sec, expected.header.stamp.nanosec = 4, 242_000_000
    assert_same_cdr(published[0], expected)
    decoded = deserialize(published[0], msgs.ForceCommand)
    assert decoded.measurement_sequence == 4242 and decoded.force_n == -987.5 and decoded.failsafe == bool(weights)
    assert list(decoded.vertex_weights) == weights
    assert (math.isnan(decoded.rho) and not weights) or decoded.rho == 0.375


@pytest.mark.parametrize("frame_id", ["", "x", "controller-with-a-frame"])
def test_the_plant_decodes_any_command(frame_id: str) -> None:
    from quarter_car_sim.nodes import plant_graph

    command = msgs.ForceCommand(measurement_sequence=77, force_n=12.5, vertex_weights=[0.5, 0.5])
    command.header.frame_id = frame_id
    decoded = plant_graph.decode_command(serialize(command))
    assert (decoded.measurement_sequence, decoded.force_n) == (77, 12.5)
    assert plant_graph.decode_command(command) is command  # a message is taken as it is


@pytest.mark.parametrize("frame_id", ["mujoco", "two_dof", ""])
def test_the_controller_reads_the_measurement_rclpy_serializes(frame_id: str) -> None:
    from suspension_control.nodes import controller_node as c

    message = _measurement(frame_id)
    values = c._UNPACK_MEASUREMENT(serialize(message))
    assert (values[c._SEQUENCE], values[c._SEC], values[c._NANOSEC], values[c._FLAGS]) == (
        message.sequence, message.header.stamp.sec, message.header.stamp.nanosec, message.flags)
    assert (values[c._DEFLECTION], values[c._RATE], values[c._ACCEL]) == (
        message.deflection_m, message.deflection_rate_m_s, message.sprung_accel_m_s2)


def test_unpacker_leaves_what_is_not_little_endian_cdr_to_rclpy() -> None:
    unpack = Unpacker(msgs.ForceCommand, last_field="force_n")
    little = serialize(msgs.ForceCommand(measurement_sequence=5, force_n=1.5))
    assert unpack(little)[-2:] == (5, 1.5)
    with pytest.raises(Exception):  # not CDR at all: rclpy refuses it
        unpack(b"\x00\x00" + little[2:])


def test_message_struct_names_its_items() -> None:
    packer, items = message_struct(Clock)
    assert items == ("encapsulation", "clock.sec", "clock.nanosec")
    assert_same_cdr(packer.pack(ENCAPSULATION, 3, 4), Clock(clock=Time(sec=3, nanosec=4)))
