#include "lostplot/calib/calibrator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>

#include "lostplot/calib/speed_model.h"
#include "lostplot/detector/band_metrics.h"
#include "lostplot/base/number_format.h"

namespace lostplot::calib {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// numpy.median: the mean of the two middle values for an even count.
double Median(std::vector<double>* values) {
  std::vector<double>& v = *values;
  const std::size_t n = v.size();
  const std::size_t mid = n / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double upper = v[mid];
  if (n % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), v.begin() + mid);
  return 0.5 * (lower + upper);
}

// score / threshold, with a zero threshold exceeded by any positive score.
double ScoreRatio(double score, double threshold) {
  if (threshold > 0.0) return score / threshold;
  return score > 0.0 ? INFINITY : 0.0;
}

}  // namespace

int FirstBinAtOrAbove(double hz, double df_hz, int bins) {
  const double k = std::ceil(hz / df_hz - 1e-9);
  if (!(k >= 0.0)) return 0;  // NaN too: no conversion without a range.
  return static_cast<int>(std::min(k, static_cast<double>(bins - 1)));
}

LogGrid::LogGrid(const LogGridSpec& spec)
    : spec_(spec),
      buckets_(static_cast<int>(std::ceil(std::log10(spec.max_m2_s2 / spec.min_m2_s2) *
                                              spec.bins_per_decade - 1e-9)) + 2),
      log10_min_(std::log10(spec.min_m2_s2)) {}

int LogGrid::BucketOf(double value) const noexcept {
  if (!(value >= spec_.min_m2_s2)) return 0;
  const double position = (std::log10(value) - log10_min_) * spec_.bins_per_decade;
  if (!(position < buckets_ - 2)) return buckets_ - 1;
  return 1 + static_cast<int>(position);
}

double LogGrid::BucketValue(int bucket) const noexcept {
  const double bpd = spec_.bins_per_decade;
  if (bucket <= 0) return spec_.min_m2_s2;
  if (bucket >= buckets_ - 1) return std::pow(10.0, log10_min_ + (buckets_ - 2) / bpd);
  return std::pow(10.0, log10_min_ + (bucket - 0.5) / bpd);
}

double LogGrid::Read(double value) const noexcept {
  const int bucket = BucketOf(value);
  return bucket == 0 ? 0.0 : BucketValue(bucket);
}

double LogGrid::Spread(int bucket, std::int64_t i, std::int64_t count) const noexcept {
  if (bucket <= 0) return 0.0;
  if (bucket >= buckets_ - 1) return BucketValue(bucket);
  return std::pow(10.0, log10_min_ + (bucket - 1 + (i + 0.5) / static_cast<double>(count)) /
                                         spec_.bins_per_decade);
}

void AppendSpreadRatios(const LogGrid& grid, const std::int64_t* counts, double unit, int flight,
                        std::vector<double>* ratios, std::vector<int>* flights) {
  for (int q = 0; q < grid.buckets(); ++q) {
    for (std::int64_t n = 0; n < counts[q]; ++n) {
      const double value = grid.Spread(q, n, counts[q]);
      ratios->push_back(unit > 0.0 ? value / unit : (value > 0.0 ? INFINITY : 0.0));
      flights->push_back(flight);
    }
  }
}

std::int64_t ExceedanceIndex(std::int64_t n, double fp_rate) {
  std::int64_t m = std::llround(fp_rate * static_cast<double>(n));
  if (m >= n) m = n - 1;
  return n - m - 1;
}

void FillSparseBins(const CutoffSpec& cutoff, std::int64_t min_bin_windows,
                    double nyquist_hz, double df_hz, int psd_bins,
                    const MonotoneCurve* speed_model, double bin_width_mps,
                    std::vector<SpeedBin>* bins) {
  const int n = static_cast<int>(bins->size());
  int lowest_populated = -1;
  for (int b = 0; b < n && lowest_populated < 0; ++b) {
    if ((*bins)[b].healthy_windows >= min_bin_windows) lowest_populated = b;
  }
  double nearest_below = -1.0;
  for (int b = 0; b < n; ++b) {
    SpeedBin& bin = (*bins)[b];
    if (bin.healthy_windows >= min_bin_windows) {
      nearest_below = bin.cutoff_hz;
      continue;
    }
    bin.extrapolated = true;
    if (cutoff.rule == CutoffRule::kFixed) {
      bin.cutoff_hz = std::min(cutoff.fixed_hz, nyquist_hz);
      bin.cutoff_source = b < lowest_populated ? BinSource::kNearestAbove
                                               : BinSource::kNearestBelow;
    } else if (speed_model != nullptr) {
      const double model = speed_model->Evaluate((b + 0.5) * bin_width_mps);
      bin.cutoff_hz = std::max(
          FirstBinAtOrAbove(model, df_hz, psd_bins) * df_hz, nearest_below);
      bin.cutoff_source = BinSource::kSpeedModel;
    } else if (b < lowest_populated) {
      bin.cutoff_hz = (*bins)[lowest_populated].cutoff_hz;
      bin.cutoff_source = BinSource::kNearestAbove;
    } else {
      bin.cutoff_hz = nearest_below;
      bin.cutoff_source = BinSource::kNearestBelow;
    }
  }
}

void ScaleThresholdsBeyondCalibratedSpeeds(DetectorConfig* config) {
  DetectorConfig& c = *config;
  double calibrated_top_mps = 0.0;  // Upper edge of the nearest measured bin below.
  for (std::size_t b = 0; b < c.bins.size(); ++b) {
    SpeedBin& bin = c.bins[b];
    if (!bin.extrapolated) {
      calibrated_top_mps = bin.speed_max_mps;
      continue;
    }
    if (!(calibrated_top_mps > 0.0)) continue;  // Below every measured bin.
    const double ratio = bin.speed_max_mps / calibrated_top_mps;
    bin.threshold_m2_s2 =
        std::min(c.BinThreshold(static_cast<int>(b)) * ratio * ratio, 1e12);
  }
}

Status CalibratorOptions::Validate() const {
  // Messages name the option's field (the service calibrates from YAML);
  // the command line words them as its flags (apps/cli_common.h).
  if (!(signal.sample_rate_hz >= 0.0 && signal.sample_rate_hz <= 1e5)) {
    return Status::Invalid("sample_rate_hz must be in (0, 100000] Hz, got " +
                           FormatNumber(signal.sample_rate_hz));
  }
  if (!(bin_width_mps > 0.0 && bin_width_mps <= 100.0)) {
    return Status::Invalid("bin_width_mps must be in (0, 100] m/s, got " +
                           FormatNumber(bin_width_mps));
  }
  if (!(fp_rate > 0.0 && fp_rate <= 0.5)) {
    return Status::Invalid("fp_rate must be in (0, 0.5], got " +
                           FormatNumber(fp_rate));
  }
  if (cutoff.rule == CutoffRule::kRelative &&
      !(cutoff.fraction > 0.0 && cutoff.fraction < 1.0)) {
    return Status::Invalid("cutoff.fraction of the relative rule must be in "
                           "(0, 1), got " + FormatNumber(cutoff.fraction));
  }
  if (cutoff.rule == CutoffRule::kAbsolute &&
      !(cutoff.power_m2_s2 > 0.0 && cutoff.power_m2_s2 <= 1e6)) {
    return Status::Invalid("cutoff.power_m2_s2 of the absolute rule must be in "
                           "(0, 1e6] (m/s)^2, got " +
                           FormatNumber(cutoff.power_m2_s2));
  }
  if (cutoff.rule == CutoffRule::kFixed && !(cutoff.fixed_hz >= 0.0)) {
    return Status::Invalid("cutoff.fixed_hz of the fixed rule must be >= 0, got " +
                           FormatNumber(cutoff.fixed_hz));
  }
  if (min_bin_windows < 1 || min_bin_windows > 1000000000 ||
      min_threshold_windows < 1 || min_threshold_windows > 1000000000 ||
      min_flight_windows < 1 || min_flight_windows > 1000000000) {
    return Status::Invalid(
        "min_bin_windows, min_threshold_windows and min_flight_windows must "
        "be in [1, 1e9], got " + std::to_string(min_bin_windows) + ", " +
        std::to_string(min_threshold_windows) + " and " +
        std::to_string(min_flight_windows));
  }
  if (!(cutoff_grid.min_m2_s2 > 0.0 && cutoff_grid.max_m2_s2 > cutoff_grid.min_m2_s2 &&
        cutoff_grid.max_m2_s2 <= 1e12 && cutoff_grid.bins_per_decade >= 1 &&
        cutoff_grid.bins_per_decade <= 10000)) {
    return Status::Invalid("cutoff_grid needs 0 < min < max <= 1e12 (m/s)^2 and "
                           "bins_per_decade in [1, 10000]");
  }
  if (!(table_max_speed_mps >= 0.0 && table_max_speed_mps <= 1000.0)) {
    return Status::Invalid("table_max_speed_mps must be in [0, 1000], got " +
                           FormatNumber(table_max_speed_mps));
  }
  return labels.Validate();
}

Status AppendWindows(const VelocityStream& stream,
                     const AnalyzerOptions& analyzer_options,
                     const LabelOptions& label_options, int input_index,
                     WindowTable* table, std::size_t reserve_windows) {
  StreamAnalysis analysis;
  Status status = AnalyzeStream(stream, analyzer_options, true, &analysis);
  if (!status.ok()) return Status::Input(stream.source + ": " + status.message());
  if (table->bins == 0) {
    table->sample_rate_hz = analyzer_options.signal.sample_rate_hz;
    table->bins = analysis.bins;
    table->bin_width_hz = analysis.bin_width_hz;
    if (reserve_windows > table->size()) {
      table->t_end_s.reserve(reserve_windows);
      table->speed_mps.reserve(reserve_windows);
      table->total_power_m2_s2.reserve(reserve_windows);
      table->label.reserve(reserve_windows);
      table->input.reserve(reserve_windows);
      table->psd.reserve(reserve_windows * static_cast<std::size_t>(analysis.bins));
    }
  } else if (table->bins != analysis.bins ||
             table->bin_width_hz != analysis.bin_width_hz) {
    return Status::Invalid(stream.source +
                           ": analysed with a different PSD geometry");
  }
  const WindowLabeler labeler(stream, label_options);
  for (std::size_t w = 0; w < analysis.windows.size(); ++w) {
    const WindowRecord& record = analysis.windows[w];
    table->t_end_s.push_back(record.t_end_s);
    table->speed_mps.push_back(record.speed_mps);
    table->total_power_m2_s2.push_back(record.total_power);
    table->label.push_back(labeler.LabelEnding(record.t_end_s));
    table->input.push_back(input_index);
  }
  table->psd.insert(table->psd.end(), analysis.psd.begin(), analysis.psd.end());
  return Status::Ok();
}

double BinCutoffHz(const WindowTable& table,
                   const std::vector<std::size_t>& rows,
                   const CutoffSpec& spec) {
  if (spec.rule == CutoffRule::kFixed) return spec.fixed_hz;
  const int bins = table.bins;
  // Not a per-bin rule: LearnCutoffs chooses it once for every bin.
  if (spec.rule == CutoffRule::kDetectable) return (bins - 1) * table.bin_width_hz;
  const double df = table.bin_width_hz;
  const std::size_t n = rows.size();
  // Tail powers T(f_k) = sum_{j >= k} S[j] df of every row, by k.
  std::vector<double> tails(static_cast<std::size_t>(bins) * n);
  for (std::size_t r = 0; r < n; ++r) {
    const double* psd = table.Psd(rows[r]);
    double tail = 0.0;
    for (int k = bins - 1; k >= 0; --k) {
      tail += psd[k] * df;
      tails[static_cast<std::size_t>(k) * n + r] = tail;
    }
  }
  std::vector<double> column(n);
  auto median_tail = [&](int k) {
    std::copy(tails.begin() + static_cast<std::ptrdiff_t>(k * n),
              tails.begin() + static_cast<std::ptrdiff_t>((k + 1) * n),
              column.begin());
    return Median(&column);
  };
  const double limit = spec.rule == CutoffRule::kRelative
                           ? spec.fraction * median_tail(0)
                           : spec.power_m2_s2;
  // The median tail is non-increasing in k: the first k that satisfies the
  // rule is the lowest.
  for (int k = 0; k < bins; ++k) {
    if (median_tail(k) <= limit) return k * df;
  }
  return (bins - 1) * df;
}

double ExceedanceThreshold(std::vector<double> scores, double fp_rate) {
  const std::size_t n = scores.size();
  if (n == 0) return 0.0;
  const std::size_t index = static_cast<std::size_t>(
      ExceedanceIndex(static_cast<std::int64_t>(n), fp_rate));
  std::nth_element(scores.begin(), scores.begin() + index, scores.end());
  return scores[index];
}

double DisturbanceTailPower(Disturbance disturbance, int k, double df_hz,
                            int bins, double nyquist_hz) {
  if (!(k >= 1 && k < bins && k * df_hz < nyquist_hz * (1.0 - 1e-9))) return 0.0;
  // The expected one-sided Welch estimate of the shape at every bin j >= k
  // (the score sums them times df): the shape itself, half of it at a
  // Nyquist bin (a single FFT bin, WelchPsd::DensityScale). For white
  // noise this is exact: fs/2 - f_k + df/2.
  double sum = 0.0;
  for (int j = k; j < bins; ++j) {
    const double f = j * df_hz;
    const double weight = std::fabs(f - nyquist_hz) <= 1e-9 * nyquist_hz ? 0.5 : 1.0;
    const double shape = disturbance == Disturbance::kWhite ? 1.0 : 1.0 / (f * f);
    sum += weight * shape;
  }
  return sum * df_hz;
}

namespace {

// The per-flight minimax regret of ChooseDetectableCutoff over its
// candidates (level: the envelope's levels per disturbance and candidate).
// False (leaving *out) with fewer than two flights whose least level is
// above 0.
bool ChooseFlightRegret(const std::vector<int>& candidates,
                        const std::vector<std::vector<double>>& quantile,
                        const std::vector<std::vector<double>>& median,
                        const std::vector<double> (&level)[kDisturbances], double df_hz,
                        int n, double nyquist_hz, double relative_error,
                        DetectableCutoff* out) {
  const std::size_t flights = std::min(quantile.size(), median.size());
  if (flights < 2) return false;
  const std::size_t m = candidates.size();
  std::vector<double> white_g(m);
  for (std::size_t c = 0; c < m; ++c) {
    white_g[c] = DisturbanceTailPower(Disturbance::kWhite, candidates[c], df_hz, n, nyquist_hz);
  }
  // Flight j's level at candidate c from its Q and m scaled by (q, md).
  auto flight_level = [&](std::size_t j, std::size_t c, double q, double md) {
    const std::size_t k = static_cast<std::size_t>(candidates[c]);
    if (k >= quantile[j].size() || k >= median[j].size()) return 0.0;
    const double v = std::max(0.0, quantile[j][k] * q - median[j][k] * md) / white_g[c];
    return std::isfinite(v) ? v : 0.0;
  };
  std::vector<std::size_t> used;
  std::vector<double> best;
  int degenerate = 0;
  for (std::size_t j = 0; j < flights; ++j) {
    double b = INFINITY;
    for (std::size_t c = 0; c < m; ++c) b = std::min(b, flight_level(j, c, 1.0, 1.0));
    if (b > 0.0 && std::isfinite(b)) {
      used.push_back(j);
      best.push_back(b);
    } else {
      ++degenerate;
    }
  }
  if (used.size() < 2) return false;
  std::vector<double> regret(m, 0.0);
  for (std::size_t c = 0; c < m; ++c) {
    for (std::size_t u = 0; u < used.size(); ++u) {
      regret[c] = std::max(regret[c], flight_level(used[u], c, 1.0, 1.0) / best[u]);
    }
  }
  std::size_t chosen = 0;
  for (std::size_t c = 1; c < m; ++c) {
    if (regret[c] < regret[chosen]) chosen = c;
  }
  out->bin = candidates[chosen];
  out->regret = regret[chosen];
  out->runner_up_regret = INFINITY;
  for (std::size_t c = 0; c < m; ++c) {
    if (c != chosen) out->runner_up_regret = std::min(out->runner_up_regret, regret[c]);
  }
  for (int d = 0; d < kDisturbances; ++d) out->level[d] = level[d][chosen];
  out->per_flight = true;
  out->flights = static_cast<int>(used.size());
  out->degenerate_flights = degenerate;
  // Marginal: the regret intervals when every Q_j and m_j may be off by
  // (1 + e), as for the envelope rule.
  if (relative_error > 0.0) {
    const double e = 1.0 + relative_error;
    std::vector<double> best_lo(used.size(), INFINITY), best_hi(used.size(), INFINITY);
    for (std::size_t u = 0; u < used.size(); ++u) {
      for (std::size_t c = 0; c < m; ++c) {
        best_lo[u] = std::min(best_lo[u], flight_level(used[u], c, 1.0 / e, e));
        best_hi[u] = std::min(best_hi[u], flight_level(used[u], c, e, 1.0 / e));
      }
    }
    auto regret_bound = [&](std::size_t c, bool upper) {
      double r = 0.0;
      for (std::size_t u = 0; u < used.size(); ++u) {
        const double v = upper ? flight_level(used[u], c, e, 1.0 / e)
                               : flight_level(used[u], c, 1.0 / e, e);
        const double den = upper ? best_lo[u] : best_hi[u];
        r = std::max(r, den > 0.0 ? v / den : INFINITY);
      }
      return r;
    };
    const double chosen_upper = regret_bound(chosen, true);
    for (std::size_t c = 0; c < m && !out->marginal; ++c) {
      if (c != chosen && regret_bound(c, false) <= chosen_upper) out->marginal = true;
    }
  }
  return true;
}

}  // namespace

DetectableCutoff ChooseDetectableCutoff(const std::vector<double>& threshold,
                                        const std::vector<double>& median,
                                        double df_hz, double nyquist_hz,
                                        const std::vector<Disturbance>& chosen_for,
                                        double relative_error,
                                        const std::vector<std::vector<double>>& flight_quantile,
                                        const std::vector<std::vector<double>>& flight_median) {
  DetectableCutoff out;
  const int n = static_cast<int>(std::min(threshold.size(), median.size()));
  // Per candidate and disturbance: the level d = (T - m) / G that lifts the
  // median window to the threshold (METHOD-style write-up: DETECTABLE.md).
  std::vector<int> candidates;
  std::vector<double> level[kDisturbances];
  double best[kDisturbances];
  for (int d = 0; d < kDisturbances; ++d) best[d] = INFINITY;
  for (int k = 1; k < n; ++k) {
    if (!(threshold[k] > 0.0) || !std::isfinite(threshold[k])) continue;
    if (!(DisturbanceTailPower(Disturbance::kWhite, k, df_hz, n, nyquist_hz) > 0.0)) continue;
    candidates.push_back(k);
    for (int d = 0; d < kDisturbances; ++d) {
      const double g = DisturbanceTailPower(static_cast<Disturbance>(d), k,
                                            df_hz, n, nyquist_hz);
      const double v =
          g > 0.0 ? std::max(0.0, threshold[k] - median[k]) / g : INFINITY;
      level[d].push_back(v);
      best[d] = std::min(best[d], v);
    }
  }
  if (candidates.empty()) return out;
  if (ChooseFlightRegret(candidates, flight_quantile, flight_median, level, df_hz, n,
                         nyquist_hz, relative_error, &out)) {
    return out;
  }
  // Regret: the worst, over disturbances, of a candidate's level relative to
  // the best level for that disturbance at any candidate.
  std::vector<double> regret(candidates.size(), 0.0);
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    for (Disturbance disturbance : chosen_for) {
      const int d = static_cast<int>(disturbance);
      const double r = best[d] > 0.0 ? level[d][c] / best[d]
                                     : (level[d][c] > 0.0 ? INFINITY : 1.0);
      regret[c] = std::max(regret[c], r);
    }
  }
  std::size_t chosen = 0;
  for (std::size_t c = 1; c < candidates.size(); ++c) {
    if (regret[c] < regret[chosen]) chosen = c;
  }
  out.bin = candidates[chosen];
  out.regret = regret[chosen];
  out.runner_up_regret = INFINITY;
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    if (c != chosen) out.runner_up_regret = std::min(out.runner_up_regret, regret[c]);
  }
  for (int d = 0; d < kDisturbances; ++d) out.level[d] = level[d][chosen];
  // Marginal: the regret intervals when T and m may be off by (1 + e).
  if (relative_error > 0.0) {
    const double e = 1.0 + relative_error;
    auto bounds = [&](std::size_t c, int d, double* lo, double* hi) {
      const int k = candidates[c];
      const double g = DisturbanceTailPower(static_cast<Disturbance>(d), k, df_hz, n, nyquist_hz);
      *lo = std::max(0.0, threshold[k] / e - median[k] * e) / g;
      *hi = std::max(0.0, threshold[k] * e - median[k] / e) / g;
    };
    double best_lo[kDisturbances], best_hi[kDisturbances];
    for (int d = 0; d < kDisturbances; ++d) best_lo[d] = best_hi[d] = INFINITY;
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      for (Disturbance disturbance : chosen_for) {
        const int d = static_cast<int>(disturbance);
        double lo, hi;
        bounds(c, d, &lo, &hi);
        best_lo[d] = std::min(best_lo[d], lo);
        best_hi[d] = std::min(best_hi[d], hi);
      }
    }
    auto regret_bound = [&](std::size_t c, bool upper) {
      double r = 0.0;
      for (Disturbance disturbance : chosen_for) {
        const int d = static_cast<int>(disturbance);
        double lo, hi;
        bounds(c, d, &lo, &hi);
        const double den = upper ? best_lo[d] : best_hi[d];
        r = std::max(r, den > 0.0 ? (upper ? hi : lo) / den : INFINITY);
      }
      return r;
    };
    const double chosen_upper = regret_bound(chosen, true);
    for (std::size_t c = 0; c < candidates.size() && !out.marginal; ++c) {
      if (c != chosen && regret_bound(c, false) <= chosen_upper) out.marginal = true;
    }
  }
  return out;
}

void TailStatistics(const WindowTable& table,
                    const std::vector<std::size_t>& rows, double fp_rate,
                    std::int64_t min_flight_windows,
                    std::vector<double>* threshold_m2_s2,
                    std::vector<double>* median_m2_s2, int* flights,
                    const LogGrid* grid,
                    std::vector<std::vector<double>>* flight_quantile_m2_s2,
                    std::vector<std::vector<double>>* flight_median_m2_s2) {
  const int bins = table.bins;
  const double df = table.bin_width_hz;
  // Rows grouped by flight (input), each group contiguous.
  std::vector<std::size_t> order(rows);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return table.input[a] < table.input[b];
  });
  const std::size_t n = order.size();
  std::vector<std::size_t> group_start = {0};
  for (std::size_t r = 1; r < n; ++r) {
    if (table.input[order[r]] != table.input[order[r - 1]]) group_start.push_back(r);
  }
  group_start.push_back(n);
  std::vector<std::size_t> used;  // Groups with enough windows.
  for (std::size_t g = 0; g + 1 < group_start.size(); ++g) {
    if (static_cast<std::int64_t>(group_start[g + 1] - group_start[g]) >=
        min_flight_windows) {
      used.push_back(g);
    }
  }
  const bool by_flight = used.size() >= 2;
  *flights = by_flight ? static_cast<int>(used.size()) : 0;
  // Tail powers T(f_k) of every row, by k.
  std::vector<double> tails(static_cast<std::size_t>(bins) * n);
  for (std::size_t r = 0; r < n; ++r) {
    const double* psd = table.Psd(order[r]);
    double tail = 0.0;
    for (int k = bins - 1; k >= 0; --k) {
      tail += psd[k] * df;
      tails[static_cast<std::size_t>(k) * n + r] = grid ? grid->Read(tail) : tail;
    }
  }
  threshold_m2_s2->assign(bins, 0.0);
  median_m2_s2->assign(bins, 0.0);
  const bool per_flight = by_flight && flight_quantile_m2_s2 && flight_median_m2_s2;
  if (flight_quantile_m2_s2) {
    flight_quantile_m2_s2->assign(per_flight ? used.size() : 0, std::vector<double>(bins, 0.0));
  }
  if (flight_median_m2_s2) {
    flight_median_m2_s2->assign(per_flight ? used.size() : 0, std::vector<double>(bins, 0.0));
  }
  if (n == 0) return;
  std::vector<double> column(n);
  for (int k = 0; k < bins; ++k) {
    const auto first = tails.begin() + static_cast<std::ptrdiff_t>(k * n);
    std::copy(first, first + static_cast<std::ptrdiff_t>(n), column.begin());
    (*median_m2_s2)[k] = Median(&column);
    if (!by_flight) {
      (*threshold_m2_s2)[k] = ExceedanceThreshold(column, fp_rate);
      continue;
    }
    double envelope = 0.0;
    for (std::size_t u = 0; u < used.size(); ++u) {
      const std::size_t g = used[u];
      std::vector<double> own(first + static_cast<std::ptrdiff_t>(group_start[g]),
                              first + static_cast<std::ptrdiff_t>(group_start[g + 1]));
      // Both are order statistics of `own`, so the median's reordering
      // leaves the quantile as it is, and the quantile takes `own` uncopied.
      if (per_flight) (*flight_median_m2_s2)[u][k] = Median(&own);
      const double quantile = ExceedanceThreshold(std::move(own), fp_rate);
      envelope = std::max(envelope, quantile);
      if (per_flight) (*flight_quantile_m2_s2)[u][k] = quantile;
    }
    (*threshold_m2_s2)[k] = envelope;
  }
}

namespace {

// Every flight's tail powers T(f_k) counted on cutoff_grid (the values
// TailStatistics reads), with the flight's own (1 - fp_rate) quantile and
// median per k: what the detectable cut-off needs of a flight, none of which
// depends on the other flights. Counted once per calibration; the
// calibration and every fold of the held-out check take the flights they
// keep (Statistics) instead of reading and sorting every window again. The
// pooled median and the quantile of all windows are order statistics of the
// kept flights' summed histograms, and a window's read value is its
// bucket's value: so every figure is exactly TailStatistics'.
class FlightTails {
 public:
  FlightTails(const WindowTable& table, const std::vector<std::size_t>& healthy,
              const CalibratorOptions& options)
      : bins_(table.bins), fp_rate_(options.fp_rate),
        min_flight_windows_(options.min_flight_windows) {
    const LogGrid grid(options.cutoff_grid);
    value_.resize(grid.buckets());
    for (int q = 0; q < grid.buckets(); ++q) value_[q] = q == 0 ? 0.0 : grid.BucketValue(q);
    // The healthy rows of every input.
    int inputs = 0;
    for (std::size_t i : healthy) inputs = std::max(inputs, table.input[i] + 1);
    std::vector<std::vector<std::size_t>> rows(inputs);
    for (std::size_t i : healthy) rows[table.input[i]].push_back(i);
    flights_.resize(inputs);
    const double df = table.bin_width_hz;
    std::vector<int> bucket;
    for (int j = 0; j < inputs; ++j) {
      Flight& flight = flights_[j];
      const std::size_t n = rows[j].size();
      flight.windows = static_cast<std::int64_t>(n);
      if (n == 0) continue;
      // Buckets of T(f_k), summed from the top as TailStatistics does.
      bucket.resize(static_cast<std::size_t>(bins_) * n);
      for (std::size_t r = 0; r < n; ++r) {
        const double* psd = table.Psd(rows[j][r]);
        double tail = 0.0;
        for (int k = bins_ - 1; k >= 0; --k) {
          tail += psd[k] * df;
          bucket[static_cast<std::size_t>(k) * n + r] = grid.BucketOf(tail);
        }
      }
      // Per k the populated bucket range and its counts.
      flight.range.resize(bins_);
      const bool own = flight.windows >= min_flight_windows_;
      if (own) {
        flight.quantile.resize(bins_);
        flight.median.resize(bins_);
      }
      for (int k = 0; k < bins_; ++k) {
        const auto first = bucket.begin() + static_cast<std::ptrdiff_t>(k * n);
        const auto [lo, hi] = std::minmax_element(first, first + static_cast<std::ptrdiff_t>(n));
        Range& range = flight.range[k];
        range.first = *lo;
        range.size = *hi - *lo + 1;
        range.offset = counts_.size();
        counts_.resize(counts_.size() + range.size, 0);
        for (std::size_t r = 0; r < n; ++r) ++counts_[range.offset + first[r] - range.first];
        if (own) {
          const std::int64_t* c = counts_.data() + range.offset;
          flight.median[k] = Median(c, range.first, range.size, flight.windows);
          flight.quantile[k] = OrderStatistic(c, range.first, range.size,
                                              ExceedanceIndex(flight.windows, fp_rate_));
        }
      }
    }
  }

  // What TailStatistics(table, rows, fp_rate, min_flight_windows, ...,
  // &grid, flight_quantile, flight_median) sets, when `rows` holds all the
  // healthy rows of every input it holds any of (a fold keeps whole
  // flights). False, and nothing set, when it does not.
  bool Statistics(const WindowTable& table, const std::vector<std::size_t>& rows,
                  std::vector<double>* threshold_m2_s2, std::vector<double>* median_m2_s2,
                  int* flights, std::vector<std::vector<double>>* flight_quantile_m2_s2,
                  std::vector<std::vector<double>>* flight_median_m2_s2) const {
    std::vector<std::int64_t> taken(flights_.size(), 0);
    for (std::size_t i : rows) {
      const int j = table.input[i];
      if (j < 0 || j >= static_cast<int>(flights_.size())) return false;
      ++taken[j];
    }
    // The kept flights in input order (TailStatistics' groups), and those
    // with enough windows for their own quantile.
    std::vector<int> kept, used;
    std::int64_t n = 0;
    for (int j = 0; j < static_cast<int>(flights_.size()); ++j) {
      if (taken[j] == 0) continue;
      if (taken[j] != flights_[j].windows) return false;
      kept.push_back(j);
      n += taken[j];
      if (flights_[j].windows >= min_flight_windows_) used.push_back(j);
    }
    const bool by_flight = used.size() >= 2;
    *flights = by_flight ? static_cast<int>(used.size()) : 0;
    threshold_m2_s2->assign(bins_, 0.0);
    median_m2_s2->assign(bins_, 0.0);
    const bool per_flight = by_flight && flight_quantile_m2_s2 && flight_median_m2_s2;
    if (flight_quantile_m2_s2) {
      flight_quantile_m2_s2->assign(per_flight ? used.size() : 0,
                                    std::vector<double>(bins_, 0.0));
    }
    if (flight_median_m2_s2) {
      flight_median_m2_s2->assign(per_flight ? used.size() : 0,
                                  std::vector<double>(bins_, 0.0));
    }
    if (n == 0) return true;
    // Per k the kept flights' histograms summed over their joint range.
    std::vector<std::int64_t> sum(value_.size(), 0);
    for (int k = 0; k < bins_; ++k) {
      int lo = static_cast<int>(value_.size()), hi = 0;
      for (int j : kept) {
        const Range& range = flights_[j].range[k];
        lo = std::min(lo, range.first);
        hi = std::max(hi, range.first + range.size);
      }
      std::fill(sum.begin() + lo, sum.begin() + hi, 0);
      for (int j : kept) {
        const Range& range = flights_[j].range[k];
        const std::int64_t* c = counts_.data() + range.offset;
        for (int q = 0; q < range.size; ++q) sum[range.first + q] += c[q];
      }
      const std::int64_t* pooled = sum.data() + lo;
      (*median_m2_s2)[k] = Median(pooled, lo, hi - lo, n);
      if (!by_flight) {
        (*threshold_m2_s2)[k] =
            OrderStatistic(pooled, lo, hi - lo, ExceedanceIndex(n, fp_rate_));
        continue;
      }
      double envelope = 0.0;
      for (std::size_t u = 0; u < used.size(); ++u) {
        const Flight& flight = flights_[used[u]];
        envelope = std::max(envelope, flight.quantile[k]);
        if (per_flight) {
          (*flight_quantile_m2_s2)[u][k] = flight.quantile[k];
          (*flight_median_m2_s2)[u][k] = flight.median[k];
        }
      }
      (*threshold_m2_s2)[k] = envelope;
    }
    return true;
  }

 private:
  // A flight's counts at one k: counts_[offset + q] windows in bucket first + q.
  struct Range {
    int first = 0;
    int size = 0;
    std::size_t offset = 0;
  };
  struct Flight {
    std::int64_t windows = 0;
    std::vector<Range> range;              // Per k.
    std::vector<double> quantile, median;  // Per k, with min_flight_windows windows.
  };

  // The 0-based index-th smallest of the windows counted in buckets first ..
  // first + size - 1 (counts[q] in bucket first + q), as its read value.
  double OrderStatistic(const std::int64_t* counts, int first, int size,
                        std::int64_t index) const {
    std::int64_t below = 0;
    for (int q = 0; q < size; ++q) {
      below += counts[q];
      if (below > index) return value_[first + q];
    }
    return value_[first + size - 1];
  }
  // Median() of the n windows counted there: the mean of the two middle
  // values for an even count.
  double Median(const std::int64_t* counts, int first, int size, std::int64_t n) const {
    const std::int64_t mid = n / 2;
    const double upper = OrderStatistic(counts, first, size, mid);
    if (n % 2 == 1) return upper;
    return 0.5 * (OrderStatistic(counts, first, size, mid - 1) + upper);
  }

  int bins_ = 0;
  double fp_rate_ = 0.0;
  std::int64_t min_flight_windows_ = 0;
  std::vector<double> value_;  // Per bucket: 0 for the underflow, else its value.
  std::vector<Flight> flights_;  // By input.
  std::vector<std::int64_t> counts_;
};

}  // namespace

double WindowScore(const WindowTable& table, std::size_t i,
                   const DetectorConfig& config, int* bin) {
  *bin = config.BinIndex(table.speed_mps[i]);
  return BandPower(table.Psd(i), table.bins, table.bin_width_hz,
                   config.bins[*bin].cutoff_hz, config.signal.sample_rate_hz / 2.0);
}

void ScoreWindows(const WindowTable& table, const DetectorConfig& config,
                  std::vector<double>* scores_m2_s2,
                  std::vector<double>* thresholds_m2_s2) {
  scores_m2_s2->resize(table.size());
  if (thresholds_m2_s2) thresholds_m2_s2->resize(table.size());
  for (std::size_t i = 0; i < table.size(); ++i) {
    int bin = 0;
    (*scores_m2_s2)[i] = WindowScore(table, i, config, &bin);
    if (thresholds_m2_s2) (*thresholds_m2_s2)[i] = config.BinThreshold(bin);
  }
}

namespace {

// LearnCutoffs, with the flights' tail statistics taken from `tails` when
// given (and when `healthy` keeps whole flights), else computed.
Status LearnCutoffsFrom(const WindowTable& table,
                        const std::vector<std::size_t>& healthy,
                        const CalibratorOptions& options, const FlightTails* tails,
                        DetectorConfig* config, CalibrationSummary* summary) {
  const double bw = options.bin_width_mps;
  const double df = table.bin_width_hz;
  const double nyquist_hz = table.sample_rate_hz / 2.0;
  // Healthy windows per speed bin.
  int highest = -1;
  for (std::size_t i : healthy) {
    highest = std::max(highest, SaturatingInt(std::floor(std::max(0.0, table.speed_mps[i]) / bw),
                                              0, 100000));
  }
  const int table_bins = std::min(
      100000, std::max(highest + 1, SaturatingInt(std::ceil(options.table_max_speed_mps / bw - 1e-9),
                                                  0, 100000)));
  std::vector<std::vector<std::size_t>> rows(table_bins);
  for (std::size_t i : healthy) {
    const int b = SaturatingInt(std::floor(std::max(0.0, table.speed_mps[i]) / bw), 0,
                                table_bins - 1);
    rows[b].push_back(i);
  }
  // The detectable rule: one shared cut-off from all healthy windows.
  double shared_cutoff_hz = kNan;
  if (options.cutoff.rule == CutoffRule::kDetectable) {
    std::vector<double> threshold, median;
    int flights = 0;
    const LogGrid grid(options.cutoff_grid);
    std::vector<std::vector<double>> flight_quantile, flight_median;
    const bool envelope = options.cutoff.detectable_envelope;
    if (tails == nullptr ||
        !tails->Statistics(table, healthy, &threshold, &median, &flights,
                           envelope ? nullptr : &flight_quantile,
                           envelope ? nullptr : &flight_median)) {
      TailStatistics(table, healthy, options.fp_rate, options.min_flight_windows,
                     &threshold, &median, &flights, &grid,
                     envelope ? nullptr : &flight_quantile, envelope ? nullptr : &flight_median);
    }
    summary->detectable = ChooseDetectableCutoff(threshold, median, df, nyquist_hz,
                                                 {Disturbance::kWhite}, 0.0,
                                                 flight_quantile, flight_median);
    summary->detectable_flights = flights;
    if (summary->detectable.bin < 0) {
      return Status::Input(
          "no healthy power above any candidate cut-off (0 < f < fs/2) in " +
          std::to_string(healthy.size()) +
          " healthy windows: the velocity is constant or quantised to steps "
          "longer than a window; give a real estimator's log, or a fixed "
          "cut-off (cutoff.fixed_hz)");
    }
    shared_cutoff_hz = summary->detectable.bin * df;
  }
  std::vector<SpeedBin>& bins = config->bins;
  bins.assign(table_bins, SpeedBin{});
  int populated = 0;
  for (int b = 0; b < table_bins; ++b) {
    SpeedBin& bin = bins[b];
    bin.speed_min_mps = b * bw;
    bin.speed_max_mps = (b + 1) * bw;
    bin.healthy_windows = static_cast<std::int64_t>(rows[b].size());
    bin.threshold_m2_s2 = kNan;
    if (bin.healthy_windows >= options.min_bin_windows) {
      bin.cutoff_hz = std::isnan(shared_cutoff_hz)
                          ? std::min(BinCutoffHz(table, rows[b], options.cutoff),
                                     nyquist_hz)
                          : shared_cutoff_hz;
      bin.cutoff_source = BinSource::kMeasured;
      ++populated;
    }
  }
  if (populated == 0) {
    return Status::Input(
        "no speed bin holds " + std::to_string(options.min_bin_windows) +
        " healthy windows (" + std::to_string(healthy.size()) +
        " healthy windows in all); give longer healthy logs or a wider "
        "bin_width_mps");
  }
  // The speed model of the cut-off, fitted to the populated bins.
  config->speed_model = SpeedModel{};
  if (options.speed_model) {
    std::vector<CurvePoint> points;
    for (int b = 0; b < table_bins; ++b) {
      if (bins[b].healthy_windows >= options.min_bin_windows) {
        points.push_back({(b + 0.5) * bw, bins[b].cutoff_hz,
                          static_cast<double>(bins[b].healthy_windows)});
      }
    }
    CurveFitOptions fit;
    fit.huber_scale = 2.0 * df;
    Status status = FitMonotoneCurve(points, fit, &config->speed_model.cutoff_hz,
                                     &config->speed_model.cutoff_rms_hz);
    if (!status.ok()) return status;
    config->speed_model.present = true;
    config->speed_model.fitted_bins = static_cast<int>(points.size());
  }
  // Fallback for sparse bins: the nearest populated bin below, so that the
  // cut-off never decreases into the extrapolated range.
  FillSparseBins(options.cutoff, options.min_bin_windows, nyquist_hz, df,
                 table.bins,
                 options.speed_model ? &config->speed_model.cutoff_hz : nullptr,
                 bw, &bins);
  summary->populated_bins = populated;
  summary->highest_healthy_bin = highest;
  return Status::Ok();
}

}  // namespace

Status LearnCutoffs(const WindowTable& table,
                    const std::vector<std::size_t>& healthy,
                    const CalibratorOptions& options, DetectorConfig* config,
                    CalibrationSummary* summary) {
  return LearnCutoffsFrom(table, healthy, options, nullptr, config, summary);
}

Status LearnThresholds(const WindowTable& table,
                       const std::vector<std::size_t>& healthy,
                       const CalibratorOptions& options, DetectorConfig* config,
                       CalibrationSummary* summary) {
  DetectorConfig& c = *config;
  CalibrationSummary& s = *summary;
  Status status;
  // Scores of the healthy windows (only these: the held-out check calls
  // this once per fold), each with its own bin's cut-off.
  std::vector<double> scores(healthy.size());
  std::vector<int> bin_of(healthy.size());
  for (std::size_t h = 0; h < healthy.size(); ++h) {
    scores[h] = WindowScore(table, healthy[h], c, &bin_of[h]);
  }
  c.threshold_m2_s2 = ExceedanceThreshold(scores, options.fp_rate);

  // Per-bin quantiles (for per-bin thresholds and the threshold model).
  const int table_bins = static_cast<int>(c.bins.size());
  std::vector<std::vector<double>> bin_scores(table_bins);
  for (std::size_t h = 0; h < healthy.size(); ++h) {
    bin_scores[bin_of[h]].push_back(scores[h]);
  }
  std::vector<double> quantile(table_bins, kNan);
  for (int b = 0; b < table_bins; ++b) {
    if (!bin_scores[b].empty()) {
      quantile[b] = ExceedanceThreshold(bin_scores[b], options.fp_rate);
    }
  }
  if (options.speed_model) {
    std::vector<CurvePoint> points;
    for (int b = 0; b < table_bins; ++b) {
      if (c.bins[b].healthy_windows >= options.min_bin_windows &&
          quantile[b] > 0.0) {
        points.push_back({(b + 0.5) * options.bin_width_mps,
                          std::log10(quantile[b]),
                          static_cast<double>(c.bins[b].healthy_windows)});
      }
    }
    if (!points.empty()) {
      CurveFitOptions fit;
      fit.huber_scale = 0.3;  // decades
      status = FitMonotoneCurve(points, fit, &c.speed_model.log10_threshold,
                                &c.speed_model.log10_threshold_rms);
      if (!status.ok()) return status;
    } else {
      c.speed_model.log10_threshold.offset =
          c.threshold_m2_s2 > 0.0 ? std::log10(c.threshold_m2_s2) : -12.0;
      c.speed_model.log10_threshold.width_mps = options.bin_width_mps;
    }
  }
  if (options.per_bin_threshold) {
    std::vector<double> t(table_bins);
    for (int b = 0; b < table_bins; ++b) {
      if (c.bins[b].healthy_windows >= options.min_threshold_windows &&
          quantile[b] > 0.0) {
        t[b] = quantile[b];
      } else if (options.speed_model && c.bins[b].extrapolated) {
        // The threshold model only where the cut-off is extrapolated too: a
        // measured cut-off that is not monotone in speed makes the bins'
        // thresholds non-monotone, which the monotone model cannot follow.
        t[b] = std::pow(10.0, c.speed_model.log10_threshold.Evaluate(
                                  (b + 0.5) * options.bin_width_mps));
      } else {
        t[b] = c.threshold_m2_s2;
      }
      if (!(t[b] > 0.0)) t[b] = c.threshold_m2_s2;
    }
    // One common factor so that exactly round(fp n) healthy windows exceed.
    std::vector<double> ratio(healthy.size());
    for (std::size_t h = 0; h < healthy.size(); ++h) {
      ratio[h] = ScoreRatio(scores[h], t[bin_of[h]]);
    }
    double scale = ExceedanceThreshold(ratio, options.fp_rate);
    if (!(scale > 0.0) || !std::isfinite(scale)) scale = 1.0;
    s.per_bin_scale = scale;
    for (int b = 0; b < table_bins; ++b) {
      c.bins[b].threshold_m2_s2 = std::min(t[b] * scale, 1e12);
    }
  }
  // Flights pooling: one common factor from the flights' own quantiles.
  c.threshold_pooling = ThresholdPooling::kWindows;
  c.pooling_flights = 0;
  c.flight_spread_log = 0.0;
  c.flight_factor = 1.0;
  s.flights_pooled = false;
  s.flights_note.clear();
  if (options.threshold_pooling != ThresholdPooling::kWindows) {
    std::vector<double> ratio(healthy.size());
    std::vector<int> flight(healthy.size());
    for (std::size_t h = 0; h < healthy.size(); ++h) {
      ratio[h] = ScoreRatio(scores[h], c.BinThreshold(bin_of[h]));
      flight[h] = table.input[healthy[h]];
    }
    // The pooling factor from every flight's windows on cutoff_grid, spread
    // over their buckets, as the statistics take them: the scores over the
    // pooled threshold (so the pooled threshold times F is the statistics'
    // exactly), or with per-bin thresholds the ratios themselves.
    const LogGrid grid(options.cutoff_grid);
    const int inputs = table.input.empty()
                           ? 0
                           : *std::max_element(table.input.begin(), table.input.end()) + 1;
    std::vector<std::vector<std::int64_t>> counts(inputs);
    for (std::size_t h = 0; h < healthy.size(); ++h) {
      std::vector<std::int64_t>& cell = counts[flight[h]];
      if (cell.empty()) cell.assign(grid.buckets(), 0);
      ++cell[grid.BucketOf(options.per_bin_threshold ? ratio[h] : scores[h])];
    }
    std::vector<double> spread_ratio;
    std::vector<int> spread_flight;
    for (int j = 0; j < inputs; ++j) {
      if (counts[j].empty()) continue;
      AppendSpreadRatios(grid, counts[j].data(),
                         options.per_bin_threshold ? 1.0 : c.threshold_m2_s2, j,
                         &spread_ratio, &spread_flight);
    }
    double factor = 1.0, spread = 0.0;
    std::int64_t flights = 0;
    const bool pooled = FlightPoolingFactor(spread_ratio, spread_flight, options.fp_rate,
                                            options.min_flight_windows, &factor, &flights,
                                            &spread);
    if (pooled && options.threshold_pooling == ThresholdPooling::kNextFlight) {
      factor = std::max(factor, FlightEnvelope(ratio, flight, options.fp_rate,
                                               options.min_flight_windows));
    }
    if (pooled) {
      c.threshold_pooling = options.threshold_pooling;
      c.pooling_flights = flights;
      c.flight_spread_log = spread;
      c.flight_factor = factor;
      c.threshold_m2_s2 = std::min(c.threshold_m2_s2 * factor, 1e12);
      if (options.per_bin_threshold) {
        for (SpeedBin& bin : c.bins) {
          bin.threshold_m2_s2 = std::min(bin.threshold_m2_s2 * factor, 1e12);
        }
      }
      s.flights_pooled = true;
    } else {
      s.flights_note = "fewer than two inputs with " +
                       std::to_string(options.min_flight_windows) +
                       " healthy windows: the quantile of the windows (the "
                       "paper's rule) instead of a threshold for the next "
                       "flight";
    }
  }
  if (options.scale_beyond_calibrated_speeds) ScaleThresholdsBeyondCalibratedSpeeds(&c);
  // What the config flags on its own healthy data.
  s.flagged_healthy_windows = 0;
  for (std::size_t h = 0; h < healthy.size(); ++h) {
    if (scores[h] > c.BinThreshold(bin_of[h])) ++s.flagged_healthy_windows;
  }
  s.calibration_flagged_fraction =
      static_cast<double>(s.flagged_healthy_windows) / healthy.size();
  return Status::Ok();
}

namespace {

// The held-out check (see calibrator.h): fills every input's
// held_out_flagged_fraction in `provenance` and the summary's mean.
Status HeldOutCheck(const WindowTable& table,
                    const std::vector<std::size_t>& healthy,
                    const CalibratorOptions& options, const FlightTails* tails,
                    const DetectorConfig& config, Provenance* provenance,
                    CalibrationSummary* summary) {
  const int inputs = static_cast<int>(provenance->inputs.size());
  const int folds = std::min(inputs, kHeldOutFolds);
  std::vector<std::int64_t> flagged(inputs, 0), own(inputs, 0);
  std::vector<bool> measured(inputs, false);
  for (int fold = 0; fold < folds; ++fold) {
    std::vector<std::size_t> rest;
    for (std::size_t i : healthy) {
      if (table.input[i] % folds != fold) rest.push_back(i);
    }
    if (rest.empty()) continue;
    DetectorConfig held = config;
    held.provenance = Provenance{};
    CalibrationSummary unused;
    Status status = LearnCutoffsFrom(table, rest, options, tails, &held, &unused);
    if (!status.ok()) continue;  // The rest cannot be calibrated alone.
    status = LearnThresholds(table, rest, options, &held, &unused);
    if (!status.ok()) return status;
    for (std::size_t i : healthy) {
      const int j = table.input[i];
      if (j % folds != fold) continue;
      int bin = 0;
      const double score = WindowScore(table, i, held, &bin);
      flagged[j] += score > held.BinThreshold(bin);
      ++own[j];
      measured[j] = true;
    }
  }
  std::vector<double> fractions;
  for (int j = 0; j < inputs; ++j) {
    if (!measured[j]) continue;
    const double fraction = static_cast<double>(flagged[j]) / own[j];
    provenance->inputs[j].held_out_flagged_fraction = fraction;
    fractions.push_back(fraction);
  }
  const int count = static_cast<int>(fractions.size());
  summary->held_out_inputs = count;
  summary->held_out_folds = folds;
  if (count > 0) {
    double sum = 0.0, squares = 0.0, largest = 0.0;
    for (double f : fractions) {
      sum += f;
      largest = std::max(largest, f);
    }
    const double mean = sum / count;
    for (double f : fractions) squares += (f - mean) * (f - mean);
    summary->held_out_mean_fraction = mean;
    summary->held_out_max_fraction = largest;
    // The spread of the rate a new flight sees (sample sd, 0 for one input).
    summary->held_out_sd_fraction =
        count > 1 ? std::sqrt(squares / (count - 1)) : 0.0;
  }
  return Status::Ok();
}

}  // namespace

bool FlightPoolingFactor(const std::vector<double>& ratios,
                         const std::vector<int>& flight, double fp_rate,
                         std::int64_t min_flight_windows, double* factor,
                         std::int64_t* flights, double* spread_log) {
  // Log ratios by flight (a ratio of 0 is floored far below any quantile).
  constexpr double kLogFloor = -690.0;  // About log(1e-300).
  std::vector<int> ids(flight);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  std::vector<std::vector<double>> logs(ids.size());
  for (std::size_t i = 0; i < ratios.size(); ++i) {
    const std::size_t g = static_cast<std::size_t>(
        std::lower_bound(ids.begin(), ids.end(), flight[i]) - ids.begin());
    logs[g].push_back(std::max(std::log(ratios[i]), kLogFloor));
  }
  const double p = fp_rate;
  const double h = std::min(0.005, p / 2.0);
  std::vector<double> effect, noise;
  std::vector<double> z, weight;
  for (const std::vector<double>& x : logs) {
    if (static_cast<std::int64_t>(x.size()) < min_flight_windows) continue;
    const double l = ExceedanceThreshold(x, p);
    // A flight whose quantile is 0 (a constant log) shows no floor at all:
    // it would make the spread, and the threshold, unbounded.
    if (!std::isfinite(l) || l <= kLogFloor + 1.0) continue;
    const double slope =
        (ExceedanceThreshold(x, p - h) - ExceedanceThreshold(x, p + h)) /
        (2.0 * h);
    effect.push_back(l);
    noise.push_back(p * (1.0 - p) / x.size() * slope * slope);
    for (double v : x) {
      z.push_back(v - l);
      weight.push_back(1.0 / x.size());
    }
  }
  const std::size_t J = effect.size();
  if (J < 2) return false;
  double mu = 0.0, v = 0.0;
  for (std::size_t j = 0; j < J; ++j) {
    mu += effect[j] / J;
    v += noise[j] / J;
  }
  double s2 = 0.0;
  for (double l : effect) s2 += (l - mu) * (l - mu) / (J - 1);
  const double tau = std::sqrt(std::max(0.0, s2 - v) * (1.0 + 1.0 / J));
  // z sorted, with the weight of every z at or above each index.
  std::vector<std::size_t> order(z.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return z[a] < z[b]; });
  std::vector<double> zs(z.size()), above(z.size() + 1, 0.0);
  for (std::size_t i = 0; i < order.size(); ++i) zs[i] = z[order[i]];
  for (std::size_t i = order.size(); i-- > 0;) {
    above[i] = above[i + 1] + weight[order[i]] / J;
  }
  // The new flight's effect on a grid of normal points, weights summing to 1.
  constexpr int kGrid = 241;
  std::vector<double> node(kGrid), mass(kGrid);
  double total = 0.0;
  for (int g = 0; g < kGrid; ++g) {
    node[g] = -6.0 + 12.0 * g / (kGrid - 1);
    mass[g] = std::exp(-0.5 * node[g] * node[g]);
    total += mass[g];
  }
  // Expected exceedance of a new flight at log-threshold lx: non-increasing.
  auto exceedance = [&](double lx) {
    double e = 0.0;
    for (int g = 0; g < kGrid; ++g) {
      const double cut = lx - mu - tau * node[g];
      const std::size_t k = static_cast<std::size_t>(
          std::upper_bound(zs.begin(), zs.end(), cut) - zs.begin());
      e += mass[g] / total * above[k];
    }
    return e;
  };
  double lo = mu + zs.front() - 6.0 * tau - 1.0;
  double hi = mu + zs.back() + 6.0 * tau + 1.0;
  for (int it = 0; it < 200 && hi - lo > 1e-12; ++it) {
    const double mid = 0.5 * (lo + hi);
    (exceedance(mid) > p ? lo : hi) = mid;
  }
  *factor = std::exp(hi);
  *flights = static_cast<std::int64_t>(J);
  *spread_log = tau;
  return true;
}

bool NextFlightFactor(const std::vector<double>& ratios,
                      const std::vector<int>& flight, double fp_rate,
                      std::int64_t min_flight_windows, double* factor,
                      std::int64_t* flights, double* spread_log) {
  double pooled = 1.0, spread = 0.0;
  std::int64_t used = 0;
  if (!FlightPoolingFactor(ratios, flight, fp_rate, min_flight_windows,
                           &pooled, &used, &spread)) {
    return false;
  }
  *factor = std::max(pooled, FlightEnvelope(ratios, flight, fp_rate, min_flight_windows));
  *flights = used;
  *spread_log = spread;
  return true;
}

double FlightEnvelope(const std::vector<double>& ratios, const std::vector<int>& flight,
                      double fp_rate, std::int64_t min_flight_windows) {
  std::vector<std::pair<int, double>> by_flight(ratios.size());
  for (std::size_t i = 0; i < ratios.size(); ++i) by_flight[i] = {flight[i], ratios[i]};
  std::sort(by_flight.begin(), by_flight.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  double envelope = 0.0;
  std::vector<double> own;
  for (std::size_t i = 0; i < by_flight.size();) {
    own.clear();
    std::size_t j = i;
    for (; j < by_flight.size() && by_flight[j].first == by_flight[i].first; ++j) {
      own.push_back(by_flight[j].second);
    }
    if (static_cast<std::int64_t>(own.size()) >= min_flight_windows) {
      const double q = ExceedanceThreshold(own, fp_rate);
      if (std::isfinite(q)) envelope = std::max(envelope, q);
    }
    i = j;
  }
  return envelope;
}

Status Calibrate(const std::vector<CalibrationInput>& inputs,
                 const CalibratorOptions& options, DetectorConfig* config,
                 CalibrationSummary* summary) {
  Status status = options.Validate();
  if (!status.ok()) return status;
  if (inputs.empty()) return Status::Invalid("no calibration input");
  for (const CalibrationInput& in : inputs) {
    if (in.stream == nullptr) return Status::Invalid("a calibration input is null");
  }
  // One sample rate for all inputs.
  const double rate_hz = options.signal.sample_rate_hz > 0.0
                             ? options.signal.sample_rate_hz
                             : StreamRateHz(*inputs.front().stream);
  if (!(rate_hz > 0.0)) {
    return Status::Input(inputs.front().path +
                         ": cannot tell the sample rate (fewer than two "
                         "samples); set sample_rate_hz");
  }
  for (const CalibrationInput& in : inputs) {
    const double r = StreamRateHz(*in.stream);
    if (!(std::fabs(r - rate_hz) <= kSampleRateTolerance * rate_hz)) {
      return Status::Input(in.path + ": sample rate " + FormatNumber(r) +
                           " Hz differs from the calibration rate " +
                           FormatNumber(rate_hz) +
                           " Hz by more than 1 %; calibrate each rate apart");
    }
  }
  AnalyzerOptions analyzer;
  analyzer.signal = options.signal;
  analyzer.signal.sample_rate_hz = rate_hz;
  status = analyzer.Validate();
  if (!status.ok()) return Status::Invalid(status.message());
  if (options.cutoff.rule == CutoffRule::kFixed &&
      options.cutoff.fixed_hz > rate_hz / 2.0) {
    return Status::Invalid("cutoff.fixed_hz " +
                           FormatNumber(options.cutoff.fixed_hz) +
                           " is above fs/2 = " + FormatNumber(rate_hz / 2.0) +
                           " Hz");
  }

  // All windows of all inputs, labelled, in a table reserved for as many
  // windows as AnalyzeStream can give (it reserves the same per stream).
  WindowTable table;
  std::size_t expected_windows = 0;
  for (const CalibrationInput& in : inputs) {
    expected_windows += in.stream->size() / analyzer.HopSamples() + 1;
  }
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    status = AppendWindows(*inputs[i].stream, analyzer, options.labels,
                           static_cast<int>(i), &table, expected_windows);
    if (!status.ok()) return status;
  }
  DetectorConfig c;
  c.estimator = options.estimator;
  c.signal = analyzer.signal.Resolved();
  c.bin_width_mps = options.bin_width_mps;
  c.cutoff = options.cutoff;
  c.fp_rate = options.fp_rate;
  c.min_bin_windows = options.min_bin_windows;
  c.min_threshold_windows = options.min_threshold_windows;
  c.fallback = options.speed_model ? FallbackMethod::kSpeedModel
                                   : FallbackMethod::kNearestBelow;
  c.threshold_rule = options.per_bin_threshold ? ThresholdRule::kPerBin
                                               : ThresholdRule::kPooled;
  CalibrationSummary s;
  Provenance& p = c.provenance;
  p.tool_version = options.tool_version;
  p.created_utc = options.created_utc;
  p.inputs.resize(inputs.size());
  std::vector<std::size_t> healthy;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    p.inputs[i].path = inputs[i].path;
    p.inputs[i].sha256 = inputs[i].sha256;
    p.inputs[i].samples = static_cast<std::int64_t>(inputs[i].stream->size());
  }
  for (std::size_t w = 0; w < table.size(); ++w) {
    InputProvenance& in = p.inputs[table.input[w]];
    ++in.windows;
    if (table.label[w] == kLabelFaulty) {
      ++in.excluded_faulty_windows;
    } else {
      ++in.healthy_windows;
      healthy.push_back(w);
    }
  }
  s.windows = static_cast<std::int64_t>(table.size());
  s.healthy_windows = static_cast<std::int64_t>(healthy.size());
  s.excluded_faulty_windows = s.windows - s.healthy_windows;
  if (healthy.empty()) {
    return Status::Input("the inputs hold no healthy window (" +
                         std::to_string(s.windows) +
                         " windows, all labelled faulty or too short a log)");
  }

  // Every flight's tail statistics once, for the calibration and the folds.
  std::unique_ptr<FlightTails> tails;
  if (options.reuse_flight_statistics && options.cutoff.rule == CutoffRule::kDetectable) {
    tails = std::make_unique<FlightTails>(table, healthy, options);
  }

  // Cut-offs per bin, with the fallback.
  status = LearnCutoffsFrom(table, healthy, options, tails.get(), &c, &s);
  if (!status.ok()) return status;

  status = LearnThresholds(table, healthy, options, &c, &s);
  if (!status.ok()) return status;
  if (options.held_out_check && inputs.size() >= 2) {
    status = HeldOutCheck(table, healthy, options, tails.get(), c, &p, &s);
    if (!status.ok()) return status;
  }
  p.windows = s.windows;
  p.healthy_windows = s.healthy_windows;
  p.excluded_faulty_windows = s.excluded_faulty_windows;
  p.calibration_flagged_fraction = s.calibration_flagged_fraction;
  status = c.Validate();
  if (!status.ok()) return status;
  *config = std::move(c);
  *summary = s;
  return Status::Ok();
}

}  // namespace lostplot::calib
