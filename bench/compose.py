#!/usr/bin/env python3
"""The composed graph against the multi-process graph: lockstep rate and demo time.

    source ros2_ws/env.sh
    python bench/compose.py                          # both parts
    python bench/compose.py --only lockstep          # lockstep | demo
    python bench/compose.py --only demo --durations 5 20 60 --full-demo-s 60

Figures printed, each with its baseline measured in the same run:

- lockstep: steps per second (the plant's summary line) of the real plant_node and
  controller_node (LPV, config/nodes/controller/lpv.yaml), as two processes and as one
  composed process (``ros2 run suspension_control compose``), for the 2-DOF and the
  MuJoCo backends, with and without the recorder, interleaved over ``--rounds``; the
  ratio composed / processes. Targets: composed >= 4x the processes, and >= 10,000 steps/s
  with the 2-DOF plant on a quiet machine.
- demo: the wall time of one demo run (``demo --only lpv``, MuJoCo, recorded and
  analysed) against the simulated duration, multi-process and composed, and its
  fixed and per-simulated-second costs (least squares); then the whole demo (five runs)
  composed at ``--full-demo-s`` simulated seconds. Target: the 60 s demo under 3 minutes.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from suspension_control.experiment import ManagedProcess, NodeSpec, claim_domain_id, compose_argv

ROOT = Path(__file__).resolve().parents[1]
PLANT_PARAMS = {"two_dof": "config/nodes/plant/plant_two_dof.yaml", "mujoco": "config/nodes/plant/plant_mujoco.yaml"}
CONTROLLER_PARAMS = "config/nodes/controller/lpv.yaml"
RECORDER_PARAMS = "config/nodes/recording/recorder.yaml"


def load_average() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _nodes(backend: str, duration_s: float, bag: Path | None) -> list[NodeSpec]:
    plant = NodeSpec("quarter_car_sim", "plant_node", PLANT_PARAMS[backend],
                     {"duration_s": duration_s, "wait_for_subscribers": 2 if bag else 1,
                      **({"recorder_window_steps": 500} if bag else {})})
    controller = NodeSpec("suspension_control", "controller_node", CONTROLLER_PARAMS, {"mode": "lockstep"})
    nodes = [plant, controller]
    if bag is not None:
        nodes.append(NodeSpec("suspension_control", "recorder", RECORDER_PARAMS,
                              {"output_path": str(bag), "overwrite": True, "stop_after_idle_s": 1.0}))
    return nodes


def _steps_per_s(output: str) -> float:
    """From the plant's summary line (plant_node's or vehicle_plant_node's)."""
    match = re.search(r"plant_node: done: .* steps=(\d+) .* wall_s=([\d.]+)", output)
    if match is None:
        raise RuntimeError(f"no plant summary in:\n{output[-2000:]}")
    return int(match.group(1)) / float(match.group(2))


def run_nodes(nodes: list[NodeSpec], composed: bool, workdir: Path) -> float:
    """One lockstep run of ``nodes`` (the plant first) as processes or composed; the plant's steps per second."""
    log = workdir / "log"
    log.mkdir(exist_ok=True)
    if composed:
        graph = ManagedProcess(compose_argv(nodes), log / "compose.log", None, "compose")
        try:
            if graph.wait(timeout=900) != 0:
                raise RuntimeError(graph.tail())
            return _steps_per_s(graph.output())
        finally:
            graph.stop()
    others = [ManagedProcess(n.argv(), log / f"{n.executable}-{i}.log", None, n.executable)
              for i, n in enumerate(nodes[1:])]
    try:
        plant = ManagedProcess(nodes[0].argv(), log / "plant.log", None, "plant")
        if plant.wait(timeout=900) != 0:
            raise RuntimeError(plant.tail())
        return _steps_per_s(plant.output())
    finally:
        for proc in others:
            proc.stop()


def run_graph(backend: str, duration_s: float, composed: bool, record: bool, workdir: Path) -> float:
    """One lockstep run; the plant's steps per second."""
    bag = workdir / f"{backend}-{'c' if composed else 'p'}.mcap" if record else None
    return run_nodes(_nodes(backend, duration_s, bag), composed, workdir)


def bench_lockstep(rounds: int, duration_s: float, backends: list[str]) -> None:
    print(f"== lockstep: plant_node + controller_node (LPV), {duration_s:g} s simulated, {rounds} rounds "
          f"interleaved; load {load_average()}")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for backend in backends:
            for record in (False, True):
                rates: dict[bool, list[float]] = {False: [], True: []}
                for _ in range(rounds):
                    for composed in (False, True):
                        rates[composed].append(run_graph(backend, duration_s, composed, record, work))
                p, c = statistics.median(rates[False]), statistics.median(rates[True])
                what = f"{backend}{' + recorder' if record else ''}"
                print(f"{what:<20s} processes {p:8,.0f} steps/s ({min(rates[False]):,.0f}-{max(rates[False]):,.0f})"
                      f"   composed {c:8,.0f} steps/s ({min(rates[True]):,.0f}-{max(rates[True]):,.0f})"
                      f"   ratio {c / p:4.1f}x (target 4x)"
                      + ("; target 10,000 steps/s quiet" if backend == "two_dof" and not record else ""))
    print(f"load after: {load_average()}")


def demo_seconds(duration_s: float, composed: bool, only: str | None, output: Path) -> float:
    argv = [sys.executable, "-m", "suspension_control.cli.demo", "--duration", f"{duration_s:g}",
            "--output", str(output)]
    if only:
        argv += ["--only", only]
    if composed:
        argv.append("--composed")
    t0 = time.monotonic()
    result = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(result.stdout[-3000:] + result.stderr[-3000:])
    return time.monotonic() - t0


def bench_demo(durations: list[float], full_demo_s: float) -> None:
    print(f"== demo time against simulated duration (demo --only lpv, MuJoCo, recorded and analysed); "
          f"load {load_average()}")
    with tempfile.TemporaryDirectory() as tmp:
        fits = {}
        for composed in (False, True):
            times = [demo_seconds(d, composed, "lpv", Path(tmp) / "d") for d in durations]
            slope, fixed = np.polyfit(durations, times, 1)
            fits[composed] = (fixed, slope)
            mode = "composed " if composed else "processes"
            print(f"{mode}: " + ", ".join(f"{d:g} s -> {t:.1f} s" for d, t in zip(durations, times))
                  + f"; fit {fixed:.1f} s + {slope:.3f} s per simulated s")
        if full_demo_s > 0:
            total = demo_seconds(full_demo_s, True, None, Path(tmp) / "full")
            fixed, slope = fits[False]
            print(f"whole demo (5 runs) composed at {full_demo_s:g} s simulated: {total:.1f} s (target 180 s); "
                  f"the processes' fit predicts {5 * (fixed + slope * full_demo_s):.0f} s")
    print(f"load after: {load_average()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", choices=["lockstep", "demo"])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--duration-s", type=float, default=10.0, help="simulated seconds per lockstep run")
    parser.add_argument("--backends", nargs="+", default=["two_dof", "mujoco"])
    parser.add_argument("--durations", nargs="+", type=float, default=[5.0, 20.0, 60.0])
    parser.add_argument("--full-demo-s", type=float, default=60.0, help="0: skip the whole demo")
    opts = parser.parse_args()
    os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
    print(f"machine: {os.cpu_count()} cores; ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}")
    if opts.only in (None, "lockstep"):
        bench_lockstep(opts.rounds, opts.duration_s, opts.backends)
    if opts.only in (None, "demo"):
        bench_demo(opts.durations, opts.full_demo_s)


if __name__ == "__main__":
    main()
