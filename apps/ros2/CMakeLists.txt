# lostplot_ros2: the service as a ROS 2 node over CycloneDDS alone (Debian's
# cyclonedds-dev and cyclonedds-tools; no ROS 2 installation). The message
# and service types are IDL written from the ROS 2 definitions (idl/),
# compiled by idlc at build time. Skipped, with a message, without CycloneDDS.
find_package(CycloneDDS QUIET CONFIG)
find_program(LOSTPLOT_IDLC idlc)
if(NOT CycloneDDS_FOUND OR NOT LOSTPLOT_IDLC)
  message(STATUS "lostplot: CycloneDDS (cyclonedds-dev, cyclonedds-tools) not found; "
                 "the ROS 2 node is not built")
  return()
endif()
enable_language(C)

# The generated C types (one .c/.h per IDL file), as a library of their own.
set(LOSTPLOT_ROS2_IDL builtin_interfaces std_msgs geometry_msgs nav_msgs sensor_msgs diagnostic_msgs
  std_srvs)
set(idl_files "")
foreach(name ${LOSTPLOT_ROS2_IDL})
  list(APPEND idl_files ${CMAKE_CURRENT_SOURCE_DIR}/idl/${name}.idl)
endforeach()
idlc_generate(TARGET lostplot_ros2_idl FILES ${idl_files}
  INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/idl DEFAULT_EXTENSIBILITY final)
# (The generated sources stay private to it; its users get the headers.)
add_library(lostplot_ros2_types STATIC)
target_link_libraries(lostplot_ros2_types PRIVATE lostplot_ros2_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(lostplot_ros2_types PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(lostplot_ros2_types PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_library(lostplot::ros2_types ALIAS lostplot_ros2_types)

# The node library (used by the executable and the tests) and the executable.
add_library(lostplot_ros2 STATIC ros2_node.cc ros2_cdr.cc)
add_library(lostplot::ros2 ALIAS lostplot_ros2)
target_include_directories(lostplot_ros2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lostplot_ros2 PUBLIC lostplot::service lostplot::ros2_types
  PRIVATE lostplot_warnings)
add_executable(lostplot_ros2_node main.cc)
set_target_properties(lostplot_ros2_node PROPERTIES OUTPUT_NAME lostplot_ros2)
target_compile_definitions(lostplot_ros2_node PRIVATE LOSTPLOT_VERSION="${LOSTPLOT_VERSION}")
target_link_libraries(lostplot_ros2_node PRIVATE lostplot::ros2 CLI11::CLI11 lostplot_warnings)

# `lostplot inspect --features` tells whether the node was built.
target_compile_definitions(lostplot PRIVATE LOSTPLOT_ROS2_NODE=1)
