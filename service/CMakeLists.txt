# The live service behind `lostplot serve` and the ROS node: several
# estimators watched at once, health hysteresis, staleness, the input queue
# (stdin or UDP on 127.0.0.1) and self-calibration from mergeable
# statistics. yaml-cpp for the service config.
lostplot_add_library(service
  SOURCES
    src/imu_sync.cc
    src/input_line.cc
    src/json_lines.cc
    src/service.cc
    src/service_config.cc
    src/service_runner.cc
  PUBLIC lostplot::calib lostplot::detector Threads::Threads
  PRIVATE yaml-cpp
)
