// Decoding of the ROS message types lostplot reads, in ROS 1 serialisation
// (little-endian, packed, strings as uint32 length + bytes) and in ROS 2 CDR
// (a 4-byte encapsulation header, then primitives aligned to their size
// relative to the end of that header, strings with a terminating NUL).
#include <algorithm>

#include "internal.h"

namespace lostplot::readers::internal {
namespace {

class MessageDecoder {
 public:
  MessageDecoder(std::string_view data, bool cdr) : cdr_(cdr) {
    if (cdr) {
      if (data.size() < 4) {
        ok_ = false;
        why_ = "CDR message of " + std::to_string(data.size()) +
               " bytes has no 4-byte encapsulation header";
        return;
      }
      // Encapsulation: 00 00 CDR_BE, 00 01 CDR_LE (also PL_CDR 00 02/03).
      const unsigned char kind = static_cast<unsigned char>(data[1]);
      if (data[0] != 0 || kind > 3) {
        ok_ = false;
        why_ = "unknown CDR encapsulation";
        return;
      }
      big_endian_ = (kind % 2) == 0;
      data = data.substr(4);
    }
    data_ = data;
  }

  bool ok() const { return ok_; }
  const std::string& why() const { return why_; }
  std::size_t pos() const { return pos_; }

  void Align(std::size_t n) {
    if (!cdr_) return;
    const std::size_t r = pos_ % n;
    if (r != 0) pos_ += n - r;
  }
  template <typename T>
  T Get(const char* what) {
    T value{};
    if (!ok_) return value;
    Align(sizeof(T));
    if (pos_ > data_.size() || data_.size() - pos_ < sizeof(T)) {
      Fail(what);
      return value;
    }
    unsigned char b[sizeof(T)];
    std::memcpy(b, data_.data() + pos_, sizeof(T));
    if (big_endian_) std::reverse(b, b + sizeof(T));
    std::memcpy(&value, b, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  std::string String(const char* what) {
    const std::uint32_t n = Get<std::uint32_t>(what);
    if (!ok_) return {};
    if (data_.size() - pos_ < n) {
      Fail(what);
      return {};
    }
    std::string s(data_.substr(pos_, n));
    pos_ += n;
    if (cdr_ && !s.empty() && s.back() == '\0') s.pop_back();
    return s;
  }
  void Doubles(double* out, int n, const char* what) {
    for (int i = 0; i < n; ++i) out[i] = Get<double>(what);
  }
  void SkipDoubles(int n, const char* what) {
    Align(8);
    if (!ok_) return;
    if (pos_ > data_.size() || (data_.size() - pos_) / 8 < static_cast<std::size_t>(n)) {
      Fail(what);
      return;
    }
    pos_ += 8 * static_cast<std::size_t>(n);
  }

 private:
  void Fail(const char* what) {
    ok_ = false;
    why_ = std::string("message ends inside ") + what + " at byte " +
           std::to_string(pos_) + " of " + std::to_string(data_.size());
  }

  std::string_view data_;
  bool cdr_;
  bool big_endian_ = false;
  bool ok_ = true;
  std::string why_;
  std::size_t pos_ = 0;
};

void DecodeHeader(MessageDecoder* d, bool cdr, RosSample* s) {
  if (!cdr) d->Get<std::uint32_t>("header.seq");
  const std::uint32_t sec = d->Get<std::uint32_t>("header.stamp.sec");
  const std::uint32_t nsec = d->Get<std::uint32_t>("header.stamp.nsec");
  s->stamp_s = (cdr ? static_cast<double>(static_cast<std::int32_t>(sec))
                    : static_cast<double>(sec)) + nsec * 1e-9;
  s->has_stamp = sec != 0 || nsec != 0;
  s->frame_id = d->String("header.frame_id");
}

void DecodePose(MessageDecoder* d, RosSample* s) {
  d->Doubles(s->p.data(), 3, "pose.position");
  double xyzw[4];
  d->Doubles(xyzw, 4, "pose.orientation");
  s->q = {xyzw[3], xyzw[0], xyzw[1], xyzw[2]};
}

}  // namespace

RosType RosTypeOf(std::string_view type_name) {
  // "pkg/Type" (ROS 1) and "pkg/msg/Type" (ROS 2) alike.
  std::string name(type_name);
  const auto msg = name.find("/msg/");
  if (msg != std::string::npos) name.erase(msg, 4);
  if (name == "nav_msgs/Odometry") return RosType::kOdometry;
  if (name == "geometry_msgs/TwistStamped") return RosType::kTwistStamped;
  if (name == "geometry_msgs/TwistWithCovarianceStamped")
    return RosType::kTwistWithCovarianceStamped;
  if (name == "geometry_msgs/PoseStamped") return RosType::kPoseStamped;
  if (name == "geometry_msgs/PoseWithCovarianceStamped")
    return RosType::kPoseWithCovarianceStamped;
  if (name == "sensor_msgs/Imu") return RosType::kImu;
  return RosType::kOther;
}

SeriesKind SeriesKindOf(RosType type) {
  switch (type) {
    case RosType::kOdometry:
    case RosType::kTwistStamped:
    case RosType::kTwistWithCovarianceStamped:
      return SeriesKind::kVelocityBody;
    case RosType::kPoseStamped:
    case RosType::kPoseWithCovarianceStamped:
      return SeriesKind::kPose;
    case RosType::kImu:
      return SeriesKind::kImu;
    case RosType::kOther:
      break;
  }
  return SeriesKind::kOther;
}

bool DecodeRosMessage(std::string_view data, RosType type, bool cdr,
                      RosSample* sample, std::string* why) {
  MessageDecoder d(data, cdr);
  if (!d.ok()) {
    *why = d.why();
    return false;
  }
  DecodeHeader(&d, cdr, sample);
  switch (type) {
    case RosType::kOdometry:
      sample->child_frame_id = d.String("child_frame_id");
      DecodePose(&d, sample);
      d.SkipDoubles(36, "pose.covariance");
      d.Doubles(sample->v.data(), 3, "twist.twist.linear");
      d.SkipDoubles(3 + 36, "twist.twist.angular and covariance");
      break;
    case RosType::kTwistStamped:
    case RosType::kTwistWithCovarianceStamped:
      d.Doubles(sample->v.data(), 3, "twist.linear");
      d.SkipDoubles(3, "twist.angular");
      if (type == RosType::kTwistWithCovarianceStamped)
        d.SkipDoubles(36, "twist.covariance");
      break;
    case RosType::kPoseStamped:
      DecodePose(&d, sample);
      break;
    case RosType::kPoseWithCovarianceStamped:
      DecodePose(&d, sample);
      d.SkipDoubles(36, "pose.covariance");
      break;
    case RosType::kImu: {
      double xyzw[4];
      d.Doubles(xyzw, 4, "orientation");
      sample->q = {xyzw[3], xyzw[0], xyzw[1], xyzw[2]};
      d.SkipDoubles(9, "orientation_covariance");
      d.Doubles(sample->w.data(), 3, "angular_velocity");
      d.SkipDoubles(9, "angular_velocity_covariance");
      d.Doubles(sample->f.data(), 3, "linear_acceleration");
      d.SkipDoubles(9, "linear_acceleration_covariance");
      break;
    }
    case RosType::kOther:
      *why = "not a type lostplot decodes";
      return false;
  }
  if (!d.ok()) {
    *why = d.why();
    return false;
  }
  return true;
}

void AddRosSample(const RosSample& sample, RosType type, double record_time_s,
                  SeriesBuilder* builder) {
  const double t_s = sample.has_stamp ? sample.stamp_s : record_time_s;
  Series& s = builder->series;
  s.t_s.push_back(t_s);
  if (SeriesKindOf(type) == SeriesKind::kPose ||
      type == RosType::kOdometry) {
    s.p_m.push_back(sample.p);
    s.q.push_back(sample.q);
  }
  if (type == RosType::kImu) {
    s.f_mps2.push_back(sample.f);
    s.w_rps.push_back(sample.w);
  }
  if (SeriesKindOf(type) == SeriesKind::kVelocityBody) {
    s.v_mps.push_back(sample.v);
    if (s.frame.empty()) {
      s.frame = type == RosType::kOdometry ? sample.child_frame_id : sample.frame_id;
    }
  } else if (s.frame.empty()) {
    s.frame = sample.frame_id;
  }
}

}  // namespace lostplot::readers::internal
