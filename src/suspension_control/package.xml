<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypenamespace="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>suspension_control</name>
  <version>0.1.0</version>
  <description>Active-suspension controllers: offline H-infinity/LPV design, the rho-scheduled controller node, MCAP recording, replay and analysis.</description>
  <maintainer email="maintainers@suspension-stack.org">Suspension stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>suspension_msgs</exec_depend>
  <exec_depend>suspension_core</exec_depend>
  <exec_depend>suspension_ros</exec_depend>
  <!-- The demo starts plant_node as a process; the sweeps (suspension_control.sweeps) step its
       2-DOF backend in their own process (docs/architecture.md, rule 3). -->
  <exec_depend>quarter_car_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
