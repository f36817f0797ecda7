// ShiftImuColumns (imu_consistency.h) for a stream that arrives one row at
// a time (live `detect -`): the IMU columns of each row, latency_s applied,
// equal to what ShiftImuColumns gives for the whole stream.
//
// Row j's IMU value is held over (t_{j-1} - L, t_j - L] (the first row's
// over one interval before it) and averaged exactly over each row's
// interval (t_{i-1}, t_i]. Row i is known once a row with t - L >= t_i has
// arrived, so with L > 0 each row leaves the line about L seconds of stream
// time after it came in (every decision is delayed by L); with L < 0 rows
// leave at once, except the first |L| seconds' rows, which the shifted IMU
// does not cover: they hold the first covered row's value and leave with
// it. At the end of the stream (Finish) the rows still waiting, the last L
// seconds', hold the last covered row's value, as ShiftImuColumns does.
//
// The line keeps the IMU values only; the caller keeps each row's other
// fields in a queue of its own, in the same order (rows leave in the order
// they came). Not thread-safe.
//
// Allocation: the line's three queues (IMU samples still needed, rows not
// yet computed, rows ready) are rings allocated at creation with
// CapacityFor(latency_s, sample_rate_hz) entries each: a row waits about
// |L| of stream time, so at most |L| * rate rows (1.25 times that with the
// 20 % interval jitter the rate check lets by) wait at once; the capacity
// doubles that and adds 8. After creation Push, Pop and Finish allocate
// nothing while the rows come at most at twice the config's rate and the
// caller pops the ready rows as they come. Rows beyond the capacity are not
// lost: the ring doubles (one allocation) and grown() counts it, for the
// caller to say (`detect -` writes a warning line).
#pragma once

#include <cstddef>

#include "lostplot/base/fixed_ring.h"

namespace lostplot {

class ImuDelayLine {
 public:
  // `latency_s` in [-1, 1] (the caller validates); 0 passes rows through
  // unchanged. `sample_rate_hz` (> 0, the config's signal.sample_rate_hz)
  // sizes the rings.
  explicit ImuDelayLine(double latency_s, double sample_rate_hz = 100.0);

  // Entries of each ring for a latency and a row rate: ceil(2 |L| rate) + 8.
  static std::size_t CapacityFor(double latency_s, double sample_rate_hz);

  // Takes the next row: its time (strictly after the previous row's; the
  // caller passes other rows by) and its six IMU values ax, ay, az, wx, wy,
  // wz as the stream carries them (row j's held over (t_{j-1}, t_j]).
  void Push(double t_s, const double imu[6]);
  // Ends the stream: every row still waiting becomes ready.
  void Finish();
  // Rows ready to leave, oldest first.
  std::size_t ready() const { return ready_.size(); }
  // Takes the oldest ready row's shifted IMU values (NaN when no row of the
  // stream is covered, as ShiftImuColumns then fails). Requires ready() > 0.
  void Pop(double imu[6]);
  // Rows pushed but not yet popped.
  std::size_t waiting() const { return pending_.size() + leading_ + ready_.size(); }
  double latency_s() const { return latency_s_; }
  // Rows each ring holds without growing (the smallest of the three), and
  // the largest ring's (past CapacityFor once one grew).
  std::size_t capacity() const;
  std::size_t max_capacity() const;
  // Overflows so far (rings that had to grow past CapacityFor; 0 when the
  // rows came at the rate the line was sized for).
  int grown() const { return imu_.grown() + pending_.grown() + ready_.grown(); }

 private:
  struct Sample {
    double u_s;  // The shifted stamp t - L: the end of its held period.
    double x[6];
  };
  struct Out {
    double x[6];
  };
  // Computes the rows whose interval the shifted IMU now covers.
  void Advance();
  // Takes the front pending row as computed with `x` (nullptr: a leading
  // row the shifted IMU does not cover, which waits in leading_ for the
  // first covered row's value) and drops the IMU samples no later row
  // needs.
  void Emit(const double* x);
  // Makes `count` ready rows of `x`.
  void Ready(const double x[6], std::size_t count);

  double latency_s_;
  // Shifted IMU samples still needed (the first is the stream's first, or
  // the one whose period precedes the next row's interval); the first
  // shifted stamp and the start of the first held period (which needs the
  // second stamp); the rows pushed.
  FixedRing<Sample> imu_;
  double first_u_s_ = 0.0, covered_from_s_ = 0.0;
  std::size_t rows_ = 0;
  // Rows not yet computed: their times (the time of the row before the
  // first of them in prev_t_s_).
  FixedRing<double> pending_;
  double prev_t_s_ = 0.0;
  bool has_prev_ = false;
  // Rows computed, waiting to be popped.
  FixedRing<Out> ready_;
  // Leading rows the shifted IMU does not cover, before the first covered
  // one: they take its value.
  std::size_t leading_ = 0;
  bool any_covered_ = false;
  Out last_covered_{};
};

}  // namespace lostplot
