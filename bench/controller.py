"""Benchmark of the controller runtime and node (docs/controller.md).

    python bench/controller.py                    # 60 s real-time runs, 10 s lockstep run
    python bench/controller.py --duration-s 10 --lockstep-duration-s 5
    python bench/controller.py --controller-file k.yaml   # another file in place of lpv.yaml's (e.g. 2 inputs)

Prints three groups of figures:

1. Compute time per update, in process, no DDS (LPV file of config/nodes/controller/lpv.yaml on
   a deflection signal that sweeps the schedule): schedule, blend + state update, the whole
   supervised update, filling the ForceCommand, publishing it, and the sum.
   Targets: median <= 30 us, p99 <= 100 us (schedule, blend, state update, message).
2. Real-time loop: the 2-DOF plant node runs in real time in its own process; in this
   process, first a bare 1 ms loop (the same PeriodicLoop, empty body) for the duration,
   then the controller node (real-time mode, LPV) for the duration. Period statistics and
   missed-period fraction of both, and their ratio. Target: missed <= 1.5 x bare.
3. Lockstep: the 2-DOF plant node and the controller node, two processes, the reference
   step scenario; the plant's steps per second. Target: >= 2,500 steps/s.

Timings on a shared 2-core VM are noisy: compare the figures to the bare loop run here.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from suspension_control.experiment import claim_domain_id

REPO = Path(__file__).resolve().parents[1]


def percentiles(values: list[float]) -> str:
    ordered = sorted(values)
    n = len(ordered)

    def pick(q: float) -> float:
        return ordered[min(n - 1, max(0, math.ceil(q * n) - 1))]
    return (f"median {pick(0.5) * 1e6:7.2f} us  p99 {pick(0.99) * 1e6:7.2f} us  "
            f"max {ordered[-1] * 1e6:8.1f} us  (n={n})")


def bench_compute(updates: int, controller_file: str | None = None) -> None:
    import rclpy
    import yaml

    from suspension_control.runtime.configuration import build_controller
    from suspension_control.runtime.supervisor import ControllerRuntime
    from suspension_msgs.msg import ForceCommand, PlantMeasurement

    values = yaml.safe_load((REPO / "config/nodes/controller/lpv.yaml").read_text())["controller_node"]["ros__parameters"]
    if controller_file:
        values["controller_file"] = controller_file
    setup = build_controller(values)
    strategy = setup.strategy
    runtime = ControllerRuntime(setup.strategy, setup.settings)
    print(f"== compute per update ({setup.controller_file}, order {strategy.controller.order}, "
          f"{strategy.controller.n_vertices} vertices, inputs {', '.join(strategy.controller.inputs)}, "
          f"{strategy.anti_windup_note})")
    # 1 Hz sweep to 80 % of the compression travel: the schedule crosses its whole range.
    samples = [(-0.072 * math.sin(2 * math.pi * k / 1000.0) ** 2, 0.2 * math.cos(k / 100.0), 0.5) for k in range(updates)]
    now = time.perf_counter_ns
    sched = strategy.scheduler
    t_sched, t_blend, t_step, t_fill, t_pub, t_total = [], [], [], [], [], []
    for d, _, _ in samples:
        t0 = now()
        sched.update(d)
        t_sched.append((now() - t0) * 1e-9)
    sched.reset()
    alpha = strategy.alpha_of(0.5)
    ctrl = strategy.controller
    # The controller's measurement y per sample, in its inputs' order (a float for one input).
    columns = [{"deflection_m": 0, "sprung_accel_m_s2": 2}[name] for name in ctrl.inputs]
    measured = [s[columns[0]] if len(columns) == 1 else tuple(s[j] for j in columns) for s in samples]
    for y in measured:
        t0 = now()
        u = ctrl.output(alpha, y)
        ctrl.commit(u, u)
        t_blend.append((now() - t0) * 1e-9)
    ctrl.reset()
    for d, r, a in samples:
        t0 = now()
        runtime.step(d, r, a)
        t_step.append((now() - t0) * 1e-9)
    rclpy.init()
    node = rclpy.create_node("bench_controller_compute")
    publisher = node.create_publisher(ForceCommand, "/bench/force_command", 100)
    msg = PlantMeasurement()
    command = ForceCommand()
    header = command.header
    strategy = runtime.strategy
    for k, (d, r, a) in enumerate(samples):  # the message fill as in ControllerNode._update
        t0 = now()
        header.stamp = msg.header.stamp
        command.measurement_sequence = k
        command.force_n = runtime.force_n
        command.rho = strategy.rho
        command.vertex_weights = strategy.alpha
        command.failsafe = runtime.failsafe
        t1 = now()
        publisher.publish(command)
        t2 = now()
        t_fill.append((t1 - t0) * 1e-9)
        t_pub.append((t2 - t1) * 1e-9)
    for k, (d, r, a) in enumerate(samples):  # the node's update as a whole (as in _update)
        t0 = now()
        force = runtime.step(d, r, a)
        strategy = runtime.strategy
        header.stamp = msg.header.stamp
        command.measurement_sequence = k
        command.force_n = force
        command.rho = strategy.rho
        command.vertex_weights = strategy.alpha
        command.failsafe = runtime.failsafe
        publisher.publish(command)
        t_total.append((now() - t0) * 1e-9)
    node.destroy_node()
    rclpy.shutdown()
    print(f"  schedule (rho from deflection)      {percentiles(t_sched)}")
    print(f"  blend + state update                {percentiles(t_blend)}")
    print(f"  supervised update (checks, all)     {percentiles(t_step)}")
    print(f"  message fill                        {percentiles(t_fill)}")
    print(f"  publish (no subscriber)             {percentiles(t_pub)}")
    print(f"  update + message + publish          {percentiles(t_total)}")
    compute = sorted(a + b for a, b in zip(t_step, t_fill))
    med, p99 = compute[len(compute) // 2], compute[math.ceil(0.99 * len(compute)) - 1]
    print(f"  => compute (schedule, blend, state, message): median {med * 1e6:.2f} us (target <= 30), "
          f"p99 {p99 * 1e6:.2f} us (target <= 100)")


def start_plant(pacing: str, duration_s: float, scenario: str, wait_for_subscribers: int) -> subprocess.Popen:
    params = "plant_two_dof.yaml" if pacing == "lockstep" else "plant_two_dof_realtime.yaml"
    argv = ["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args", "--params-file",
            str(REPO / "config/nodes/plant" / params), "-p", f"scenario_file:={REPO / 'config/scenarios' / scenario}",
            "-p", f"duration_s:={float(duration_s)}", "-p", f"wait_for_subscribers:={wait_for_subscribers}"]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)


def loop_summary(label: str, periods: list[float], updates: int, missed: int) -> float:
    fraction = missed / max(1, updates + missed)
    late = sum(1 for p in periods if p > 1.5e-3) / max(1, len(periods))
    print(f"  {label:<28} period {percentiles(periods)}")
    print(f"  {'':<28} missed {missed} of {updates + missed} periods ({fraction * 100:.3f} %), "
          f"periods > 1.5 ms {late * 100:.2f} %")
    return fraction


def bench_realtime(duration_s: float, controller_file: str | None = None) -> None:
    import rclpy

    from suspension_control.nodes.controller_node import ControllerNode
    from suspension_control.runtime.loop import PeriodicLoop, WindowStatistics
    from suspension_ros.executors import make_executor

    print(f"== real-time loop, {duration_s:.0f} s each, the 2-DOF plant node running in real time")
    plant = start_plant("realtime", 2 * duration_s + 15.0, "iso8608_class_c.yaml", 0)
    try:
        time.sleep(3.0)  # plant up and stepping
        bare_stats = WindowStatistics(keep_all=True)
        bare = PeriodicLoop(1e-3, lambda: None, bare_stats)
        bare.run(duration_s)
        bare_fraction = loop_summary("bare 1 ms loop (no ROS)", bare_stats.all_periods_s, bare.updates,
                                     bare.missed_periods)
        rclpy.init(args=["--ros-args", "--params-file", str(REPO / "config/nodes/controller/lpv.yaml"),
                         "-p", "mode:=realtime"] + (["-p", f"controller_file:={controller_file}"] if controller_file
                                                    else []))
        node = ControllerNode()
        node.statistics.keep_all = True
        node.compute_statistics.keep_all = True
        executor = make_executor(node.context)
        executor.add_node(node)
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        node.stop()
        stats, loop = node.statistics, node.loop
        fraction = loop_summary("controller node (LPV)", stats.all_periods_s, loop.updates, loop.missed_periods)
        print(f"  {'':<28} compute {percentiles(node.compute_statistics.all_compute_s)}")
        print(f"  {'':<28}   (schedule, blend, state update, message: as in ControllerStatus)")
        print(f"  {'':<28} cycle   {percentiles(stats.all_compute_s)}")
        print(f"  {'':<28}   (+ taking the measurement and the DDS publish to the plant)")
        print(f"  {'':<28} runtime faults: stale {node.runtime.stale_inputs}, invalid {node.runtime.invalid_inputs}, "
              f"fail-safe updates {node.runtime.failsafe_updates}")
        ratio = fraction / bare_fraction if bare_fraction > 0 else math.inf if fraction > 0 else 1.0
        print(f"  => missed-period fraction controller / bare = {ratio:.2f} (target <= 1.5)")
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    finally:
        os.killpg(plant.pid, 2)
        plant.wait(timeout=20)


def bench_lockstep(duration_s: float, controller_file: str | None = None) -> None:
    print(f"== lockstep, two processes (plant_node two_dof + controller_node LPV), {duration_s:.0f} s simulated")
    for strategy in ("lpv", "passive"):
        overrides = ["-p", f"controller_file:={controller_file}"] if controller_file and strategy == "lpv" else []
        controller = subprocess.Popen(
            ["ros2", "run", "suspension_control", "controller_node", "--ros-args", "--params-file",
             str(REPO / f"config/nodes/controller/{strategy}.yaml"), "-p", "mode:=lockstep"] + overrides,
            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            plant = start_plant("lockstep", duration_s, "step_reference.yaml", 1)
            out, _ = plant.communicate(timeout=duration_s * 2 + 120)
        finally:
            os.killpg(controller.pid, 2)
            controller.wait(timeout=20)
        rate = re.search(r"steps_per_s=(\d+)", out)
        timeouts = re.search(r"timeouts=(\d+)", out)
        print(f"  {strategy:<8} steps/s {rate.group(1) if rate else '?'} (target >= 2500), "
              f"lockstep timeouts {timeouts.group(1) if timeouts else '?'}")
        if not rate:
            print(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--updates", type=int, default=20000, help="updates for the compute figures")
    parser.add_argument("--duration-s", type=float, default=60.0, help="real-time run length, each loop [s]")
    parser.add_argument("--lockstep-duration-s", type=float, default=10.0, help="simulated lockstep length [s]")
    parser.add_argument("--skip", choices=("compute", "realtime", "lockstep"), action="append", default=[])
    parser.add_argument("--controller-file", default=None,
                        help="vertex-controller file in place of config/nodes/controller/lpv.yaml's (one parameter)")
    args = parser.parse_args(argv)
    if args.controller_file:
        args.controller_file = str(Path(args.controller_file).resolve())
    os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())   # a domain of its own (lock file)
    os.chdir(REPO)
    if "compute" not in args.skip:
        bench_compute(args.updates, args.controller_file)
    if "realtime" not in args.skip:
        bench_realtime(args.duration_s, args.controller_file)
    if "lockstep" not in args.skip:
        bench_lockstep(args.lockstep_duration_s, args.controller_file)
    return 0


if __name__ == "__main__":
    sys.exit(main())
