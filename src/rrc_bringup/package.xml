<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rrc_bringup</name>
  <version>0.1.0</version>
  <description>The node graph's tooling (bring-up, launch files, recorder, replay, introspection, swaps, composition, Foxglove, soak) and the rrcsim command, which dispatches to the simulator, the studies and the bags.</description>
  <maintainer email="rrcsim@example.org">rrcsim team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rrc_control</exec_depend>
  <exec_depend>rrc_ros</exec_depend>
  <exec_depend>rrc_description</exec_depend>
  <exec_depend>torque_loop_node</exec_depend>
  <exec_depend>arm_sim_node</exec_depend>
  <exec_depend>ct_controller_node</exec_depend>
  <exec_depend>trajectory_node</exec_depend>
  <exec_depend>metrics_node</exec_depend>
  <exec_depend>rrc_sim</exec_depend>
  <exec_depend>rrc_bags</exec_depend>
  <exec_depend>rrc_studies</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-setproctitle</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>controller_manager_msgs</exec_depend>
  <exec_depend>launch_xml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
