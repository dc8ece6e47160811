"""Shared fixtures of the design tests."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import pytest
import yaml

from suspension_control.design.weights import UnitConvention, WeightParameters
from suspension_core.vehicle import VehicleParameters


@pytest.fixture(scope="session")
def vehicle() -> VehicleParameters:
    return VehicleParameters()


@pytest.fixture(scope="session")
def weights_kn() -> WeightParameters:
    """The project's unit convention: lengths in m, forces in kN."""
    return WeightParameters(units=UnitConvention("m", "kN"))


REPO = Path(__file__).resolve().parents[3]
VEHICLE = str(REPO / "config" / "vehicle" / "renault_scenic.yaml")


def _edited_design(tmp_path: Path, name: str, edit: Callable[[dict], object]) -> Path:
    """``config/design/<name>.yaml`` with ``edit`` applied to its ``design:`` mapping, in tmp_path."""
    doc = yaml.safe_load((REPO / "config" / "design" / f"{name}.yaml").read_text())
    doc["design"]["vehicle_file"] = VEHICLE
    edit(doc["design"])
    path = tmp_path / "design.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="session")
def edited_design() -> Callable[[Path, str, Callable[[dict], object]], Path]:
    """``f(tmp_path, name, edit)``: a shipped design file edited (see :func:`_edited_design`)."""
    return _edited_design
