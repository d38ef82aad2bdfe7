<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rrc_studies</name>
  <version>0.1.0</version>
  <description>The studies on the headless simulator: the model's stated facts, the Chapter 3 analysis (each joint alone, the torque loops), identification from a run or a bag, the thesis's findings reproduced and their robustness, sweeps on Dask, the swap survey and the speed figures; no ROS graph.</description>
  <maintainer email="rrcsim@example.org">rrcsim team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rrc_control</exec_depend>
  <exec_depend>rrc_description</exec_depend>
  <exec_depend>arm_sim_node</exec_depend>
  <exec_depend>torque_loop_node</exec_depend>
  <exec_depend>trajectory_node</exec_depend>
  <exec_depend>metrics_node</exec_depend>
  <exec_depend>rrc_sim</exec_depend>
  <exec_depend>rrc_bags</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-control</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
