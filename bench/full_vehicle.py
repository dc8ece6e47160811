#!/usr/bin/env python3
"""The full vehicle's lockstep rate with four controllers, against the quarter car's, in the same run.

    source ros2_ws/env.sh
    python bench/full_vehicle.py                       # 3 rounds of 5 s simulated
    python bench/full_vehicle.py --rounds 5 --duration-s 10 --strategy passive

Figures printed, the baseline (the quarter car) measured in the same run and interleaved
with the full vehicle over ``--rounds``:

- physics alone: samples per second of the MuJoCo quarter car (``MujocoBackend``) and of
  the MuJoCo full vehicle (``FullVehicleBackend``) stepped in a tight loop, no ROS;
- lockstep graph: steps per second (the plant's summary line) of the quarter car
  (plant_node + one controller_node) and of the full vehicle (vehicle_plant_node + four
  controller_node, one per corner namespace), as processes and composed in one process
  (``ros2 run suspension_control compose``); the ratio full vehicle / quarter car. The
  controllers run ``--strategy`` (lpv: the per-axle LPV files; passive: no file).

A full-vehicle step publishes five samples and waits for four answers, where the quarter
car publishes one and waits for one; what the ratio costs beyond 1/4 is the physics.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from compose import load_average, run_nodes  # bench/compose.py: the graph runner and its figures
from suspension_control.experiment import NodeSpec, claim_domain_id

ROOT = Path(__file__).resolve().parents[1]
CORNER_NAMESPACES = ("/front_left", "/front_right", "/rear_left", "/rear_right")
QUARTER_PARAMS = {"passive": "config/nodes/controller/passive.yaml", "lpv": "config/nodes/controller/lpv.yaml"}


def _corner_params(strategy: str, namespace: str) -> str:
    axle = "front" if namespace.startswith("/front") else "rear"
    return f"config/nodes/controller/full_vehicle/{axle}_{strategy}.yaml"


def _nodes(vehicle: bool, strategy: str, duration_s: float) -> list[NodeSpec]:
    if not vehicle:
        return [NodeSpec("quarter_car_sim", "plant_node", "config/nodes/plant/plant_mujoco.yaml",
                         {"duration_s": duration_s, "scenario_file": "config/scenarios/bump.yaml"}),
                NodeSpec("suspension_control", "controller_node", QUARTER_PARAMS[strategy], {"mode": "lockstep"})]
    nodes = [NodeSpec("quarter_car_sim", "vehicle_plant_node", "config/nodes/plant/vehicle_mujoco.yaml",
                      {"duration_s": duration_s})]
    nodes += [NodeSpec("suspension_control", "controller_node", _corner_params(strategy, namespace),
                       {"mode": "lockstep"}, namespace=namespace) for namespace in CORNER_NAMESPACES]
    return nodes


def run_graph(vehicle: bool, strategy: str, duration_s: float, composed: bool, workdir: Path) -> float:
    """One lockstep run; the plant's steps per second."""
    return run_nodes(_nodes(vehicle, strategy, duration_s), composed, workdir)


def bench_physics(duration_s: float) -> None:
    """Samples per second of the two MuJoCo backends in a tight loop (no ROS)."""
    from quarter_car_sim.models.full_vehicle_backend import FullVehicleBackend
    from quarter_car_sim.plant import make_backend
    from quarter_car_sim.two_track import load_two_track_scenario
    from quarter_car_sim.scenario import load_scenario
    from suspension_core.full_vehicle import load_full_vehicle
    from suspension_core.vehicle import load_vehicle

    steps = int(round(duration_s / 1e-3))
    quarter = make_backend("mujoco", load_vehicle(ROOT / "config/vehicle/renault_scenic.yaml"),
                           load_scenario(ROOT / "config/scenarios/bump.yaml").road,
                           geometry_file=ROOT / "config/vehicle/mujoco_geometry.yaml")
    full = load_full_vehicle(ROOT / "config/vehicle/renault_scenic_full.yaml")
    scenario = load_two_track_scenario(ROOT / "config/scenarios/full_vehicle/speed_bump_10ms.yaml")
    vehicle = FullVehicleBackend(full, scenario.wheel_roads(full.wheelbase_m))
    rates = {}
    for name, backend, force in (("quarter car", quarter, 0.0), ("full vehicle", vehicle, [0.0] * 4)):
        backend.reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            backend.step(force)
        rates[name] = steps / (time.perf_counter() - t0)
    print(f"physics alone ({steps} samples, no ROS): quarter car {rates['quarter car']:8,.0f} samples/s   "
          f"full vehicle {rates['full vehicle']:8,.0f} samples/s   ratio "
          f"{rates['full vehicle'] / rates['quarter car']:.2f}")


def bench_lockstep(rounds: int, duration_s: float, strategy: str) -> None:
    print(f"== lockstep, MuJoCo, {strategy} controllers, {duration_s:g} s simulated, {rounds} rounds interleaved; "
          f"load {load_average()}")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for composed in (False, True):
            rates: dict[bool, list[float]] = {False: [], True: []}
            for _ in range(rounds):
                for vehicle in (False, True):
                    rates[vehicle].append(run_graph(vehicle, strategy, duration_s, composed, work))
            q, v = statistics.median(rates[False]), statistics.median(rates[True])
            what = "composed" if composed else "processes"
            print(f"{what:<10s} quarter car (1 controller) {q:7,.0f} steps/s ({min(rates[False]):,.0f}-"
                  f"{max(rates[False]):,.0f})   full vehicle (4 controllers) {v:7,.0f} steps/s "
                  f"({min(rates[True]):,.0f}-{max(rates[True]):,.0f})   ratio {v / q:.2f}")
    print(f"load after: {load_average()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--duration-s", type=float, default=5.0)
    parser.add_argument("--strategy", choices=("lpv", "passive"), default="lpv")
    args = parser.parse_args()
    os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
    os.chdir(ROOT)
    bench_physics(args.duration_s)
    bench_lockstep(args.rounds, args.duration_s, args.strategy)


if __name__ == "__main__":
    sys.exit(main())
