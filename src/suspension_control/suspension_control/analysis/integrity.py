"""Run integrity: does a bag hold the whole run, from one plant and one controller?

A KPI of a run that lost samples, or that mixed in another plant's measurements, is
wrong without looking wrong. :func:`check_integrity` looks at the streams as recorded
(:class:`.run_data.RecordedStreams`: file order, duplicates kept) and says whether the
run is complete, and if not why, one reason per finding:

- the bag is damaged (the reader lost part of the file), was recovered from a damaged file
  (``recover_bag``: what followed its last complete chunk is lost), or its recorder says it
  could not write some messages (``write_errors`` in the metadata's ``custom_data``);
- sequence numbers missing (gaps, with the first few ranges; a run starts at 0);
- duplicate sequence numbers (a repeated message, or, with different content, another
  publisher or a restarted plant);
- the sequence going back: two interleaved increasing streams (a second plant on the
  topic), a restart (a second stream after the first), single reorderings;
- lockstep timeouts (``FLAG_LOCKSTEP_TIMEOUT``: the plant stepped without an answer);
- commands answering no recorded measurement; in lockstep (every measurement is answered
  exactly once) measurements never answered or answered more than once;
- more than one publisher on the measurement or command topic (the offered QoS profiles
  the bag lists, one per publisher when the recorder started recording the topic);
- controller status from more than one mode, or its update counter going back (a second
  controller, or a controller restart);
- the run ending before an expected duration (when one is given).

In real-time pacing the controller answers the newest measurement at its own rate, so
skipped or repeated answers are normal there: they are counted, not held against the run.
Plain Python, no ROS import.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .run_data import FLAG_FAILSAFE_ACTIVE, FLAG_LOCKSTEP_TIMEOUT, RecordedStreams, RunData, load_run

#: How many gap ranges the reasons list (the counts are always complete).
SHOWN_RANGES = 3
#: A stream of fewer messages is a reordering, not a second publisher.
MIN_STREAM_MESSAGES = 10
#: Beyond this many increasing streams the sequence is called scrambled.
MAX_STREAMS = 8


@dataclass(frozen=True)
class RunIntegrity:
    """Counts and verdict of the integrity check of one run (see the module docstring).

    Sequence numbers are Python ints; ``gap_ranges`` are inclusive ``(first, last)``
    missing sequence numbers, the first :data:`SHOWN_RANGES` of ``gaps``.
    """

    path: Path
    label: str
    mode: str
    measurements: int
    samples: int
    first_sequence: int
    last_sequence: int
    missing: int
    gaps: int
    gap_ranges: tuple[tuple[int, int], ...]
    duplicates: int
    conflicting_duplicates: int
    backward_jumps: int
    streams: int
    lockstep_timeouts: int
    failsafe_samples: int
    commands: int
    orphan_commands: int
    unanswered_measurements: int
    repeated_answers: int
    measurement_publishers: int
    command_publishers: int
    controller_restarts: int
    bag_problems: tuple[str, ...] = ()
    reasons: tuple[str, ...] = ()
    foreign_signs: tuple[str, ...] = field(default=())

    @property
    def complete(self) -> bool:
        """True when nothing was lost, repeated, timed out or mixed in."""
        return not self.reasons

    @property
    def foreign_publisher(self) -> bool:
        """True when something points at another plant or controller on the topics."""
        return bool(self.foreign_signs)

    @property
    def verdict(self) -> str:
        """One line: ``complete: ...`` or ``incomplete: <reasons>``."""
        if self.complete:
            return (f"complete: samples {self.first_sequence}..{self.last_sequence}, "
                    f"{self.commands} commands{f' ({self.mode})' if self.mode else ''}")
        return "incomplete: " + "; ".join(self.reasons)


def _ranges_text(ranges: Sequence[tuple[int, int]], total: int) -> str:
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in ranges)
    return text + (", ..." if total > len(ranges) else "")


def _gaps(unique: np.ndarray) -> tuple[int, int, list[tuple[int, int]]]:
    """Missing sequence numbers of a sorted unique uint64 array, counted from 0."""
    values = [int(v) for v in unique[:1]]
    missing, gaps, ranges = 0, 0, []
    if values and values[0] > 0:  # the start of the run is lost
        missing, gaps = values[0], 1
        ranges.append((0, values[0] - 1))
    steps = np.diff(unique)  # sorted and unique: every step >= 1, no uint64 wrap
    where = np.nonzero(steps > 1)[0]
    gaps += int(where.size)
    missing += sum(int(steps[i]) - 1 for i in where)
    for i in where[:max(0, SHOWN_RANGES - len(ranges))]:
        ranges.append((int(unique[i]) + 1, int(unique[i + 1]) - 1))
    return missing, gaps, ranges


def _increasing_streams(sequence: np.ndarray) -> list[tuple[int, int, int]]:
    """Split a file-order sequence into non-decreasing streams, greedily.

    Each value continues the stream it follows best: one whose last value is just below
    it, else one it repeats, else the one with the largest last value below it (the most
    recent first on a tie); two publishers counting up side by side give two streams, a
    restart a second stream after the first. Returns ``(first_pos, last_pos, count)`` per
    stream; at most ``MAX_STREAMS + 1`` (the last then holds every overflow).
    """
    if sequence.size == 0:
        return []
    if sequence.size == 1 or bool(np.all(sequence[1:] >= sequence[:-1])):
        return [(0, int(sequence.size) - 1, int(sequence.size))]
    tails: list[int] = []
    spans: list[list[int]] = []
    for pos, value in enumerate(sequence.tolist()):
        best, best_key = -1, None
        for j, tail in enumerate(tails):
            if tail <= value:
                key = (tail == value - 1, tail == value, tail, spans[j][1])
                if best_key is None or key > best_key:
                    best, best_key = j, key
        if best < 0:
            if len(tails) > MAX_STREAMS:
                best = len(tails) - 1  # scrambled: pile the rest onto the last stream
            else:
                tails.append(value)
                spans.append([pos, pos, 1])
                continue
        tails[best] = value
        spans[best][1] = pos
        spans[best][2] += 1
    return [(a, b, c) for a, b, c in spans]


def check_streams(recorded: RecordedStreams, *, mode: str = "", path: str | Path = "", label: str = "",
                  sample_time_s: float = float("nan"), last_time_s: float = float("nan"),
                  expected_duration_s: float | None = None) -> RunIntegrity:
    """The integrity of recorded streams (see the module docstring).

    Parameters
    ----------
    recorded : RecordedStreams
        The streams in file order.
    mode : str
        ``"lockstep"``, ``"realtime"`` or ``""`` (unknown: answers are counted only).
    path, label : str or Path
        For the report.
    sample_time_s, last_time_s : float
        Sample time and time of the last sample [s], to judge ``expected_duration_s``.
    expected_duration_s : float, optional
        The run should reach this simulation time [s] (its last sample k = T / dt).
    """
    reasons: list[str] = []
    foreign: list[str] = []
    seq = recorded.measurement_sequence.astype(np.uint64, copy=False)
    topic = recorded.measurement_topic
    if recorded.bag_problems:
        more = f" (and {len(recorded.bag_problems) - 1} more)" if len(recorded.bag_problems) > 1 else ""
        reasons.append(f"bag damaged: {recorded.bag_problems[0]}{more}")
    if recorded.custom_data.get("recovered_from"):
        reasons.append(f"bag recovered from the damaged {recorded.custom_data['recovered_from']} "
                       "(what followed its last complete chunk is lost)")
    write_errors = recorded.custom_data.get("write_errors", "0")
    if write_errors not in ("", "0"):
        reasons.append(f"the recorder could not write {write_errors} messages")

    unique = np.unique(seq)
    missing, gaps, ranges = _gaps(unique)
    if missing:
        reasons.append(f"{missing} samples missing in {gaps} gap{'s' if gaps > 1 else ''} "
                       f"(sequence {_ranges_text(ranges, gaps)})")

    duplicates = int(seq.size - unique.size)
    conflicting = 0
    if duplicates:
        order = np.lexsort((recorded.measurement_crc, seq))
        same_sequence = seq[order][1:] == seq[order][:-1]
        other_content = recorded.measurement_crc[order][1:] != recorded.measurement_crc[order][:-1]
        conflicting = int(np.unique(seq[order][1:][same_sequence & other_content]).size)
        text = f"{duplicates} duplicate samples"
        if conflicting:
            text += f", {conflicting} sequence numbers recorded with different content"
        reasons.append(text)

    backward = int(np.count_nonzero(seq[1:] < seq[:-1]))
    streams = _increasing_streams(seq)
    long_streams = sorted((s for s in streams if s[2] >= MIN_STREAM_MESSAGES), key=lambda s: s[0])
    interleaved = any(b[0] <= a[1] for a, b in zip(long_streams, long_streams[1:]))
    restarts = 0 if interleaved else max(0, len(long_streams) - 1)
    if interleaved:
        count = f"more than {MAX_STREAMS}" if len(streams) > MAX_STREAMS else str(len(long_streams))
        text = f"{count} interleaved measurement streams (another plant publishing on {topic}?)"
        reasons.append(text)
        foreign.append(text)
    elif restarts:
        reasons.append(f"the sequence restarted {restarts} time{'s' if restarts > 1 else ''} (a plant restarted?)")
    if backward and not interleaved and not restarts:
        reasons.append(f"the sequence went back {backward} time{'s' if backward > 1 else ''}")
    if conflicting and not restarts:
        foreign.append(f"{conflicting} sequence numbers with different content on {topic}")

    timeouts = int(np.count_nonzero(recorded.measurement_flags & FLAG_LOCKSTEP_TIMEOUT))
    if timeouts:
        reasons.append(f"{timeouts} lockstep timeout{'s' if timeouts > 1 else ''} "
                       "(the plant stepped without an answer)")
    failsafe = int(np.count_nonzero(recorded.measurement_flags & FLAG_FAILSAFE_ACTIVE))

    commands = recorded.command_sequence.astype(np.uint64, copy=False)
    orphans = unanswered = repeated = 0
    if recorded.command_topic:
        answered = np.unique(commands)
        orphans = int(np.count_nonzero(~np.isin(commands, unique)))
        unanswered = int(np.count_nonzero(~np.isin(unique, answered)))
        repeated = int(commands.size - answered.size)
        if orphans:
            reasons.append(f"{orphans} command{'s' if orphans > 1 else ''} answer no recorded measurement")
        if mode == "lockstep":
            if unanswered:
                reasons.append(f"{unanswered} measurement{'s' if unanswered > 1 else ''} never answered")
            if repeated:
                reasons.append(f"{repeated} answer{'s' if repeated > 1 else ''} to measurements already answered "
                               "(a second controller?)")

    publishers = (recorded.measurement_publishers, recorded.command_publishers)
    for name, count in ((topic, publishers[0]), (recorded.command_topic, publishers[1])):
        if count > 1:
            text = f"{count} publishers on {name} when recording started"
            reasons.append(text)
            foreign.append(text)

    modes = sorted(set(recorded.status_modes))
    if len(modes) > 1:
        text = f"controller status in modes {', '.join(modes)} (two controllers?)"
        reasons.append(text)
        foreign.append(text)
    updates = recorded.status_updates.astype(np.uint64, copy=False)
    controller_restarts = int(np.count_nonzero(updates[1:] < updates[:-1]))
    if controller_restarts:
        reasons.append(f"controller status counter went back {controller_restarts} "
                       f"time{'s' if controller_restarts > 1 else ''} (a second controller, or it restarted)")

    if expected_duration_s is not None and unique.size:
        # The last sample is k = T / dt at t = T; half a sample of tolerance for the stamps.
        if not last_time_s >= expected_duration_s - 0.5 * (sample_time_s if sample_time_s > 0 else 0.0):
            reasons.append(f"ends at t = {last_time_s:.3f} s (sequence {int(unique[-1])}), "
                           f"expected {expected_duration_s:g} s")

    return RunIntegrity(
        path=Path(path), label=label, mode=mode, measurements=int(seq.size), samples=int(unique.size),
        first_sequence=int(unique[0]) if unique.size else -1, last_sequence=int(unique[-1]) if unique.size else -1,
        missing=missing, gaps=gaps, gap_ranges=tuple(ranges), duplicates=duplicates,
        conflicting_duplicates=conflicting, backward_jumps=backward, streams=len(streams),
        lockstep_timeouts=timeouts, failsafe_samples=failsafe, commands=int(commands.size),
        orphan_commands=orphans, unanswered_measurements=unanswered, repeated_answers=repeated,
        measurement_publishers=publishers[0], command_publishers=publishers[1],
        controller_restarts=controller_restarts, bag_problems=tuple(recorded.bag_problems),
        reasons=tuple(reasons), foreign_signs=tuple(foreign))


def run_mode(run: RunData) -> str:
    """The pacing of the run from its ControllerStatus messages (``""`` when unknown or mixed)."""
    modes = set(run.recorded.status_modes) if run.recorded else set()
    return modes.pop() if len(modes) == 1 else ""


def check_integrity(run: RunData, *, expected_duration_s: float | None = None) -> RunIntegrity:
    """The integrity of a loaded run (:func:`.run_data.load_run`); see :func:`check_streams`.

    Raises
    ------
    ValueError
        When the run was not loaded from a bag (no recorded streams).
    """
    if run.recorded is None:
        raise ValueError(f"{run.path}: run has no recorded streams (load it with load_run)")
    return check_streams(run.recorded, mode=run_mode(run), path=run.path, label=run.label,
                         sample_time_s=run.sample_time_s,
                         last_time_s=float(run.time_s[-1]) if run.time_s.size else float("nan"),
                         expected_duration_s=expected_duration_s)


def check_bag(path: str | Path, *, expected_duration_s: float | None = None) -> RunIntegrity:
    """Load the bag at ``path`` and check its integrity (raises as :func:`.run_data.load_run`)."""
    return check_integrity(load_run(path), expected_duration_s=expected_duration_s)

