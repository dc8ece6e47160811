#!/usr/bin/env python3
"""Lockstep across processes: the plant and controller nodes against a bare ping-pong, same run.

    source ros2_ws/env.sh
    python bench/lockstep.py                       # everything (about 1.5 min)
    python bench/lockstep.py --only pingpong       # pingpong | nodes | controllers
    python bench/lockstep.py --steps 10000 --repeats 3

Figures printed:

- pingpong: round trips per second of a minimal rclpy ping-pong between two processes
  with the project's two sample types: the pinger publishes a PlantMeasurement and waits
  for the ForceCommand answering it in a private wait set (the plant node's,
  suspension_ros.waiting.SubscriptionWaiter), the responder answers from a subscription callback of the
  EventsExecutor (the executor the controller node runs), each with one reused message.
  That is the floor the nodes are compared with. Beside it, each lever measured on the
  same ping-pong: a fresh message per round trip, serialized (raw) take and publish on
  both sides (suspension_ros.wire), a /clock publication per round trip nobody
  subscribes to, one physics step (2-DOF, MuJoCo) per round trip, and the MuJoCo step
  with each process pinned to a CPU of its own. CPU per round trip of each process.
- nodes: the real plant node (2-DOF, MuJoCo) against the real controller node
  (config/nodes/controller/lpv.yaml, lockstep), two processes: steps per second, CPU
  per step of each process, and the ratio to the ping-pong floor measured just before
  (target: at least 0.8).
- controllers: the 2-DOF plant answered by 1, 2 and 4 controller nodes (the plant's
  ``command_publishers``; it steps on the first answer and counts the others as late):
  what one more subscriber of the measurements and one more answer per step cost.

CPU per step: user + system time of the process (all its threads, from /proc) over the
run, divided by the steps. Each run has a ROS domain of its own.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "ros2_ws" / "install"
TICKS_S = os.sysconf("SC_CLK_TCK")
MEASUREMENT_TOPIC, COMMAND_TOPIC = "/bench/measurement", "/bench/force_command"
TARGET_RATIO = 0.8


def cpu_s(pid: int) -> float:
    """User + system CPU time of a process so far (every thread) [s]; nan once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / TICKS_S


def _env(domain_id: int | None = None) -> dict[str, str]:
    from suspension_control.experiment import claim_domain_id

    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id if domain_id is not None else claim_domain_id())
    return env


def _stop(proc: subprocess.Popen) -> None:
    """Ctrl-C, then kill if it has not exited within 10 s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


class Watched:
    """A child process whose output lines are read in a thread; waits for a line to appear."""

    def __init__(self, argv: list[str], env: dict[str, str], cpu: int | None = None) -> None:
        if cpu is not None:
            argv = ["taskset", "-c", str(cpu)] + argv
        self.proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self.lines: list[str] = []
        self._cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self.lines.append("")   # end of output
            self._cond.notify_all()

    def wait_for(self, pattern: str, timeout_s: float = 120.0) -> str:
        """The first line matching ``pattern`` (RuntimeError with the output if it never comes)."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    if regex.search(line):
                        return line
                seen = len(self.lines)
                if (self.lines and self.lines[-1] == "" and self.proc.poll() is not None) or time.monotonic() > deadline:
                    raise RuntimeError(f"no line matching {pattern!r}; output:\n" + "\n".join(self.lines[-15:]))
                self._cond.wait(0.2)


# --- the ping-pong -------------------------------------------------------------------------

def serve_responder(raw: bool) -> None:
    """Answer each measurement from an EventsExecutor callback (run in its own process)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental.events_executor import EventsExecutor

    from suspension_msgs.msg import ForceCommand, PlantMeasurement
    from suspension_ros.qos import SAMPLE_QOS

    rclpy.init()
    node = rclpy.create_node("bench_lockstep_responder")
    pub = node.create_publisher(ForceCommand, COMMAND_TOPIC, SAMPLE_QOS)
    if raw:
        from suspension_ros.wire import ENCAPSULATION, Unpacker, message_struct

        unpack = Unpacker(PlantMeasurement)
        sec_i, ns_i, seq_i, rate_i = (unpack.items.index(n) for n in ("header.stamp.sec", "header.stamp.nanosec",
                                                                      "sequence", "deflection_rate_m_s"))
        pack = message_struct(ForceCommand, {"vertex_weights": 2})[0].pack

        def answer(data: bytes) -> None:
            v = unpack(data)
            pub.publish(pack(ENCAPSULATION, v[sec_i], v[ns_i], 1, b"", v[seq_i], -1500.0 * v[rate_i], 0, math.nan,
                             math.nan, 0.5, 2, 0.5, 0.5, False))
    else:
        cmd = ForceCommand()
        cmd.vertex_weights = [0.5, 0.5]
        cmd.rho = 0.5

        def answer(msg: PlantMeasurement) -> None:
            cmd.header.stamp = msg.header.stamp
            cmd.measurement_sequence = msg.sequence
            cmd.force_n = -1500.0 * msg.deflection_rate_m_s
            pub.publish(cmd)

    node.create_subscription(PlantMeasurement, MEASUREMENT_TOPIC, answer, SAMPLE_QOS, raw=raw)
    executor = EventsExecutor()
    executor.add_node(node)
    print("responder ready", flush=True)
    try:
        # spin_once in a loop: EventsExecutor.spin() stalled here with a publish in the callback.
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


def serve_pinger(steps: int, physics: str, raw: bool, fresh: bool, clock: bool) -> None:
    """Ping ``steps`` times through the plant node's SubscriptionWaiter; print the rate and CPU."""
    import rclpy
    from rclpy.signals import SignalHandlerGuardCondition
    from rosgraph_msgs.msg import Clock

    from quarter_car_sim.nodes.plant_graph import CLOCK_QOS
    from suspension_msgs.msg import ForceCommand, PlantMeasurement
    from suspension_ros.qos import SAMPLE_QOS
    from suspension_ros.waiting import SubscriptionWaiter

    rclpy.init()
    node = rclpy.create_node("bench_lockstep_pinger")
    pub = node.create_publisher(PlantMeasurement, MEASUREMENT_TOPIC, SAMPLE_QOS)
    clock_pub = node.create_publisher(Clock, "/bench/clock", CLOCK_QOS) if clock else None
    sub = node.create_subscription(ForceCommand, COMMAND_TOPIC, lambda _: None, SAMPLE_QOS, raw=raw)
    decode = []
    if raw:
        from quarter_car_sim.nodes.plant_graph import decode_command
        decode = [decode_command]
    waiter = SubscriptionWaiter(node, sub, SignalHandlerGuardCondition(node.context), *decode)
    step = None
    if physics != "none":
        from quarter_car_sim.plant import make_backend
        from quarter_car_sim.roads import StepRoad
        from suspension_core.vehicle import load_vehicle

        options = {"geometry_file": ROOT / "config/vehicle/mujoco_geometry.yaml"} if physics == "mujoco" else {}
        backend = make_backend(physics, load_vehicle(ROOT / "config/vehicle/renault_scenic.yaml"),
                               StepRoad(time_s=0.5, height_m=-0.04), **options)
        backend.reset()
        step = backend.step
    deadline = time.monotonic() + 60.0
    while (pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1) and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.3)
    msg = PlantMeasurement()
    msg.header.frame_id = "two_dof"
    clock_msg = Clock()
    if raw:  # (the message variants run on trees without suspension_ros.wire too)
        from suspension_ros.wire import ENCAPSULATION, message_struct

        pack = message_struct(PlantMeasurement, {"header.frame_id": 7})[0].pack
        pack_clock = message_struct(Clock)[0].pack
    wait, take = waiter.wait, waiter.take

    def round_trip(k: int) -> None:
        sec, nanosec = divmod(k * 1_000_000, 1_000_000_000)
        if clock_pub is not None:
            if raw:
                clock_pub.publish(pack_clock(ENCAPSULATION, sec, nanosec))
            else:
                clock_msg.clock.sec, clock_msg.clock.nanosec = sec, nanosec
                clock_pub.publish(clock_msg)
        if raw:
            pub.publish(pack(ENCAPSULATION, sec, nanosec, 8, b"two_dof", k, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 4000.0,
                             True, 0.0, 0.0, math.nan, -0.08, 0.08, 0))
        else:
            m = msg
            if fresh:
                m = PlantMeasurement()
                m.header.frame_id = "two_dof"
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
            m.sequence = k
            m.deflection_rate_m_s = 0.01
            pub.publish(m)
        while True:
            if not wait(1_000_000_000):
                if not rclpy.ok():
                    raise SystemExit(1)
                continue
            answer = take()
            if answer is not None and answer.measurement_sequence == k:
                break
        if step is not None:
            step(0.0)

    for k in range(300):  # warm-up
        round_trip(k)
    print("pinger start", flush=True)
    t0, c0 = time.monotonic(), time.process_time()
    for k in range(300, 300 + steps):
        round_trip(k)
    wall, cpu = time.monotonic() - t0, time.process_time() - c0
    print(f"pinger done rate={steps / wall:.1f} cpu_us={cpu / steps * 1e6:.1f}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def ping_pong(steps: int, physics: str = "none", raw: bool = False, fresh: bool = False, clock: bool = False,
              pin: bool = False) -> dict[str, float]:
    """One ping-pong run: round trips/s and CPU per round trip of the pinger and the responder."""
    env = _env()
    me = [sys.executable, __file__]
    responder = Watched(me + ["--serve", "responder"] + (["--raw"] if raw else []), env, 1 if pin else None)
    try:
        responder.wait_for("responder ready", 60)
        argv = me + ["--serve", "pinger", "--steps", str(steps), "--physics", physics]
        argv += [flag for flag, on in (("--raw", raw), ("--fresh", fresh), ("--clock", clock)) if on]
        pinger = Watched(argv, env, 0 if pin else None)
        try:
            pinger.wait_for("pinger start")
            r0 = cpu_s(responder.proc.pid)
            done = pinger.wait_for("pinger done")
            r1 = cpu_s(responder.proc.pid)
        finally:
            _stop(pinger.proc)
    finally:
        _stop(responder.proc)
    values = dict(re.findall(r"(\w+)=(\S+)", done))
    return {"rate": float(values["rate"]), "cpu_a_us": float(values["cpu_us"]), "cpu_b_us": (r1 - r0) / steps * 1e6}


PINGPONG_VARIANTS = (
    # label, options
    ("messages (the floor)", {}),
    ("a fresh message per round trip", {"fresh": True}),
    ("serialized take and publish (raw)", {"raw": True}),
    ("raw + /clock, no subscriber", {"raw": True, "clock": True}),
    ("messages + 2-DOF step", {"physics": "two_dof"}),
    ("messages + MuJoCo step", {"physics": "mujoco"}),
    ("messages + MuJoCo step, pinned 1 CPU each", {"physics": "mujoco", "pin": True}),
    ("messages, pinned 1 CPU each", {"pin": True}),
)


def bench_pingpong(steps: int, repeats: int, variants: tuple = PINGPONG_VARIANTS) -> dict[str, list[dict]]:
    print(f"== ping-pong: plant-style wait set -> EventsExecutor callback, 2 processes, {steps} round trips "
          f"x {repeats}")
    print(f"  {'variant':44s} {'round trips/s':>14s}  {'CPU/rt pinger':>13s}  {'responder':>9s}")
    results: dict[str, list[dict]] = {label: [] for label, _ in variants}
    for _ in range(repeats):  # interleaved: each repeat runs every variant, so drifts in load hit all alike
        for label, options in variants:
            try:
                results[label].append(ping_pong(steps, **options))
            except Exception as exc:  # report, go on
                print(f"  {label:44s} failed: {str(exc).splitlines()[0]}")
    for label, _ in variants:
        runs = results[label]
        if runs:
            print(f"  {label:44s} {_spread([r['rate'] for r in runs]):>14s}  "
                  f"{_spread([r['cpu_a_us'] for r in runs], 'us'):>13s}  {_spread([r['cpu_b_us'] for r in runs], 'us'):>9s}")
    return results


def _spread(values: list[float], unit: str = "") -> str:
    """Median, and the range when there are several."""
    unit = f" {unit}" if unit else ""
    if len(values) == 1:
        return f"{values[0]:,.0f}{unit}"
    return f"{statistics.median(values):,.0f} ({min(values):,.0f}-{max(values):,.0f}){unit}"


# --- the nodes -----------------------------------------------------------------------------

def _executable(package: str, name: str) -> list[str]:
    return [sys.executable, str(INSTALL / package / "lib" / package / name)]


def nodes_run(steps: int, backend: str, controllers: int = 1) -> dict[str, float]:
    """The plant node against ``controllers`` controller nodes (lockstep): rate and CPU per step."""
    env = _env()
    duration_s = steps / 1000.0
    controller_argv = _executable("suspension_control", "controller_node") + [
        "--ros-args", "--params-file", str(ROOT / "config/nodes/controller/lpv.yaml"), "-p", "mode:=lockstep",
        "-p", f"measurement_topic:={MEASUREMENT_TOPIC}", "-p", f"command_topic:={COMMAND_TOPIC}",
        "-p", "status_topic:=/bench/controller_status"]
    plant_argv = _executable("quarter_car_sim", "plant_node") + [
        "--ros-args", "--params-file", str(ROOT / f"config/nodes/plant/plant_{backend}.yaml"),
        "-p", f"duration_s:={duration_s}", "-p", f"command_publishers:={controllers}",
        "-p", f"wait_for_subscribers:={controllers}", "-p", f"measurement_topic:={MEASUREMENT_TOPIC}",
        "-p", f"command_topic:={COMMAND_TOPIC}", "-p", "clock_topic:=/bench/clock"]
    started = []
    try:
        for index in range(controllers):
            # One name for all (the params file is keyed by it); their topics are absolute.
            started.append(Watched(controller_argv, env))
        for controller in started:
            controller.wait_for("mode lockstep", 60)
        plant = Watched(plant_argv, env)
        started.append(plant)
        plant.wait_for(r"\]: running ")
        pids = [w.proc.pid for w in started]
        before = [cpu_s(pid) for pid in pids]
        line = plant.wait_for(r"plant_node: (done|failed|interrupted)")
        after = [cpu_s(pid) for pid in pids]
    finally:
        for watched in reversed(started):
            _stop(watched.proc)
    if "plant_node: done" not in line:
        raise RuntimeError(line)
    summary = dict(re.findall(r"(\w+)=(\S+)", line))
    done = int(summary["steps"])
    cpu = [(a - b) / done * 1e6 for a, b in zip(after, before)]
    return {"rate": float(summary["steps_per_s"]), "cpu_plant_us": cpu[-1], "cpu_controller_us": cpu[:-1],
            "timeouts": int(summary["timeouts"]), "late_commands": int(summary["late_commands"])}


def bench_nodes(steps: int, repeats: int, backends: list[str]) -> None:
    print(f"== nodes: plant_node + controller_node (LPV, lockstep), 2 processes, {steps} steps x {repeats}; "
          f"each beside the ping-pong floor run just before it (target ratio >= {TARGET_RATIO})")
    floor_label = PINGPONG_VARIANTS[0][0]
    for backend in backends:
        floors, runs = [], []
        for _ in range(repeats):
            try:
                floors.append(ping_pong(steps)["rate"])
                runs.append(nodes_run(steps, backend))
            except Exception as exc:
                print(f"  {backend}: failed: {str(exc).splitlines()[-1]}")
        if not runs:
            continue
        ratios = [r["rate"] / f for r, f in zip(runs, floors)]
        print(f"  {backend:8s} {_spread([r['rate'] for r in runs])} steps/s; {floor_label}: "
              f"{_spread(floors)} round trips/s; ratio {_ratios(ratios)}")
        print(f"  {'':8s} CPU per step: plant {_spread([r['cpu_plant_us'] for r in runs], 'us')}, controller "
              f"{_spread([r['cpu_controller_us'][0] for r in runs], 'us')}; timeouts "
              f"{sum(r['timeouts'] for r in runs)}")


def _ratios(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{statistics.median(values):.2f} ({min(values):.2f}-{max(values):.2f})"


def bench_controllers(steps: int, repeats: int, counts: list[int]) -> None:
    print(f"== controllers: the 2-DOF plant node answered by N controller nodes (first answer per step taken), "
          f"{steps} steps x {repeats}")
    base = None
    for count in counts:
        runs = []
        for _ in range(repeats):
            try:
                runs.append(nodes_run(steps, "two_dof", count))
            except Exception as exc:
                print(f"  N = {count}: failed: {str(exc).splitlines()[-1]}")
        if not runs:
            continue
        rate = statistics.median(r["rate"] for r in runs)
        base = base or rate
        per_controller = [c for r in runs for c in r["cpu_controller_us"]]
        print(f"  N = {count}: {_spread([r['rate'] for r in runs])} steps/s ({rate / base:.2f} x N = {counts[0]}); "
              f"CPU per step: plant {_spread([r['cpu_plant_us'] for r in runs], 'us')}, each controller "
              f"{_spread(per_controller, 'us')}; answers counted late {sum(r['late_commands'] for r in runs)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5000, help="round trips / steps per run (default 5000)")
    parser.add_argument("--repeats", type=int, default=1, help="runs of each figure (default 1)")
    parser.add_argument("--only", choices=["pingpong", "nodes", "controllers"])
    parser.add_argument("--backends", default="two_dof,mujoco", help="nodes: plant backends (comma-separated)")
    parser.add_argument("--controllers", default="1,2,4", help="controllers: the numbers of controller nodes")
    parser.add_argument("--serve", choices=["pinger", "responder"], help=argparse.SUPPRESS)
    parser.add_argument("--physics", default="none", choices=["none", "two_dof", "mujoco"], help=argparse.SUPPRESS)
    parser.add_argument("--raw", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--fresh", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--clock", action="store_true", help=argparse.SUPPRESS)
    ns = parser.parse_args()
    if ns.serve == "responder":
        serve_responder(ns.raw)
        return
    if ns.serve == "pinger":
        serve_pinger(ns.steps, ns.physics, ns.raw, ns.fresh, ns.clock)
        return
    print(f"bench/lockstep.py on {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M:%S')}, "
          f"load average {open('/proc/loadavg').read().split()[0]}")
    if ns.only in (None, "pingpong"):
        bench_pingpong(ns.steps, ns.repeats)
    if ns.only in (None, "nodes"):
        bench_nodes(ns.steps, ns.repeats, ns.backends.split(","))
    if ns.only in (None, "controllers"):
        bench_controllers(ns.steps, ns.repeats, [int(n) for n in ns.controllers.split(",")])
    print(f"load average at the end {open('/proc/loadavg').read().split()[0]}")


if __name__ == "__main__":
    main()
