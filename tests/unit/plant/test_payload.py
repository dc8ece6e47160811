"""Payload scenarios: the ramp, the static sag of both backends, the measured acceleration, validation."""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from quarter_car_sim.plant import make_backend
from quarter_car_sim.roads import FlatRoad
from quarter_car_sim.scenario import load_scenario
from suspension_core.errors import ConfigError
from suspension_core.payload import Payload, payload_from_mapping
from suspension_core.vehicle import VehicleParameters

REPO = Path(__file__).resolve().parents[3]
CAR = VehicleParameters()
G = CAR.gravity_m_s2
BACKENDS = ["two_dof", pytest.param("mujoco", marks=pytest.mark.skipif(
    importlib.util.find_spec("mujoco") is None, reason="mujoco not installed"))]
#: Static sag against the linear 2-DOF value m g / k: 2-DOF exact (RK4), MuJoCo within the
#: linkage's effects (measured +0.23 % with config/vehicle/mujoco_geometry.yaml).
SAG_TOLERANCE = {"two_dof": 0.005, "mujoco": 0.02}


def test_ramp_is_a_half_cosine_from_start_over_ramp_time() -> None:
    payload = Payload(mass_kg=100.0, start_time_s=1.0, ramp_time_s=2.0)
    assert payload.load_fraction(0.0) == 0.0 and payload.load_fraction(1.0) == 0.0
    assert payload.load_fraction(2.0) == pytest.approx(0.5) and payload.load_fraction(3.0) == 1.0
    assert payload.load_fraction(9.0) == 1.0
    t = np.linspace(1.0, 3.0, 2001)
    fraction = np.array([payload.load_fraction(x) for x in t])
    np.testing.assert_allclose(fraction, 0.5 * (1.0 - np.cos(np.pi * (t - 1.0) / 2.0)), atol=1e-15)
    assert np.all(np.diff(fraction) >= 0.0)
    slope = np.diff(fraction) / np.diff(t)
    assert slope[0] < 1e-3 and slope[-1] < 1e-3                      # smooth: no kink at either end
    assert np.max(slope) == pytest.approx(math.pi / 4.0, rel=1e-4)   # pi / (2 T) in the middle
    assert payload.force_n(3.5, G) == -100.0 * G and payload.force_n(0.5, G) == 0.0
    step = Payload(mass_kg=50.0, start_time_s=1.0)                   # ramp 0: an ideal step at start
    assert step.force_n(0.999999, G) == 0.0 and step.force_n(1.0, G) == -50.0 * G


@pytest.mark.parametrize("backend_name", BACKENDS)
def test_passive_car_settles_at_the_static_sag_under_100_kg(backend_name: str) -> None:
    payload = Payload(mass_kg=100.0, start_time_s=0.2, ramp_time_s=0.5)
    plant = make_backend(backend_name, CAR, FlatRoad(), passive_damper=True, payload=payload)
    states = [plant.reset()]
    for _ in range(6000):
        states.append(plant.step(0.0))
    assert states[0].deflection_m == pytest.approx(0.0, abs=1e-9)      # unloaded equilibrium at t = 0
    last = states[-1000:]                                              # the last second
    deflection = np.mean([s.deflection_m for s in last])
    sag = 100.0 * G / CAR.spring_stiffness_n_m                         # 33.25 mm
    assert deflection == pytest.approx(-sag, rel=SAG_TOLERANCE[backend_name])
    sprung = np.mean([s.sprung_height_m for s in last])
    expected_sprung = -100.0 * G * (1.0 / CAR.spring_stiffness_n_m + 1.0 / CAR.tire_stiffness_n_m)
    assert sprung == pytest.approx(expected_sprung, rel=SAG_TOLERANCE[backend_name])
    tire = np.mean([s.tire_force_n for s in last])
    assert tire == pytest.approx((CAR.sprung_mass_kg + CAR.unsprung_mass_kg + 100.0) * G, rel=1e-4)
    assert abs(np.mean([s.sprung_accel_m_s2 for s in last])) < 1e-3  # at rest again


@pytest.mark.parametrize("backend_name", BACKENDS)
def test_measured_chassis_acceleration_includes_the_payload_force(backend_name: str) -> None:
    """A 100 kg step load at t = 0.5 s: z_s'' = -m g / m_s at once (2-DOF exactly; MuJoCo
    a little less, the chassis and the arms share the slide)."""
    plant = make_backend(backend_name, CAR, FlatRoad(), passive_damper=True,
                         payload=Payload(mass_kg=100.0, start_time_s=0.5))
    plant.reset()
    states = [plant.step(0.0) for _ in range(500)]
    assert states[-2].time_s == pytest.approx(0.499) and abs(states[-2].sprung_accel_m_s2) < 1e-3
    assert states[-1].time_s == pytest.approx(0.5)
    assert states[-1].sprung_accel_m_s2 == pytest.approx(-100.0 * G / CAR.sprung_mass_kg,
                                                         rel=1e-12 if backend_name == "two_dof" else 0.02)


def test_without_payload_the_plant_is_unchanged() -> None:
    plain = make_backend("two_dof", CAR, FlatRoad(), passive_damper=True)
    empty = make_backend("two_dof", CAR, FlatRoad(), passive_damper=True, payload=Payload(mass_kg=0.0))
    for plant in (plain, empty):
        plant.reset()
        state = [plant.step(0.0) for _ in range(100)][-1]
        assert state.deflection_m == 0.0 and state.sprung_accel_m_s2 == 0.0


def test_payload_scenario_file() -> None:
    scenario = load_scenario(REPO / "config" / "scenarios" / "payload_100kg.yaml")
    assert scenario.payload == Payload(mass_kg=100.0, start_time_s=1.0, ramp_time_s=2.0)
    assert scenario.road.kind == "flat" and scenario.duration_s == 10.0
    assert load_scenario(REPO / "config" / "scenarios" / "step_reference.yaml").payload is None


@pytest.mark.parametrize("payload, field, problem", [
    ({"mass_kg": -100.0}, "scenario.payload.mass_kg", ">= 0"),
    ({"mass_kg": float("nan")}, "scenario.payload.mass_kg", "finite number"),
    ({"mass_kg": float("inf")}, "scenario.payload.mass_kg", "finite number"),
    ({"mass_kg": "heavy"}, "scenario.payload.mass_kg", "finite number"),
    ({"start_time_s": 1.0}, "scenario.payload.mass_kg", "required"),
    ({"mass_kg": 100.0, "start_time_s": -1.0}, "scenario.payload.start_time_s", ">= 0"),
    ({"mass_kg": 100.0, "ramp_time_s": -0.5}, "scenario.payload.ramp_time_s", ">= 0"),
    ({"mass_kg": 100.0, "ramp_s": 2.0}, "scenario.payload.ramp_s", "unknown field"),
    ([100.0], "scenario.payload", "expected a mapping"),
])
def test_payload_errors_name_file_and_field(tmp_path: Path, payload, field: str, problem: str) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"scenario": {"duration_s": 1.0, "road": {"type": "flat"}, "payload": payload}}))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == field and problem in info.value.problem and str(path) in str(info.value)


def test_payload_from_mapping_defaults() -> None:
    assert payload_from_mapping({"mass_kg": 80}) == Payload(mass_kg=80.0, start_time_s=0.0, ramp_time_s=0.0)
