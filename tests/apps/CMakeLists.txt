# End-to-end tests of the lostplot executable, one file per subcommand group.
lostplot_add_test(psd_cli_test SOURCES psd_cli_test.cc
  LIBS lostplot::detector LABELS apps)
