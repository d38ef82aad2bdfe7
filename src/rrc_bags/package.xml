<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rrc_bags</name>
  <version>0.1.0</version>
  <description>Bags of rrcsim runs (rosbag2 as Jazzy writes it: MCAP, metadata v9): the writer, reading, the ISO score of a bag alone, recovery and plots; rosbags only, never rclpy.</description>
  <maintainer email="rrcsim@example.org">rrcsim team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rrc_description</exec_depend>
  <exec_depend>rrc_ros</exec_depend>
  <exec_depend>metrics_node</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
