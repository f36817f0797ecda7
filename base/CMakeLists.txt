# lostplot_base: the utilities every other library uses. Status (the one
# error type), whole-or-nothing output files (file_io), shortest round-trip
# number formatting and strict number parsing, the JSON writer, SHA-256 of
# inputs (OpenSSL libcrypto) and the strict YAML reader of the configs
# (yaml-cpp; its header exposes yaml-cpp types, so yaml-cpp is public here).
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)

add_library(lostplot_base
  src/file_io.cc
  src/json_writer.cc
  src/number_format.cc
  src/sha256.cc
  src/yaml_reader.cc
)
add_library(lostplot::base ALIAS lostplot_base)
target_include_directories(lostplot_base PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(lostplot_base
  PUBLIC yaml-cpp
  PRIVATE PkgConfig::LIBCRYPTO Threads::Threads lostplot_warnings)
