<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>controller_manager_msgs</name>
  <version>4.46.0</version>
  <description>Messages and services for the controller manager (ros2_control), built here because
    ROS 2 Jazzy's controller_manager_msgs has no wheel on PyPI; the jazzy branch's definitions,
    so the same type hashes.</description>
  <maintainer email="rrcsim@example.org">rrcsim team</maintainer>
  <license>BSD</license>
  <url>https://github.com/ros-controls/ros2_control/tree/jazzy/controller_manager_msgs</url>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <build_depend>builtin_interfaces</build_depend>
  <build_depend>lifecycle_msgs</build_depend>
  <build_depend>std_msgs</build_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
