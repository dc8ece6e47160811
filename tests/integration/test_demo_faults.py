"""The demo among other graphs: its own ROS domain, and a failure when a graph is not alone.

Real `ros2 run suspension_control demo` processes (each a plant, a controller and a
recorder over DDS, then `analyze`) on a short 2-DOF scenario.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from suspension_control.experiment import claim_domain_id

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCENARIO = """\
scenario:
  name: long_step
  duration_s: {duration}
  road: {{type: step, time_s: 0.5, height_m: -0.04}}
"""


def start_demo(start_process, tmp_path: Path, name: str, *args: str, duration: float = 20.0,
               env: dict[str, str] | None = None):
    scenario = tmp_path / f"{name}_scenario.yaml"
    scenario.write_text(SCENARIO.format(duration=duration))
    argv = ["ros2", "run", "suspension_control", "demo", "--only", "passive", "--plant", "two_dof",
            "--scenario", str(scenario), "--output", str(tmp_path / name), *args]
    return start_process(argv, name=name, env=env)


def wait_for_text(path: Path, text: str, proc, timeout_s: float = 120.0) -> None:
    """Wait until ``path`` contains ``text`` (the process must still be running)."""
    deadline = time.monotonic() + timeout_s
    while not (path.exists() and text in path.read_text(errors="replace")):
        assert proc.running() and time.monotonic() < deadline, proc.output()
        time.sleep(0.05)


def test_two_demos_on_one_domain_both_fail_and_say_why(start_process, tmp_path):
    # Both told to use the environment's domain (the user's explicit choice): their graphs meet.
    env = dict(os.environ, ROS_DOMAIN_ID=str(claim_domain_id()))
    first = start_demo(start_process, tmp_path, "first", "--domain-id", "env", env=env)
    wait_for_text(tmp_path / "first" / "logs" / "passive-plant.log", "running long_step", first)
    second = start_demo(start_process, tmp_path, "second", "--domain-id", "env", env=env)
    assert first.wait(timeout=180) == 1, first.output()
    assert second.wait(timeout=180) == 1, second.output()
    for demo in (first, second):
        output = demo.output()
        assert "[demo] FAILED" in output and "foreign publishers on this domain" in output, output
        assert "Traceback" not in output


def test_demos_claim_domains_of_their_own(start_process, tmp_path):
    # The default: each demo claims a free domain, so two at once do not meet.
    first = start_demo(start_process, tmp_path, "first", duration=3.0)
    second = start_demo(start_process, tmp_path, "second", duration=3.0)
    assert first.wait(timeout=240) == 0, first.output()
    assert second.wait(timeout=240) == 0, second.output()
    domains = [next(line for line in d.output().splitlines() if "ROS_DOMAIN_ID=" in line) for d in (first, second)]
    assert domains[0].split("ROS_DOMAIN_ID=")[1].split(",")[0] != domains[1].split("ROS_DOMAIN_ID=")[1].split(",")[0]


def test_a_demo_refuses_a_domain_another_run_holds(start_process, tmp_path):
    held = os.environ["ROS_DOMAIN_ID"]   # claimed by this test session (tests/conftest.py)
    demo = start_demo(start_process, tmp_path, "held", "--domain-id", held, duration=1.0)
    assert demo.wait(timeout=60) == 2
    assert demo.output().strip().endswith(f"demo: error: ROS domain {held} is held by another run of this "
                                          "project on this machine")
