<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypenamespace="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>suspension_core</name>
  <version>0.1.0</version>
  <description>The pure-Python core of the suspension stack (numpy, scipy, PyYAML; no ROS, MuJoCo or solver): configuration errors and the YAML loader, the field validator and path policy, vehicle parameters and suspension tables, the state-space type and the linear 2-DOF models, discretization, polytope weights, the vertex-controller file format, the Skyhook law and node parameter tables.</description>
  <maintainer email="maintainers@suspension-stack.org">Suspension stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
