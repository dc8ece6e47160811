"""Helpers for the recording tests: a small three-topic bag written with the library (no ROS)."""
from __future__ import annotations

from pathlib import Path

from suspension_control.recording import BagWriter, QosProfile
from suspension_control.recording.cdr import MessageEncoder

MEASUREMENT = ("/suspension/measurement", "suspension_msgs/msg/PlantMeasurement")
COMMAND = ("/suspension/force_command", "suspension_msgs/msg/ForceCommand")
STATUS = ("/suspension/controller_status", "suspension_msgs/msg/ControllerStatus")
T0_NS = 1_800_000_000_000_000_000


def make_messages(count: int) -> list[tuple[str, bytes, int, int]]:
    """(topic, cdr, log_time_ns, header_stamp_ns) of ``count`` measurement + command steps
    (1 ms apart) and a status every 100 steps, in receive order."""
    encoder = MessageEncoder()
    out = []
    for k in range(count):
        stamp = {"sec": k // 1000, "nanosec": (k % 1000) * 1_000_000}
        stamp_ns = k * 1_000_000
        m = encoder.serialize(MEASUREMENT[1], {"header": {"stamp": stamp, "frame_id": "two_dof"}, "sequence": k,
                                              "deflection_m": 1e-4 * k, "wheel_in_contact": True})
        out.append((MEASUREMENT[0], m, T0_NS + stamp_ns, stamp_ns))
        c = encoder.serialize(COMMAND[1], {"header": {"stamp": stamp}, "measurement_sequence": k,
                                          "force_n": -0.5 * k, "rho": 0.9, "vertex_weights": [1.0, 0.0]})
        out.append((COMMAND[0], c, T0_NS + stamp_ns + 300_000, stamp_ns))
        if k % 100 == 0:
            s = encoder.serialize(STATUS[1], {"header": {"stamp": stamp}, "strategy": "lpv", "updates": k})
            out.append((STATUS[0], s, T0_NS + stamp_ns + 400_000, stamp_ns))
    return out


def write_test_bag(path: Path, count: int = 500, **options: object) -> list[tuple[str, bytes, int, int]]:
    messages = make_messages(count)
    with BagWriter(path, **options) as bag:  # type: ignore[arg-type]
        for topic, type_name in (MEASUREMENT, COMMAND, STATUS):
            bag.add_topic(topic, type_name, [QosProfile(depth=100)])
        for topic, data, log_ns, _ in messages:
            bag.write(topic, data, log_ns)
    return messages


def fill_bag(path: str, count: int, limit_after_flush: int = 0, **options: object) -> None:
    """Child-process entry (run under an RLIMIT_FSIZE): write ``count`` steps of the test
    messages with BagWriter, print a JSON line of what happened.

    ``limit_after_flush`` > 0: write and flush everything first, then lower the file size
    limit to the file's size plus this many bytes and close (the close must then drop chunks).
    """
    import json
    import resource

    from suspension_control.recording import BagWriteError, BagWriteFailed

    result: dict[str, object] = {"failed": False}
    try:
        bag = BagWriter(path, **options)  # type: ignore[arg-type]
    except BagWriteError as exc:
        print(json.dumps({"create_error": str(exc)}), flush=True)
        return
    try:
        for topic, type_name in (MEASUREMENT, COMMAND, STATUS):
            bag.add_topic(topic, type_name, [QosProfile(depth=100)])
        for topic, data, log_ns, _ in make_messages(count):
            bag.write(topic, data, log_ns)
        if limit_after_flush:
            bag.flush()
            size = Path(path).stat().st_size
            resource.setrlimit(resource.RLIMIT_FSIZE, (size + limit_after_flush, resource.RLIM_INFINITY))
        bag.close()
    except BagWriteFailed as exc:
        result = {"failed": True, "message": str(exc), "accepted": exc.accepted, "kept": exc.kept,
                  "removed": exc.removed}
    summary = bag.close()
    result["summary_count"] = summary.message_count
    print(json.dumps(result), flush=True)
