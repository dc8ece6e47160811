"""A minimal controller: answers every measurement with one force command at once.

``ros2 run suspension_control responder`` applies a plain linear damper,
``force_n = -damping_n_s_m * deflection_rate_m_s``, and copies the measurement's stamp
and sequence number into the command. It is the smallest correct lockstep partner of the
plant node: for checking the ROS plumbing and as the baseline of the lockstep benchmarks.
"""
from __future__ import annotations

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node

from suspension_ros.qos import SAMPLE_QOS
from suspension_msgs.msg import ForceCommand, PlantMeasurement

from suspension_ros.executors import make_executor, spin_until_shutdown


class Responder(Node):
    """Answer each PlantMeasurement with a ForceCommand (linear damper law)."""

    def __init__(self) -> None:
        super().__init__("responder")
        self.declare_parameter(
            "damping_n_s_m", 0.0,
            ParameterDescriptor(description="Damping of the force law force_n = -d * deflection_rate [N s/m]",
                                floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1.0e5)]))
        self.declare_parameter("measurement_topic", "/suspension/measurement",
                               ParameterDescriptor(description="PlantMeasurement topic to answer"))
        self.declare_parameter("command_topic", "/suspension/force_command",
                               ParameterDescriptor(description="ForceCommand topic to publish"))
        self._damping = float(self.get_parameter("damping_n_s_m").value)
        self.answered = 0
        self._pub = self.create_publisher(ForceCommand, self.get_parameter("command_topic").value, SAMPLE_QOS)
        self.create_subscription(PlantMeasurement, self.get_parameter("measurement_topic").value,
                                 self._on_measurement, SAMPLE_QOS)

    def _on_measurement(self, msg: PlantMeasurement) -> None:
        cmd = ForceCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = "responder"
        cmd.measurement_sequence = msg.sequence
        cmd.force_n = -self._damping * msg.deflection_rate_m_s
        cmd.rho = float("nan")
        self._pub.publish(cmd)
        self.answered += 1


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    node = Responder()
    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        spin_until_shutdown(executor, node.context)
    finally:
        executor.shutdown()
        node.get_logger().info(f"answered {node.answered} measurements")
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
