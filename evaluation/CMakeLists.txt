# Evaluation: a detector config scored on labelled streams (the config's
# decisions, events, the cut-off sweep, the baselines) and the evaluation
# JSON, written and read here; the report model (one builder per view). `lostplot evaluate`, `lostplot report` and
# the Python module call it; it builds on calib's evaluator and comparison.
lostplot_add_library(evaluation
  SOURCES
    src/baselines_evaluation.cc
    src/cutoff_sweep.cc
    src/evaluation.cc
    src/evaluation_json.cc
    src/report_json.cc
    src/report_model.cc
  PUBLIC lostplot::calib
  PRIVATE yaml-cpp
)
