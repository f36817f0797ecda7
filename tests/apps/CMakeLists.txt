# End-to-end tests of the lostplot executable, one file per subcommand group.
lostplot_add_test(psd_cli_test SOURCES psd_cli_test.cc
  LIBS lostplot::detector LABELS apps)
lostplot_add_test(report_test SOURCES report_test.cc LIBS png LABELS apps)
lostplot_add_test(calib_cli_test SOURCES calib_cli_test.cc
  LIBS lostplot::calib LABELS apps)
# Under the sanitizers, OpenMPI's own allocations at MPI_Finalize (in its
# plugins, one frame deep) would fail every rank: no leak check for them.
set(mpi_test_env "")
if(LOSTPLOT_SANITIZE)
  set(mpi_test_env "ASAN_OPTIONS=detect_leaks=0")
endif()
lostplot_add_test(mpi_test SOURCES mpi_test.cc LIBS lostplot::detector LABELS apps mpi
  ENVIRONMENT ${mpi_test_env})
target_compile_definitions(mpi_test PRIVATE LOSTPLOT_TEST_HAVE_MPI=$<BOOL:${LOSTPLOT_HAVE_MPI}> LOSTPLOT_MPIEXEC="${LOSTPLOT_MPIEXEC}")
lostplot_add_test(baselines_cli_test SOURCES baselines_cli_test.cc
  LIBS lostplot::detector LABELS apps)
lostplot_add_test(output_safety_test SOURCES output_safety_test.cc
  LIBS lostplot::detector LABELS apps)
lostplot_add_test(hostile_input_test SOURCES hostile_input_test.cc
  LIBS lostplot::detector LABELS apps)
lostplot_add_test(imu_cli_test SOURCES imu_cli_test.cc
  LIBS lostplot::calib lostplot::service lostplot_alloc_counter LABELS apps)
lostplot_add_test(streaming_cli_test SOURCES streaming_cli_test.cc
  LIBS lostplot::detector lostplot::readers LABELS apps)
lostplot_add_test(imu_stats_cli_test SOURCES imu_stats_cli_test.cc
  LIBS lostplot::calib lostplot::service LABELS apps)
lostplot_add_test(imu_real_logs_test SOURCES imu_real_logs_test.cc LABELS apps)
