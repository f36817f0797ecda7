cmake_minimum_required(VERSION 3.18)
project(lostplot VERSION 0.1.0 LANGUAGES CXX)

# Build options.
option(LOSTPLOT_WERROR "Treat compiler warnings as errors" OFF)
option(LOSTPLOT_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(LOSTPLOT_BUILD_TESTS "Build the GoogleTest suites" ON)
option(LOSTPLOT_BUILD_BENCH "Build the Google Benchmark executable" ON)
option(LOSTPLOT_BUILD_SIM "Build the MuJoCo simulation" ON)
option(LOSTPLOT_BUILD_PYTHON "Build the Python module (needs pybind11)" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Warnings and sanitizers are attached to every lostplot target through this
# interface library, not set globally.
add_library(lostplot_warnings INTERFACE)
target_compile_options(lostplot_warnings INTERFACE -Wall -Wextra -Wpedantic
  -Wno-sign-compare)
if(LOSTPLOT_WERROR)
  target_compile_options(lostplot_warnings INTERFACE -Werror)
endif()
if(LOSTPLOT_SANITIZE)
  # GCC 12 warns falsely of uninitialised members inside <regex> and
  # std::function when instrumented (the GCC manual: -fsanitize may cause
  # false -Wmaybe-uninitialized); that one warning is off here only.
  target_compile_options(lostplot_warnings INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
    -Wno-maybe-uninitialized)
  target_link_options(lostplot_warnings INTERFACE -fsanitize=address,undefined)
endif()

# Dependencies, all from Debian packages.
# One library of the project: lostplot_NAME (alias lostplot::NAME) from the
# folder's SOURCES, its public headers in the folder's include/, linked
# PUBLIC and PRIVATE as given, with the project's warnings.
function(lostplot_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(lostplot_${name} ${ARG_SOURCES})
  add_library(lostplot::${name} ALIAS lostplot_${name})
  target_include_directories(lostplot_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(lostplot_${name}
    PUBLIC ${ARG_PUBLIC}
    PRIVATE ${ARG_PRIVATE} lostplot_warnings)
endfunction()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED CONFIG)
find_package(Threads REQUIRED)

set(LOSTPLOT_VERSION "${PROJECT_VERSION}")

add_subdirectory(base)
add_subdirectory(detector)
add_subdirectory(readers)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/calib/CMakeLists.txt)
  add_subdirectory(calib)
  add_subdirectory(service)
endif()
if(LOSTPLOT_BUILD_SIM AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt)
  add_subdirectory(sim)
endif()
add_subdirectory(evaluation)
add_subdirectory(apps)
add_subdirectory(fuzz)

if(LOSTPLOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LOSTPLOT_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(LOSTPLOT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
