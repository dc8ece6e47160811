"""Corner vehicle files: ``vehicle: {corner_of, corner}`` gives a corner of the full vehicle as the quarter car,
through the one loader (load_vehicle); bad input refused in one line naming the file and the field."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from suspension_core.errors import ConfigError
from suspension_core.full_vehicle import corner_vehicle, load_full_vehicle
from suspension_core.vehicle import load_vehicle


@pytest.mark.parametrize("axle, corner, sprung_mass_kg", [("front", "front_left", 364.86),
                                                          ("rear", "rear_left", 265.14)])
def test_shipped_corner_files_are_the_full_vehicles_corners(config_dir: Path, axle: str, corner: str,
                                                           sprung_mass_kg: float) -> None:
    full = load_full_vehicle(config_dir / "vehicle" / "renault_scenic_full.yaml")
    vehicle = load_vehicle(config_dir / "vehicle" / f"renault_scenic_full_{axle}.yaml")
    assert vehicle == corner_vehicle(full, corner)
    assert vehicle.sprung_mass_kg == pytest.approx(sprung_mass_kg, abs=0.01)
    assert vehicle.name == f"renault_scenic_full_{corner}"
    # The right corner of the axle is the same quarter car (the car is symmetric left to right).
    mirror = corner_vehicle(full, corner.replace("left", "right"))
    assert vehicle.to_dict() | {"name": ""} == mirror.to_dict() | {"name": ""}


def _car_folder(tmp_path: Path, config_dir: Path, name: str = "other_car") -> Path:
    """A folder with a full-vehicle file (renamed ``name``) beside a front corner file naming it."""
    folder = tmp_path / "cars"
    folder.mkdir()
    text = (config_dir / "vehicle" / "renault_scenic_full.yaml").read_text()
    assert "name: renault_scenic_full\n" in text
    (folder / "renault_scenic_full.yaml").write_text(text.replace("name: renault_scenic_full\n", f"name: {name}\n"))
    shutil.copy(config_dir / "vehicle" / "renault_scenic_full_front.yaml", folder / "front.yaml")
    return folder


def test_corner_of_is_found_beside_the_file_first(tmp_path: Path, config_dir: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    folder = _car_folder(tmp_path, config_dir)
    # The working folder and the repository root hold a renault_scenic_full.yaml too: the file's folder wins.
    monkeypatch.chdir(config_dir / "vehicle")
    monkeypatch.setenv("SUSPENSION_ROOT", str(config_dir.parent))
    assert load_vehicle(folder / "front.yaml").name == "other_car_front_left"
    # An absolute corner_of is used as is.
    (tmp_path / "abs.yaml").write_text(
        f"vehicle: {{corner_of: {folder / 'renault_scenic_full.yaml'}, corner: rear_right}}\n")
    assert load_vehicle(tmp_path / "abs.yaml").name == "other_car_rear_right"


@pytest.mark.parametrize("block, field, words", [
    ("{corner_of: renault_scenic_full.yaml, corner: front_middle}", "vehicle.corner", "front_left"),
    ("{corner_of: renault_scenic_full.yaml}", "vehicle.corner", "missing"),
    ("{corner_of: renault_scenic_full.yaml, corner: front_left, sprung_mass_kg: 300.0}",
     "vehicle.sprung_mass_kg", "give only corner_of and corner"),
    ("{corner_of: '', corner: front_left}", "vehicle.corner_of", "non-empty"),
    ("{corner_of: nowhere.yaml, corner: front_left}", "vehicle.corner_of", "nowhere.yaml"),
])
def test_bad_corner_file_is_refused_naming_file_and_field(tmp_path: Path, config_dir: Path, block: str, field: str,
                                                          words: str) -> None:
    folder = _car_folder(tmp_path, config_dir)
    path = folder / "front.yaml"
    path.write_text(f"vehicle: {block}\n")
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    assert err.value.field == field and words in err.value.problem
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_an_invalid_full_vehicle_is_refused_naming_both_files(tmp_path: Path, config_dir: Path) -> None:
    folder = _car_folder(tmp_path, config_dir)
    full = folder / "renault_scenic_full.yaml"
    # A front corner copied from the rear: the masses no longer agree with the centre of gravity.
    text = full.read_text()
    assert text.count("sprung_mass_kg: 364.9 ") == 2
    full.write_text(text.replace("sprung_mass_kg: 364.9 ", "sprung_mass_kg: 265.1 ", 1))
    with pytest.raises(ConfigError) as err:
        load_vehicle(folder / "front.yaml")
    message = str(err.value)
    assert err.value.field.startswith("full_vehicle.") and err.value.field.endswith("sprung_mass_kg")
    assert str(folder / "front.yaml") in message and str(full) in message and "\n" not in message
    # A quarter-car file is not a full vehicle.
    (folder / "quarter.yaml").write_text((config_dir / "vehicle" / "renault_scenic.yaml").read_text())
    (folder / "front.yaml").write_text("vehicle: {corner_of: quarter.yaml, corner: front_left}\n")
    with pytest.raises(ConfigError) as err:
        load_vehicle(folder / "front.yaml")
    assert err.value.field == "full_vehicle" and "quarter.yaml" in str(err.value)
