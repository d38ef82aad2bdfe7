<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rrc_sim</name>
  <version>0.1.0</version>
  <description>The headless simulator: one scheme's closed loop tick by tick, lanes (K closed loops in one process), a scored ISO 9283 run and the test cases' set-up; no ROS.</description>
  <maintainer email="rrcsim@example.org">rrcsim team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rrc_control</exec_depend>
  <exec_depend>rrc_description</exec_depend>
  <exec_depend>arm_sim_node</exec_depend>
  <exec_depend>torque_loop_node</exec_depend>
  <exec_depend>ct_controller_node</exec_depend>
  <exec_depend>trajectory_node</exec_depend>
  <exec_depend>metrics_node</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
