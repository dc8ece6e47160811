"""One run's signals, loaded from an MCAP bag (this project's recorder or rosbag2).

Topics are found by message type (``suspension_msgs/msg/PlantMeasurement``,
``ForceCommand``, ``ControllerStatus``), so bags with remapped topic names work; when a
type appears on several topics the default name wins. The time axis is the measurement
header stamp (simulation time in lockstep runs). The streams as recorded (file order,
duplicates kept, the publishers listed in the bag) stay in :attr:`RunData.recorded` for the
integrity check (:mod:`.integrity`). Plain Python, no ROS import.
"""
from __future__ import annotations

import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from suspension_control.recording import Bag, BagReadError, MessageDecoder, read_bag

MEASUREMENT_TYPE = "suspension_msgs/msg/PlantMeasurement"
COMMAND_TYPE = "suspension_msgs/msg/ForceCommand"
STATUS_TYPE = "suspension_msgs/msg/ControllerStatus"
DEFAULT_TOPICS = {MEASUREMENT_TYPE: "/suspension/measurement", COMMAND_TYPE: "/suspension/force_command",
                  STATUS_TYPE: "/suspension/controller_status"}
# PlantMeasurement.FLAG_* (src/suspension_msgs/msg/PlantMeasurement.msg)
FLAG_FAILSAFE_ACTIVE = 1
FLAG_END_STOP = 8
FLAG_LOCKSTEP_TIMEOUT = 16
_MEASUREMENT_FIELDS = ("deflection_m", "deflection_rate_m_s", "sprung_accel_m_s2", "sprung_height_m",
                       "unsprung_height_m", "road_height_m", "tire_force_n", "applied_force_n",
                       "travel_min_m", "travel_max_m")


class RunDataError(ValueError):
    """A bag does not hold what a run needs (the message names the file and topic)."""


@dataclass
class RecordedStreams:
    """What the bag holds of a run as recorded: file (receive) order, duplicates kept.

    Sequence numbers are ``uint64`` as in the messages (a wild 2**64 - 1 fits).
    """

    measurement_topic: str
    #: ``PlantMeasurement.sequence``, ``flags`` and a CRC-32 of the serialized message,
    #: per message in file order (the CRC tells a repeated message from a different one).
    measurement_sequence: np.ndarray
    measurement_flags: np.ndarray
    measurement_crc: np.ndarray
    #: The offered QoS profiles the bag lists per topic: one per publisher at recording start.
    measurement_publishers: int = 0
    command_topic: str = ""
    #: ``ForceCommand.measurement_sequence`` per command in file order.
    command_sequence: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint64))
    command_publishers: int = 0
    status_topic: str = ""
    #: ``ControllerStatus.mode`` and ``updates`` per status message in file order.
    status_modes: list[str] = field(default_factory=list)
    status_updates: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint64))
    #: What the reader could not read of the file (empty for an intact bag).
    bag_problems: list[str] = field(default_factory=list)
    #: The rosbag2 metadata's ``custom_data`` (``recovered_from``: rewritten from a damaged
    #: bag by ``recover_bag``; ``write_errors``: messages the recorder could not write).
    custom_data: dict[str, str] = field(default_factory=dict)


@dataclass
class RunData:
    """Signals of one recorded run, SI units, sorted by time.

    Measurement arrays share ``time_s``; command arrays share ``command_time_s``.
    """

    path: Path
    label: str
    time_s: np.ndarray
    sequence: np.ndarray
    signals: dict[str, np.ndarray]
    wheel_in_contact: np.ndarray
    flags: np.ndarray
    command_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    command_force_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    command_rho: np.ndarray = field(default_factory=lambda: np.zeros(0))
    strategy: str = ""
    controller_file: str = ""
    backend: str = ""
    warnings: list[str] = field(default_factory=list)
    recorded: RecordedStreams | None = None

    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(name)

    @property
    def sample_time_s(self) -> float:
        """Median spacing of the measurement samples [s]."""
        return float(np.median(np.diff(self.time_s))) if self.time_s.size > 1 else float("nan")

    def rho_on_measurement_time(self) -> np.ndarray:
        """The commanded rho sampled at the measurement times (NaN where there is none)."""
        if self.command_time_s.size == 0:
            return np.full(self.time_s.shape, np.nan)
        index = np.searchsorted(self.command_time_s, self.time_s, side="right") - 1
        rho = np.where(index >= 0, self.command_rho[np.clip(index, 0, None)], np.nan)
        return rho


def _topic_for(bag: Bag, type_name: str, override: str | None) -> str | None:
    if override:
        if override not in bag.topics:
            raise RunDataError(f"{bag.path}: topic {override} not in the bag (topics: {sorted(bag.topics)})")
        return override
    candidates = [name for name, info in bag.topics.items() if info.type_name == type_name]
    if not candidates:
        return None
    default = DEFAULT_TOPICS[type_name]
    return default if default in candidates else sorted(candidates)[0]


def _stamp(msg: object) -> float:
    stamp = msg.header.stamp  # type: ignore[attr-defined]
    return (stamp.sec * 1_000_000_000 + stamp.nanosec) / 1e9  # from integer ns: no rounding drift


def load_run(path: str | Path, label: str | None = None, *, measurement_topic: str | None = None,
             command_topic: str | None = None, status_topic: str | None = None) -> RunData:
    """Load a run from an MCAP bag.

    Parameters
    ----------
    path : str or Path
    label : str, optional
        Run name; by default the strategy in the ControllerStatus messages, else the file stem.
    measurement_topic, command_topic, status_topic : str, optional
        Topic names; by default found by message type.

    Raises
    ------
    BagReadError
        When the file is not a readable MCAP bag.
    RunDataError
        When it holds no decodable PlantMeasurement messages.
    """
    path = Path(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        bag = read_bag(path)
    notes = [str(w.message) for w in caught]
    for w in caught:
        warnings.warn(str(w.message), w.category, stacklevel=2)
    m_topic = _topic_for(bag, MEASUREMENT_TYPE, measurement_topic)
    if m_topic is None:
        raise RunDataError(f"{path}: no {MEASUREMENT_TYPE} topic (topics: "
                           f"{ {n: i.type_name for n, i in bag.topics.items()} })")
    c_topic = _topic_for(bag, COMMAND_TYPE, command_topic)
    s_topic = _topic_for(bag, STATUS_TYPE, status_topic)
    used = {t for t in (m_topic, c_topic, s_topic) if t}
    ignored = sorted(set(bag.topics) - used)
    if ignored:
        notes.append(f"topics not used by the analysis: {ignored}")
    decoder = MessageDecoder(bag.topics[t] for t in used)
    for topic, reason in decoder.unsupported.items():
        notes.append(f"topic {topic} cannot be decoded: {reason}")
    if not decoder.can_decode(m_topic):
        raise RunDataError(f"{path}: cannot decode {m_topic}: {decoder.unsupported.get(m_topic)}")

    raw_measurements = bag.topic_messages(m_topic)
    measurements = [decoder.decode(m) for m in raw_measurements]
    if not measurements:
        raise RunDataError(f"{path}: topic {m_topic} has no messages")
    time_s = np.array([_stamp(m) for m in measurements])
    sequence = np.array([m.sequence for m in measurements], dtype=np.uint64)
    signals = {name: np.array([getattr(m, name) for m in measurements], dtype=float) for name in _MEASUREMENT_FIELDS}
    contact = np.array([bool(m.wheel_in_contact) for m in measurements])
    flags = np.array([int(m.flags) for m in measurements], dtype=np.int64)
    order = np.lexsort((sequence, time_s))
    # A sample republished (or recorded twice) counts once.
    keep = order[np.concatenate([[True], np.diff(sequence[order]) != 0])] if order.size else order
    if keep.size < order.size:
        notes.append(f"{order.size - keep.size} duplicate measurement samples dropped")
    run = RunData(path, "", time_s[keep], sequence[keep], {k: v[keep] for k, v in signals.items()},
                  contact[keep], flags[keep], backend=str(measurements[0].header.frame_id))
    recorded = RecordedStreams(
        m_topic, sequence, flags, np.array([zlib.crc32(m.data) for m in raw_measurements], dtype=np.uint32),
        len(bag.topics[m_topic].offered_qos), bag_problems=list(bag.problems),
        custom_data={str(k): str(v) for k, v in ((bag.rosbag2_metadata() or {}).get("custom_data") or {}).items()})
    run.recorded = recorded
    if c_topic and decoder.can_decode(c_topic):
        commands = [decoder.decode(m) for m in bag.messages if m.topic == c_topic]
        recorded.command_topic = c_topic
        recorded.command_publishers = len(bag.topics[c_topic].offered_qos)
        recorded.command_sequence = np.array([c.measurement_sequence for c in commands], dtype=np.uint64)
        if commands:
            t = np.array([_stamp(c) for c in commands])
            order = np.argsort(t, kind="stable")
            run.command_time_s = t[order]
            run.command_force_n = np.array([c.force_n for c in commands], dtype=float)[order]
            run.command_rho = np.array([c.rho for c in commands], dtype=float)[order]
    if s_topic and decoder.can_decode(s_topic):
        statuses = [decoder.decode(m) for m in bag.messages if m.topic == s_topic]
        recorded.status_topic = s_topic
        recorded.status_modes = [str(s.mode) for s in statuses]
        recorded.status_updates = np.array([s.updates for s in statuses], dtype=np.uint64)
        if statuses:
            run.strategy = str(statuses[-1].strategy)
            run.controller_file = str(statuses[-1].controller_file)
    run.label = label or run.strategy or path.stem
    run.warnings = notes
    return run


__all__ = ["BagReadError", "RecordedStreams", "RunData", "RunDataError", "load_run"]
