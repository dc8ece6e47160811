"""The command-line contract of the offline tools (analyze, synthesize, criterion), run as a
user runs them: `ros2 run suspension_control <tool> ...` in a subprocess.

Bad input (a missing or unreadable input, a bad design file, an output that cannot be
written) is one line naming the file or folder and the problem, exit 2, found before the
expensive work; an incomplete run makes analyze exit 1 naming the bag; nothing is ever
left half written. The tests run as root, for whom a read-only permission bit stops no
write: an unwritable output is a path under a file, or a read-only tmpfs mount.
"""
from __future__ import annotations

import csv
import subprocess
from pathlib import Path
from typing import Iterator

import pytest

from suspension_control.analysis.synthetic import simulate_step, write_synthetic_bag
from suspension_control.recording import BagWriter, MessageDecoder, read_bag
from suspension_core.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
DESIGN = REPO / "config" / "design" / "lti_comfort.yaml"


def run_tool(tool: str, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", "run", "suspension_control", tool, *map(str, args)], capture_output=True,
                          text=True, timeout=240, cwd=cwd or REPO)


def assert_refusal(out: subprocess.CompletedProcess, tool: str, *words: str, code: int = EXIT_USAGE) -> None:
    """Exit ``code``, one line ``<tool>: error: ...`` holding every word, no traceback."""
    assert out.returncode == code, out.stdout[-2000:] + out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{tool}: error: "), out.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])


@pytest.fixture
def read_only_folder(tmp_path: Path) -> Iterator[Path]:
    """An empty folder on a read-only tmpfs (needs root and mount; skipped otherwise)."""
    folder = tmp_path / "read_only"
    folder.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a read-only tmpfs here: {mounted.stderr.strip() or mounted.returncode}")
    try:
        try:
            (folder / "probe").write_text("x")
            pytest.skip("the read-only mount accepts writes")
        except OSError:
            pass
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], capture_output=True)


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A complete synthetic lockstep run, and the same with samples 100..109 lost."""
    folder = tmp_path_factory.mktemp("bags")
    complete = folder / "complete.mcap"
    write_synthetic_bag(complete, simulate_step(duration_s=1.0, step_time_s=0.5))
    lossy = folder / "lossy.mcap"
    bag = read_bag(complete)
    decoder = MessageDecoder(bag.topics.values())
    with BagWriter(lossy) as out:
        for topic in bag.topics.values():
            out.add_topic(topic.name, topic.type_name, topic.offered_qos)
        for message in bag.messages:
            if message.topic == "/suspension/measurement" and 100 <= decoder.decode(message).sequence < 110:
                continue
            out.write(message.topic, message.data, message.log_time_ns)
    return {"complete": complete, "lossy": lossy}


def leftovers(folder: Path) -> list[str]:
    """Temporary files a write left behind (none, ever)."""
    return sorted(p.name for p in folder.rglob("*") if p.name.endswith(".tmp") or p.name.startswith(".write-check"))


# -- analyze ----------------------------------------------------------------------------
def test_analyze_complete_and_incomplete_runs(bags, tmp_path: Path) -> None:
    out = run_tool("analyze", bags["complete"], "--output", tmp_path / "ok", "--no-figures")
    assert out.returncode == EXIT_OK, out.stderr
    assert "run integrity:" in out.stdout and "complete" in out.stdout and not out.stderr.strip()
    out = run_tool("analyze", bags["complete"], bags["lossy"], "--labels", "good", "lost", "--output",
                   tmp_path / "mixed")
    assert_refusal(out, "analyze", str(bags["lossy"]), "incomplete run (lost)", "10 samples missing in 1 gap",
                   "sequence 100-109", code=EXIT_FAILURE)
    rows = {r["label"]: r for r in csv.DictReader((tmp_path / "mixed" / "integrity.csv").open())}
    assert rows["good"]["complete"] == "True" and rows["lost"]["missing"] == "10"
    assert (tmp_path / "mixed" / "report.md").exists() and (tmp_path / "mixed" / "time_series.png").exists()
    assert leftovers(tmp_path) == []
    out = run_tool("analyze", bags["lossy"], "--allow-incomplete", "--output", tmp_path / "allowed", "--no-figures")
    assert out.returncode == EXIT_OK and f"analyze: warning: {bags['lossy']}: incomplete run" in out.stderr


def test_analyze_refuses_bad_input_before_reading_any_bag(bags, tmp_path: Path) -> None:
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("not a bag")
    empty = tmp_path / "empty.mcap"
    empty.touch()
    cases = [
        ((tmp_path / "missing.mcap",), ("bag", "missing.mcap", "No such file or directory")),
        ((not_mcap,), ("bag", str(not_mcap), "not an MCAP file")),
        ((empty,), ("bag", str(empty), "file is empty")),
        ((tmp_path,), ("bag", str(tmp_path), "is a folder")),
        (("/dev/zero",), ("bag /dev/zero", "not a regular file")),
    ]
    for args, words in cases:
        out_dir = tmp_path / "report"
        assert_refusal(run_tool("analyze", bags["complete"], *args, "--output", out_dir), "analyze", *words)
        assert not out_dir.exists()                      # nothing done, not even the folder
    assert_refusal(run_tool("analyze", bags["complete"], "--labels", "a", "b"), "analyze", "--labels")
    assert_refusal(run_tool("analyze", bags["complete"], "--expect-duration", "-1"), "analyze", "--expect-duration")
    out = run_tool("analyze", bags["complete"], "--bogus")
    assert out.returncode == EXIT_USAGE and "unrecognized arguments: --bogus" in out.stderr


def test_analyze_refuses_an_unwritable_output_folder(bags, tmp_path: Path, read_only_folder: Path) -> None:
    a_file = tmp_path / "afile"
    a_file.write_text("a file, not a folder")
    assert_refusal(run_tool("analyze", bags["complete"], "--output", a_file / "out"), "analyze",
                   f"output folder {a_file / 'out'}", "is under", "a file")
    assert_refusal(run_tool("analyze", bags["complete"], "--output", read_only_folder / "out"), "analyze",
                   f"output folder {read_only_folder / 'out'}", "Read-only file system")
    assert_refusal(run_tool("analyze", bags["complete"], "--output", read_only_folder), "analyze",
                   f"output folder {read_only_folder}", "Read-only file system")


# -- synthesize -------------------------------------------------------------------------
def test_synthesize_refuses_bad_input_before_the_solve(tmp_path: Path, read_only_folder: Path) -> None:
    malformed = tmp_path / "malformed.yaml"
    malformed.write_text("design: [\n")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\x00\xff\xfe\x80")
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text(DESIGN.read_text().replace("rho1: 0.2", "rho1: -0.2").replace(
        "../vehicle/", f"{REPO / 'config' / 'vehicle'}/"))
    a_file = tmp_path / "afile"
    a_file.write_text("a file")
    cases = [
        ((tmp_path / "missing.yaml", "--output", tmp_path / "k.yaml"), ("missing.yaml", "No such file")),
        ((malformed, "--output", tmp_path / "k.yaml"), (str(malformed), "malformed YAML")),
        ((binary, "--output", tmp_path / "k.yaml"), (str(binary), "not UTF-8")),
        ((wrong, "--output", tmp_path / "k.yaml"), (str(wrong), "design.rho.rho1")),
        ((tmp_path, "--output", tmp_path / "k.yaml"), (str(tmp_path),)),
        ((DESIGN, "--output", a_file / "k.yaml"), (f"controller file {a_file / 'k.yaml'}", "a file, not a folder")),
        ((DESIGN, "--output", tmp_path), (f"controller file {tmp_path}", "is a folder")),
        ((DESIGN, "--output", read_only_folder / "k.yaml"), (f"controller file {read_only_folder / 'k.yaml'}",
                                                             "Read-only file system")),
    ]
    for args, words in cases:
        out = run_tool("synthesize", *args)
        assert_refusal(out, "synthesize", *words)
        assert "gamma" not in out.stdout               # refused before the solve, not after it
    assert not (tmp_path / "k.yaml").exists() and leftovers(tmp_path) == []
    out = run_tool("synthesize", DESIGN, "--bogus")
    assert out.returncode == EXIT_USAGE and "unrecognized arguments: --bogus" in out.stderr


def test_synthesize_writes_the_file_whole_and_nothing_else(tmp_path: Path) -> None:
    target = tmp_path / "controllers" / "k.yaml"
    out = run_tool("synthesize", DESIGN, "--output", target)
    assert out.returncode == EXIT_OK, out.stderr
    assert f"written {target}" in out.stdout
    assert sorted(p.name for p in target.parent.iterdir()) == ["k.yaml"]   # no temporary left beside it
    from suspension_core.controller_file import load_vertex_controllers
    assert load_vertex_controllers(target).vertices


# -- criterion --------------------------------------------------------------------------
def test_criterion_refuses_bad_input_before_the_study(tmp_path: Path, read_only_folder: Path) -> None:
    a_file = tmp_path / "afile"
    a_file.write_text("a file")
    base = ("--design", DESIGN, "--points", "2", "--quiet")
    cases = [
        (("--design", tmp_path / "missing.yaml", "--output", tmp_path / "o"), ("missing.yaml", "No such file")),
        ((*base, "--output", a_file / "o"), (f"output folder {a_file / 'o'}", "a file")),
        ((*base, "--output", read_only_folder / "o"), (f"output folder {read_only_folder / 'o'}", "Read-only")),
        ((*base, "--output", tmp_path / "o", "--lpv", tmp_path / "missing_lpv.yaml"), ("missing_lpv.yaml",)),
        ((*base, "--output", tmp_path / "o", "--skyhook", "--skyhook-output", read_only_folder / "s.yaml"),
         ("--skyhook-output", "Read-only")),
        ((*base, "--output", tmp_path / "o", "--skyhook-output", tmp_path / "s.yaml"), ("--skyhook-output",)),
        (("--design", DESIGN, "--points", "1", "--output", tmp_path / "o"), ("--points",)),
        ((*base, "--output", tmp_path / "o", "--range", "0.5", "0.1"), ("--range",)),
        ((*base, "--output", tmp_path / "o", "--workers", "0"), ("--workers",)),
        ((*base, "--output", tmp_path / "o", "--gamma-relaxation", "nan"), ("--gamma-relaxation",)),
    ]
    for args, words in cases:
        out = run_tool("criterion", *args)
        assert_refusal(out, "criterion", *words)
        assert "grid" not in out.stdout
    assert not (tmp_path / "o" / "lti_grid.csv").exists() and leftovers(tmp_path) == []
    out = run_tool("criterion", *base, "--output", tmp_path / "o", "--bogus")
    assert out.returncode == EXIT_USAGE and "unrecognized arguments: --bogus" in out.stderr


def test_a_full_disk_mid_report_is_exit_1_and_no_half_file(bags, tmp_path: Path) -> None:
    """The output folder passes the check but fills up while the figures are written (a small
    tmpfs): exit 1, one line naming the folder, no temporary left and every file there whole."""
    small = tmp_path / "small"
    small.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=96k", "tmpfs", str(small)], capture_output=True,
                             text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {mounted.stderr.strip() or mounted.returncode}")
    try:
        out = run_tool("analyze", bags["complete"], "--output", small)
        assert_refusal(out, "analyze", f"output folder {small}: cannot write ", ".png: No space left on device",
                       code=EXIT_FAILURE)
        assert leftovers(small) == []
        for png in small.glob("*.png"):                 # any figure there is complete
            assert png.read_bytes()[-8:] == b"IEND\xaeB`\x82", png.name
        assert not (small / "report.md").exists()
        for png in small.glob("*.png"):
            png.unlink()
        out = run_tool("criterion", "--design", DESIGN, "--points", "2", "--quiet", "--output", small / "study")
        assert_refusal(out, "criterion", f"output folder {small / 'study'}: cannot write ", "No space left on device",
                       code=EXIT_FAILURE)
        assert leftovers(small) == [] and not (small / "study" / "optima.yaml").exists()
    finally:
        subprocess.run(["umount", str(small)], capture_output=True)
