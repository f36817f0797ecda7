# One benchmark executable, lostplot_bench, built from every bench/*_bench.cc.
# Each benchmark compares against a baseline in the same run.
file(GLOB LOSTPLOT_BENCH_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
add_executable(lostplot_bench ${LOSTPLOT_BENCH_SOURCES})
target_link_libraries(lostplot_bench PRIVATE lostplot::detector
  benchmark::benchmark benchmark::benchmark_main PkgConfig::FFTW3
  lostplot_warnings)
foreach(lib lostplot::calib lostplot::sim lostplot::sim_multi lostplot::readers lostplot::service)
  if(TARGET ${lib})
    target_link_libraries(lostplot_bench PRIVATE ${lib})
    string(REPLACE "lostplot::" "" part ${lib})
    string(TOUPPER ${part} part)
    target_compile_definitions(lostplot_bench PRIVATE LOSTPLOT_HAVE_${part}=1)
  endif()
endforeach()
target_compile_definitions(lostplot_bench PRIVATE
  LOSTPLOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The load generator of bench/ros2_node_cpu.sh (ROS 2 node's CPU and memory)
# and its floor (a bare CycloneDDS participant with the node's readers).
if(TARGET lostplot_ros2_node)
  add_executable(lostplot_ros2_load ros2_load.cc)
  target_link_libraries(lostplot_ros2_load PRIVATE lostplot::ros2_types lostplot_warnings)
  add_executable(lostplot_ros2_sink ros2_sink.cc)
  target_link_libraries(lostplot_ros2_sink PRIVATE lostplot::ros2_types lostplot_warnings)
endif()
