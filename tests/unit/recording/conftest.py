"""Fixtures of the recording tests."""
from __future__ import annotations

from pathlib import Path

import pytest

from recording_helpers import write_test_bag


@pytest.fixture
def small_bag(tmp_path: Path) -> tuple[Path, list[tuple[str, bytes, int, int]]]:
    path = tmp_path / "small.mcap"
    return path, write_test_bag(path)
