# nav2_msgs, reduced to NavigateToPose (the one Nav2 interface vinum_bt uses), for machines
# without ROS 2 Jazzy installed: `vinum ros2 build-interfaces` builds it from the wheels.
# The definition is ../../action/NavigateToPose.action, the Jazzy file verbatim, so the
# generated type (fields, constants, RIHS01 type hash) is the one a real Nav2 speaks.
cmake_minimum_required(VERSION 3.8)
project(nav2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

configure_file(${CMAKE_CURRENT_SOURCE_DIR}/../../action/NavigateToPose.action
               ${CMAKE_CURRENT_BINARY_DIR}/defs/action/NavigateToPose.action COPYONLY)
rosidl_generate_interfaces(${PROJECT_NAME}
  "${CMAKE_CURRENT_BINARY_DIR}/defs:action/NavigateToPose.action"
  DEPENDENCIES builtin_interfaces geometry_msgs action_msgs)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
