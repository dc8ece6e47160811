"""``ros2 run suspension_control bag info|recover``: look into an MCAP bag, rewrite a damaged one.

- ``bag info FILE`` prints what ``ros2 bag info`` prints, in its layout (files, bag size,
  storage id, duration, start and end, messages, and per topic its type, message count and
  serialization format), each topic's offered QoS, then the chunk compression and whether
  the file's summary is complete (what rosbags and rosbag2 need). A topic whose schema is
  unknown here (a type not installed, or no schema) is listed like any other.
  Exit 0 for a complete bag, 1 for a damaged one (what was lost is printed), 2 when the
  file is missing or not an MCAP bag.
- ``bag recover IN OUT`` writes every readable message of IN into a complete bag OUT
  (summary, footer, rosbag2 metadata). IN is only read; OUT is written to a temporary
  file in its folder and renamed when complete, so it is never half written; an existing
  OUT is refused unless ``--overwrite``. Exit 0 when OUT was written, 1 when writing it
  failed (e.g. a full disk; no OUT is left), 2 for bad input (nothing written).

Plain Python, no ROS import (works on any machine with the project installed).
"""
from __future__ import annotations

import argparse
import os
import sys
import warnings
from datetime import datetime
from typing import Sequence

from suspension_control.recording import (Bag, BagDamagedWarning, BagReadError, BagWriteError, BagWriteFailed,
                                          QosProfile, describe_write_error, read_bag, recover_bag)
from suspension_control.recording.qos import INFINITE_NS
from suspension_core.cli import (EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_input_file, check_output_file,
                                 print_error)

PROGRAM = "bag"


def summary_state(bag: Bag) -> str:
    """One line on the file's summary: complete, missing or inconsistent."""
    if bag.has_summary and bag.statistics_message_count == bag.message_count:
        return "complete (statistics, indexes and footer agree with the data)"
    if not bag.has_summary:
        return "missing (not closed cleanly: rosbags and rosbag2 cannot open it; `bag recover` writes a complete copy)"
    return (f"inconsistent (statistics list {bag.statistics_message_count} messages, {bag.message_count} are "
            "readable; `bag recover` writes a consistent copy)")


INDENT = 19  # rosbag2's: the longest field name ("Topic information:") and a space


def format_size(size_bytes: int) -> str:
    """``195.5 KiB``: a file size as ``ros2 bag info`` prints it (bytes without decimals)."""
    size, unit = float(size_bytes), 0
    units = ("B", "KiB", "MiB", "GiB", "TiB")
    while size >= 1024 and unit < len(units) - 1:
        size /= 1024
        unit += 1
    return f"{size:.{0 if unit == 0 else 1}f} {units[unit]}"


def format_time_point(ns: int) -> str:
    """``Jan  1 1970 00:00:02.000000000 (2.000000000)``: local date and time, then seconds, as rosbag2."""
    seconds, nanoseconds = divmod(int(ns), 1_000_000_000)
    local = datetime.fromtimestamp(seconds).strftime("%b %e %Y %H:%M:%S")
    return f"{local}.{nanoseconds:09d} ({seconds}.{nanoseconds:09d})"


def _duration(ns: int) -> str:
    return "inf" if ns >= INFINITE_NS else f"{ns / 1e9:g} s"


def format_qos(profile: QosProfile) -> str:
    """One offered QoS profile on one line (policies as rosbag2 writes them)."""
    history = profile.history + (f" (depth {profile.depth})" if profile.history == "keep_last" else "")
    return (f"{profile.reliability}, {profile.durability}, history {history}, deadline {_duration(profile.deadline_ns)}, "
            f"lifespan {_duration(profile.lifespan_ns)}, liveliness {profile.liveliness} "
            f"(lease {_duration(profile.liveliness_lease_duration_ns)})")


def format_info(bag: Bag, size_bytes: int) -> str:
    """The report of ``bag info``: ``ros2 bag info``'s fields and layout, each topic's offered QoS
    under it, then the state of the file (summary, compression, problems)."""
    metadata = bag.rosbag2_metadata() or {}
    start_ns = bag.start_time_ns if bag.message_count else 0
    duration_ns = max(0, bag.end_time_ns - bag.start_time_ns) if bag.message_count else 0
    seconds, nanoseconds = divmod(duration_ns, 1_000_000_000)
    pad = " " * INDENT
    lines = [f"{'Files:':<{INDENT}}{bag.path.name}",
             f"{'Bag size:':<{INDENT}}{format_size(size_bytes)}",
             f"{'Storage id:':<{INDENT}}mcap",
             f"{'ROS Distro:':<{INDENT}}{metadata.get('ros_distro') or 'unknown'}",
             f"{'Duration:':<{INDENT}}{seconds}.{nanoseconds:09d}s",
             f"{'Start:':<{INDENT}}{format_time_point(start_ns)}",
             f"{'End:':<{INDENT}}{format_time_point(start_ns + duration_ns)}",
             f"{'Messages:':<{INDENT}}{bag.message_count}"]
    topics = sorted(bag.topics.items())
    first = "Topic information: "
    if not topics:
        lines.append(first)
    for index, (name, topic) in enumerate(topics):
        lines.append(f"{first if index == 0 else pad}Topic: {name} | Type: {topic.type_name or '(no schema)'} | "
                     f"Count: {topic.message_count} | Serialization Format: {topic.message_encoding}")
        offered = [format_qos(q) for q in topic.offered_qos] or ["none recorded"]
        lines += [f"{pad}  Offered QoS: {text}" for text in offered]
    lines += [f"{'Service:':<{INDENT}}0", "Service information: ", ""]
    compression = ", ".join(f"{name} ({count} chunks)" for name, count in sorted(bag.chunk_compression.items()))
    lines += [f"{'Summary:':<{INDENT}}{summary_state(bag)}",
              f"{'Compression:':<{INDENT}}{compression or 'no chunks'}"]
    custom = metadata.get("custom_data") or {}
    if custom.get("write_error"):
        lines.append(f"{'Closed early:':<{INDENT}}the recorder stopped on a write error: {custom['write_error']}")
    if custom.get("recovered_from"):
        lines.append(f"{'Recovered:':<{INDENT}}from {custom['recovered_from']}")
    for problem in bag.problems:
        lines.append(f"{'Problem:':<{INDENT}}{problem}")
    return "\n".join(lines)


def _read(path: str) -> Bag:
    """The bag at ``path`` without its message data (counts and times only); UsageError if unreadable."""
    check_input_file(path, "bag")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BagDamagedWarning)  # the problems are listed instead
            return read_bag(path, topics=[])
    except BagReadError as exc:
        raise UsageError(exc) from None


def info(path: str) -> int:
    """``bag info PATH``; the exit code."""
    bag = _read(path)
    print(format_info(bag, os.path.getsize(path)), flush=True)
    return EXIT_OK if bag.complete else EXIT_FAILURE


def recover(source: str, destination: str, overwrite: bool) -> int:
    """``bag recover SOURCE DESTINATION``; the exit code."""
    check_input_file(source, "bag")
    target = check_output_file(destination, "output")
    if target.exists() and not overwrite and not os.path.samefile(source, target):
        raise UsageError(f"output {target}: file exists (pass --overwrite to replace it)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BagDamagedWarning)  # the problems are listed instead
            bag = recover_bag(source, target, overwrite=overwrite)
    except BagReadError as exc:
        raise UsageError(exc) from None
    except BagWriteFailed as exc:  # the temporary file is gone; OUT was never touched
        print_error(PROGRAM, f"output {target}: not written: {describe_write_error(exc.error)}")
        return EXIT_FAILURE
    except BagWriteError as exc:
        print_error(PROGRAM, f"output {target}: not written: {exc}")
        return EXIT_FAILURE
    kept = len(bag.messages)
    state = "the input was complete; the output is a rewritten copy" if bag.complete else \
        f"the input was damaged: {len(bag.problems)} problem(s) below; the output holds what was readable"
    print(f"bag: recovered {kept} messages on {len(bag.topics)} topics into {target} ({state})", flush=True)
    for problem in bag.problems:
        print(f"problem: {problem}", flush=True)
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The command-line options."""
    parser = argparse.ArgumentParser(prog=PROGRAM, description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="{info,recover}")
    info_parser = commands.add_parser("info", help="topics, counts, duration, time range, compression, summary state")
    info_parser.add_argument("file", help="the .mcap file")
    recover_parser = commands.add_parser("recover", help="rewrite the readable part of a bag as a complete bag")
    recover_parser.add_argument("input", help="the damaged .mcap file (only read)")
    recover_parser.add_argument("output", help="the complete .mcap file to write")
    recover_parser.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit codes of :mod:`suspension_core.cli`."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "info":
            return info(args.file)
        return recover(args.input, args.output, args.overwrite)
    except UsageError as exc:
        print_error(PROGRAM, exc)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
