# lostplot_base: the utilities every other library uses. Status (the one
# error type), whole-or-nothing output files (file_io), shortest round-trip
# number formatting and strict number parsing, the JSON writer, SHA-256 of
# inputs (OpenSSL libcrypto) and the strict YAML reader of the configs
# (yaml-cpp; its header exposes yaml-cpp types, so yaml-cpp is public here).
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)

lostplot_add_library(base
  SOURCES
    src/file_io.cc
    src/json_writer.cc
    src/number_format.cc
    src/sha256.cc
    src/yaml_reader.cc
  PUBLIC yaml-cpp
  PRIVATE PkgConfig::LIBCRYPTO Threads::Threads
)
