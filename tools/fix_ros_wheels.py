"""Repair the ROS 2 Jazzy PyPI wheels for building against them with CMake.

The wheels were built under /opt/python/cp311-cp311, and their exported CMake targets
(share/*/cmake/*Export.cmake) name that interpreter's include and site-packages
directories. CMake refuses imported targets with non-existent include paths, so the
paths are rewritten to this interpreter. Idempotent.
"""
from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

BUILD_PREFIX = "/opt/python/cp311-cp311"


def main(venv: str) -> int:
    venv_path = Path(venv)
    site_packages = Path(sysconfig.get_paths()["purelib"])
    replacements = [
        (f"{BUILD_PREFIX}/lib/python3.11/site-packages", str(site_packages)),
        (BUILD_PREFIX, sys.base_prefix),
    ]
    changed = 0
    for path in (venv_path / "share").rglob("*.cmake"):
        text = path.read_text(encoding="utf-8", errors="surrogateescape")
        if BUILD_PREFIX not in text:
            continue
        for old, new in replacements:
            text = text.replace(old, new)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(text, encoding="utf-8", errors="surrogateescape")
        tmp.replace(path)
        changed += 1
    print(f"[setup] rewrote {BUILD_PREFIX} in {changed} CMake file(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else sys.prefix))
