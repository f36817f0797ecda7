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

# The service config's libFuzzer target (scripts/fuzz; see
# detector/readers/fuzz/text_fuzz_bodies.h).
if(LOSTPLOT_FUZZ)
  add_executable(fuzz_service_config ${PROJECT_SOURCE_DIR}/detector/readers/fuzz/text_fuzzer.cc)
  target_compile_definitions(fuzz_service_config PRIVATE LOSTPLOT_FUZZ_TEXT=ServiceConfig
    LOSTPLOT_FUZZ_HAVE_SERVICE=1)
  target_compile_options(fuzz_service_config PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_service_config PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_service_config PRIVATE lostplot::service lostplot::readers)
endif()
