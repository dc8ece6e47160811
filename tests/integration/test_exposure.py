"""Closed by default: the project's ROS graph binds the loopback interface only, and keeps no
lock shared with a peer (a dead peer cannot stall the controller's publish).

A real graph (plant node and controller node, real time, ``ros2 run``) is started with the
environment ``source ros2_ws/env.sh`` gives a fresh shell, and with the environment this test
session hands to its processes; once messages flow, every UDP and TCP socket of both
processes is looked up in /proc/net (socket inodes from /proc/<pid>/fd) and must be bound to
127.0.0.1 (or ::1). See docs/install.md, "Network exposure".
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from pathlib import Path
from typing import Callable

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
LOOPBACK = {"127.0.0.1", "::1", "::ffff:127.0.0.1"}
GRAPH_TIMEOUT_S = 120.0  # discovery and start-up on a loaded machine; the waits end as soon as the condition holds
MIDDLEWARE_PREFIXES = ("ROS_", "FASTRTPS_", "FASTDDS_", "RMW_")


def _address(hex_address: str, ipv6: bool) -> tuple[str, int]:
    """``0100007F:1C84`` (/proc/net/udp) -> ("127.0.0.1", 7300)."""
    host, port = hex_address.split(":")
    raw = bytes.fromhex(host)
    if ipv6:  # four 32-bit words, each in host (little-endian) order
        packed = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
        return socket.inet_ntop(socket.AF_INET6, packed), int(port, 16)
    return socket.inet_ntop(socket.AF_INET, raw[::-1]), int(port, 16)


def bound_sockets(pid: int) -> list[tuple[str, str, int]]:
    """Every UDP and TCP (v4 and v6) socket the process holds: (table, local address, local port)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:  # closed meanwhile
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[len("socket:["):-1]))
    found = []
    for table in ("udp", "udp6", "tcp", "tcp6"):
        with open(f"/proc/net/{table}") as rows:
            next(rows)  # header
            for row in rows:
                fields = row.split()
                if int(fields[9]) in inodes:
                    found.append((table, *_address(fields[1], table.endswith("6"))))
    return found


def shared_memory_ports(pid: int) -> list[str]:
    """Fast DDS shared-memory port segments the process has mapped (/dev/shm/fastrtps_port*)."""
    with open(f"/proc/{pid}/maps") as maps:
        return sorted({line.split()[-1] for line in maps if "/dev/shm/fastrtps_port" in line})


def environ(pid: int) -> list[bytes]:
    """The environment the process was started with."""
    with open(f"/proc/{pid}/environ", "rb") as handle:
        return handle.read().split(b"\0")


def env_sh_environment() -> dict[str, str]:
    """What ``source ros2_ws/env.sh`` gives a shell in which no ROS or Fast DDS variable is set."""
    clean = {k: v for k, v in os.environ.items() if not k.startswith(MIDDLEWARE_PREFIXES)}
    out = subprocess.run(["bash", "-c", 'source ros2_ws/env.sh >/dev/null && env -0'], cwd=REPO, env=clean,
                         capture_output=True, timeout=60)
    assert out.returncode == 0, out.stderr.decode(errors="replace")
    env = dict(item.split("=", 1) for item in out.stdout.decode().split("\0") if "=" in item)
    env["ROS_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"]  # this session's domain (conftest)
    return env


class Probe:
    """Counts the force commands and measurements on the graph (best effort: matches any writer)."""

    def __init__(self, context) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from suspension_msgs.msg import ForceCommand, PlantMeasurement

        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node = rclpy.create_node("exposure_probe", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.commands: list = []
        self.measurements = 0
        self.node.create_subscription(ForceCommand, "/suspension/force_command", self.commands.append, qos)
        self.node.create_subscription(PlantMeasurement, "/suspension/measurement", self._on_measurement, qos)

    def _on_measurement(self, _msg) -> None:
        self.measurements += 1

    def wait_for(self, condition: Callable[[], bool], what: str, processes) -> None:
        deadline = time.monotonic() + GRAPH_TIMEOUT_S
        while not condition():
            for proc in processes:
                assert proc.running(), f"{proc.name} exited:\n{proc.tail()}"
            assert time.monotonic() < deadline, f"never {what}:\n" + "\n".join(p.tail() for p in processes)
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def start_graph(start_process, env: dict[str, str] | None) -> list:
    """Plant node and controller node in real time, as a user starts them; returns both processes."""
    plant = start_process(["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args", "--params-file",
                           str(REPO / "config/nodes/plant/plant_two_dof_realtime.yaml"), "-p", "duration_s:=600.0"],
                          env=env)
    controller = start_process(["ros2", "run", "suspension_control", "controller_node", "--ros-args",
                                "--params-file", str(REPO / "config/nodes/controller/lpv.yaml"), "-p", "mode:=realtime"],
                               env=env)
    return [plant, controller]


def assert_loopback_only(processes) -> None:
    for proc in processes:
        sockets = bound_sockets(proc.proc.pid)
        assert any(table.startswith("udp") for table, _, _ in sockets), f"{proc.name}: no UDP socket found: {sockets}"
        exposed = [s for s in sockets if s[1] not in LOOPBACK]
        hint = ("; with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps adds its own UDP transport on every "
                "interface: leave the variable to ros2_ws/env.sh (SYSTEM_DEFAULT)"
                if b"ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in environ(proc.proc.pid) else "")
        assert not exposed, f"{proc.name} has sockets bound beyond the loopback interface: {exposed}{hint}"


def test_socket_lookup_sees_an_exposed_socket() -> None:
    """The check itself: a socket on every interface is reported as such, one on loopback as loopback."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as anywhere, \
            socket.socket(socket.AF_INET, socket.SOCK_STREAM) as local:
        anywhere.bind(("0.0.0.0", 0))
        local.bind(("127.0.0.1", 0))
        local.listen()  # a TCP socket only bound is in no /proc/net table (and reachable by nobody)
        mine = bound_sockets(os.getpid())
        assert ("udp", "0.0.0.0", anywhere.getsockname()[1]) in mine
        assert ("tcp", "127.0.0.1", local.getsockname()[1]) in mine


def test_env_sh_sets_the_loopback_profile() -> None:
    env = env_sh_environment()
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(REPO / "config/dds/loopback.xml")
    # LOCALHOST would make rmw_fastrtps add a UDP transport bound to every interface.
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"


def test_graph_started_from_env_sh_binds_loopback_only(rclpy_context, start_process) -> None:
    processes = start_graph(start_process, env_sh_environment())
    probe = Probe(rclpy_context)
    try:
        probe.wait_for(lambda: len(probe.commands) >= 200 and probe.measurements >= 200,
                       "saw commands and measurements flowing", processes)
        assert_loopback_only(processes)
    finally:
        probe.close()


def test_graph_started_by_this_test_session_binds_loopback_only(rclpy_context, start_process) -> None:
    """What `make test` hands to the processes it starts (env.sh, then tests/conftest.py)."""
    processes = start_graph(start_process, None)
    probe = Probe(rclpy_context)
    try:
        probe.wait_for(lambda: len(probe.commands) >= 200 and probe.measurements >= 200,
                       "saw commands and measurements flowing", processes)
        assert_loopback_only(processes)
    finally:
        probe.close()


def test_controller_goes_on_publishing_after_its_plant_is_killed(rclpy_context, start_process) -> None:
    """No shared-memory port between the processes: a peer killed while holding such a port's
    lock blocks every writer to it for 1 s per publish (Fast DDS 2.14); over UDP nothing is
    shared, and the controller keeps its loop (fail-safe force, the plant being gone)."""
    plant, controller = start_graph(start_process, env_sh_environment())
    probe = Probe(rclpy_context)
    try:
        probe.wait_for(lambda: len(probe.commands) >= 200 and probe.measurements >= 200,
                       "saw commands and measurements flowing", [plant, controller])
        for proc in (plant, controller):
            assert shared_memory_ports(proc.proc.pid) == [], f"{proc.name} maps a shared-memory port"
        os.killpg(plant.proc.pid, signal.SIGKILL)
        plant.wait(timeout=30)
        after = len(probe.commands)
        # 1,000 more commands: 1 s of the 1 kHz loop; a 1 s block per publish would take 1,000 s.
        probe.wait_for(lambda: len(probe.commands) >= after + 1000, "saw the controller go on", [controller])
        assert any(cmd.failsafe for cmd in probe.commands[after:]), "no fail-safe command without a plant"
    finally:
        probe.close()
