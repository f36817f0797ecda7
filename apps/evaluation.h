// What `lostplot evaluate` computes, apart from reading its inputs and
// writing its outputs: shared by the CLI and the Python module
// (lostplot.evaluate), so both give the same JSON from the same streams.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::cli {

// Gives input `index` of a list, called `name`, as a stream that stays valid
// while the caller holds it. The CLI reads the file; Python hands over a
// Stream it already holds. Streams are asked for one at a time, in order,
// and may be asked for more than once.
using StreamLoader = std::function<Status(
    std::size_t index, const std::string& name,
    std::shared_ptr<const VelocityStream>* stream)>;

struct EvaluationRequest {
  // Recorded as "config" and "inputs" in the JSON.
  std::string config_name;
  std::vector<std::string> inputs;
  StreamLoader load_input;
  // Fixed cut-offs of the sweep, Hz, comma-separated (--sweep-cutoff).
  std::string sweep = "4,10,12,25,30,45";
  // --baselines, learned on `healthy` (loaded with load_healthy); when
  // `healthy` is empty, on the config's calibration inputs by path.
  bool baselines = false;
  std::vector<std::string> healthy;
  StreamLoader load_healthy;
};

struct EvaluationResult {
  std::string json;          // What --json writes.
  std::string text;          // The printed tables (Table I, baselines).
  std::string pr_curve_csv;  // What --pr-curve writes.
};

// Scores `config` on the labelled inputs: the config's own decisions, the
// cut-off sweep, events and, when asked, the baselines.
Status Evaluate(const EvaluationRequest& request, const DetectorConfig& config,
                EvaluationResult* result);

}  // namespace lostplot::cli
