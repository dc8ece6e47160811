"""What a run-time controller_file change costs the real-time loop, and how fast hostile files are refused.

    python bench/controller_reload.py [--changes 10] [--switch-interval-s 2e-4 5e-3]

1. Refusals: the time ``load_yaml_file`` takes to refuse a 400-byte alias bomb, ``/dev/zero``
   and a FIFO, and to load the shipped LPV controller file (in this process).
2. The loop during a change: the 2-DOF plant node and controller_node in real time (the
   shipped LPV params); this process sets ``controller_file`` to the shipped LPV file (a
   full load and build, the same file) ``--changes`` times, one per second, and reads
   ControllerStatus: the loop's missed periods and longest period in the status windows
   (100 ms) that saw a change, against those that did not. Once per interpreter switch
   interval given (the node's default is ``SWITCH_INTERVAL_S``).

Figures depend on the machine's load; they are for comparisons made in one run.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def bench_refusals() -> None:
    from suspension_core.errors import ConfigError
    from suspension_core.yaml_io import load_yaml_file

    text = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    previous = "a"
    for name in "bcdefghi":
        text += f"{name}: &{name} [" + ",".join([f"*{previous}"] * 9) + "]\n"
        previous = name
    with tempfile.TemporaryDirectory() as folder:
        bomb = Path(folder) / "bomb.yaml"
        bomb.write_text(text)
        fifo = Path(folder) / "fifo.yaml"
        os.mkfifo(fifo)
        print("== load_yaml_file (median of 20)")
        for label, path in (("alias bomb (%d bytes)" % len(text), bomb), ("/dev/zero", Path("/dev/zero")),
                            ("FIFO without a writer", fifo),
                            ("shipped LPV controller file", REPO / "config/controllers/lpv.yaml")):
            times, outcome = [], "loaded"
            for _ in range(20):
                start = time.perf_counter()
                try:
                    load_yaml_file(path)
                except ConfigError as exc:
                    outcome = f"refused: {exc.problem}"
                times.append(time.perf_counter() - start)
            times.sort()
            print(f"  {label:<30} {times[len(times) // 2] * 1e3:8.3f} ms  {outcome}")


def bench_loop(changes: int, switch_interval_s: float) -> None:
    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from suspension_msgs.msg import ControllerStatus

    controller = subprocess.Popen(
        [sys.executable, "-c", "import sys; from suspension_control.nodes import controller_node as c; "
         f"c.SWITCH_INTERVAL_S = {switch_interval_s!r}; sys.exit(c.main())",
         "--ros-args", "--params-file", str(REPO / "config/nodes/controller/lpv.yaml"), "-p", "mode:=realtime"],
        stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    plant = subprocess.Popen(
        ["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args", "--params-file",
         str(REPO / "config/nodes/plant/plant_two_dof_realtime.yaml"),
         "-p", f"scenario_file:={REPO / 'config/scenarios/iso8608_class_c.yaml'}",
         "-p", f"duration_s:={changes + 6.0}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    rclpy.init()
    node = rclpy.create_node("bench_controller_reload")
    statuses: list[tuple[float, object]] = []
    node.create_subscription(ControllerStatus, "/suspension/controller_status",
                             lambda msg: statuses.append((time.monotonic(), msg)), 100)
    client = node.create_client(SetParameters, "/controller_node/set_parameters")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    running = True
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05) for _ in iter(lambda: running,
                                                                                               False)])
    spinner.start()
    changed: list[tuple[float, float]] = []
    try:
        client.wait_for_service(timeout_sec=30.0)
        deadline = time.monotonic() + 30.0
        while not any(not s.failsafe_active and s.updates > 2000 for _, s in statuses):
            if time.monotonic() > deadline:
                raise RuntimeError("the controller did not take over within 30 s")
            time.sleep(0.05)
        path = str(REPO / "config/controllers/lpv.yaml")
        for _ in range(changes):
            time.sleep(1.0)
            request = SetParameters.Request(parameters=[Parameter("controller_file", value=path).to_parameter_msg()])
            start = time.monotonic()
            future = client.call_async(request)
            while not future.done():
                time.sleep(0.001)
            changed.append((start, time.monotonic()))
            if not future.result().results[0].successful:
                print("  refused:", future.result().results[0].reason)
        time.sleep(1.0)
    finally:
        running = False
        spinner.join()
        os.killpg(controller.pid, signal.SIGINT)
        os.killpg(plant.pid, signal.SIGINT)
        controller.wait(timeout=20)
        plant.wait(timeout=20)
        node.destroy_node()
        rclpy.shutdown()
    during, quiet = [], []
    for (t_prev, previous), (t, status) in zip(statuses, statuses[1:]):
        missed = status.missed_periods - previous.missed_periods
        window = (t_prev - 0.02, t + 0.02)  # the status window, with the delivery's slack
        hit = any(a < window[1] and b > window[0] for a, b in changed)
        (during if hit else quiet).append((missed, status.period_max_s))
    builds = sorted(b - a for a, b in changed)

    def line(label: str, rows: list) -> str:
        if not rows:
            return f"  {label}: none"
        missed = sum(m for m, _ in rows) / len(rows)
        longest = max(p for _, p in rows)
        return f"  {label:<22} {len(rows):4d} windows, missed periods per window {missed:6.2f}, longest period " \
               f"{longest * 1e3:6.1f} ms"

    print(f"== real-time loop, switch interval {switch_interval_s * 1e3:g} ms: {changes} changes, "
          f"each answered in {builds[len(builds) // 2]:.2f} s (median)")
    print(line("windows with a change", during))
    print(line("windows without", quiet))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--changes", type=int, default=10, help="run-time changes per switch interval")
    parser.add_argument("--switch-interval-s", type=float, nargs="+", default=[2e-4, 5e-3])
    parser.add_argument("--skip-loop", action="store_true", help="the refusal timings only")
    args = parser.parse_args(argv)
    from suspension_control.experiment import claim_domain_id

    os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())  # a domain of its own (lock file)
    os.chdir(REPO)
    bench_refusals()
    if not args.skip_loop:
        for interval in args.switch_interval_s:
            bench_loop(args.changes, interval)
    return 0


if __name__ == "__main__":
    sys.exit(main())
