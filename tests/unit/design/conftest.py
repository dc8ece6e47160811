"""Shared fixtures of the design tests."""
from __future__ import annotations

import pytest

from quarter_car_sim.vehicle import VehicleParameters
from suspension_control.design.weights import UnitConvention, WeightParameters


@pytest.fixture(scope="session")
def vehicle() -> VehicleParameters:
    return VehicleParameters()


@pytest.fixture(scope="session")
def weights_kn() -> WeightParameters:
    """The project's unit convention: lengths in m, forces in kN."""
    return WeightParameters(units=UnitConvention("m", "kN"))
