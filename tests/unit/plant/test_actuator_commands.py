"""The plant decodes a ForceCommand's semi-active fields and hands them to the actuator with the force."""
from __future__ import annotations

import math

import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")

from quarter_car_sim.actuator import ForceRequest, SemiActiveDamper  # noqa: E402
from quarter_car_sim.nodes.plant_graph import decode_command  # noqa: E402
from suspension_core.damper import DamperMap  # noqa: E402
from suspension_msgs.msg import ForceCommand  # noqa: E402


def command(**fields) -> ForceCommand:
    message = ForceCommand(measurement_sequence=41, force_n=-250.0, vertex_weights=[0.5, 0.5], **fields)
    message.header.frame_id = "controller"
    return message


@pytest.mark.parametrize("raw", [True, False], ids=["serialized", "message"])
@pytest.mark.parametrize("slot", [0, 3])
def test_a_damper_command_reaches_the_actuator_with_the_force(raw, slot):
    message = command(damper_command=ForceCommand.DAMPER_COMMAND_DAMPING, damping_n_s_m=2000.0,
                      damper_current_a=math.nan)
    taken = rclpy_serialization.serialize_message(message) if raw else message
    decoded = decode_command(taken, slot)
    assert (decoded.measurement_sequence, decoded.slot, decoded.force_n) == (41, slot, -250.0)
    assert isinstance(decoded.force_n, ForceRequest) and decoded.force_n.damping_n_s_m == 2000.0
    assert math.isnan(decoded.force_n.damper_current_a)
    damper = SemiActiveDamper(DamperMap.linear_map(300.0, 4000.0), 1e-3, 1500.0, resume_ramp_time_s=0.0)
    # The damping field sets the level, not the force: 2000 N s/m at 0.5 m/s is -1000 N, not -250 N.
    assert damper.apply(decoded.force_n, 0.5).applied_force_n == pytest.approx(-1000.0)


def test_without_a_damper_command_the_force_is_a_plain_float():
    # The default damper_command is NONE: a message that leaves the damper fields at their default
    # (0.0, which would be a real command of the softest setting) commands no damper.
    for message in (command(), command(damping_n_s_m=math.nan, damper_current_a=math.nan)):
        decoded = decode_command(rclpy_serialization.serialize_message(message))
        assert type(decoded.force_n) is float and decoded.force_n == -250.0
        assert decode_command(message) is message   # a message without one is taken as it is
    current = decode_command(rclpy_serialization.serialize_message(command(
        damper_command=ForceCommand.DAMPER_COMMAND_CURRENT, damping_n_s_m=math.nan, damper_current_a=1.2)))
    assert current.force_n.damper_current_a == 1.2 and math.isnan(current.force_n.damping_n_s_m)
