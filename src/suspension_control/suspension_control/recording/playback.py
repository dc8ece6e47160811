"""The schedule of a replay: which recorded messages go out when. Plain Python, no ROS."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from .reader import Bag, RawMessage


class PlaybackError(ValueError):
    """Replay options that do not fit the bag (the message says which)."""


@dataclass(frozen=True)
class ScheduledMessage:
    """A message and its send time, in seconds after the start of the replay."""

    offset_s: float
    message: RawMessage


def playback_schedule(bag: Bag, *, rate: float = 1.0, start_offset_s: float = 0.0,
                      topics: Sequence[str] | None = None) -> list[ScheduledMessage]:
    """Messages of ``topics`` (all by default) in receive-time order, each with the time after
    the replay start at which to publish it: ``(log_time - t_start) / rate``, where t_start
    is the first log time of the bag plus ``start_offset_s``; earlier messages are skipped.

    Raises
    ------
    PlaybackError
        For a rate <= 0, a negative offset, or a topic the bag does not hold.
    """
    if not rate > 0.0:
        raise PlaybackError(f"rate must be > 0, got {rate}")
    if start_offset_s < 0.0:
        raise PlaybackError(f"start offset must be >= 0 s, got {start_offset_s}")
    if topics:
        missing = sorted(set(topics) - set(bag.topics))
        if missing:
            raise PlaybackError(f"{bag.path}: topics {missing} are not in the bag (it has {sorted(bag.topics)})")
    wanted = set(topics) if topics else set(bag.topics)
    messages = sorted((m for m in bag.messages if m.topic in wanted), key=lambda m: m.log_time_ns)
    if not bag.messages:
        return []
    begin_ns = min(m.log_time_ns for m in bag.messages) + int(round(start_offset_s * 1e9))
    return [ScheduledMessage((m.log_time_ns - begin_ns) / 1e9 / rate, m)
            for m in messages if m.log_time_ns >= begin_ns]
