#include "lostplot/detector/detector_config.h"

#include <algorithm>
#include <cmath>
#include <ctime>

#include "lostplot/base/number_format.h"

namespace lostplot {

const char* CutoffRuleName(CutoffRule rule) {
  switch (rule) {
    case CutoffRule::kRelative: return "relative";
    case CutoffRule::kAbsolute: return "absolute";
    case CutoffRule::kFixed: return "fixed";
    case CutoffRule::kDetectable: return "detectable";
  }
  return "relative";
}

const char* ThresholdRuleName(ThresholdRule rule) {
  return rule == ThresholdRule::kPerBin ? "per_bin" : "pooled";
}

std::string UtcNowText() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

const char* ThresholdPoolingName(ThresholdPooling pooling) {
  switch (pooling) {
    case ThresholdPooling::kWindows: return "windows";
    case ThresholdPooling::kFlights: return "flights";
    case ThresholdPooling::kNextFlight: return "next_flight";
  }
  return "windows";
}

const char* FallbackMethodName(FallbackMethod method) {
  return method == FallbackMethod::kSpeedModel ? "speed_model"
                                               : "nearest_below";
}

const char* BinSourceName(BinSource source) {
  switch (source) {
    case BinSource::kMeasured: return "measured";
    case BinSource::kNearestBelow: return "nearest_below";
    case BinSource::kNearestAbove: return "nearest_above";
    case BinSource::kSpeedModel: return "speed_model";
  }
  return "measured";
}

double MonotoneCurve::Evaluate(double speed_mps) const {
  double y = offset;
  const std::size_t n = std::min(knots_mps.size(), increments.size());
  for (std::size_t j = 0; j < n; ++j) {
    const double z = (speed_mps - knots_mps[j]) / width_mps;
    y += direction * increments[j] / (1.0 + std::exp(-z));
  }
  return y;
}

namespace {

Status KeyError(const std::string& key, const std::string& what) {
  return Status::Config("key '" + key + "': " + what);
}

bool InRange(double v, double lo, double hi) { return v >= lo && v <= hi; }

}  // namespace

Status DetectorConfig::Validate() const {
  if (schema_version != kDetectorConfigSchemaVersion) {
    return KeyError("schema_version",
                    "unknown schema version " + std::to_string(schema_version) +
                        " (this lostplot reads version " +
                        std::to_string(kDetectorConfigSchemaVersion) + ")");
  }
  // The signal part goes through the analyzer's own validation.
  AnalyzerOptions analyzer = ToAnalyzerOptions();
  Status status = analyzer.Validate();
  if (!status.ok()) {
    return KeyError("signal", status.message());
  }
  const double nyquist_hz = signal.sample_rate_hz / 2.0;
  if (!(bin_width_mps > 0.0 && bin_width_mps <= 100.0)) {
    return KeyError("speed_bins.bin_width_mps",
                    "must be in (0, 100], got " + FormatNumber(bin_width_mps));
  }
  if (!(cutoff.fraction > 0.0 && cutoff.fraction < 1.0)) {
    return KeyError("cutoff.fraction",
                    "must be in (0, 1), got " + FormatNumber(cutoff.fraction));
  }
  if (!(cutoff.power_m2_s2 > 0.0 && cutoff.power_m2_s2 <= 1e6)) {
    return KeyError("cutoff.power_m2_s2", "must be in (0, 1e6], got " +
                                              FormatNumber(cutoff.power_m2_s2));
  }
  if (!InRange(cutoff.fixed_hz, 0.0, nyquist_hz)) {
    return KeyError("cutoff.fixed_hz", "must be in [0, fs/2 = " +
                                           FormatNumber(nyquist_hz) + "], got " +
                                           FormatNumber(cutoff.fixed_hz));
  }
  if (!(fp_rate > 0.0 && fp_rate <= 0.5)) {
    return KeyError("threshold.fp_rate",
                    "must be in (0, 0.5], got " + FormatNumber(fp_rate));
  }
  if (!InRange(threshold_m2_s2, 0.0, 1e12)) {
    return KeyError("threshold.value_m2_s2", "must be in [0, 1e12], got " +
                                                 FormatNumber(threshold_m2_s2));
  }
  if (pooling_flights < 0 || pooling_flights > 1000000000) {
    return KeyError("threshold.flights", "must be in [0, 1e9], got " +
                                             std::to_string(pooling_flights));
  }
  if (!InRange(flight_spread_log, 0.0, 100.0)) {
    return KeyError("threshold.flight_spread_log",
                    "must be in [0, 100], got " + FormatNumber(flight_spread_log));
  }
  if (!(flight_factor > 0.0 && flight_factor <= 1e12)) {
    return KeyError("threshold.flight_factor",
                    "must be in (0, 1e12], got " + FormatNumber(flight_factor));
  }
  if (min_threshold_windows < 1 || min_threshold_windows > 1000000000) {
    return KeyError("threshold.min_bin_windows",
                    "must be in [1, 1e9], got " +
                        std::to_string(min_threshold_windows));
  }
  if (min_bin_windows < 1 || min_bin_windows > 1000000000) {
    return KeyError("fallback.min_bin_windows",
                    "must be in [1, 1e9], got " + std::to_string(min_bin_windows));
  }
  if (debounce.n < 1 || debounce.n > 1000) {
    return KeyError("debounce.n",
                    "must be in [1, 1000], got " + std::to_string(debounce.n));
  }
  if (debounce.k < 1 || debounce.k > debounce.n) {
    return KeyError("debounce.k", "must be in [1, n = " +
                                      std::to_string(debounce.n) + "], got " +
                                      std::to_string(debounce.k));
  }
  if (bins.empty()) return KeyError("bins", "must hold at least one bin");
  if (bins.size() > 100000) {
    return KeyError("bins", "holds " + std::to_string(bins.size()) +
                                " bins; at most 100000 are allowed");
  }
  for (std::size_t b = 0; b < bins.size(); ++b) {
    const SpeedBin& bin = bins[b];
    const std::string key = "bins[" + std::to_string(b) + "]";
    const double lo = b * bin_width_mps, hi = (b + 1) * bin_width_mps;
    const double tolerance = 1e-9 * std::max(1.0, hi);
    if (!(std::fabs(bin.speed_min_mps - lo) <= tolerance) ||
        !(std::fabs(bin.speed_max_mps - hi) <= tolerance)) {
      return KeyError(key + ".speed_min_mps",
                      "bins must be contiguous from 0 m/s with width " +
                          FormatNumber(bin_width_mps) + ": expected [" +
                          FormatNumber(lo) + ", " + FormatNumber(hi) +
                          "), got [" + FormatNumber(bin.speed_min_mps) + ", " +
                          FormatNumber(bin.speed_max_mps) + ")");
    }
    if (bin.healthy_windows < 0) {
      return KeyError(key + ".healthy_windows",
                      "must be >= 0, got " + std::to_string(bin.healthy_windows));
    }
    if (!InRange(bin.cutoff_hz, 0.0, nyquist_hz)) {
      return KeyError(key + ".cutoff_hz", "must be in [0, fs/2 = " +
                                              FormatNumber(nyquist_hz) +
                                              "], got " +
                                              FormatNumber(bin.cutoff_hz));
    }
    if (!std::isnan(bin.threshold_m2_s2) &&
        !InRange(bin.threshold_m2_s2, 0.0, 1e12)) {
      return KeyError(key + ".threshold_m2_s2",
                      "must be in [0, 1e12], got " +
                          FormatNumber(bin.threshold_m2_s2));
    }
  }
  if (speed_model.present) {
    for (const auto* curve : {&speed_model.cutoff_hz,
                              &speed_model.log10_threshold}) {
      const std::string key = curve == &speed_model.cutoff_hz
                                  ? "speed_model.cutoff_hz"
                                  : "speed_model.log10_threshold";
      if (curve->knots_mps.size() != curve->increments.size()) {
        return KeyError(key + ".increments",
                        "must have as many entries as knots_mps");
      }
      if (!(curve->width_mps > 0.0)) {
        return KeyError(key + ".width_mps", "must be > 0, got " +
                                                FormatNumber(curve->width_mps));
      }
      for (double inc : curve->increments) {
        if (!(inc >= 0.0) || !std::isfinite(inc)) {
          return KeyError(key + ".increments",
                          "must be finite and >= 0 (a monotone curve), got " +
                              FormatNumber(inc));
        }
      }
      if (curve->direction != 1 && curve->direction != -1) {
        return KeyError(key + ".direction", "must be 1 or -1, got " +
                                                std::to_string(curve->direction));
      }
      if (!std::isfinite(curve->offset)) {
        return KeyError(key + ".offset", "must be finite");
      }
    }
  }
  if (has_imu()) {
    // The IMU channel bins windows as the velocity channel does.
    const Status imu_status = imu.Validate();
    if (!imu_status.ok()) return KeyError("imu", imu_status.message());
    if (std::fabs(imu.bin_width_mps - bin_width_mps) >
        1e-12 * std::max(1.0, bin_width_mps)) {
      return KeyError("imu", "bins must have speed_bins.bin_width_mps " +
                                 FormatNumber(bin_width_mps) + ", got " +
                                 FormatNumber(imu.bin_width_mps));
    }
  }
  if (!InRange(provenance.calibration_flagged_fraction, 0.0, 1.0)) {
    return KeyError("provenance.calibration_flagged_fraction",
                    "must be in [0, 1], got " +
                        FormatNumber(provenance.calibration_flagged_fraction));
  }
  for (std::size_t i = 0; i < provenance.inputs.size(); ++i) {
    const double f = provenance.inputs[i].held_out_flagged_fraction;
    if (!std::isnan(f) && !InRange(f, 0.0, 1.0)) {
      return KeyError("provenance.inputs[" + std::to_string(i) +
                          "].held_out_flagged_fraction",
                      "must be in [0, 1] or null, got " + FormatNumber(f));
    }
  }
  return Status::Ok();
}

AnalyzerOptions DetectorConfig::ToAnalyzerOptions() const {
  AnalyzerOptions options;
  options.signal = signal;
  return options;
}

int DetectorConfig::BinIndex(double speed_mps) const {
  if (bins.empty()) return 0;
  const double b = std::floor(speed_mps / bin_width_mps);
  if (!(b >= 0.0)) return 0;
  const double last = static_cast<double>(bins.size() - 1);
  return static_cast<int>(std::min(b, last));
}

bool DetectorConfig::IsExtrapolated(double speed_mps) const {
  if (bins.empty()) return true;
  if (speed_mps >= bins.back().speed_max_mps) return true;
  return bins[BinIndex(speed_mps)].extrapolated;
}

double DetectorConfig::BinThreshold(int bin) const {
  if (bin >= 0 && bin < static_cast<int>(bins.size()) &&
      std::isfinite(bins[bin].threshold_m2_s2)) {
    return bins[bin].threshold_m2_s2;
  }
  return threshold_m2_s2;
}

Status CheckSampleRate(const DetectorConfig& config, double input_rate_hz,
                       const std::string& input_name) {
  if (!(std::fabs(input_rate_hz - config.signal.sample_rate_hz) <=
        kSampleRateTolerance * config.signal.sample_rate_hz)) {
    return Status::Config(
        input_name + ": sample rate " + FormatNumber(input_rate_hz) +
        " Hz does not match the config's " +
        FormatNumber(config.signal.sample_rate_hz) +
        " Hz (allowed difference 1 %); calibrate a config for this rate");
  }
  return Status::Ok();
}

}  // namespace lostplot
