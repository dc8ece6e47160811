"""The actuator's bandwidth in the design: the generalized plant, the loops, the criterion, the design files."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from suspension_control.cli.synthesize import main as synthesize_main
from suspension_control.design.criterion import controller_terms, passive_terms
from suspension_control.design.design_config import load_design
from suspension_control.design.discretization_check import compare
from suspension_control.design.hinf_norm import frequency_response
from suspension_control.design.weights import SensorModel, generalized_plant
from suspension_core.controller_file import load_vertex_controllers
from suspension_core.errors import ConfigError
from suspension_core.linear_models import ActuatorLag, actuated_car, quarter_car
from suspension_core.state_space import StateSpace

REPO = Path(__file__).resolve().parents[3]
SENSORS = SensorModel(deflection_washout_hz=1.0, chassis_acceleration=True)


def _u_to_outputs(plant, s: complex) -> np.ndarray:
    """The generalized plant's response from u to [z, y] at the Laplace variable s."""
    ss = plant.as_state_space()
    n_w = plant.B1.shape[1]
    return ss.C @ np.linalg.solve(s * np.eye(ss.A.shape[0]) - ss.A, ss.B[:, n_w:]) + ss.D[:, n_w:]


@pytest.mark.parametrize("lag", [ActuatorLag(20.0), ActuatorLag(12.0, order=2, damping_ratio=0.5)])
def test_the_actuator_multiplies_the_plant_by_its_lag(vehicle, weights_kn, lag: ActuatorLag) -> None:
    """With c0 = 0 the actuator is in series with u, so P_act(s) = P(s) L(s) from u, with
    L(s) = 1 / (s / w + 1) or w^2 / (s^2 + 2 zeta w s + w^2) (derived by hand) for every output
    but W_u u: its poles appear in A, the rest of the plant is the ideal one, and L(0) = 1."""
    ideal = generalized_plant(vehicle, weights_kn, 0.2, 0.2, 0.0, SENSORS)
    plant = generalized_plant(vehicle, weights_kn, 0.2, 0.2, 0.0, SENSORS, lag)
    assert plant.A.shape[0] == ideal.A.shape[0] + lag.order
    w = 2 * math.pi * lag.bandwidth_hz
    if lag.order == 1:
        poles = [-w]
    else:
        z = lag.damping_ratio
        poles = [complex(-z * w, w * math.sqrt(1 - z * z)), complex(-z * w, -w * math.sqrt(1 - z * z))]
    eig = np.linalg.eigvals(plant.A)
    for pole in poles:
        assert np.min(np.abs(eig - pole)) < 1e-9 * w
    for f_hz in (0.0, 1.0, 8.0, 30.0):
        s = 2j * math.pi * f_hz
        gain = 1.0 / (s / w + 1.0) if lag.order == 1 else w * w / (s * s + 2 * lag.damping_ratio * w * s + w * w)
        ref, got = _u_to_outputs(ideal, s), _u_to_outputs(plant, s)
        # z3 = W_u u weighs the command itself; every other output sees the force.
        lagged = [row for row in range(ref.shape[0]) if row != 2]
        assert np.allclose(got[lagged], ref[lagged] * gain, rtol=1e-9, atol=1e-12 * np.max(np.abs(ref)))
        assert got[2] == pytest.approx(ref[2], rel=1e-12)
    # The plant's other blocks are unchanged: w enters as before, the weights read the same outputs.
    assert np.allclose(plant.D12, ideal.D12) and np.allclose(plant.D21, ideal.D21) and not np.any(plant.D22)


def test_the_actuator_carries_the_whole_request(vehicle) -> None:
    """F = L(s) (u - c0 z_def'): at DC the actuated car is the car with damper c0; a very fast
    actuator is the ideal one; a 20 Hz one leaves the force 45 degrees behind at 20 Hz."""
    car = quarter_car(vehicle, 1500.0)
    slow, fast = actuated_car(vehicle, 1500.0, ActuatorLag(20.0)), actuated_car(vehicle, 1500.0, ActuatorLag(1e5))
    assert not np.any(slow.D[:, 1]) and not np.any(fast.D[:, 1])  # strictly proper in u: no z_s'' feedthrough
    dc = np.array([0.0])
    assert np.allclose(frequency_response(slow, dc), frequency_response(car, dc), rtol=1e-9, atol=1e-12)
    w = 2 * math.pi * np.array([0.5, 2.0, 10.0])
    assert np.allclose(frequency_response(fast, w), frequency_response(car, w), rtol=1e-3, atol=1e-12)
    assert passive_terms(vehicle, ActuatorLag(1e5)) == pytest.approx(passive_terms(vehicle), rel=1e-4)
    # The lag's force at its corner: |L| = 1/sqrt(2), phase -45 degrees.
    lag = ActuatorLag(20.0).state_space()
    g = frequency_response(lag, np.array([2 * math.pi * 20.0]))[0, 0, 0]
    assert abs(g) == pytest.approx(1 / math.sqrt(2)) and math.degrees(np.angle(g)) == pytest.approx(-45.0)


def test_a_20_hz_design_recovers_part_of_what_the_bandwidth_costs() -> None:
    """In the same run: today's comfort design through a 20 Hz actuator against the one designed for it."""
    ideal = load_vertex_controllers(REPO / "config" / "controllers" / "lti_comfort.yaml")
    lagged = load_vertex_controllers(REPO / "config" / "controllers" / "lti_comfort_20hz.yaml")
    act = ActuatorLag.from_metadata(lagged.metadata)
    assert act == ActuatorLag(20.0, order=1) and ActuatorLag.from_metadata(ideal.metadata) is None
    vehicle = ideal.vehicle()
    passive = passive_terms(vehicle)
    as_designed = controller_terms(vehicle, ideal.vertices[0].continuous, ideal.c0_n_s_per_m, ideal.inputs) / passive
    through = controller_terms(vehicle, ideal.vertices[0].continuous, ideal.c0_n_s_per_m, ideal.inputs, act) / passive
    designed = controller_terms(vehicle, lagged.vertices[0].continuous, lagged.c0_n_s_per_m, lagged.inputs,
                                act) / passive
    # Acceleration and z_s: the bandwidth costs, the 20 Hz design gives some of it back.
    assert through[0] > as_designed[0] + 0.15 and designed[0] < through[0] - 0.01
    assert designed[1] < through[1] - 0.01 and designed[1] < 0.5
    # The discretization check closes the loop through the same actuator (sampled with the car).
    check = compare(lagged, np.array([0.0]))
    assert check["max_spectral_radius"]["blend_discrete"] < 1.0
    assert max(check["max_term_change"]["blend_discrete"].values()) < 0.01


def _design_with(tmp_path: Path, actuator) -> Path:
    data = yaml.safe_load((REPO / "config" / "design" / "lti_comfort_20hz.yaml").read_text())
    data["design"]["vehicle_file"] = str(REPO / "config" / "vehicle" / "renault_scenic.yaml")
    data["design"]["actuator"] = actuator
    path = tmp_path / "d.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("actuator, field", [({"bandwidth_hz": 0.0}, "design.actuator.bandwidth_hz"),
                                             ({"bandwidth_hz": -5.0}, "design.actuator.bandwidth_hz"),
                                             ({"bandwidth_hz": 20.0, "order": 3}, "design.actuator.order"),
                                             ({"bandwidth_hz": 20.0, "lag": 1}, "design.actuator.lag"),
                                             ({"order": 1}, "design.actuator.bandwidth_hz")])
def test_a_bad_actuator_is_refused_naming_the_field(tmp_path: Path, actuator, field: str) -> None:
    path = _design_with(tmp_path, actuator)
    with pytest.raises(ConfigError) as info:
        load_design(path)
    assert info.value.field == field and str(path) in str(info.value)


def test_the_design_file_option_reaches_the_plant(tmp_path: Path) -> None:
    spec = load_design(_design_with(tmp_path, {"bandwidth_hz": 15.0, "order": 2, "damping_ratio": 0.6}))
    assert spec.actuator == ActuatorLag(15.0, 2, 0.6)
    assert spec.plant_at({}).A.shape[0] == 6 + 2 + SENSORS.n_filter_states
    assert load_design(REPO / "config" / "design" / "lti_comfort.yaml").actuator is None


def test_without_the_option_the_shipped_file_is_regenerated_byte_for_byte(tmp_path: Path) -> None:
    out = tmp_path / "k.yaml"
    assert synthesize_main([str(REPO / "config" / "design" / "lti_comfort.yaml"), "--output", str(out)]) == 0
    assert out.read_bytes() == (REPO / "config" / "controllers" / "lti_comfort.yaml").read_bytes()


def test_the_actuator_lag_refuses_bad_values() -> None:
    for kwargs in ({"bandwidth_hz": 0.0}, {"bandwidth_hz": math.inf}, {"bandwidth_hz": 1.0, "order": 0},
                   {"bandwidth_hz": 1.0, "order": 2, "damping_ratio": 0.0}):
        with pytest.raises(ValueError, match="actuator\\."):
            ActuatorLag(**kwargs)
    assert isinstance(ActuatorLag(5.0).state_space(), StateSpace)


def test_a_damping_ratio_for_a_first_order_lag_is_refused_as_the_plant_refuses_it(tmp_path) -> None:
    with pytest.raises(ConfigError, match="design.actuator.damping_ratio.*second-order"):
        load_design(_design_with(tmp_path, {"bandwidth_hz": 20.0, "order": 1, "damping_ratio": 0.7}))
