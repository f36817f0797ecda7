#include "lostplot/detector/imu_consistency.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lostplot/base/number_format.h"
#include "lostplot/detector/rotation.h"

namespace lostplot {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Row `row` of the stream, its sample `i` of `stream`.
std::string RowText(const VelocityStream& stream, std::size_t i, std::size_t row) {
  return "row " + std::to_string(row) + " (t = " + FormatNumber(stream.t_s[i]) +
         " s)";
}

}  // namespace

Status ImuResidualOptions::Validate() const {
  if (!(gravity_mps2 >= 9.0 && gravity_mps2 <= 10.5)) {
    return Status::Invalid("imu gravity_mps2 must be in [9, 10.5], got " +
                           FormatNumber(gravity_mps2));
  }
  if (!(bias_horizon_s >= 1.0 && bias_horizon_s <= 600.0)) {
    return Status::Invalid("imu bias_horizon_s must be in [1, 600], got " +
                           FormatNumber(bias_horizon_s));
  }
  return Status::Ok();
}

void ImuResidual(const ImuResidualInput& in, double gravity_mps2,
                 double r_body_mps2[3]) noexcept {
  const double dt = in.t1_s - in.t0_s;
  // Half-way slerp of the two attitudes: the normalised sum, on the same
  // hemisphere (exact for slerp at 1/2).
  const double dot = in.q0[0] * in.q1[0] + in.q0[1] * in.q1[1] +
                     in.q0[2] * in.q1[2] + in.q0[3] * in.q1[3];
  const double n0 = std::sqrt(in.q0[0] * in.q0[0] + in.q0[1] * in.q0[1] +
                              in.q0[2] * in.q0[2] + in.q0[3] * in.q0[3]);
  const double n1 = std::sqrt(in.q1[0] * in.q1[0] + in.q1[1] * in.q1[1] +
                              in.q1[2] * in.q1[2] + in.q1[3] * in.q1[3]);
  const double sign = dot < 0.0 ? -1.0 : 1.0;
  double q_mid[4];
  for (int k = 0; k < 4; ++k) q_mid[k] = in.q0[k] / n0 + sign * in.q1[k] / n1;
  const double nm = std::sqrt(q_mid[0] * q_mid[0] + q_mid[1] * q_mid[1] +
                              q_mid[2] * q_mid[2] + q_mid[3] * q_mid[3]);
  for (double& c : q_mid) c /= nm;
  // Gravity in the body frame, through the estimator's attitude.
  const double g_world[3] = {0.0, 0.0, -gravity_mps2};
  double g_body[3];
  RotateWorldToBody(q_mid, g_world, g_body);
  // dv/dt + w x v_mid - f - R^T g.
  double v_mid[3], dv[3];
  for (int k = 0; k < 3; ++k) {
    v_mid[k] = 0.5 * (in.v0_body_mps[k] + in.v1_body_mps[k]);
    dv[k] = (in.v1_body_mps[k] - in.v0_body_mps[k]) / dt;
  }
  const double* w = in.w_body_rps;
  const double wxv[3] = {w[1] * v_mid[2] - w[2] * v_mid[1],
                         w[2] * v_mid[0] - w[0] * v_mid[2],
                         w[0] * v_mid[1] - w[1] * v_mid[0]};
  for (int k = 0; k < 3; ++k) {
    r_body_mps2[k] = dv[k] + wxv[k] - in.f_body_mps2[k] - g_body[k];
  }
}

bool HasImuColumns(const VelocityStream& stream, std::string* missing) {
  std::string absent;
  int present = 0;
  auto check = [&](const char* name) {
    if (stream.FindExtra(name) != nullptr) {
      ++present;
    } else {
      absent += (absent.empty() ? "" : ",") + std::string(name);
    }
  };
  for (const char* name : kAttitudeColumns) check(name);
  for (const char* name : kImuColumns) check(name);
  if (missing != nullptr) *missing = present == 0 ? std::string() : absent;
  return present == 10;
}

double ImuSamplingPower(const double f_body_mps2[3][3],
                        const double w_body_rps[3][3],
                        const double v_mid_body_mps[3]) noexcept {
  // Second differences: white sampling errors of variance s^2 give 6 s^2,
  // smooth motion cancels to second order in the interval.
  double d2f[3], d2w[3];
  for (int k = 0; k < 3; ++k) {
    d2f[k] = f_body_mps2[2][k] - 2.0 * f_body_mps2[1][k] + f_body_mps2[0][k];
    d2w[k] = w_body_rps[2][k] - 2.0 * w_body_rps[1][k] + w_body_rps[0][k];
  }
  // The rate enters r through w x v_mid.
  const double* v = v_mid_body_mps;
  const double wxv[3] = {d2w[1] * v[2] - d2w[2] * v[1],
                         d2w[2] * v[0] - d2w[0] * v[2],
                         d2w[0] * v[1] - d2w[1] * v[0]};
  double power = 0.0;
  for (int k = 0; k < 3; ++k) power += d2f[k] * d2f[k] + wxv[k] * wxv[k];
  return power / 6.0;
}

Status CheckImuRows(const VelocityStream& stream, std::size_t first_row) {
  const std::vector<double>* q[4];
  const std::vector<double>* imu[6];
  for (int k = 0; k < 4; ++k) q[k] = stream.FindExtra(kAttitudeColumns[k]);
  for (int k = 0; k < 6; ++k) imu[k] = stream.FindExtra(kImuColumns[k]);
  if (!HasImuColumns(stream, nullptr)) {
    return Status::Input(stream.source + ": no IMU columns (qw,qx,qy,qz,ax,ay,az,wx,wy,wz)");
  }
  for (std::size_t i = 0; i < stream.size(); ++i) {
    const std::size_t row = first_row + i;
    double norm2 = 0.0;
    for (int k = 0; k < 4; ++k) {
      const double value = (*q[k])[i];
      if (!std::isfinite(value)) {
        return Status::Input(stream.source + ": " + RowText(stream, i, row) +
                             ", column " + kAttitudeColumns[k] +
                             ": missing or non-finite attitude '" +
                             FormatNumber(value) + "'");
      }
      norm2 += value * value;
    }
    if (!(norm2 >= 0.25 && norm2 <= 4.0)) {
      return Status::Input(stream.source + ": " + RowText(stream, i, row) +
                           ", columns qw,qx,qy,qz: quaternion norm " +
                           FormatNumber(std::sqrt(norm2)) +
                           " is not a unit quaternion");
    }
    // Row 0's IMU values are unused (no interval).
    if (row == 0) continue;
    for (int k = 0; k < 6; ++k) {
      const double value = (*imu[k])[i];
      if (!std::isfinite(value)) {
        return Status::Input(stream.source + ": " + RowText(stream, i, row) +
                             ", column " + kImuColumns[k] +
                             ": missing or non-finite IMU value '" +
                             FormatNumber(value) + "'");
      }
    }
  }
  return Status::Ok();
}

namespace {

// ComputeImuResidual's longest interval, s, at the stream's median rate fs.
double MaxGapS(double max_gap_periods, double fs) {
  return fs > 0.0 ? max_gap_periods / fs : 0.0;
}

// The rows of a stream with the ten channel columns (HasImuColumns), as
// ImuResidualInput takes them.
class ImuRows {
 public:
  explicit ImuRows(const VelocityStream& stream) : stream_(stream) {
    for (int k = 0; k < 4; ++k) q_[k] = stream.FindExtra(kAttitudeColumns[k]);
    for (int k = 0; k < 6; ++k) imu_[k] = stream.FindExtra(kImuColumns[k]);
  }
  // Row i as either end of an interval: its time, velocity and attitude.
  void End(std::size_t i, double* t_s, double v[3], double q[4]) const {
    *t_s = stream_.t_s[i];
    v[0] = stream_.vx_mps[i];
    v[1] = stream_.vy_mps[i];
    v[2] = stream_.vz_mps[i];
    for (int k = 0; k < 4; ++k) q[k] = (*q_[k])[i];
  }
  // Completes `in` (its start already there) with row i as its end and the
  // IMU of row i; false when there is no interval (time not increasing, or
  // a gap longer than max_gap_s).
  bool Interval(std::size_t i, double max_gap_s, ImuResidualInput* in) const {
    in->t1_s = stream_.t_s[i];
    if (!(in->t1_s > in->t0_s) || in->t1_s - in->t0_s > max_gap_s) return false;
    End(i, &in->t1_s, in->v1_body_mps, in->q1);
    for (int k = 0; k < 3; ++k) {
      in->f_body_mps2[k] = (*imu_[k])[i];
      in->w_body_rps[k] = (*imu_[3 + k])[i];
    }
    return true;
  }

 private:
  const VelocityStream& stream_;
  const std::vector<double>* q_[4];
  const std::vector<double>* imu_[6];
};

}  // namespace

Status ComputeImuResidual(const VelocityStream& stream,
                          const ImuResidualOptions& options,
                          double max_gap_periods,
                          std::vector<double> residual_body_mps2[3],
                          std::vector<double>* sampling_power_m2_s4) {
  LOSTPLOT_RETURN_IF_ERROR(options.Validate());
  std::string missing;
  if (!HasImuColumns(stream, &missing)) {
    if (missing.empty()) {
      return Status::Input(stream.source +
                           ": no IMU columns (qw,qx,qy,qz,ax,ay,az,wx,wy,wz)");
    }
    return Status::Input(stream.source + ": the IMU channel needs the column(s) " +
                         missing + " beside the ones present");
  }
  // The IMU of the sampling power's rows.
  const std::vector<double>* imu[6];
  for (int k = 0; k < 6; ++k) imu[k] = stream.FindExtra(kImuColumns[k]);
  const std::size_t n = stream.size();
  // Values: finite, quaternions of plausible norm.
  LOSTPLOT_RETURN_IF_ERROR(CheckImuRows(stream, 0));
  for (int k = 0; k < 3; ++k) residual_body_mps2[k].assign(n, kNaN);
  if (sampling_power_m2_s4 != nullptr) sampling_power_m2_s4->assign(n, kNaN);
  const double max_gap_s = MaxGapS(max_gap_periods, MedianSampleRateHz(stream.t_s));
  const ImuRows rows(stream);
  for (std::size_t i = 1; i < n; ++i) {
    ImuResidualInput in;
    rows.End(i - 1, &in.t0_s, in.v0_body_mps, in.q0);
    if (!rows.Interval(i, max_gap_s, &in)) continue;
    double r[3];
    ImuResidual(in, options.gravity_mps2, r);
    for (int k = 0; k < 3; ++k) residual_body_mps2[k][i] = r[k];
    // The sampling power needs this interval and the two before it.
    if (sampling_power_m2_s4 == nullptr || i < 3 ||
        std::isnan(residual_body_mps2[0][i - 1]) ||
        std::isnan(residual_body_mps2[0][i - 2])) {
      continue;
    }
    double f[3][3], w[3][3], v_mid[3];
    for (int row = 0; row < 3; ++row) {
      for (int k = 0; k < 3; ++k) {
        f[row][k] = (*imu[k])[i - 2 + row];
        w[row][k] = (*imu[3 + k])[i - 2 + row];
      }
    }
    for (int k = 0; k < 3; ++k) {
      v_mid[k] = 0.5 * (in.v0_body_mps[k] + in.v1_body_mps[k]);
    }
    (*sampling_power_m2_s4)[i] = ImuSamplingPower(f, w, v_mid);
  }
  return Status::Ok();
}

ImuResidualChunks::ImuResidualChunks(const ImuResidualOptions& options,
                                     double max_gap_periods, double sample_rate_hz)
    : gravity_mps2_(options.gravity_mps2),
      max_gap_s_(MaxGapS(max_gap_periods, sample_rate_hz)) {}

void ImuResidualChunks::Add(const VelocityStream& chunk,
                            std::vector<double> residual_body_mps2[3]) {
  for (int k = 0; k < 3; ++k) residual_body_mps2[k].assign(chunk.size(), kNaN);
  if (chunk.size() == 0) return;
  const ImuRows rows(chunk);
  for (std::size_t i = 0; i < chunk.size(); ++i) {
    if (i > 0) rows.End(i - 1, &last_.t0_s, last_.v0_body_mps, last_.q0);
    if ((i > 0 || has_last_) && rows.Interval(i, max_gap_s_, &last_)) {
      double r[3];
      ImuResidual(last_, gravity_mps2_, r);
      for (int k = 0; k < 3; ++k) residual_body_mps2[k][i] = r[k];
    }
  }
  rows.End(chunk.size() - 1, &last_.t0_s, last_.v0_body_mps, last_.q0);
  has_last_ = true;
}

namespace {

// Writes into out[k][i] the mean over (t_{i-1}, t_i] of the IMU held over
// the period ending at each stamp (sample j over (t_{j-1}, t_j], sample 0
// over (t_0 - (t_1 - t_0), t_0]), for the rows whose interval the IMU covers
// whole; row 0 takes the sample at or after its stamp. Other rows are NaN.
// imu_t has at least two samples, strictly increasing.
void AverageHeldImu(const std::vector<double>& imu_t,
                    const std::vector<double>* const values[6],
                    const std::vector<double>& t_s,
                    std::vector<double>* const out[6]) {
  const std::size_t m = imu_t.size(), n = t_s.size();
  for (int k = 0; k < 6; ++k) out[k]->assign(n, kNaN);
  auto period_start = [&](std::size_t j) {
    return j == 0 ? imu_t[0] - (imu_t[1] - imu_t[0]) : imu_t[j - 1];
  };
  const double covered_from_s = period_start(0), covered_to_s = imu_t[m - 1];
  std::size_t j = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t1 = t_s[i];
    if (i == 0) {
      if (t1 < covered_from_s || t1 > covered_to_s) continue;
      while (j < m && imu_t[j] < t1) ++j;
      for (int k = 0; k < 6; ++k) (*out[k])[0] = (*values[k])[std::min(j, m - 1)];
      continue;
    }
    const double t0 = t_s[i - 1];
    if (t0 < covered_from_s || t1 > covered_to_s) continue;
    // Rewind to the first sample whose period ends after t0.
    while (j > 0 && imu_t[j - 1] > t0) --j;
    while (j < m && imu_t[j] <= t0) ++j;
    double sum[6] = {0, 0, 0, 0, 0, 0};
    double covered = 0.0;
    for (std::size_t s = j; s < m; ++s) {
      const double a = std::max(t0, period_start(s));
      const double b = std::min(t1, imu_t[s]);
      if (b > a) {
        for (int k = 0; k < 6; ++k) sum[k] += (b - a) * (*values[k])[s];
        covered += b - a;
      }
      if (imu_t[s] >= t1) break;
    }
    if (!(covered > 0.0)) continue;
    for (int k = 0; k < 6; ++k) (*out[k])[i] = sum[k] / covered;
  }
}

}  // namespace

Status ResampleImuToStamps(const ImuSeries& imu, double max_gap_periods,
                           VelocityStream* stream) {
  const std::size_t m = imu.size();
  const std::vector<double>* values[6] = {&imu.ax_mps2, &imu.ay_mps2,
                                          &imu.az_mps2, &imu.wx_rps,
                                          &imu.wy_rps,  &imu.wz_rps};
  for (const auto* column : values) {
    if (column->size() != m) {
      return Status::Invalid(imu.source + ": IMU columns of unequal length");
    }
  }
  if (m < 2) {
    return Status::Input(imu.source + ": fewer than two IMU samples");
  }
  // Order and values.
  for (std::size_t j = 0; j < m; ++j) {
    if (!std::isfinite(imu.t_s[j]) || (j > 0 && !(imu.t_s[j] > imu.t_s[j - 1]))) {
      return Status::Input(imu.source + ": IMU sample " + std::to_string(j) +
                           ": time " + FormatNumber(imu.t_s[j]) +
                           " s is not after the previous sample's " +
                           (j > 0 ? FormatNumber(imu.t_s[j - 1]) : "-") +
                           " s (IMU samples out of order)");
    }
    for (int k = 0; k < 6; ++k) {
      if (!std::isfinite((*values[k])[j])) {
        return Status::Input(imu.source + ": IMU sample " + std::to_string(j) +
                             " (t = " + FormatNumber(imu.t_s[j]) + " s), " +
                             kImuColumns[k] + ": non-finite value '" +
                             FormatNumber((*values[k])[j]) + "'");
      }
    }
  }
  // Rates: the IMU must be at least as fast as the estimator.
  const double imu_rate_hz = MedianSampleRateHz(imu.t_s);
  const double velocity_rate_hz = MedianSampleRateHz(stream->t_s);
  if (imu_rate_hz < velocity_rate_hz * (1.0 - 1e-6)) {
    return Status::Input(imu.source + ": IMU at " + FormatNumber(imu_rate_hz) +
                         " Hz is slower than the velocity at " +
                         FormatNumber(velocity_rate_hz) +
                         " Hz; the residual needs at least one IMU sample per "
                         "velocity interval");
  }
  const std::size_t n = stream->size();
  if (n == 0) return Status::Ok();
  // The IMU must cover the estimator's span: its first sample holds over
  // the period before its stamp.
  const double imu_start_s = imu.t_s[0] - (imu.t_s[1] - imu.t_s[0]);
  if (stream->t_s.front() < imu_start_s) {
    return Status::Input(imu.source + ": the IMU starts at " +
                         FormatNumber(imu.t_s.front()) + " s, after " +
                         stream->source + "'s first sample at " +
                         FormatNumber(stream->t_s.front()) + " s");
  }
  if (stream->t_s.back() > imu.t_s.back()) {
    return Status::Input(imu.source + ": the IMU ends at " +
                         FormatNumber(imu.t_s.back()) + " s, before " +
                         stream->source + "'s last sample at " +
                         FormatNumber(stream->t_s.back()) + " s");
  }
  // Gaps inside the estimator's span.
  const double max_gap_s = max_gap_periods / imu_rate_hz;
  for (std::size_t j = 1; j < m; ++j) {
    if (imu.t_s[j] - imu.t_s[j - 1] > max_gap_s &&
        imu.t_s[j] > stream->t_s.front() && imu.t_s[j - 1] < stream->t_s.back()) {
      return Status::Input(imu.source + ": IMU gap of " +
                           FormatNumber(imu.t_s[j] - imu.t_s[j - 1]) +
                           " s before sample " + std::to_string(j) + " (t = " +
                           FormatNumber(imu.t_s[j]) + " s), over " +
                           FormatNumber(max_gap_periods) + " IMU periods");
    }
  }
  // Columns to fill.
  std::vector<double>* out[6];
  for (int k = 0; k < 6; ++k) {
    std::vector<double>* column = nullptr;
    for (std::size_t e = 0; e < stream->extra_names.size(); ++e) {
      if (stream->extra_names[e] == kImuColumns[k]) {
        column = &stream->extra_columns[e];
      }
    }
    if (column == nullptr) {
      stream->extra_names.push_back(kImuColumns[k]);
      stream->extra_columns.emplace_back();
      column = &stream->extra_columns.back();
    }
    column->assign(n, kNaN);
  }
  // emplace_back may have moved the columns: look them up again.
  for (int k = 0; k < 6; ++k) {
    for (std::size_t e = 0; e < stream->extra_names.size(); ++e) {
      if (stream->extra_names[e] == kImuColumns[k]) out[k] = &stream->extra_columns[e];
    }
  }
  AverageHeldImu(imu.t_s, values, stream->t_s, out);
  return Status::Ok();
}

Status ShiftImuColumns(double latency_s, VelocityStream* stream) {
  if (!(std::fabs(latency_s) <= 1.0)) {
    return Status::Invalid("IMU latency must be in [-1, 1] s, got " +
                           FormatNumber(latency_s));
  }
  if (latency_s == 0.0 || stream->size() < 2) return Status::Ok();
  std::string missing;
  if (!HasImuColumns(*stream, &missing)) {
    return Status::Input(stream->source + ": an IMU latency needs the IMU columns" +
                         (missing.empty() ? std::string()
                                          : " (missing " + missing + ")"));
  }
  std::vector<double>* columns[6];
  for (int k = 0; k < 6; ++k) {
    for (std::size_t e = 0; e < stream->extra_names.size(); ++e) {
      if (stream->extra_names[e] == kImuColumns[k]) {
        columns[k] = &stream->extra_columns[e];
      }
    }
  }
  // Row j's value held over (t_{j-1}, t_j], measured latency_s earlier.
  std::vector<double> imu_t(stream->t_s);
  for (double& t : imu_t) t -= latency_s;
  std::vector<double> held[6];
  const std::vector<double>* values[6];
  for (int k = 0; k < 6; ++k) {
    held[k] = *columns[k];
    values[k] = &held[k];
  }
  AverageHeldImu(imu_t, values, stream->t_s, columns);
  // Rows the shifted IMU does not cover (at most latency_s at one end) hold
  // the nearest covered row's value.
  const std::size_t n = stream->size();
  std::size_t first = 0, last = n;
  while (first < n && std::isnan((*columns[0])[first])) ++first;
  while (last > first && std::isnan((*columns[0])[last - 1])) --last;
  if (first == last) {
    return Status::Input(stream->source + ": an IMU latency of " +
                         FormatNumber(latency_s) +
                         " s leaves no row with IMU data");
  }
  for (int k = 0; k < 6; ++k) {
    std::vector<double>& c = *columns[k];
    for (std::size_t i = 0; i < first; ++i) c[i] = c[first];
    for (std::size_t i = last; i < n; ++i) c[i] = c[last - 1];
  }
  return Status::Ok();
}

namespace {

// Numpy's median of n values (the mean of the two middle ones for an even
// n); reorders `values`. n >= 1.
double MedianInPlace(double* values, int n) noexcept {
  std::nth_element(values, values + n / 2, values + n);
  const double upper = values[n / 2];
  if (n % 2) return upper;
  return 0.5 * (*std::max_element(values, values + n / 2) + upper);
}

// |window_mean - median of the block means|^2, block_means holding
// `blocks` means per component (3 x blocks, component-major; reordered).
double RobustScore(const double window_mean[3], double* block_means,
                   int blocks) noexcept {
  double score = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double d =
        window_mean[k] - MedianInPlace(block_means + k * blocks, blocks);
    score += d * d;
  }
  return score;
}

}  // namespace

int ImuBaselineBlocks(int window_samples, int baseline_samples) {
  const int intervals = std::max(2, window_samples - 1);
  return std::max(1, std::max(intervals, baseline_samples) / intervals);
}

ImuWindowScorer::ImuWindowScorer(int window_samples, int baseline_samples)
    : intervals_(std::max(2, window_samples - 1)),
      blocks_(ImuBaselineBlocks(window_samples, baseline_samples)),
      capacity_(intervals_ * (1 + blocks_)),
      ring_(3 * static_cast<std::size_t>(capacity_), 0.0),
      block_means_(3 * static_cast<std::size_t>(blocks_), 0.0) {}

void ImuWindowScorer::Push(const double r_body_mps2[3]) noexcept {
  if (!(std::isfinite(r_body_mps2[0]) && std::isfinite(r_body_mps2[1]) &&
        std::isfinite(r_body_mps2[2]))) {
    Reset();
    return;
  }
  for (int k = 0; k < 3; ++k) ring_[3 * next_ + k] = r_body_mps2[k];
  next_ = next_ + 1 == capacity_ ? 0 : next_ + 1;
  if (filled_ < capacity_) ++filled_;
}

void ImuWindowScorer::Sum(int back, int count, double sum[3]) const noexcept {
  sum[0] = sum[1] = sum[2] = 0.0;
  // The newest interval sits at next_ - 1.
  int at = next_ - 1 - back;
  if (at < 0) at += capacity_;
  for (int j = 0; j < count; ++j) {
    for (int k = 0; k < 3; ++k) sum[k] += ring_[3 * at + k];
    at = at == 0 ? capacity_ - 1 : at - 1;
  }
}

double ImuWindowScorer::Score() const noexcept {
  // The whole baseline must be there: a shorter one is a noisier bias
  // estimate (and, at a start, the estimator's own convergence).
  if (filled_ < capacity_) return kNaN;
  double window[3], block[3];
  Sum(0, intervals_, window);
  for (int k = 0; k < 3; ++k) window[k] /= intervals_;
  for (int b = 0; b < blocks_; ++b) {
    Sum(intervals_ * (1 + b), intervals_, block);
    for (int k = 0; k < 3; ++k) block_means_[k * blocks_ + b] = block[k] / intervals_;
  }
  return RobustScore(window, block_means_.data(), blocks_);
}

void ImuWindowScorer::Reset() noexcept {
  next_ = 0;
  filled_ = 0;
}

double ImuWindowScore(const std::vector<double> residual_body_mps2[3],
                      std::int64_t end_index, int window_samples,
                      int baseline_samples) {
  const std::int64_t n = static_cast<std::int64_t>(residual_body_mps2[0].size());
  const int intervals = window_samples - 1;
  const int blocks = ImuBaselineBlocks(window_samples, baseline_samples);
  // The window and its blocks, all finite: back to interval `first`.
  const std::int64_t first =
      end_index - static_cast<std::int64_t>(intervals) * (1 + blocks) + 1;
  if (intervals < 2 || first < 1 || end_index >= n) return kNaN;
  for (std::int64_t i = first; i <= end_index; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(residual_body_mps2[k][i])) return kNaN;
    }
  }
  // Block 0 is the window; blocks 1..blocks the baseline, going back.
  auto block_mean = [&](int b, int k) {
    double sum = 0.0;
    const std::int64_t last = end_index - static_cast<std::int64_t>(b) * intervals;
    for (std::int64_t i = last - intervals + 1; i <= last; ++i) {
      sum += residual_body_mps2[k][i];
    }
    return sum / intervals;
  };
  double window[3];
  std::vector<double> block_means(3 * static_cast<std::size_t>(blocks));
  for (int k = 0; k < 3; ++k) {
    window[k] = block_mean(0, k);
    for (int b = 0; b < blocks; ++b) block_means[k * blocks + b] = block_mean(1 + b, k);
  }
  return RobustScore(window, block_means.data(), blocks);
}

// The floor's pi / (2 K): the median of K normal means has about pi / (2 K)
// times one mean's variance.
double ImuWindowFloor(const std::vector<double>& sampling_power_m2_s4,
                      std::int64_t end_index, int window_samples,
                      int baseline_samples) {
  constexpr double kPi = 3.14159265358979323846;
  const std::int64_t n = static_cast<std::int64_t>(sampling_power_m2_s4.size());
  const int intervals = window_samples - 1;
  const int blocks = ImuBaselineBlocks(window_samples, baseline_samples);
  const std::int64_t first =
      end_index - static_cast<std::int64_t>(intervals) * (1 + blocks) + 1;
  if (intervals < 2 || first < 1 || end_index >= n) return kNaN;
  double power = 0.0;
  for (std::int64_t i = end_index - intervals + 1; i <= end_index; ++i) {
    power += sampling_power_m2_s4[i];
  }
  const double floor = (1.0 + kPi / (2.0 * blocks)) * power / intervals / intervals;
  return std::isfinite(floor) ? floor : kNaN;
}

int ImuBaselineSamples(const ImuResidualOptions& options,
                       double sample_rate_hz, int window_samples) {
  const long b = std::lround(options.bias_horizon_s * sample_rate_hz);
  return static_cast<int>(std::max<long>(b, window_samples - 1));
}

}  // namespace lostplot
