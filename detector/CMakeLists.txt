# The core library: streams, Welch PSD, band metrics, the window
# analyzer and the online detector. Eigen and FFTW3 only.
lostplot_add_library(detector
  SOURCES
    src/band_metrics.cc
    src/black_box_detector.cc
    src/config_yaml.cc
    src/detector.cc
    src/detector_config.cc
    src/imu_consistency.cc
    src/imu_delay_line.cc
    src/labels.cc
    src/log_psd.cc
    src/sample_rate_monitor.cc
    src/signal_options.cc
    src/stream.cc
    src/welch.cc
    src/window_analyzer.cc
  PUBLIC lostplot::base Eigen3::Eigen
  PRIVATE PkgConfig::FFTW3 yaml-cpp Threads::Threads
)
# fast_float (Debian's header-only libfast-float-dev) parses the stream
# CSV's numbers in its fast path; without it std::from_chars does (the same
# correctly rounded values, somewhat slower).
find_path(LOSTPLOT_FAST_FLOAT_INCLUDE fast_float/fast_float.h)
if(LOSTPLOT_FAST_FLOAT_INCLUDE)
  target_include_directories(lostplot_detector SYSTEM PRIVATE
    ${LOSTPLOT_FAST_FLOAT_INCLUDE})
  target_compile_definitions(lostplot_detector PRIVATE LOSTPLOT_HAVE_FAST_FLOAT=1)
endif()
