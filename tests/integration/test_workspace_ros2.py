"""Issue 2: the workspace, the `ros2 run` stand-in and the custom messages over Fast DDS.

A real node started through `ros2 run` (a subprocess) and a node in this process exchange
suspension_msgs over DDS, in this test session's own ROS domain.
"""
from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import time

import pytest

pytestmark = pytest.mark.ros


def _ros2(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *argv], capture_output=True, text=True, timeout=60)


def test_ros2_run_resolves_package_executables() -> None:
    out = _ros2("pkg", "executables", "quarter_car_sim")
    assert out.returncode == 0, out.stderr
    assert "quarter_car_sim plant_node" in out.stdout.splitlines()
    prefix = _ros2("pkg", "prefix", "suspension_control").stdout.strip()
    assert os.path.isfile(os.path.join(prefix, "lib", "suspension_control", "responder"))


def test_ros2_run_rejects_unknown_package() -> None:
    out = _ros2("run", "no_such_package", "node")
    assert out.returncode != 0
    assert "Package 'no_such_package' not found" in out.stderr


def test_ros2_run_rejects_unknown_executable() -> None:
    out = _ros2("run", "suspension_control", "no_such_exe")
    assert out.returncode != 0
    assert "No executable 'no_such_exe' found in package 'suspension_control'" in out.stderr
    assert "responder" in out.stderr  # lists what the package does have


def test_ros2_other_verbs_say_they_are_unavailable() -> None:
    out = _ros2("topic", "list")
    assert out.returncode != 0
    assert "not available in this install" in out.stderr and "recorder" in out.stderr


def test_ros2_run_passes_arguments_through(tmp_path) -> None:
    # --ros-args reach the node: an invalid parameter value is refused by the node itself.
    params = tmp_path / "bad.yaml"
    params.write_text("responder:\n  ros__parameters:\n    damping_n_s_m: -5.0\n")
    out = subprocess.run(["ros2", "run", "suspension_control", "responder", "--ros-args",
                          "--params-file", str(params)], capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert "damping_n_s_m" in out.stdout + out.stderr


def test_custom_messages_round_trip_between_processes(rclpy_context, start_process, tmp_path) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from suspension_msgs.msg import ForceCommand, PlantMeasurement

    params = tmp_path / "responder.yaml"
    params.write_text("responder:\n  ros__parameters:\n    damping_n_s_m: 1500.0\n")
    proc = start_process(["ros2", "run", "suspension_control", "responder",
                          "--ros-args", "--params-file", str(params)], name="responder")

    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)
    node = rclpy.create_node("probe", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    received: list[ForceCommand] = []
    sub = node.create_subscription(ForceCommand, "/suspension/force_command", received.append, qos)
    pub = node.create_publisher(PlantMeasurement, "/suspension/measurement", qos)

    # Discovery is awaited end to end. Matched here (both counts) is not yet matched in the
    # responder: its reader may not know this writer, nor its writer this reader, and a
    # volatile reader misses what was sent before. A probe answered proves all four ends
    # matched; probes carry sequences from PROBE up, apart from the 50 under test.
    probe_sequence = PROBE = 1_000_000
    deadline = time.monotonic() + 60.0
    while not any(c.measurement_sequence >= PROBE for c in received):
        assert proc.proc.poll() is None, proc.output()
        assert time.monotonic() < deadline, "the responder never answered a probe:\n" + proc.output()
        if pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1:
            probe = PlantMeasurement()
            probe.sequence = probe_sequence
            probe_sequence += 1
            pub.publish(probe)
        executor.spin_once(timeout_sec=0.1)
    probes_sent = probe_sequence - PROBE

    sent = []
    for k in range(50):
        msg = PlantMeasurement()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        msg.sequence = k
        msg.deflection_m = -0.001 * k
        msg.deflection_rate_m_s = 0.01 * (k - 25)
        msg.tire_force_n = 3457.0
        msg.wheel_in_contact = True
        sent.append(msg)
        pub.publish(msg)
        executor.spin_once(timeout_sec=0.001)
    answers = [c for c in received if c.measurement_sequence < PROBE]
    deadline = time.monotonic() + 60.0
    while len(answers) < len(sent):
        assert time.monotonic() < deadline, f"{len(answers)} of {len(sent)} answers:\n" + proc.output()
        executor.spin_once(timeout_sec=0.05)
        answers = [c for c in received if c.measurement_sequence < PROBE]
    probes_answered = len(received) - len(answers)
    received = answers

    assert [c.measurement_sequence for c in received] == list(range(50))
    for cmd, msg in zip(received, sent):
        assert cmd.header.stamp == msg.header.stamp
        assert cmd.force_n == pytest.approx(-1500.0 * msg.deflection_rate_m_s, abs=1e-9)
        assert math.isnan(cmd.rho) and not cmd.failsafe

    node.destroy_node()
    executor.shutdown()
    # Ctrl-C: the node exits cleanly, with no traceback.
    assert proc.stop(signal.SIGINT) == 0, proc.output()
    assert "Traceback" not in proc.output()
    # The responder counts the probes it took too: every answered one, at most every one sent.
    answered = int(re.search(r"answered (\d+) measurements", proc.output()).group(1))
    assert 50 + probes_answered <= answered <= 50 + probes_sent, proc.output()


def test_node_exits_cleanly_on_sigterm(rclpy_context, start_process) -> None:
    import rclpy

    proc = start_process(["ros2", "run", "suspension_control", "responder"], name="responder")
    # Up means on the graph (rclpy initialized, its signal handlers installed), however
    # long the start takes on a loaded machine.
    node = rclpy.create_node("sigterm_probe", context=rclpy_context)
    try:
        deadline = time.monotonic() + 60.0
        while node.count_publishers("/suspension/force_command") < 1:
            assert proc.proc.poll() is None, proc.output()
            assert time.monotonic() < deadline, "the responder never appeared on the graph:\n" + proc.output()
            time.sleep(0.05)
    finally:
        node.destroy_node()
    assert proc.stop(signal.SIGTERM) == 0, proc.output()
    assert "Traceback" not in proc.output()


def test_test_session_holds_its_ros_domain_exclusively() -> None:
    """Another run of the project on this machine (test session, demo) cannot take this session's ROS domain."""
    import sys

    domain = os.environ["ROS_DOMAIN_ID"]
    probe = ("import sys\nfrom suspension_control.experiment import RunError, claim_domain_id\n"
             "try:\n    claim_domain_id(int(sys.argv[1]))\nexcept RunError as exc:\n    print(exc)\n    sys.exit(3)\n")
    out = subprocess.run([sys.executable, "-c", probe, domain], capture_output=True, text=True, timeout=60)
    assert out.returncode == 3 and f"ROS domain {domain} is held" in out.stdout, out.stdout + out.stderr


def test_stand_in_defers_to_a_real_ros2cli(tmp_path) -> None:
    """With a real `ros2` on PATH the stand-in runs that one, with the same arguments."""
    real_bin = tmp_path / "real"
    real_bin.mkdir()
    fake = real_bin / "ros2"
    fake.write_text("#!/bin/sh\necho \"real ros2cli: $*\"\n")
    fake.chmod(0o755)
    stand_in = os.path.join(os.environ["SUSPENSION_ROOT"], "tools", "ros2cli", "ros2")
    env = dict(os.environ, PATH=f"{os.path.dirname(stand_in)}:{real_bin}:{os.environ['PATH']}")
    out = subprocess.run([stand_in, "topic", "list"], capture_output=True, text=True, env=env, timeout=30)
    assert out.returncode == 0 and out.stdout.strip() == "real ros2cli: topic list"


def test_env_sh_does_not_put_the_stand_in_before_a_real_ros2(tmp_path) -> None:
    real_bin = tmp_path / "real"
    real_bin.mkdir()
    (real_bin / "ros2").write_text("#!/bin/sh\necho real\n")
    (real_bin / "ros2").chmod(0o755)
    root = os.environ["SUSPENSION_ROOT"]
    script = f"export PATH={real_bin}:$PATH; source {root}/ros2_ws/env.sh; command -v ros2; echo $PATH"
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV",)}
    env["PATH"] = ":".join(p for p in env["PATH"].split(":") if not p.endswith("tools/ros2cli"))
    out = subprocess.run(["bash", "-c", script], capture_output=True, text=True, env=env, timeout=30)
    assert out.returncode == 0, out.stderr
    found, path = out.stdout.split()
    assert found == str(real_bin / "ros2")
    assert "tools/ros2cli" not in path  # the stand-in is not added at all
