"""LPV design between the two J_v optima: the linear rho form of design files and its file."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from quarter_car_sim.vehicle import ConfigError, load_yaml_file
from suspension_control.design.controller_file import load_vertex_controllers
from suspension_control.design.criterion import TERM_NAMES, controller_terms, passive_terms
from suspension_control.design.design_config import load_design
from suspension_control.design.hinf_norm import hinf_norm
from suspension_control.design.lmi import VERIFY_RTOL, closed_loop
from suspension_control.design.weights import generalized_plant
from suspension_control.runtime.configuration import build_controller

REPO = Path(__file__).resolve().parents[3]
DESIGN = REPO / "config" / "design" / "lpv_optima.yaml"
VEHICLE = str(REPO / "config" / "vehicle" / "renault_scenic.yaml")
ACC, ZS, ZUS, ZDEF = (TERM_NAMES.index(n) for n in ("I_zs_acc_4_30", "I_zs_0_5", "I_zus_0_20", "I_zdef_0_20"))


def _design(tmp_path: Path, edit) -> Path:
    doc = yaml.safe_load(DESIGN.read_text())
    doc["design"]["vehicle_file"] = VEHICLE
    edit(doc["design"]["scheduling"])
    path = tmp_path / "design.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_linear_rho_form_is_loaded_and_recorded() -> None:
    spec = load_design(DESIGN)
    assert spec.parameters == {"theta": (0.0, 1.0)} and spec.fixed == {}
    assert spec.rho_at({"theta": 0.0}) == pytest.approx((0.8, 1.0))    # road-holding optimum
    assert spec.rho_at({"theta": 1.0}) == pytest.approx((0.15, 0.1))   # comfort optimum
    assert spec.rho_at({"theta": 0.5}) == pytest.approx((0.475, 0.55))
    meta = spec.scheduling_metadata()
    assert meta["linear"]["rho1"] == {"parameter": "theta", "at_min": 0.8, "at_max": 0.15}
    assert meta["linear"]["rho2"] == {"parameter": "theta", "at_min": 1.0, "at_max": 0.1}
    # The other forms record no "linear" entry (their design hashes stay as they were).
    assert "linear" not in load_design(REPO / "config" / "design" / "lpv.yaml").scheduling_metadata()


@pytest.mark.parametrize("edit, field", [
    (lambda s: s["rho1"].update(at_mid=0.5), "design.scheduling.rho1.at_mid"),
    (lambda s: s["rho2"].update(at_max="0.1"), "design.scheduling.rho2.at_max"),
    (lambda s: s["rho2"].update(at_min=True), "design.scheduling.rho2.at_min"),
    (lambda s: s["rho1"].update(at_max=0.0), "design.scheduling.rho1.at_max"),
    (lambda s: s["rho2"].update(at_min=-1.0), "design.scheduling.rho2.at_min"),
    (lambda s: s["rho1"].pop("at_min"), "design.scheduling.rho1.at_min"),
    (lambda s: s.pop("rho2"), "design.scheduling.rho2"),
    (lambda s: s["parameters"].update(theta=[1.0, 0.0]), "design.scheduling.parameters.theta"),
    (lambda s: s["parameters"].update(theta=[0.0, "1"]), "design.scheduling.parameters.theta"),
    (lambda s: s["parameters"].update(rho1=[0.1, 0.9]), "design.scheduling.parameters.theta"),
    (lambda s: s.update(rho1=0.5, rho2=0.5), "design.scheduling.parameters.theta"),
    (lambda s: s.update(rho3={"at_min": 1.0, "at_max": 2.0}), "design.scheduling.rho3"),
])
def test_bad_linear_form_names_the_field(tmp_path: Path, edit, field) -> None:
    path = _design(tmp_path, edit)
    with pytest.raises(ConfigError) as err:
        load_design(path)
    assert err.value.field == field and str(path) in str(err.value)


@pytest.fixture(scope="module")
def shipped():
    return load_vertex_controllers(REPO / "config" / "controllers" / "lpv_optima.yaml")


def test_shipped_file_is_verified_along_theta(shipped) -> None:
    spec = load_design(DESIGN)
    vehicle = shipped.vehicle()
    assert shipped.parameter_names == ("theta",) and shipped.bounds.tolist() == [[0.0, 1.0]]
    assert shipped.metadata["vertex_rho"] == [pytest.approx([0.8, 1.0]), pytest.approx([0.15, 0.1])]
    assert max(shipped.metadata["closed_loop_norms"]) <= shipped.gamma * (1 + VERIFY_RTOL)
    # The plant is affine in theta, so the blended controller keeps the common bound in between.
    for theta in np.linspace(0.0, 1.0, 5):
        k = shipped.blended([theta], form="continuous").as_state_space()
        loop = closed_loop(generalized_plant(vehicle, spec.weights, *spec.rho_at({"theta": theta}),
                                             shipped.c0_n_s_per_m), k)
        assert loop.is_stable()
        assert hinf_norm(loop)[0] <= shipped.gamma * (1 + VERIFY_RTOL)


def test_comfort_end_and_roadholding_end_against_passive(shipped) -> None:
    vehicle = shipped.vehicle()
    passive = passive_terms(vehicle)
    comfort = controller_terms(vehicle, shipped.blended([1.0], "continuous").as_state_space(), shipped.c0_n_s_per_m)
    holding = controller_terms(vehicle, shipped.blended([0.0], "continuous").as_state_space(), shipped.c0_n_s_per_m)
    # theta = min (road-holding optimum's weights): deflection and wheel better than passive.
    assert holding[ZDEF] < passive[ZDEF] and holding[ZUS] < passive[ZUS]
    # theta = max: the low-frequency comfort term beats passive and both comfort terms beat
    # the theta = min end. The acceleration term does NOT beat passive (measured 1.35 x):
    # the common X, Y, gamma is set by the road-holding vertex (docs/design.md).
    assert comfort[ZS] < passive[ZS]
    assert comfort[ACC] < holding[ACC] and comfort[ZS] < holding[ZS]


def test_controller_node_config_schedules_theta_over_0_1() -> None:
    values = load_yaml_file(REPO / "config" / "controller" / "lpv_optima.yaml")["controller_node"]["ros__parameters"]
    setup = build_controller(values, base_dir=REPO)
    strategy = setup.strategy
    assert strategy.vertex_set.parameter_names == ("theta",)
    strategy.compute(0.0, 0.0, 0.0)                      # small deflection: comfort end
    assert strategy.rho == 1.0 and strategy.alpha == pytest.approx([0.0, 1.0])
    strategy.compute(0.9 * setup.vehicle.deflection_max_m, 0.0, 0.0)   # near the bound, no attack filter
    assert strategy.rho == pytest.approx(0.0) and strategy.alpha == pytest.approx([1.0, 0.0])
