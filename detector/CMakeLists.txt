# The core library: streams, readers, Welch PSD, band metrics, the window
# analyzer and the online detector. Eigen and FFTW3 only.
add_library(lostplot_detector
  src/band_metrics.cc
  src/black_box_detector.cc
  src/config_yaml.cc
  src/detector.cc
  src/detector_config.cc
  src/file_io.cc
  src/imu_consistency.cc
  src/log_psd.cc
  src/number_format.cc
  src/sample_rate_monitor.cc
  src/stream.cc
  src/welch.cc
  src/window_analyzer.cc
  src/yaml_reader.cc
)
add_library(lostplot::detector ALIAS lostplot_detector)
target_include_directories(lostplot_detector PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(lostplot_detector
  PUBLIC Eigen3::Eigen
  PRIVATE PkgConfig::FFTW3 yaml-cpp lostplot_warnings)
add_subdirectory(readers)
