#include "lostplot/calib/calibration_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "lostplot/base/number_format.h"

namespace lostplot::calib {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// Appends " BUCKET:COUNT" for every non-empty bucket of `cell`, whose
// `buckets` counts are those of buckets first, first + 1, ...
void AppendSparseCounts(const std::uint32_t* cell, int buckets, std::string* out,
                        int first = 0) {
  for (int q = 0; q < buckets; ++q) {
    if (cell[q] == 0) continue;
    *out += ' ';
    AppendInt(first + q, out);
    *out += ':';
    AppendInt(cell[q], out);
  }
}

// Reads the "bucket:count" pairs left in `fields` into `cell` (of `buckets`
// counts) and adds the counts to `sum`. False, with the pair in `bad_pair`,
// for a pair that is not two whole numbers, a bucket outside [0, buckets)
// or a count beyond 32 bits.
bool ReadSparseCounts(std::istringstream* fields, int buckets, std::uint32_t* cell,
                      std::int64_t* sum, std::string* bad_pair) {
  std::string pair;
  while (*fields >> pair) {
    const auto colon = pair.find(':');
    double q = -1, count = -1;
    if (colon == std::string::npos || !ParseNumber(pair.substr(0, colon), &q) ||
        !ParseNumber(pair.substr(colon + 1), &count) || q != std::floor(q) || q < 0 ||
        q >= buckets || count != std::floor(count) || count < 0 || count > 4294967295.0) {
      *bad_pair = pair;
      return false;
    }
    cell[static_cast<int>(q)] = static_cast<std::uint32_t>(count);
    *sum += static_cast<std::int64_t>(count);
  }
  return true;
}

}  // namespace

Status StatsGeometry::Validate() const {
  // The window geometry as the analyzer checks it, with L written out.
  const Status signal_status = signal.Validate();
  if (!signal_status.ok()) {
    return Status::Invalid("stats: " + signal_status.message());
  }
  if (signal.segment_length == 0) {
    return Status::Invalid("stats: segment_length must be the Welch L, got 0");
  }
  if (psd_bins < 1 || psd_bins > 10000000 || !(psd_bin_width_hz > 0.0)) {
    return Status::Invalid("stats: psd_bins must be in [1, 1e7] and the bin width positive");
  }
  if (!(bin_width_mps > 0.0 && bin_width_mps <= 100.0)) {
    return Status::Invalid("stats: bin_width_mps must be in (0, 100]");
  }
  if (speed_bins < 1 || speed_bins > 100000) {
    return Status::Invalid("stats: speed_bins must be in [1, 100000]");
  }
  if (!(histogram_min_m2_s2 > 0.0 && histogram_max_m2_s2 > histogram_min_m2_s2 &&
        histogram_max_m2_s2 <= 1e12)) {
    return Status::Invalid("stats: the histogram needs 0 < min < max <= 1e12 (m/s)^2");
  }
  if (bins_per_decade < 1 || bins_per_decade > 10000) {
    return Status::Invalid("stats: bins_per_decade must be in [1, 10000]");
  }
  const double bytes = static_cast<double>(speed_bins) * psd_bins * Buckets() * 4.0;
  if (bytes > 4e9) {
    return Status::Invalid("stats: the histograms would take " + FormatNumber(bytes / 1e6) +
                           " MB; use fewer speed bins or buckets per decade");
  }
  return Status::Ok();
}

StatsGeometry StatsGeometry::For(const AnalyzerOptions& analyzer,
                                 double bin_width_mps, int speed_bins) {
  StatsGeometry g;
  g.signal = analyzer.signal;
  g.signal.segment_length = analyzer.SegmentLength();
  g.psd_bins = g.signal.segment_length / 2 + 1;
  g.psd_bin_width_hz = g.signal.sample_rate_hz / g.signal.segment_length;
  g.bin_width_mps = bin_width_mps;
  g.speed_bins = speed_bins;
  return g;
}

int StatsGeometry::Buckets() const { return LogGrid(Grid()).buckets(); }

double StatsGeometry::RelativeErrorBound() const {
  return std::pow(10.0, 0.5 / bins_per_decade) - 1.0;
}

std::size_t StatsGeometry::CountBytes() const {
  return static_cast<std::size_t>(speed_bins) * psd_bins * Buckets() * sizeof(std::uint32_t);
}

bool StatsGeometry::operator==(const StatsGeometry& o) const {
  return signal == o.signal && psd_bins == o.psd_bins &&
         psd_bin_width_hz == o.psd_bin_width_hz && bin_width_mps == o.bin_width_mps &&
         speed_bins == o.speed_bins && histogram_min_m2_s2 == o.histogram_min_m2_s2 &&
         histogram_max_m2_s2 == o.histogram_max_m2_s2 &&
         bins_per_decade == o.bins_per_decade;
}

CalibrationStats::CalibrationStats(const StatsGeometry& geometry)
    : geometry_(geometry),
      grid_(geometry.Grid()),
      buckets_(grid_.buckets()),
      counts_(geometry.CountBytes() / sizeof(std::uint32_t), 0u),
      bin_windows_(geometry.speed_bins, 0) {}

Status CalibrationStats::Create(const StatsGeometry& geometry,
                                std::unique_ptr<CalibrationStats>* stats) {
  const Status status = geometry.Validate();
  if (!status.ok()) return status;
  stats->reset(new CalibrationStats(geometry));
  return Status::Ok();
}

int CalibrationStats::BucketOf(double value) const noexcept { return grid_.BucketOf(value); }

double CalibrationStats::BucketValue(int bucket) const { return grid_.BucketValue(bucket); }

void CalibrationStats::AddWindow(double speed_mps, const double* psd,
                                 int bins) noexcept {
  if (bins != geometry_.psd_bins || psd == nullptr || !std::isfinite(speed_mps)) {
    ++rejected_windows_;
    return;
  }
  for (int k = 0; k < bins; ++k) {
    if (!std::isfinite(psd[k])) {
      ++rejected_windows_;
      return;
    }
  }
  const double b = std::floor(std::max(0.0, speed_mps) / geometry_.bin_width_mps);
  if (!(b < geometry_.speed_bins)) {
    ++out_of_range_windows_;
    return;
  }
  const int bin = static_cast<int>(b);
  // T(f_k) = sum_{j >= k} S[j] df, summed from the top as the calibrator does.
  const double df = geometry_.psd_bin_width_hz;
  std::uint32_t* flight = in_flight_ ? open_counts_.data() : nullptr;
  double tail = 0.0;
  for (int k = bins - 1; k >= 0; --k) {
    tail += psd[k] * df;
    const int bucket = BucketOf(tail);
    ++Cell(bin, k)[bucket];
    if (flight) ++flight[static_cast<std::size_t>(k) * buckets_ + bucket];
  }
  if (flight) ++flight_windows_.back();
  ++bin_windows_[bin];
  ++windows_;
}

void CalibrationStats::BeginFlight() {
  if (in_flight_) CloseFlight();
  if (open_counts_.empty()) {
    open_counts_.assign(static_cast<std::size_t>(geometry_.psd_bins) * buckets_, 0u);
  }
  flight_windows_.push_back(0);
  in_flight_ = true;
}

CalibrationStats::FlightCounts CalibrationStats::Compact(const std::uint32_t* dense) const {
  FlightCounts f;
  f.first.resize(geometry_.psd_bins);
  f.offset.assign(1, 0u);
  f.offset.reserve(geometry_.psd_bins + 1);
  for (int k = 0; k < geometry_.psd_bins; ++k) {
    const std::uint32_t* cell = dense + static_cast<std::size_t>(k) * buckets_;
    int lo = 0, hi = buckets_;
    while (lo < hi && cell[lo] == 0) ++lo;
    while (hi > lo && cell[hi - 1] == 0) --hi;
    f.first[k] = lo;
    f.counts.insert(f.counts.end(), cell + lo, cell + hi);
    f.offset.push_back(static_cast<std::uint32_t>(f.counts.size()));
  }
  f.counts.shrink_to_fit();
  return f;
}

void CalibrationStats::CloseFlight() {
  flight_counts_.push_back(Compact(open_counts_.data()));
  std::fill(open_counts_.begin(), open_counts_.end(), 0u);
  in_flight_ = false;
}

std::size_t CalibrationStats::FlightCountBytes() const {
  std::size_t bytes = open_counts_.size() * sizeof(std::uint32_t);
  for (const FlightCounts& f : flight_counts_) {
    bytes += f.first.size() * sizeof(int) + (f.offset.size() + f.counts.size()) * sizeof(std::uint32_t);
  }
  return bytes;
}

void CalibrationStats::FlightCell(int j, int k, std::int64_t* out) const {
  std::fill(out, out + buckets_, 0);
  if (j >= static_cast<int>(flight_counts_.size())) {
    const std::uint32_t* cell = open_counts_.data() + static_cast<std::size_t>(k) * buckets_;
    std::copy(cell, cell + buckets_, out);
    return;
  }
  const FlightCounts& f = flight_counts_[j];
  std::copy(f.counts.begin() + f.offset[k], f.counts.begin() + f.offset[k + 1], out + f.first[k]);
}

Status CalibrationStats::Merge(const CalibrationStats& other) {
  if (!(geometry_ == other.geometry_)) {
    return Status::Invalid(
        "stats: cannot merge statistics of different geometry (sample rate, "
        "window, hop, segment length, speed bins or histogram differ)");
  }
  LOSTPLOT_RETURN_IF_ERROR(MergeImu(other));
  for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
  for (std::size_t b = 0; b < bin_windows_.size(); ++b) bin_windows_[b] += other.bin_windows_[b];
  windows_ += other.windows_;
  excluded_faulty_windows_ += other.excluded_faulty_windows_;
  out_of_range_windows_ += other.out_of_range_windows_;
  rejected_windows_ += other.rejected_windows_;
  flight_time_s_ += other.flight_time_s_;
  inputs_.insert(inputs_.end(), other.inputs_.begin(), other.inputs_.end());
  if (in_flight_) CloseFlight();
  flight_counts_.insert(flight_counts_.end(), other.flight_counts_.begin(),
                        other.flight_counts_.end());
  if (other.in_flight_) flight_counts_.push_back(other.Compact(other.open_counts_.data()));
  flight_windows_.insert(flight_windows_.end(), other.flight_windows_.begin(),
                         other.flight_windows_.end());
  return Status::Ok();
}

Status CalibrationStats::MergeImu(const CalibrationStats& other) {
  if (!other.imu_) return Status::Ok();
  if (!imu_) {
    std::unique_ptr<ImuStats> copy;
    LOSTPLOT_RETURN_IF_ERROR(ImuStats::Create(other.imu_->geometry(), &copy));
    LOSTPLOT_RETURN_IF_ERROR(copy->Merge(*other.imu_));
    imu_ = std::move(copy);
    return Status::Ok();
  }
  return imu_->Merge(*other.imu_);
}

void CalibrationStats::Clear() noexcept {
  std::fill(counts_.begin(), counts_.end(), 0u);
  std::fill(bin_windows_.begin(), bin_windows_.end(), 0);
  windows_ = excluded_faulty_windows_ = out_of_range_windows_ = rejected_windows_ = 0;
  flight_time_s_ = 0.0;
  inputs_.clear();
  flight_counts_.clear();
  std::fill(open_counts_.begin(), open_counts_.end(), 0u);
  flight_windows_.clear();
  in_flight_ = false;
  if (imu_) imu_->Clear();
}

double CalibrationStats::OrderStatistic(int bin, int k, std::int64_t rank,
                                        bool* out_of_range) const {
  return CountsOrderStatistic(Cell(bin, k), rank, out_of_range);
}

double CalibrationStats::HistogramOrderStatistic(const std::int64_t* counts,
                                                 std::int64_t rank,
                                                 bool* out_of_range) const {
  return CountsOrderStatistic(counts, rank, out_of_range);
}

template <typename Count>
double CalibrationStats::CountsOrderStatistic(const Count* counts,
                                              std::int64_t rank,
                                              bool* out_of_range) const {
  std::int64_t below = 0;
  for (int q = 0; q < buckets_; ++q) {
    below += counts[q];
    if (below > rank) {
      if (q == 0 || q == buckets_ - 1) *out_of_range = true;
      return q == 0 ? 0.0 : BucketValue(q);
    }
  }
  *out_of_range = true;
  return kNan;
}

double CalibrationStats::Median(int bin, int k, bool* out_of_range) const {
  const std::int64_t n = bin_windows_[bin];
  const double upper = OrderStatistic(bin, k, n / 2, out_of_range);
  if (n % 2 == 1) return upper;
  return 0.5 * (OrderStatistic(bin, k, n / 2 - 1, out_of_range) + upper);
}

Status CalibrationStats::ToConfig(const CalibratorOptions& options,
                                  DetectorConfig* config,
                                  StatsConfigSummary* summary) const {
  Status status = options.Validate();
  if (!status.ok()) return status;
  if (options.per_bin_threshold || options.speed_model) {
    return Status::Unavailable(
        "self-calibration from statistics supports the pooled threshold and "
        "the nearest-below fallback only (per-bin thresholds and the speed "
        "model need the windows themselves)");
  }
  if (options.bin_width_mps != geometry_.bin_width_mps) {
    return Status::Invalid("stats: speed bin width " + FormatNumber(geometry_.bin_width_mps) +
                           " m/s differs from the requested " +
                           FormatNumber(options.bin_width_mps));
  }
  const StatsGeometry& g = geometry_;
  const double nyquist_hz = g.signal.sample_rate_hz / 2.0;
  const double df = g.psd_bin_width_hz;
  if (options.cutoff.rule == CutoffRule::kFixed && options.cutoff.fixed_hz > nyquist_hz) {
    return Status::Invalid("cutoff.fixed_hz " + FormatNumber(options.cutoff.fixed_hz) +
                           " is above fs/2 = " + FormatNumber(nyquist_hz) + " Hz");
  }
  if (windows_ == 0) {
    return Status::Input("the statistics hold no healthy window");
  }
  StatsConfigSummary s;
  s.windows = windows_;
  s.relative_error_bound = g.RelativeErrorBound();
  s.threshold_error_bound = s.relative_error_bound;

  DetectorConfig c;
  c.estimator = options.estimator;
  c.signal = g.signal;
  c.bin_width_mps = g.bin_width_mps;
  c.cutoff = options.cutoff;
  c.fp_rate = options.fp_rate;
  c.min_bin_windows = options.min_bin_windows;
  c.min_threshold_windows = options.min_threshold_windows;
  c.fallback = FallbackMethod::kNearestBelow;
  c.threshold_rule = ThresholdRule::kPooled;

  // The table: as LearnCutoffs in calibrator.cc, it reaches past the fastest
  // healthy window up to table_max_speed_mps.
  int highest = -1;
  for (int b = 0; b < g.speed_bins; ++b) {
    if (bin_windows_[b] > 0) highest = b;
  }
  const int table_bins = std::min(
      100000, std::max(highest + 1,
                       SaturatingInt(std::ceil(options.table_max_speed_mps / g.bin_width_mps - 1e-9),
                                     0, 100000)));
  c.bins.assign(table_bins, SpeedBin{});

  // Measured cut-offs: the calibrator's own rule (BinCutoffHz) applied to
  // one representative window whose tail powers are the bins' estimated
  // median tail powers (the median of one window is that window), so that
  // the rule is shared rather than copied.
  WindowTable median_window;
  median_window.sample_rate_hz = g.signal.sample_rate_hz;
  median_window.bins = g.psd_bins;
  median_window.bin_width_hz = df;
  median_window.t_end_s = {0.0};
  median_window.speed_mps = {0.0};
  median_window.total_power_m2_s2 = {0.0};
  median_window.label = {0};
  median_window.input = {0};
  median_window.psd.assign(g.psd_bins, 0.0);
  const std::vector<std::size_t> one_row = {0};
  std::vector<double> median_tail(g.psd_bins + 1, 0.0);
  // The detectable rule: one cut-off from the median over all windows and
  // the envelope of the flights' own quantiles (TailStatistics' estimate).
  double shared_cutoff_hz = kNan;
  std::vector<int> flights_used;
  for (int j = 0; j < flights(); ++j) {
    if (flight_windows_[j] >= options.min_flight_windows) flights_used.push_back(j);
  }
  if (flights_used.size() < 2) flights_used.clear();
  if (options.cutoff.rule == CutoffRule::kDetectable) {
    std::vector<double> threshold(g.psd_bins, 0.0), median(g.psd_bins, 0.0);
    // Per used flight: its own quantile and median (the per-flight rule).
    const bool per_flight = !options.cutoff.detectable_envelope && !flights_used.empty();
    std::vector<std::vector<double>> flight_quantile(
        per_flight ? flights_used.size() : 0, std::vector<double>(g.psd_bins, 0.0));
    std::vector<std::vector<double>> flight_median = flight_quantile;
    std::vector<std::int64_t> all(buckets_);
    for (int k = 0; k < g.psd_bins; ++k) {
      std::fill(all.begin(), all.end(), 0);
      for (int b = 0; b < g.speed_bins; ++b) {
        if (bin_windows_[b] == 0) continue;
        const std::uint32_t* cell = Cell(b, k);
        for (int q = 0; q < buckets_; ++q) all[q] += cell[q];
      }
      bool outside = false;
      const std::int64_t n = windows_;
      median[k] = HistogramOrderStatistic(all.data(), n / 2, &outside);
      if (n % 2 == 0) {
        median[k] = 0.5 * (median[k] + HistogramOrderStatistic(all.data(), n / 2 - 1, &outside));
      }
      if (flights_used.empty()) {
        threshold[k] = HistogramOrderStatistic(all.data(), ExceedanceIndex(n, options.fp_rate), &outside);
      } else {
        std::vector<std::int64_t> own(buckets_);
        for (std::size_t u = 0; u < flights_used.size(); ++u) {
          const int j = flights_used[u];
          FlightCell(j, k, own.data());
          const double quantile = HistogramOrderStatistic(
              own.data(), ExceedanceIndex(flight_windows_[j], options.fp_rate), &outside);
          threshold[k] = std::max(threshold[k], quantile);
          if (!per_flight) continue;
          const std::int64_t nj = flight_windows_[j];
          double own_median = HistogramOrderStatistic(own.data(), nj / 2, &outside);
          if (nj % 2 == 0) {
            own_median = 0.5 * (own_median + HistogramOrderStatistic(own.data(), nj / 2 - 1, &outside));
          }
          flight_quantile[u][k] = quantile;
          flight_median[u][k] = own_median;
        }
      }
    }
    s.detectable = ChooseDetectableCutoff(threshold, median, df, nyquist_hz,
                                          {Disturbance::kWhite}, s.relative_error_bound,
                                          flight_quantile, flight_median);
    s.flights = static_cast<int>(flights_used.size());
    if (s.detectable.bin < 0) {
      return Status::Input("no healthy power above any candidate cut-off (0 < f < fs/2) in " +
                           std::to_string(windows_) + " healthy windows");
    }
    shared_cutoff_hz = s.detectable.bin * df;
    // The calibrator reads T and m at options.cutoff_grid: on this grid it
    // reads exactly these values and chooses this cut-off. On another grid
    // the choice is marginal when another candidate could win once every
    // estimate of T and m is off by the bound; then every populated bin's
    // cut-off is marginal.
    s.marginal_cutoff_bins = g.Grid() == options.cutoff_grid || !s.detectable.marginal ? 0 : -1;
  }
  int populated = 0;
  for (int b = 0; b < table_bins; ++b) {
    SpeedBin& bin = c.bins[b];
    bin.speed_min_mps = b * g.bin_width_mps;
    bin.speed_max_mps = (b + 1) * g.bin_width_mps;
    bin.healthy_windows = b < g.speed_bins ? bin_windows_[b] : 0;
    bin.threshold_m2_s2 = kNan;
    if (bin.healthy_windows < options.min_bin_windows) continue;
    if (!std::isnan(shared_cutoff_hz)) {
      bin.cutoff_hz = shared_cutoff_hz;
      bin.cutoff_source = BinSource::kMeasured;
      ++populated;
      continue;
    }
    bool outside = false;
    for (int k = 0; k < g.psd_bins; ++k) median_tail[k] = Median(b, k, &outside);
    median_tail[g.psd_bins] = 0.0;
    // The median tail is non-increasing in k (each window's is); keep it so
    // against rounding, then write it as a PSD whose tails reproduce it.
    for (int k = g.psd_bins - 1; k >= 0; --k) {
      median_tail[k] = std::max(median_tail[k], median_tail[k + 1]);
      median_window.psd[k] = (median_tail[k] - median_tail[k + 1]) / df;
    }
    if (outside) ++s.out_of_range_quantiles;
    bin.cutoff_hz = std::min(BinCutoffHz(median_window, one_row, options.cutoff), nyquist_hz);
    bin.cutoff_source = BinSource::kMeasured;
    // A decision is marginal when the limit lies within the bound of the
    // median tail at the chosen f_k or at the one below it.
    if (options.cutoff.rule != CutoffRule::kFixed) {
      const double limit = options.cutoff.rule == CutoffRule::kRelative
                               ? options.cutoff.fraction * median_tail[0]
                               : options.cutoff.power_m2_s2;
      const double rho = std::pow(1.0 + s.relative_error_bound, 2.0) *
                         (options.cutoff.rule == CutoffRule::kRelative
                              ? std::pow(1.0 + s.relative_error_bound, 2.0)
                              : 1.0);
      const int k = FirstBinAtOrAbove(bin.cutoff_hz, df, g.psd_bins);
      bool marginal = median_tail[k] * rho >= limit && median_tail[k] <= limit * rho;
      if (k > 0) {
        marginal = marginal || (median_tail[k - 1] <= limit * rho &&
                                median_tail[k - 1] * rho >= limit);
      }
      if (marginal) ++s.marginal_cutoff_bins;
    }
    ++populated;
  }
  if (populated == 0) {
    return Status::Input("no speed bin holds " + std::to_string(options.min_bin_windows) +
                         " healthy windows (" + std::to_string(windows_) +
                         " healthy windows in all); learn for longer");
  }
  // Fallback for sparse bins: the same rule as LearnCutoffs.
  FillSparseBins(options.cutoff, options.min_bin_windows, nyquist_hz, df,
                 g.psd_bins, nullptr, options.bin_width_mps, &c.bins);

  // The pooled threshold: the exceedance order statistic of every healthy
  // window's score T(f_co(bin)), read from the union of the bins' cells.
  std::vector<std::int64_t> pooled(buckets_, 0);
  for (int b = 0; b < std::min(table_bins, g.speed_bins); ++b) {
    if (bin_windows_[b] == 0) continue;
    const int k = FirstBinAtOrAbove(c.bins[b].cutoff_hz, df, g.psd_bins);
    const std::uint32_t* cell = Cell(b, k);
    for (int q = 0; q < buckets_; ++q) pooled[q] += cell[q];
  }
  const std::int64_t rank = ExceedanceIndex(windows_, options.fp_rate);
  std::int64_t below = 0;
  int threshold_bucket = buckets_ - 1;
  for (int q = 0; q < buckets_; ++q) {
    below += pooled[q];
    if (below > rank) {
      threshold_bucket = q;
      break;
    }
  }
  if (threshold_bucket == 0 || threshold_bucket == buckets_ - 1) ++s.out_of_range_quantiles;
  c.threshold_m2_s2 = threshold_bucket == 0 ? 0.0 : BucketValue(threshold_bucket);
  // The next-flight threshold: the calibrator's rule on every flight's
  // windows (one shared cut-off), each bucket's windows spread evenly in log
  // over it for the pooling factor (AppendSpreadRatios, as calibrate does).
  c.threshold_pooling = ThresholdPooling::kWindows;
  if (options.threshold_pooling != ThresholdPooling::kWindows) {
    int shared_k = -1;
    for (int b = 0; b < table_bins && shared_k != -2; ++b) {
      const int k = FirstBinAtOrAbove(c.bins[b].cutoff_hz, df, g.psd_bins);
      shared_k = shared_k == -1 || shared_k == k ? k : -2;
    }
    if (shared_k < 0) {
      s.pooling_note = "the statistics keep each flight's tail powers pooled over speed, so a "
                       "threshold for the next flight needs one cut-off for every bin "
                       "(cutoff rule detectable or fixed): the windows' quantile instead";
    } else if (flights_used.empty()) {
      s.pooling_note = "fewer than two flights with " + std::to_string(options.min_flight_windows) +
                       " healthy windows: the quantile of the windows (the paper's rule) "
                       "instead of a threshold for the next flight";
    } else {
      std::vector<double> ratio;
      std::vector<int> flight;
      std::vector<std::int64_t> cell(buckets_);
      for (int j : flights_used) {
        FlightCell(j, shared_k, cell.data());
        AppendSpreadRatios(grid_, cell.data(), c.threshold_m2_s2, j, &ratio, &flight);
      }
      // The larger of the pooling factor and the flights' own quantiles: the
      // pooling factor from the spread values (on calibrate's cutoff_grid
      // the very values calibrate takes, so the pooled threshold times F is
      // calibrate's), each flight's quantile from its histogram (the
      // bucket's middle, within the bound of the exact quantile).
      double factor = 1.0, spread = 0.0;
      std::int64_t used = 0;
      const bool pooled_ok = FlightPoolingFactor(ratio, flight, options.fp_rate,
                                                 options.min_flight_windows, &factor, &used,
                                                 &spread);
      const double pooling_factor = factor;
      if (pooled_ok && options.threshold_pooling == ThresholdPooling::kNextFlight) {
        std::vector<std::int64_t> own(buckets_);
        for (int j : flights_used) {
          FlightCell(j, shared_k, own.data());
          bool outside = false;
          const double q = HistogramOrderStatistic(
              own.data(), ExceedanceIndex(flight_windows_[j], options.fp_rate), &outside);
          const double r = c.threshold_m2_s2 > 0.0 ? q / c.threshold_m2_s2
                                                   : (q > 0.0 ? INFINITY : 0.0);
          if (std::isfinite(r)) factor = std::max(factor, r);
        }
      }
      if (pooled_ok && std::isfinite(factor)) {
        c.threshold_pooling = options.threshold_pooling;
        c.pooling_flights = used;
        c.flight_spread_log = spread;
        c.flight_factor = factor;
        c.threshold_m2_s2 = std::min(c.threshold_m2_s2 * factor, 1e12);
        s.flights = static_cast<int>(used);
        // On another grid than calibrate's the spread values differ, and
        // where F sets the threshold the bound is the one measured before
        // calibrate took F on the grid (DETECTABLE.md), not proven.
        if (!(g.Grid() == options.cutoff_grid) && factor == pooling_factor && factor != 1.0) {
          s.threshold_error_bound = std::pow(10.0, 1.0 / g.bins_per_decade) - 1.0;
        }
      }
    }
  }
  if (options.scale_beyond_calibrated_speeds) ScaleThresholdsBeyondCalibratedSpeeds(&c);
  // Healthy windows the config flags: those in buckets above the
  // threshold's bucket (which straddles it), each bin with its threshold.
  std::int64_t above = 0;
  for (int b = 0; b < std::min(table_bins, g.speed_bins); ++b) {
    if (bin_windows_[b] == 0) continue;
    const int k = FirstBinAtOrAbove(c.bins[b].cutoff_hz, df, g.psd_bins);
    const std::uint32_t* cell = Cell(b, k);
    const int from = BucketOf(c.BinThreshold(b)) + 1;
    for (int q = std::max(from, 1); q < buckets_; ++q) above += cell[q];
  }

  Provenance& p = c.provenance;
  p.tool_version = options.tool_version;
  p.created_utc = options.created_utc;
  p.inputs = inputs_;
  p.windows = windows_ + excluded_faulty_windows_;
  p.healthy_windows = windows_;
  p.excluded_faulty_windows = excluded_faulty_windows_;
  p.calibration_flagged_fraction = static_cast<double>(above) / windows_;
  s.populated_bins = populated;
  s.highest_healthy_bin = highest;
  if (s.marginal_cutoff_bins < 0) s.marginal_cutoff_bins = populated;
  status = c.Validate();
  if (!status.ok()) return status;
  *config = std::move(c);
  if (summary) *summary = s;
  return Status::Ok();
}

std::string CalibrationStats::Format() const {
  const StatsGeometry& g = geometry_;
  std::string out =
      "# lostplot calibration statistics: per speed bin and PSD frequency f_k,\n"
      "# a log-spaced histogram of the tail power T(f_k) of healthy windows.\n"
      "# Merge by adding counts (lostplot merge). Rows: cell BIN K BUCKET:COUNT...\n";
  auto line = [&out](const char* key, double value) {
    out += key;
    out += ' ';
    AppendNumber(value, &out);
    out += '\n';
  };
  line("lostplot_calibration_stats", kCalibrationStatsSchemaVersion);
  line("sample_rate_hz", g.signal.sample_rate_hz);
  line("window_s", g.signal.window_s);
  line("hop_s", g.signal.hop_s);
  line("segment_length", g.signal.segment_length);
  line("min_window_samples", g.signal.min_window_samples);
  line("max_gap_periods", g.signal.max_gap_periods);
  line("psd_bins", g.psd_bins);
  line("psd_bin_width_hz", g.psd_bin_width_hz);
  line("bin_width_mps", g.bin_width_mps);
  line("speed_bins", g.speed_bins);
  line("histogram_min_m2_s2", g.histogram_min_m2_s2);
  line("histogram_max_m2_s2", g.histogram_max_m2_s2);
  line("bins_per_decade", g.bins_per_decade);
  line("windows", static_cast<double>(windows_));
  line("excluded_faulty_windows", static_cast<double>(excluded_faulty_windows_));
  line("out_of_range_windows", static_cast<double>(out_of_range_windows_));
  line("rejected_windows", static_cast<double>(rejected_windows_));
  line("flight_time_s", flight_time_s_);
  for (const InputProvenance& in : inputs_) {
    // input SHA256|- SAMPLES WINDOWS HEALTHY EXCLUDED PATH (path last: may hold blanks)
    out += "input ";
    out += in.sha256.empty() ? "-" : in.sha256;
    for (std::int64_t v : {in.samples, in.windows, in.healthy_windows, in.excluded_faulty_windows}) {
      out += ' ';
      AppendInt(v, &out);
    }
    out += ' ';
    out += in.path;
    out += '\n';
  }
  for (int b = 0; b < g.speed_bins; ++b) {
    if (bin_windows_[b] == 0) continue;
    out += "bin ";
    AppendInt(b, &out);
    out += ' ';
    AppendInt(bin_windows_[b], &out);
    out += '\n';
    for (int k = 0; k < g.psd_bins; ++k) {
      const std::uint32_t* cell = Cell(b, k);
      out += "cell ";
      AppendInt(b, &out);
      out += ' ';
      AppendInt(k, &out);
      AppendSparseCounts(cell, buckets_, &out);
      out += '\n';
    }
  }
  // Flights in a canonical order (by windows, then counts), so that the
  // text does not depend on the order in which flights were merged.
  std::vector<const FlightCounts*> flight(flight_counts_.size());
  for (std::size_t j = 0; j < flight.size(); ++j) flight[j] = &flight_counts_[j];
  FlightCounts open;
  if (in_flight_) {
    open = Compact(open_counts_.data());
    flight.push_back(&open);
  }
  std::vector<std::size_t> order(flight.size());
  for (std::size_t j = 0; j < order.size(); ++j) order[j] = j;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (flight_windows_[a] != flight_windows_[b]) return flight_windows_[a] < flight_windows_[b];
    return *flight[a] < *flight[b];
  });
  for (std::size_t j : order) {
    const FlightCounts& f = *flight[j];
    out += "flight ";
    AppendInt(flight_windows_[j], &out);
    out += '\n';
    for (int k = 0; k < g.psd_bins; ++k) {
      out += "fcell ";
      AppendInt(k, &out);
      AppendSparseCounts(f.counts.data() + f.offset[k], static_cast<int>(f.offset[k + 1] - f.offset[k]),
                         &out, f.first[k]);
      out += '\n';
    }
  }
  if (imu_) imu_->Format(&out);
  out += "end\n";
  return out;
}

// The largest window count a statistics file may state: far beyond any
// fleet (1e15 windows are 3 million years at 10 windows a second) and far
// below where sums of counts overflow 64 bits.
constexpr double kMaxStatsCount = 1e15;

Status CalibrationStats::Parse(std::string_view text, const std::string& source_name,
                               std::unique_ptr<CalibrationStats>* stats) {
  std::istringstream in{std::string(text)};
  std::string raw;
  int line_number = 0;
  auto error = [&](const std::string& what) {
    return Status::Input(source_name + ": line " + std::to_string(line_number) + ": " + what);
  };
  StatsGeometry g;
  std::unique_ptr<CalibrationStats> s;
  bool have_version = false, ended = false;
  double windows = 0, excluded = 0, out_of_range = 0, rejected = 0, flight = 0;
  std::vector<InputProvenance> inputs;
  std::int64_t cell_windows_total = 0;
  std::vector<std::pair<int, std::string>> imu_lines;
  while (std::getline(in, raw)) {
    ++line_number;
    if (raw.empty() || raw[0] == '#') continue;
    if (ended) return error("text after 'end'");
    std::istringstream fields(raw);
    std::string key;
    fields >> key;
    if (key.rfind("imu_", 0) == 0) {  // The IMU block (ImuStats::Parse).
      imu_lines.emplace_back(line_number, raw);
      continue;
    }
    if (key == "end") {
      ended = true;
      continue;
    }
    if (key == "input") {
      InputProvenance p;
      if (!(fields >> p.sha256 >> p.samples >> p.windows >> p.healthy_windows >>
            p.excluded_faulty_windows)) {
        return error("bad input row");
      }
      if (p.sha256 == "-") p.sha256.clear();
      std::getline(fields, p.path);
      if (!p.path.empty() && p.path[0] == ' ') p.path.erase(0, 1);
      inputs.push_back(p);
      continue;
    }
    if (key == "flight" || key == "fcell") {
      if (!s) {
        Status status = g.Validate();
        if (!status.ok()) return error(status.message());
        s.reset(new CalibrationStats(g));
      }
      if (key == "flight") {
        long long n = -1;
        if (!(fields >> n) || n < 0 || n > kMaxStatsCount) return error("bad flight window count");
        s->BeginFlight();  // The flight read before is compacted.
        s->flight_windows_.back() = n;
        continue;
      }
      long long k = -1;
      if (!s->in_flight_) return error("'fcell' before any 'flight'");
      if (!(fields >> k) || k < 0 || k >= g.psd_bins) return error("bad frequency index");
      std::uint32_t* cell = s->open_counts_.data() + static_cast<std::size_t>(k) * s->buckets_;
      std::string bad_pair;
      std::int64_t sum = 0;
      if (!ReadSparseCounts(&fields, s->buckets_, cell, &sum, &bad_pair)) {
        return error("bad bucket:count '" + bad_pair + "'");
      }
      if (sum != s->flight_windows_.back()) {
        return error("flight counts (" + std::to_string(sum) + ") differ from the flight's windows (" +
                     std::to_string(s->flight_windows_.back()) + ")");
      }
      continue;
    }
    if (key == "bin" || key == "cell") {
      if (!s) {
        Status status = g.Validate();
        if (!status.ok()) return error(status.message());
        s.reset(new CalibrationStats(g));
      }
      long long b = -1, k = 0;
      if (!(fields >> b) || b < 0 || b >= g.speed_bins) return error("bad speed bin");
      if (key == "bin") {
        long long n = -1;
        if (!(fields >> n) || n < 0 || n > kMaxStatsCount) return error("bad window count");
        s->bin_windows_[b] = n;
        cell_windows_total += n;
        continue;
      }
      if (!(fields >> k) || k < 0 || k >= g.psd_bins) return error("bad frequency index");
      std::uint32_t* cell = s->Cell(static_cast<int>(b), static_cast<int>(k));
      std::string bad_pair;
      std::int64_t sum = 0;
      if (!ReadSparseCounts(&fields, s->buckets_, cell, &sum, &bad_pair)) {
        return error("bad bucket:count '" + bad_pair + "'");
      }
      if (sum != s->bin_windows_[b]) {
        return error("cell counts (" + std::to_string(sum) + ") differ from the bin's windows (" +
                     std::to_string(s->bin_windows_[b]) + ")");
      }
      continue;
    }
    std::string value_text;
    double value = 0.0;
    if (!(fields >> value_text) || !ParseNumber(value_text, &value)) {
      return error("key '" + key + "': expected a number");
    }
    if (s) return error("key '" + key + "' after the bins");
    // Integer keys: whole numbers in range before any conversion (issue 20).
    const bool int_key = key == "segment_length" || key == "min_window_samples" ||
                         key == "psd_bins" || key == "speed_bins" || key == "bins_per_decade";
    const bool count_key = key == "windows" || key == "excluded_faulty_windows" ||
                           key == "out_of_range_windows" || key == "rejected_windows";
    const double largest = int_key ? 2147483647.0 : kMaxStatsCount;
    if ((int_key || count_key) && !(value == std::floor(value) && value >= 0 && value <= largest)) {
      return error("key '" + key + "': expected a whole number in [0, " + FormatNumber(largest) +
                   "], got '" + EscapeBytes(value_text) + "'");
    }
    if (key == "lostplot_calibration_stats") {
      if (value != kCalibrationStatsSchemaVersion && value != 1) {
        return error("unsupported statistics version " + value_text + " (this build reads 1 and " +
                     std::to_string(kCalibrationStatsSchemaVersion) + ")");
      }
      have_version = true;
    } else if (!have_version) {
      return error("not a lostplot statistics file (no 'lostplot_calibration_stats' line first)");
    } else if (key == "sample_rate_hz") g.signal.sample_rate_hz = value;
    else if (key == "window_s") g.signal.window_s = value;
    else if (key == "hop_s") g.signal.hop_s = value;
    else if (key == "segment_length") g.signal.segment_length = static_cast<int>(value);
    else if (key == "min_window_samples") g.signal.min_window_samples = static_cast<int>(value);
    else if (key == "max_gap_periods") g.signal.max_gap_periods = value;
    else if (key == "psd_bins") g.psd_bins = static_cast<int>(value);
    else if (key == "psd_bin_width_hz") g.psd_bin_width_hz = value;
    else if (key == "bin_width_mps") g.bin_width_mps = value;
    else if (key == "speed_bins") g.speed_bins = static_cast<int>(value);
    else if (key == "histogram_min_m2_s2") g.histogram_min_m2_s2 = value;
    else if (key == "histogram_max_m2_s2") g.histogram_max_m2_s2 = value;
    else if (key == "bins_per_decade") g.bins_per_decade = static_cast<int>(value);
    else if (key == "windows") windows = value;
    else if (key == "excluded_faulty_windows") excluded = value;
    else if (key == "out_of_range_windows") out_of_range = value;
    else if (key == "rejected_windows") rejected = value;
    else if (key == "flight_time_s") flight = value;
    else return error("unknown key '" + key + "'");
  }
  if (!have_version) return Status::Input(source_name + ": not a lostplot statistics file");
  if (!ended) return Status::Input(source_name + ": truncated (no 'end' line)");
  if (!s) {
    Status status = g.Validate();
    if (!status.ok()) return Status::Input(source_name + ": " + status.message());
    s.reset(new CalibrationStats(g));
  }
  if (cell_windows_total != static_cast<std::int64_t>(windows)) {
    return Status::Input(source_name + ": the bins' windows do not add up to 'windows'");
  }
  s->windows_ = static_cast<std::int64_t>(windows);
  s->excluded_faulty_windows_ = static_cast<std::int64_t>(excluded);
  s->out_of_range_windows_ = static_cast<std::int64_t>(out_of_range);
  s->rejected_windows_ = static_cast<std::int64_t>(rejected);
  s->flight_time_s_ = flight;
  s->inputs_ = std::move(inputs);
  if (s->in_flight_) s->CloseFlight();
  if (!imu_lines.empty()) {
    LOSTPLOT_RETURN_IF_ERROR(ImuStats::Parse(imu_lines, source_name, &s->imu_));
  }
  *stats = std::move(s);
  return Status::Ok();
}

}  // namespace lostplot::calib
