# The ROS 2 node (apps/ros2): the generated types against a real ROS 2
# recording, and the node end to end on the loopback. Built only with the
# node (CycloneDDS found).
if(NOT TARGET lostplot_ros2_node)
  return()
endif()
pkg_check_modules(LOSTPLOT_TEST_ZSTD REQUIRED IMPORTED_TARGET libzstd)
add_library(lostplot_ros2_test_util STATIC mcap_messages.cc)
target_link_libraries(lostplot_ros2_test_util PUBLIC GTest::gtest PkgConfig::LOSTPLOT_TEST_ZSTD)
lostplot_add_test(ros2_cdr_test SOURCES ros2_cdr_test.cc
  LIBS lostplot::ros2 lostplot::readers lostplot_ros2_test_util LABELS ros2)
lostplot_add_test(ros2_node_test SOURCES ros2_node_test.cc
  LIBS lostplot::ros2 lostplot::readers lostplot_ros2_test_util LABELS ros2)
target_compile_definitions(ros2_node_test PRIVATE
  LOSTPLOT_ROS2_EXE="$<TARGET_FILE:lostplot_ros2_node>")
add_dependencies(ros2_node_test lostplot_ros2_node)
