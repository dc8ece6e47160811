"""Consistency of the MuJoCo full vehicle with the linear 7-DOF model (``docs/full-vehicle.md``).

Prints the table of ``docs/full-vehicle.md``, "MuJoCo against the 7-DOF model": the static
tire loads per corner (:func:`suspension_core.full_vehicle.static_corner_loads_n`) and the
modes, passive and without damper (:func:`suspension_core.seven_dof.modes`), against the
MuJoCo model's::

    python -m quarter_car_sim.models.full_vehicle_consistency [--vehicle FILE] [--geometry FILE]

The MuJoCo modes come from its linearization about static equilibrium, as the quarter car's
(:func:`quarter_car_sim.models.modal.small_signal_modes`): ``mjd_transitionFD`` at fixed strut
forces, the four strut laws closed around it with their finite-difference gains. Each mode
is named as the 7-DOF's from its shape expressed in the 7-DOF's coordinates (chassis heave,
pitch, roll and the four wheel-centre heights, weighted by the 7-DOF's masses). Plain
Python, no ROS.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any, Sequence

import mujoco
import numpy as np

from quarter_car_sim.models.full_vehicle_backend import FullVehicleBackend
from quarter_car_sim.models.modal import strut_closed_transition
from quarter_car_sim.roads import FlatRoad
from suspension_core.cli import EXIT_OK, EXIT_USAGE, print_error
from suspension_core.errors import ConfigError
from suspension_core.full_vehicle import CORNERS, FullVehicleParameters, load_full_vehicle, static_corner_loads_n
from suspension_core.paths import resolve_path
from suspension_core.seven_dof import DEFAULT_VEHICLE_FILE, VehicleMode, mode_similarity, modes, vehicle_mode


def flat_roads() -> dict[str, FlatRoad]:
    """A flat road under every wheel (the linearization and the static checks)."""
    return {c: FlatRoad() for c in CORNERS}


def _coordinates(backend: FullVehicleBackend) -> np.ndarray:
    """The map (7 x nv) from MuJoCo's velocity coordinates to the 7-DOF's (heave, pitch, roll, wheel heights)."""
    m, d = backend.model, backend.data
    rows = np.zeros((7, m.nv))
    for i, dof in enumerate(backend.chassis_dof_adr):
        rows[i, dof] = 1.0
    jacp = np.zeros((3, m.nv))
    for i, body in enumerate(backend.wheel_body):
        mujoco.mj_jacBody(m, d, jacp, None, body)
        rows[3 + i] = jacp[2]
    return rows


def mujoco_modes(backend: FullVehicleBackend, eps: float = 1e-6, max_frequency_hz: float = 200.0) -> list[VehicleMode]:
    """Modes of the MuJoCo full vehicle linearized about static equilibrium, named as the 7-DOF's.

    Parameters
    ----------
    backend : FullVehicleBackend
        The model (it is reset before and after).
    eps : float
        Finite-difference step.
    max_frequency_hz : float
        Modes above this are left out (the loop-closure constraints' stabilization).

    Returns
    -------
    list of VehicleMode
        The underdamped modes, sorted by frequency; ``energy_share`` is the share of the
        mode's kinetic energy in the 7-DOF coordinates, with the 7-DOF's masses.
    """
    m, d = backend.model, backend.data
    backend.reset()
    nv = m.nv
    zero = [0.0] * 4

    def strut_ctrl() -> np.ndarray:
        backend.set_strut_forces(zero)
        return d.ctrl.copy()

    poles, vectors = np.linalg.eig(strut_closed_transition(
        m, d, eps, list(zip(backend.lower_arm_qpos_adr, backend.lower_arm_dof_adr)), strut_ctrl))
    to_seven = _coordinates(backend)
    backend.reset()
    v = backend.vehicle
    masses = np.array([v.sprung_mass_kg, v.pitch_inertia_kg_m2, v.roll_inertia_kg_m2]
                      + [c.unsprung_mass_kg for c in v.corners])
    found = []
    for pole, vector in zip(poles, vectors.T):
        s = np.log(complex(pole)) / backend.timestep_s
        if s.imag <= 1e-6 or abs(s) / (2 * math.pi) >= max_frequency_hz:
            continue
        mode = vehicle_mode(s, to_seven @ vector[:nv], masses)
        if mode is not None:
            found.append(mode)
    return sorted(found, key=lambda mode: mode.frequency_hz)


def static_load_rows(vehicle: FullVehicleParameters, **options: Any) -> list[tuple[str, float, float]]:
    """(corner, 7-DOF static tire load, MuJoCo static tire load) [N]."""
    backend = FullVehicleBackend(vehicle, flat_roads(), **options)
    backend.reset()
    reference = static_corner_loads_n(vehicle)
    return [(c, reference[c], load) for c, load in zip(CORNERS, backend.tire_loads_n())]


def mode_rows(vehicle: FullVehicleParameters, **options: Any) -> list[tuple[str, VehicleMode, VehicleMode | None]]:
    """(label, 7-DOF mode, its MuJoCo mode or None), passive then without damper.

    A 7-DOF mode's MuJoCo mode is the one of the same name or, failing that, of the most
    similar energy shares: the 7-DOF's passive anti-phase wheel hops mix front and rear
    through the dampers and are named after another pattern than MuJoCo's.
    """
    rows = []
    for passive in (True, False):
        label = "passive" if passive else "no damper"
        mine = mujoco_modes(FullVehicleBackend(vehicle, flat_roads(), passive_damper=passive, **options))
        references = modes(vehicle, damping_n_s_m=None if passive else 0.0)
        matches: dict[int, VehicleMode | None] = {}
        for i, ref in enumerate(references):
            same = [x for x in mine if x.name == ref.name]
            if same:
                matches[i] = min(same, key=lambda x: abs(x.frequency_hz - ref.frequency_hz))
                mine.remove(matches[i])
        for i, ref in enumerate(references):
            if i not in matches:
                matches[i] = (max(mine, key=lambda x: mode_similarity(x.energy_share, ref.energy_share))
                              if mine else None)
                if matches[i] is not None:
                    mine.remove(matches[i])
        rows += [(label, ref, matches[i]) for i, ref in enumerate(references)]
    return rows


def consistency_table(vehicle: FullVehicleParameters, **options: Any) -> str:
    """The static loads and the modes, 7-DOF against MuJoCo, as Markdown tables."""
    lines = ["| corner | static tire load, 7-DOF [N] | MuJoCo [N] | difference |", "|---|---|---|---|"]
    for corner, ref, mine in static_load_rows(vehicle, **options):
        lines.append(f"| {corner} | {ref:.1f} | {mine:.1f} | {(mine / ref - 1) * 100:+.3f} % |")
    lines += ["", "| mode (7-DOF) | damper | f 7-DOF [Hz] | f MuJoCo [Hz] | difference | zeta 7-DOF | zeta MuJoCo "
                  "| MuJoCo's shape, if named otherwise |", "|---|---|---|---|---|---|---|---|"]
    for label, ref, mine in mode_rows(vehicle, **options):
        if mine is None:
            lines.append(f"| {ref.name} | {label} | {ref.frequency_hz:.3f} | (none) | | {ref.damping_ratio:.3f} | | |")
            continue
        lines.append(f"| {ref.name} | {label} | {ref.frequency_hz:.3f} | {mine.frequency_hz:.3f} | "
                     f"{(mine.frequency_hz / ref.frequency_hz - 1) * 100:+.1f} % | {ref.damping_ratio:.3f} | "
                     f"{mine.damping_ratio:.3f} | {'' if mine.name == ref.name else mine.name} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print :func:`consistency_table`; a bad file is refused in one line (exit code 2)."""
    parser = argparse.ArgumentParser(prog="full_vehicle_consistency", description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", type=Path, default=None,
                        help=f"full-vehicle YAML (default: {DEFAULT_VEHICLE_FILE})")
    parser.add_argument("--geometry", type=Path, default=None,
                        help="corner geometry YAML (default: config/vehicle/mujoco_geometry.yaml)")
    args = parser.parse_args(argv)
    try:
        path = args.vehicle or resolve_path(DEFAULT_VEHICLE_FILE, source="--vehicle", field="default")
        vehicle = load_full_vehicle(path)
        table = consistency_table(vehicle, geometry_file=args.geometry)
    except ConfigError as exc:
        print_error(parser.prog, exc)
        return EXIT_USAGE
    print(table)
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
