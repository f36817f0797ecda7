# Tests of the log readers: round trips through the writers in
# log_writers.h, bad input, and the real logs in ../shared/data through the
# lostplot executable (skipped when that folder is absent).
if(NOT TARGET lostplot::readers)
  return()
endif()
# The text fuzz targets' bounded smoke run (stream CSV and YAML configs).
set(fuzz_smoke_libs lostplot::readers)
set(fuzz_smoke_defs "")
if(TARGET lostplot::service)
  list(APPEND fuzz_smoke_libs lostplot::service)
  list(APPEND fuzz_smoke_defs LOSTPLOT_FUZZ_HAVE_SERVICE=1)
endif()
if(TARGET lostplot::sim)
  list(APPEND fuzz_smoke_libs lostplot::sim)
  list(APPEND fuzz_smoke_defs LOSTPLOT_FUZZ_HAVE_SIM=1)
endif()
lostplot_add_test(fuzz_smoke_test SOURCES fuzz_smoke_test.cc LIBS ${fuzz_smoke_libs}
  LABELS readers)
target_include_directories(fuzz_smoke_test PRIVATE ${PROJECT_SOURCE_DIR}/fuzz)
target_compile_definitions(fuzz_smoke_test PRIVATE ${fuzz_smoke_defs})

# The test writers compress with the same libraries the optional readers
# use; without all of them the reader tests are left out (and say so), the
# product itself still builds.
pkg_check_modules(LOSTPLOT_TEST_LZ4 IMPORTED_TARGET liblz4)
pkg_check_modules(LOSTPLOT_TEST_ZSTD IMPORTED_TARGET libzstd)
find_package(BZip2)
find_package(SQLite3)
find_package(ZLIB)
if(NOT (LOSTPLOT_TEST_LZ4_FOUND AND LOSTPLOT_TEST_ZSTD_FOUND AND BZIP2_FOUND AND
        SQLite3_FOUND AND ZLIB_FOUND))
  message(WARNING "readers tests left out: they need liblz4-dev, libzstd-dev, "
                  "libbz2-dev, libsqlite3-dev and zlib1g-dev (scripts/setup installs them)")
  return()
endif()
lostplot_add_test(readers_test
  SOURCES dataflash_test.cc ros_bags_test.cc text_logs_test.cc ulog_test.cc imu_test.cc
          real_data_test.cc fuzz_corpus_test.cc streaming_test.cc
  LIBS lostplot::readers PkgConfig::LOSTPLOT_TEST_LZ4 PkgConfig::LOSTPLOT_TEST_ZSTD
       BZip2::BZip2 SQLite::SQLite3 ZLIB::ZLIB
  LABELS readers)
target_compile_definitions(readers_test PRIVATE LOSTPLOT_WRITERS_COMPRESSION=1)

# The generator of the fuzz corpus seeds (run by hand; see its comment).
add_executable(readers_make_fuzz_seeds make_fuzz_seeds.cc)
target_compile_definitions(readers_make_fuzz_seeds PRIVATE LOSTPLOT_WRITERS_COMPRESSION=1)
target_link_libraries(readers_make_fuzz_seeds PRIVATE PkgConfig::LOSTPLOT_TEST_LZ4
  PkgConfig::LOSTPLOT_TEST_ZSTD BZip2::BZip2 ZLIB::ZLIB lostplot_warnings)
