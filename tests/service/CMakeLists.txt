# The live service: library units, `lostplot serve` end to end (stdin and
# UDP on 127.0.0.1), and the ROS node when it is built.
lostplot_add_test(service_library_test SOURCES service_library_test.cc
  LIBS lostplot::service lostplot_alloc_counter LABELS service)
lostplot_add_test(serve_cli_test SOURCES serve_cli_test.cc
  LIBS lostplot::service LABELS service)
# The ROS test skips with a message when the node was not built (no ROS).
lostplot_add_test(ros_node_test SOURCES ros_node_test.cc
  LIBS lostplot::service LABELS service ros)
if(TARGET lostplot_ros_node)
  target_compile_definitions(ros_node_test PRIVATE
    LOSTPLOT_ROS_NODE="$<TARGET_FILE:lostplot_ros_node>"
    LOSTPLOT_ROS_DIR="${PROJECT_SOURCE_DIR}/apps/ros")
  add_dependencies(ros_node_test lostplot_ros_node)
endif()
