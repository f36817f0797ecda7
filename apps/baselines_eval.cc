#include "baselines_eval.h"

#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "lostplot/calib/baselines.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/comparison.h"
#include "lostplot/calib/imu_channel.h"
#include "lostplot/detector/imu_consistency.h"

namespace lostplot::cli {
namespace {

bool Exists(const std::string& path) {
  struct stat info;
  return ::stat(path.c_str(), &info) == 0;
}

struct LoadedWindows {
  calib::ComparisonWindows windows;
  // Per baseline kind: scores of every window, or empty when skipped.
  std::vector<std::vector<double>> baseline_scores;
  // The IMU consistency score of every window, (m/s^2)^2, unless skipped.
  std::vector<double> imu_scores;
};

// Loads each input, runs the detector and scores every available baseline.
// `skipped[k]` is set (with a reason) for baselines some input cannot feed.
Status LoadAndScore(const std::vector<std::string>& paths,
                    const StreamLoader& load, const DetectorConfig& config,
                    LoadedWindows* out, std::vector<std::string>* skipped,
                    std::string* imu_skipped) {
  AnalyzerOptions analyzer = config.ToAnalyzerOptions();
  LOSTPLOT_RETURN_IF_ERROR(analyzer.Validate());
  const int window_samples = analyzer.WindowSamples();
  const std::size_t kinds = std::size(calib::kAllBaselines);
  out->baseline_scores.assign(kinds, {});
  const calib::LabelOptions label_options;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    std::shared_ptr<const VelocityStream> loaded;
    Status status = load(i, paths[i], &loaded);
    if (!status.ok()) return status;
    const VelocityStream& stream = *loaded;
    const std::size_t before = out->windows.size();
    status = calib::AppendComparisonWindows(stream, config, label_options,
                                            static_cast<int>(i), &out->windows);
    if (!status.ok()) return status;
    const std::vector<double> t_end(out->windows.t_end_s.begin() + before,
                                    out->windows.t_end_s.end());
    for (std::size_t k = 0; k < kinds; ++k) {
      if (!(*skipped)[k].empty()) continue;
      std::string missing;
      if (!calib::BaselineAvailable(stream, calib::kAllBaselines[k], &missing)) {
        (*skipped)[k] = paths[i] + " has no " + missing + " column";
        continue;
      }
      std::vector<double> scores;
      status = calib::BaselineWindowScores(stream, calib::kAllBaselines[k],
                                           t_end, config.hop_s, &scores);
      if (!status.ok()) return status;
      auto& all = out->baseline_scores[k];
      all.insert(all.end(), scores.begin(), scores.end());
    }
    // The IMU channel: off for inputs without any of its columns; an input
    // with only some of them is an error.
    if (!imu_skipped->empty()) continue;
    std::string missing;
    if (!HasImuColumns(stream, &missing)) {
      if (!missing.empty()) {
        return Status::Input(paths[i] + ": the IMU channel needs the column(s) " +
                             missing + " beside the ones present");
      }
      *imu_skipped = paths[i] + " has no IMU columns (qw,qx,qy,qz,ax,...,wz)";
      continue;
    }
    std::vector<double> scores;
    status = calib::ImuWindowScores(stream, ImuResidualOptions(),
                                    config.max_gap_periods, window_samples,
                                    t_end, &scores);
    if (!status.ok()) return status;
    out->imu_scores.insert(out->imu_scores.end(), scores.begin(), scores.end());
  }
  return Status::Ok();
}

}  // namespace

Status EvaluateBaselines(const EvaluationRequest& request,
                         const DetectorConfig& config,
                         JsonWriter* json, std::string* text) {
  // The healthy runs the baselines learn from: as given, else the config's.
  std::vector<std::string> healthy = request.healthy;
  if (healthy.empty()) {
    for (const InputProvenance& p : config.provenance.inputs) {
      if (!Exists(p.path)) {
        return Status::Invalid(
            "--baselines: the config's calibration input " + p.path +
            " is not there; pass the healthy runs with --healthy");
      }
      healthy.push_back(p.path);
    }
  }
  if (healthy.empty()) {
    return Status::Invalid("--baselines needs healthy runs: pass --healthy");
  }
  const std::size_t kinds = std::size(calib::kAllBaselines);
  std::vector<std::string> skipped(kinds);
  std::string imu_skipped;
  LoadedWindows learn, eval;
  Status status = LoadAndScore(healthy, request.load_healthy, config, &learn,
                               &skipped, &imu_skipped);
  if (!status.ok()) return status;
  status = LoadAndScore(request.inputs, request.load_input, config, &eval,
                        &skipped, &imu_skipped);
  if (!status.ok()) return status;

  // The spectral detector as configured, then each baseline calibrated the
  // label-free way: fp_rate of the healthy windows exceed its threshold.
  const calib::ComparisonWindows& w = eval.windows;
  std::vector<calib::DetectorScores> detectors;
  detectors.push_back({"spectral", config.threshold_m2_s2, w.spectral_score,
                       w.spectral_flagged});
  std::vector<double> nis_ratio, learn_nis_ratio;
  std::vector<uint8_t> nis_flagged;
  for (std::size_t k = 0; k < kinds; ++k) {
    if (!skipped[k].empty()) continue;
    std::vector<double> healthy_scores;
    const auto& learn_scores = learn.baseline_scores[k];
    for (std::size_t i = 0; i < learn_scores.size(); ++i) {
      if (learn.windows.label[i] != kLabelFaulty && std::isfinite(learn_scores[i])) {
        healthy_scores.push_back(learn_scores[i]);
      }
    }
    calib::DetectorScores d;
    d.name = calib::BaselineName(calib::kAllBaselines[k]);
    d.threshold = calib::ExceedanceThreshold(healthy_scores, config.fp_rate);
    d.score = eval.baseline_scores[k];
    d.flagged.resize(d.score.size());
    for (std::size_t i = 0; i < d.score.size(); ++i) {
      d.flagged[i] = d.score[i] > d.threshold ? 1 : 0;
    }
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
    calib::ImuCalibration imu;
    status = calib::CalibrateImuChannel(
        learn.imu_scores, learn.windows.speed_mps, learn.windows.label,
        config.bin_width_mps, static_cast<int>(config.min_bin_windows),
        config.fp_rate, &imu);
    if (!status.ok()) return status;
    auto ratios = [&imu](const LoadedWindows& loaded) {
      std::vector<double> r(loaded.imu_scores.size());
      for (std::size_t i = 0; i < r.size(); ++i) {
        r[i] = imu.Ratio(loaded.imu_scores[i], loaded.windows.speed_mps[i]);
      }
      return r;
    };
    auto spectral_ratios = [](const calib::ComparisonWindows& cw) {
      std::vector<double> r(cw.size());
      for (std::size_t i = 0; i < r.size(); ++i) {
        r[i] = cw.spectral_score[i] / cw.spectral_threshold[i];
      }
      return r;
    };
    const std::vector<double> imu_learn = ratios(learn), imu_eval = ratios(eval);
    auto add = [&](const std::string& name, double threshold,
                   std::vector<double> score) {
      calib::DetectorScores d;
      d.name = name;
      d.threshold = threshold;
      d.score = std::move(score);
      d.flagged.resize(d.score.size());
      for (std::size_t i = 0; i < d.score.size(); ++i) {
        d.flagged[i] = d.score[i] > d.threshold ? 1 : 0;
      }
      detectors.push_back(std::move(d));
    };
    add("imu", 1.0, imu_eval);
    // The black box: either channel (the larger ratio); with NIS: the
    // evidence of both (the geometric mean of the ratios). Each at the joint
    // threshold that fp_rate of the healthy windows exceed.
    auto joint = [&](const std::string& name, calib::CombineRule rule,
                     const std::vector<double>& other_learn,
                     const std::vector<double>& other_eval) {
      const std::vector<double> combined_learn =
          calib::CombinedScores({other_learn, imu_learn}, rule);
      add(name,
          calib::JointThreshold(combined_learn, learn.windows.label, config.fp_rate),
          calib::CombinedScores({other_eval, imu_eval}, rule));
    };
    joint("spectral_imu", calib::CombineRule::kMax,
          spectral_ratios(learn.windows), spectral_ratios(w));
    if (!nis_flagged.empty()) {
      joint("nis_imu", calib::CombineRule::kGeometricMean, learn_nis_ratio,
            nis_ratio);
    }

  }
  const calib::EventOptions event_options;
  const auto summaries = calib::SummarizeDetectors(w, detectors, event_options);
  const auto by_fault = calib::BreakDownByFault(w, detectors, event_options);

  // JSON.
  json->Key("baselines").BeginArray();
  for (const auto& s : summaries) {
    json->BeginObject();
    json->Key("name").String(s.name);
    json->Key("threshold").Number(s.threshold);
    json->Key("pr_auc").Number(s.pr_auc);
    json->Key("precision").Number(s.metrics.precision);
    json->Key("recall").Number(s.metrics.recall);
    json->Key("f1").Number(s.metrics.f1);
    json->Key("false_positive_rate").Number(s.metrics.false_positive_rate);
    json->Key("events").BeginObject();
    json->Key("count").Int(s.events.count);
    json->Key("detected").Int(s.events.detected);
    json->Key("median_latency_s").Number(s.events.median_latency_s);
    json->Key("p90_latency_s").Number(s.events.p90_latency_s);
    json->EndObject();
    json->EndObject();
  }
  json->EndArray();
  // The IMU channel's rows (imu, spectral_imu, nis_imu), on or off.
  json->Key("imu_channel").BeginObject();
  json->Key("on").Bool(imu_skipped.empty());
  json->Key("reason").String(imu_skipped);
  json->EndObject();
  json->Key("baselines_skipped").BeginArray();
  for (std::size_t k = 0; k < kinds; ++k) {
    if (skipped[k].empty()) continue;
    json->BeginObject();
    json->Key("name").String(calib::BaselineName(calib::kAllBaselines[k]));
    json->Key("reason").String(skipped[k]);
    json->EndObject();
  }
  json->EndArray();
  json->Key("by_fault").BeginArray();
  for (const auto& row : by_fault) {
    json->BeginObject();
    json->Key("fault").String(row.fault);
    json->Key("faulty_windows").Int(row.faulty_windows);
    json->Key("detectors").BeginArray();
    for (std::size_t d = 0; d < detectors.size(); ++d) {
      json->BeginObject();
      json->Key("name").String(detectors[d].name);
      json->Key("recall").Number(row.recall[d]);
      json->Key("events").Int(row.events[d]);
      json->Key("detected").Int(row.detected[d]);
      json->Key("median_latency_s").Number(row.median_latency_s[d]);
      json->EndObject();
    }
    json->EndArray();
    json->EndObject();
  }
  json->EndArray();

  // Text: the comparison, then recall / median latency by fault.
  std::string& t = *text;
  t += "\ndetector          threshold  PR-AUC  precision  recall     FPR  "
       "events  detected  median latency [s]\n";
  for (const auto& s : summaries) {
    t += s.name + std::string(s.name.size() < 16 ? 16 - s.name.size() : 1, ' ') +
         PadLeft(Sci(s.threshold), 11) + PadLeft(Fixed(s.pr_auc), 8) +
         PadLeft(Fixed(s.metrics.precision), 11) + PadLeft(Fixed(s.metrics.recall), 8) +
         PadLeft(Fixed(s.metrics.false_positive_rate, 4), 8) +
         PadLeft(std::to_string(s.events.count), 8) +
         PadLeft(std::to_string(s.events.detected), 10) +
         PadLeft(Fixed(s.events.median_latency_s, 2), 20) + "\n";
  }
  for (std::size_t k = 0; k < kinds; ++k) {
    if (!skipped[k].empty()) {
      t += std::string("skipped ") + calib::BaselineName(calib::kAllBaselines[k]) +
           ": " + skipped[k] + "\n";
    }
  }
  if (!imu_skipped.empty()) {
    t += "skipped imu, spectral_imu, nis_imu (the IMU channel is off): " +
         imu_skipped + "\n";
  }
  if (!by_fault.empty()) {
    t += "\nby fault: window recall / median event latency [s]\nfault                   windows";
    for (const auto& d : detectors) t += PadLeft(d.name, 19);
    t += "\n";
    for (const auto& row : by_fault) {
      std::string name = row.fault.size() > 22 ? row.fault.substr(0, 22) : row.fault;
      t += name + std::string(24 - name.size(), ' ') +
           PadLeft(std::to_string(row.faulty_windows), 7);
      for (std::size_t d = 0; d < detectors.size(); ++d) {
        t += PadLeft(Fixed(row.recall[d], 2) + " / " +
                      Fixed(row.median_latency_s[d], 2), 19);
      }
      t += "\n";
    }
  }
  return Status::Ok();
}

}  // namespace lostplot::cli
