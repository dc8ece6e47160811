"""Consistency of the MuJoCo multi-body car with the linear 2-DOF model.

Prints the tables of docs/plant-model.md (modes, static deflections, the -4 cm road
step, the timestep study) from the current vehicle and geometry files::

    python -m quarter_car_sim.models.consistency [--vehicle FILE] [--geometry FILE] [--figure PNG]

Plain Python, no ROS.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from quarter_car_sim.models.modal import small_signal_modes, two_dof_linear_modes
from quarter_car_sim.models.mujoco_backend import MujocoBackend
from quarter_car_sim.models.two_dof import TwoDofBackend
from quarter_car_sim.plant import PlantBackend
from quarter_car_sim.roads import StepRoad
from suspension_core.vehicle import VehicleParameters, load_vehicle

#: Columns of :func:`run_samples`.
COLUMNS = ("sprung_height_m", "unsprung_height_m", "deflection_m", "sprung_accel_m_s2", "tire_force_n",
           "wheel_in_contact")


def run_samples(backend: PlantBackend, samples: int, force_n: float = 0.0) -> np.ndarray:
    """Reset and step a backend; one row per sample with the :data:`COLUMNS`."""
    backend.reset()
    rows = []
    for _ in range(samples):
        s = backend.step(force_n)
        rows.append((s.sprung_height_m, s.unsprung_height_m, s.deflection_m, s.sprung_accel_m_s2, s.tire_force_n,
                     float(s.wheel_in_contact)))
    return np.array(rows)


def step_summary(x: np.ndarray) -> dict[str, float]:
    """Peak figures of a step response from :func:`run_samples`."""
    return {"min z_s [mm]": x[:, 0].min() * 1e3, "min z_def [mm]": x[:, 2].min() * 1e3,
            "max z_def [mm]": x[:, 2].max() * 1e3, "max |z_s''| [m/s^2]": np.abs(x[:, 3]).max(),
            "wheel airborne [ms]": float((x[:, 5] < 0.5).sum()), "max tire force [N]": x[:, 4].max()}


def mode_rows(vehicle: VehicleParameters, **options: Any) -> list[tuple[str, float, float]]:
    """(name, 2-DOF value, MuJoCo value) for the body and wheel-hop modes, with and without damper."""
    rows = []
    for passive in (True, False):
        label = "passive" if passive else "no damper"
        modes = small_signal_modes(MujocoBackend(vehicle, StepRoad(), passive_damper=passive, **options))
        reference = two_dof_linear_modes(vehicle, vehicle.damping_n_s_m if passive else 0.0)
        for name, mine, ref in zip(("body", "wheel hop"), modes, reference):
            rows.append((f"{name} f, {label} [Hz]", ref.frequency_hz, mine.frequency_hz))
            rows.append((f"{name} zeta, {label}", ref.damping_ratio, mine.damping_ratio))
    return rows


def static_rows(vehicle: VehicleParameters, **options: Any) -> list[tuple[str, float, float]]:
    """(name, 2-DOF value, MuJoCo value) of the static deflections under gravity [mm]."""
    backend = MujocoBackend(vehicle, StepRoad(), **options)
    backend.reset()
    g = vehicle.gravity_m_s2
    tire = (vehicle.sprung_mass_kg + vehicle.unsprung_mass_kg) * g / vehicle.tire_stiffness_n_m
    return [("static tire deflection [mm]", tire * 1e3, -float(backend.data.contact.dist[0]) * 1e3),
            ("static spring deflection, preload / k [mm]", vehicle.sprung_mass_kg * g / vehicle.spring_stiffness_n_m * 1e3,
             backend.static_wheel_preload_n / vehicle.spring_stiffness_n_m * 1e3)]


def main(argv: Sequence[str] | None = None) -> int:
    """Print the consistency tables (markdown)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", type=Path, default=None, help="vehicle YAML (default: the Renault Scenic)")
    parser.add_argument("--geometry", type=Path, default=None, help="corner geometry YAML (default: config/vehicle/mujoco_geometry.yaml)")
    parser.add_argument("--figure", type=Path, default=None, help="write the -4 cm step figure (PNG) here")
    args = parser.parse_args(argv)
    vehicle = load_vehicle(args.vehicle) if args.vehicle else VehicleParameters()
    options: dict[str, Any] = {"geometry_file": args.geometry}

    print("| quantity | 2-DOF linear | MuJoCo | difference |\n|---|---|---|---|")
    for name, ref, mine in mode_rows(vehicle, **options) + static_rows(vehicle, **options):
        diff = f"{(mine / ref - 1) * 100:+.1f} %" if abs(ref) > 1e-9 else f"{mine - ref:+.4f}"
        print(f"| {name} | {ref:.4g} | {mine:.4g} | {diff} |")

    road = StepRoad(time_s=0.2, height_m=-0.04)
    samples = 1700
    two_dof = run_samples(TwoDofBackend(vehicle, road, passive_damper=True), samples)
    runs = {}
    for step_s in (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5):
        backend = MujocoBackend(vehicle, road, passive_damper=True, timestep_s=step_s, **options)
        runs[step_s] = run_samples(backend, samples)
    print("\n-4 cm step at 0.2 s, passive linear car:\n\n| quantity | 2-DOF | MuJoCo 1 ms | MuJoCo 0.05 ms |"
          "\n|---|---|---|---|")
    ref, coarse, fine = (step_summary(x) for x in (two_dof, runs[1e-3], runs[5e-5]))
    for key in ref:
        print(f"| {key} | {ref[key]:.2f} | {coarse[key]:.2f} | {fine[key]:.2f} |")
    print(f"\nmax |z_s MuJoCo - z_s 2-DOF| = {np.abs(runs[1e-3][:, 0] - two_dof[:, 0]).max() * 1e3:.2f} mm, "
          f"max |z_def difference| = {np.abs(runs[1e-3][:, 2] - two_dof[:, 2]).max() * 1e3:.2f} mm")

    print("\n| timestep | max z_s error [mm] | max z_us error [mm] | peak z_s error | median step() [us] |"
          "\n|---|---|---|---|---|")
    best = runs[5e-5]
    for step_s, x in runs.items():
        if step_s == 5e-5:
            continue
        backend = MujocoBackend(vehicle, road, passive_damper=True, timestep_s=step_s, **options)
        backend.reset()
        costs = []
        for _ in range(2000):
            t0 = time.perf_counter_ns()
            backend.step(0.0)
            costs.append(time.perf_counter_ns() - t0)
        print(f"| {step_s * 1e3:g} ms | {np.abs(x[:, 0] - best[:, 0]).max() * 1e3:.3f} | "
              f"{np.abs(x[:, 1] - best[:, 1]).max() * 1e3:.3f} | "
              f"{(x[:, 0].min() / best[:, 0].min() - 1) * 100:+.3f} % | {np.median(costs) / 1e3:.1f} |")

    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t = np.arange(1, samples + 1) * 1e-3
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        for x, label in ((two_dof, "2-DOF linear"), (runs[1e-3], "MuJoCo multi-body, 1 ms")):
            axes[0].plot(t, x[:, 0] * 1e3, label=label)
            axes[1].plot(t, x[:, 2] * 1e3)
            axes[2].plot(t, x[:, 3])
        axes[0].set_ylabel("z_s [mm]")
        axes[1].set_ylabel("z_def [mm]")
        axes[2].set_ylabel("z_s'' [m/s^2]")
        axes[2].set_xlabel("t [s]")
        axes[0].legend()
        axes[0].set_title("-4 cm road step, passive car")
        fig.tight_layout()
        tmp = args.figure.with_suffix(".tmp.png")
        fig.savefig(tmp, dpi=90)
        tmp.replace(args.figure)
        print(f"\nfigure: {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
