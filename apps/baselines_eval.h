// `lostplot evaluate --baselines`: the spectral detector beside the
// covariance, NIS and velocity-jump baselines on the same windows.
#pragma once

#include <string>
#include <vector>

#include "cli_common.h"
#include "evaluation.h"
#include "lostplot/base/json_writer.h"
#include "lostplot/detector/detector_config.h"

namespace lostplot::cli {

// Calibrates each baseline label-free on `request.healthy` (the config's
// provenance inputs when empty), scores `request.inputs`, and adds the keys
// `baselines`, `baselines_skipped` and `by_fault` to the open JSON object
// `json`, and the comparison tables to `text`.
Status EvaluateBaselines(const EvaluationRequest& request,
                         const DetectorConfig& config,
                         JsonWriter* json, std::string* text);

}  // namespace lostplot::cli
