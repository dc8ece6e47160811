"""One run's signals, loaded from an MCAP bag (this project's recorder or rosbag2).

A quarter-car bag (:func:`load_run`) holds one plant's measurements, commands and status; a
full-vehicle bag (:func:`load_full_vehicle_run`, told apart by its ChassisState topic,
:func:`is_full_vehicle_bag`) holds those of each corner under the corner's namespace
(``/front_left/suspension/measurement``, ...) and the chassis' motion on
``/suspension/chassis_state``: each corner loads as a quarter-car run.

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
from suspension_control.recording.reader import decode_columns

MEASUREMENT_TYPE = "suspension_msgs/msg/PlantMeasurement"
COMMAND_TYPE = "suspension_msgs/msg/ForceCommand"
STATUS_TYPE = "suspension_msgs/msg/ControllerStatus"
CHASSIS_TYPE = "suspension_msgs/msg/ChassisState"
CHASSIS_TOPIC = "/suspension/chassis_state"
#: Each corner's topics, relative to its namespace (``suspension_core.full_vehicle.corner_topic``;
#: docs/full-vehicle.md; the controller's relative names).
CORNER_TOPIC_SUFFIXES = {MEASUREMENT_TYPE: "suspension/measurement", COMMAND_TYPE: "suspension/force_command",
                         STATUS_TYPE: "suspension/controller_status"}
#: The float64 fields of ChassisState (src/suspension_msgs/msg/ChassisState.msg) kept per sample.
CHASSIS_FIELDS = ("heave_m", "pitch_rad", "roll_rad", "heave_rate_m_s", "pitch_rate_rad_s", "roll_rate_rad_s",
                  "heave_accel_m_s2", "pitch_accel_rad_s2", "roll_accel_rad_s2", "seat_accel_m_s2")
DEFAULT_TOPICS = {MEASUREMENT_TYPE: "/suspension/measurement", COMMAND_TYPE: "/suspension/force_command",
                  STATUS_TYPE: "/suspension/controller_status"}
# PlantMeasurement.FLAG_* (src/suspension_msgs/msg/PlantMeasurement.msg)
FLAG_FAILSAFE_ACTIVE = 1
FLAG_END_STOP = 8
FLAG_LOCKSTEP_TIMEOUT = 16
_MEASUREMENT_FIELDS = ("deflection_m", "deflection_rate_m_s", "sprung_accel_m_s2", "sprung_height_m",
                       "unsprung_height_m", "road_height_m", "tire_force_n", "applied_force_n",
                       "travel_min_m", "travel_max_m")
#: Fields a bag recorded before the actuator's power and the damper's setting were measured does
#: not have: NaN there (an active actuator records NaN as damper_level too).
_OPTIONAL_MEASUREMENT_FIELDS = ("actuator_power_w", "damper_level")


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


class _Signals:
    """``signals`` entries as attributes, and the median sample spacing of ``time_s``."""

    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(name)

    @property
    def sample_time_s(self) -> float:
        """Median spacing of the samples [s]."""
        time_s = self.time_s  # type: ignore[attr-defined]
        return float(np.median(np.diff(time_s))) if time_s.size > 1 else float("nan")


@dataclass
class RunData(_Signals):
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


def _stamp_s(sec: np.ndarray, nanosec: np.ndarray) -> np.ndarray:
    """Header stamps [s], from integer nanoseconds: no rounding drift."""
    return (sec.astype(np.int64) * 1_000_000_000 + nanosec.astype(np.int64)) / 1e9


def _has_attribute(message: object, name: str) -> bool:
    try:
        _attribute(message, name)
    except AttributeError:
        return False
    return True


def _attribute(message: object, name: str) -> object:
    for part in name.split("."):
        message = getattr(message, part)
    return message


class _Columns:
    """The fields one topic's messages need, as arrays in file order.

    All at once (:func:`~suspension_control.recording.reader.decode_columns`) when the
    messages share one fixed layout (every run of this stack: the strings and sequences
    keep their lengths); else one by one with the bag's schemas (rosbags), the path for
    strings whose lengths change during the run (a ControllerStatus whose fault text
    appears) or types without a fixed layout. Both give the same values, bit for bit.
    """

    def __init__(self, bag: Bag, topic: str, table: dict[str, np.ndarray] | None,
                 decoder: MessageDecoder | None) -> None:
        stream = bag.streams.get(topic)
        self.count = len(stream) if stream is not None else 0
        self._table = table
        self._messages: list[object] | None = None
        if table is None and stream is not None and decoder is not None:
            self._messages = [decoder.decode(stream.message(i)) for i in range(self.count)]

    def array(self, name: str, dtype: object) -> np.ndarray:
        """Field ``name`` of every message as a new array of ``dtype``."""
        if self._table is not None:
            column = self._table[name]
            return column.view(np.uint8) != 0 if dtype is bool else np.array(column, dtype=dtype)
        values = [_attribute(m, name) for m in self._messages or []]
        return np.array([bool(v) for v in values] if dtype is bool else values, dtype=dtype)

    def has(self, name: str) -> bool:
        """Whether the messages have field ``name`` (an older message definition may not)."""
        if self._table is not None:
            return name in self._table
        return bool(self._messages) and _has_attribute(self._messages[0], name)

    def strings(self, name: str) -> list[str]:
        """String field ``name`` of every message."""
        if self._table is not None:
            column = self._table[name]
            # one length for all (the layout): decode each distinct value once
            cache: dict[bytes, str] = {}
            return [cache.setdefault(v, v.decode("utf-8")) if v not in cache else cache[v] for v in column.tolist()]
        return [str(_attribute(m, name)) for m in self._messages or []]

    def string(self, name: str, index: int) -> str:
        """String field ``name`` of message ``index``."""
        if self._table is not None:
            return self._table[name][index].decode("utf-8")
        return str(_attribute((self._messages or [])[index], name))

    def stamps_s(self) -> np.ndarray:
        """``header.stamp`` of every message [s]."""
        return _stamp_s(self.array("header.stamp.sec", np.int64), self.array("header.stamp.nanosec", np.int64))


def load_run(path: str | Path, label: str | None = None, *, measurement_topic: str | None = None,
             command_topic: str | None = None, status_topic: str | None = None, vectorized: bool = True) -> RunData:
    """Load a run from an MCAP bag.

    Parameters
    ----------
    path : str or Path
    label : str, optional
        Run name; by default the strategy in the ControllerStatus messages, else the file stem.
    measurement_topic, command_topic, status_topic : str, optional
        Topic names; by default found by message type.
    vectorized : bool
        Decode each topic's messages all at once where they share one layout (the
        default); False decodes every message on its own (the reference the fast path is
        tested against: the same values, bit for bit).

    Raises
    ------
    BagReadError
        When the file is not a readable MCAP bag.
    RunDataError
        When it holds no decodable PlantMeasurement messages.
    """
    path = Path(path)
    bag, notes = _read(path)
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
    run = _run_from_bag(bag, m_topic, c_topic, s_topic, vectorized, notes)
    run.label = label or run.strategy or path.stem
    run.warnings = notes
    return run


def _read(path: Path) -> tuple[Bag, list[str]]:
    """The bag and the reader's warnings as notes (warned again, for the caller's filters)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        bag = read_bag(path)
    for w in caught:
        warnings.warn(str(w.message), w.category, stacklevel=3)
    return bag, [str(w.message) for w in caught]


def _tables(bag: Bag, topics: set[str], vectorized: bool,
            notes: list[str]) -> tuple[dict[str, dict[str, np.ndarray] | None], MessageDecoder | None]:
    """Each topic's columns all at once where its messages share one layout; a decoder for the others."""
    tables = {t: decode_columns(bag.topics[t], bag.streams[t]) if vectorized and t in bag.streams else None
              for t in topics}
    # Topics without one fixed layout: their messages one by one (rosbags, imported only then).
    pending = [t for t in topics if tables[t] is None]
    decoder = MessageDecoder(bag.topics[t] for t in pending) if pending else None
    for topic, reason in (decoder.unsupported.items() if decoder is not None else ()):
        notes.append(f"topic {topic} cannot be decoded: {reason}")
    return tables, decoder


def _custom_data(bag: Bag) -> dict[str, str]:
    return {str(k): str(v) for k, v in ((bag.rosbag2_metadata() or {}).get("custom_data") or {}).items()}


def _crc(stream: object) -> np.ndarray:
    """CRC-32 of each serialized message of a topic's stream."""
    data, ends = memoryview(stream.data), stream.ends  # type: ignore[attr-defined]
    return np.fromiter((zlib.crc32(data[start:end]) for start, end in zip((0, *ends[:-1]), ends)),
                       dtype=np.uint32, count=len(ends))


def _run_from_bag(bag: Bag, m_topic: str, c_topic: str | None, s_topic: str | None, vectorized: bool,
                  notes: list[str]) -> RunData:
    """One plant's run (a quarter car, or a corner of the full vehicle) from a bag read; no label yet.

    The topics' messages are removed from ``bag.streams`` once decoded (their CDR is freed).
    """
    path = bag.path
    used = {t for t in (m_topic, c_topic, s_topic) if t}
    tables, decoder = _tables(bag, used, vectorized, notes)

    def can_decode(topic: str) -> bool:
        return tables.get(topic) is not None or (decoder is not None and decoder.can_decode(topic))

    def columns(topic: str) -> _Columns:
        return _Columns(bag, topic, tables.get(topic), decoder)

    if not can_decode(m_topic):
        raise RunDataError(f"{path}: cannot decode {m_topic}: {decoder.unsupported.get(m_topic) if decoder else None}")

    if not len(bag.streams.get(m_topic) or ()):
        raise RunDataError(f"{path}: topic {m_topic} has no messages")
    # The commands first: their CDR is freed before the measurements (the larger part) are decoded.
    command: dict[str, object] = {}
    if c_topic and can_decode(c_topic):
        commands = columns(c_topic)
        command["sequence"] = commands.array("measurement_sequence", np.uint64)
        if commands.count:
            t = commands.stamps_s()
            order = np.argsort(t, kind="stable")
            if bool(np.all(order == np.arange(order.size))):
                order = slice(None)  # already in time order: no copy
            command.update(time_s=t[order], force_n=commands.array("force_n", float)[order],
                           rho=commands.array("rho", float)[order])
        del commands
        bag.streams.pop(c_topic, None)
        tables.pop(c_topic, None)
    measurements = columns(m_topic)
    time_s = measurements.stamps_s()
    sequence = measurements.array("sequence", np.uint64)
    signals = {name: measurements.array(name, float) for name in _MEASUREMENT_FIELDS}
    for name in _OPTIONAL_MEASUREMENT_FIELDS:
        signals[name] = (measurements.array(name, float) if measurements.has(name)
                         else np.full(time_s.shape, np.nan))
    contact = measurements.array("wheel_in_contact", bool)
    flags = measurements.array("flags", np.int64)
    order = np.lexsort((sequence, time_s))
    # A sample republished (or recorded twice) counts once.
    keep = order[np.concatenate([[True], np.diff(sequence[order]) != 0])] if order.size else order
    if keep.size < order.size:
        notes.append(f"{order.size - keep.size} duplicate measurement samples dropped")
    if keep.size == order.size and bool(np.all(order == np.arange(order.size))):
        keep = slice(None)  # in order, no duplicate (every lockstep run): views, no second copy
    run = RunData(path, "", time_s[keep], sequence[keep], {k: v[keep] for k, v in signals.items()},
                  contact[keep], flags[keep], backend=measurements.string("header.frame_id", 0))
    stream = bag.streams.pop(m_topic)  # its CDR is freed once the CRCs are taken
    crc = _crc(stream)
    recorded = RecordedStreams(
        m_topic, sequence, flags, crc,
        len(bag.topics[m_topic].offered_qos), bag_problems=list(bag.problems), custom_data=_custom_data(bag))
    del measurements, stream, tables[m_topic]
    run.recorded = recorded
    if command:
        recorded.command_topic = c_topic
        recorded.command_publishers = len(bag.topics[c_topic].offered_qos)
        recorded.command_sequence = command["sequence"]
        if "time_s" in command:
            run.command_time_s, run.command_force_n, run.command_rho = \
                command["time_s"], command["force_n"], command["rho"]
    if s_topic and can_decode(s_topic):
        statuses = columns(s_topic)
        recorded.status_topic = s_topic
        recorded.status_modes = statuses.strings("mode")
        recorded.status_updates = statuses.array("updates", np.uint64)
        if statuses.count:
            run.strategy = statuses.string("strategy", statuses.count - 1)
            run.controller_file = statuses.string("controller_file", statuses.count - 1)
    run.warnings = notes
    return run


@dataclass
class ChassisData(_Signals):
    """The chassis' motion of a full-vehicle run (ChassisState), SI units, sorted by time.

    ``signals`` holds :data:`CHASSIS_FIELDS` (also as attributes: ``chassis.pitch_rate_rad_s``).
    """

    topic: str
    time_s: np.ndarray
    sequence: np.ndarray
    signals: dict[str, np.ndarray]
    seat_from_front_axle_m: float
    seat_left_of_centre_m: float
    backend: str = ""
    recorded: RecordedStreams | None = None


@dataclass
class FullVehicleRun:
    """A recorded full-vehicle run: each corner as a quarter-car run, and the chassis.

    ``corners`` is keyed by corner name in the order of ``suspension_core.full_vehicle.CORNERS``;
    each corner's :class:`RunData` carries the run's label, so that per-corner tables and
    figures compare runs.
    """

    path: Path
    label: str
    corners: dict[str, RunData]
    chassis: ChassisData
    strategy: str = ""
    warnings: list[str] = field(default_factory=list)

    @property
    def backend(self) -> str:
        """The plant backend (the chassis' ``frame_id``)."""
        return self.chassis.backend


def bag_topic_types(path: str | Path) -> dict[str, str]:
    """Topic name to message type of a bag, from its summary (quick); a bag without one is scanned.

    Raises
    ------
    BagReadError
        When the file cannot be read as MCAP.
    """
    path = Path(path)
    try:
        from mcap.reader import make_reader

        with open(path, "rb") as handle:
            summary = make_reader(handle).get_summary()
        if summary is not None and summary.channels:
            return {c.topic: (summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "")
                    for c in summary.channels.values()}
    except Exception:  # no summary, or a damaged one: the scan below reads what is there
        pass
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a damaged bag: its loading reports it
        bag = read_bag(path, topics=())
    return {name: info.type_name for name, info in bag.topics.items()}


def is_full_vehicle_bag(path: str | Path) -> bool:
    """True when the bag holds a ChassisState topic (a full-vehicle run), see :func:`bag_topic_types`."""
    return CHASSIS_TYPE in bag_topic_types(path).values()


def _corner_topic(bag: Bag, type_name: str, namespace: str) -> str | None:
    # The corner's own name first (/<corner>/suspension/...), else any topic of the type in its namespace.
    from suspension_core.full_vehicle import corner_topic

    default = corner_topic(namespace, CORNER_TOPIC_SUFFIXES[type_name])
    inside = corner_topic(namespace, "")
    candidates = sorted(n for n, i in bag.topics.items() if i.type_name == type_name and n.startswith(inside))
    if default in candidates:
        return default
    return candidates[0] if candidates else None


def _load_chassis(bag: Bag, topic: str, vectorized: bool, notes: list[str]) -> ChassisData:
    tables, decoder = _tables(bag, {topic}, vectorized, notes)
    if tables[topic] is None and (decoder is None or not decoder.can_decode(topic)):
        raise RunDataError(f"{bag.path}: cannot decode {topic}: {decoder.unsupported.get(topic) if decoder else None}")
    if not len(bag.streams.get(topic) or ()):
        raise RunDataError(f"{bag.path}: topic {topic} has no messages")
    columns = _Columns(bag, topic, tables[topic], decoder)
    time_s = columns.stamps_s()
    sequence = columns.array("sequence", np.uint64)
    signals = {name: columns.array(name, float) for name in CHASSIS_FIELDS}
    order = np.lexsort((sequence, time_s))
    keep = order[np.concatenate([[True], np.diff(sequence[order]) != 0])] if order.size else order
    if keep.size < order.size:
        notes.append(f"{order.size - keep.size} duplicate chassis samples dropped")
    last = columns.count - 1
    chassis = ChassisData(topic, time_s[keep], sequence[keep], {k: v[keep] for k, v in signals.items()},
                          float(columns.array("seat_from_front_axle_m", float)[last]),
                          float(columns.array("seat_left_of_centre_m", float)[last]),
                          backend=columns.string("header.frame_id", 0))
    stream = bag.streams.pop(topic)
    chassis.recorded = RecordedStreams(topic, sequence, np.zeros(sequence.shape, np.int64), _crc(stream),
                                       len(bag.topics[topic].offered_qos), bag_problems=list(bag.problems),
                                       custom_data=_custom_data(bag))
    return chassis


def load_full_vehicle_run(path: str | Path, label: str | None = None, *, vectorized: bool = True) -> FullVehicleRun:
    """Load a full-vehicle run: the four corners (each as :func:`load_run` gives a quarter car) and the chassis.

    Topics are found by type and namespace: a corner's are the PlantMeasurement, ForceCommand
    and ControllerStatus topics under ``/<corner>/`` (``/<corner>/suspension/...`` first); the
    chassis' is the ChassisState topic (``/suspension/chassis_state`` first). A ControllerStatus
    topic outside the corners (a controller of the whole car) names the strategy; else the
    corners' common strategy does (``a+b`` when they differ).

    Parameters
    ----------
    path : str or Path
    label : str, optional
        Run name; by default the strategy, else the file stem.
    vectorized : bool
        As for :func:`load_run`.

    Raises
    ------
    BagReadError
        When the file is not a readable MCAP bag.
    RunDataError
        When it holds no ChassisState topic, or a corner has no PlantMeasurement topic or none
        that can be decoded (the message names the file, the corner and the topic expected).
    """
    from suspension_core.full_vehicle import CORNERS, DEFAULT_CORNER_NAMESPACES, corner_topic

    path = Path(path)
    bag, notes = _read(path)
    chassis_topics = sorted(n for n, i in bag.topics.items() if i.type_name == CHASSIS_TYPE)
    if not chassis_topics:
        raise RunDataError(f"{path}: no {CHASSIS_TYPE} topic: not a full-vehicle run")
    chassis_topic = CHASSIS_TOPIC if CHASSIS_TOPIC in chassis_topics else chassis_topics[0]
    corner_topics: dict[str, tuple[str, str | None, str | None]] = {}
    for corner, namespace in zip(CORNERS, DEFAULT_CORNER_NAMESPACES):
        m_topic = _corner_topic(bag, MEASUREMENT_TYPE, namespace)
        if m_topic is None:
            raise RunDataError(f"{path}: corner {corner}: no {MEASUREMENT_TYPE} topic "
                               f"(expected {corner_topic(namespace, CORNER_TOPIC_SUFFIXES[MEASUREMENT_TYPE])})")
        corner_topics[corner] = (m_topic, _corner_topic(bag, COMMAND_TYPE, namespace),
                                 _corner_topic(bag, STATUS_TYPE, namespace))
    used = {t for topics in corner_topics.values() for t in topics if t} | {chassis_topic}
    whole_car_status = sorted(n for n, i in bag.topics.items() if i.type_name == STATUS_TYPE and n not in used)
    if whole_car_status:
        used.add(whole_car_status[0])
    ignored = sorted(set(bag.topics) - used)
    if ignored:
        notes.append(f"topics not used by the analysis: {ignored}")
    chassis = _load_chassis(bag, chassis_topic, vectorized, notes)
    corners = {}
    for corner, (m_topic, c_topic, s_topic) in corner_topics.items():
        corner_notes: list[str] = []
        corners[corner] = _run_from_bag(bag, m_topic, c_topic, s_topic, vectorized, corner_notes)
        notes += [f"{corner}: {note}" for note in corner_notes]
    strategy = ""
    if whole_car_status:
        statuses, decoder = _tables(bag, {whole_car_status[0]}, vectorized, notes)
        if statuses[whole_car_status[0]] is not None or (decoder is not None and
                                                          decoder.can_decode(whole_car_status[0])):
            columns = _Columns(bag, whole_car_status[0], statuses[whole_car_status[0]], decoder)
            if columns.count:
                strategy = columns.string("strategy", columns.count - 1)
    if not strategy:
        strategy = "+".join(dict.fromkeys(r.strategy for r in corners.values() if r.strategy))
    run = FullVehicleRun(path, label or strategy or path.stem, corners, chassis, strategy, notes)
    for corner_run in corners.values():
        corner_run.label = run.label
        corner_run.warnings = []  # the run's notes hold them, named by corner
    return run


__all__ = ["BagReadError", "ChassisData", "FullVehicleRun", "RecordedStreams", "RunData", "RunDataError",
           "bag_topic_types", "is_full_vehicle_bag", "load_full_vehicle_run", "load_run"]
