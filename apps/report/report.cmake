# `lostplot report`: its sources and its front end, embedded at build time.
# Included from apps/CMakeLists.txt after the lostplot target exists.
set(_report_dir ${CMAKE_CURRENT_LIST_DIR})
set(_report_assets ${CMAKE_CURRENT_BINARY_DIR}/report_assets.cc)
# Always run; the script itself skips unchanged inputs (stamp file).
add_custom_target(lostplot_report_assets
  COMMAND ${CMAKE_COMMAND} -DREPORT_DIR=${_report_dir} -DOUT=${_report_assets}
    -P ${_report_dir}/embed_assets.cmake
  BYPRODUCTS ${_report_assets}
  COMMENT "Embedding the report front end"
  VERBATIM)
target_sources(lostplot PRIVATE
  ${_report_dir}/../report_command.cc
  ${_report_dir}/../report_page.cc
  ${_report_dir}/../progress.cc
  ${_report_assets})
target_include_directories(lostplot PRIVATE ${_report_dir})
add_dependencies(lostplot lostplot_report_assets)
