"""Actuator: force bound, first-order lag, rejection of non-finite commands, fail-safe."""
from __future__ import annotations

import math

import pytest

from quarter_car_sim.actuator import Actuator, ActuatorLimits
from suspension_core.errors import ConfigError


def test_force_is_clipped_to_the_bound_and_counted():
    act = Actuator(ActuatorLimits(force_bound_n=1000.0), 1e-3)
    out = act.apply(2500.0, 0.0)
    assert out.applied_force_n == 1000.0 and out.saturated and not out.failsafe
    assert act.apply(-1e9, 0.0).applied_force_n == -1000.0
    assert act.apply(999.0, 0.0).applied_force_n == 999.0
    assert act.saturated_steps == 2


def test_first_order_lag_has_the_stated_bandwidth():
    fc, dt = 20.0, 1e-3
    act = Actuator(ActuatorLimits(force_bound_n=5000.0, bandwidth_hz=fc), dt)
    tau = 1.0 / (2 * math.pi * fc)
    forces = [act.apply(1000.0, 0.0).applied_force_n for _ in range(100)]
    for k in (1, 5, 20, 99):
        assert forces[k - 1] == pytest.approx(1000.0 * (1.0 - math.exp(-k * dt / tau)), rel=1e-12)
    assert Actuator(ActuatorLimits(bandwidth_hz=0.0), dt).apply(700.0, 0.0).applied_force_n == 700.0   # no lag


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_is_rejected_and_failsafe_applied(bad):
    act = Actuator(ActuatorLimits(force_bound_n=3000.0, failsafe_damping_n_s_m=1500.0), 1e-3)
    out = act.apply(bad, 0.4)
    assert out.rejected and out.failsafe and out.applied_force_n == pytest.approx(-600.0)
    assert act.rejected_commands == 1 and act.failsafe_steps == 1
    assert math.isfinite(act.force_n)


def test_missing_command_gives_the_failsafe_within_the_bound():
    act = Actuator(ActuatorLimits(force_bound_n=1000.0, failsafe_damping_n_s_m=1500.0), 1e-3)
    out = act.apply(None, 2.0)                       # -3000 N asked, bound 1000 N
    assert out.failsafe and not out.rejected and out.saturated and out.applied_force_n == -1000.0
    assert act.rejected_commands == 0 and act.failsafe_steps == 1


def test_limits_from_mapping_validate_fields():
    limits = ActuatorLimits.from_mapping({"force_bound_n": 2000, "bandwidth_hz": 30.0}, "plant.yaml")
    assert limits.force_bound_n == 2000 and limits.bandwidth_hz == 30.0
    for data, field in (({"force_bound_n": 0.0}, "actuator.force_bound_n"),
                        ({"bandwidth_hz": -1.0}, "actuator.bandwidth_hz"),
                        ({"force_bound_n": math.nan}, "actuator.force_bound_n"),
                        ({"force_bound_n": "big"}, "actuator.force_bound_n"),
                        ({"gain": 1.0}, "actuator.gain")):
        with pytest.raises(ConfigError) as info:
            ActuatorLimits.from_mapping(data, "plant.yaml")
        assert info.value.field == field and info.value.source == "plant.yaml"


def test_commands_returning_after_a_failsafe_are_rate_limited_until_caught_up():
    dt, bound, ramp_s = 1e-3, 3000.0, 0.1
    act = Actuator(ActuatorLimits(force_bound_n=bound, failsafe_damping_n_s_m=1500.0, resume_ramp_time_s=ramp_s), dt)
    assert act.apply(500.0, 0.0).applied_force_n == 500.0      # no fail-safe yet: no limit
    previous = act.apply(None, 0.2).applied_force_n               # fail-safe: -300 N at once
    assert previous == pytest.approx(-300.0)
    step = 2.0 * bound * dt / ramp_s                              # 60 N per sample
    forces = [act.apply(-3000.0, 0.2).applied_force_n for _ in range(60)]
    changes = [abs(b - a) for a, b in zip([previous] + forces, forces)]
    assert max(changes) <= step + 1e-9
    assert forces[0] == pytest.approx(-360.0) and forces[-1] == -3000.0   # 2700 N in 45 steps, then caught up
    assert act.ramped_steps == 44                                 # the 45th change is exactly the limit
    assert act.apply(3000.0, 0.0).applied_force_n == 3000.0     # caught up: the limit is off again


def test_no_resume_ramp_when_its_time_is_zero():
    act = Actuator(ActuatorLimits(resume_ramp_time_s=0.0), 1e-3)
    act.apply(None, 0.0)
    assert act.apply(-3000.0, 0.0).applied_force_n == -3000.0
