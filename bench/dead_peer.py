#!/usr/bin/env python3
"""Dead peer: how long the controller's 1 kHz loop stalls when its plant dies mid-run.

    source ros2_ws/env.sh
    python bench/dead_peer.py               # both transport sets, one kill each
    python bench/dead_peer.py --trials 3

The 2-DOF plant node and the controller node (LPV), both in real time, run as processes in a
domain of their own. Once the loop runs, the plant is stopped by gdb right after it has taken
the lock of one of its own Fast DDS shared-memory ports (the ports its peers write into) and
SIGKILLed there: the worst moment for a peer to die. Without a shared-memory port (or without
gdb) it is stopped at an arbitrary point (SIGSTOP) and SIGKILLed 1.5 s later. Printed per transport set: the longest
controller loop period (ControllerStatus period_max_s) and the missed periods, from the
moment the plant froze to 5 s after the kill, beside the longest period in the 3 s before.

Transport sets:
- shm+udp: what rmw_fastrtps builds for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST without a
  profile (shared memory and UDP), the project's set before config/dds/loopback.xml.
- loopback: config/dds/loopback.xml (UDP on 127.0.0.1 only), what ros2_ws/env.sh sets.

The stall is the lock timeout Fast DDS 2.14 compiles into its shared-memory transport (1 s,
BOOST_INTERPROCESS_TIMEOUT_WHEN_LOCKING_DURATION_MS), paid by every publish into the dead
peer's port until the port is dropped; no profile setting changes it (docs/install.md).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from suspension_control.experiment import claim_domain_id

ROOT = Path(__file__).resolve().parents[1]
MIDDLEWARE_PREFIXES = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "FASTRTPS_", "FASTDDS_")


def transport_env(name: str, domain_id: int) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(MIDDLEWARE_PREFIXES)}
    env["ROS_DOMAIN_ID"] = str(domain_id)
    if name == "shm+udp":
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    else:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(ROOT / "config/dds/loopback.xml")
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    return env


def own_port_ranges(pid: int) -> list[tuple[int, int]]:
    """Address ranges of the shared-memory data ports the process reads (it holds their _el lock).

    Ports below 7400 (Fast DDS's port base) are the unique-flow ports of rmw's graph reader,
    into which the peers write rarely; the data ports are above.
    """
    held = {int(f.split()[5].split(":")[2]) for f in open("/proc/locks") if f.split()[4] == str(pid)}
    own = set()
    for name in os.listdir("/dev/shm"):
        if name.startswith("fastrtps_port") and name.endswith("_el"):
            try:
                if os.stat(f"/dev/shm/{name}").st_ino in held:
                    own.add(name[:-3])
            except OSError:
                pass
    ranges = []
    for line in open(f"/proc/{pid}/maps"):
        m = re.match(r"([0-9a-f]+)-([0-9a-f]+) .* /dev/shm/(fastrtps_port\d+)$", line.strip())
        if m and m.group(3) in own and int(m.group(3)[len("fastrtps_port"):]) >= 7400:
            ranges.append((int(m.group(1), 16), int(m.group(2), 16)))
    return ranges


def freeze_and_kill(pid: int) -> str:
    """Stop ``pid`` right after it locked one of its own shared-memory ports, then SIGKILL it."""
    ranges = own_port_ranges(pid)
    if not ranges or shutil.which("gdb") is None:
        os.kill(pid, signal.SIGSTOP)
        time.sleep(1.5)  # frozen about as long as under gdb
        os.kill(pid, signal.SIGKILL)
        return ("no shared-memory port" if not ranges else "gdb not found") + \
            ": stopped at an arbitrary point, killed 1.5 s later"
    # The mutex is the lock call's first argument ($rdi on x86-64); stop when it lies in an own port.
    cond = " || ".join(f"($rdi >= {lo} && $rdi < {hi})" for lo, hi in ranges)
    script = "\n".join(["set pagination off", "set confirm off"]
                       + [f"break {fn} if {cond}" for fn in ("pthread_mutex_timedlock", "pthread_mutex_lock")]
                       + ["continue", "delete", "set scheduler-locking on", "finish",
                          f"shell kill -9 {pid}", "quit"])
    with tempfile.NamedTemporaryFile("w", suffix=".gdb") as commands:
        commands.write(script + "\n")
        commands.flush()
        try:
            out = subprocess.run(["gdb", "-q", "-batch", "-x", commands.name, "-p", str(pid)],
                                 capture_output=True, text=True, timeout=60)
            held = "Value returned is $1 = 0" in out.stdout  # the lock call returned: taken
        except subprocess.TimeoutExpired:
            held = False
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    return "killed holding its shared-memory port lock" if held else "killed (the port lock was not caught)"


def trial(name: str) -> str:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from suspension_msgs.msg import ControllerStatus

    env = transport_env(name, claim_domain_id())
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    plant = subprocess.Popen(["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args", "--params-file",
                              str(ROOT / "config/nodes/plant/plant_two_dof_realtime.yaml"), "-p", "duration_s:=600.0"],
                             env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    controller = subprocess.Popen(["ros2", "run", "suspension_control", "controller_node", "--ros-args",
                                   "--params-file", str(ROOT / "config/nodes/controller/lpv.yaml"), "-p", "mode:=realtime"],
                                  env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True)
    statuses: list[tuple[float, float, int, int]] = []  # received at, period_max_s, missed_periods, updates
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("dead_peer_probe", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    node.create_subscription(ControllerStatus, "/suspension/controller_status",
                             lambda m: statuses.append((time.monotonic(), m.period_max_s, m.missed_periods,
                                                        m.updates)),
                             QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
    try:
        deadline = time.monotonic() + 120.0
        while not statuses or statuses[-1][3] < 3000:  # 3 s of the loop with the plant
            if time.monotonic() > deadline:
                return f"  {name:9s} the loop never ran with the plant"
            executor.spin_once(timeout_sec=0.05)
        t_freeze = time.monotonic()
        note = freeze_and_kill(plant.pid)
        t_kill = time.monotonic()
        plant.wait()
        while time.monotonic() < t_kill + 5.0:
            executor.spin_once(timeout_sec=0.05)
        before = [s for s in statuses if t_freeze - 3.0 <= s[0] < t_freeze]
        after = [s for s in statuses if s[0] >= t_freeze]
        if not before or not after:
            return f"  {name:9s} no status around the kill ({len(before)} before, {len(after)} after)"
        return (f"  {name:9s} longest loop period {max(s[1] for s in after) * 1e3:7.1f} ms from the freeze to 5 s "
                f"after the kill (3 s before: {max(s[1] for s in before) * 1e3:5.1f} ms); missed periods "
                f"+{after[-1][2] - before[-1][2]} (freeze to kill {t_kill - t_freeze:.1f} s; {note})")
    finally:
        for proc in (controller, plant):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=1, help="kills per transport set")
    parser.add_argument("--transports", default="shm+udp,loopback", help="comma-separated: shm+udp, loopback")
    args = parser.parse_args()
    print(f"== dead peer: plant SIGKILLed under a real-time controller loop ({os.cpu_count()} CPUs)")
    for k in range(args.trials):
        for name in args.transports.split(","):
            print(trial(name), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
