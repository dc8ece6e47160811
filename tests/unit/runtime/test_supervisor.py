"""Fault handling, force bound and bumpless transfer of the supervised runtime."""
import math

import numpy as np
import pytest

from suspension_control.runtime.scheduling import DeflectionScheduler, ScheduleSettings
from suspension_control.runtime.strategies import HinfStrategy, PassiveStrategy
from suspension_control.runtime.supervisor import (FAULT_FORCE_SATURATED, FAULT_IMPLAUSIBLE_STAMP,
                                                   FAULT_INPUT_INTERRUPTED, FAULT_INVALID_MEASUREMENT,
                                                   FAULT_SEQUENCE, FAULT_STALE_MEASUREMENT, FAULT_STATE_DIVERGED,
                                                   ControllerRuntime, RuntimeSettings, describe_faults)

SETTINGS = RuntimeSettings(force_limit_n=3000.0, failsafe_damping_n_s_m=1500.0, recovery_samples=20,
                           transfer_time_s=0.1)


def lpv(vertex_set) -> HinfStrategy:
    schedule = ScheduleSettings(rho_min=0.1, rho_max=0.9, comfort_fraction=0.3, limit_fraction=0.7)
    return HinfStrategy(vertex_set, DeflectionScheduler(schedule, 1e-3), anti_windup="none", divergence_force_n=30000.0)


def sine(k: int) -> tuple[float, float, float]:
    t = k * 1e-3
    w = 2 * np.pi * 2.0
    return 0.02 * math.sin(w * t), 0.02 * w * math.cos(w * t), -0.5 * math.sin(w * t)


def test_messages_constants_match_the_core() -> None:
    pytest.importorskip("suspension_msgs")
    from suspension_msgs.msg import ControllerStatus
    assert (ControllerStatus.FAULT_INVALID_MEASUREMENT, ControllerStatus.FAULT_STALE_MEASUREMENT,
            ControllerStatus.FAULT_STATE_DIVERGED, ControllerStatus.FAULT_FORCE_SATURATED,
            ControllerStatus.FAULT_SEQUENCE, ControllerStatus.FAULT_INPUT_INTERRUPTED,
            ControllerStatus.FAULT_IMPLAUSIBLE_STAMP) == (
        FAULT_INVALID_MEASUREMENT, FAULT_STALE_MEASUREMENT, FAULT_STATE_DIVERGED, FAULT_FORCE_SATURATED,
        FAULT_SEQUENCE, FAULT_INPUT_INTERRUPTED, FAULT_IMPLAUSIBLE_STAMP)


@pytest.mark.parametrize("sky", [(), (2000.0, 800.0)], ids=["deflection", "deflection+accel"])
@pytest.mark.parametrize("bad", [
    (math.nan, 0.1, 0.0), (0.0, math.inf, 0.0), (0.0, 0.1, -math.inf), (0.0, 0.1, math.nan),
    (0.5, 0.1, 0.0),       # deflection far beyond the travel
    (0.0, 50.0, 0.0),      # implausible rate
    (0.0, 0.1, 1e4),       # implausible acceleration
])
def test_invalid_measurement_gives_failsafe_damping_then_recovers(vertex_set_factory, bad, sky) -> None:
    """Also for a controller that takes the acceleration: a bad one never reaches its state."""
    strategy = lpv(vertex_set_factory([20000.0, 5000.0], sky_n_s_per_m=sky))
    runtime = ControllerRuntime(strategy, SETTINGS)
    for k in range(100):
        runtime.step(*sine(k))
    assert not runtime.failsafe  # past the start-up fail-safe (19 samples; its transfer ends at 119)
    force = runtime.step(*bad)
    assert np.all(np.isfinite(strategy.controller.state))
    assert runtime.failsafe and runtime.fault_flags & FAULT_INVALID_MEASUREMENT
    rate = bad[1] if math.isfinite(bad[1]) and abs(bad[1]) <= 5.0 else sine(99)[1]
    assert force == pytest.approx(-1500.0 * rate)
    assert runtime.invalid_inputs == 1 and "invalid measurement" in runtime.fault_text
    # Good again: fail-safe for recovery_samples samples, then the strategy, reset, fades in.
    for k in range(101, 101 + 19):
        assert runtime.step(*sine(k)) == pytest.approx(-1500.0 * sine(k)[1])
        assert runtime.failsafe and runtime.fault_flags == 0
    runtime.step(*sine(120))
    assert not runtime.failsafe and runtime.transfer_in_progress
    assert runtime.failsafe_updates == 19 + 20  # the start (19 samples), the fault and its 19 good samples


def started(runtime: ControllerRuntime, first: int = 0) -> int:
    """Step ``runtime`` past its start-up fail-safe and transfer; the next sample index."""
    k = first
    while runtime.failsafe or runtime.transfer_in_progress:
        runtime.step(*sine(k))
        k += 1
    return k


def test_start_is_failsafe_then_the_strategy_fades_in(vertex_set_factory) -> None:
    """A (re)started controller: the passive law for recovery_samples - 1 samples, then a bounded ramp."""
    vertex_set = vertex_set_factory([20000.0, 5000.0], direct_n_m=50000.0)  # u = D y far from the passive force
    runtime = ControllerRuntime(lpv(vertex_set), SETTINGS)
    assert runtime.failsafe and not runtime.transfer_in_progress
    samples = [(0.03 + 0.01 * math.sin(k * 0.01), 0.2 * math.cos(k * 0.01), 0.0) for k in range(400)]
    forces = []
    for k, sample in enumerate(samples):
        forces.append(runtime.step(*sample))
        if k < 19:
            assert runtime.failsafe and forces[-1] == pytest.approx(-1500.0 * sample[1])
    assert not runtime.failsafe and runtime.failsafe_updates == 19
    # The law the controller fades into, alone from a reset state at the same sample (clipped
    # to the bound and conditioned on it, as the runtime does with the strategy).
    law, own = lpv(vertex_set), []
    for sample in samples[19:]:
        applied = min(max(law.compute(*sample), -3000.0), 3000.0)
        law.commit(applied)
        own.append(applied)
    bound = 2 * SETTINGS.force_limit_n * SETTINGS.sample_time_s / SETTINGS.transfer_time_s
    own_motion = max(np.abs(np.diff(own)).max(), 1500.0 * np.abs(np.diff([s[1] for s in samples])).max())
    assert np.abs(np.diff(forces)).max() <= own_motion + bound + 1e-9
    # Without the fade-in the command would jump from the passive force to the law's at once.
    assert abs(own[0] - forces[18]) > 5 * (own_motion + bound)
    assert forces[19 + 100:] == pytest.approx(own[100:])  # the law in full after transfer_time_s


@pytest.mark.parametrize("faults, failsafe", [(FAULT_INPUT_INTERRUPTED, True), (FAULT_SEQUENCE, False),
                                              (FAULT_IMPLAUSIBLE_STAMP, False)])
def test_input_faults_of_the_caller(vertex_set_factory, faults: int, failsafe: bool) -> None:
    """An interrupted input (sequence jump, plant fail-safe) is a fail-safe fault; the others are reported."""
    runtime = ControllerRuntime(lpv(vertex_set_factory([20000.0, 5000.0])), SETTINGS)
    k = started(runtime)
    force = runtime.step(*sine(k), False, faults)
    assert runtime.fault_flags & faults and runtime.failsafe is failsafe
    assert runtime.interrupted_inputs == (1 if failsafe else 0)
    if failsafe:
        assert force == pytest.approx(-1500.0 * sine(k)[1])
        for i in range(1, 21):  # the recovery_samples-th good one after the fault: the strategy again
            runtime.step(*sine(k + i))
            assert runtime.failsafe is (i < 20)
        assert runtime.transfer_in_progress  # recovery through the transfer
    assert runtime.take_window_faults() & faults


def test_stale_measurement_uses_last_valid_rate(vertex_set_factory) -> None:
    runtime = ControllerRuntime(PassiveStrategy(1000.0), SETTINGS)
    runtime.step(0.0, 0.2, 0.0)
    force = runtime.step(0.0, 0.2, 0.0, stale=True)
    assert runtime.fault_flags == FAULT_STALE_MEASUREMENT and runtime.failsafe
    assert force == pytest.approx(-1500.0 * 0.2) and runtime.stale_inputs == 1


def test_diverging_state_is_detected_reset_and_recovered(vertex_set_factory) -> None:
    strategy = lpv(vertex_set_factory([20000.0, 5000.0]))
    runtime = ControllerRuntime(strategy, SETTINGS)
    for k in range(50):
        runtime.step(*sine(k))
    strategy.controller.set_state([1e9] * strategy.controller.order)   # a blown-up state
    force = runtime.step(*sine(50))
    assert runtime.fault_flags & FAULT_STATE_DIVERGED and runtime.failsafe
    assert force == pytest.approx(-1500.0 * sine(50)[1])
    assert np.all(strategy.controller.state == 0.0)                      # reset
    for k in range(51, 71):
        runtime.step(*sine(k))
    assert not runtime.failsafe and not runtime.fault_flags & FAULT_STATE_DIVERGED


def test_force_is_clipped_and_flagged() -> None:
    runtime = ControllerRuntime(PassiveStrategy(1500.0), SETTINGS)
    assert runtime.step(0.0, -4.0, 0.0) == 3000.0
    assert runtime.fault_flags == FAULT_FORCE_SATURATED and runtime.saturated_updates == 1
    assert runtime.step(0.0, 0.1, 0.0) == pytest.approx(-150.0) and runtime.fault_flags == 0


def test_strategy_switch_is_bumpless(vertex_set_factory) -> None:
    """lpv -> passive: the command moves at most 2 F_max dt / T per sample beyond the laws' own motion."""
    runtime = ControllerRuntime(lpv(vertex_set_factory([20000.0, 5000.0])), SETTINGS)
    forces = [runtime.step(*sine(k)) for k in range(300)]
    runtime.request_transfer(PassiveStrategy(4000.0))
    with pytest.raises(RuntimeError):
        runtime.request_transfer(PassiveStrategy(100.0))
    forces += [runtime.step(*sine(k)) for k in range(300, 500)]
    passive_forces = [-4000.0 * sine(k)[1] for k in range(500)]
    jump_at_switch = abs(forces[300] - forces[299])
    own_motion = max(abs(a - b) for a, b in zip(forces[1:300], forces[:299]))
    bound = 2 * SETTINGS.force_limit_n * SETTINGS.sample_time_s / SETTINGS.transfer_time_s
    assert jump_at_switch <= own_motion + bound
    # Without the ramp the switch would jump by the difference of the two laws.
    assert abs(passive_forces[300] - forces[299]) > 3 * (own_motion + bound)
    assert forces[400:] == pytest.approx(passive_forces[400:])          # new law in full after T
    assert not runtime.transfer_in_progress


def test_describe_faults_lists_each_bit() -> None:
    text = describe_faults(FAULT_INVALID_MEASUREMENT | FAULT_FORCE_SATURATED)
    assert "invalid" in text and "clipped" in text and "stale" not in text
    assert describe_faults(0) == ""


def test_bad_settings_are_refused() -> None:
    from dataclasses import replace
    with pytest.raises(ValueError, match="force_limit_n"):
        ControllerRuntime(PassiveStrategy(1.0), replace(SETTINGS, force_limit_n=0.0))


def test_schedule_change_carries_the_state_and_is_bumpless(vertex_set_factory) -> None:
    vertex_set = vertex_set_factory([20000.0, 5000.0])
    runtime = ControllerRuntime(lpv(vertex_set), SETTINGS)
    forces = [runtime.step(*sine(k)) for k in range(300)]
    old_state = runtime.strategy.controller.state
    schedule = ScheduleSettings(rho_min=0.1, rho_max=0.9, comfort_fraction=0.05, limit_fraction=0.2)
    new = HinfStrategy(vertex_set, DeflectionScheduler(schedule, 1e-3), anti_windup="none", divergence_force_n=3e4)
    runtime.request_transfer(new)
    forces.append(runtime.step(*sine(300)))
    assert runtime.strategy is new
    # The new law started from the old controller state (one update later).
    assert np.linalg.norm(new.controller.state - old_state) < 0.1 * np.linalg.norm(old_state)
    rhos = []
    for k in range(301, 500):
        forces.append(runtime.step(*sine(k)))
        rhos.append(runtime.rho)
    steps = np.abs(np.diff(forces))
    bound = 2 * SETTINGS.force_limit_n * SETTINGS.sample_time_s / SETTINGS.transfer_time_s
    assert steps[299:].max() <= steps[:299].max() + bound
    # The new thresholds are in effect: 2 cm is beyond 20 % of the 5 cm rebound travel.
    assert min(rhos) == pytest.approx(0.1) and not runtime.transfer_in_progress
