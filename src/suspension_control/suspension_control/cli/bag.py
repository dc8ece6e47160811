"""``ros2 run suspension_control bag info|recover``: look into an MCAP bag, rewrite a damaged one.

- ``bag info FILE`` prints the topics (type, messages), duration, time range, chunk
  compression and whether the file's summary is complete (what rosbags and rosbag2 need).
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
from datetime import datetime, timezone
from typing import Sequence

from suspension_control.recording import (Bag, BagDamagedWarning, BagReadError, BagWriteError, BagWriteFailed,
                                          describe_write_error, read_bag, recover_bag)
from suspension_core.cli import (EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_input_file, check_output_file,
                                 print_error)

PROGRAM = "bag"


def _utc(ns: int) -> str:
    """``2027-01-15T08:30:00.123456789Z`` for a time in ns since the epoch."""
    seconds, nanoseconds = divmod(int(ns), 1_000_000_000)
    return datetime.fromtimestamp(seconds, tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%S") + f".{nanoseconds:09d}Z"


def summary_state(bag: Bag) -> str:
    """One line on the file's summary: complete, missing or inconsistent."""
    if bag.has_summary and bag.statistics_message_count == bag.message_count:
        return "complete (statistics, indexes and footer agree with the data)"
    if not bag.has_summary:
        return "missing (not closed cleanly: rosbags and rosbag2 cannot open it; `bag recover` writes a complete copy)"
    return (f"inconsistent (statistics list {bag.statistics_message_count} messages, {bag.message_count} are "
            "readable; `bag recover` writes a consistent copy)")


def format_info(bag: Bag, size_bytes: int) -> str:
    """The report of ``bag info``."""
    duration_s = max(0, bag.end_time_ns - bag.start_time_ns) / 1e9 if bag.message_count else 0.0
    compression = ", ".join(f"{name} ({count} chunks)" for name, count in sorted(bag.chunk_compression.items()))
    lines = [f"file:        {bag.path} ({size_bytes} bytes)",
             f"summary:     {summary_state(bag)}",
             f"messages:    {bag.message_count}",
             f"duration:    {duration_s:.9f} s"]
    if bag.message_count:
        lines += [f"start:       {_utc(bag.start_time_ns)} ({bag.start_time_ns} ns)",
                  f"end:         {_utc(bag.end_time_ns)} ({bag.end_time_ns} ns)"]
    lines.append(f"compression: {compression or 'no chunks'}")
    custom = (bag.rosbag2_metadata() or {}).get("custom_data") or {}
    if custom.get("write_error"):
        lines.append(f"closed early: the recorder stopped on a write error: {custom['write_error']}")
    if custom.get("recovered_from"):
        lines.append(f"recovered:   from {custom['recovered_from']}")
    lines.append(f"topics:      {len(bag.topics)}")
    width = max((len(name) for name in bag.topics), default=0)
    type_width = max((len(t.type_name) for t in bag.topics.values()), default=0)
    for name, topic in sorted(bag.topics.items()):
        lines.append(f"  {name:<{width}}  {topic.type_name or '(no schema)':<{type_width}}  {topic.message_count}")
    for problem in bag.problems:
        lines.append(f"problem:     {problem}")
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
