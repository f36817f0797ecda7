# The libFuzzer targets (configure with clang and -DLOSTPLOT_FUZZ=ON;
# scripts/fuzz does it and runs them for a bounded time): one per binary log
# reader (reader_fuzzer.cc) and one per text input (text_fuzzer.cc with the
# bodies of text_fuzz_bodies.h: the stream CSV, the detector config and the
# service config). tests/readers' fuzz_smoke_test runs the text bodies on
# their corpora in the ordinary suite.
option(LOSTPLOT_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(NOT LOSTPLOT_FUZZ)
  return()
endif()

function(lostplot_add_fuzzer name source)
  cmake_parse_arguments(ARG "" "" "DEFINES;LIBS" ${ARGN})
  add_executable(fuzz_${name} ${source})
  target_compile_definitions(fuzz_${name} PRIVATE ${ARG_DEFINES})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_LIBS})
endfunction()

foreach(pair ulog:kULog dataflash:kDataFlash ros1_bag:kRos1Bag mcap:kMcap
        text:kEurocCsv tum:kTumTrajectory)
  string(REPLACE ":" ";" pair ${pair})
  list(GET pair 0 name)
  list(GET pair 1 format)
  lostplot_add_fuzzer(${name} reader_fuzzer.cc
    DEFINES LOSTPLOT_FUZZ_FORMAT=${format} LIBS lostplot::readers)
endforeach()
foreach(pair stream_csv:StreamCsv detector_config:DetectorConfig)
  string(REPLACE ":" ";" pair ${pair})
  list(GET pair 0 name)
  list(GET pair 1 body)
  lostplot_add_fuzzer(${name} text_fuzzer.cc
    DEFINES LOSTPLOT_FUZZ_TEXT=${body} LIBS lostplot::readers)
endforeach()
if(TARGET lostplot::service)
  lostplot_add_fuzzer(service_config text_fuzzer.cc
    DEFINES LOSTPLOT_FUZZ_TEXT=ServiceConfig LOSTPLOT_FUZZ_HAVE_SERVICE=1
    LIBS lostplot::service lostplot::readers)
endif()
