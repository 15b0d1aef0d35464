# vinum_interfaces: generates the PruneVine action from the one definition that
# vinum_bt itself reads (../action/PruneVine.action), so the two never drift apart.
cmake_minimum_required(VERSION 3.8)
project(vinum_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

configure_file(${CMAKE_CURRENT_SOURCE_DIR}/../action/PruneVine.action
               ${CMAKE_CURRENT_BINARY_DIR}/defs/action/PruneVine.action COPYONLY)
rosidl_generate_interfaces(${PROJECT_NAME}
  "${CMAKE_CURRENT_BINARY_DIR}/defs:action/PruneVine.action"
  DEPENDENCIES geometry_msgs action_msgs)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
