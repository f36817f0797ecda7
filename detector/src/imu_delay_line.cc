#include "lostplot/detector/imu_delay_line.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lostplot {

std::size_t ImuDelayLine::CapacityFor(double latency_s, double sample_rate_hz) {
  double rows = std::ceil(2.0 * std::fabs(latency_s) * sample_rate_hz);
  // Bounded for a nonsense rate; the rings grow past it if ever needed.
  if (!(rows >= 0.0)) rows = 0.0;
  return static_cast<std::size_t>(std::min(rows, 1e7)) + 8;
}

ImuDelayLine::ImuDelayLine(double latency_s, double sample_rate_hz)
    : latency_s_(latency_s),
      imu_(CapacityFor(latency_s, sample_rate_hz)),
      pending_(CapacityFor(latency_s, sample_rate_hz)),
      ready_(CapacityFor(latency_s, sample_rate_hz)) {}

std::size_t ImuDelayLine::capacity() const {
  return std::min({imu_.capacity(), pending_.capacity(), ready_.capacity()});
}

std::size_t ImuDelayLine::max_capacity() const {
  return std::max({imu_.capacity(), pending_.capacity(), ready_.capacity()});
}

void ImuDelayLine::Ready(const double x[6], std::size_t count) {
  Out o;
  std::copy(x, x + 6, o.x);
  for (std::size_t k = 0; k < count; ++k) ready_.push_back(o);
}

void ImuDelayLine::Push(double t_s, const double imu[6]) {
  if (latency_s_ == 0.0) {
    Ready(imu, 1);
    return;
  }
  Sample s;
  s.u_s = t_s - latency_s_;
  std::copy(imu, imu + 6, s.x);
  // The first held period starts one interval before the first stamp.
  if (rows_ == 0) first_u_s_ = s.u_s;
  if (rows_ == 1) covered_from_s_ = first_u_s_ - (s.u_s - first_u_s_);
  ++rows_;
  imu_.push_back(s);
  pending_.push_back(t_s);
  Advance();
}

void ImuDelayLine::Advance() {
  if (rows_ < 2) return;
  while (!pending_.empty()) {
    const double t1 = pending_.front();
    // A leading row: its interval starts before the shifted IMU does.
    if ((has_prev_ ? prev_t_s_ : t1) < covered_from_s_) {
      Emit(nullptr);
      continue;
    }
    // Not yet covered: a later IMU sample must end at or after t1.
    if (imu_.back().u_s < t1) break;
    double x[6];
    if (!has_prev_) {
      // The first row: the sample whose period holds its stamp.
      std::size_t j = 0;
      while (imu_[j].u_s < t1) ++j;
      std::copy(imu_[j].x, imu_[j].x + 6, x);
    } else {
      // The exact mean of the held signal over (t0, t1], in the order
      // AverageHeldImu sums it.
      const double t0 = prev_t_s_;
      std::size_t j = 0;
      while (j < imu_.size() && imu_[j].u_s <= t0) ++j;
      double sum[6] = {0, 0, 0, 0, 0, 0};
      double covered = 0.0;
      for (std::size_t k = j; k < imu_.size(); ++k) {
        const double start = k == 0 ? covered_from_s_ : imu_[k - 1].u_s;
        const double a = std::max(t0, start);
        const double b = std::min(t1, imu_[k].u_s);
        if (b > a) {
          for (int c = 0; c < 6; ++c) sum[c] += (b - a) * imu_[k].x[c];
          covered += b - a;
        }
        if (imu_[k].u_s >= t1) break;
      }
      for (int c = 0; c < 6; ++c) {
        x[c] = covered > 0.0 ? sum[c] / covered : std::numeric_limits<double>::quiet_NaN();
      }
    }
    Emit(x);
  }
}

void ImuDelayLine::Emit(const double* x) {
  prev_t_s_ = pending_.front();
  has_prev_ = true;
  pending_.pop_front();
  if (x == nullptr) {
    ++leading_;
  } else {
    // The first covered row also gives the leading rows their value.
    if (!any_covered_) {
      any_covered_ = true;
      Ready(x, leading_);
      leading_ = 0;
    }
    Ready(x, 1);
    std::copy(x, x + 6, last_covered_.x);
  }
  // The sample before the first one whose period ends after prev_t_s_ is
  // the last one any later interval needs (as its period's start).
  while (imu_.size() >= 2 && imu_[1].u_s <= prev_t_s_) {
    imu_.pop_front();
  }
}

void ImuDelayLine::Finish() {
  if (latency_s_ == 0.0) return;
  if (rows_ < 2) {
    // One row: ShiftImuColumns leaves it as it is.
    if (!pending_.empty()) Ready(imu_.front().x, pending_.size());
    pending_.clear();
    return;
  }
  Advance();
  if (any_covered_) {
    // The rows the shifted IMU does not reach (the last L seconds' for
    // L > 0) hold the last covered row's value. (No row is leading once
    // one was covered: Emit gave the leading ones its value.)
    Ready(last_covered_.x, pending_.size());
  } else {
    // No row covered: every row, the leading ones first, leaves with NaN
    // (ShiftImuColumns fails on such a stream).
    double nan[6];
    std::fill(nan, nan + 6, std::numeric_limits<double>::quiet_NaN());
    Ready(nan, leading_ + pending_.size());
  }
  leading_ = 0;
  pending_.clear();
  imu_.clear();
}

void ImuDelayLine::Pop(double imu[6]) {
  std::copy(ready_.front().x, ready_.front().x + 6, imu);
  ready_.pop_front();
}

}  // namespace lostplot
