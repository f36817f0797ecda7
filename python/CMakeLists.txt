# The Python module `lostplot` (issue 19): the C++ libraries bound with
# pybind11, a thin package around them, and its pytest suite. Built when
# pybind11, Python 3 (with its headers) and NumPy are found. The module
# compiles the CLI's own apps/cli_common.cc (rate resolution) rather than
# copying it, and links the evaluation library (what `evaluate` computes).
#
# Debian's interpreter first: scripts/setup installs python3-numpy and
# python3-pytest for it, while a pyenv or virtualenv python3 earlier on PATH
# usually has neither. Pass -DPython3_EXECUTABLE=... to choose another.
if(LOSTPLOT_SANITIZE)
  # An instrumented module needs the sanitizer runtime preloaded into the
  # interpreter; the sanitizer build tests the C++ suites only.
  message(STATUS "lostplot: Python module not built in the sanitizer build")
  return()
endif()
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
find_package(pybind11 CONFIG QUIET)
if(NOT Python3_FOUND OR NOT Python3_NumPy_FOUND OR NOT pybind11_FOUND)
  message(STATUS "lostplot: Python module not built (needs pybind11-dev, "
                 "python3-dev and python3-numpy)")
  return()
endif()
message(STATUS "lostplot: Python module for ${Python3_EXECUTABLE} "
               "(${Python3_VERSION}), pybind11 ${pybind11_VERSION}")

# The static libraries go into a shared object, so they are compiled as
# position-independent code.
foreach(library lostplot_base lostplot_detector lostplot_readers lostplot_calib lostplot_sim
        lostplot_evaluation lostplot_service)
  if(TARGET ${library})
    set_target_properties(${library} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
endforeach()

set(LOSTPLOT_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/lostplot)
pybind11_add_module(lostplot_python MODULE
  src/module.cc
  ${PROJECT_SOURCE_DIR}/apps/cli_common.cc
)
target_include_directories(lostplot_python PRIVATE ${PROJECT_SOURCE_DIR}/apps)
target_compile_definitions(lostplot_python PRIVATE
  LOSTPLOT_VERSION="${LOSTPLOT_VERSION}")
target_link_libraries(lostplot_python PRIVATE lostplot::detector
  lostplot::readers lostplot::calib lostplot::evaluation lostplot::service CLI11::CLI11
  Python3::NumPy
  lostplot_warnings)
if(TARGET lostplot_sim)
  target_link_libraries(lostplot_python PRIVATE lostplot::sim)
  target_compile_definitions(lostplot_python PRIVATE LOSTPLOT_HAVE_SIM=1)
endif()
set_target_properties(lostplot_python PROPERTIES
  OUTPUT_NAME _lostplot
  LIBRARY_OUTPUT_DIRECTORY ${LOSTPLOT_PYTHON_DIR})
configure_file(lostplot/__init__.py ${LOSTPLOT_PYTHON_DIR}/__init__.py COPYONLY)

# cmake --install: into the interpreter's site-packages under the install
# prefix (Debian's python3 and the default prefix /usr/local:
# /usr/local/lib/python3.X/dist-packages, on its sys.path).
execute_process(COMMAND ${Python3_EXECUTABLE} -c
  "import os, sysconfig as s; local = 'posix_local' in s.get_scheme_names(); \
p = s.get_path('platlib', 'posix_local' if local else 'posix_prefix', \
vars={'platbase': '/P', 'base': '/P'}); \
print(os.path.relpath(p, '/P/local' if local else '/P'))"
  OUTPUT_VARIABLE python_site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(LOSTPLOT_PYTHON_INSTALL_DIR "${python_site}" CACHE PATH
    "Where cmake --install puts the lostplot package (relative to the prefix)")
install(TARGETS lostplot_python LIBRARY DESTINATION
        ${LOSTPLOT_PYTHON_INSTALL_DIR}/lostplot)
install(FILES lostplot/__init__.py DESTINATION
        ${LOSTPLOT_PYTHON_INSTALL_DIR}/lostplot)

# The pytest suite (python3-pytest), run by ctest and so by scripts/test.
if(LOSTPLOT_BUILD_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest"
                  RESULT_VARIABLE pytest_missing OUTPUT_QUIET ERROR_QUIET)
  if(pytest_missing)
    message(STATUS "lostplot: python3-pytest not found; Python tests not added")
  else()
    get_filename_component(LOSTPLOT_SHARED_DATA
      ${PROJECT_SOURCE_DIR}/../shared/data ABSOLUTE)
    add_test(NAME python_module
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -rs -p no:cacheprovider
              ${CMAKE_CURRENT_SOURCE_DIR}/tests
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(python_module PROPERTIES
      LABELS python
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;LOSTPLOT_CLI=$<TARGET_FILE:lostplot>;LOSTPLOT_DATA=${LOSTPLOT_SHARED_DATA};LOSTPLOT_BUILD=${CMAKE_BINARY_DIR};MPLBACKEND=Agg")
  endif()
endif()
