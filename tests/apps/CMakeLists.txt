# End-to-end tests of the lostplot executable, one file per subcommand group.
lostplot_add_test(psd_cli_test SOURCES psd_cli_test.cc
  LIBS lostplot::detector LABELS apps)
lostplot_add_test(report_test SOURCES report_test.cc LIBS png LABELS apps)
lostplot_add_test(calib_cli_test SOURCES calib_cli_test.cc
  LIBS lostplot::calib LABELS apps)
lostplot_add_test(mpi_test SOURCES mpi_test.cc LIBS lostplot::detector LABELS apps mpi)
target_compile_definitions(mpi_test PRIVATE LOSTPLOT_TEST_HAVE_MPI=$<BOOL:${LOSTPLOT_HAVE_MPI}> LOSTPLOT_MPIEXEC="${LOSTPLOT_MPIEXEC}")
lostplot_add_test(baselines_cli_test SOURCES baselines_cli_test.cc
  LIBS lostplot::detector LABELS apps)
