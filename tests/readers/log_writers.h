// Writers of small logs in every binary format the readers take, built from
// the same published specifications, for round-trip tests, fuzz seeds and
// the benchmark. Header-only; compressed chunks (lz4, zstd, bz2) are written
// only where LOSTPLOT_WRITERS_COMPRESSION is defined and the libraries are
// linked. These writers favour clarity over speed and never validate input.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#ifdef LOSTPLOT_WRITERS_COMPRESSION
#include <bzlib.h>
#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>
#endif

namespace lostplot::test {

// Appends the little-endian bytes of `value` to `out`.
template <typename T>
void Put(std::string* out, T value) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  out->append(b, sizeof(T));
}

// ---------------------------------------------------------------- ULog ----
// A ULog writer: header, then messages framed by uint16 size, uint8 type.
class ULogWriter {
 public:
  explicit ULogWriter(bool appended_flag = false, std::uint64_t appended_at = 0) {
    data_.append("ULog\x01\x12\x35", 7);
    data_.push_back('\x01');
    Put<std::uint64_t>(&data_, 1000);
    std::string flags(40, '\0');
    if (appended_flag) {
      flags[8] = 1;
      std::memcpy(&flags[16], &appended_at, 8);
    }
    Message('B', flags);
  }
  void Message(char type, const std::string& body) {
    Put<std::uint16_t>(&data_, static_cast<std::uint16_t>(body.size()));
    data_.push_back(type);
    data_ += body;
  }
  void Format(const std::string& text) { Message('F', text); }
  void Subscribe(std::uint8_t multi_id, std::uint16_t msg_id, const std::string& name) {
    std::string b;
    Put(&b, multi_id);
    Put(&b, msg_id);
    Message('A', b + name);
  }
  void Data(std::uint16_t msg_id, const std::string& payload) {
    std::string b;
    Put(&b, msg_id);
    Message('D', b + payload);
  }
  void Log(std::uint64_t t_us, const std::string& text) {
    std::string b;
    Put<std::uint8_t>(&b, '6');
    Put(&b, t_us);
    Message('L', b + text);
  }
  void Dropout(std::uint16_t ms) {
    std::string b;
    Put(&b, ms);
    Message('O', b);
  }
  void Sync() { Message('S', std::string("\x2F\x73\x13\x20\x25\x0C\xBB\x12", 8)); }
  std::string& data() { return data_; }

  // The formats the tests use.
  static constexpr const char* kLocalPosition =
      "vehicle_local_position:uint64_t timestamp;float x;float y;float z;"
      "float vx;float vy;float vz;bool xy_valid;uint8_t[3] _padding0;";
  static constexpr const char* kAttitude =
      "vehicle_attitude:uint64_t timestamp;float[4] q;";
  static constexpr const char* kOdometry =
      "vehicle_odometry:uint64_t timestamp;uint64_t timestamp_sample;"
      "float[3] position;float[4] q;float[3] velocity;float[3] angular_velocity;"
      "uint8_t pose_frame;uint8_t velocity_frame;uint8_t[6] _padding0;";
  static std::string LocalPosition(std::uint64_t t_us, float vx, float vy, float vz) {
    std::string p;
    Put(&p, t_us);
    for (float v : {0.f, 0.f, 0.f, vx, vy, vz}) Put(&p, v);
    p.push_back(1);  // The trailing padding is left out, as PX4 does.
    return p;
  }
  static std::string Attitude(std::uint64_t t_us, const std::array<float, 4>& q) {
    std::string p;
    Put(&p, t_us);
    for (float v : q) Put(&p, v);
    return p;
  }
  static std::string Odometry(std::uint64_t t_us, const std::array<float, 4>& q,
                              const std::array<float, 3>& v, std::uint8_t velocity_frame) {
    std::string p;
    Put(&p, t_us);
    Put(&p, t_us);
    for (int i = 0; i < 3; ++i) Put(&p, 0.f);
    for (float x : q) Put(&p, x);
    for (float x : v) Put(&p, x);
    for (int i = 0; i < 3; ++i) Put(&p, 0.f);
    Put<std::uint8_t>(&p, 1);
    Put(&p, velocity_frame);
    return p;
  }

 private:
  std::string data_;
};

// ----------------------------------------------------------- DataFlash ----
class DataFlashWriter {
 public:
  DataFlashWriter() {
    Fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  }
  void Fmt(std::uint8_t type, std::uint8_t length, const std::string& name,
           const std::string& format, const std::string& columns) {
    std::string p;
    Put(&p, type);
    Put(&p, length);
    p += Fixed(name, 4) + Fixed(format, 16) + Fixed(columns, 64);
    Message(128, p);
  }
  void Message(std::uint8_t type, const std::string& payload) {
    data_.push_back('\xA3');
    data_.push_back('\x95');
    data_.push_back(static_cast<char>(type));
    data_ += payload;
  }
  static std::string Fixed(const std::string& s, std::size_t n) {
    std::string out = s.substr(0, n);
    out.resize(n, '\0');
    return out;
  }
  // XKF1 as ArduCopter 4.5 logs it: QBccCfffffffccce.
  static constexpr std::uint8_t kXkf1 = 200;
  static constexpr std::uint8_t kMsg = 201;
  void DefineXkf1AndMsg() {
    Fmt(kXkf1, 3 + 8 + 1 + 2 + 2 + 2 + 4 * 7 + 2 * 3 + 4, "XKF1", "QBccCfffffffccce",
        "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH");
    Fmt(kMsg, 3 + 8 + 64, "MSG", "QZ", "TimeUS,Message");
  }
  static std::string Xkf1(std::uint64_t t_us, std::uint8_t core, double roll_deg,
                          double pitch_deg, double yaw_deg, float vn, float ve, float vd) {
    std::string p;
    Put(&p, t_us);
    Put(&p, core);
    Put(&p, static_cast<std::int16_t>(roll_deg * 100));
    Put(&p, static_cast<std::int16_t>(pitch_deg * 100));
    Put(&p, static_cast<std::uint16_t>(yaw_deg * 100));
    for (float v : {vn, ve, vd, 0.f, 0.f, 0.f, 0.f}) Put(&p, v);
    for (int i = 0; i < 3; ++i) Put<std::int16_t>(&p, 0);
    Put<float>(&p, 0.f);
    return p;
  }
  static std::string Msg(std::uint64_t t_us, const std::string& text) {
    std::string p;
    Put(&p, t_us);
    return p + Fixed(text, 64);
  }
  std::string& data() { return data_; }

 private:
  std::string data_;
};

// ------------------------------------------------- ROS message payloads ----
// A ROS message held as plain values; serialised as ROS 1 or as CDR.
struct RosMessage {
  std::uint32_t sec = 0, nsec = 0;
  std::string frame_id = "odom", child_frame_id = "base_link";
  std::array<double, 3> p{0, 0, 0};
  std::array<double, 4> q_xyzw{0, 0, 0, 1};
  std::array<double, 3> v{0, 0, 0};
};

enum class RosKind { kOdometry, kTwistStamped, kPoseStamped };

inline std::string Ros1Serialize(const RosMessage& m, RosKind kind) {
  std::string out;
  auto str = [&](const std::string& s) {
    Put<std::uint32_t>(&out, static_cast<std::uint32_t>(s.size()));
    out += s;
  };
  Put<std::uint32_t>(&out, 7);
  Put(&out, m.sec);
  Put(&out, m.nsec);
  str(m.frame_id);
  if (kind == RosKind::kOdometry) str(m.child_frame_id);
  if (kind != RosKind::kTwistStamped) {
    for (double x : m.p) Put(&out, x);
    for (double x : m.q_xyzw) Put(&out, x);
  }
  if (kind == RosKind::kOdometry) for (int i = 0; i < 36; ++i) Put(&out, 0.0);
  if (kind != RosKind::kPoseStamped) {
    for (double x : m.v) Put(&out, x);
    for (int i = 0; i < 3; ++i) Put(&out, 0.0);
  }
  if (kind == RosKind::kOdometry) for (int i = 0; i < 36; ++i) Put(&out, 0.0);
  return out;
}

// CDR little-endian with the encapsulation header 00 01 00 00; alignment is
// counted from the end of that header.
inline std::string CdrSerialize(const RosMessage& m, RosKind kind) {
  std::string body;
  auto align = [&](std::size_t n) { while (body.size() % n) body.push_back('\0'); };
  auto u32 = [&](std::uint32_t x) { align(4); Put(&body, x); };
  auto f64 = [&](double x) { align(8); Put(&body, x); };
  auto str = [&](const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    body += s;
    body.push_back('\0');
  };
  u32(m.sec);
  u32(m.nsec);
  str(m.frame_id);
  if (kind == RosKind::kOdometry) str(m.child_frame_id);
  if (kind != RosKind::kTwistStamped) {
    for (double x : m.p) f64(x);
    for (double x : m.q_xyzw) f64(x);
  }
  if (kind == RosKind::kOdometry) for (int i = 0; i < 36; ++i) f64(0.0);
  if (kind != RosKind::kPoseStamped) {
    for (double x : m.v) f64(x);
    for (int i = 0; i < 3; ++i) f64(0.0);
  }
  if (kind == RosKind::kOdometry) for (int i = 0; i < 36; ++i) f64(0.0);
  return std::string("\x00\x01\x00\x00", 4) + body;
}

inline const char* Ros1TypeName(RosKind kind) {
  switch (kind) {
    case RosKind::kOdometry: return "nav_msgs/Odometry";
    case RosKind::kTwistStamped: return "geometry_msgs/TwistStamped";
    case RosKind::kPoseStamped: return "geometry_msgs/PoseStamped";
  }
  return "";
}
inline std::string Ros2TypeName(RosKind kind) {
  std::string name = Ros1TypeName(kind);
  return name.insert(name.find('/'), "/msg");
}

// Compresses `in` with "lz4" (frame), "zstd" or "bz2"; "" or "none": as is.
inline std::string Compress(const std::string& in, const std::string& method) {
#ifdef LOSTPLOT_WRITERS_COMPRESSION
  if (method == "lz4") {
    std::string out(LZ4F_compressFrameBound(in.size(), nullptr), '\0');
    out.resize(LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), nullptr));
    return out;
  }
  if (method == "zstd") {
    std::string out(ZSTD_compressBound(in.size()), '\0');
    out.resize(ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3));
    return out;
  }
  if (method == "bz2") {
    unsigned int n = static_cast<unsigned int>(in.size() * 1.02 + 600);
    std::string out(n, '\0');
    BZ2_bzBuffToBuffCompress(out.data(), &n, const_cast<char*>(in.data()),
                             static_cast<unsigned int>(in.size()), 9, 0, 0);
    out.resize(n);
    return out;
  }
#endif
  (void)method;
  return in;
}

// ------------------------------------------------------------ ROS 1 bag ----
// A bag 2.0 writer: header record, then chunks of connection and message
// records, then the connection records again (no index).
class BagWriter {
 public:
  explicit BagWriter(std::string compression = "none") : compression_(std::move(compression)) {}
  // Adds a connection; returns its id.
  std::uint32_t Connection(const std::string& topic, const std::string& type) {
    const std::uint32_t id = static_cast<std::uint32_t>(connections_.size());
    std::string header = Field("op", std::string(1, '\x07')) + Field("conn", Bytes(id)) +
                         Field("topic", topic);
    std::string data = Field("topic", topic) + Field("type", type) +
                       Field("md5sum", "*") + Field("message_definition", "");
    connections_.push_back(Record(header, data));
    chunk_ += connections_.back();
    return id;
  }
  void Message(std::uint32_t conn, std::uint32_t sec, std::uint32_t nsec,
               const std::string& data) {
    const std::uint64_t time = static_cast<std::uint64_t>(nsec) << 32 | sec;
    chunk_ += Record(Field("op", std::string(1, '\x02')) + Field("conn", Bytes(conn)) +
                         Field("time", Bytes(time)),
                     data);
  }
  // Closes the current chunk (if any messages) and starts another.
  void FlushChunk() {
    if (chunk_.empty()) return;
    body_ += Record(Field("op", std::string(1, '\x05')) +
                        Field("compression", compression_) +
                        Field("size", Bytes(static_cast<std::uint32_t>(chunk_.size()))),
                    Compress(chunk_, compression_));
    chunk_.clear();
    ++chunks_;
  }
  std::string Finish() {
    FlushChunk();
    std::string out = "#ROSBAG V2.0\n";
    std::string header = Field("op", std::string(1, '\x03')) +
                         Field("index_pos", Bytes<std::uint64_t>(0)) +
                         Field("conn_count", Bytes(static_cast<std::uint32_t>(connections_.size()))) +
                         Field("chunk_count", Bytes(chunks_));
    // The bag header record is padded to 4096 bytes, as rosbag does.
    out += Record(header, std::string(4096 - 8 - header.size(), ' '));
    out += body_;
    for (const std::string& c : connections_) out += c;
    return out;
  }
  template <typename T>
  static std::string Bytes(T v) {
    std::string s;
    Put(&s, v);
    return s;
  }
  static std::string Field(const std::string& name, const std::string& value) {
    std::string s;
    Put<std::uint32_t>(&s, static_cast<std::uint32_t>(name.size() + 1 + value.size()));
    return s + name + "=" + value;
  }
  static std::string Record(const std::string& header, const std::string& data) {
    std::string s;
    Put<std::uint32_t>(&s, static_cast<std::uint32_t>(header.size()));
    s += header;
    Put<std::uint32_t>(&s, static_cast<std::uint32_t>(data.size()));
    return s + data;
  }

 private:
  std::string compression_;
  std::vector<std::string> connections_;
  std::string chunk_, body_;
  std::uint32_t chunks_ = 0;
};

// ----------------------------------------------------------------- MCAP ----
class McapWriter {
 public:
  explicit McapWriter(std::string compression = "") : compression_(std::move(compression)) {
    out_.append("\x89MCAP0\r\n", 8);
    Record(&out_, 0x01, Str("ros2") + Str("lostplot-test"));
  }
  std::uint16_t Channel(const std::string& topic, const std::string& type,
                        const std::string& encoding = "cdr") {
    const std::uint16_t id = next_id_++;
    std::string schema;
    Put(&schema, id);
    schema += Str(type) + Str("ros2msg");
    Put<std::uint32_t>(&schema, 0);
    Record(&chunk_, 0x03, schema);
    std::string channel;
    Put(&channel, id);
    Put(&channel, id);
    channel += Str(topic) + Str(encoding);
    Put<std::uint32_t>(&channel, 0);
    Record(&chunk_, 0x04, channel);
    return id;
  }
  void Message(std::uint16_t channel, std::uint64_t log_time_ns, const std::string& data) {
    std::string m;
    Put(&m, channel);
    Put<std::uint32_t>(&m, 0);
    Put(&m, log_time_ns);
    Put(&m, log_time_ns);
    Record(&chunk_, 0x05, m + data);
  }
  void FlushChunk() {
    if (chunk_.empty()) return;
    std::string c;
    Put<std::uint64_t>(&c, 0);
    Put<std::uint64_t>(&c, 0);
    Put<std::uint64_t>(&c, chunk_.size());
#ifdef LOSTPLOT_WRITERS_COMPRESSION
    Put<std::uint32_t>(&c, static_cast<std::uint32_t>(crc32(
        crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(chunk_.data()),
        static_cast<uInt>(chunk_.size()))));
#else
    Put<std::uint32_t>(&c, 0);  // No CRC.
#endif
    c += Str(compression_);
    const std::string records = Compress(chunk_, compression_);
    Put<std::uint64_t>(&c, records.size());
    c += records;
    Record(&out_, 0x06, c);
    chunk_.clear();
  }
  std::string Finish() {
    FlushChunk();
    Record(&out_, 0x0F, std::string(4, '\0'));
    std::string footer(20, '\0');
    Record(&out_, 0x02, footer);
    out_.append("\x89MCAP0\r\n", 8);
    return out_;
  }
  static std::string Str(const std::string& s) {
    std::string out;
    Put<std::uint32_t>(&out, static_cast<std::uint32_t>(s.size()));
    return out + s;
  }
  static void Record(std::string* out, std::uint8_t op, const std::string& body) {
    out->push_back(static_cast<char>(op));
    Put<std::uint64_t>(out, body.size());
    *out += body;
  }

 private:
  std::string compression_;
  std::string out_, chunk_;
  std::uint16_t next_id_ = 1;
};

}  // namespace lostplot::test
