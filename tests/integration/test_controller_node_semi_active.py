"""controller_node with semi-active strategies over ros2 run: the damper's command in the ForceCommand.

The node runs as its own process; the in-process plant stand-in (test_controller_node.PlantStandIn)
publishes measurements in lockstep and reads the commands: the damping or current the damper map's
``command`` says (the other NaN), and ``force_n`` = u(level, v) of the map.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest
from test_controller_node import PlantStandIn, controller_argv

from suspension_core.damper import load_damper_map

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
CURVE_MAP = REPO / "config" / "vehicle" / "semi_active_damper_map.yaml"
TRANSFER = "transfer_time_s:=0.02"  # 20 samples of blend after the 19 of the start's fail-safe


def sample(k: int) -> tuple[float, float, float]:
    """Deflection, its rate and a chassis acceleration at another frequency: both signs of z_s'' z_def' occur."""
    t = k * 1e-3
    w = 2 * math.pi * 3.0
    return 0.01 * math.sin(w * t), 0.01 * w * math.cos(w * t), 4.0 * math.sin(2 * math.pi * 7.0 * t)


@pytest.fixture
def stand_in(rclpy_context):
    plant = PlantStandIn(rclpy_context)
    yield plant
    plant.close()


def test_add_commands_c_max_or_c_min_and_expects_their_force(start_process, stand_in) -> None:
    start_process(controller_argv("semi_add.yaml", "mode:=lockstep", TRANSFER))
    stand_in.wait_for_controller()
    hard = soft = 0
    for k in range(300):
        deflection, rate, accel = sample(k)
        cmd = stand_in.step(k, deflection, rate, accel)
        assert math.isnan(cmd.damper_current_a) and cmd.force_n == pytest.approx(-cmd.damping_n_s_m * rate, abs=1e-9)
        assert cmd.force_n * rate <= 0.0 and 300.0 <= cmd.damping_n_s_m <= 4000.0
        if k < 19:  # the start's fail-safe: the passive damping (the plant's own fail-safe level)
            assert cmd.failsafe and cmd.damping_n_s_m == pytest.approx(1500.0)
        elif k >= 19 + 20:  # ADD alone after the transfer
            expected = 4000.0 if accel * rate > 0.0 else 300.0
            assert not cmd.failsafe and cmd.damping_n_s_m == pytest.approx(expected), k
            hard += expected == 4000.0
            soft += expected == 300.0
    assert hard > 50 and soft > 50


def test_a_current_commanded_damper_gets_its_current_and_the_map_force(start_process, stand_in) -> None:
    damper = load_damper_map(CURVE_MAP)
    assert damper.command == "current"
    start_process(controller_argv("semi_skyhook_two_state.yaml", "mode:=lockstep", TRANSFER,
                                         f"damper_file:={CURVE_MAP}"))
    stand_in.wait_for_controller()
    currents = set()
    for k in range(300):
        cmd = stand_in.step(k, *sample(k))
        rate = sample(k)[1]
        assert math.isnan(cmd.damping_n_s_m)
        assert damper.current_min_a <= cmd.damper_current_a <= damper.current_max_a
        # The force is the map's at the level of that current (the plant's reading of the command).
        assert cmd.force_n == pytest.approx(damper.force_n(damper.level_for_current(cmd.damper_current_a), rate),
                                            rel=1e-9, abs=1e-9)
        assert cmd.force_n * rate <= 0.0
        if k >= 39:
            currents.add(round(cmd.damper_current_a, 9))
    assert currents == {damper.current_min_a, damper.current_max_a}  # two states


def test_an_active_strategy_sends_no_damper_command(start_process, stand_in) -> None:
    start_process(controller_argv("passive.yaml", "mode:=lockstep"))
    stand_in.wait_for_controller()
    for k in range(40):
        deflection, rate, accel = sample(k)
        cmd = stand_in.step(k, deflection, rate, accel)
        assert math.isnan(cmd.damping_n_s_m) and math.isnan(cmd.damper_current_a)
        assert cmd.force_n == pytest.approx(-1500.0 * rate)
