"""`make setup` names what is missing on a machine that lacks a prerequisite.

Runs tools/setup.sh with a PATH from which the prerequisite has been removed (a folder of
links to every other program), so nothing is installed or changed.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _path_without(tmp_path: Path, names: set[str], prefixes: tuple[str, ...] = ()) -> Path:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for directory in ("/usr/local/bin", "/usr/bin", "/bin"):
        if not os.path.isdir(directory):
            continue
        for entry in os.listdir(directory):
            if entry in names or entry.startswith(prefixes) or (bin_dir / entry).exists():
                continue
            (bin_dir / entry).symlink_to(os.path.join(directory, entry))
    return bin_dir


def _run_setup(tmp_path: Path, bin_dir: Path, **extra: str) -> subprocess.CompletedProcess:
    env = {"PATH": str(bin_dir), "HOME": str(tmp_path), "SUSPENSION_VENV": str(tmp_path / "venv"), **extra}
    return subprocess.run(["bash", str(REPO / "tools" / "setup.sh")], capture_output=True, text=True,
                          env=env, timeout=60)


def test_missing_cmake_is_named(tmp_path: Path) -> None:
    python = shutil.which("python3.11") or shutil.which("python3")
    bin_dir = _path_without(tmp_path, {"cmake"})
    out = _run_setup(tmp_path, bin_dir, PYTHON=str(python))
    assert out.returncode != 0
    assert "missing build tools: cmake" in out.stderr
    assert "apt-get install cmake" in out.stderr
    assert not (tmp_path / "venv").exists()  # nothing was created


def test_wrong_python_version_is_named(tmp_path: Path) -> None:
    bin_dir = _path_without(tmp_path, set(), prefixes=("python",))
    fake = bin_dir / "python3"
    fake.write_text("#!/bin/sh\necho 3.9\n")
    fake.chmod(0o755)
    out = _run_setup(tmp_path, bin_dir)
    assert out.returncode != 0
    assert "Python 3.11 is required" in out.stderr
    assert 'FAILED at step "check prerequisites"' in out.stderr
    assert not (tmp_path / "venv").exists()
