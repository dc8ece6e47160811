<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypenamespace="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>suspension_ros</name>
  <version>0.1.0</version>
  <description>The ROS side that every node of the suspension stack shares: the node runner (start, spin, clean shutdown, exit codes), parameter declaration from a suspension_core table, QoS profiles and executors.</description>
  <maintainer email="maintainers@suspension-stack.org">Suspension stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>suspension_core</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
