"""suspension_core.modal_skyhook: the distribution, the signs of ISO 8855, the bound, the file and the closed loop."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from suspension_core.errors import ConfigError
from suspension_core.full_vehicle import CORNERS, load_full_vehicle
from suspension_core.modal_skyhook import (LOOP_OUTPUT_NAMES, ModalSkyhookLaw, ModalSkyhookParameters,
                                           distribution_matrix, load_modal_skyhook_parameters, modal_map,
                                           modal_skyhook_loop)
from suspension_core.seven_dof import OUTPUT_NAMES, seven_dof, vehicle_mode
from suspension_core.state_space import StateSpace

REPO = Path(__file__).resolve().parents[3]
CAR_FILE = REPO / "config" / "vehicle" / "renault_scenic_full.yaml"
SHIPPED = REPO / "config" / "controllers" / "modal_skyhook.yaml"


@pytest.fixture(scope="module")
def car():
    return load_full_vehicle(CAR_FILE)


@pytest.fixture(scope="module")
def symmetric_car(car):
    """The shipped car with its centre of gravity at mid-wheelbase and equal tracks."""
    half = car.sprung_mass_kg / 4
    corners = tuple(dataclasses.replace(c, sprung_mass_kg=half) for c in car.corners)
    return dataclasses.replace(car, cg_from_front_axle_m=car.wheelbase_m / 2, rear_track_m=car.front_track_m,
                               corners=corners)


@pytest.fixture(scope="module")
def params():
    return load_modal_skyhook_parameters(SHIPPED)


def law_of(car, params, force_limit_n=3000.0, **gains):
    return ModalSkyhookLaw(car, dataclasses.replace(params, **gains), force_limit_n)


def test_the_distributed_forces_reproduce_the_modal_forces(car, params):
    law = law_of(car, params)
    rng = np.random.default_rng(3)
    for modal in rng.normal(0.0, [2000.0, 3000.0, 1000.0], size=(20, 3)):
        forces = law.distribute(modal)
        np.testing.assert_allclose(modal_map(car) @ forces, modal, rtol=0, atol=1e-9)
        # Minimum norm: no warp (t_r, -t_r, -t_f, t_f), the one pattern that moves the chassis not at all.
        warp = np.array([car.rear_track_m, -car.rear_track_m, -car.front_track_m, car.front_track_m])
        np.testing.assert_allclose(modal_map(car) @ warp, 0.0, atol=1e-12)
        assert abs(np.dot(forces, warp)) < 1e-9
    np.testing.assert_allclose(modal_map(car) @ distribution_matrix(car), np.eye(3), atol=1e-12)


def test_a_pure_heave_motion_gives_equal_forces_on_a_symmetric_car(symmetric_car, params):
    law = law_of(symmetric_car, params)
    forces, saturated = law.corner_forces(0.2, 0.0, 0.0, [0.2] * 4)  # chassis up, wheels still
    expected = -params.heave_damping_n_s_m * 0.2 / 4 - params.passive_damping_n_s_m * 0.2
    np.testing.assert_allclose(forces, [expected] * 4, rtol=1e-12)
    assert not saturated and expected < 0.0


def test_a_pure_heave_motion_shares_by_the_lever_rule(car, params):
    law = law_of(car, params)
    forces, _ = law.corner_forces(0.2, 0.0, 0.0, [0.0] * 4)
    front, rear = forces[0], forces[2]
    assert forces[0] == pytest.approx(forces[1]) and forces[2] == pytest.approx(forces[3])
    a, b = car.cg_from_front_axle_m, car.wheelbase_m - car.cg_from_front_axle_m
    assert front / rear == pytest.approx(b / a)  # the static load's share: no pitch moment
    assert sum(forces) == pytest.approx(-params.heave_damping_n_s_m * 0.2)


def test_a_roll_rate_gives_left_against_right_of_the_right_sign(car, params):
    law = law_of(car, params)
    # Roll > 0 raises the left side: the law pulls the left corners down and pushes the right up.
    forces, _ = law.corner_forces(0.0, 0.0, 0.1, [0.0] * 4)
    fl, fr, rl, rr = forces
    assert fl < 0.0 and rl < 0.0 and fr > 0.0 and rr > 0.0
    assert fl == pytest.approx(-fr) and rl == pytest.approx(-rr)
    moment = sum(y * u for (_, y), u in zip((car.corner_position_m(c) for c in CORNERS), forces))
    assert moment == pytest.approx(-params.roll_damping_n_m_s_rad * 0.1)
    assert sum(forces) == pytest.approx(0.0, abs=1e-9)


def test_a_pitch_rate_lifts_the_nose_back(car, params):
    law = law_of(car, params)
    forces, _ = law.corner_forces(0.0, 0.1, 0.0, [0.0] * 4)  # nose going down
    assert forces[0] > 0.0 and forces[1] > 0.0 and forces[2] < 0.0 and forces[3] < 0.0


def test_the_heave_fit_is_exact_for_a_rigid_chassis(car, params):
    law = law_of(car, params)
    heave, pitch, roll = 1.5, -0.8, 2.0  # accelerations [m/s^2, rad/s^2]
    corners = [heave - x * pitch + y * roll for x, y in (car.corner_position_m(c) for c in CORNERS)]
    assert law.heave_accel_m_s2(corners) == pytest.approx(heave)
    assert np.mean(corners) != pytest.approx(heave)  # the plain mean would carry the pitch


def test_the_bound_scales_the_modal_part_as_a_whole(car, params):
    law = law_of(car, params, force_limit_n=500.0)
    rates = [0.05, -0.05, 0.02, 0.0]
    forces, saturated = law.corner_forces(0.5, 0.3, -0.4, rates)
    assert saturated and max(abs(u) for u in forces) == pytest.approx(500.0)
    passive = law.passive_forces(rates)
    modal = np.array(forces) - passive
    full = np.array(law.distribute(law.modal_forces(0.5, 0.3, -0.4)))
    scale = modal / full
    np.testing.assert_allclose(scale, scale[0], rtol=1e-9)  # the modal forces keep their ratios
    assert 0.0 < scale[0] < 1.0


def test_failsafe_forces_are_the_passive_damper(car, params):
    law = law_of(car, params)
    assert law.passive_forces([0.1, -0.2, 0.0, 3.0], 1500.0) == [-150.0, 300.0, 0.0, -3000.0]


def _body_modes(system, car):
    masses = np.array([car.sprung_mass_kg, car.pitch_inertia_kg_m2, car.roll_inertia_kg_m2]
                      + [c.unsprung_mass_kg for c in car.corners])
    poles, vectors = np.linalg.eig(system.A)
    modes = {}
    for pole, vector in zip(poles, vectors.T):
        if pole.imag > 1e-9:
            mode = vehicle_mode(pole, vector[:7], masses)
            if mode is not None and mode.name in ("heave", "pitch", "roll"):
                modes[mode.name] = mode
    return modes


def test_the_closed_loop_is_stable_and_damps_pitch_and_roll_more_than_passive(car, params):
    loop = modal_skyhook_loop(car, params)
    assert loop.is_stable() and len(LOOP_OUTPUT_NAMES) == loop.C.shape[0]
    passive = _body_modes(seven_dof(car), car)
    active = _body_modes(loop, car)
    # The sky-hooked roll and pitch may be overdamped (no complex pair left: damped beyond critical).
    for name in ("pitch", "roll"):
        zeta = active[name].damping_ratio if name in active else 1.0
        assert zeta > passive[name].damping_ratio + 0.1, (name, zeta, passive[name].damping_ratio)
    # The pitch-rate and roll-rate responses to a road under one side (roll) or under the front
    # wheels (pitch), summed over 0.5-5 Hz (the body modes).
    car_model = seven_dof(car)
    passive_roads = StateSpace(car_model.A, car_model.B[:, :4], car_model.C, car_model.D[:, :4])

    def band(system, names, output, roads):
        row = names.index(output)
        total = 0.0
        for f in np.linspace(0.5, 5.0, 200):
            s = 2j * math.pi * f
            h = system.C[row] @ np.linalg.solve(s * np.eye(system.A.shape[0]) - system.A, system.B[:, roads])
            total += float(np.sum(np.abs(h + system.D[row, roads]) ** 2))
        return total

    left, front = [0, 2], [0, 1]
    assert band(loop, LOOP_OUTPUT_NAMES, "roll_rate_rad_s", left) < 0.5 * band(
        passive_roads, OUTPUT_NAMES, "roll_rate_rad_s", left)
    assert band(loop, LOOP_OUTPUT_NAMES, "pitch_rate_rad_s", front) < 0.7 * band(
        passive_roads, OUTPUT_NAMES, "pitch_rate_rad_s", front)


@pytest.mark.parametrize("field, value, problem", [
    ("heave_damping_n_s_m", -1.0, "must be >= 0.0"), ("roll_damping_n_m_s_rad", ".nan", "finite"),
    ("velocity_estimator_time_constant_s", 0.0, "must be > 0"), ("pitch_damping_n_m_s_rad", "null", "missing"),
    ("vehicle_file", "no_such_car.yaml", "file not found"), ("heave_gain", 1.0, "unknown field"),
])
def test_bad_fields_are_refused_in_one_line_naming_file_and_field(tmp_path, field, value, problem):
    text = SHIPPED.read_text().replace("vehicle_file: config/", f"vehicle_file: {REPO}/config/")
    lines = [line for line in text.splitlines() if not line.lstrip().startswith(f"{field}:")]
    lines.insert(lines.index("modal_skyhook:") + 1, f"  {field}: {value}")
    path = tmp_path / "modal.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as caught:
        load_modal_skyhook_parameters(path)
    message = str(caught.value)
    assert caught.value.field == f"modal_skyhook.{field}" and str(path) in message and problem in message
    assert "\n" not in message


def test_the_shipped_file_loads(params):
    assert isinstance(params, ModalSkyhookParameters) and params.vehicle_file.name == "renault_scenic_full.yaml"
    assert params.heave_damping_n_s_m > 0 and params.pitch_damping_n_m_s_rad > 0 and params.roll_damping_n_m_s_rad > 0
