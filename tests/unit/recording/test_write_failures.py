"""A write that fails (file size limit, the same path as a full disk) closes a valid bag.

Each case writes the deterministic test messages (no compression, so the layout is known)
in a child process under a real RLIMIT_FSIZE: Python ignores SIGXFSZ, so the write that
crosses the limit fails with EFBIG, as one on a full disk fails with ENOSPC. The file is
then read by rosbags (which needs the summary), by mcap's seeking reader with CRC checks
and by this project's reader: it must hold exactly the first messages, up to a chunk
boundary, and say so in its statistics and rosbag2 metadata.
"""
from __future__ import annotations

import json
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import SeekingReader, make_reader

from suspension_control.recording import read_bag

from recording_helpers import make_messages, write_test_bag

HERE = Path(__file__).resolve().parent
COUNT = 3000
OPTIONS = {"compression": "none", "chunk_size_bytes": 32 * 1024, "flush_interval_s": 0.0}


def fill_under_limit(path: Path, limit: int, limit_after_flush: int = 0) -> dict:
    """Run recording_helpers.fill_bag in a child limited to ``limit`` bytes per file."""
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); from recording_helpers import fill_bag; "
            f"fill_bag({str(path)!r}, {COUNT}, {limit_after_flush}, **{OPTIONS!r})")

    def set_limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))

    proc = subprocess.run([sys.executable, "-c", code], preexec_fn=set_limit if limit else None,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def layout(tmp_path_factory) -> dict:
    """The same bag written without a limit: where its chunks end and what they hold."""
    path = tmp_path_factory.mktemp("reference") / "reference.mcap"
    written = write_test_bag(path, count=COUNT, **OPTIONS)
    with open(path, "rb") as handle:
        chunks = make_reader(handle).get_summary().chunk_indexes
    ends = [c.chunk_start_offset + c.chunk_length + c.message_index_length for c in chunks]
    # log times strictly increase, so chunk k holds the messages up to its end time
    through = [sum(1 for _, _, ns, _ in written if ns <= c.message_end_time) for c in chunks]
    assert len(chunks) >= 10
    return {"ends": ends, "through": through, "written": written, "tail": path.stat().st_size - ends[-1]}


def check_valid_prefix(path: Path, kept: int, written: list, lost: int) -> None:
    """The file is complete, holds exactly the first ``kept`` written messages and says that
    ``lost`` messages given to the writer are not in it."""
    from rosbags.highlevel import AnyReader

    expected = written[:kept]
    with AnyReader([path]) as reader:
        assert sum(c.msgcount for c in reader.connections) == kept
        got = sorted(((c.topic, ns, bytes(raw)) for c, ns, raw in reader.messages()), key=lambda m: m[1])
    assert got == [(t, ns, d) for t, d, ns, _ in expected]
    with open(path, "rb") as handle:
        reader = SeekingReader(handle, validate_crcs=True)
        assert reader.get_summary().statistics.message_count == kept
        assert sum(1 for _ in reader.iter_messages()) == kept
    bag = read_bag(path, strict=True)
    assert bag.complete and bag.has_summary and len(bag.messages) == kept
    metadata = bag.rosbag2_metadata()
    assert metadata["message_count"] == kept
    assert metadata["custom_data"]["write_error"] == "file size limit reached (File too large)"
    assert metadata["custom_data"]["write_errors"] == str(lost)


def test_failed_chunk_write_keeps_every_complete_chunk(tmp_path: Path, layout) -> None:
    ends, through = layout["ends"], layout["through"]
    k = 5  # chunk k (0-based) is cut at 70 %: the space that frees is more than the summary needs
    room = int(0.7 * (ends[k] - ends[k - 1]))
    assert room > layout["tail"]
    path = tmp_path / "cut.mcap"
    result = fill_under_limit(path, ends[k - 1] + room)
    assert result["failed"] and not result["removed"]
    assert result["kept"] == through[k - 1] == result["summary_count"]
    assert result["accepted"] > result["kept"]
    assert result["message"] == (f"{path}: file size limit reached (File too large) after {result['accepted']} "
                                 f"messages; the bag holds the first {result['kept']}")
    # the message whose chunk failed was given to the writer too
    check_valid_prefix(path, result["kept"], layout["written"], result["accepted"] + 1 - result["kept"])


def test_summary_that_does_not_fit_drops_the_last_chunk(tmp_path: Path, layout) -> None:
    ends, through = layout["ends"], layout["through"]
    k = 6  # chunk k is complete, then only 200 bytes are left: less than the summary
    path = tmp_path / "dropped.mcap"
    result = fill_under_limit(path, ends[k] + 200)
    assert result["failed"]
    # one chunk dropped frees more than the summary needs
    assert ends[k] - ends[k - 1] > layout["tail"]
    assert result["kept"] == through[k - 1]
    assert path.stat().st_size <= ends[k] + 200
    check_valid_prefix(path, result["kept"], layout["written"], result["accepted"] + 1 - result["kept"])


def test_close_that_does_not_fit_drops_chunks_and_says_so(tmp_path: Path, layout) -> None:
    path = tmp_path / "closed.mcap"
    result = fill_under_limit(path, 0, limit_after_flush=200)  # everything written, no room for the summary
    assert result["failed"] and 0 < result["kept"] < result["accepted"] == len(layout["written"])
    assert result["kept"] in layout["through"]  # a chunk boundary
    check_valid_prefix(path, result["kept"], layout["written"], result["accepted"] - result["kept"])


def test_no_room_even_for_an_empty_bag_removes_the_file(tmp_path: Path) -> None:
    path = tmp_path / "none.mcap"
    result = fill_under_limit(path, 100)  # the header fits, the first chunk and any summary do not
    assert result["failed"] and result["removed"] and result["kept"] == 0
    assert result["message"].endswith("no room was left even for an empty bag; the file was removed")
    assert not path.exists()


def test_a_bag_that_cannot_be_started_is_not_left_behind(tmp_path: Path) -> None:
    path = tmp_path / "header.mcap"
    result = fill_under_limit(path, 20)
    assert result == {"create_error": f"{path}: cannot create: File too large"}
    assert not path.exists()


def test_an_unlimited_run_of_the_same_child_is_complete(tmp_path: Path, layout) -> None:
    """The child itself is sound: without a limit it writes everything."""
    path = tmp_path / "whole.mcap"
    result = fill_under_limit(path, 0)
    assert result == {"failed": False, "summary_count": len(layout["written"])}
    assert read_bag(path, strict=True).messages[-1].data == make_messages(COUNT)[-1][1]
