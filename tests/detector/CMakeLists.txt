lostplot_add_test(stream_csv_test SOURCES stream_csv_test.cc
  LIBS lostplot::detector LABELS detector)
lostplot_add_test(welch_test SOURCES welch_test.cc
  LIBS lostplot::detector LABELS detector)
lostplot_add_test(band_metrics_test SOURCES band_metrics_test.cc
  LIBS lostplot::detector LABELS detector)
lostplot_add_test(window_analyzer_test SOURCES window_analyzer_test.cc
  LIBS lostplot::detector lostplot_alloc_counter PkgConfig::FFTW3 LABELS detector)
lostplot_add_test(detector_config_test SOURCES detector_config_test.cc
  LIBS lostplot::detector LABELS detector)
lostplot_add_test(online_detector_test SOURCES online_detector_test.cc
  LIBS lostplot::detector lostplot_alloc_counter LABELS detector)
lostplot_add_test(imu_consistency_test SOURCES imu_consistency_test.cc
  LIBS lostplot::detector lostplot_alloc_counter LABELS detector)
lostplot_add_test(stream_csv_reader_test SOURCES stream_csv_reader_test.cc
  LIBS lostplot::detector LABELS detector)
lostplot_add_test(signal_options_test SOURCES signal_options_test.cc
  LIBS lostplot::detector LABELS detector)
lostplot_add_test(label_rule_test SOURCES label_rule_test.cc
  LIBS lostplot::detector LABELS detector)
lostplot_add_test(imu_delay_line_test SOURCES imu_delay_line_test.cc
  LIBS lostplot::detector lostplot_alloc_counter LABELS detector)
