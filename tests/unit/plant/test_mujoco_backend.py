"""The MuJoCo double-wishbone backend: static equilibrium, contact, end stops, bad geometry."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("mujoco")

from quarter_car_sim.models.corner_geometry import load_corner_geometry  # noqa: E402
from quarter_car_sim.models.linkage import LinkageTable, solve_linkage  # noqa: E402
from quarter_car_sim.models.mujoco_backend import MujocoBackend  # noqa: E402
from quarter_car_sim.plant import PlantBackend, make_backend  # noqa: E402
from quarter_car_sim.roads import StepRoad  # noqa: E402
from suspension_core.errors import ConfigError  # noqa: E402
from suspension_core.tables import load_suspension_tables  # noqa: E402
from suspension_core.vehicle import VehicleParameters  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
GEOMETRY = REPO / "config" / "vehicle" / "mujoco_geometry.yaml"
TABLES = REPO / "config" / "vehicle" / "suspension_tables.yaml"
VEHICLE = VehicleParameters()


class FlatRoad:
    def __init__(self, height_m: float = 0.0) -> None:
        self.h = height_m

    def height_m(self, time_s: float) -> float:
        return self.h

    def velocity_m_s(self, time_s: float) -> float:
        return 0.0


def test_factory_builds_it_and_it_starts_at_static_equilibrium() -> None:
    backend = make_backend("mujoco", VEHICLE, FlatRoad(0.012), passive_damper=True, tables=str(TABLES))
    assert isinstance(backend, MujocoBackend) and isinstance(backend, PlantBackend)
    assert (backend.travel_min_m, backend.travel_max_m) == (-0.09, 0.05)
    state = backend.reset()
    assert state.time_s == 0.0 and state.deflection_m == pytest.approx(0.0, abs=1e-9)
    assert state.sprung_height_m == pytest.approx(0.012) and state.road_height_m == pytest.approx(0.012)
    weight = (VEHICLE.sprung_mass_kg + VEHICLE.unsprung_mass_kg) * VEHICLE.gravity_m_s2
    assert state.tire_force_n == pytest.approx(weight, rel=1e-3) and state.wheel_in_contact
    for _ in range(1000):  # 1 s at rest: no drift, it really is the equilibrium
        state = backend.step(0.0)
    assert state.time_s == pytest.approx(1.0)
    assert abs(state.deflection_m) < 2e-5 and abs(state.sprung_height_m - 0.012) < 2e-5
    assert abs(state.sprung_accel_m_s2) < 1e-3
    assert backend.loop_closure_error_m() < 1e-6


def test_static_tire_deflection_is_weight_over_kt_and_preload_carries_the_body() -> None:
    backend = MujocoBackend(VEHICLE, FlatRoad())
    backend.reset()
    d, m = backend.data, backend.model
    weight = (VEHICLE.sprung_mass_kg + VEHICLE.unsprung_mass_kg) * VEHICLE.gravity_m_s2
    penetration = -float(d.contact.dist[0])
    assert penetration == pytest.approx(weight / VEHICLE.tire_stiffness_n_m, rel=1e-6)
    # The spring preload at the wheel carries the body and part of the arms (partly sprung).
    assert VEHICLE.sprung_mass_kg * VEHICLE.gravity_m_s2 < backend.static_wheel_preload_n < weight
    # The unsprung parts total m_us.
    names = ("wheel", "upright", "lower_arm", "upper_arm")
    total = sum(m.body_mass[m.body(name).id] for name in names)
    assert total == pytest.approx(VEHICLE.unsprung_mass_kg)
    assert m.body_mass[m.body("chassis").id] == pytest.approx(VEHICLE.sprung_mass_kg)


def test_force_is_referred_to_the_wheel_through_the_motion_ratio() -> None:
    backend = MujocoBackend(VEHICLE, FlatRoad())
    backend.reset()
    inv_mr = backend.linkage.lookup(0.0)[2]
    assert 0.5 < 1.0 / inv_mr < 0.9  # strut travel / wheel travel
    strut0 = backend.data.ctrl[0]
    backend.step(1000.0)  # 1 kN at the wheel pushes the body up
    backend.step(1000.0)
    # After two samples the strut carries the preload plus 1 kN / MR (a little spring change).
    assert backend.data.ctrl[0] - strut0 == pytest.approx(1000.0 * inv_mr, rel=0.02)
    state = backend.step(1000.0)
    assert state.deflection_rate_m_s > 0.0 and state.sprung_accel_m_s2 > 0.0
    # Quasi-static: u = k z_def at the wheel after the transient (active car, small tire damping: wait).
    backend_slow = MujocoBackend(VEHICLE, FlatRoad(), passive_damper=True)
    backend_slow.reset()
    for _ in range(3000):
        state = backend_slow.step(500.0)
    assert state.deflection_m == pytest.approx(500.0 / VEHICLE.spring_stiffness_n_m, rel=0.03)


def test_wheel_moves_on_an_arc_with_camber_and_track_change() -> None:
    geometry = load_corner_geometry(GEOMETRY)
    table = LinkageTable(geometry)
    bump = table.angle_for_deflection(-0.05)
    rebound = table.angle_for_deflection(0.05)
    camber = np.interp([bump, rebound], table.angle_rad, table.camber_rad)
    track = np.interp([bump, rebound], table.angle_rad, table.track_change_m)
    assert math.degrees(camber[0]) < -0.5  # negative camber gain in bump
    assert np.all(np.abs(track) > 1e-3) and np.all(np.abs(track) < 0.02)
    # MuJoCo's kinematics agree with the closed-form solution at a bump position.
    backend = MujocoBackend(VEHICLE, FlatRoad())
    backend.reset()
    pose = solve_linkage(geometry, bump)
    d, m = backend.data, backend.model
    d.qpos[m.joint("lower_arm_pivot").qposadr[0]] = bump
    d.qpos[m.joint("lower_ball_joint").qposadr[0]] = pose.upright_rad - bump
    d.qpos[m.joint("upper_arm_pivot").qposadr[0]] = pose.upper_arm_rad
    import mujoco

    mujoco.mj_kinematics(m, d)
    chassis = d.xpos[m.body("chassis").id]
    wheel = d.xpos[m.body("wheel").id]
    assert wheel[1] - chassis[1] == pytest.approx(pose.wheel_centre_m[0], abs=1e-9)
    assert wheel[2] - chassis[2] == pytest.approx(pose.wheel_centre_m[1], abs=1e-9)
    mujoco.mj_forward(m, d)
    assert backend.loop_closure_error_m() < 1e-9


def test_wheel_leaves_the_road_and_comes_back() -> None:
    backend = MujocoBackend(VEHICLE, StepRoad(time_s=0.1, height_m=-0.06), passive_damper=True)
    backend.reset()
    states = [backend.step(0.0) for _ in range(3000)]
    airborne = [s for s in states if not s.wheel_in_contact]
    assert len(airborne) > 10 and all(s.tire_force_n == 0.0 for s in airborne)
    assert states[-1].tire_force_n == pytest.approx(
        (VEHICLE.sprung_mass_kg + VEHICLE.unsprung_mass_kg) * VEHICLE.gravity_m_s2, rel=2e-3)
    assert states[-1].wheel_in_contact
    assert states[-1].sprung_height_m == pytest.approx(-0.06, abs=2e-3)


def test_end_stop_holds_the_travel_bound_with_the_tables() -> None:
    tables = load_suspension_tables(TABLES)
    # An ideal 10 cm step up hits the bump stop at about 7 m/s (active car, no damper).
    backend = MujocoBackend(VEHICLE, StepRoad(time_s=0.05, height_m=0.10), tables=tables)
    backend.reset()
    states = [backend.step(0.0) for _ in range(600)]
    deflections = np.array([s.deflection_m for s in states])
    assert any(s.at_end_stop for s in states)
    assert deflections.min() < VEHICLE.deflection_min_m
    # The joint limits hold both bounds within 4 mm (a stiff, slightly soft stop).
    assert deflections.min() > VEHICLE.deflection_min_m - 0.004
    assert deflections.max() < VEHICLE.deflection_max_m + 0.004
    assert np.all(np.isfinite(deflections))


def test_bad_force_and_options_are_refused() -> None:
    backend = MujocoBackend(VEHICLE, FlatRoad())
    backend.reset()
    with pytest.raises(ValueError, match="force_n"):
        backend.step(float("nan"))
    with pytest.raises(TypeError):
        MujocoBackend(VEHICLE, FlatRoad(), substeps=3)  # type: ignore[call-arg]
    with pytest.raises(ValueError, match="timestep_s"):
        MujocoBackend(VEHICLE, FlatRoad(), timestep_s=0.01)


def _bad_geometry(tmp_path: Path, mutate) -> Path:
    data = yaml.safe_load(GEOMETRY.read_text())
    mutate(data["mujoco_quarter_car"])
    path = tmp_path / "geometry.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda g: g["unsprung_mass_fractions"].update(wheel=0.9), "mujoco_quarter_car.unsprung_mass_fractions"),
        (lambda g: g["tire"].update(radius_m=-0.3), "mujoco_quarter_car.tire.radius_m"),
        (lambda g: g["tire"].update(contact_impedance=0.9), "mujoco_quarter_car.tire.contact_impedance"),
        (lambda g: g["simulation"].update(loop_closure_time_constant_s=0.001),
         "mujoco_quarter_car.simulation.loop_closure_time_constant_s"),
        (lambda g: g["linkage"].update(upper_arm_outer_m=[0.64]), "mujoco_quarter_car.linkage.upper_arm_outer_m"),
        (lambda g: g["linkage"].update(lower_arm_outer_m=[0.10, -0.15]), "mujoco_quarter_car.linkage"),
        (lambda g: g["tire"].pop("friction_coefficient"), "mujoco_quarter_car.tire.friction_coefficient"),
        (lambda g: g.update(extra=1), "mujoco_quarter_car.extra"),
    ],
)
def test_bad_geometry_names_file_and_field(tmp_path: Path, mutate, field: str) -> None:
    path = _bad_geometry(tmp_path, mutate)
    with pytest.raises(ConfigError) as err:
        MujocoBackend(VEHICLE, FlatRoad(), geometry_file=path)
    assert err.value.field == field and str(path) in str(err.value)


def test_lateral_tire_force_follows_the_scrub_and_stays_in_the_friction_cone() -> None:
    backend = MujocoBackend(VEHICLE, StepRoad(time_s=0.05, height_m=-0.04), passive_damper=True)
    backend.reset()
    assert abs(backend.tire_lateral_force_n()) < 1.0  # no side force at rest
    lateral, normal = [], []
    for _ in range(400):
        state = backend.step(0.0)
        lateral.append(backend.tire_lateral_force_n())
        normal.append(state.tire_force_n)
    lateral, normal = np.array(lateral), np.array(normal)
    assert np.abs(lateral).max() > 100.0  # the wheel scrubs as it moves on its arc
    assert np.all(np.abs(lateral) <= 1.0 * normal + 1e-6)  # mu = 1
    assert np.all(lateral[normal == 0.0] == 0.0)


def test_nonlinear_damper_is_asymmetric_in_the_multibody_model() -> None:
    tables = load_suspension_tables(TABLES)

    def overshoot(height: float, tables) -> float:
        backend = MujocoBackend(VEHICLE, StepRoad(time_s=0.05, height_m=height), passive_damper=True, tables=tables)
        backend.reset()
        return max((backend.step(0.0).sprung_height_m - height) / height for _ in range(1000))

    # 1 cm steps keep the tire on the road: the linear car answers (almost) antisymmetrically...
    linear_up, linear_down = overshoot(0.01, None), overshoot(-0.01, None)
    assert linear_up == pytest.approx(linear_down, rel=0.03)
    # ...the table damper, firmer in rebound, does not.
    table_up, table_down = overshoot(0.01, tables), overshoot(-0.01, tables)
    assert abs(table_up - table_down) > 0.05 * abs(linear_up)


def test_any_tables_object_with_the_two_methods_works() -> None:
    class LinearTables:  # duck-typed, with an offset that the backend must remove
        def spring_force_n(self, deflection_m: float) -> float:
            return 100.0 + VEHICLE.spring_stiffness_n_m * deflection_m

        def damper_force_n(self, rate_m_s: float) -> float:
            return VEHICLE.damping_n_s_m * rate_m_s

    road = StepRoad(time_s=0.05, height_m=0.01)
    duck = MujocoBackend(VEHICLE, road, passive_damper=True, tables=LinearTables())
    linear = MujocoBackend(VEHICLE, road, passive_damper=True)
    duck.reset()
    linear.reset()
    for _ in range(300):
        a, b = duck.step(0.0), linear.step(0.0)
    assert a.sprung_height_m == pytest.approx(b.sprung_height_m, abs=1e-9)


def test_the_default_geometry_follows_the_path_policy_and_names_the_parameter(tmp_path: Path, monkeypatch) -> None:
    from quarter_car_sim.models.corner_geometry import default_geometry_file

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SUSPENSION_ROOT", str(REPO))
    assert default_geometry_file() == GEOMETRY.resolve()          # the repository root, from anywhere
    monkeypatch.delenv("SUSPENSION_ROOT")
    with pytest.raises(ConfigError) as err:
        default_geometry_file()
    assert err.value.field == "geometry_file" and "mujoco_geometry.yaml" in str(err.value)


def test_the_mjcf_asset_loads_by_itself_and_the_backend_sets_it_from_the_files() -> None:
    import mujoco

    from quarter_car_sim.models.quarter_car_model import MODEL_FILE

    nominal = mujoco.MjModel.from_xml_path(str(MODEL_FILE))
    built = MujocoBackend(VEHICLE, FlatRoad()).model
    assert [nominal.body(i).name for i in range(nominal.nbody)] == [built.body(i).name for i in range(built.nbody)]
    # The asset holds the shipped car rounded; the backend sets the exact values.
    np.testing.assert_allclose(nominal.body_mass, built.body_mass, rtol=1e-5)
    np.testing.assert_allclose(nominal.jnt_range, built.jnt_range, atol=1e-6)
    heavier = MujocoBackend(VehicleParameters(sprung_mass_kg=400.0), FlatRoad()).model
    assert heavier.body_mass[heavier.body("chassis").id] == 400.0
