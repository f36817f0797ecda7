#include "lostplot/calib/imu_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "lostplot/base/number_format.h"
#include "lostplot/calib/calibration_stats.h"
#include "lostplot/calib/calibrator.h"

namespace lostplot::calib {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The block's own version, on its first line.
constexpr int kImuStatsVersion = 1;
constexpr double kMaxCount = 1e15;

// The score's histogram is the velocity statistics' log grid over
// (m/s^2)^2 instead of (m/s)^2.
LogGridSpec GridSpec(const ImuStatsGeometry& g) {
  return {g.histogram_min_m2_s4, g.histogram_max_m2_s4, g.bins_per_decade};
}

int RegularBuckets(const ImuStatsGeometry& g) { return LogGrid(GridSpec(g)).buckets() - 2; }

// One value of the order-statistic walks: a ratio and how many windows.
struct Weighted {
  double value;
  std::int64_t count;
};

// The value that exactly `m` of the weighted values exceed (strictly), ties
// aside: the (m + 1)-th largest (ExceedanceThreshold's order statistic).
double LargestAfter(std::vector<Weighted> values, std::int64_t m) {
  std::sort(values.begin(), values.end(),
            [](const Weighted& a, const Weighted& b) { return a.value > b.value; });
  std::int64_t above = 0;
  for (const Weighted& v : values) {
    above += v.count;
    if (above > m) return v.value;
  }
  return values.empty() ? 0.0 : values.back().value;
}

}  // namespace

Status ImuStatsGeometry::Validate() const {
  if (!(bin_width_mps > 0.0 && bin_width_mps <= 100.0)) {
    return Status::Invalid("imu statistics: bin_width_mps " + FormatNumber(bin_width_mps) +
                           " outside (0, 100]");
  }
  if (speed_bins < 1 || speed_bins > 100000) {
    return Status::Invalid("imu statistics: speed_bins " + std::to_string(speed_bins) +
                           " outside [1, 100000]");
  }
  if (!(histogram_min_m2_s4 > 0.0 && histogram_min_m2_s4 < histogram_max_m2_s4 &&
        histogram_max_m2_s4 <= 1e12)) {
    return Status::Invalid("imu statistics: histogram range [" +
                           FormatNumber(histogram_min_m2_s4) + ", " +
                           FormatNumber(histogram_max_m2_s4) + ") not within (0, 1e12]");
  }
  if (bins_per_decade < 1 || bins_per_decade > 10000) {
    return Status::Invalid("imu statistics: bins_per_decade " +
                           std::to_string(bins_per_decade) + " outside [1, 10000]");
  }
  if (static_cast<double>(RegularBuckets(*this)) * speed_bins > 2e8) {
    return Status::Invalid("imu statistics: too many buckets (speed_bins x buckets > 2e8)");
  }
  if (!(latency_s >= -1.0 && latency_s <= 1.0)) {
    return Status::Invalid("imu statistics: latency_s " + FormatNumber(latency_s) +
                           " outside [-1, 1]");
  }
  return residual.Validate();
}

int ImuStatsGeometry::Buckets() const { return RegularBuckets(*this) + 2; }

bool ImuStatsGeometry::operator==(const ImuStatsGeometry& o) const {
  return bin_width_mps == o.bin_width_mps && speed_bins == o.speed_bins &&
         histogram_min_m2_s4 == o.histogram_min_m2_s4 &&
         histogram_max_m2_s4 == o.histogram_max_m2_s4 &&
         bins_per_decade == o.bins_per_decade &&
         residual.gravity_mps2 == o.residual.gravity_mps2 &&
         residual.bias_horizon_s == o.residual.bias_horizon_s && latency_s == o.latency_s;
}

ImuStats::ImuStats(const ImuStatsGeometry& geometry)
    : geometry_(geometry),
      grid_(GridSpec(geometry)),
      counts_(static_cast<std::size_t>(geometry.speed_bins) * grid_.buckets(), 0u),
      bin_windows_(geometry.speed_bins, 0) {}

Status ImuStats::Create(const ImuStatsGeometry& geometry, std::unique_ptr<ImuStats>* stats) {
  LOSTPLOT_RETURN_IF_ERROR(geometry.Validate());
  stats->reset(new ImuStats(geometry));
  return Status::Ok();
}

int ImuStats::BucketOf(double value) const noexcept { return grid_.BucketOf(value); }

double ImuStats::BucketValue(int bucket) const { return grid_.BucketValue(bucket); }

void ImuStats::AddWindow(double speed_mps, double score_m2_s4) noexcept {
  if (!std::isfinite(score_m2_s4) || !std::isfinite(speed_mps)) {
    ++unscored_windows_;
    return;
  }
  const double position = std::floor(std::max(0.0, speed_mps) / geometry_.bin_width_mps);
  if (!(position < geometry_.speed_bins)) {
    ++out_of_range_windows_;
    return;
  }
  const int bin = static_cast<int>(position);
  ++counts_[static_cast<std::size_t>(bin) * grid_.buckets() + BucketOf(score_m2_s4)];
  ++bin_windows_[bin];
  ++windows_;
}

Status ImuStats::Merge(const ImuStats& other) {
  if (!(geometry_ == other.geometry_)) {
    return Status::Invalid("the IMU blocks' geometries differ (speed bins, histogram, "
                           "gravity, bias horizon or latency)");
  }
  for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
  for (std::size_t b = 0; b < bin_windows_.size(); ++b) bin_windows_[b] += other.bin_windows_[b];
  windows_ += other.windows_;
  unscored_windows_ += other.unscored_windows_;
  out_of_range_windows_ += other.out_of_range_windows_;
  inputs_ += other.inputs_;
  return Status::Ok();
}

void ImuStats::Clear() noexcept {
  std::fill(counts_.begin(), counts_.end(), 0u);
  std::fill(bin_windows_.begin(), bin_windows_.end(), 0);
  windows_ = unscored_windows_ = out_of_range_windows_ = inputs_ = 0;
}

void ImuStats::Format(std::string* out) const {
  // No input scored: no block (velocity-only statistics stay as they were).
  if (inputs_ == 0) return;
  const ImuStatsGeometry& g = geometry_;
  *out += "# The IMU channel (issue 16): per speed bin a log-spaced histogram of\n"
          "# the IMU window score of healthy windows. Rows: imu_bin BIN COUNT BUCKET:COUNT...\n";
  auto line = [out](const char* key, double value) {
    *out += key;
    *out += ' ';
    AppendNumber(value, out);
    *out += '\n';
  };
  line("imu_stats", kImuStatsVersion);
  line("imu_bin_width_mps", g.bin_width_mps);
  line("imu_speed_bins", g.speed_bins);
  line("imu_histogram_min_m2_s4", g.histogram_min_m2_s4);
  line("imu_histogram_max_m2_s4", g.histogram_max_m2_s4);
  line("imu_bins_per_decade", g.bins_per_decade);
  line("imu_gravity_mps2", g.residual.gravity_mps2);
  line("imu_bias_horizon_s", g.residual.bias_horizon_s);
  line("imu_latency_s", g.latency_s);
  line("imu_inputs", static_cast<double>(inputs_));
  line("imu_windows", static_cast<double>(windows_));
  line("imu_unscored_windows", static_cast<double>(unscored_windows_));
  line("imu_out_of_range_windows", static_cast<double>(out_of_range_windows_));
  for (int b = 0; b < g.speed_bins; ++b) {
    if (bin_windows_[b] == 0) continue;
    *out += "imu_bin ";
    AppendInt(b, out);
    *out += ' ';
    AppendInt(bin_windows_[b], out);
    const std::uint32_t* cell = Counts(b);
    for (int q = 0; q < grid_.buckets(); ++q) {
      if (cell[q] == 0) continue;
      *out += ' ';
      AppendInt(q, out);
      *out += ':';
      AppendInt(cell[q], out);
    }
    *out += '\n';
  }
}

Status ImuStats::Parse(const std::vector<std::pair<int, std::string>>& lines,
                       const std::string& source_name, std::unique_ptr<ImuStats>* stats) {
  ImuStatsGeometry g;
  std::unique_ptr<ImuStats> s;
  double windows = 0, unscored = 0, out_of_range = 0, inputs = 0;
  std::int64_t bins_total = 0;
  int line_number = 0;
  auto error = [&](const std::string& what) {
    return Status::Input(source_name + ": line " + std::to_string(line_number) + ": " + what);
  };
  for (const auto& [number, raw] : lines) {
    line_number = number;
    std::istringstream fields(raw);
    std::string key, value_text;
    fields >> key;
    if (key == "imu_bin") {
      if (!s) {
        const Status status = g.Validate();
        if (!status.ok()) return error(status.message());
        s.reset(new ImuStats(g));
      }
      long long b = -1, n = -1;
      if (!(fields >> b) || b < 0 || b >= g.speed_bins) return error("imu_bin: bad speed bin");
      if (!(fields >> n) || n < 0 || n > kMaxCount) return error("imu_bin: bad window count");
      if (s->bin_windows_[b] != 0) return error("imu_bin " + std::to_string(b) + " twice");
      std::uint32_t* cell = s->counts_.data() + static_cast<std::size_t>(b) * s->grid_.buckets();
      std::int64_t sum = 0;
      std::string pair;
      while (fields >> pair) {
        const auto colon = pair.find(':');
        double q = -1, count = -1;
        if (colon == std::string::npos || !ParseNumber(pair.substr(0, colon), &q) ||
            !ParseNumber(pair.substr(colon + 1), &count) || q != std::floor(q) || q < 0 ||
            q >= s->grid_.buckets() || count != std::floor(count) || count < 0 ||
            count > 4294967295.0) {
          return error("imu_bin: bad bucket:count '" + EscapeBytes(pair) + "'");
        }
        cell[static_cast<int>(q)] = static_cast<std::uint32_t>(count);
        sum += static_cast<std::int64_t>(count);
      }
      if (sum != n) {
        return error("imu_bin counts (" + std::to_string(sum) +
                     ") differ from the bin's windows (" + std::to_string(n) + ")");
      }
      s->bin_windows_[b] = n;
      bins_total += n;
      continue;
    }
    double value = 0.0;
    if (!(fields >> value_text) || !ParseNumber(value_text, &value)) {
      return error("key '" + key + "': expected a number");
    }
    if (s) return error("key '" + key + "' after the IMU bins");
    const bool int_key =
        key == "imu_speed_bins" || key == "imu_bins_per_decade" || key == "imu_stats";
    const bool count_key = key == "imu_inputs" || key == "imu_windows" ||
                           key == "imu_unscored_windows" || key == "imu_out_of_range_windows";
    const double largest = int_key ? 2147483647.0 : kMaxCount;
    if ((int_key || count_key) && !(value == std::floor(value) && value >= 0 && value <= largest)) {
      return error("key '" + key + "': expected a whole number in [0, " + FormatNumber(largest) +
                   "], got '" + EscapeBytes(value_text) + "'");
    }
    if (key == "imu_stats") {
      if (value != kImuStatsVersion) return error("unsupported IMU block version " + value_text);
    } else if (key == "imu_bin_width_mps") g.bin_width_mps = value;
    else if (key == "imu_speed_bins") g.speed_bins = static_cast<int>(value);
    else if (key == "imu_histogram_min_m2_s4") g.histogram_min_m2_s4 = value;
    else if (key == "imu_histogram_max_m2_s4") g.histogram_max_m2_s4 = value;
    else if (key == "imu_bins_per_decade") g.bins_per_decade = static_cast<int>(value);
    else if (key == "imu_gravity_mps2") g.residual.gravity_mps2 = value;
    else if (key == "imu_bias_horizon_s") g.residual.bias_horizon_s = value;
    else if (key == "imu_latency_s") g.latency_s = value;
    else if (key == "imu_inputs") inputs = value;
    else if (key == "imu_windows") windows = value;
    else if (key == "imu_unscored_windows") unscored = value;
    else if (key == "imu_out_of_range_windows") out_of_range = value;
    else return error("unknown key '" + key + "'");
  }
  if (!s) {
    const Status status = g.Validate();
    if (!status.ok()) return Status::Input(source_name + ": " + status.message());
    s.reset(new ImuStats(g));
  }
  if (bins_total != static_cast<std::int64_t>(windows)) {
    return Status::Input(source_name + ": the IMU bins' windows do not add up to 'imu_windows'");
  }
  s->windows_ = static_cast<std::int64_t>(windows);
  s->unscored_windows_ = static_cast<std::int64_t>(unscored);
  s->out_of_range_windows_ = static_cast<std::int64_t>(out_of_range);
  s->inputs_ = static_cast<std::int64_t>(inputs);
  *stats = std::move(s);
  return Status::Ok();
}

Status ImuSpecFromStats(const CalibrationStats& stats, const DetectorConfig& velocity,
                        ImuChannelSpec* spec, ImuStatsSummary* summary) {
  const ImuStats* imu = stats.imu();
  if (imu == nullptr) return Status::Input("the statistics have no IMU block");
  const std::int64_t inputs = static_cast<std::int64_t>(stats.inputs().size());
  if (imu->inputs() < inputs) {
    return Status::Input("the IMU channel scored " + std::to_string(imu->inputs()) + " of the " +
                         std::to_string(inputs) + " inputs (the others have no IMU columns)");
  }
  const ImuStatsGeometry& g = imu->geometry();
  const int buckets = g.Buckets();
  const double fp_rate = velocity.fp_rate;
  const int min_bin_windows = static_cast<int>(velocity.min_bin_windows);
  ImuStatsSummary s;
  s.windows = imu->windows();
  const double rho = std::pow(10.0, 1.0 / g.bins_per_decade);
  s.median_error_bound = std::sqrt(rho) - 1.0;
  s.threshold_error_bound = rho - 1.0;
  // Per bin the median (numpy's), as CalibrateImuChannel: bins with fewer
  // than min_bin_windows windows take the nearest populated bin below.
  auto order_statistic = [&](int b, std::int64_t rank) {
    const std::uint32_t* cell = imu->Counts(b);
    std::int64_t below = 0;
    for (int q = 0; q < buckets; ++q) {
      below += cell[q];
      if (below > rank) {
        if (q == 0 || q == buckets - 1) ++s.out_of_range_quantiles;
        return imu->BucketValue(q);
      }
    }
    return kNaN;
  };
  int top = -1;
  for (int b = 0; b < g.speed_bins; ++b) {
    if (imu->bin_windows(b) > 0) top = b;
  }
  ImuChannelSpec made;
  made.residual = g.residual;
  made.latency_s = g.latency_s;
  made.bin_width_mps = g.bin_width_mps;
  made.bin_median_m2_s4.assign(top + 1, kNaN);
  made.bin_extrapolated.assign(top + 1, 1);
  int lowest = -1;
  for (int b = 0; b <= top; ++b) {
    const std::int64_t n = imu->bin_windows(b);
    if (n < min_bin_windows) continue;
    const double upper = order_statistic(b, n / 2);
    made.bin_median_m2_s4[b] = n % 2 ? upper : 0.5 * (order_statistic(b, n / 2 - 1) + upper);
    made.bin_extrapolated[b] = 0;
    if (lowest < 0) lowest = b;
  }
  if (lowest < 0) {
    return Status::Input("IMU calibration: no speed bin has " + std::to_string(min_bin_windows) +
                         " healthy windows with IMU scores (" + std::to_string(imu->windows()) +
                         " in all)");
  }
  for (int b = 0; b <= top; ++b) {
    if (!made.bin_extrapolated[b]) continue;
    made.bin_median_m2_s4[b] =
        b < lowest ? made.bin_median_m2_s4[lowest] : made.bin_median_m2_s4[b - 1];
  }
  // The IMU threshold: the exceedance order statistic of s / m_b.
  std::vector<Weighted> normalised;
  for (int b = 0; b <= top; ++b) {
    const std::uint32_t* cell = imu->Counts(b);
    for (int q = 0; q < buckets; ++q) {
      if (cell[q] == 0) continue;
      normalised.push_back({imu->BucketValue(q) / made.bin_median_m2_s4[b], cell[q]});
    }
  }
  const std::int64_t n_imu = imu->windows();
  made.threshold = LargestAfter(normalised, n_imu - 1 - ExceedanceIndex(n_imu, fp_rate));
  if (!(made.threshold > 0.0)) {
    return Status::Input("IMU calibration: the healthy scores are all zero");
  }
  made.healthy_windows = n_imu;
  // The two channels' tail tables from their histograms (each bucket at
  // its value, as the thresholds above). The joint threshold needs each
  // window's two ratios together, which the statistics keep apart, so it
  // is the union bound: a window is flagged when p = 1 - (1 - min p)^k is
  // at most c = fp_rate - fp_rate^2 / 4, i.e. a two-channel window when
  // min p <= fp_rate / 2; each channel's p is calibrated, so at most
  // fp_rate / 2 + fp_rate / 2 of the healthy windows with both, and c <
  // fp_rate of those with one, are flagged.
  const StatsGeometry& vg = stats.geometry();
  const int table_bins = std::min(static_cast<int>(velocity.bins.size()), vg.speed_bins);
  std::vector<std::pair<double, std::uint64_t>> imu_ratios, velocity_ratios;
  for (const Weighted& w : normalised) imu_ratios.push_back({w.value / made.threshold, w.count});
  for (int b = 0; b < table_bins; ++b) {
    if (stats.bin_windows(b) == 0) continue;
    const int k = FirstBinAtOrAbove(velocity.bins[b].cutoff_hz, vg.psd_bin_width_hz, vg.psd_bins);
    const double threshold = velocity.BinThreshold(b);
    const std::uint32_t* cell = stats.CellCounts(b, k);
    for (int q = 0; q < stats.geometry().Buckets(); ++q) {
      if (cell[q] == 0) continue;
      const double value = q == 0 ? 0.0 : stats.BucketValue(q);
      velocity_ratios.push_back(
          {threshold > 0.0 ? value / threshold : (value > 0.0 ? INFINITY : 0.0), cell[q]});
    }
  }
  made.velocity_tail = TailTable::FromWeighted(std::move(velocity_ratios));
  made.imu_tail = TailTable::FromWeighted(std::move(imu_ratios));
  made.joint_threshold = -std::log10(fp_rate - 0.25 * fp_rate * fp_rate);
  LOSTPLOT_RETURN_IF_ERROR(made.Validate());
  *spec = std::move(made);
  if (summary) *summary = s;
  return Status::Ok();
}

}  // namespace lostplot::calib
