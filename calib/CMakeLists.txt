# Learning from data: the calibrator (healthy windows -> detector config),
# labelers (ground truth, consensus), the evaluator (PR curves, PR-AUC,
# event metrics) and the Ceres speed model. Ceres only here, and optional:
# without it --speed-model reports that it is unavailable.
find_package(Ceres QUIET)
find_package(Boost 1.71 REQUIRED)  # Boost.Math (chi-square quantiles), headers only

lostplot_add_library(calib
  SOURCES
    src/baselines.cc
    src/comparison.cc
    src/calibration_stats.cc
    src/calibrator.cc
    src/evaluator.cc
    src/imu_channel.cc
    src/imu_stats.cc
    src/labels.cc
    src/speed_model.cc
    src/stats_inputs.cc
  PUBLIC lostplot::detector
  PRIVATE Boost::headers
)
if(Ceres_FOUND)
  target_link_libraries(lostplot_calib PRIVATE Ceres::ceres)
  target_compile_definitions(lostplot_calib PRIVATE LOSTPLOT_HAVE_CERES=1)
else()
  message(STATUS "lostplot: Ceres not found; calibrate --speed-model is unavailable")
endif()
