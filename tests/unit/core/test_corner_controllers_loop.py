"""The 7-DOF car closed by one controller per corner (seven_dof.corner_controllers_loop).

The four corner controllers of the full-vehicle graph each see only their own corner; the
closed loop of the whole car must still be stable, and its passive part must be the damped car.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from suspension_core.controller_file import load_vertex_controllers
from suspension_core.full_vehicle import CORNERS, load_full_vehicle
from suspension_core.seven_dof import INPUT_NAMES, corner_controllers_loop, output_index, seven_dof
from suspension_core.state_space import StateSpace

REPO = Path(__file__).resolve().parents[3]
VEHICLE = load_full_vehicle(REPO / "config" / "vehicle" / "renault_scenic_full.yaml")


def _silent() -> StateSpace:
    """A controller whose output is always 0 (one stable state)."""
    return StateSpace(np.array([[-1.0]]), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)))


def test_the_passive_part_alone_is_the_damped_car() -> None:
    c = 1500.0
    loop = corner_controllers_loop(VEHICLE, {k: _silent() for k in CORNERS}, {k: ("deflection_m",) for k in CORNERS},
                                   {k: c for k in CORNERS})
    expected = np.sort_complex(np.linalg.eigvals(seven_dof(VEHICLE, damping_n_s_m=c).A))
    got = np.linalg.eigvals(loop.A)
    got = np.sort_complex(got[np.abs(got + 1.0) > 1e-9])   # without the silent controllers' own poles
    assert np.allclose(got, expected, rtol=1e-9, atol=1e-9)
    # The forces are -c z_def' at each corner: zero at rest, and the road enters as in the damped car.
    assert loop.C.shape[0] == seven_dof(VEHICLE).C.shape[0] + 4 and loop.B.shape[1] == 4


@pytest.mark.parametrize("design", ["lti_comfort", "lpv"])
def test_the_shipped_corner_controllers_stabilise_the_whole_car(design: str) -> None:
    sets = {c: load_vertex_controllers(REPO / "config" / "controllers" / "full_vehicle" /
                                       f"{c.split('_')[0]}_{design}.yaml") for c in CORNERS}
    for vertex in range(len(sets[CORNERS[0]].vertices)):
        loop = corner_controllers_loop(VEHICLE, {c: sets[c].vertices[vertex].continuous for c in CORNERS},
                                       {c: sets[c].inputs for c in CORNERS},
                                       {c: sets[c].c0_n_s_per_m for c in CORNERS})
        assert np.linalg.eigvals(loop.A).real.max() < -0.1, (design, vertex)
        # At rest on a raised road the car rises with it, every corner at its static deflection.
        dc = -loop.C @ np.linalg.solve(loop.A, loop.B) + loop.D
        uniform = dc @ np.ones(4)
        assert uniform[output_index("heave_m")] == pytest.approx(1.0, abs=1e-6)
        for c in CORNERS:
            assert abs(uniform[output_index(f"deflection_{c}_m")]) < 1e-6, (design, vertex, c)


def test_a_controller_with_the_wrong_number_of_inputs_is_refused() -> None:
    with pytest.raises(ValueError, match="front_left: the controller has 1 inputs, 2 names given"):
        corner_controllers_loop(VEHICLE, {k: _silent() for k in CORNERS},
                                {k: ("deflection_m", "sprung_accel_m_s2") for k in CORNERS}, {k: 0.0 for k in CORNERS})
    assert INPUT_NAMES[4].startswith("actuator_force_")
