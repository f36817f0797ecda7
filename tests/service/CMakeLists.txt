# The live service: library units, `lostplot serve` end to end (stdin and
# UDP on 127.0.0.1), and the ROS node when it is built.
lostplot_add_test(service_library_test SOURCES service_library_test.cc
  LIBS lostplot::service lostplot_alloc_counter LABELS service)
lostplot_add_test(serve_cli_test SOURCES serve_cli_test.cc
  LIBS lostplot::service LABELS service)
