"""rho1 from the deflection: comfort far from the bound on each side, deflection control near it."""
import math

import pytest

from suspension_control.runtime.scheduling import DeflectionScheduler, ScheduleSettings, rho_from_deflection

SETTINGS = ScheduleSettings(rho_min=0.1, rho_max=0.9, deflection_min_m=-0.09, deflection_max_m=0.05,
                            comfort_fraction=0.3, limit_fraction=0.7)


@pytest.mark.parametrize("deflection_m, expected", [
    (0.0, 0.9),
    (0.3 * 0.05, 0.9),             # rebound side, at the comfort threshold
    (0.7 * 0.05, 0.1),             # rebound side, at the limit threshold
    (0.5 * 0.05, 0.5),             # halfway between the thresholds
    (-0.5 * 0.09, 0.5),            # compression side uses its own (larger) bound
    (-0.3 * 0.09, 0.9),
    (-0.09, 0.1),
    (0.2, 0.1),                    # beyond the bound: still rho_min
])
def test_schedule_uses_the_bound_on_the_side_of_the_deflection(deflection_m: float, expected: float) -> None:
    assert rho_from_deflection(deflection_m, SETTINGS) == pytest.approx(expected, abs=1e-12)


def test_same_deflection_is_nearer_the_rebound_bound() -> None:
    # 3 cm is 60 % of the rebound travel but 33 % of the compression travel.
    assert rho_from_deflection(0.03, SETTINGS) < rho_from_deflection(-0.03, SETTINGS)


def test_schedule_is_monotonic_in_distance_to_the_bound() -> None:
    values = [rho_from_deflection(-0.09 * i / 100, SETTINGS) for i in range(101)]
    assert all(b <= a + 1e-15 for a, b in zip(values, values[1:]))


@pytest.mark.parametrize("field, value", [
    ("rho_min", 0.95), ("comfort_fraction", 0.8), ("limit_fraction", 1.5),
    ("attack_time_constant_s", -1.0), ("rate_limit_per_s", math.nan),
])
def test_invalid_settings_are_refused_naming_the_field(field: str, value: float) -> None:
    from dataclasses import replace
    with pytest.raises(ValueError, match=field):
        replace(SETTINGS, **{field: value}).validate()


def test_unfiltered_scheduler_follows_the_schedule() -> None:
    scheduler = DeflectionScheduler(SETTINGS, 1e-3)
    assert scheduler.update(0.04) == pytest.approx(rho_from_deflection(0.04, SETTINGS))
    assert scheduler.update(0.0) == pytest.approx(0.9)


def test_release_filter_returns_slowly_attack_is_immediate() -> None:
    from dataclasses import replace
    settings = replace(SETTINGS, release_time_constant_s=0.1)
    scheduler = DeflectionScheduler(settings, 1e-3)
    assert scheduler.update(0.05) == pytest.approx(0.1)        # attack: no filter
    after_one_tau = [scheduler.update(0.0) for _ in range(100)][-1]
    # First order: 1 - exp(-1) of the way back after one time constant (backward Euler ~).
    assert after_one_tau == pytest.approx(0.9 - 0.8 * math.exp(-1.0), abs=0.01)


def test_rate_limit_bounds_each_step() -> None:
    from dataclasses import replace
    scheduler = DeflectionScheduler(replace(SETTINGS, rate_limit_per_s=10.0), 1e-3)
    values = [scheduler.update(0.05) for _ in range(100)]
    steps = [a - b for a, b in zip([0.9] + values, values)]
    assert max(steps) == pytest.approx(0.01)                    # 10 /s * 1 ms
    assert values[79] == pytest.approx(0.1) and values[10] > 0.1


def test_scheduler_agrees_with_the_pure_schedule() -> None:
    scheduler = DeflectionScheduler(SETTINGS, 1e-3)
    for i in range(-200, 201):
        deflection = 0.1 * i / 200
        assert scheduler.update(deflection) == pytest.approx(rho_from_deflection(deflection, SETTINGS), abs=1e-12)


def test_lead_reads_the_deflection_expected_ahead() -> None:
    """With lead_time_s the schedule reads z_def + lead z_def': a fast rise leaves comfort earlier."""
    from suspension_control.runtime.scheduling import DeflectionScheduler, ScheduleSettings, rho_from_deflection

    settings = ScheduleSettings(rho_min=0.0, rho_max=1.0, comfort_fraction=0.65, limit_fraction=0.75, lead_time_s=0.03)
    still = ScheduleSettings(rho_min=0.0, rho_max=1.0, comfort_fraction=0.65, limit_fraction=0.75)
    # 20 mm of rebound (0.4 of the 50 mm bound) rising at 1 m/s: 50 mm expected 30 ms ahead.
    assert rho_from_deflection(0.02, still, 1.0) == 1.0
    assert rho_from_deflection(0.02, settings, 1.0) == 0.0
    assert rho_from_deflection(0.02, settings, 0.0) == 1.0          # at rest: the deflection alone
    assert rho_from_deflection(-0.02, settings, -1.0) == pytest.approx(1.0)  # compression: 50 mm of 90 mm
    scheduler = DeflectionScheduler(settings, 1e-3)
    for z, rate in ((0.0, 0.0), (0.01, 0.5), (0.02, 1.0), (0.03, 0.2)):
        assert scheduler.update(z, rate) == pytest.approx(rho_from_deflection(z, settings, rate))
