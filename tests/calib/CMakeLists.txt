lostplot_add_test(calibrator_test SOURCES calibrator_test.cc
  LIBS lostplot::calib LABELS calib)
lostplot_add_test(evaluator_test SOURCES evaluator_test.cc
  LIBS lostplot::calib LABELS calib)
lostplot_add_test(labels_test SOURCES labels_test.cc
  LIBS lostplot::calib LABELS calib)
lostplot_add_test(speed_model_test SOURCES speed_model_test.cc
  LIBS lostplot::calib LABELS calib)
lostplot_add_test(baselines_test SOURCES baselines_test.cc
  LIBS lostplot::calib LABELS calib)
lostplot_add_test(detectable_test SOURCES detectable_test.cc
  LIBS lostplot::calib LABELS calib)
lostplot_add_test(imu_channel_test SOURCES imu_channel_test.cc
  LIBS lostplot::calib LABELS calib)
