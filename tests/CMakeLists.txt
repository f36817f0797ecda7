# GoogleTest suites, mirroring the parts. Each part's folder has its own
# CMakeLists.txt that calls lostplot_add_test().
find_package(GTest REQUIRED)
include(GoogleTest)

# Where tests find their data: the repository's small test data, the
# lostplot executable, and the real third-party logs in ../shared/data
# (tests skip with a visible message when that folder is absent).
set(LOSTPLOT_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
get_filename_component(LOSTPLOT_SHARED_DATA_DIR
  ${PROJECT_SOURCE_DIR}/../shared/data ABSOLUTE)

# Helpers shared by every suite (tests/test_util.h).
add_library(lostplot_test_util STATIC test_util.cc)
target_link_libraries(lostplot_test_util PUBLIC GTest::gtest)
target_include_directories(lostplot_test_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(lostplot_test_util PRIVATE
  LOSTPLOT_TEST_DATA_DIR="${LOSTPLOT_TEST_DATA_DIR}"
  LOSTPLOT_SHARED_DATA_DIR="${LOSTPLOT_SHARED_DATA_DIR}"
  LOSTPLOT_EXE="$<TARGET_FILE:lostplot>")

# Counting operator new, for the no-allocation tests (tests/alloc_counter.h).
# Not with the sanitizers, which replace operator new themselves.
add_library(lostplot_alloc_counter STATIC alloc_counter.cc)
target_compile_options(lostplot_alloc_counter PRIVATE -Wno-mismatched-new-delete)
target_include_directories(lostplot_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# lostplot_add_test(NAME SOURCES a.cc b.cc LIBS lib... [LABELS l...]
#                   [ENVIRONMENT VAR=value]); ctest sees the first label.
function(lostplot_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS;ENVIRONMENT" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} lostplot_test_util GTest::gtest
    GTest::gtest_main lostplot_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    LOSTPLOT_TEST_DATA_DIR="${LOSTPLOT_TEST_DATA_DIR}"
    LOSTPLOT_SHARED_DATA_DIR="${LOSTPLOT_SHARED_DATA_DIR}"
    LOSTPLOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    LOSTPLOT_EXE="$<TARGET_FILE:lostplot>")
  add_dependencies(${name} lostplot)
  # gtest_discover_tests (CMake 3.25) writes list-valued properties as
  # separate words, so a second label became a property name and swallowed
  # what followed: one label (the first) and one environment entry per test.
  set(properties "")
  if(T_LABELS)
    list(GET T_LABELS 0 label)
    set(properties LABELS "${label}")
  endif()
  if(T_ENVIRONMENT)
    list(LENGTH T_ENVIRONMENT entries)
    if(entries GREATER 1)
      message(FATAL_ERROR "lostplot_add_test(${name}): one ENVIRONMENT entry at most")
    endif()
    list(APPEND properties ENVIRONMENT "${T_ENVIRONMENT}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${properties})
endfunction()

foreach(part base detector calib evaluation sim apps readers service ros2)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
