# The live service behind `lostplot serve` and the ROS node: several
# estimators watched at once, health hysteresis, staleness, the input queue
# (stdin or UDP on 127.0.0.1) and self-calibration from mergeable
# statistics. yaml-cpp for the service config.
add_library(lostplot_service
  src/input_line.cc
  src/json_lines.cc
  src/service.cc
  src/service_config.cc
  src/service_runner.cc
)
add_library(lostplot::service ALIAS lostplot_service)
target_include_directories(lostplot_service PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(lostplot_service
  PUBLIC lostplot::calib lostplot::detector Threads::Threads
  PRIVATE yaml-cpp lostplot_warnings)
