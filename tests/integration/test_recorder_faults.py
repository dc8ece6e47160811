"""The recorder and the replay node under faults, as real processes over DDS.

- Progress for lockstep flow control: every multiple of ``progress_every_messages`` is
  published, ticks while idle, and one last message with ``stopped`` after the bag is closed.
- A full disk (a real tmpfs of 256 KiB; and a file size limit, RLIMIT_FSIZE, the fallback
  where mounting is not permitted): the recorder stops, closes a valid bag holding the first
  messages (rosbags, mcap and the project's reader read it), says so on the progress topic
  and in one line, and exits 1.
- The command-line contract: a bad params file, an unknown parameter, a bad value, an
  unwritable output folder: one line, exit 2, nothing written.
"""
from __future__ import annotations

import os
import re
import resource
import signal
import subprocess
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import pytest
from test_recording import TOPICS, ProgressListener, Publishers, recorder_cmd

pytestmark = [pytest.mark.ros]

PROGRESS_TOPIC = f"/recorder_faults_{os.getpid()}/recorder_progress"


@pytest.fixture
def publishers(rclpy_context) -> Iterator[Publishers]:
    pubs = Publishers(rclpy_context)
    yield pubs
    pubs.node.destroy_node()


@pytest.fixture
def progress(rclpy_context) -> Iterator[ProgressListener]:
    listener = ProgressListener(rclpy_context, PROGRESS_TOPIC)
    yield listener
    listener.close()


def total(msg) -> int:
    return sum(msg.messages_written)


WARM_UP = "warm_up"


def warm_up(publishers: Publishers, progress: ProgressListener, timeout: float = 60.0) -> None:
    """Publish a message with frame_id 'warm_up' on each topic until the recorder has written one of each.

    A match seen by our publishers is not yet one seen by the recorder's subscriptions
    (a volatile reader drops what comes before it knows the writer): waiting for the
    recorder to write proves both sides matched, so the counted stream that follows is
    recorded from its first message.
    """
    deadline = time.monotonic() + timeout
    while True:
        got = progress.messages()
        if got and all(n >= 1 for n in got[-1].messages_written):
            return
        assert time.monotonic() < deadline, f"the recorder wrote no warm-up message within {timeout} s"
        for pub, cls in zip(publishers.pubs, publishers.types):
            msg = cls()
            msg.header.frame_id = WARM_UP
            pub.publish(msg)
        time.sleep(0.05)  # a poll period: the condition above is what is waited for


def counted(messages: list) -> list:
    """The messages that are not warm-up messages."""
    return [m for m in messages if m.header.frame_id != WARM_UP]


def test_progress_reports_every_multiple_ticks_and_the_stop(tmp_path: Path, start_process, publishers,
                                                            progress) -> None:
    bag = tmp_path / "progress.mcap"
    before_ns = time.time_ns()
    recorder = start_process(recorder_cmd(bag, f"progress_topic:={PROGRESS_TOPIC}", "progress_every_messages:=50"),
                             name="recorder")
    publishers.wait_matched(recorder)
    progress.wait_for(lambda got: got, "before the first message (0.1 s ticks)")
    warm_up(publishers, progress)
    start = total(progress.messages()[-1])  # warm-up messages written (later ones may still come)
    publishers.publish(1000)  # 1000 measurements, 1000 commands, 10 statuses
    stream = 2010
    progress.wait_for(lambda got: sum(total(m) >= start + stream for m in got) >= 3,
                      "of all messages written, three times (ticks while idle)")
    assert recorder.stop(signal.SIGINT) == 0, recorder.output()
    got = progress.wait_for(lambda got: got and got[-1].stopped, "with stopped=true")
    after_ns = time.time_ns()

    running, last = got[:-1], got[-1]
    assert not any(m.stopped for m in running)
    # each crossing of a multiple of 50 was published (by the writer's count, not by the ticks)
    crossings = set(range(50 * (start // 50 + 1), total(last) + 1, 50))
    assert crossings and crossings <= {total(m) for m in running}
    for earlier, later in zip(running, running[1:]):
        assert all(b >= a for a, b in zip(earlier.messages_written, later.messages_written))
    assert all(list(m.topics) == list(TOPICS) and m.bag_path == str(bag) and m.write_errors == 0 for m in got)
    assert all(before_ns <= m.header.stamp.sec * 10**9 + m.header.stamp.nanosec <= after_ns for m in got)
    assert last.write_errors == 0 and total(last) >= start + stream
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        decoded = {t: [] for t in TOPICS}
        for connection, _, raw in reader.messages():
            decoded[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    assert [len(decoded[t]) for t in TOPICS] == list(last.messages_written)  # written = in the bag
    assert [len(counted(decoded[t])) for t in TOPICS] == [1000, 1000, 10]


def test_a_stalled_recorder_resumes_and_writes_what_was_queued(tmp_path: Path, start_process, publishers,
                                                               progress) -> None:
    """SIGSTOP longer than stop_after_idle_s, then SIGCONT: the first tick after the stall runs
    before the queued messages, and must not take the stall for idleness."""
    bag = tmp_path / "stalled.mcap"
    recorder = start_process(recorder_cmd(bag, f"progress_topic:={PROGRESS_TOPIC}", "stop_after_idle_s:=1.0"),
                             name="recorder")
    publishers.wait_matched(recorder)
    warm_up(publishers, progress)
    publishers.publish(50, start=0)
    progress.wait_for(lambda got: got[-1].messages_written[0] >= 51, "of the first 50 steps")
    os.killpg(recorder.proc.pid, signal.SIGSTOP)
    try:
        publishers.publish(40, start=50)  # within the publishers' 100-sample history
        stalled_at = time.monotonic()
        while time.monotonic() - stalled_at < 2.0:  # the fault: a stall twice the idle time
            time.sleep(0.1)
    finally:
        os.killpg(recorder.proc.pid, signal.SIGCONT)
    assert recorder.wait(timeout=60) == 0, recorder.output()  # idle stop, later, by itself
    from suspension_control.recording import MessageDecoder, read_bag
    content = read_bag(bag, strict=True)
    decode = MessageDecoder(content.topics.values()).decode
    sequences = [m.sequence for m in counted([decode(r) for r in content.topic_messages(TOPICS[0])])]
    assert sequences == list(range(90))


# -- a full disk ---------------------------------------------------------------------------
@contextmanager
def small_tmpfs(folder: Path, size_bytes: int, read_only: bool = False) -> Iterator[Path]:
    """A tmpfs of ``size_bytes`` mounted at ``folder`` (skips the test if mounting is not permitted)."""
    folder.mkdir(parents=True, exist_ok=True)
    options = f"size={size_bytes}" + (",ro" if read_only else "")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({mounted.stderr.strip() or mounted.returncode}): "
                    "the RLIMIT_FSIZE case covers the same code path")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


@contextmanager
def limited_process(argv: list[str], log: Path, limit_bytes: int) -> Iterator[subprocess.Popen]:
    """``argv`` with RLIMIT_FSIZE = ``limit_bytes`` (Python ignores SIGXFSZ: writes then fail with EFBIG)."""
    def set_limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, resource.RLIM_INFINITY))

    with open(log, "wb") as out:
        proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                preexec_fn=set_limit, start_new_session=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


class _Proc:
    """What the checks below need of a process: its ``proc`` and its output."""

    def __init__(self, proc: subprocess.Popen, log: Path) -> None:
        self.proc, self.log = proc, log

    def output(self) -> str:
        return self.log.read_text(errors="replace")


@pytest.mark.parametrize("limit", ["tmpfs", "rlimit"])
def test_full_disk_closes_a_valid_bag_says_so_and_exits_1(limit: str, tmp_path: Path, start_process, publishers,
                                                         progress) -> None:
    params = [f"progress_topic:={PROGRESS_TOPIC}", "flush_interval_s:=0.2"]
    if limit == "tmpfs":
        size = 256 * 1024
        with small_tmpfs(tmp_path / "disk", size) as disk:
            bag = disk / "full.mcap"
            recorder = start_process(recorder_cmd(bag, *params), name="recorder")
            check_full_disk(recorder, bag, size, "disk full (No space left on device)", publishers, progress)
    else:
        # Above the DDS shared-memory segments (about 0.5 MiB each, created by this process
        # too); uncompressed, so that it fills in a few seconds.
        size = 2 * 1024 * 1024
        bag = tmp_path / "limited.mcap"
        log = tmp_path / "recorder-limited.log"
        with limited_process(recorder_cmd(bag, *params, "compression:=none"), log, size) as proc:
            check_full_disk(_Proc(proc, log), bag, size, "file size limit reached (File too large)", publishers,
                            progress)


def check_full_disk(recorder, bag: Path, size: int, reason: str, publishers: Publishers,
                    progress: ProgressListener) -> None:
    from mcap.reader import SeekingReader
    from rosbags.highlevel import AnyReader

    from suspension_control.recording import read_bag

    publishers.wait_matched(recorder)
    warm_up(publishers, progress)
    stop = threading.Event()
    feeder = threading.Thread(target=publishers.publish, args=(120_000, 0, stop))  # until the disk is full
    feeder.start()
    try:
        code = recorder.proc.wait(timeout=180)
    finally:
        stop.set()
        feeder.join(30)
    out = recorder.output()
    assert code == 1, out
    assert "Traceback" not in out and not re.search(r"\[(ERROR|FATAL)\] \[[\d.]+\] \[recorder\]", out), out
    lines = [line for line in out.splitlines() if line.startswith("recorder:")]
    assert len(lines) == 1, out
    match = re.fullmatch(rf"recorder: error: {re.escape(str(bag))}: {re.escape(reason)} after (\d+) messages; "
                         r"the bag holds the first (\d+)", lines[0])
    assert match, lines[0]
    accepted, kept = int(match.group(1)), int(match.group(2))
    assert 0 < kept < accepted

    # The file: within the space, complete, and the first messages of each topic in order.
    assert bag.stat().st_size <= size
    with AnyReader([bag]) as reader:
        assert sum(c.msgcount for c in reader.connections) == kept
        by_topic: dict[str, list] = {t: [] for t in TOPICS}
        for connection, _, raw in reader.messages():
            by_topic[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    measurements = [m.sequence for m in counted(by_topic[TOPICS[0]])]
    assert measurements == list(range(len(measurements))) and measurements
    commands = [c.measurement_sequence for c in counted(by_topic[TOPICS[1]])]
    assert commands == list(range(len(commands)))
    with open(bag, "rb") as handle:
        assert sum(1 for _ in SeekingReader(handle, validate_crcs=True).iter_messages()) == kept
    content = read_bag(bag, strict=True)
    assert content.complete and len(content.messages) == kept
    metadata = content.rosbag2_metadata()
    assert metadata["message_count"] == kept and metadata["custom_data"]["write_error"] == reason
    # lost: the messages of the chunk that did not fit (+ the one in hand when a write, not a tick, hit it)
    assert int(metadata["custom_data"]["write_errors"]) in (accepted - kept, accepted + 1 - kept)
    from suspension_control.analysis.integrity import check_bag
    integrity = check_bag(bag)
    assert not integrity.complete and "could not write" in integrity.verdict, integrity.verdict

    # The progress topic: counts while recording, then stopped with the errors and what the file holds.
    got = progress.wait_for(lambda got: any(m.stopped for m in got), "with stopped=true")
    stopped = [m for m in got if m.stopped]
    assert len(stopped) == 1 and got[-1] is stopped[0]
    assert max(total(m) for m in got[:-1]) > kept  # it had counted what the last chunks lost
    last = stopped[0]
    assert sum(last.messages_written) == kept and last.write_errors >= accepted - kept > 0
    assert [content.topics[t].message_count if t in content.topics else 0 for t in TOPICS] == \
        list(last.messages_written)


# -- the command-line contract -----------------------------------------------------------------
def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


RECORDER_REFUSALS = [
    ("malformed params file",
     lambda d: ["--params-file", str(_write(d / "bad.yaml", "recorder:\n  ros__parameters: [1,\n"))],
     r"params file .*bad\.yaml: malformed YAML"),
    ("typo in a params file",
     lambda d: ["--params-file", str(_write(d / "typo.yaml", "recorder:\n  ros__parameters:\n    qos_dept: 10\n"))],
     r"unknown parameter 'qos_dept' for recorder"),
    ("unknown parameter", lambda d: ["-p", "bogus:=1.0"], r"unknown parameter 'bogus' for recorder"),
    ("out of range", lambda d: ["-p", "qos_depth:=0"], r"qos_depth out of range"),
    ("bad progress period", lambda d: ["-p", "progress_every_messages:=0"], r"progress_every_messages out of range"),
    ("wrong type", lambda d: ["-p", "qos_depth:=many"], r"parameter 'qos_depth' to 'many'"),
    ("bad choice", lambda d: ["-p", "compression:=gzip"],
     r"parameter 'compression': 'gzip' is not one of zstd, lz4, none"),
    ("output under a file", lambda d: ["-p", f"output_path:={_write(d / 'a_file', 'x')}/run.mcap"],
     r"parameter 'output_path': .*a_file/run\.mcap: folder .*a_file: (is a file|cannot write there)"),
]


def _only_line(out: str) -> str:
    lines = [line for line in out.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in out, out
    return lines[0]


@pytest.mark.parametrize("case, extra, expected", RECORDER_REFUSALS, ids=[c[0] for c in RECORDER_REFUSALS])
def test_recorder_refuses_bad_input_in_one_line(case, extra, expected, tmp_path: Path, start_process) -> None:
    bag = tmp_path / "never.mcap"
    argv = ["ros2", "run", "suspension_control", "recorder", "--ros-args", "-p", f"output_path:={bag}",
            "-p", f"topics:={list(TOPICS)}", *extra(tmp_path)]
    proc = start_process(argv, name="recorder")
    assert proc.wait(timeout=60) == 2, proc.output()
    line = _only_line(proc.output())
    assert line.startswith("recorder: error: ") and re.search(expected, line), line
    assert not bag.exists()


def test_recorder_refuses_a_read_only_folder(tmp_path: Path, start_process) -> None:
    with small_tmpfs(tmp_path / "ro", 64 * 1024, read_only=True) as folder:
        proc = start_process(recorder_cmd(folder / "run.mcap"), name="recorder")
        assert proc.wait(timeout=60) == 2, proc.output()
        line = _only_line(proc.output())
        assert line.startswith(f"recorder: error: refusing to start: parameter 'output_path': {folder / 'run.mcap'}: "
                               f"folder {folder}: ")
        assert line.endswith("Read-only file system"), line


REPLAY_REFUSALS = [
    ("malformed params file", lambda d, bag: [str(bag), "--ros-args", "--params-file",
                                              str(_write(d / "bad.yaml", "replay:\n  ros__parameters: [1,\n"))],
     r"replay: error: params file .*bad\.yaml: malformed YAML"),
    ("unknown parameter", lambda d, bag: [str(bag), "--ros-args", "-p", "bogus:=1"],
     r"replay: error: refusing to start: unknown parameter 'bogus' for replay"),
    ("bad value", lambda d, bag: [str(bag), "--rate", "0"], r"replay: error: .*rate out of range"),
    ("missing bag", lambda d, bag: [str(d / "missing.mcap")],
     r"replay: error: refusing to start: bag .*missing\.mcap: No such file"),
    ("device", lambda d, bag: ["/dev/zero"], r"replay: error: refusing to start: bag /dev/zero: not a regular file"),
    ("not a bag", lambda d, bag: [str(_write(d / "text.mcap", "hello"))],
     r"replay: error: .*text\.mcap: not an MCAP file"),
]


@pytest.mark.parametrize("case, argv, expected", REPLAY_REFUSALS, ids=[c[0] for c in REPLAY_REFUSALS])
def test_replay_refuses_bad_input_in_one_line(case, argv, expected, tmp_path: Path, start_process) -> None:
    from suspension_control.recording import BagWriter

    bag = tmp_path / "good.mcap"
    BagWriter(bag).close()
    proc = start_process(["ros2", "run", "suspension_control", "replay", *argv(tmp_path, bag)], name="replay")
    assert proc.wait(timeout=60) == 2, proc.output()
    assert re.search(expected, _only_line(proc.output()))
