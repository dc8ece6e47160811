"""The full vehicle's corner controllers (config/nodes/controller/full_vehicle/): each params file is the quarter
car's on its axle's corner vehicle and design, in lockstep, with the relative default topics, and builds."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from suspension_control.runtime.configuration import PARAMETERS, build_controller
from suspension_control.runtime.strategies import HinfStrategy, PassiveStrategy
from suspension_core.controller_file import load_vertex_controllers
from suspension_core.full_vehicle import corner_vehicle, load_full_vehicle
from suspension_core.parameters import check_value

REPO = Path(__file__).resolve().parents[3]
CONTROLLERS = REPO / "config" / "nodes" / "controller"
STRATEGIES = {"passive": PassiveStrategy, "lti_comfort": HinfStrategy, "lpv": HinfStrategy}
AXLE_CORNERS = {"front": "front_left", "rear": "rear_left"}
TOPICS = ("measurement_topic", "command_topic", "status_topic")
#: What a corner's file changes from the quarter car's (the topics: left to their relative defaults).
CHANGED = {"vehicle_file", "controller_file", "mode", *TOPICS}


def ros_parameters(path: Path, key: str) -> dict:
    data = yaml.safe_load(path.read_text())
    assert list(data) == [key], path
    return data[key]["ros__parameters"]


def test_the_default_topics_are_relative_so_a_namespace_moves_them() -> None:
    for name in TOPICS:
        default = PARAMETERS[name].default
        assert default.startswith("suspension/"), (name, default)


@pytest.mark.parametrize("axle", sorted(AXLE_CORNERS))
@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_corner_params_file_builds_its_axles_controller(axle: str, name: str) -> None:
    values = ros_parameters(CONTROLLERS / "full_vehicle" / f"{axle}_{name}.yaml", "/**")
    for key, value in values.items():   # types exactly as declared: ROS refuses 3000 for a double
        assert key in PARAMETERS, key
        assert type(value) is type(PARAMETERS[key].default), (key, value)
        assert check_value(PARAMETERS[key], value) is None, key
    assert values["mode"] == "lockstep" and not set(TOPICS) & set(values)
    assert values["vehicle_file"] == f"config/vehicle/renault_scenic_full_{axle}.yaml"
    quarter = ros_parameters(CONTROLLERS / f"{name}.yaml", "controller_node")
    assert {k: v for k, v in values.items() if k not in CHANGED} == {
        k: v for k, v in quarter.items() if k not in CHANGED}

    setup = build_controller(values)
    assert isinstance(setup.strategy, STRATEGIES[name])
    full = load_full_vehicle(REPO / "config" / "vehicle" / "renault_scenic_full.yaml")
    assert setup.vehicle == corner_vehicle(full, AXLE_CORNERS[axle])
    if name == "passive":
        assert "controller_file" not in values
        return
    assert values["controller_file"] == f"config/controllers/full_vehicle/{axle}_{name}.yaml"
    # The controller was designed on this axle's corner, not the quarter car or the other axle.
    assert load_vertex_controllers(setup.controller_path).vehicle() == setup.vehicle
