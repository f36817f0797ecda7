# lostplot_ros_node: the service on ROS 1 (Debian's ros-core, roscpp and
# message packages). Skipped, with a message, when they are not installed.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LOSTPLOT_ROSCPP QUIET IMPORTED_TARGET roscpp rosconsole
  roscpp_serialization rostime)
find_path(LOSTPLOT_ROS_MSGS_INCLUDE nav_msgs/Odometry.h)
find_path(LOSTPLOT_ROS_DIAG_INCLUDE diagnostic_msgs/DiagnosticArray.h)
find_path(LOSTPLOT_ROS_SRVS_INCLUDE std_srvs/SetBool.h)
find_path(LOSTPLOT_ROS_GEOM_INCLUDE geometry_msgs/TwistStamped.h)
find_path(LOSTPLOT_ROS_SENSOR_INCLUDE sensor_msgs/Imu.h)
find_package(Boost QUIET COMPONENTS system)
if(NOT LOSTPLOT_ROSCPP_FOUND OR NOT LOSTPLOT_ROS_MSGS_INCLUDE OR NOT LOSTPLOT_ROS_DIAG_INCLUDE
   OR NOT LOSTPLOT_ROS_SRVS_INCLUDE OR NOT LOSTPLOT_ROS_GEOM_INCLUDE
   OR NOT LOSTPLOT_ROS_SENSOR_INCLUDE OR NOT Boost_FOUND)
  message(STATUS "lostplot: ROS 1 (roscpp, nav/geometry/sensor/diagnostic msgs, std_srvs) not found; "
                 "the ROS node is not built")
  return()
endif()
add_executable(lostplot_ros_node lostplot_ros_node.cc)
target_link_libraries(lostplot_ros_node PRIVATE lostplot::service PkgConfig::LOSTPLOT_ROSCPP
  cpp_common Boost::system lostplot_warnings)
# ROS headers are not -Wpedantic clean.
target_compile_options(lostplot_ros_node PRIVATE -Wno-pedantic -Wno-unused-parameter
  -Wno-deprecated-copy -Wno-deprecated-declarations)
# A ROS package folder in the build tree (package.xml, launch file and the
# node), so that `roslaunch lostplot lostplot.launch` finds it with
# ROS_PACKAGE_PATH=<build>/apps/ros/package.
set(LOSTPLOT_ROS_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/package/lostplot)
set_target_properties(lostplot_ros_node PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${LOSTPLOT_ROS_PACKAGE_DIR})
configure_file(package.xml ${LOSTPLOT_ROS_PACKAGE_DIR}/package.xml COPYONLY)
configure_file(lostplot.launch ${LOSTPLOT_ROS_PACKAGE_DIR}/lostplot.launch COPYONLY)
