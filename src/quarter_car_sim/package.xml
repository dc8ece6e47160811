<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypenamespace="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quarter_car_sim</name>
  <version>0.1.0</version>
  <description>Quarter-car plant: MuJoCo multi-body model and 2-DOF backend, road profiles, the plant node.</description>
  <maintainer email="maintainers@suspension-stack.org">Suspension stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>suspension_msgs</exec_depend>
  <exec_depend>suspension_core</exec_depend>
  <exec_depend>suspension_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
