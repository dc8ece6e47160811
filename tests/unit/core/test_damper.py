"""The semi-active damper's map (suspension_core.damper): what it can give, how it is set, bad maps refused."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from suspension_core.damper import DamperMap, dissipative, load_damper_map
from suspension_core.errors import ConfigError

REPO = Path(__file__).resolve().parents[3]
LINEAR = REPO / "config" / "vehicle" / "semi_active_damper.yaml"
CURVES = REPO / "config" / "vehicle" / "semi_active_damper_map.yaml"


@pytest.mark.parametrize("path", [LINEAR, CURVES])
def test_every_setting_dissipates_and_the_hard_curve_is_the_stronger(path: Path) -> None:
    damper = load_damper_map(path)
    for rate in np.linspace(-2.0, 2.0, 81):
        soft, hard = damper.force_range_n(rate)
        assert soft * rate <= 0.0 and hard * rate <= 0.0 and abs(hard) >= abs(soft)
        for level in (0.0, 0.3, 1.0):
            assert dissipative(damper.force_n(level, rate), rate)


def test_the_linear_map_is_c_between_its_bounds() -> None:
    damper = load_damper_map(LINEAR)
    assert (damper.c_min_n_s_m, damper.c_max_n_s_m) == (300.0, 4000.0)
    assert damper.force_n(damper.level_for_damping(1500.0, 0.2), 0.2) == pytest.approx(-300.0)
    assert damper.force_n(damper.level_for_damping(1500.0, -0.7), -0.7) == pytest.approx(1050.0)
    assert damper.level_for_damping(10.0, 0.1) == 0.0 and damper.level_for_damping(1e5, 0.1) == 1.0
    assert damper.damping_for_level(0.5, 0.3) == pytest.approx(2150.0)


def test_a_force_request_is_projected_on_what_the_damper_can_give() -> None:
    damper = load_damper_map(LINEAR)
    rate = 0.5   # extending: the damper can only pull, between -150 N and -2000 N
    assert damper.force_n(damper.level_for_force(-1000.0, rate), rate) == pytest.approx(-1000.0)
    assert damper.force_n(damper.level_for_force(+800.0, rate), rate) == pytest.approx(-150.0)   # pushes: softest
    assert damper.force_n(damper.level_for_force(-9000.0, rate), rate) == pytest.approx(-2000.0)  # beyond: hardest
    assert damper.level_for_force(123.0, 0.0) == 0.0


def test_the_current_sets_the_level_linearly() -> None:
    damper = load_damper_map(CURVES)
    assert damper.command == "current"
    assert damper.level_for_current(0.3) == 0.0 and damper.level_for_current(1.6) == 1.0
    assert damper.level_for_current(0.95) == pytest.approx(0.5)
    assert damper.current_for_level(0.5) == pytest.approx(0.95)
    assert damper.coil_power_w(1.0) == pytest.approx(1.6 ** 2 * 4.0)
    # The curve map between its points, and beyond them with the end slopes.
    assert damper.force_range_n(0.55) == pytest.approx((-200.0, -2025.0))
    assert damper.force_range_n(2.0) == pytest.approx((-683.333333, -7100.0))


def _map(**fields) -> dict:
    block = {"c_min_n_s_m": 300.0, "c_max_n_s_m": 4000.0}
    block.update(fields)
    return {k: v for k, v in block.items() if v is not None}


@pytest.mark.parametrize("block, field, problem", [
    (_map(c_min_n_s_m=5000.0), "semi_active_damper.c_min_n_s_m", "must be <= c_max_n_s_m"),
    (_map(c_max_n_s_m=-1.0), "semi_active_damper.c_max_n_s_m", ">= 0"),
    (_map(current_max_a=0.0), "semi_active_damper.current_max_a", "must be > current_min_a"),
    (_map(response_time_s=-0.01), "semi_active_damper.response_time_s", ">= 0"),
    (_map(command="voltage"), "semi_active_damper.command", "expected one of damping, current"),
    (_map(bogus=1.0), "semi_active_damper", "bogus"),
    ({"force_velocity_map": {"rate_m_s": [-1, 0, 1], "soft_force_n": [100, 0, -100],
                             "hard_force_n": [1000, 0, -1000]}, "c_min_n_s_m": 1.0},
     "semi_active_damper", "not both or neither"),
    ({"force_velocity_map": {"rate_m_s": [-1, 0, 1], "soft_force_n": [-100, 0, -100],
                             "hard_force_n": [1000, 0, -1000]}},
     "semi_active_damper.force_velocity_map.soft_force_n", "not dissipative"),
    ({"force_velocity_map": {"rate_m_s": [-1, 0, 1], "soft_force_n": [100, 5, -100],
                             "hard_force_n": [1000, 0, -1000]}},
     "semi_active_damper.force_velocity_map.soft_force_n", "at rate 0"),
    ({"force_velocity_map": {"rate_m_s": [-1, -0.5, 0, 1], "soft_force_n": [100, 200, 0, -100],
                             "hard_force_n": [1000, 800, 0, -1000]}},
     "semi_active_damper.force_velocity_map.soft_force_n", "not monotonic"),
    ({"force_velocity_map": {"rate_m_s": [-1, 0, 1], "soft_force_n": [100, 0, -100],
                             "hard_force_n": [50, 0, -1000]}},
     "semi_active_damper.force_velocity_map.hard_force_n", "softer than soft_force_n"),
    ({"force_velocity_map": {"rate_m_s": [0, 1], "soft_force_n": [0, -100], "hard_force_n": [0, -1000]}},
     "semi_active_damper.force_velocity_map.rate_m_s", "must span 0"),
])
def test_bad_maps_are_refused_naming_the_field(block, field, problem) -> None:
    with pytest.raises(ConfigError) as caught:
        DamperMap.from_mapping(block, "damper.yaml")
    assert caught.value.field.startswith(field) and problem in str(caught.value), str(caught.value)


def test_a_map_whose_hard_curve_turns_softer_beyond_its_last_rate_is_refused() -> None:
    block = {"force_velocity_map": {"rate_m_s": [-1, -0.1, 0, 0.1, 1], "soft_force_n": [500, 10, 0, -10, -500],
                                    "hard_force_n": [600, 300, 0, -300, -600]}}
    with pytest.raises(ConfigError, match="beyond the first rate"):
        DamperMap.from_mapping(block, "damper.yaml")


def test_the_passive_level_is_one_setting_for_plant_and_controller() -> None:
    curves = load_damper_map(CURVES)
    level = curves.passive_level(1500.0)
    assert 0.0 < level < 1.0
    # The least-squares fit of u(level, v) to -c v over the map's rates: a level off it fits worse.
    rates = np.linspace(-1.0, 1.0, 401)

    def misfit(candidate: float) -> float:
        return float(np.sum([(curves.force_n(candidate, v) + 1500.0 * v) ** 2 for v in rates]))

    assert misfit(level) < misfit(level + 0.02) and misfit(level) < misfit(level - 0.02)
    assert load_damper_map(LINEAR).passive_level(1500.0) == pytest.approx((1500.0 - 300.0) / 3700.0)
