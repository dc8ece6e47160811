"""The full-vehicle file: the shipped car, its static loads, its corners as quarter cars, and bad input
refused in one line naming the file and the field."""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

from suspension_core.errors import ConfigError
from suspension_core.full_vehicle import (CORNERS, FullVehicleParameters, corner_vehicle, corner_vehicles,
                                          load_full_vehicle, static_corner_loads_n)
from suspension_core.vehicle import load_vehicle


@pytest.fixture(scope="module")
def shipped_path(config_dir: Path) -> Path:
    return config_dir / "vehicle" / "renault_scenic_full.yaml"


@pytest.fixture(scope="module")
def shipped(shipped_path: Path) -> FullVehicleParameters:
    return load_full_vehicle(shipped_path)


def test_shipped_file_loads_and_its_corners_are_the_quarter_car(shipped: FullVehicleParameters,
                                                                config_dir: Path) -> None:
    quarter = load_vehicle(config_dir / "vehicle" / "renault_scenic.yaml")
    assert shipped.sprung_mass_kg == 4 * quarter.sprung_mass_kg
    assert 0.0 < shipped.cg_from_front_axle_m < shipped.wheelbase_m
    for corner in shipped.corners:
        assert (corner.unsprung_mass_kg, corner.spring_stiffness_n_m, corner.damping_n_s_m,
                corner.tire_stiffness_n_m, corner.deflection_min_m, corner.deflection_max_m) == (
            quarter.unsprung_mass_kg, quarter.spring_stiffness_n_m, quarter.damping_n_s_m,
            quarter.tire_stiffness_n_m, quarter.deflection_min_m, quarter.deflection_max_m)
    # The quarter car's 315 kg is the mean corner.
    views = corner_vehicles(shipped)
    assert sum(v.sprung_mass_kg for v in views.values()) / 4 == pytest.approx(quarter.sprung_mass_kg)
    assert shipped.total_mass_kg == pytest.approx(1410.0)


def test_corner_shares_follow_from_the_centre_of_gravity(shipped: FullVehicleParameters) -> None:
    # By hand: b = 2.685 - 1.13 = 1.555 m; front 1260 x 1.555 / 5.37, rear 1260 x 1.13 / 5.37.
    assert shipped.corner_sprung_mass_kg("front_left") == pytest.approx(364.86, abs=0.01)
    assert shipped.corner_sprung_mass_kg("rear_right") == pytest.approx(265.14, abs=0.01)
    front = corner_vehicle(shipped, "front_right")
    assert front.sprung_mass_kg == pytest.approx(364.86, abs=0.01)
    assert front.name == "renault_scenic_full_front_right"
    assert shipped.corner_position_m("front_left") == pytest.approx((1.13, 0.755))
    assert shipped.corner_position_m("rear_right") == pytest.approx((-1.555, -0.75))


def test_static_loads_sum_to_the_total_weight(shipped: FullVehicleParameters) -> None:
    loads = static_corner_loads_n(shipped)
    assert list(loads) == list(CORNERS)
    assert sum(loads.values()) == pytest.approx(1410.0 * 9.81)
    assert loads["front_left"] == pytest.approx((364.86 + 37.5) * 9.81, abs=0.2)
    # Moments about the rear axle: the front pair carries the sprung weight's share b / L.
    front_sprung = loads["front_left"] + loads["front_right"] - 2 * 37.5 * 9.81
    assert front_sprung * shipped.wheelbase_m == pytest.approx(1260.0 * 9.81 * 1.555)


def _write(tmp_path: Path, shipped_path: Path, edit: Any) -> Path:
    data = yaml.safe_load(shipped_path.read_text())
    data = copy.deepcopy(data)
    edit(data)
    path = tmp_path / "car.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _set(path: str, value: Any):
    def edit(data: dict) -> None:
        *parents, last = path.split(".")
        node = data
        for key in parents:
            node = node[key]
        node[last] = value
    return edit


def _delete(path: str):
    def edit(data: dict) -> None:
        *parents, last = path.split(".")
        node = data
        for key in parents:
            node = node[key]
        del node[last]
    return edit


def _swap_axles(data: dict) -> None:
    corners = data["full_vehicle"]["corners"]
    corners["front_left"]["sprung_mass_kg"], corners["rear_left"]["sprung_mass_kg"] = (
        corners["rear_left"]["sprung_mass_kg"], corners["front_left"]["sprung_mass_kg"])


FV = "full_vehicle"
C = "full_vehicle.corners"


@pytest.mark.parametrize("edit, field", [
    (_set(f"{FV}.wheelbase_m", 0.0), f"{FV}.wheelbase_m"),
    (_set(f"{FV}.wheelbase_m", -2.685), f"{FV}.wheelbase_m"),
    (_set(f"{FV}.front_track_m", -1.51), f"{FV}.front_track_m"),
    (_set(f"{FV}.rear_track_m", 0), f"{FV}.rear_track_m"),
    (_set(f"{FV}.cg_from_front_axle_m", 2.9), f"{FV}.cg_from_front_axle_m"),
    (_set(f"{FV}.cg_from_front_axle_m", -0.2), f"{FV}.cg_from_front_axle_m"),
    (_set(f"{FV}.cg_from_front_axle_m", 0.0), f"{FV}.cg_from_front_axle_m"),
    (_set(f"{FV}.pitch_inertia_kg_m2", 0.0), f"{FV}.pitch_inertia_kg_m2"),
    (_set(f"{FV}.roll_inertia_kg_m2", -450.0), f"{FV}.roll_inertia_kg_m2"),
    (_set(f"{FV}.sprung_mass_kg", 1300.0), f"{FV}.sprung_mass_kg"),      # corners sum to 1260
    (_set(f"{FV}.front_anti_roll_bar_n_m_rad", -1.0), f"{FV}.front_anti_roll_bar_n_m_rad"),
    (_set(f"{FV}.cg_height_m", float("nan")), f"{FV}.cg_height_m"),
    (_set(f"{FV}.wheel_base_m", 2.685), f"{FV}.wheel_base_m"),           # a typo: unknown field
    (_delete(f"{FV}.roll_inertia_kg_m2"), f"{FV}.roll_inertia_kg_m2"),
    (_set(f"{C}.front_left.spring_stiffness_n_m", 0.0), f"{C}.front_left.spring_stiffness_n_m"),
    (_set(f"{C}.rear_right.tire_stiffness_n_m", -208000.0), f"{C}.rear_right.tire_stiffness_n_m"),
    (_set(f"{C}.rear_left.damping_n_s_m", 0.0), f"{C}.rear_left.damping_n_s_m"),
    (_set(f"{C}.front_right.unsprung_mass_kg", 0.0), f"{C}.front_right.unsprung_mass_kg"),
    (_set(f"{C}.front_right.deflection_max_m", -0.01), f"{C}.front_right.deflection_min_m"),
    (_set(f"{C}.front_left.sprung_mass_kg", 315.0), f"{FV}.sprung_mass_kg"),   # sum now 1210 kg
    (_swap_axles, f"{C}.front_left.sprung_mass_kg"),                     # sums, but not where the CG says
    (_set(f"{FV}.cg_from_front_axle_m", 1.2), f"{C}.front_left.sprung_mass_kg"),  # CG moved, corners not
    (_set(f"{C}.front_left.spring_rate_n_m", 1.0), f"{C}.front_left.spring_rate_n_m"),
    (_set(f"{C}.middle_left", {}), f"{C}.middle_left"),
    (_delete(f"{C}.rear_right"), f"{C}.rear_right"),
    (_set(f"{C}.rear_right", 3), f"{C}.rear_right"),
    (_delete(f"{FV}.corners"), f"{FV}.corners"),
    (_set("vehicle", {}), "vehicle"),                                    # a second top-level block
])
def test_bad_file_is_refused_in_one_line_naming_file_and_field(tmp_path: Path, shipped_path: Path, edit: Any,
                                                               field: str) -> None:
    path = _write(tmp_path, shipped_path, edit)
    with pytest.raises(ConfigError) as err:
        load_full_vehicle(path)
    assert err.value.field == field
    message = str(err.value)
    assert str(path) in message and f"'{field}'" in message
    assert "\n" not in message


def test_rounding_within_the_tolerance_is_accepted(tmp_path: Path, shipped_path: Path) -> None:
    # 365 kg against the 364.86 kg the CG implies: 0.14 kg, inside 0.2 % of 1260 kg (2.52 kg).
    def edit(data: dict) -> None:
        corners = data["full_vehicle"]["corners"]
        corners["front_left"]["sprung_mass_kg"] = corners["front_right"]["sprung_mass_kg"] = 365.0
        corners["rear_left"]["sprung_mass_kg"] = corners["rear_right"]["sprung_mass_kg"] = 265.0
    car = load_full_vehicle(_write(tmp_path, shipped_path, edit))
    # The quarter-car view takes the CG's share, not the rounded figure.
    assert corner_vehicle(car, "front_left").sprung_mass_kg == pytest.approx(364.86, abs=0.01)


def test_missing_block_and_unreadable_file(tmp_path: Path) -> None:
    path = tmp_path / "car.yaml"
    path.write_text("vehicle: {}\n")
    with pytest.raises(ConfigError) as err:
        load_full_vehicle(path)
    assert err.value.field == "full_vehicle"
    with pytest.raises(ConfigError) as err:
        load_full_vehicle(tmp_path / "missing.yaml")
    assert err.value.field == "<file>"


@pytest.mark.parametrize("namespaces, problem", [
    (["/front_left", "/front_right", "/rear_left", "/rear_right"], ""),
    (["/car2/front_left", "/car2/front_right", "/car2/rear_left", "/car2/rear_right/"], ""),
    (["/front_left", "/front_right", "/rear_left"], "expected 4 namespaces"),
    (["/front_right", "/front_left", "/rear_left", "/rear_right"], "the front_left corner's namespace"),
    (["front_left", "/front_right", "/rear_left", "/rear_right"], "must be absolute"),
    (["//front_left", "/front_right", "/rear_left", "/rear_right"], "must be absolute"),
    (["/frnt_left", "/front_right", "/rear_left", "/rear_right"], "end in 'front_left'"),
    ("/front_left", "expected 4 namespaces"),
])
def test_corner_namespaces_are_four_absolute_each_ending_in_its_corner(namespaces, problem) -> None:
    from suspension_core.full_vehicle import corner_namespaces_problem, corner_topic

    found = corner_namespaces_problem(namespaces)
    assert (problem in found) if problem else found == ""
    assert corner_topic("/car2/front_left/", "suspension/measurement") == "/car2/front_left/suspension/measurement"
