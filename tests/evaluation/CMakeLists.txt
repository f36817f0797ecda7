# The evaluation library: its entry point against the CLI, the evaluation
# JSON's writer and reader, the cut-off sweep and the one-pass analysis.
lostplot_add_test(evaluation_test SOURCES evaluation_test.cc
  LIBS lostplot::evaluation LABELS evaluation)
