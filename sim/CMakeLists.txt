# The simulation harness: MuJoCo quadrotor, sensors, EKF, faults, campaigns.
# MuJoCo only here; yaml-cpp for the scenario, fault and campaign files.
# Debian's mujocoConfig.cmake (2.2.2) lists /usr/include/libqhull_r/ among
# its include folders, which exists only with libqhull-dev; so the library and
# header are found directly.
find_path(LOSTPLOT_MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(LOSTPLOT_MUJOCO_LIBRARY mujoco REQUIRED)
add_library(lostplot_mujoco INTERFACE)
target_include_directories(lostplot_mujoco SYSTEM INTERFACE ${LOSTPLOT_MUJOCO_INCLUDE_DIR})
target_link_libraries(lostplot_mujoco INTERFACE ${LOSTPLOT_MUJOCO_LIBRARY})
find_package(Threads REQUIRED)

lostplot_add_library(sim
  SOURCES
    src/campaign.cc
    src/campaign_shard.cc
    src/config.cc
    src/controller.cc
    src/digest.cc
    src/dynamics.cc
    src/ekf.cc
    src/faults.cc
    src/flight.cc
    src/flight_loop.cc
    src/labels.cc
    src/random.cc
    src/sensors.cc
    src/simulation.cc
    src/trajectory.cc
    src/yaml_util.cc
  PUBLIC lostplot::detector Eigen3::Eigen
  PRIVATE lostplot_mujoco yaml-cpp Threads::Threads
)
# Where the bundled MJCF airframes are (LOSTPLOT_MODELS_DIR overrides it at
# run time).
target_compile_definitions(lostplot_sim PRIVATE
  LOSTPLOT_SIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
include(${CMAKE_CURRENT_SOURCE_DIR}/multi_estimator.cmake)
