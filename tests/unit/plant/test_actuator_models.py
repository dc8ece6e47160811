"""Actuator files: the active lags against their analytic step responses, the power drawn, the
semi-active damper (inside its map, dissipative, the level's first-order response), bad files,
and today's trajectories kept to the bit with an ideal actuator file."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quarter_car_sim.actuator import (Actuator, ActuatorFile, ActuatorLimits, ForceRequest, SemiActiveDamper,
                                      load_actuator_file, make_actuator)
from quarter_car_sim.pacing import Corner
from quarter_car_sim.plant import make_backend
from quarter_car_sim.scenario import load_scenario
from suspension_core.damper import DamperMap, load_damper_map
from suspension_core.errors import ConfigError
from suspension_core.vehicle import load_vehicle

CONFIG = Path(__file__).resolve().parents[3] / "config"
DT = 1e-3
LINEAR = load_damper_map(CONFIG / "vehicle" / "semi_active_damper.yaml")
CURVES = load_damper_map(CONFIG / "vehicle" / "semi_active_damper_map.yaml")


def active(**fields) -> ActuatorFile:
    return ActuatorFile.from_mapping({"kind": "active", "force_bound_n": 3000.0, **fields}, "act.yaml")


# --- the active actuator's lag ---------------------------------------------------------------


def test_first_order_lag_from_a_file_follows_the_analytic_step_response():
    act = active(bandwidth_hz=20.0).build(DT, 1500.0)
    forces = [act.apply(1000.0, 0.0).applied_force_n for _ in range(200)]
    for n in (1, 7, 50, 200):
        assert forces[n - 1] == pytest.approx(1000.0 * (1.0 - math.exp(-2 * math.pi * 20.0 * n * DT)), rel=1e-12)


@pytest.mark.parametrize("zeta", [0.3, 0.7, 1.0, 2.0])
def test_second_order_lag_follows_the_analytic_step_response(zeta):
    f, step = 20.0, 1000.0
    act = active(bandwidth_hz=f, order=2, damping_ratio=zeta).build(DT, 1500.0)
    forces = np.array([act.apply(step, 0.0).applied_force_n for _ in range(300)])
    w, t = 2 * math.pi * f, DT * np.arange(1, 301)
    if zeta < 1.0:
        wd = w * math.sqrt(1 - zeta ** 2)
        expected = 1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    elif zeta == 1.0:
        expected = 1 - np.exp(-w * t) * (1 + w * t)
    else:
        s1, s2 = -w * (zeta - math.sqrt(zeta ** 2 - 1)), -w * (zeta + math.sqrt(zeta ** 2 - 1))
        expected = 1 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)
    np.testing.assert_allclose(forces, step * expected, rtol=1e-9, atol=1e-9)
    if zeta == 0.3:  # overshoot 37 %: the hand-derived exp(-pi zeta / sqrt(1 - zeta^2))
        assert forces.max() == pytest.approx(step * (1 + math.exp(-math.pi * 0.3 / math.sqrt(0.91))), rel=1e-3)


def test_second_order_overshoot_stops_at_the_bound():
    act = active(bandwidth_hz=20.0, order=2, damping_ratio=0.2).build(DT, 1500.0)
    forces = [act.apply(2900.0, 0.0).applied_force_n for _ in range(100)]   # 53 % overshoot asked
    assert max(forces) == 3000.0 and act.saturated_steps > 0
    assert forces[-1] == pytest.approx(2900.0, rel=0.05)


def test_the_lag_applies_the_failsafe_and_rejects_nan_as_before():
    act = active(bandwidth_hz=20.0, order=2).build(DT, 1500.0)
    out = act.apply(math.nan, 0.4)
    assert out.rejected and out.failsafe and act.rejected_commands == 1
    assert -600.0 < out.applied_force_n < 0.0   # heading for -c v through the lag


# --- the power drawn ---------------------------------------------------------------------------


@pytest.mark.parametrize("force, rate, regeneration, expected", [
    (1000.0, 0.2, 0.0, 200.0 / 0.7),      # works on the suspension (u v > 0): u v / efficiency
    (-1000.0, -0.2, 0.0, 200.0 / 0.7),
    (1000.0, -0.2, 0.0, 0.0),             # absorbs, no regeneration: dissipated
    (1000.0, -0.2, 0.5, -100.0),          # absorbs, half recovered
    (-1000.0, 0.2, 0.5, -100.0),
    (1000.0, 0.0, 0.5, 0.0),
])
def test_power_drawn_by_sign_of_the_mechanical_power(force, rate, regeneration, expected):
    act = active(efficiency=0.7, regeneration_efficiency=regeneration).build(DT, 1500.0)
    out = act.apply(force, rate)
    assert out.applied_force_n == force and out.power_w == pytest.approx(expected, rel=1e-12)
    assert act.power_w == out.power_w and math.isnan(out.damper_level)


def test_the_ideal_actuator_of_the_parameters_draws_nothing():
    act = make_actuator(None, DT, failsafe_damping_n_s_m=1500.0, resume_ramp_time_s=0.1)
    assert act.apply(1000.0, 0.5).power_w == 0.0


# --- the semi-active damper --------------------------------------------------------------------


def random_commands(rng: np.random.Generator, damper: DamperMap, n: int) -> list:
    """Force requests (pushing ones too, far beyond the map), damping and current commands (outside too)."""
    commands = []
    for force, c, i in zip(rng.uniform(-8000, 8000, n), rng.uniform(-1000, 8000, n), rng.uniform(-1, 3, n)):
        commands += [float(force), ForceRequest(force, c), ForceRequest(force, math.nan, i),
                     ForceRequest(force, c, i), None]
    return commands


@pytest.mark.parametrize("damper", [LINEAR, CURVES], ids=["linear", "curves"])
def test_the_damper_force_is_always_inside_the_map_and_dissipative(damper):
    rng = np.random.default_rng(15)
    sad = SemiActiveDamper(damper, DT, 1500.0)
    commands = random_commands(rng, damper, 2000)
    rates = rng.uniform(-1.5, 1.5, len(commands))
    rates[::7] = 0.0
    for command, rate in zip(commands, rates):
        out = sad.apply(command, rate)
        soft, hard = damper.force_range_n(rate)
        assert min(soft, hard) - 1e-9 <= out.applied_force_n <= max(soft, hard) + 1e-9
        assert out.applied_force_n * rate <= 0.0
        assert 0.0 <= out.damper_level <= 1.0
        assert out.power_w == pytest.approx(damper.coil_power_w(out.damper_level))
    assert sad.saturated_steps > 0 and sad.failsafe_steps == commands.count(None)


def test_the_level_follows_a_command_with_the_first_order_response_time():
    sad = SemiActiveDamper(LINEAR, DT, 1500.0, resume_ramp_time_s=0.0)
    start, tau = sad.failsafe_level, LINEAR.response_time_s
    assert start == pytest.approx((1500.0 - 300.0) / 3700.0, rel=1e-12)
    levels = [sad.apply(ForceRequest(0.0, 4000.0), 0.3).damper_level for _ in range(50)]
    for n in (1, 10, 50):
        assert levels[n - 1] == pytest.approx(1.0 + (start - 1.0) * math.exp(-n * DT / tau), rel=1e-12)
    out = sad.apply(ForceRequest(0.0, 4000.0), 0.3)
    assert out.applied_force_n == pytest.approx(-(300.0 + out.damper_level * 3700.0) * 0.3, rel=1e-12)


def test_a_damper_without_response_time_takes_the_command_at_once():
    sad = SemiActiveDamper(DamperMap.linear_map(300.0, 4000.0), DT, 1500.0, resume_ramp_time_s=0.0)
    assert sad.apply(ForceRequest(0.0, 2000.0), -0.5).applied_force_n == pytest.approx(1000.0, rel=1e-12)


def test_a_force_request_is_projected_on_the_map_at_the_present_rate():
    damper = DamperMap.linear_map(300.0, 4000.0)
    sad = SemiActiveDamper(damper, DT, 1500.0, resume_ramp_time_s=0.0)
    out = sad.apply(-600.0, 0.5)                         # c = 1200 N s/m: inside
    assert out.applied_force_n == pytest.approx(-600.0) and not out.saturated
    out = sad.apply(500.0, 0.5)                          # pushes with the motion: the softest
    assert out.applied_force_n == pytest.approx(-150.0) and out.saturated and out.damper_level == 0.0
    out = sad.apply(ForceRequest(-5000.0), 0.5)          # beyond the hard curve: the hardest
    assert out.applied_force_n == pytest.approx(-2000.0) and out.saturated and out.damper_level == 1.0


def test_the_current_command_sets_the_curve_map():
    sad = SemiActiveDamper(CURVES, DT, 1500.0, resume_ramp_time_s=0.0)
    sad._valve.lag = 0.0   # at once, to read the map
    out = sad.apply(ForceRequest(0.0, 1e9, 0.95), 0.1)   # a damping field is not this map's command
    assert out.damper_level == pytest.approx(0.5) and out.applied_force_n == pytest.approx(-250.0)
    assert out.power_w == pytest.approx(0.95 ** 2 * 4.0)


@pytest.mark.parametrize("command", [math.nan, math.inf, ForceRequest(math.nan, math.nan),
                                     ForceRequest(0.0, math.inf), ForceRequest(0.0, -math.inf)])
def test_a_non_finite_command_gives_the_failsafe_level(command):
    sad = SemiActiveDamper(LINEAR, DT, 1500.0)
    sad.apply(ForceRequest(0.0, 4000.0), 0.1)
    out = sad.apply(command, 0.1)
    assert out.rejected and out.failsafe and sad.rejected_commands == 1 and sad._target == sad.failsafe_level


def test_the_failsafe_level_fits_the_passive_damper_by_least_squares():
    level = CURVES.passive_level(1500.0)
    rates = np.linspace(-1.0, 1.0, 401)

    def misfit(lv: float) -> float:
        return float(sum((CURVES.force_n(lv, v) + 1500.0 * v) ** 2 for v in rates))
    grid = np.linspace(0.0, 1.0, 201)
    best = grid[int(np.argmin([misfit(lv) for lv in grid]))]
    assert abs(level - best) <= 0.005 and 0.0 < level < 1.0
    assert LINEAR.passive_level(100.0) == 0.0 and LINEAR.passive_level(9000.0) == 1.0


def test_the_level_returning_after_a_failsafe_is_rate_limited():
    sad = SemiActiveDamper(DamperMap.linear_map(300.0, 4000.0), DT, 1500.0, resume_ramp_time_s=0.1)
    start = sad.apply(None, 0.2).damper_level
    levels = [sad.apply(ForceRequest(0.0, 4000.0), 0.2).damper_level for _ in range(100)]
    steps = np.diff([start, *levels])
    assert steps.max() <= DT / 0.1 + 1e-12 and levels[-1] == 1.0
    assert sad.ramped_steps == math.ceil((1.0 - start) / 0.01) - 1


# --- files ------------------------------------------------------------------------------------


def test_the_shipped_files_load():
    act = load_actuator_file(CONFIG / "vehicle" / "actuator_active_20hz.yaml")
    limits = act.active
    assert (act.kind, limits.force_bound_n, limits.bandwidth_hz, limits.order, limits.efficiency,
            limits.regeneration_efficiency) == ("active", 3000.0, 20.0, 1, 0.7, 0.0)
    semi = load_actuator_file(CONFIG / "vehicle" / "actuator_semi_active.yaml")
    assert semi.kind == "semi_active" and semi.damper == LINEAR
    assert isinstance(semi.build(DT, 1500.0), SemiActiveDamper)


@pytest.mark.parametrize("fields, field", [
    ({"bandwidth_hz": 0.0}, "actuator.bandwidth_hz"),
    ({"bandwidth_hz": -5.0}, "actuator.bandwidth_hz"),
    ({"bandwidth_hz": 20.0, "order": 3}, "actuator.order"),
    ({"order": 2}, "actuator.order"),
    ({"bandwidth_hz": 20.0, "damping_ratio": 0.7}, "actuator.damping_ratio"),
    ({"bandwidth_hz": 20.0, "order": 2, "damping_ratio": 0.0}, "actuator.damping_ratio"),
    ({"efficiency": 0.0}, "actuator.efficiency"),
    ({"efficiency": 1.2}, "actuator.efficiency"),
    ({"regeneration_efficiency": -0.1}, "actuator.regeneration_efficiency"),
    ({"regeneration_efficiency": 1.5}, "actuator.regeneration_efficiency"),
    ({"force_bound_n": 0.0}, "actuator.force_bound_n"),
    ({"gain": 2.0}, "actuator.gain"),
    ({"kind": "hydraulic"}, "actuator.kind"),
])
def test_bad_active_fields_are_refused_naming_the_file_and_field(fields, field):
    with pytest.raises(ConfigError) as info:
        ActuatorFile.from_mapping({"kind": "active", "force_bound_n": 3000.0, **fields}, "act.yaml")
    assert (info.value.source, info.value.field) == ("act.yaml", field)


def test_a_bad_damper_map_is_refused_naming_the_damper_file(tmp_path):
    damper = tmp_path / "soft_hard_swapped.yaml"
    damper.write_text("semi_active_damper:\n  name: bad\n  c_min_n_s_m: 4000.0\n  c_max_n_s_m: 300.0\n")
    actuator = tmp_path / "actuator.yaml"
    actuator.write_text("actuator:\n  kind: semi_active\n  damper_file: soft_hard_swapped.yaml\n")
    with pytest.raises(ConfigError) as info:
        load_actuator_file(actuator)           # found next to the actuator file
    assert Path(info.value.source) == damper and info.value.field == "semi_active_damper.c_min_n_s_m"
    actuator.write_text("actuator:\n  kind: semi_active\n  damper_file: missing.yaml\n")
    with pytest.raises(ConfigError) as info:
        load_actuator_file(actuator)
    assert (Path(info.value.source), info.value.field) == (actuator, "actuator.damper_file")
    actuator.write_text("actuator:\n  kind: semi_active\n  damper_file: soft_hard_swapped.yaml\n  "
                        "bandwidth_hz: 20.0\n")
    with pytest.raises(ConfigError) as info:
        load_actuator_file(actuator)
    assert info.value.field == "actuator.bandwidth_hz"


# --- today's results with an ideal actuator file ------------------------------------------------


SCENARIO = load_scenario(CONFIG / "scenarios" / "step_reference.yaml")


def run(backend_name: str, actuator) -> np.ndarray:
    """The step scenario under a saturating law, one NaN and a fail-safe stretch: every state and force."""
    vehicle = load_vehicle(CONFIG / "vehicle" / "renault_scenic.yaml")
    corner = Corner(make_backend(backend_name, vehicle, SCENARIO.road), actuator)
    state = corner.reset().state
    rows = []
    for k in range(int(round(SCENARIO.duration_s / DT))):
        command = None if 5300 <= k < 5320 else math.nan if k == 100 else -15000.0 * state.deflection_rate_m_s + 50.0
        sample = corner.advance([command])
        state = sample.state
        rows.append((state.deflection_m, state.deflection_rate_m_s, state.sprung_accel_m_s2, state.sprung_height_m,
                     state.unsprung_height_m, state.tire_force_n, sample.applied_force_n, sample.saturated))
    return np.array(rows)


@pytest.mark.parametrize("backend", ["two_dof", "mujoco"])
@pytest.mark.parametrize("bandwidth_hz", [0.0, 20.0])
def test_an_ideal_actuator_file_reproduces_todays_trajectory_to_the_bit(backend, bandwidth_hz):
    if backend == "mujoco":
        pytest.importorskip("mujoco")
    today = make_actuator(None, DT, failsafe_damping_n_s_m=1500.0, resume_ramp_time_s=0.1,
                          bandwidth_hz=bandwidth_hz)
    lag = {"bandwidth_hz": bandwidth_hz} if bandwidth_hz else {}
    from_file = active(**lag).build(DT, 1500.0, 0.1)
    assert isinstance(today, Actuator) and isinstance(from_file, Actuator)
    reference = run(backend, today)
    assert np.array_equal(reference, run(backend, from_file))
    assert reference[:, -1].any()  # the law saturated: the bound was exercised
    assert not np.array_equal(reference, run(backend, Actuator(ActuatorLimits(bandwidth_hz=5.0), DT)))


@pytest.mark.parametrize("backend", ["two_dof", "mujoco"])
def test_a_semi_active_damper_on_either_backend_only_dissipates(backend):
    if backend == "mujoco":
        pytest.importorskip("mujoco")
    damper = load_actuator_file(CONFIG / "vehicle" / "actuator_semi_active.yaml").build(DT, 1500.0, 0.1)
    vehicle = load_vehicle(CONFIG / "vehicle" / "renault_scenic.yaml")
    corner = Corner(make_backend(backend, vehicle, SCENARIO.road), damper)
    state = corner.reset().state
    levels = []
    for k in range(int(round(SCENARIO.duration_s / DT))):
        rate = state.deflection_rate_m_s
        sample = corner.advance([-15000.0 * rate + 200.0])   # asks for pushing too: projected on the map
        soft, hard = LINEAR.force_range_n(rate)
        assert sample.applied_force_n * rate <= 0.0
        assert min(soft, hard) - 1e-9 <= sample.applied_force_n <= max(soft, hard) + 1e-9
        levels.append(damper.damper_level)
        state = sample.state
    assert min(levels) < 0.05 and max(levels) > 0.95 and damper.saturated_steps > 0


def test_the_full_vehicle_takes_a_semi_active_damper_at_every_corner():
    pytest.importorskip("mujoco")
    from quarter_car_sim.models.full_vehicle_backend import FullVehicleBackend
    from quarter_car_sim.pacing import VehicleCorners
    from quarter_car_sim.two_track import load_two_track_scenario
    from suspension_core.full_vehicle import CORNERS, load_full_vehicle

    vehicle = load_full_vehicle(CONFIG / "vehicle" / "renault_scenic_full.yaml")
    scenario = load_two_track_scenario(CONFIG / "scenarios" / "full_vehicle" / "speed_bump_10ms.yaml")
    actuator_file = load_actuator_file(CONFIG / "vehicle" / "actuator_semi_active.yaml")
    dampers = [actuator_file.build(DT, corner.damping_n_s_m) for corner in vehicle.corners]
    car = VehicleCorners(FullVehicleBackend(vehicle, scenario.wheel_roads(vehicle.wheelbase_m)), dampers, CORNERS)
    sample = car.reset()
    for k in range(int(round(scenario.duration_s / DT))):
        rates = [corner.state.deflection_rate_m_s for corner in sample.corners]
        sample = car.advance([-15000.0 * v + 200.0 if k % 50 else None for v in rates], [False] * 4)
        for corner, v in zip(sample.corners, rates):
            soft, hard = LINEAR.force_range_n(v)
            assert corner.applied_force_n * v <= 0.0 and min(soft, hard) - 1e-9 <= corner.applied_force_n
            assert corner.applied_force_n <= max(soft, hard) + 1e-9
    assert [d.failsafe_level for d in dampers] == [LINEAR.passive_level(c.damping_n_s_m) for c in vehicle.corners]
    assert all(d.saturated_steps > 0 and d.failsafe_steps > 0 for d in dampers)
