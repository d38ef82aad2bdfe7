# controller_manager_msgs as ROS 2 Jazzy ships it (ros2_control's jazzy branch, 4.46.0, definitions
# unchanged since c5932f445), for machines whose ROS 2 comes from PyPI wheels: `make setup` builds
# it with rosidl into the venv's prefix, like tf2_msgs (see interfaces/README.md). The plant's
# controller manager serves its services (arm_sim_node/ros_controller_manager.py).
cmake_minimum_required(VERSION 3.16)
project(controller_manager_msgs)

find_package(ament_cmake REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(lifecycle_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(rosidl_default_generators REQUIRED)

set(msg_files
  msg/ControllerState.msg
  msg/ChainConnection.msg
  msg/HardwareComponentState.msg
  msg/HardwareInterface.msg
  msg/NamedLifecycleState.msg
  msg/ControllerManagerActivity.msg
)
set(srv_files
  srv/ConfigureController.srv
  srv/ListControllers.srv
  srv/ListControllerTypes.srv
  srv/ListHardwareComponents.srv
  srv/ListHardwareInterfaces.srv
  srv/LoadController.srv
  srv/ReloadControllerLibraries.srv
  srv/SetHardwareComponentState.srv
  srv/SwitchController.srv
  srv/UnloadController.srv
  srv/CleanupController.srv
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  DEPENDENCIES builtin_interfaces lifecycle_msgs std_msgs
)
ament_export_dependencies(rosidl_default_runtime)

# As in interfaces/tf2_msgs: the ROS 2 wheels' exported Python-binding targets name the include
# directories of the machine that built them (/opt/python/cp311-cp311/...: Python.h and numpy's
# headers); point them at this interpreter's. A full ROS install has none of these paths.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _imported)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs AND "${_dirs}" MATCHES "/opt/python/")
    list(FILTER _dirs EXCLUDE REGEX "^/opt/python/")
    list(APPEND _dirs ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_dirs}")
  endif()
endforeach()

ament_package()
