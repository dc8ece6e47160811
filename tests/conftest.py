"""Shared pytest fixtures.

Every test session gets its own ROS domain and localhost-only discovery, so that two
test runs on one machine (or another ROS program) never cross-talk. Child processes
started by the tests inherit it.
"""
from __future__ import annotations

import atexit
import os
import random
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest

from suspension_control.experiment import ManagedProcess

REPO_ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO_ROOT / "config"


_DOMAIN_LOCK = None  # held for the whole session: no other test session takes this domain


def _pick_domain_id() -> int:
    """A ROS domain no other test session on this machine holds (a lock file per domain).

    Domain ids 1..100 keep Fast DDS's port arithmetic in range; 0 (the default) is avoided.
    """
    global _DOMAIN_LOCK
    import fcntl

    ids = list(range(1, 101))
    random.Random(os.getpid() ^ time.time_ns()).shuffle(ids)
    for domain_id in ids:
        handle = open(f"/tmp/suspension-test-ros-domain-{domain_id}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _DOMAIN_LOCK = handle
        atexit.register(handle.close)
        return domain_id
    raise RuntimeError("all ROS domains 1..100 are held by other test sessions")


if "SUSPENSION_TEST_DOMAIN_ID" not in os.environ:
    os.environ["SUSPENSION_TEST_DOMAIN_ID"] = str(_pick_domain_id())
os.environ["ROS_DOMAIN_ID"] = os.environ["SUSPENSION_TEST_DOMAIN_ID"]
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)


@pytest.fixture(scope="session")
def config_dir() -> Path:
    """The repository's ``config/`` folder."""
    return CONFIG_DIR


@pytest.fixture
def rclpy_context() -> Iterator[object]:
    """An initialized rclpy Context of its own, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


@pytest.fixture
def start_process(tmp_path: Path) -> Iterator[Callable[..., ManagedProcess]]:
    """Start subprocesses (e.g. ``["ros2", "run", pkg, exe, ...]``); all are stopped at teardown.

    Each is a :class:`suspension_control.experiment.ManagedProcess` (output in a log file,
    ``wait``, ``stop`` like Ctrl-C), the same class the closed-loop runs use.
    """
    started: list[ManagedProcess] = []

    def _start(argv: list[str], name: str | None = None, env: dict[str, str] | None = None) -> ManagedProcess:
        label = name or Path(argv[3] if len(argv) > 3 and argv[:2] == ["ros2", "run"] else argv[0]).name
        proc = ManagedProcess(argv, tmp_path / f"{label}-{len(started)}.log", env=env, name=label)
        started.append(proc)
        return proc

    yield _start
    for proc in reversed(started):
        proc.stop()
