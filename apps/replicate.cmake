# lostplot replicate (issue 9): needs the multi-estimator simulation, which
# needs Ceres; without it the subcommand says it is unavailable.
target_sources(lostplot PRIVATE ${CMAKE_CURRENT_LIST_DIR}/replicate_command.cc)
if(TARGET lostplot_sim_multi)
  target_link_libraries(lostplot PRIVATE lostplot::sim_multi)
  target_compile_definitions(lostplot PRIVATE LOSTPLOT_HAVE_REPLICATE=1)
endif()
