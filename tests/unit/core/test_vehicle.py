"""The vehicle YAML loader: defaults, and bad input named by file and field."""
from pathlib import Path

import pytest

from suspension_core.errors import ConfigError
from suspension_core.vehicle import VehicleParameters, load_vehicle


def test_shipped_vehicle_matches_renault_scenic(config_dir: Path) -> None:
    params = load_vehicle(config_dir / "vehicle" / "renault_scenic.yaml")
    assert params == VehicleParameters()
    assert params.sprung_mass_kg == 315.0 and params.tire_stiffness_n_m == 208000.0


@pytest.mark.parametrize(
    "body, field",
    [
        ("vehicle: {sprung_mass_kg: -1}", "vehicle.sprung_mass_kg"),
        ("vehicle: {damping_n_s_m: .nan}", "vehicle.damping_n_s_m"),
        ("vehicle: {spring_stiffnes_n_m: 1}", "vehicle.spring_stiffnes_n_m"),
        ("vehicle: {deflection_min_m: 0.01}", "vehicle.deflection_min_m"),
        ("vehicle: [1, 2", "<yaml>"),
        ("other: {}", "vehicle"),
    ],
)
def test_bad_vehicle_file_names_field(tmp_path: Path, body: str, field: str) -> None:
    path = tmp_path / "car.yaml"
    path.write_text(body)
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    assert err.value.field == field
    assert str(path) in str(err.value)
