"""A minimal controller: answers every measurement with one force command at once.

``ros2 run suspension_control responder`` applies a plain linear damper,
``force_n = -damping_n_s_m * deflection_rate_m_s``, and copies the measurement's stamp
and sequence number into the command. It is the smallest correct lockstep partner of the
plant node: for checking the ROS plumbing and as the baseline of the lockstep benchmarks.
Its parameters are the table :data:`PARAMETERS`; the damping may change at run time.
"""
from __future__ import annotations

import sys
from typing import Any, Optional

from rclpy.node import Node

from suspension_core.parameters import ParameterSpec, ParameterTable
from suspension_msgs.msg import ForceCommand, PlantMeasurement
from suspension_ros.node_runner import run_node
from suspension_ros.parameters import declare_table, guard_changes
from suspension_ros.qos import SAMPLE_QOS

PROGRAM = "responder"

#: The responder's parameters.
PARAMETERS = ParameterTable(PROGRAM, (
    ParameterSpec("damping_n_s_m", 0.0, "Damping of the force law force_n = -d * deflection_rate [N s/m]",
                  0.0, 1.0e5),
    ParameterSpec("measurement_topic", "/suspension/measurement", "PlantMeasurement topic to answer", runtime=False),
    ParameterSpec("command_topic", "/suspension/force_command", "ForceCommand topic to publish", runtime=False),
))


class Responder(Node):
    """Answer each PlantMeasurement with a ForceCommand (linear damper law)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(PROGRAM, **kwargs)
        values = declare_table(self, PARAMETERS)
        self._damping = float(values["damping_n_s_m"])
        self.answered = 0
        self._pub = self.create_publisher(ForceCommand, values["command_topic"], SAMPLE_QOS)
        self.create_subscription(PlantMeasurement, values["measurement_topic"], self._on_measurement, SAMPLE_QOS)
        guard_changes(self, PARAMETERS, values, self._apply_changes)

    def _apply_changes(self, changes: dict[str, Any]) -> Optional[str]:
        if "damping_n_s_m" in changes:
            self._damping = float(changes["damping_n_s_m"])
        return None

    def _on_measurement(self, msg: PlantMeasurement) -> None:
        cmd = ForceCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = "responder"
        cmd.measurement_sequence = msg.sequence
        cmd.force_n = -self._damping * msg.deflection_rate_m_s
        cmd.rho = float("nan")
        self._pub.publish(cmd)
        self.answered += 1

    def stop(self) -> None:
        """At shutdown: say how many measurements were answered."""
        self.get_logger().info(f"answered {self.answered} measurements")


def main(args: list[str] | None = None) -> int:
    """Run the responder until Ctrl-C or SIGTERM (0); 2 for a refused parameter."""
    return run_node(PROGRAM, Responder, args)


if __name__ == "__main__":
    sys.exit(main())
