"""Tune the modal Skyhook's three gains on the linear 7-DOF car; print the search and the result.

    source ros2_ws/env.sh && python tools/tune_modal_skyhook.py     # about a minute

The closed loop is :func:`suspension_core.modal_skyhook.modal_skyhook_loop` (the 7-DOF car
without dampers, the law with its leaky-integrator heave estimate), sampled at 1 ms (zero-order
hold) and driven by the four wheel inputs of a full-vehicle scenario
(``config/scenarios/full_vehicle/``). Everything is relative to the passive car (the 7-DOF
with its corners' dampers) on the same road.

Objective, on the ISO 8608 class C two-track road at 20 m/s (20 s):

    J = a_w,seat / a_w,seat,passive + RMS(theta') / RMS(theta')_passive + RMS(phi') / RMS(phi')_passive

(``a_w``: the seat's vertical acceleration weighted by ISO 2631-1 Wk). Constraints, as the
quarter car's criterion keeps its deflection term: every corner's RMS deflection at most
:data:`DEFLECTION_RATIO` times the passive car's largest, every corner's RMS force at most a third
of the force bound (3 sigma within it), and every corner's peak force on the speed bump at 10 m/s
within the bound (:data:`FORCE_LIMIT_N`), each as a penalty on its relative excess
(:data:`PENALTY`; the result meets all three). The search starts from the passive part alone (the three
gains 0): one pass of a 1-D grid per gain (heave, then pitch, then roll, the others held),
repeated until no gain moves (:data:`MAX_SWEEPS` at most). The passive part ``c0`` and the
estimator's time constant are those of the parameter file. The speed bump's figures are printed
beside the road's.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

from quarter_car_sim.two_track import load_two_track_scenario
from suspension_control.analysis.iso2631 import wk_weighted_rms
from suspension_core.full_vehicle import CORNERS, FullVehicleParameters, load_full_vehicle
from suspension_core.modal_skyhook import LOOP_OUTPUT_NAMES, load_modal_skyhook_parameters, modal_skyhook_loop
from suspension_core.seven_dof import OUTPUT_NAMES, seven_dof
from suspension_core.state_space import StateSpace

REPO = Path(__file__).resolve().parents[1]
PARAMETER_FILE = REPO / "config" / "controllers" / "modal_skyhook.yaml"
ISO_ROAD = REPO / "config" / "scenarios" / "full_vehicle" / "iso8608_class_c_two_track.yaml"
BUMP = REPO / "config" / "scenarios" / "full_vehicle" / "speed_bump_10ms.yaml"
SAMPLE_TIME_S = 1e-3
FORCE_LIMIT_N = 3000.0
#: Largest corner RMS deflection allowed, over the passive car's largest.
DEFLECTION_RATIO = 1.0
MAX_SWEEPS = 8
#: Weight of a constraint's relative excess in the objective: a soft constraint, so that the
#: search can start where the constraints do not hold (the passive part alone) and walk into them.
PENALTY = 100.0
#: The 1-D grid of each gain, as its mode's skyhook damping ratio c / (2 sqrt(K M)) (the quarter
#: car's comfort Skyhook, alpha c_sky = 11.3 kN s/m on 315 kg and 29.5 kN/m, is at 1.86).
RATIO_GRID = np.linspace(0.0, 2.0, 21)
GAINS = ("heave_damping_n_s_m", "pitch_damping_n_m_s_rad", "roll_damping_n_m_s_rad")


def critical_damping(vehicle: FullVehicleParameters) -> dict[str, float]:
    """2 sqrt(K M) of heave, pitch and roll on the springs (and the bars, in roll): the grids' unit."""
    springs = [(vehicle.corner_position_m(c.name), c.spring_stiffness_n_m) for c in vehicle.corners]
    heave = sum(k for _, k in springs)
    pitch = sum(k * x * x for (x, _), k in springs)
    bars = vehicle.front_anti_roll_bar_n_m_rad + vehicle.rear_anti_roll_bar_n_m_rad
    roll = sum(k * y * y for (_, y), k in springs) + bars
    masses = (vehicle.sprung_mass_kg, vehicle.pitch_inertia_kg_m2, vehicle.roll_inertia_kg_m2)
    return {name: 2.0 * float(np.sqrt(k * m)) for name, k, m in zip(GAINS, (heave, pitch, roll), masses)}


_OUTPUTS = (["seat_accel_m_s2", "pitch_rate_rad_s", "roll_rate_rad_s"] + [f"deflection_{c}_m" for c in CORNERS]
            + [f"tire_force_change_{c}_n" for c in CORNERS])


def wheel_inputs(path: Path, vehicle: FullVehicleParameters) -> np.ndarray:
    """The four road heights of a scenario, sampled at 1 ms (shape (n, 4), CORNERS order)."""
    scenario = load_two_track_scenario(path)
    times = np.arange(0.0, scenario.duration_s, SAMPLE_TIME_S)
    wheels = scenario.wheel_roads(vehicle.wheelbase_m)
    return np.column_stack([wheels[c].heights_m(times) for c in CORNERS])


def simulate(system: StateSpace, names: tuple[str, ...], roads: np.ndarray, forces: bool) -> dict[str, np.ndarray]:
    """Outputs of a road-input system sampled with a zero-order hold, from rest."""
    n, m = system.B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = system.A * SAMPLE_TIME_S, system.B * SAMPLE_TIME_S
    phi = expm(block)
    a_d, b_d = phi[:n, :n], phi[:n, n:]
    wanted = list(_OUTPUTS) + ([f"actuator_force_{c}_n" for c in CORNERS] if forces else [])
    rows = [names.index(name) for name in wanted]
    c, d = system.C[rows], system.D[rows, :m]
    # x[k+1] = A_d x[k] + B_d r[k] in the eigenbasis of A_d (distinct poles): one first-order
    # recursion per mode, run by lfilter (x[k] = V z[k], z_i[k] = lambda_i z_i[k-1] + w_i[k-1]).
    poles, vectors = np.linalg.eig(a_d)
    w = roads @ np.linalg.solve(vectors, b_d).T
    z = np.column_stack([lfilter([0.0, 1.0], [1.0, -pole], w[:, i]) for i, pole in enumerate(poles)])
    y = (z @ (c @ vectors).T).real + roads @ d.T
    return {name: y[:, i] for i, name in enumerate(wanted)}


def metrics(run: dict[str, np.ndarray]) -> dict[str, float]:
    """a_w at the seat, RMS pitch and roll rates, the largest corner RMS deflection and force, peaks."""
    result = {"a_w_seat_m_s2": wk_weighted_rms(run["seat_accel_m_s2"], 1.0 / SAMPLE_TIME_S),
              "pitch_rate_rms_rad_s": float(np.sqrt(np.mean(run["pitch_rate_rad_s"] ** 2))),
              "roll_rate_rms_rad_s": float(np.sqrt(np.mean(run["roll_rate_rad_s"] ** 2))),
              "pitch_rate_peak_rad_s": float(np.max(np.abs(run["pitch_rate_rad_s"]))),
              "deflection_rms_m": max(float(np.sqrt(np.mean(run[f"deflection_{c}_m"] ** 2))) for c in CORNERS),
              "tire_force_rms_n": max(float(np.sqrt(np.mean(run[f"tire_force_change_{c}_n"] ** 2))) for c in CORNERS)}
    if "actuator_force_front_left_n" in run:
        forces = np.column_stack([run[f"actuator_force_{c}_n"] for c in CORNERS])
        result["force_rms_n"] = float(np.max(np.sqrt(np.mean(forces ** 2, axis=0))))
        result["force_peak_n"] = float(np.max(np.abs(forces)))
    return result


def objective(m: dict[str, float], passive: dict[str, float], bump_force_peak_n: float) -> float:
    """J (module docstring) plus :data:`PENALTY` times each constraint's relative excess (0 when met)."""
    excess = (max(0.0, m["deflection_rms_m"] / (DEFLECTION_RATIO * passive["deflection_rms_m"]) - 1.0)
              + max(0.0, m["force_rms_n"] / (FORCE_LIMIT_N / 3) - 1.0)
              + max(0.0, bump_force_peak_n / FORCE_LIMIT_N - 1.0))
    return (m["a_w_seat_m_s2"] / passive["a_w_seat_m_s2"] + m["pitch_rate_rms_rad_s"] / passive["pitch_rate_rms_rad_s"]
            + m["roll_rate_rms_rad_s"] / passive["roll_rate_rms_rad_s"] + PENALTY * excess)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tune_modal_skyhook", description=__doc__.splitlines()[0])
    parser.add_argument("--parameters", type=Path, default=PARAMETER_FILE, help="modal Skyhook YAML (start point)")
    args = parser.parse_args(argv)
    params = load_modal_skyhook_parameters(args.parameters)
    vehicle = load_full_vehicle(params.vehicle_file)
    roads, bump = wheel_inputs(ISO_ROAD, vehicle), wheel_inputs(BUMP, vehicle)
    car = seven_dof(vehicle)
    passive_car = StateSpace(car.A, car.B[:, :4], car.C, car.D[:, :4])  # road inputs only
    passive = metrics(simulate(passive_car, OUTPUT_NAMES, roads, forces=False))
    passive_bump = metrics(simulate(passive_car, OUTPUT_NAMES, bump, forces=False))

    def evaluate(p) -> tuple[float, dict[str, float]]:
        loop = modal_skyhook_loop(vehicle, p)
        if not loop.is_stable():
            return float("inf"), {}
        m = metrics(simulate(loop, LOOP_OUTPUT_NAMES, roads, forces=True))
        bump_peak = metrics(simulate(loop, LOOP_OUTPUT_NAMES, bump, forces=True))["force_peak_n"]
        return objective(m, passive, bump_peak), m

    print(f"passive: {', '.join(f'{k} {v:.4g}' for k, v in passive.items())}")
    critical = critical_damping(vehicle)
    grids = {name: RATIO_GRID * critical[name] for name in GAINS}
    print("critical damping: " + ", ".join(f"{name} {value:.0f}" for name, value in critical.items()))
    params = replace(params, **{name: 0.0 for name in GAINS})  # from the passive part alone
    best, best_metrics = evaluate(params)
    print(f"start ({', '.join(f'{k} {getattr(params, k):g}' for k in GAINS)}): J = {best:.4f}")
    for sweep in range(MAX_SWEEPS):
        moved = False
        for name, grid in grids.items():
            scores = [evaluate(replace(params, **{name: float(value)})) for value in grid]
            index = int(np.argmin([score for score, _ in scores]))
            if scores[index][0] < best - 1e-9:
                best, best_metrics = scores[index]
                moved = moved or float(grid[index]) != getattr(params, name)
                params = replace(params, **{name: float(grid[index])})
            print(f"sweep {sweep + 1}, {name}: {getattr(params, name):.0f}, "
                  f"ratio {getattr(params, name) / critical[name]:.1f} (J = {best:.4f})")
        if not moved:
            break
    loop = modal_skyhook_loop(vehicle, params)
    bump_metrics = metrics(simulate(loop, LOOP_OUTPUT_NAMES, bump, forces=True))
    print("result: " + ", ".join(f"{k} {getattr(params, k):.0f} (ratio {getattr(params, k) / critical[k]:.1f})"
                                 for k in GAINS) + f"; J = {best:.4f} (passive 3)")
    for key in ("a_w_seat_m_s2", "pitch_rate_rms_rad_s", "roll_rate_rms_rad_s", "deflection_rms_m",
                "tire_force_rms_n"):
        print(f"  ISO road {key}: {best_metrics[key]:.4g} ({best_metrics[key] / passive[key]:.3f} x passive)")
    print(f"  ISO road force_rms_n {best_metrics['force_rms_n']:.4g}, force_peak_n {best_metrics['force_peak_n']:.4g}")
    print(f"  bump pitch_rate_peak_rad_s {bump_metrics['pitch_rate_peak_rad_s']:.4g} "
          f"({bump_metrics['pitch_rate_peak_rad_s'] / passive_bump['pitch_rate_peak_rad_s']:.3f} x passive), "
          f"a_w seat {bump_metrics['a_w_seat_m_s2'] / passive_bump['a_w_seat_m_s2']:.3f} x passive, "
          f"force_peak_n {bump_metrics['force_peak_n']:.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
