"""Rewrite the readable part of a damaged bag as a complete MCAP file.

A bag whose writer was killed (no summary, no footer, a half-written last chunk) is read
by :func:`~suspension_control.recording.reader.read_bag`, every complete chunk of it;
:func:`recover_bag` writes that back with :class:`~suspension_control.recording.writer.BagWriter`,
so that rosbag2, rosbags and Foxglove (which need the footer) open it too. Used by
``ros2 run suspension_control bag recover``. Plain Python, no ROS import.
"""
from __future__ import annotations

import os
import secrets
from pathlib import Path

from .definitions import MessageDefinition, normalize_type_name, starts_with_header
from .reader import Bag, BagReadError, read_bag
from .writer import BagWriter


def recover_bag(source: str | Path, destination: str | Path, *, overwrite: bool = False) -> Bag:
    """Rewrite the readable part of a damaged bag as a complete MCAP file.

    The output gets the same topics, schemas, QoS and messages (every complete chunk of the
    source) and a fresh summary, footer and rosbag2 metadata, so that rosbag2, rosbags
    and Foxglove open it. It is written to a temporary file in the destination's folder
    and renamed only when complete: ``destination`` is either absent or whole, never half
    written. The source is only read. Returns what was read from the source (its
    ``problems`` say what was lost).

    Raises
    ------
    BagReadError
        The source is unreadable, the destination is the source, or the destination
        exists and ``overwrite`` is False.
    BagWriteError
        Writing the destination failed (e.g. :class:`~.writer.BagWriteFailed` for a full
        disk); no destination file is left behind.
    """
    source, destination = Path(source), Path(destination)
    if source.exists() and destination.exists() and os.path.samefile(source, destination):
        raise BagReadError(f"{destination}: is the file being recovered (give another output file)")
    if destination.exists() and not overwrite:
        raise BagReadError(f"{destination}: file exists (pass overwrite=True to replace it)")
    bag = read_bag(source)
    # A fresh name in the destination's folder (so that the rename is atomic), created
    # exclusively by the writer.
    temporary = destination.with_name(f".{destination.name}.{secrets.token_hex(4)}.partial")
    writer = BagWriter(temporary, flush_interval_s=0)
    try:
        try:
            for topic in bag.topics.values():
                if not topic.type_name:
                    continue
                header_first = starts_with_header(topic.schema_text, topic.type_name)
                writer.add_topic(topic.name, topic.type_name, topic.offered_qos,
                                 MessageDefinition(normalize_type_name(topic.type_name), topic.schema_text,
                                                   topic.type_hash, header_first))
            for message in bag.messages:
                if message.topic in writer.topics:
                    writer.write(message.topic, message.data, message.log_time_ns, message.publish_time_ns)
        finally:
            writer.close({"recovered_from": str(source)})
        if destination.exists() and not overwrite:  # appeared while we wrote: still never replaced
            raise BagReadError(f"{destination}: file exists (pass overwrite=True to replace it)")
        temporary.replace(destination)
    finally:
        temporary.unlink(missing_ok=True)
    return bag
