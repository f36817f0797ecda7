// Internal helpers shared by the log readers: a bounds-checked byte cursor,
// decompression, per-format parsers and a builder of Series.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "lostplot/readers/log_reader.h"

namespace lostplot::readers::internal {

// Reads little-endian values from a byte range, never past its end. Every
// Read* returns false (and leaves the cursor where it was) when the bytes
// are not there.
class ByteCursor {
 public:
  ByteCursor(std::string_view data, std::uint64_t base_offset = 0)
      : data_(data), base_(base_offset) {}
  std::size_t pos() const { return pos_; }
  // The offset in the file of the cursor (base offset plus position).
  std::uint64_t offset() const { return base_ + pos_; }
  std::size_t remaining() const { return data_.size() - pos_; }
  bool at_end() const { return pos_ >= data_.size(); }
  void Seek(std::size_t pos) { pos_ = pos <= data_.size() ? pos : data_.size(); }
  bool Skip(std::uint64_t n) {
    if (n > remaining()) return false;
    pos_ += static_cast<std::size_t>(n);
    return true;
  }
  template <typename T>
  bool Read(T* value) {
    if (sizeof(T) > remaining()) return false;
    std::memcpy(value, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool ReadBytes(std::uint64_t n, std::string_view* bytes) {
    if (n > remaining()) return false;
    *bytes = data_.substr(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return true;
  }
  std::string_view data() const { return data_; }

 private:
  std::string_view data_;
  std::uint64_t base_;
  std::size_t pos_ = 0;
};

// Decompresses `in` into `out` (whose expected size is `size`, 0 if not
// known). `what` names the file and offset for messages.
Status DecompressLz4Frame(std::string_view in, std::uint64_t size,
                          const std::string& what, std::string* out);
Status DecompressZstd(std::string_view in, std::uint64_t size,
                      const std::string& what, std::string* out);
Status DecompressBz2(std::string_view in, std::uint64_t size,
                     const std::string& what, std::string* out);

// The largest decompressed chunk accepted (a corrupt size field must not
// make the reader allocate gigabytes).
inline constexpr std::uint64_t kMaxChunkBytes = 1ull << 29;

// Collects the messages of one topic while a file is read.
struct SeriesBuilder {
  Series series;
  bool has_time = false;
  void Count(double t_s) {
    ++series.count;
    if (!has_time) {
      series.first_t_s = t_s;
      series.last_t_s = t_s;
      has_time = true;
    } else {
      if (t_s < series.first_t_s) series.first_t_s = t_s;
      if (t_s > series.last_t_s) series.last_t_s = t_s;
    }
  }
};

// Finishes `builders` into `contents->series` (NaN times where none).
void MoveSeries(std::vector<SeriesBuilder>* builders, LogContents* contents);

// Which decoded samples a parser keeps (issue 17). The default keeps them
// all. A first pass over a long log sets `first_only`: every series then
// keeps only its first decoded sample (counts, times, notes and which
// series decode at all stay exact, which is what choosing the velocity, the
// IMU and the attitude needs), except the (topic, instance) pairs in
// `keep_all`, which keep every sample.
struct SampleFilter {
  bool first_only = false;
  std::set<std::pair<std::string, int>> keep_all;
  // Messages of each (topic, instance) counted by the first pass, so that
  // the second reserves what it keeps once (no growth by doubling).
  std::map<std::pair<std::string, int>, std::uint64_t> counts;
  // Streaming (issue 17): when set, a series kept whole is handed to
  // `drain` whenever it holds `drain_samples` samples, and `drain` empties
  // its columns (so pass 2 holds at most that many per series); what is
  // left at the end stays in the series.
  std::function<void(Series*)> drain;
  std::size_t drain_samples = 0;
  void Drain(Series* s) const {
    if (drain && s->t_s.size() >= drain_samples) drain(s);
  }
  bool KeepsAll(const std::string& topic, int instance) const {
    return !first_only || keep_all.count({topic, instance}) > 0;
  }
  // Reserves in `s` (a series kept whole) the samples the first pass
  // counted, in the columns its kind fills (`with_q`: also orientation).
  void Reserve(Series* s, bool with_q) const {
    const auto it = counts.find({s->topic, s->instance});
    if (!first_only || it == counts.end()) return;
    const std::size_t n = static_cast<std::size_t>(it->second);
    s->t_s.reserve(n);
    if (s->kind == SeriesKind::kVelocityBody || s->kind == SeriesKind::kVelocityWorld) {
      s->v_mps.reserve(n);
    }
    if (s->kind == SeriesKind::kAttitude || with_q) s->q.reserve(n);
    if (s->kind == SeriesKind::kImu) {
      s->f_mps2.reserve(n);
      s->w_rps.reserve(n);
    }
  }
};

class ByteSource;

// ReadLog() for SelectVelocity(): the same contents as far as the selection
// can tell. A ULog, DataFlash, ROS 1 bag or MCAP regular file is read in
// two passes in blocks (the file is never held whole): the first keeps one
// sample per series and picks what the selection uses (the velocity, its
// attitude, the IMU channel's IMU and attitude), the second keeps every
// sample of those only. Other formats and pipes are read as ReadLog() reads
// them.
Status ReadLogForSelection(const LogInput& input, const ReadOptions& options,
                           LogContents* contents);

// Whether ReadLogForSelection reads `input` in blocks in two passes (a
// regular ULog, DataFlash, ROS 1 bag or MCAP file, not a pipe).
bool ReadsForSelectionInBlocks(const LogInput& input);
// Its pass 1: opens the file into `*source` and parses it keeping one
// sample per series (SampleFilter::first_only) into `first`.
Status ParseFirstPass(const LogInput& input, const ReadOptions& options,
                      std::unique_ptr<ByteSource>* source, LogContents* first);
// Its pass 2 over the same source, keeping what `filter` asks for.
Status ParseSecondPass(const LogInput& input, const ReadOptions& options,
                       const SampleFilter& filter, ByteSource* source,
                       LogContents* contents);

// Per-format parsers of a whole file in memory.
Status ParseULog(std::string_view data, const std::string& name,
                 const ReadOptions& options, LogContents* contents);
// The same from a ByteSource (a file read in blocks), keeping the samples
// `filter` asks for.
Status ParseULog(ByteSource* source, const std::string& name,
                 const ReadOptions& options, const SampleFilter& filter,
                 LogContents* contents);
Status ParseDataFlash(std::string_view data, const std::string& name,
                      const ReadOptions& options, LogContents* contents);
Status ParseDataFlash(ByteSource* source, const std::string& name,
                      const ReadOptions& options, const SampleFilter& filter,
                      LogContents* contents);
Status ParseRos1Bag(std::string_view data, const std::string& name,
                    const ReadOptions& options, LogContents* contents);
Status ParseMcap(std::string_view data, const std::string& name,
                 const ReadOptions& options, LogContents* contents);
Status ParseRos1Bag(ByteSource* source, const std::string& name,
                    const ReadOptions& options, const SampleFilter& filter,
                    LogContents* contents);
Status ParseMcap(ByteSource* source, const std::string& name,
                 const ReadOptions& options, const SampleFilter& filter,
                 LogContents* contents);
Status ParseTextLog(std::string_view data, LogFormat format,
                    const std::string& name, const ReadOptions& options,
                    LogContents* contents);
Status ReadRos2Db3(const std::string& path, const ReadOptions& options,
                   LogContents* contents);
Status ParseDb3Buffer(std::string_view data, const std::string& name,
                      const ReadOptions& options, LogContents* contents);
Status ReadRos2BagDir(const std::string& path, const ReadOptions& options,
                      LogContents* contents);

// ROS message decoding, shared by ROS 1 (little-endian, no alignment) and
// ROS 2 CDR (4-byte encapsulation header, aligned). What a decoded message
// gives.
struct RosSample {
  double stamp_s = 0.0;
  bool has_stamp = false;
  Vector3 v{0, 0, 0};
  Vector3 p{0, 0, 0};
  Quaternion q{1, 0, 0, 0};
  // sensor_msgs/Imu: linear acceleration (m/s^2) and angular velocity
  // (rad/s).
  Vector3 f{0, 0, 0};
  Vector3 w{0, 0, 0};
  std::string frame_id, child_frame_id;
};

// The kind of a ROS message type name, ROS 1 ("nav_msgs/Odometry") or ROS 2
// ("nav_msgs/msg/Odometry").
enum class RosType {
  kOther, kOdometry, kTwistStamped, kTwistWithCovarianceStamped,
  kPoseStamped, kPoseWithCovarianceStamped, kImu,
};
RosType RosTypeOf(std::string_view type_name);
SeriesKind SeriesKindOf(RosType type);

// Decodes `data` as `type`; ROS 1 serialisation when `cdr` is false, else
// CDR with its encapsulation header. Returns false with `why` on bad bytes.
bool DecodeRosMessage(std::string_view data, RosType type, bool cdr,
                      RosSample* sample, std::string* why);

// Adds one decoded ROS sample to `builder` (time: header stamp if nonzero,
// else `record_time_s`).
void AddRosSample(const RosSample& sample, RosType type, double record_time_s,
                  SeriesBuilder* builder);

// Chooses the series of `contents` that `options` asks for (or the default
// one, velocity_selection.cc); on success `*chosen` is set and `*why` says
// how it was chosen (empty when asked by name). The error lists the
// candidates with the flags that select them.
Status ChooseSeries(const LogContents& contents, const ReadOptions& options,
                    const Series** chosen, std::string* why);

// Adds the IMU channel's columns to `stream`, read from `velocity` (the
// series of `contents` it was made from), as SelectVelocity describes.
Status AttachImuChannel(const LogContents& contents, const ReadOptions& options,
                        const Series& velocity, VelocityStream* stream,
                        std::vector<std::string>* notes);

// AttachImuChannel's decision for a log streamed (issue 17,
// readers/STREAMING.md), made in bounded memory from the IMU's and the
// attitude's samples seen once in log order and the first and last kept
// velocity stamps: the IMU's interval counts (its median rate before and
// after the gaps at its ends are cut), its samples within kEdgeS of either
// end, its count, and the first and last usable attitude stamps. It tells
// exactly when the default channel goes off before its attitude at each
// stamp is needed (too few IMU samples, no stretch without gaps, no usable
// attitude, velocity samples outside the span of both) and gives that
// path's notes; a channel that would go on (or off later, on a check that
// reads every interval) is left to the whole path, as are an IMU or an
// attitude out of time order and a clock of too many distinct intervals.
class ImuChannelSummary {
 public:
  // `velocity`, `choice` (SelectImu of it, the default choice, not off) and
  // `contents` (pass 1's) must outlive the summary.
  ImuChannelSummary(const LogContents& contents, const Series& velocity,
                    const ImuChoice& choice);
  ~ImuChannelSummary();
  // Whether `s` (of a later pass) is the IMU or the channel's attitude.
  bool IsImu(const Series& s) const;
  bool IsAttitude(const Series& s) const;
  // Take the next samples of the IMU or the attitude, in log order.
  void TakeImu(const Series& s);
  void TakeAttitude(const Series& s);
  // After the last sample, with the first and last kept velocity stamps
  // and their count: empty when the channel goes off (then lo_s() and
  // hi_s() bound the span it covers), else why the whole path is needed.
  std::string Decide(double first_kept_s, double last_kept_s, std::size_t kept);
  double lo_s() const;
  double hi_s() const;
  // The notes AttachImuChannel gives, after Decide gave empty: `kept`
  // velocity samples, `below_lo` of them before lo_s(), `above_hi` after
  // hi_s().
  void Notes(std::size_t kept, std::size_t below_lo, std::size_t above_hi,
             std::vector<std::string>* notes) const;
  // Where Decide found the channel on: a further pass gives the IMU, the
  // attitude and the kept velocity stamps again (CheckImu, CheckAttitude,
  // CheckKept, in log order), which check, one interval at a time, what
  // AttachImuChannel and ResampleImuToStamps check over whole series (the
  // attitude gap around each stamp; the IMU's values, rate and gaps).
  // FinishCheck after the last: empty when Notes can give the whole
  // path's notes (the channel on, or off on the first failed check), else
  // why the whole path is needed. The IMU columns are not made: for a
  // reader that does not use them.
  void CheckImu(const Series& s);
  void CheckAttitude(const Series& s);
  void CheckKept(const VelocityStream& chunk);
  std::string FinishCheck();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// Text of an offset for messages ("offset 1234").
inline std::string At(std::uint64_t offset) {
  return "offset " + std::to_string(offset);
}

}  // namespace lostplot::readers::internal
