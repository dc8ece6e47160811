"""load_run decodes each topic's messages all at once; the values are those of the per-message path.

The bag holds rclpy's own CDR (``serialize_message``, what the nodes publish and the
recorder writes, padded to 4 bytes as on the wire), with the things a real run has: a duplicated
and a reordered measurement, NaN and signed values, a bool byte, LPV vertex weights, and
a ControllerStatus whose fault text appears mid-run (no single layout: decoded one by
one). The real recorder's bags are compared the same way in
tests/integration/test_recording.py (check_analysis).
"""
from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from suspension_control.analysis.run_data import load_run
from suspension_control.recording import BagWriter, read_bag
from suspension_control.recording.reader import decode_columns
from suspension_core.cdr_layout import layout_of_message, rosidl_fields, rosidl_resolver

serialization = pytest.importorskip("rclpy.serialization")
msgs = pytest.importorskip("suspension_msgs.msg")

TOPICS = ("/suspension/measurement", "/suspension/force_command", "/suspension/controller_status")
TYPES = ("suspension_msgs/msg/PlantMeasurement", "suspension_msgs/msg/ForceCommand",
         "suspension_msgs/msg/ControllerStatus")


def _wire(message: object) -> bytes:
    """rclpy's CDR as the recorder receives it: the payload padded to 4 bytes (rclpy's buffer may
    end with 4 more, counted for an empty sequence's alignment, which rosbags refuses)."""
    import importlib

    data = serialization.serialize_message(message)
    fields_ = rosidl_fields(type(message))
    size = layout_of_message(fields_, rosidl_resolver(importlib.import_module), data).size
    return data[:-(-size // 4) * 4]


def _write(path: Path, steps: int = 600, weights: int = 2, changing_status: bool = True) -> Path:
    rng = np.random.default_rng(7)
    with BagWriter(path, flush_interval_s=0, chunk_size_bytes=8 * 1024) as bag:
        for topic, type_name in zip(TOPICS, TYPES):
            bag.add_topic(topic, type_name)
        order = list(range(steps))
        order[10], order[11] = order[11], order[10]  # one reordered pair
        order.insert(50, 49)  # one duplicate
        for k in order:
            m = msgs.PlantMeasurement()
            m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = k // 1000, (k % 1000) * 10**6, "mujoco"
            m.sequence = k
            for name in ("deflection_m", "deflection_rate_m_s", "sprung_accel_m_s2", "sprung_height_m",
                         "unsprung_height_m", "road_height_m", "tire_force_n", "applied_force_n"):
                setattr(m, name, float(rng.normal() * 10.0 ** rng.integers(-6, 4)))
            m.travel_min_m, m.travel_max_m = -0.08, 0.08
            m.deflection_m = math.nan if k == 77 else m.deflection_m
            m.wheel_in_contact, m.flags = k % 17 != 0, (8 if k % 13 == 0 else 0) | (1 if k == 300 else 0)
            ns = k * 10**6
            bag.write(TOPICS[0], _wire(m), ns)
            c = msgs.ForceCommand()
            c.header.stamp = m.header.stamp
            c.measurement_sequence, c.force_n, c.rho = k, -float(rng.normal() * 300.0), float(k % 7) / 7.0
            c.vertex_weights = [c.rho, 1.0 - c.rho][:weights]
            bag.write(TOPICS[1], _wire(c), ns + 1000)
            if k % 100 == 0:
                s = msgs.ControllerStatus()
                s.header.stamp = m.header.stamp
                s.strategy, s.controller_file, s.mode = "lpv", "config/controllers/lpv.yaml", "lockstep"
                s.fault_text = "force command clipped to the bound" if changing_status and k >= 300 else ""
                s.updates = k + 1
                bag.write(TOPICS[2], _wire(s), ns + 2000)
    return path


def _assert_identical(a: object, b: object, where: str = "run") -> None:
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, where
        assert a.tobytes() == b.tobytes(), where  # bit for bit (NaN included)
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            _assert_identical(a[key], b[key], f"{where}[{key}]")
    elif hasattr(a, "__dataclass_fields__"):
        for f in fields(a):
            _assert_identical(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    else:
        assert a == b, where


@pytest.mark.parametrize("weights, changing_status", [(2, True), (0, False), (1, True)])
def test_vectorized_run_is_the_per_message_run_to_the_bit(tmp_path: Path, weights: int,
                                                           changing_status: bool) -> None:
    bag = _write(tmp_path / "run.mcap", weights=weights, changing_status=changing_status)
    fast, slow = load_run(bag), load_run(bag, vectorized=False)
    _assert_identical(fast, slow)
    assert fast.warnings == ["1 duplicate measurement samples dropped"]
    assert fast.backend == "mujoco" and fast.strategy == "lpv" and fast.time_s.size == 600
    assert math.isnan(fast.deflection_m[77]) and fast.recorded.status_modes == ["lockstep"] * 6


def test_topics_with_one_layout_are_decoded_at_once_the_others_not(tmp_path: Path) -> None:
    content = read_bag(_write(tmp_path / "run.mcap"))
    table = decode_columns(content.topics[TOPICS[0]], content.streams[TOPICS[0]])
    assert table is not None and table["sequence"][:3].tolist() == [0, 1, 2]
    assert table["header.frame_id"][0] == b"mujoco"
    commands = decode_columns(content.topics[TOPICS[1]], content.streams[TOPICS[1]])
    assert commands is not None and commands["vertex_weights"].shape == (601, 2)
    # the fault text changes length mid-run: no single layout, decoded one by one
    assert decode_columns(content.topics[TOPICS[2]], content.streams[TOPICS[2]]) is None


def test_the_messages_of_the_columns_are_the_written_ones(tmp_path: Path) -> None:
    content = read_bag(_write(tmp_path / "run.mcap", steps=50))
    stream = content.streams[TOPICS[0]]
    assert [m.data for m in content.topic_messages(TOPICS[0])] == [stream.payload(i) for i in range(len(stream))]
    assert [m.topic for m in content.messages[:3]] == [TOPICS[0], TOPICS[1], TOPICS[2]]
    assert len(content.messages) == content.message_count and stream.fixed_size() == 144
