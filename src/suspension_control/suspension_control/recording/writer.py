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
with a warning; :func:`~suspension_control.recording.recover.recover_bag` rewrites it
complete). The open chunk is closed at least every ``flush_interval_s``, so a hard kill
loses at most that much data. A write that fails (disk full, file size limit, I/O
error) closes the file valid with the chunks that reached it and raises
:class:`BagWriteFailed` (:mod:`.mcap_file` says how). Plain Python, no ROS import.
"""
from __future__ import annotations

import errno
import os
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import yaml

from .definitions import MessageDefinition, lookup_definition, normalize_type_name
from .mcap_file import COMPRESSIONS, CommittedContent, McapFile
from .qos import QosProfile, qos_profiles_to_yaml

ROS_DISTRO = "jazzy"
ROSBAG2_METADATA_VERSION = 9
LIBRARY = "suspension_control.recording"
# What a failed write means to the user, by errno.
_WRITE_ERRORS = {errno.ENOSPC: "disk full", errno.EFBIG: "file size limit reached",
                 errno.EDQUOT: "disk quota exceeded", errno.EIO: "I/O error", errno.EROFS: "file system read-only"}


class BagWriteError(RuntimeError):
    """The bag cannot be created or written (the message names the file)."""


def describe_write_error(error: OSError) -> str:
    """``disk full (No space left on device)``, ``file size limit reached (File too large)``, ..."""
    what = _WRITE_ERRORS.get(error.errno or 0, "write failed")
    return f"{what} ({error.strerror or os.strerror(error.errno or 0) or error})"


class BagWriteFailed(BagWriteError):
    """A write to the file failed; the bag was closed valid with the messages that reached it.

    Attributes
    ----------
    path : Path
    error : OSError
        The first failed write (``errno.ENOSPC`` for a full disk).
    accepted : int
        Messages the writer had accepted before the failure.
    kept : int
        Messages the closed file holds: the first ``kept`` of them, in order.
    removed : bool
        True when not even an empty bag fitted and the file was removed.
    """

    def __init__(self, path: Path, error: OSError, accepted: int, kept: int, removed: bool) -> None:
        self.path, self.error, self.accepted, self.kept, self.removed = path, error, accepted, kept, removed
        held = ("no room was left even for an empty bag; the file was removed" if removed
                else f"the bag holds the first {kept}")
        super().__init__(f"{path}: {describe_write_error(error)} after {accepted} messages; {held}")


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
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {sorted(COMPRESSIONS)}, got '{compression}'")
        if chunk_size_bytes < 1024:
            raise ValueError(f"chunk_size_bytes must be >= 1024, got {chunk_size_bytes}")
        if flush_interval_s < 0:
            raise ValueError(f"flush_interval_s must be >= 0, got {flush_interval_s}")
        if self.path.exists() and not overwrite:
            raise BagWriteError(f"{self.path}: file exists (pass overwrite=True to replace it)")
        self._lock = threading.Lock()
        self._topics: dict[str, TopicRecord] = {}
        self._schema_ids: dict[str, int] = {}
        self._custom_data: dict[str, str] = {}
        self._flush_interval_s = float(flush_interval_s)
        self._last_flush = time.monotonic()
        self._start_ns: int | None = None
        self._end_ns = 0
        self.failure: BagWriteFailed | None = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = McapFile(self.path, self._metadata_records, overwrite=overwrite,
                                  chunk_size_bytes=chunk_size_bytes, compression=compression, library=LIBRARY)
        except FileExistsError:
            raise BagWriteError(f"{self.path}: file exists (pass overwrite=True to replace it)") from None
        except OSError as exc:
            raise BagWriteError(f"{self.path}: cannot create: {exc.strerror or exc}") from exc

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
                schema_id = self._file.register_schema(full, "ros2msg", definition.text.encode("utf-8"))
                self._schema_ids[full] = schema_id
            qos = list(offered_qos or [])
            channel_id = self._file.register_channel(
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

        Raises
        ------
        BagWriteFailed
            Writing the chunk this message completed failed; the bag is closed (valid,
            with the messages of the chunks written before) and takes no more messages.
        BagWriteError
            Unknown topic, or the bag is closed.
        """
        with self._lock:
            self._check_open()
            record = self._topics.get(topic)
            if record is None:
                raise BagWriteError(f"{self.path}: topic {topic} was not added (call add_topic first)")
            if publish_time_ns is None:
                stamp = header_stamp_ns(data) if record.definition.header_first else None
                publish_time_ns = log_time_ns if stamp is None or stamp < 0 else stamp
            try:
                self._file.add_message(record.channel_id, int(log_time_ns), int(publish_time_ns),
                                       record.message_count, bytes(data))
            except OSError as exc:
                raise self._failed(exc) from None
            record.message_count += 1
            if self._start_ns is None or log_time_ns < self._start_ns:
                self._start_ns = int(log_time_ns)
            self._end_ns = max(self._end_ns, int(log_time_ns))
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
        """Close the open chunk if ``flush_interval_s`` has passed (call it when idle).

        Raises :class:`BagWriteFailed` when writing it fails (the bag is then closed)."""
        with self._lock:
            if not self._file.closed:
                self._flush_if_due_locked()

    def flush(self) -> None:
        """Close the open chunk now and write it to the file (:class:`BagWriteFailed` as above)."""
        with self._lock:
            if not self._file.closed:
                self._flush_locked()

    def _flush_if_due_locked(self) -> None:
        if self._flush_interval_s > 0 and self._file.pending_messages \
                and time.monotonic() - self._last_flush >= self._flush_interval_s:
            self._flush_locked()

    def _flush_locked(self) -> None:
        try:
            self._file.flush()
        except OSError as exc:
            raise self._failed(exc) from None
        self._last_flush = time.monotonic()

    def _failed(self, error: OSError) -> BagWriteFailed:
        """The failure of a write (the file has closed itself valid), remembered and returned."""
        accepted = sum(t.message_count for t in self._topics.values())
        self.failure = BagWriteFailed(self.path, error, accepted, self._file.content().message_count,
                                      self._file.removed)
        return self.failure

    @property
    def closed(self) -> bool:
        """True once the bag is closed (by :meth:`close` or after a failed write)."""
        return self._file.closed

    # -- closing ------------------------------------------------------------------
    def summary(self) -> BagSummary:
        """Messages per topic and time span: accepted so far, or, once closed, what the file holds."""
        with self._lock:
            return self._summary_locked()

    def _summary_locked(self) -> BagSummary:
        if not self._file.closed:
            return BagSummary(self.path, {n: t.message_count for n, t in self._topics.items()},
                              self._start_ns or 0, self._end_ns)
        content = self._file.content()
        counts = {n: content.message_counts.get(t.channel_id, 0) for n, t in self._topics.items()}
        return BagSummary(self.path, counts, content.start_time_ns, content.end_time_ns)

    def close(self, custom_data: Mapping[str, str] | None = None) -> BagSummary:
        """Write the open chunk, the rosbag2 metadata record, the summary and the footer; close the file.

        Safe to call twice, and after a failed write (then it returns what the file holds).
        ``custom_data`` goes into the metadata's ``custom_data``.

        Raises
        ------
        BagWriteFailed
            When the last writes fail (the file is still closed valid, with fewer messages).
        """
        with self._lock:
            if not self._file.closed:
                self._custom_data.update({str(k): str(v) for k, v in (custom_data or {}).items()})
                try:
                    self._file.close()
                except OSError as exc:
                    raise self._failed(exc) from None
            return self._summary_locked()

    def _metadata_records(self, content: CommittedContent, error: OSError | None) -> dict[str, dict[str, str]]:
        """The ``rosbag2`` metadata record, of what the file holds (called by the McapFile at close)."""
        custom = dict(self._custom_data)
        if error is not None:
            # what went wrong, and how many messages given to the writer the file lacks
            custom["write_error"] = describe_write_error(error)
            custom["write_errors"] = str(self._file.messages_added - content.message_count)
        return {"rosbag2": {"serialized_metadata": self._rosbag2_metadata_yaml(content, custom)}}

    def _rosbag2_metadata_yaml(self, content: CommittedContent, custom_data: Mapping[str, str]) -> str:
        start = content.start_time_ns
        duration = max(0, content.end_time_ns - start)
        count = content.message_count
        topics = [{
            "topic_metadata": {
                "name": t.name,
                "type": t.definition.type_name,
                "serialization_format": "cdr",
                "offered_qos_profiles": [q.to_rosbag2() for q in t.offered_qos],
                "type_description_hash": t.definition.type_hash,
            },
            "message_count": content.message_counts.get(t.channel_id, 0),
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
        if self.failure is not None:
            raise BagWriteError(f"{self.path}: bag is closed after a failed write ({self.failure})")
        if self._file.closed:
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
