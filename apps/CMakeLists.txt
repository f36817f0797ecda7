# The lostplot executable: one thin front end with git-style subcommands.
# Each subcommand lives in its own <name>_command.cc and only parses
# arguments and calls the libraries.
add_executable(lostplot
  main.cc
  calibrate_command.cc
  cli_common.cc
  detect_command.cc
  evaluate_command.cc
  inspect_command.cc
  label_command.cc
  psd_command.cc
  serve_command.cc
  simulate_command.cc
  campaign_command.cc
)
target_compile_definitions(lostplot PRIVATE LOSTPLOT_VERSION="${LOSTPLOT_VERSION}")
target_link_libraries(lostplot PRIVATE lostplot::detector lostplot::readers CLI11::CLI11
  lostplot_warnings)
target_link_libraries(lostplot PRIVATE lostplot::calib lostplot::evaluation)
if(TARGET lostplot_sim)
  target_link_libraries(lostplot PRIVATE lostplot::sim)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/report/report.cmake)
target_link_libraries(lostplot PRIVATE lostplot::service)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ros/CMakeLists.txt)
  add_subdirectory(ros)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ros2/CMakeLists.txt)
  add_subdirectory(ros2)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/mpi.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/replicate.cmake)
