"""suspension_core.cdr_layout against rclpy's own CDR (serialize_message / deserialize_message).

For the project's three sample messages, filled with values that exercise every field kind
(strings of several lengths, empty and non-empty sequences, bools, large unsigned
integers), the layout's bytes are rclpy's byte for byte (alignment padding aside: rclpy
leaves it uninitialized), rclpy reads the layout's bytes back to the same message, and the
layout (one message through its struct, many through its numpy dtype) reads rclpy's bytes
to the same values. The layout is the same whether built from the generated classes or
from the ros2msg schema text a bag stores.
"""
from __future__ import annotations

import importlib
import math
from typing import Any

import numpy as np
import pytest

from suspension_core.cdr_layout import (ENCAPSULATION_LE, LENGTH_SUFFIX, PRIMITIVES, LayoutError, build_layout,
                                        layout_of_message, message_lengths, parse_type, rosidl_fields,
                                        rosidl_resolver, schema_resolver)

rclpy_serialization = pytest.importorskip("rclpy.serialization")
msgs = pytest.importorskip("suspension_msgs.msg")

RESOLVE = rosidl_resolver(importlib.import_module)


def _measurement(k: int, frame_id: str) -> Any:
    m = msgs.PlantMeasurement()
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = k, 999_999_999 - k, frame_id
    m.sequence = 2 ** 64 - 1 - k
    for i, name in enumerate(("deflection_m", "deflection_rate_m_s", "sprung_accel_m_s2", "sprung_height_m",
                              "unsprung_height_m", "road_height_m", "tire_force_n", "applied_force_n",
                              "travel_min_m", "travel_max_m")):
        setattr(m, name, (k + 1) * math.pi * 10.0 ** (i - 5) * (-1) ** i)
    m.wheel_in_contact = bool(k % 2)
    m.flags = 0xFFFFFFFF - k
    return m


def _command(k: int, weights: list[float], frame_id: str = "") -> Any:
    c = msgs.ForceCommand()
    c.header.stamp.sec, c.header.stamp.nanosec, c.header.frame_id = -k, k, frame_id
    c.measurement_sequence, c.force_n, c.rho = k * 7919, -1234.5678 * k, 1.0 / (k + 3)
    c.vertex_weights = weights
    c.failsafe = k % 3 == 0
    return c


def _status(k: int, mode: str, fault_text: str, weights: list[float]) -> Any:
    s = msgs.ControllerStatus()
    s.header.stamp.sec = k
    s.strategy, s.controller_file, s.mode, s.fault_text = "lpv", "config/controllers/lpv.yaml", mode, fault_text
    s.rho, s.vertex_weights, s.force_n = 0.25 * k, weights, 3.5e-3 * k
    for i, name in enumerate(("period_mean_s", "period_p99_s", "period_max_s", "compute_mean_s", "compute_p99_s",
                              "compute_max_s")):
        setattr(s, name, 1e-3 * (i + 1) + k)
    for i, name in enumerate(("updates", "missed_periods", "stale_inputs", "invalid_inputs", "saturated_updates",
                              "failsafe_updates", "sequence_gaps", "duplicate_measurements", "backward_jumps",
                              "forward_jumps", "sequence_wraps", "implausible_stamps", "interrupted_inputs")):
        setattr(s, name, 2 ** 63 + i * 1000 + k)
    s.fault_flags, s.failsafe_active = 127 - k, k % 2 == 1
    return s


CASES = {
    "measurement": [_measurement(k, "mujoco") for k in range(5)],
    "measurement, empty frame_id": [_measurement(k, "") for k in range(3)],
    "command, no weights": [_command(k, []) for k in range(4)],
    "command, 2 weights": [_command(k, [0.25 * k, 1.0 - 0.25 * k]) for k in range(4)],
    "command, 1 weight, frame_id": [_command(k, [float(k)], "abcd") for k in range(3)],
    "status": [_status(k, "lockstep", "", [0.5, 0.5]) for k in range(3)],
    "status, fault text, no weights": [_status(k, "realtime", "force command clipped", []) for k in range(3)],
}


def _value(message: Any, name: str) -> Any:
    for part in name.split("."):
        message = getattr(message, part)
    return list(message) if not isinstance(message, (str, bytes, int, float, bool)) else message


def _fields(message: Any) -> list[tuple[str, str]]:
    return rosidl_fields(type(message))


def _lengths(message: Any) -> dict[str, int]:
    return message_lengths(_fields(message), RESOLVE, rclpy_serialization.serialize_message(message))


def _field_bytes(layout: Any, data: bytes) -> dict[str, bytes]:
    """The bytes of every field (not the padding between them)."""
    out = {"<encapsulation>": data[:4]}
    for f in layout.fields:
        size = f.count + 1 if f.kind == "string" else PRIMITIVES[f.ros_type][1] * f.count
        out[f.name] = data[f.offset:f.offset + size]
    return out


@pytest.mark.parametrize("case", sorted(CASES))
def test_layout_packs_rclpys_bytes_and_rclpy_reads_them_back(case: str) -> None:
    for message in CASES[case]:
        layout = build_layout(_fields(message), RESOLVE, _lengths(message), type(message).__name__)
        reference = rclpy_serialization.serialize_message(message)
        packed = layout.pack({name: _value(message, name) for name in layout.value_names()})
        assert len(packed) == len(reference) == layout.serialized_size
        assert _field_bytes(layout, packed) == _field_bytes(layout, reference)
        assert packed[:4] == ENCAPSULATION_LE
        assert rclpy_serialization.deserialize_message(packed, type(message)) == message


@pytest.mark.parametrize("case", sorted(CASES))
def test_layout_reads_rclpys_bytes_one_by_one_and_all_at_once(case: str) -> None:
    messages = CASES[case]
    serialized = [rclpy_serialization.serialize_message(m) for m in messages]
    layout = layout_of_message(_fields(messages[0]), RESOLVE, serialized[0])
    for message, data in zip(messages, serialized):
        assert layout.unpack(data) == {name: _value(message, name) for name in layout.value_names()}
    length = len(serialized[0])
    assert {len(d) for d in serialized} == {length}
    table = np.frombuffer(b"".join(serialized), dtype=layout.array_dtype(length))
    for f in layout.fields:
        if f.kind == "string" and f.count == 0:
            assert f.name not in table.dtype.names
            continue
        column = table[f.name]
        for message, got in zip(messages, column):
            if f.kind == "length":
                assert got == f.value
            elif f.kind == "string":
                assert got.decode() == _value(message, f.name)
            elif f.shape:
                assert got.tolist() == _value(message, f.name)
            else:
                assert got.item() == _value(message, f.name)


def test_offsets_of_the_measurement() -> None:
    layout = build_layout(_fields(msgs.PlantMeasurement()), RESOLVE, {"header.frame_id": 6})
    assert layout.offsets["header.stamp.sec"] == 4 and layout.offsets["header.frame_id" + LENGTH_SUFFIX] == 12
    assert layout.offsets["header.frame_id"] == 16 and layout.offsets["sequence"] == 28  # 8-aligned after the header
    assert layout.offsets["wheel_in_contact"] == 92 and layout.offsets["applied_force_n"] == 100
    assert layout.offsets["actuator_power_w"] == 108 and layout.offsets["damper_level"] == 116
    assert layout.size == layout.serialized_size == 144
    assert layout.dtype.itemsize == 144 and layout.array_dtype(148).itemsize == 148


@pytest.mark.parametrize("message", [msgs.PlantMeasurement(), msgs.ForceCommand(), msgs.ControllerStatus()],
                         ids=lambda m: type(m).__name__)
def test_the_schema_text_of_a_bag_gives_the_same_layout_as_the_classes(message: Any) -> None:
    from suspension_control.recording.definitions import lookup_definition

    name = f"suspension_msgs/msg/{type(message).__name__}"
    fields, resolver = schema_resolver(lookup_definition(name).text, name)
    data = rclpy_serialization.serialize_message(message)
    from_schema = layout_of_message(fields, resolver, data)
    from_classes = layout_of_message(_fields(message), RESOLVE, data)
    assert [(f.name, f.kind, f.offset, f.shape, f.value) for f in from_schema.fields] == \
           [(f.name, f.kind, f.offset, f.shape, f.value) for f in from_classes.fields]
    assert from_schema.struct.format == from_classes.struct.format


def test_type_names_of_ros_and_rosidl() -> None:
    assert parse_type("float64[]") == parse_type("sequence<double>") == parse_type("float64[<=3]")
    assert parse_type("sequence<double, 3>").sequence and parse_type("double[4]").count == 4
    assert parse_type("string<=8").base == "string" and parse_type("boolean").base == "bool"
    with pytest.raises(LayoutError, match="wstring"):
        parse_type("wstring")


def test_refusals_name_the_field() -> None:
    layout = build_layout([("name", "string"), ("values", "float64[]")], lambda _: None, {"name": 2, "values": 1})
    with pytest.raises(LayoutError, match="name has 3 bytes"):
        layout.pack({"name": "abc", "values": [1.0]})
    with pytest.raises(LayoutError, match="values has 2 elements"):
        layout.pack({"name": "ab", "values": [1.0, 2.0]})
    other = build_layout([("name", "string"), ("values", "float64[]")], lambda _: None, {"name": 2, "values": 2})
    with pytest.raises(LayoutError, match="values#length is 2"):
        layout.unpack(other.pack({"name": "ab", "values": [1.0, 2.0]}))
    with pytest.raises(LayoutError, match="unknown message type 'pkg/Missing'"):
        build_layout([("x", "pkg/Missing")], lambda _: None)
    with pytest.raises(LayoutError, match="exceeds"):
        message_lengths([("name", "string")], lambda _: None, ENCAPSULATION_LE + b"\xff\xff\x00\x00")
