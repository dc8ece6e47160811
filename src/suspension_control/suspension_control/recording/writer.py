"""Write ROS 2 messages (serialized CDR) to an MCAP file the way rosbag2 does.

What makes the file readable by rosbag2 (Jazzy), Foxglove, rosbags and mcap_ros2:

- profile ``ros2``; one ``ros2msg`` schema per type with the full nested definition;
  channels with ``cdr`` encoding and the metadata ``offered_qos_profiles`` (YAML) and
  ``topic_type_hash`` (``RIHS01_...``);
- chunked, zstd-compressed data with message indexes, a summary with statistics,
  chunk and metadata indexes;
- at close, a metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag
  metadata (version 9) that ``ros2 bag info`` shows.

The file is written in place under its final name (no temporary name): a recorder
killed hard (SIGKILL, power cut of the process) then leaves a file whose complete
chunks are readable (:func:`suspension_control.recording.reader.read_bag` reads it,
with a warning; :func:`~suspension_control.recording.reader.recover_bag` rewrites it
complete). The open chunk is closed at least every ``flush_interval_s``, so a hard kill
loses at most that much data. Plain Python, no ROS import.
"""
from __future__ import annotations

import os
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import yaml
from mcap.writer import CompressionType, Writer

from .definitions import MessageDefinition, lookup_definition, normalize_type_name
from .qos import QosProfile, qos_profiles_to_yaml

ROS_DISTRO = "jazzy"
ROSBAG2_METADATA_VERSION = 9
LIBRARY = "suspension_control.recording"
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class BagWriteError(RuntimeError):
    """The bag cannot be created or written (the message names the file)."""


@dataclass
class TopicRecord:
    """A topic registered in a bag being written."""

    name: str
    definition: MessageDefinition
    offered_qos: list[QosProfile]
    channel_id: int
    message_count: int = 0


@dataclass
class BagSummary:
    """What was written: messages per topic, time span, file."""

    path: Path
    message_counts: dict[str, int] = field(default_factory=dict)
    start_time_ns: int = 0
    end_time_ns: int = 0

    @property
    def message_count(self) -> int:
        """Total number of messages."""
        return sum(self.message_counts.values())

    def format(self) -> str:
        """A few lines for a terminal: file, duration, messages per topic."""
        duration = max(0, self.end_time_ns - self.start_time_ns) / 1e9
        lines = [f"bag {self.path}: {self.message_count} messages in {duration:.3f} s"]
        for name, count in sorted(self.message_counts.items()):
            lines.append(f"  {name}: {count}")
        return "\n".join(lines)


def header_stamp_ns(data: bytes | memoryview) -> int | None:
    """The ``header.stamp`` of a CDR message whose first field is a std_msgs/Header.

    CDR starts with a 4-byte encapsulation header (byte 1: 0/1 = big/little endian),
    then ``int32 sec`` and ``uint32 nanosec``. Returns None if the data is too short.
    """
    if len(data) < 12:
        return None
    endian = "<" if data[1] & 1 else ">"
    sec, nanosec = struct.unpack_from(endian + "iI", data, 4)
    return sec * 1_000_000_000 + nanosec


class BagWriter:
    """An MCAP bag being written; thread-safe.

    Parameters
    ----------
    path : str or Path
        Output ``.mcap`` file. Its folder is created if missing.
    overwrite : bool
        Replace an existing file; otherwise an existing file is an error.
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size_bytes : int
        Uncompressed size at which a chunk is closed.
    flush_interval_s : float
        The open chunk is closed and written to the file at least this often (bounds what
        a hard kill loses). 0 disables the time-based flush.

    Examples
    --------
    >>> with BagWriter("/tmp/example.mcap", overwrite=True) as bag:   # doctest: +SKIP
    ...     bag.add_topic("/chatter", "std_msgs/msg/String")
    ...     bag.write("/chatter", cdr_bytes, log_time_ns=time.time_ns())
    """

    def __init__(self, path: str | Path, *, overwrite: bool = False, compression: str = "zstd",
                 chunk_size_bytes: int = 1024 * 1024, flush_interval_s: float = 1.0) -> None:
        self.path = Path(path)
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, got '{compression}'")
        if chunk_size_bytes < 1024:
            raise ValueError(f"chunk_size_bytes must be >= 1024, got {chunk_size_bytes}")
        if flush_interval_s < 0:
            raise ValueError(f"flush_interval_s must be >= 0, got {flush_interval_s}")
        if self.path.exists() and not overwrite:
            raise BagWriteError(f"{self.path}: file exists (pass overwrite=True to replace it)")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise BagWriteError(f"{self.path}: cannot create: {exc.strerror or exc}") from exc
        self._compression = compression
        self._writer = Writer(self._file, chunk_size=chunk_size_bytes,
                              compression=_COMPRESSION[compression])
        self._writer.start(profile="ros2", library=LIBRARY)
        self._lock = threading.Lock()
        self._topics: dict[str, TopicRecord] = {}
        self._schema_ids: dict[str, int] = {}
        self._flush_interval_s = float(flush_interval_s)
        self._last_flush = time.monotonic()
        self._pending = 0
        self._start_ns: int | None = None
        self._end_ns = 0
        self._closed = False
        self._file.flush()

    # -- topics -------------------------------------------------------------------
    @property
    def topics(self) -> Mapping[str, TopicRecord]:
        """The registered topics by name."""
        return dict(self._topics)

    def add_topic(self, name: str, type_name: str, offered_qos: Sequence[QosProfile] | None = None,
                  definition: MessageDefinition | None = None) -> TopicRecord:
        """Register a topic (a channel) before writing its messages.

        Parameters
        ----------
        name : str
            Topic name, e.g. ``/suspension/measurement``.
        type_name : str
            ``pkg/msg/Type``; its definition is looked up in the ament index unless given.
        offered_qos : sequence of QosProfile, optional
            The QoS offered by the topic's publishers (stored for replay).
        definition : MessageDefinition, optional
            Schema to store instead of the installed one.

        Raises
        ------
        UnknownMessageTypeError
            When the type's definition cannot be found.
        """
        full = normalize_type_name(type_name)
        definition = definition or lookup_definition(full)
        with self._lock:
            self._check_open()
            if name in self._topics:
                existing = self._topics[name]
                if existing.definition.type_name != full:
                    raise BagWriteError(f"{self.path}: topic {name} already recorded as "
                                        f"{existing.definition.type_name}, not {full}")
                return existing
            schema_id = self._schema_ids.get(full)
            if schema_id is None:
                schema_id = self._writer.register_schema(full, "ros2msg", definition.text.encode("utf-8"))
                self._schema_ids[full] = schema_id
            qos = list(offered_qos or [])
            channel_id = self._writer.register_channel(
                name, "cdr", schema_id,
                {"offered_qos_profiles": qos_profiles_to_yaml(qos), "topic_type_hash": definition.type_hash})
            record = TopicRecord(name, definition, qos, channel_id)
            self._topics[name] = record
            return record

    # -- messages -----------------------------------------------------------------
    def write(self, topic: str, data: bytes | memoryview, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message.

        Parameters
        ----------
        topic : str
            A topic registered with :meth:`add_topic`.
        data : bytes
            The CDR-serialized message.
        log_time_ns : int
            Receive time [ns since the epoch].
        publish_time_ns : int, optional
            Publication time; by default the header stamp when the type starts with a
            std_msgs/Header, otherwise ``log_time_ns``.
        """
        with self._lock:
            self._check_open()
            record = self._topics.get(topic)
            if record is None:
                raise BagWriteError(f"{self.path}: topic {topic} was not added (call add_topic first)")
            if publish_time_ns is None:
                stamp = header_stamp_ns(data) if record.definition.header_first else None
                publish_time_ns = log_time_ns if stamp is None or stamp < 0 else stamp
            self._writer.add_message(record.channel_id, log_time=int(log_time_ns), data=bytes(data),
                                     publish_time=int(publish_time_ns), sequence=record.message_count)
            record.message_count += 1
            if self._start_ns is None or log_time_ns < self._start_ns:
                self._start_ns = int(log_time_ns)
            self._end_ns = max(self._end_ns, int(log_time_ns))
            self._pending += 1
            self._flush_if_due_locked()

    @property
    def flush_interval_s(self) -> float:
        """How often the open chunk is closed at the latest [s] (0: by size only)."""
        return self._flush_interval_s

    @flush_interval_s.setter
    def flush_interval_s(self, value: float) -> None:
        if value < 0:
            raise ValueError(f"flush_interval_s must be >= 0, got {value}")
        with self._lock:
            self._flush_interval_s = float(value)

    def flush_if_due(self) -> None:
        """Close the open chunk if ``flush_interval_s`` has passed (call it when idle)."""
        with self._lock:
            if not self._closed:
                self._flush_if_due_locked()

    def flush(self) -> None:
        """Close the open chunk now and push everything to the operating system."""
        with self._lock:
            if not self._closed:
                self._flush_locked()

    def _flush_if_due_locked(self) -> None:
        if self._flush_interval_s > 0 and self._pending \
                and time.monotonic() - self._last_flush >= self._flush_interval_s:
            self._flush_locked()

    def _flush_locked(self) -> None:
        self._writer.flush()
        self._pending = 0
        self._last_flush = time.monotonic()

    # -- closing ------------------------------------------------------------------
    def summary(self) -> BagSummary:
        """Messages per topic and time span so far."""
        with self._lock:
            return BagSummary(self.path, {n: t.message_count for n, t in self._topics.items()},
                              self._start_ns or 0, self._end_ns)

    def close(self, custom_data: Mapping[str, str] | None = None) -> BagSummary:
        """Write the rosbag2 metadata record, the summary and the footer; close the file.

        Safe to call twice. ``custom_data`` goes into the metadata's ``custom_data``.
        """
        with self._lock:
            if self._closed:
                return BagSummary(self.path, {n: t.message_count for n, t in self._topics.items()},
                                  self._start_ns or 0, self._end_ns)
            self._writer.flush()
            self._writer.add_metadata("rosbag2", {
                "serialized_metadata": self._rosbag2_metadata_yaml(custom_data or {})})
            self._writer.finish()
            self._file.flush()
            try:
                os.fsync(self._file.fileno())
            except OSError:
                pass  # not every file system supports fsync; the data is written anyway
            self._file.close()
            self._closed = True
        return self.summary()

    def _rosbag2_metadata_yaml(self, custom_data: Mapping[str, str]) -> str:
        start = self._start_ns or 0
        duration = max(0, self._end_ns - start)
        count = sum(t.message_count for t in self._topics.values())
        topics = [{
            "topic_metadata": {
                "name": t.name,
                "type": t.definition.type_name,
                "serialization_format": "cdr",
                "offered_qos_profiles": [q.to_rosbag2() for q in t.offered_qos],
                "type_description_hash": t.definition.type_hash,
            },
            "message_count": t.message_count,
        } for t in self._topics.values()]
        metadata = {
            "version": ROSBAG2_METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.path.name],
            "files": [{"path": self.path.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": {str(k): str(v) for k, v in custom_data.items()},
            "ros_distro": ROS_DISTRO,
        }
        return yaml.safe_dump(metadata, default_flow_style=False, sort_keys=False)

    def _check_open(self) -> None:
        if self._closed:
            raise BagWriteError(f"{self.path}: bag is closed")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_bag(path: str | Path, topics: Mapping[str, str],
              messages: Iterable[tuple[str, bytes, int]], **options: object) -> BagSummary:
    """Write a whole bag at once: ``topics`` maps name to type, ``messages`` yields
    ``(topic, cdr_bytes, log_time_ns)`` in time order. Options go to :class:`BagWriter`."""
    with BagWriter(path, **options) as bag:  # type: ignore[arg-type]
        for name, type_name in topics.items():
            bag.add_topic(name, type_name)
        for topic, data, log_time_ns in messages:
            bag.write(topic, data, log_time_ns)
    return bag.summary()
