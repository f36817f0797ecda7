# Issue 9: the sliding-window smoother on Ceres and flights with several
# estimators side by side. Ceres only here (and in calib/), and optional:
# without it these targets are left out.
find_package(Ceres QUIET)
if(NOT Ceres_FOUND)
  message(STATUS "lostplot: Ceres not found; the smoother and replicate are unavailable")
  return()
endif()
add_library(lostplot_sim_multi
  ${CMAKE_CURRENT_LIST_DIR}/src/smoother.cc
  ${CMAKE_CURRENT_LIST_DIR}/src/multi_estimator.cc
  ${CMAKE_CURRENT_LIST_DIR}/src/multi_estimator_config.cc
  ${CMAKE_CURRENT_LIST_DIR}/src/multi_campaign.cc
)
target_include_directories(lostplot_sim_multi PRIVATE ${CMAKE_CURRENT_LIST_DIR}/src)
add_library(lostplot::sim_multi ALIAS lostplot_sim_multi)
target_link_libraries(lostplot_sim_multi
  PUBLIC lostplot::sim lostplot::detector Eigen3::Eigen
  PRIVATE Ceres::ceres lostplot_mujoco yaml-cpp Threads::Threads lostplot_warnings)
