# Shard-and-merge and MPI for the lostplot executable (apps/distributed.h).
# MPI (OpenMPI from Debian) is used when found and LOSTPLOT_MPI is ON; only
# mpi_runner.cc calls it, and without MPI mpi_runner_stub.cc stands in.
target_sources(lostplot PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/distributed.cc
  ${CMAKE_CURRENT_LIST_DIR}/merge_command.cc)
find_package(MPI COMPONENTS CXX QUIET)
option(LOSTPLOT_MPI "Build the MPI runner (when MPI is found)" ON)
if(LOSTPLOT_MPI AND MPI_CXX_FOUND)
  target_sources(lostplot PRIVATE ${CMAKE_CURRENT_LIST_DIR}/mpi_runner.cc)
  target_link_libraries(lostplot PRIVATE MPI::MPI_CXX)
  set(LOSTPLOT_HAVE_MPI ON CACHE INTERNAL "lostplot is built with MPI")
  message(STATUS "lostplot: MPI found (${MPI_CXX_LIBRARY_VERSION_STRING}); mpirun -np N lostplot ... spreads campaigns and calibrations")
else()
  target_sources(lostplot PRIVATE ${CMAKE_CURRENT_LIST_DIR}/mpi_runner_stub.cc)
  set(LOSTPLOT_HAVE_MPI OFF CACHE INTERNAL "lostplot is built with MPI")
  message(STATUS "lostplot: MPI not found or LOSTPLOT_MPI=OFF; one process only (shard-and-merge still works)")
endif()
# For the tests (tests/apps/mpi_test.cc): the launcher, when MPI is built.
set(LOSTPLOT_MPIEXEC "${MPIEXEC_EXECUTABLE}" CACHE INTERNAL "mpirun for the tests")
