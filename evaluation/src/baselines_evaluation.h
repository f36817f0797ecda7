// Internal: the baselines of `evaluate --baselines` beside the spectral
// detector on the same windows (evaluation.h's BaselineEvaluation).
#pragma once

#include <string>
#include <vector>

#include "lostplot/calib/comparison.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "lostplot/evaluation/evaluation.h"

namespace lostplot::evaluation::internal {

// What one stream gives every baseline and the IMU channel, computed once
// per stream; whether it is used (and its errors reported) depends on the
// inputs before it (GatherBaselineScores).
struct StreamBaselineScores {
  // Per calib::kAllBaselines entry: whether the stream can feed the
  // baseline, else the missing column; the scoring status and the window
  // scores.
  std::vector<uint8_t> available;
  std::vector<std::string> missing;
  std::vector<Status> status;
  std::vector<std::vector<double>> scores;
  // The IMU channel: whether the stream has all its columns, which are
  // missing beside the ones present, the scoring status and the scores,
  // (m/s^2)^2.
  bool imu_columns = false;
  std::string imu_missing;
  Status imu_status;
  std::vector<double> imu_scores;
};

// Scores `stream`'s windows ending at `t_end_s` (the detector's scored
// windows of the stream) with every baseline and the IMU channel.
Status ScoreStreamBaselines(const VelocityStream& stream,
                            const DetectorConfig& config,
                            const std::vector<double>& t_end_s,
                            StreamBaselineScores* out);

// The windows and baseline scores of a list of streams.
struct BaselineWindows {
  calib::ComparisonWindows windows;
  // Per baseline kind: scores of every window, or empty when skipped.
  std::vector<std::vector<double>> baseline_scores;
  // The IMU consistency score of every window, (m/s^2)^2, unless skipped.
  std::vector<double> imu_scores;
};

// Adds stream `path`'s scores to `out`, in input order: a baseline that an
// earlier stream could not feed stays skipped (`skipped[k]` holds the
// reason), one this stream cannot feed becomes skipped; likewise the IMU
// channel (`imu_skipped`), where a stream with only some of the columns is
// an error. Returns the first scoring error of a baseline still in use.
Status GatherBaselineScores(const std::string& path,
                            const StreamBaselineScores& scores,
                            std::vector<std::string>* skipped,
                            std::string* imu_skipped, BaselineWindows* out);

// The baselines learned on the healthy runs of `request` and scored on the
// evaluated windows `evaluated` (with `evaluated_scores`, one per input,
// from the main pass).
Status EvaluateBaselines(const EvaluationRequest& request,
                         const DetectorConfig& config,
                         const calib::ComparisonWindows& evaluated,
                         const std::vector<StreamBaselineScores>& evaluated_scores,
                         BaselineEvaluation* result);

}  // namespace lostplot::evaluation::internal
