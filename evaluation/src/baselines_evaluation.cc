#include "baselines_evaluation.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <memory>

#include "lostplot/calib/baselines.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/imu_channel.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/labels.h"
#include "lostplot/detector/imu_consistency.h"

namespace lostplot::evaluation::internal {
namespace {

constexpr std::size_t kKinds = std::size(calib::kAllBaselines);

bool Exists(const std::string& path) {
  struct stat info;
  return ::stat(path.c_str(), &info) == 0;
}

// The healthy runs the baselines learn from: as given, else the config's.
Status HealthyRuns(const EvaluationRequest& request,
                   const DetectorConfig& config,
                   std::vector<std::string>* healthy) {
  *healthy = request.healthy;
  if (healthy->empty()) {
    for (const InputProvenance& p : config.provenance.inputs) {
      if (!Exists(p.path)) {
        return Status::Invalid(
            "--baselines: the config's calibration input " + p.path +
            " is not there; pass the healthy runs with --healthy");
      }
      healthy->push_back(p.path);
    }
  }
  if (healthy->empty()) {
    return Status::Invalid("--baselines needs healthy runs: pass --healthy");
  }
  return Status::Ok();
}

// A detector flagging where its score exceeds `threshold`.
calib::DetectorScores Thresholded(const std::string& name, double threshold,
                                  std::vector<double> score) {
  calib::DetectorScores d;
  d.name = name;
  d.threshold = threshold;
  d.score = std::move(score);
  d.flagged.resize(d.score.size());
  for (std::size_t i = 0; i < d.score.size(); ++i) {
    d.flagged[i] = d.score[i] > d.threshold ? 1 : 0;
  }
  return d;
}

// Each window's spectral score over its bin's threshold.
std::vector<double> SpectralRatios(const calib::ComparisonWindows& w) {
  std::vector<double> r(w.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    r[i] = w.spectral_score[i] / w.spectral_threshold[i];
  }
  return r;
}

}  // namespace

Status ScoreStreamBaselines(const VelocityStream& stream,
                            const DetectorConfig& config,
                            const std::vector<double>& t_end_s,
                            StreamBaselineScores* out) {
  AnalyzerOptions analyzer = config.ToAnalyzerOptions();
  LOSTPLOT_RETURN_IF_ERROR(analyzer.Validate());
  out->available.assign(kKinds, 0);
  out->missing.assign(kKinds, "");
  out->status.assign(kKinds, Status::Ok());
  out->scores.assign(kKinds, {});
  for (std::size_t k = 0; k < kKinds; ++k) {
    out->available[k] = calib::BaselineAvailable(
        stream, calib::kAllBaselines[k], &out->missing[k]);
    if (!out->available[k]) continue;
    out->status[k] = calib::BaselineWindowScores(
        stream, calib::kAllBaselines[k], t_end_s, config.signal.hop_s,
        &out->scores[k]);
  }
  out->imu_columns = HasImuColumns(stream, &out->imu_missing);
  if (out->imu_columns) {
    // The config's imu block (its residual options and latency) when it
    // has one, as detect scores the channel; else the defaults.
    const bool own = config.has_imu();
    const ImuResidualOptions residual = own ? config.imu.residual : ImuResidualOptions();
    const double latency_s = own ? config.imu.latency_s : 0.0;
    if (latency_s != 0.0) {
      VelocityStream shifted = stream;
      out->imu_status = ShiftImuColumns(latency_s, &shifted);
      if (out->imu_status.ok()) {
        out->imu_status = calib::ImuWindowScores(
            shifted, residual, config.signal.max_gap_periods,
            analyzer.WindowSamples(), t_end_s, &out->imu_scores);
      }
    } else {
      out->imu_status = calib::ImuWindowScores(
          stream, residual, config.signal.max_gap_periods,
          analyzer.WindowSamples(), t_end_s, &out->imu_scores);
    }
  }
  return Status::Ok();
}

Status GatherBaselineScores(const std::string& path,
                            const StreamBaselineScores& scores,
                            std::vector<std::string>* skipped,
                            std::string* imu_skipped, BaselineWindows* out) {
  out->baseline_scores.resize(kKinds);
  for (std::size_t k = 0; k < kKinds; ++k) {
    if (!(*skipped)[k].empty()) continue;
    if (!scores.available[k]) {
      (*skipped)[k] = path + " has no " + scores.missing[k] + " column";
      continue;
    }
    if (!scores.status[k].ok()) return scores.status[k];
    auto& all = out->baseline_scores[k];
    all.insert(all.end(), scores.scores[k].begin(), scores.scores[k].end());
  }
  // The IMU channel: off for inputs without any of its columns; an input
  // with only some of them is an error.
  if (!imu_skipped->empty()) return Status::Ok();
  if (!scores.imu_columns) {
    if (!scores.imu_missing.empty()) {
      return Status::Input(path + ": the IMU channel needs the column(s) " +
                           scores.imu_missing + " beside the ones present");
    }
    *imu_skipped = path + " has no IMU columns (qw,qx,qy,qz,ax,...,wz)";
    return Status::Ok();
  }
  if (!scores.imu_status.ok()) return scores.imu_status;
  out->imu_scores.insert(out->imu_scores.end(), scores.imu_scores.begin(),
                         scores.imu_scores.end());
  return Status::Ok();
}

Status EvaluateBaselines(const EvaluationRequest& request,
                         const DetectorConfig& config,
                         const calib::ComparisonWindows& evaluated,
                         const std::vector<StreamBaselineScores>& evaluated_scores,
                         BaselineEvaluation* result) {
  std::vector<std::string> healthy;
  LOSTPLOT_RETURN_IF_ERROR(HealthyRuns(request, config, &healthy));
  std::vector<std::string> skipped(kKinds);
  std::string imu_skipped;
  // The healthy runs: one detector pass each, then their baseline scores;
  // then the evaluated inputs' scores from the main pass, in input order.
  BaselineWindows learn, eval;
  const LabelOptions label_options;
  for (std::size_t i = 0; i < healthy.size(); ++i) {
    std::shared_ptr<const VelocityStream> loaded;
    LOSTPLOT_RETURN_IF_ERROR(request.load_healthy(i, healthy[i], &loaded));
    const std::size_t before = learn.windows.size();
    LOSTPLOT_RETURN_IF_ERROR(calib::AppendComparisonWindows(
        *loaded, config, label_options, static_cast<int>(i), &learn.windows));
    const std::vector<double> t_end(learn.windows.t_end_s.begin() + before,
                                    learn.windows.t_end_s.end());
    StreamBaselineScores scores;
    LOSTPLOT_RETURN_IF_ERROR(
        ScoreStreamBaselines(*loaded, config, t_end, &scores));
    LOSTPLOT_RETURN_IF_ERROR(GatherBaselineScores(healthy[i], scores, &skipped,
                                                  &imu_skipped, &learn));
  }
  eval.windows = evaluated;
  for (std::size_t i = 0; i < request.inputs.size(); ++i) {
    LOSTPLOT_RETURN_IF_ERROR(GatherBaselineScores(
        request.inputs[i], evaluated_scores[i], &skipped, &imu_skipped, &eval));
  }

  // The spectral detector as configured, then each baseline calibrated the
  // label-free way: fp_rate of the healthy windows exceed its threshold.
  const calib::ComparisonWindows& w = eval.windows;
  std::vector<calib::DetectorScores> detectors;
  detectors.push_back({"spectral", config.threshold_m2_s2, w.spectral_score,
                       w.spectral_flagged});
  std::vector<double> nis_ratio, learn_nis_ratio;
  std::vector<uint8_t> nis_flagged;
  for (std::size_t k = 0; k < kKinds; ++k) {
    if (!skipped[k].empty()) continue;
    std::vector<double> healthy_scores;
    const auto& learn_scores = learn.baseline_scores[k];
    for (std::size_t i = 0; i < learn_scores.size(); ++i) {
      if (learn.windows.label[i] != kLabelFaulty &&
          std::isfinite(learn_scores[i])) {
        healthy_scores.push_back(learn_scores[i]);
      }
    }
    calib::DetectorScores d = Thresholded(
        calib::BaselineName(calib::kAllBaselines[k]),
        calib::ExceedanceThreshold(healthy_scores, config.fp_rate),
        eval.baseline_scores[k]);
    if (calib::kAllBaselines[k] == calib::BaselineKind::kNis) {
      nis_flagged = d.flagged;
      for (double s : d.score) nis_ratio.push_back(s / d.threshold);
      for (double s : learn_scores) learn_nis_ratio.push_back(s / d.threshold);
    }
    detectors.push_back(std::move(d));
  }
  // The combination: flag when either the spectral check or NIS flags; its
  // score is the larger of the two scores over their thresholds.
  if (!nis_flagged.empty()) {
    calib::DetectorScores d;
    d.name = "spectral_or_nis";
    d.threshold = 1.0;
    d.score.resize(w.size());
    d.flagged.resize(w.size());
    for (std::size_t i = 0; i < w.size(); ++i) {
      const double s = w.spectral_score[i] / w.spectral_threshold[i];
      d.score[i] = std::isfinite(nis_ratio[i]) ? std::max(s, nis_ratio[i]) : s;
      d.flagged[i] = w.spectral_flagged[i] || nis_flagged[i];
    }
    detectors.push_back(std::move(d));
  }
  // The IMU channel alone, and its joint combinations with the spectral
  // check (black box) and with NIS (detector/IMU_CONSISTENCY.md).
  if (imu_skipped.empty()) {
    // The config's imu block when it has one (as the spectral row uses the
    // config's own threshold); else calibrated on the healthy runs at the
    // defaults, as `calibrate` would make it.
    const bool own = config.has_imu();
    calib::ImuCalibration imu;
    if (!own) {
      LOSTPLOT_RETURN_IF_ERROR(calib::CalibrateImuChannel(
          learn.imu_scores, learn.windows.speed_mps, learn.windows.label,
          config.bin_width_mps, static_cast<int>(config.min_bin_windows),
          config.fp_rate, &imu));
    }
    auto ratios = [&](const BaselineWindows& loaded) {
      std::vector<double> r(loaded.imu_scores.size());
      for (std::size_t i = 0; i < r.size(); ++i) {
        const double score = loaded.imu_scores[i], speed = loaded.windows.speed_mps[i];
        r[i] = own ? config.imu.Ratio(score, speed) : imu.Ratio(score, speed);
      }
      return r;
    };
    const std::vector<double> imu_learn = ratios(learn), imu_eval = ratios(eval);
    detectors.push_back(Thresholded("imu", 1.0, imu_eval));
    // The black box: each channel's calibrated healthy tail probability,
    // the config's tables and joint threshold when it has the block.
    ImuChannelSpec black_box = config.imu;
    if (!own) {
      calib::CalibrateBlackBoxTails(SpectralRatios(learn.windows), imu_learn,
                                    learn.windows.label, config.fp_rate, &black_box);
    }
    detectors.push_back(
        Thresholded("spectral_imu", black_box.joint_threshold,
                    calib::BlackBoxCombinedScores(black_box, SpectralRatios(w), imu_eval)));
    // With NIS: the evidence of both (the geometric mean of the ratios), at
    // the joint threshold that fp_rate of the healthy runs' windows exceed
    // (NIS has no block, so it is always learned).
    if (!nis_flagged.empty()) {
      const auto rule = calib::CombineRule::kGeometricMean;
      const double threshold = calib::JointThreshold(
          calib::CombinedScores({learn_nis_ratio, imu_learn}, rule), learn.windows.label,
          config.fp_rate);
      detectors.push_back(Thresholded("nis_imu", threshold,
                                      calib::CombinedScores({nis_ratio, imu_eval}, rule)));
    }
    result->imu_calibration =
        own ? "the config's imu block (threshold " + FormatNumber(config.imu.threshold) +
                  ", joint threshold " + FormatNumber(config.imu.joint_threshold) +
                  ", latency " + FormatNumber(config.imu.latency_s) + " s)"
            : "calibrated on the healthy runs at the defaults (the config has no imu "
              "block)";
  }
  const calib::EventOptions event_options;
  result->summaries = calib::SummarizeDetectors(w, detectors, event_options);
  result->by_fault = calib::BreakDownByFault(w, detectors, event_options);
  result->imu_on = imu_skipped.empty();
  result->imu_reason = imu_skipped;
  result->skipped.clear();
  for (std::size_t k = 0; k < kKinds; ++k) {
    if (skipped[k].empty()) continue;
    result->skipped.emplace_back(calib::BaselineName(calib::kAllBaselines[k]),
                                 skipped[k]);
  }
  return Status::Ok();
}

}  // namespace lostplot::evaluation::internal
