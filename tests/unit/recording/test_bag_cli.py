"""``bag info`` and ``bag recover``: what they print, their exit codes, and what they never do
(overwrite the input, leave a half-written output)."""
from __future__ import annotations

import os
import re
import resource
import subprocess
import warnings
from pathlib import Path

import pytest
from mcap.reader import make_reader

from suspension_control.cli.bag import main
from suspension_control.recording import BagDamagedWarning, read_bag

from recording_helpers import COMMAND, MEASUREMENT, STATUS, write_test_bag


@pytest.fixture
def cut_bag(tmp_path: Path) -> tuple[Path, Path]:
    """A whole bag of many chunks and a copy cut in the middle of its 8th chunk (a killed recorder)."""
    whole = tmp_path / "whole.mcap"
    write_test_bag(whole, count=3000, chunk_size_bytes=16 * 1024)
    with open(whole, "rb") as handle:
        chunk = make_reader(handle).get_summary().chunk_indexes[7]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole.read_bytes()[:chunk.chunk_start_offset + chunk.chunk_length // 2])
    return whole, cut


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_info_of_a_complete_bag(capsys, small_bag) -> None:
    path, written = small_bag
    code, out, err = run(capsys, "info", str(path))
    assert code == 0 and not err
    assert "Summary:           complete" in out
    assert re.search(r"^Messages:          1005$", out, re.M)
    first, last = written[0][2], written[-1][2]
    span = last - first
    assert f"Duration:          {span // 10**9}.{span % 10**9:09d}s" in out
    assert f"({first // 10**9}.{first % 10**9:09d})" in out and f"({last // 10**9}.{last % 10**9:09d})" in out
    assert re.search(r"^Compression:       zstd \(1 chunks\)$", out, re.M)
    for (name, type_name), count in ((MEASUREMENT, 500), (COMMAND, 500), (STATUS, 5)):
        assert re.search(rf"Topic: {re.escape(name)} \| Type: {re.escape(type_name)} \| Count: {count} \| "
                         r"Serialization Format: cdr$", out, re.M), out


def test_info_of_a_cut_bag_says_the_summary_is_missing(capsys, cut_bag) -> None:
    _, cut = cut_bag
    code, out, err = run(capsys, "info", str(cut))
    assert code == 1 and not err
    assert "Summary:           missing" in out and "bag recover" in out
    assert "Problem:           no footer" in out and "incomplete chunk" in out
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagDamagedWarning)
        assert re.search(rf"^Messages:          {len(read_bag(cut).messages)}$", out, re.M)
    assert re.search(r"^Compression:       zstd \(7 chunks\)$", out, re.M)


@pytest.mark.parametrize("content, problem", [(None, "No such file or directory"), (b"", "file is empty"),
                                              (b"not a bag at all", "not an MCAP file")])
def test_info_refuses_what_is_not_a_bag(capsys, tmp_path: Path, content, problem) -> None:
    path = tmp_path / "x.mcap"
    if content is not None:
        path.write_bytes(content)
    code, out, err = run(capsys, "info", str(path))
    assert code == 2 and not out
    assert err.count("\n") == 1 and err.startswith("bag: error: ") and str(path) in err and problem in err


def test_info_refuses_a_device_without_reading_it(capsys) -> None:
    code, _, err = run(capsys, "info", "/dev/zero")
    assert code == 2 and err == "bag: error: bag /dev/zero: not a regular file\n"


def test_recover_writes_a_complete_bag_and_leaves_the_input_alone(capsys, cut_bag) -> None:
    from rosbags.highlevel import AnyReader

    whole, cut = cut_bag
    before = cut.read_bytes()
    out_path = cut.parent / "out" / "recovered.mcap"  # its folder is created
    code, out, err = run(capsys, "recover", str(cut), str(out_path))
    assert code == 0 and not err
    assert cut.read_bytes() == before
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagDamagedWarning)
        readable = read_bag(cut).messages
    assert f"recovered {len(readable)} messages on 3 topics into {out_path}" in out and "damaged" in out
    recovered = read_bag(out_path, strict=True)
    assert [m.data for m in recovered.messages] == [m.data for m in readable]
    assert [m.data for m in readable] == [m.data for m in read_bag(whole).messages[:len(readable)]]
    with AnyReader([out_path]) as reader:
        assert sum(c.msgcount for c in reader.connections) == len(readable)
    assert sorted(p.name for p in out_path.parent.iterdir()) == ["recovered.mcap"]  # no temporary left


def test_recover_refuses_to_overwrite(capsys, cut_bag) -> None:
    whole, cut = cut_bag
    before = whole.read_bytes()
    code, out, err = run(capsys, "recover", str(cut), str(whole))
    assert code == 2 and not out and err == f"bag: error: output {whole}: file exists (pass --overwrite to replace it)\n"
    assert whole.read_bytes() == before
    for same in (str(cut), str(cut.parent / "." / cut.name)):  # the input itself, under any name
        cut_before = cut.read_bytes()
        code, _, err = run(capsys, "recover", str(cut), same, "--overwrite")
        assert code == 2 and "is the file being recovered" in err and cut.read_bytes() == cut_before
    code, _, _ = run(capsys, "recover", str(cut), str(whole), "--overwrite")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagDamagedWarning)
        assert code == 0 and len(read_bag(whole, strict=True).messages) == len(read_bag(cut).messages)


def test_recover_checks_the_output_folder_first(capsys, cut_bag) -> None:
    _, cut = cut_bag
    blocker = cut.parent / "a_file"
    blocker.write_text("x")
    code, out, err = run(capsys, "recover", str(cut), str(blocker / "out.mcap"))
    assert code == 2 and not out and err.startswith(f"bag: error: output {blocker / 'out.mcap'}: folder {blocker}")


def test_recover_on_a_full_disk_leaves_no_output(tmp_path: Path, cut_bag) -> None:
    """A real `ros2 run ... bag recover` under a file size limit below the output's size."""
    _, cut = cut_bag
    target = tmp_path / "full" / "recovered.mcap"
    target.parent.mkdir()

    def set_limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (cut.stat().st_size // 3, resource.RLIM_INFINITY))

    proc = subprocess.run(["ros2", "run", "suspension_control", "bag", "recover", str(cut), str(target)],
                          preexec_fn=set_limit, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"bag: error: output {target}: not written: ")
    assert "file size limit reached (File too large)" in proc.stderr
    assert list(target.parent.iterdir()) == []


def test_bag_is_a_command(small_bag) -> None:
    path, _ = small_bag
    proc = subprocess.run(["ros2", "run", "suspension_control", "bag", "info", str(path)],
                          capture_output=True, text=True, timeout=120, env=dict(os.environ))
    assert proc.returncode == 0 and "Summary:           complete" in proc.stdout, proc.stderr
    proc = subprocess.run(["ros2", "run", "suspension_control", "bag"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "info,recover" in proc.stderr
