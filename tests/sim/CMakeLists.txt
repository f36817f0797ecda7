# Simulation tests: one *_test.cc per sim unit, plus the command line.
if(NOT TARGET lostplot_sim)
  return()
endif()
foreach(unit random config trajectory dynamics ekf labels digest simulation faults
        findings campaign)
  lostplot_add_test(sim_${unit}_test SOURCES ${unit}_test.cc
    LIBS lostplot::sim lostplot::detector LABELS sim)
endforeach()
# The flight loop of simulation and multi_estimator (an internal header).
lostplot_add_test(sim_flight_test SOURCES flight_test.cc
  LIBS lostplot::sim lostplot::detector LABELS sim)
target_include_directories(sim_flight_test PRIVATE ${PROJECT_SOURCE_DIR}/sim/src)
lostplot_add_test(sim_cli_test SOURCES cli_test.cc
  LIBS lostplot::sim lostplot::detector LABELS sim cli)
# Change indication across sim, calibrate and evaluate (needs those
# subcommands in the executable).
if(TARGET lostplot_calib)
  lostplot_add_test(sim_regression_test SOURCES regression_test.cc
    LIBS lostplot::detector LABELS sim regression)
endif()
# Issue 9: the smoother and multi-estimator flights (need Ceres).
if(TARGET lostplot_sim_multi)
  lostplot_add_test(sim_smoother_test SOURCES smoother_test.cc LIBS lostplot::sim_multi lostplot::sim LABELS sim)
  lostplot_add_test(sim_multi_estimator_test SOURCES multi_estimator_test.cc LIBS lostplot::sim_multi lostplot::sim LABELS sim)
  lostplot_add_test(sim_replicate_test SOURCES replicate_test.cc LIBS lostplot::detector LABELS sim cli)
endif()
