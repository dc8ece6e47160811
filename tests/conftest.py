"""Shared pytest fixtures.

Every test session gets its own ROS domain and localhost-only discovery, so that two
test runs on one machine (or another ROS program) never cross-talk. Child processes
started by the tests inherit it.
"""
from __future__ import annotations

import os
import random
import signal
import subprocess
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest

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


class NodeProcess:
    """A node started as a subprocess (normally through ``ros2 run``), output to a log file."""

    def __init__(self, argv: list[str], log_path: Path, env: dict[str, str] | None = None) -> None:
        self.argv = argv
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=env, start_new_session=True)

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def wait(self, timeout: float) -> int:
        return self.proc.wait(timeout=timeout)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` (Ctrl-C by default), wait, then kill the process group if needed."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5.0)
        if not self._log.closed:
            self._log.close()
        return self.proc.returncode


@pytest.fixture
def start_process(tmp_path: Path) -> Iterator[Callable[..., NodeProcess]]:
    """Start subprocesses (e.g. ``["ros2", "run", pkg, exe, ...]``); all are stopped at teardown."""
    started: list[NodeProcess] = []

    def _start(argv: list[str], name: str | None = None, env: dict[str, str] | None = None) -> NodeProcess:
        label = name or Path(argv[3] if len(argv) > 3 and argv[:2] == ["ros2", "run"] else argv[0]).name
        proc = NodeProcess(argv, tmp_path / f"{label}-{len(started)}.log", env=env)
        started.append(proc)
        return proc

    yield _start
    for proc in reversed(started):
        proc.stop()
