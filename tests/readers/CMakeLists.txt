# Tests of the log readers: round trips through the writers in
# log_writers.h, bad input, and the real logs in ../shared/data through the
# lostplot executable (skipped when that folder is absent).
if(NOT TARGET lostplot::readers)
  return()
endif()
pkg_check_modules(LOSTPLOT_TEST_LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(LOSTPLOT_TEST_ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(BZip2 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
lostplot_add_test(readers_test
  SOURCES dataflash_test.cc ros_bags_test.cc text_logs_test.cc ulog_test.cc
          real_data_test.cc fuzz_corpus_test.cc
  LIBS lostplot::readers PkgConfig::LOSTPLOT_TEST_LZ4 PkgConfig::LOSTPLOT_TEST_ZSTD
       BZip2::BZip2 SQLite::SQLite3 ZLIB::ZLIB
  LABELS readers)
target_compile_definitions(readers_test PRIVATE LOSTPLOT_WRITERS_COMPRESSION=1)

# The generator of the fuzz corpus seeds (run by hand; see its comment).
add_executable(readers_make_fuzz_seeds make_fuzz_seeds.cc)
target_compile_definitions(readers_make_fuzz_seeds PRIVATE LOSTPLOT_WRITERS_COMPRESSION=1)
target_link_libraries(readers_make_fuzz_seeds PRIVATE PkgConfig::LOSTPLOT_TEST_LZ4
  PkgConfig::LOSTPLOT_TEST_ZSTD BZip2::BZip2 ZLIB::ZLIB lostplot_warnings)
