# The base library's utilities: file output and input, YAML reading, JSON
# writing.
lostplot_add_test(file_io_test SOURCES file_io_test.cc
  LIBS lostplot::base LABELS base)
lostplot_add_test(yaml_reader_test SOURCES yaml_reader_test.cc
  LIBS lostplot::base LABELS base)
lostplot_add_test(json_writer_test SOURCES json_writer_test.cc
  LIBS lostplot::base LABELS base)
