"""The semi-active laws (runtime.strategies): sign rules, clipping, dissipative forces inside the map,
the command a ForceCommand carries, and their parameters' refusals."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from suspension_control.runtime.configuration import build_controller
from suspension_control.runtime.strategies import (HinfStrategy, LeakyIntegrator, PassiveStrategy, SemiAddStrategy,
                                                   SemiShAddStrategy, SemiSkyhookContinuousStrategy,
                                                   SemiSkyhookTwoStateStrategy, semi_active_command)
from suspension_control.runtime.supervisor import ControllerRuntime, RuntimeSettings
from suspension_core.damper import DamperMap, load_damper_map
from suspension_core.errors import ConfigError
from suspension_core.parameters import ParameterError

REPO = Path(__file__).resolve().parents[3]
LINEAR = DamperMap.linear_map(300.0, 4000.0)
CURVES = load_damper_map(REPO / "config" / "vehicle" / "semi_active_damper_map.yaml")
SEMI_NAMES = ("semi_clipped", "semi_lpv", "semi_skyhook_two_state", "semi_skyhook_continuous", "semi_add",
              "semi_sh_add")


def with_velocity(strategy, velocity_m_s: float):
    """The law's chassis-velocity estimate set to ``velocity_m_s`` for its next update (acceleration 0 after)."""
    strategy.estimator.velocity_m_s = velocity_m_s
    return strategy


def estimator() -> LeakyIntegrator:
    return LeakyIntegrator(1.0, 1e-3)


@pytest.mark.parametrize("velocity, rate, level", [(0.2, 0.1, 1.0), (-0.2, -0.1, 1.0), (0.2, -0.1, 0.0),
                                                   (-0.2, 0.1, 0.0)])
def test_two_state_skyhook_is_hard_when_the_chassis_moves_with_the_deflection(velocity, rate, level) -> None:
    law = with_velocity(SemiSkyhookTwoStateStrategy(LINEAR, estimator()), velocity)
    force = law.compute(0.0, rate, 0.0)
    assert law.level == level and force == pytest.approx(-(4000.0 if level else 300.0) * rate)


@pytest.mark.parametrize("accel, rate, level", [(3.0, 0.1, 1.0), (-3.0, -0.1, 1.0), (3.0, -0.1, 0.0),
                                                (-3.0, 0.1, 0.0)])
def test_add_is_hard_when_the_chassis_accelerates_with_the_deflection(accel, rate, level) -> None:
    law = SemiAddStrategy(LINEAR)
    assert law.compute(0.0, rate, accel) == pytest.approx(-(4000.0 if level else 300.0) * rate)
    assert law.level == level


@pytest.mark.parametrize("velocity, rate, damping", [
    (0.1, 0.1, 2000.0),    # c = c_sky z_s' / z_def' = 2000 (inside the map)
    (0.5, 0.1, 4000.0),    # 10000, clipped to c_max
    (0.01, 0.1, 300.0),    # 200, clipped to c_min
    (-0.1, 0.1, 300.0),    # the sky force pushes with the motion: the softest
])
def test_continuous_skyhook_is_the_sky_force_clipped_to_the_map(velocity, rate, damping) -> None:
    law = with_velocity(SemiSkyhookContinuousStrategy(LINEAR, estimator(), c_sky_n_s_m=2000.0), velocity)
    assert law.compute(0.0, rate, 0.0) == pytest.approx(-damping * rate)
    assert law.level == pytest.approx((damping - 300.0) / 3700.0)


def test_sh_add_selects_skyhook_below_the_crossover_and_add_above() -> None:
    alpha = 0.1  # crossover 1.6 Hz
    # z_s' = 0.2 and z_s'' = -1: |z_s'| > alpha |z_s''| (slow): Skyhook, z_s' z_def' > 0 -> hard (ADD: soft).
    slow = with_velocity(SemiShAddStrategy(LINEAR, estimator(), alpha), 0.2)
    slow.compute(0.0, 0.1, -1.0)
    # z_s' = 0.05 and z_s'' = -1: |z_s'| < alpha |z_s''| (fast): ADD, z_s'' z_def' < 0 -> soft (Skyhook: hard).
    fast = with_velocity(SemiShAddStrategy(LINEAR, estimator(), alpha), 0.05)
    fast.compute(0.0, 0.1, -1.0)
    assert (slow.level, fast.level) == (1.0, 0.0)


@pytest.mark.parametrize("damper", [LINEAR, CURVES], ids=["linear", "curves"])
def test_every_law_expects_a_dissipative_force_inside_the_map(damper: DamperMap) -> None:
    setup = build_controller({"strategy": "semi_clipped", "controller_file": "config/controllers/lti_comfort.yaml"})
    laws = [SemiSkyhookTwoStateStrategy(damper, estimator()), SemiAddStrategy(damper),
            SemiSkyhookContinuousStrategy(damper, estimator(), 5000.0), SemiShAddStrategy(damper, estimator(), 0.05),
            setup.strategy]
    setup.strategy.damper = damper
    rng = np.random.default_rng(3)
    for deflection, rate, accel in zip(rng.uniform(-0.05, 0.04, 3000), rng.normal(0.0, 0.5, 3000),
                                       rng.normal(0.0, 5.0, 3000)):
        for law in laws:
            force = law.compute(float(deflection), float(rate), float(accel))
            assert law.commit(force)
            soft, hard = damper.force_range_n(rate)
            assert force * rate <= 0.0 and min(soft, hard) - 1e-9 <= force <= max(soft, hard) + 1e-9
            assert force == damper.force_n(law.level, rate) and 0.0 <= law.level <= 1.0


def test_clipped_projects_the_hinf_request_and_conditions_its_state_on_the_damper_force() -> None:
    setup = build_controller({"strategy": "semi_clipped", "controller_file": "config/controllers/lti_comfort.yaml"})
    law = setup.strategy
    reference = build_controller({"strategy": "lti", "controller_file": "config/controllers/lti_comfort.yaml"}).strategy
    assert isinstance(law.hinf, HinfStrategy) and law.rho != law.rho and law.alpha == [1.0]
    pushes = 0
    for k in range(400):
        t = k * 1e-3
        sample = (0.02 * math.sin(2 * math.pi * 2 * t), 0.25 * math.cos(2 * math.pi * 2 * t), -3 * math.sin(12 * t))
        requested = reference.compute(*sample)
        reference.commit(law.compute(*sample))  # the same state: conditioned on the same applied force
        assert law.requested_force_n == pytest.approx(requested, rel=1e-12, abs=1e-9)
        assert law.level == pytest.approx(LINEAR.level_for_force(requested, sample[1]))
        pushes += requested * sample[1] > 0.0
        law.commit(law.force_n)
    assert pushes > 20  # the request does push at times: the projection is exercised


def test_the_command_carries_damping_or_current_as_the_map_says() -> None:
    law = SemiAddStrategy(LINEAR)
    force = law.compute(0.0, 0.1, 3.0)
    assert semi_active_command(law, force, 0.1, False, 1500.0) == pytest.approx((-400.0, 4000.0, math.nan),
                                                                                 nan_ok=True)
    curves = SemiAddStrategy(CURVES)
    force = curves.compute(0.0, 0.3, 3.0)
    out_force, damping, current = semi_active_command(curves, force, 0.3, False, 1500.0)
    assert out_force == CURVES.force_n(1.0, 0.3) and math.isnan(damping) and current == CURVES.current_max_a


def test_the_command_after_the_supervisor_fail_safe_blend_and_active_laws() -> None:
    law = SemiAddStrategy(LINEAR)
    law.compute(0.0, 0.1, 3.0)  # level 1, -400 N
    # Fail-safe: the passive c whatever the law chose (the plant's own fail-safe level), even on a NaN rate.
    assert semi_active_command(law, -150.0, 0.1, True, 1500.0)[:2] == pytest.approx((-150.0, 1500.0))
    assert semi_active_command(law, -75.0, math.nan, True, 1500.0)[:2] == pytest.approx((-75.0, 1500.0))
    # A transfer's blend of two settings: projected, u(level, v) of the map.
    assert semi_active_command(law, -250.0, 0.1, False, 1500.0)[:2] == pytest.approx((-250.0, 2500.0))
    # Pushing (an active law's request, or the bound): the nearest the damper gives.
    assert semi_active_command(law, 200.0, 0.1, False, 1500.0)[:2] == pytest.approx((-30.0, 300.0))
    active = semi_active_command(PassiveStrategy(1500.0), 123.0, 0.1, False, 1500.0)
    assert active[0] == 123.0 and math.isnan(active[1]) and math.isnan(active[2])


def test_through_the_runtime_every_command_is_a_setting_of_the_map() -> None:
    settings = RuntimeSettings(transfer_time_s=0.05)
    law = SemiShAddStrategy(LINEAR, estimator(), 0.05)
    runtime = ControllerRuntime(law, settings)
    seen_failsafe = seen_blend = 0
    for k in range(300):
        t = k * 1e-3
        rate, accel = 0.3 * math.cos(2 * math.pi * 3 * t), 8.0 * math.sin(2 * math.pi * 7 * t)
        force = runtime.step(0.01 * math.sin(2 * math.pi * 3 * t), rate, accel)
        expected, damping, current = semi_active_command(law, force, rate, runtime.failsafe, 1500.0)
        assert math.isnan(current) and 300.0 <= damping <= 4000.0
        assert expected == pytest.approx(-damping * rate, abs=1e-9) and expected * rate <= 0.0
        seen_failsafe += runtime.failsafe
        seen_blend += not runtime.failsafe and damping not in (300.0, 4000.0)
    assert seen_failsafe == 19 and seen_blend > 10  # the start's fail-safe, then the transfer's intermediate settings


# ----------------------------------------------------------------------------- configuration


def test_every_semi_active_strategy_builds_from_its_params_file() -> None:
    import yaml

    for name in SEMI_NAMES:
        values = yaml.safe_load((REPO / "config" / "nodes" / "controller" / f"{name}.yaml").read_text())
        setup = build_controller(values["controller_node"]["ros__parameters"])
        assert setup.strategy.name == name and setup.strategy.damper.c_max_n_s_m == 4000.0


@pytest.mark.parametrize("values, error, words", [
    ({"strategy": "semi_add", "damper_file": "nowhere.yaml"}, ParameterError, ["damper_file", "nowhere.yaml"]),
    ({"strategy": "semi_clipped"}, ParameterError, ["controller_file", "semi_clipped"]),
    ({"strategy": "semi_sh_add", "semi_active_file": "config/vehicle/renault_scenic.yaml"}, ConfigError,
     ["renault_scenic.yaml", "semi_active"]),
])
def test_bad_parameters_are_refused_naming_them(values, error, words) -> None:
    with pytest.raises(error) as caught:
        build_controller(values)
    text = str(caught.value)
    assert "\n" not in text and all(word in text for word in words), text


@pytest.mark.parametrize("body, field", [
    ("semi_active:\n  c_sky_n_s_m: 3000.0\n  alpha_s: 0.0\n", "semi_active.alpha_s"),
    ("semi_active:\n  c_sky_n_s_m: -1.0\n  alpha_s: 0.05\n", "semi_active.c_sky_n_s_m"),
    ("semi_active:\n  c_sky_n_s_m: 3000.0\n  alpha_s: 0.05\n  gain: 2\n", "gain"),
])
def test_bad_gains_file_is_refused_naming_file_and_field(tmp_path: Path, body: str, field: str) -> None:
    path = tmp_path / "gains.yaml"
    path.write_text(body)
    with pytest.raises(ConfigError) as caught:
        build_controller({"strategy": "semi_skyhook_continuous", "semi_active_file": str(path)})
    text = str(caught.value)
    assert "gains.yaml" in text and field in text and "\n" not in text, text


def test_a_bad_damper_map_is_refused_naming_its_field(tmp_path: Path) -> None:
    path = tmp_path / "damper.yaml"
    path.write_text("semi_active_damper:\n  c_min_n_s_m: 5000.0\n  c_max_n_s_m: 4000.0\n")
    with pytest.raises(ConfigError) as caught:
        build_controller({"strategy": "semi_add", "damper_file": str(path)})
    assert "damper.yaml" in str(caught.value) and "c_min_n_s_m" in str(caught.value)


def test_semi_lpv_schedules_on_the_damper_shortfall_of_its_last_request() -> None:
    import yaml

    values = yaml.safe_load((REPO / "config" / "nodes" / "controller" / "semi_lpv.yaml").read_text())
    strategy = build_controller(values["controller_node"]["ros__parameters"]).strategy
    scheduler = strategy.hinf.scheduler
    assert strategy.name == "semi_lpv" and type(scheduler).__name__ == "SaturationScheduler"
    # A request the damper can give (pull while extending, inside the map): no shortfall, the parameter stays 0.
    scheduler.record_request(-500.0, 0.5)
    for _ in range(50):
        strategy.hinf.scheduler.update(0.0, 0.5)
    assert scheduler.rho == 0.0
    # A 1000 N push while extending: the nearest the damper gives is its softest pull, -150 N: 1150 N short.
    assert scheduler.record_request(1000.0, 0.5) == pytest.approx(1150.0)
    for _ in range(60):   # 60 ms: several 5 ms attack time constants
        scheduler.update(0.0, 0.5)
    assert scheduler.rho == pytest.approx(1.0, abs=1e-3)
    # Through the strategy: each compute records the request it made and its level is a setting of the map.
    strategy.reset()
    for k in range(200):
        rate = 0.3 * math.sin(k * 0.05)
        force = strategy.compute(0.01 * math.sin(k * 0.05), rate, -2.0 * math.sin(k * 0.05))
        assert 0.0 <= strategy.level <= 1.0 and force * rate <= 1e-9
        assert scheduler.shortfall_n == pytest.approx(scheduler.shortfall(strategy.requested_force_n, rate))
        strategy.commit(force)


def test_in_failsafe_the_controller_commands_the_plants_own_failsafe_level_on_a_curve_map() -> None:
    from quarter_car_sim.actuator import SemiActiveDamper

    strategy = SemiAddStrategy(CURVES)
    plant_level = SemiActiveDamper(CURVES, 1e-3, 1500.0).failsafe_level
    assert plant_level == CURVES.passive_level(1500.0)
    for rate in (-0.8, -0.05, 0.05, 0.3, 1.2):   # one setting whatever the rate, as the plant's
        force, damping, current = semi_active_command(strategy, -1500.0 * rate, rate, True, 1500.0)
        assert math.isnan(damping) and CURVES.level_for_current(current) == pytest.approx(plant_level)
        assert force == pytest.approx(CURVES.force_n(plant_level, rate))
