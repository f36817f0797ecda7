// PX4 ULog reader, written from the published format specification
// (docs.px4.io, "ULog File Format"): a 16-byte header, a definitions section
// (flag bits 'B', formats 'F', info 'I'/'M', parameters 'P'/'Q') and a data
// section (subscriptions 'A'/'R', data 'D', logged strings 'L'/'C', sync 'S',
// dropouts 'O'), each message framed by uint16 size and uint8 type.
#include <algorithm>
#include <map>
#include <memory>
#include <unordered_map>

#include "byte_source.h"
#include "internal.h"

namespace lostplot::readers::internal {
namespace {

constexpr unsigned char kMagic[7] = {'U', 'L', 'o', 'g', 0x01, 0x12, 0x35};
constexpr unsigned char kSync[8] = {0x2F, 0x73, 0x13, 0x20,
                                    0x25, 0x0C, 0xBB, 0x12};
constexpr int kMaxNesting = 8;

// A field of a format, with its place in the message.
struct Field {
  std::string type;  // Base type without the array suffix.
  std::string name;
  int array_length = 1;  // 1 for a scalar.
  std::size_t offset = 0;
  std::size_t element_size = 0;
};

struct Format {
  std::string name;
  std::vector<Field> fields;
  std::size_t size = 0;
  bool laid_out = false;
  bool in_progress = false;
};

std::size_t BaseTypeSize(std::string_view type) {
  if (type == "int8_t" || type == "uint8_t" || type == "bool" || type == "char")
    return 1;
  if (type == "int16_t" || type == "uint16_t") return 2;
  if (type == "int32_t" || type == "uint32_t" || type == "float") return 4;
  if (type == "int64_t" || type == "uint64_t" || type == "double") return 8;
  return 0;
}

// Parses "name:type field;type field[;]" into `format` (no layout yet).
bool ParseFormatText(std::string_view text, Format* format, std::string* why) {
  const auto colon = text.find(':');
  if (colon == std::string_view::npos || colon == 0) {
    *why = "format without 'name:'";
    return false;
  }
  format->name = std::string(text.substr(0, colon));
  std::string_view rest = text.substr(colon + 1);
  while (!rest.empty()) {
    const auto semi = rest.find(';');
    std::string_view item = rest.substr(0, semi);
    rest = semi == std::string_view::npos ? std::string_view() : rest.substr(semi + 1);
    if (item.empty()) continue;
    const auto space = item.find(' ');
    if (space == std::string_view::npos || space == 0 || space + 1 >= item.size()) {
      *why = "field '" + std::string(item) + "' is not 'type name'";
      return false;
    }
    Field field;
    std::string_view type = item.substr(0, space);
    field.name = std::string(item.substr(space + 1));
    const auto bracket = type.find('[');
    if (bracket != std::string_view::npos) {
      if (type.back() != ']') {
        *why = "bad array type '" + std::string(type) + "'";
        return false;
      }
      const std::string_view digits = type.substr(bracket + 1, type.size() - bracket - 2);
      long n = 0;
      if (digits.empty() || digits.size() > 6) {
        *why = "bad array length in '" + std::string(type) + "'";
        return false;
      }
      for (char c : digits) {
        if (c < '0' || c > '9') {
          *why = "bad array length in '" + std::string(type) + "'";
          return false;
        }
        n = n * 10 + (c - '0');
      }
      if (n <= 0) {
        *why = "bad array length in '" + std::string(type) + "'";
        return false;
      }
      field.array_length = static_cast<int>(n);
      type = type.substr(0, bracket);
    }
    field.type = std::string(type);
    format->fields.push_back(std::move(field));
  }
  return true;
}

struct Subscription;

class ULogParser {
 public:
  ULogParser(ByteSource* source, const std::string& name,
             const ReadOptions& options, const SampleFilter& filter,
             LogContents* contents)
      : source_(*source), name_(name), options_(options), filter_(filter),
        contents_(contents) {}

  Status Parse();

 private:
  Status Error(std::uint64_t offset, const std::string& what) const {
    return Status::Input(name_ + ": ULog " + At(offset) + ": " + what);
  }
  bool LayOut(Format* format, int depth, std::string* why);
  const Field* FindField(const Format& format, std::string_view name) const;
  Status OnFormat(std::string_view body, std::uint64_t offset);
  Status OnSubscribe(std::string_view body, std::uint64_t offset);
  void OnData(std::string_view body, std::uint64_t offset);
  void Prepare(Subscription* sub);

  ByteSource& source_;
  const std::string& name_;
  const ReadOptions& options_;
  const SampleFilter& filter_;
  LogContents* contents_;
  std::map<std::string, Format> formats_;
  std::vector<SeriesBuilder> builders_;
  // Per builder: whether all its decoded samples are kept (SampleFilter).
  std::vector<bool> keep_all_;
  std::map<std::pair<std::string, int>, int> builder_of_;
  std::vector<std::unique_ptr<Subscription>> subscriptions_;
  std::vector<int> sub_of_msg_id_ = std::vector<int>(65536, -1);
  std::uint64_t skipped_data_ = 0, bad_samples_ = 0, unknown_frame_ = 0;
  std::uint64_t dropouts_ = 0, dropout_ms_ = 0;
};

// What to decode from the data of one subscription.
struct Subscription {
  int builder = -1;
  const Format* format = nullptr;
  enum class Decode { kNone, kLocalPosition, kAttitude, kOdometry, kImu } decode =
      Decode::kNone;
  bool prepared = false;
  std::size_t t_off = 0;
  std::size_t v_off[3] = {0, 0, 0};
  std::size_t q_off = 0;
  std::size_t frame_off = 0;
  std::size_t gyro_off = 0, accel_off = 0;  // sensor_combined.
  bool new_odometry = false;  // velocity_frame codes of PX4 v1.14 and later.
  std::size_t min_size = 0;   // Bytes needed to decode.
};

bool ULogParser::LayOut(Format* format, int depth, std::string* why) {
  if (format->laid_out) return true;
  if (format->in_progress || depth > kMaxNesting) {
    *why = "format '" + format->name + "' nests itself or too deeply";
    return false;
  }
  format->in_progress = true;
  std::size_t offset = 0;
  for (Field& field : format->fields) {
    std::size_t size = BaseTypeSize(field.type);
    if (size == 0) {
      auto it = formats_.find(field.type);
      if (it == formats_.end()) {
        *why = "format '" + format->name + "' field '" + field.name +
               "' has unknown type '" + field.type + "'";
        format->in_progress = false;
        return false;
      }
      if (!LayOut(&it->second, depth + 1, why)) {
        format->in_progress = false;
        return false;
      }
      size = it->second.size;
    }
    field.offset = offset;
    field.element_size = size;
    const std::size_t total = size * static_cast<std::size_t>(field.array_length);
    if (total > 65535 || offset + total > 65535) {
      *why = "format '" + format->name + "' is larger than a ULog message";
      format->in_progress = false;
      return false;
    }
    offset += total;
  }
  format->size = offset;
  format->laid_out = true;
  format->in_progress = false;
  return true;
}

const Field* ULogParser::FindField(const Format& format,
                                   std::string_view name) const {
  for (const Field& f : format.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

Status ULogParser::OnFormat(std::string_view body, std::uint64_t offset) {
  Format format;
  std::string why;
  if (!ParseFormatText(body, &format, &why)) {
    return Error(offset, "bad format message: " + why + "; expected "
                 "'name:type field;...'");
  }
  formats_[format.name] = std::move(format);
  return Status::Ok();
}

Status ULogParser::OnSubscribe(std::string_view body, std::uint64_t offset) {
  ByteCursor c(body);
  std::uint8_t multi_id;
  std::uint16_t msg_id;
  if (!c.Read(&multi_id) || !c.Read(&msg_id) || c.remaining() == 0) {
    return Error(offset, "subscription message of " + std::to_string(body.size()) +
                 " bytes; expected multi_id, msg_id and a name");
  }
  std::string topic(body.substr(3));
  auto it = formats_.find(topic);
  if (it == formats_.end()) {
    return Error(offset, "subscription to '" + topic +
                 "' whose format was never defined");
  }
  std::string why;
  if (!LayOut(&it->second, 0, &why)) return Error(offset, why);
  const std::pair<std::string, int> key(topic, multi_id);
  auto found = builder_of_.find(key);
  int index;
  if (found == builder_of_.end()) {
    index = static_cast<int>(builders_.size());
    builder_of_[key] = index;
    builders_.emplace_back();
    Series& s = builders_.back().series;
    s.topic = topic;
    s.type = topic;
    s.instance = multi_id;
    keep_all_.push_back(filter_.KeepsAll(topic, multi_id));
  } else {
    index = found->second;
  }
  auto sub = std::make_unique<Subscription>();
  sub->builder = index;
  sub->format = &it->second;
  Prepare(sub.get());
  if (found == builder_of_.end() && keep_all_[index]) {
    filter_.Reserve(&builders_[index].series, false);
  }
  sub_of_msg_id_[msg_id] = static_cast<int>(subscriptions_.size());
  subscriptions_.push_back(std::move(sub));
  return Status::Ok();
}

// Decides what to decode from a subscription's format, by its field names.
void ULogParser::Prepare(Subscription* sub) {
  const Format& f = *sub->format;
  Series& s = builders_[sub->builder].series;
  const Field* t = FindField(f, "timestamp");
  if (t == nullptr || t->type != "uint64_t") return;
  sub->t_off = t->offset;
  auto float_at = [&](const char* name, int length, std::size_t* off) {
    const Field* field = FindField(f, name);
    if (field == nullptr || field->type != "float" ||
        field->array_length != length) {
      return false;
    }
    *off = field->offset;
    return true;
  };
  auto need = [&](std::size_t end) { sub->min_size = std::max(sub->min_size, end); };
  need(sub->t_off + 8);
  const bool has_q = float_at("q", 4, &sub->q_off);
  const Field* vframe = FindField(f, "velocity_frame");
  std::size_t vel = 0;
  const bool has_velocity_array = float_at("velocity", 3, &vel);
  const bool has_vxyz = float_at("vx", 1, &sub->v_off[0]) &&
                        float_at("vy", 1, &sub->v_off[1]) &&
                        float_at("vz", 1, &sub->v_off[2]);
  if (has_q && vframe != nullptr && vframe->type == "uint8_t" &&
      (has_velocity_array || has_vxyz)) {
    // vehicle_odometry and its kin: velocity in the frame velocity_frame.
    sub->decode = Subscription::Decode::kOdometry;
    if (has_velocity_array) {
      for (int i = 0; i < 3; ++i) sub->v_off[i] = vel + 4 * i;
    }
    sub->new_odometry = FindField(f, "pose_frame") != nullptr;
    sub->frame_off = vframe->offset;
    need(sub->q_off + 16);
    need(sub->frame_off + 1);
    for (auto o : sub->v_off) need(o + 4);
    s.kind = SeriesKind::kVelocityBody;
    s.frame = "FRD body";
    s.note = "velocity_frame per message; world (NED/FRD) velocity rotated "
             "with the message's q";
  } else if (has_vxyz && f.name.find("local_position") != std::string::npos &&
             f.name.find("setpoint") == std::string::npos) {
    // vehicle_local_position and kin: NED velocity, attitude from elsewhere.
    sub->decode = Subscription::Decode::kLocalPosition;
    for (auto o : sub->v_off) need(o + 4);
    s.kind = SeriesKind::kVelocityWorld;
    s.frame = "NED";
    std::string attitude = f.name;
    attitude.replace(attitude.find("local_position"), 14, "attitude");
    s.attitude_topic = formats_.count(attitude) ? attitude : "vehicle_attitude";
  } else if (float_at("gyro_rad", 3, &sub->gyro_off) &&
             float_at("accelerometer_m_s2", 3, &sub->accel_off)) {
    // sensor_combined: the IMU in FRD, stamped with the gyroscope's time
    // (the accelerometer's relative stamp is within a sample of it).
    sub->decode = Subscription::Decode::kImu;
    need(sub->gyro_off + 12);
    need(sub->accel_off + 12);
    s.kind = SeriesKind::kImu;
    s.frame = "FRD";
  } else if (has_q && f.name.find("attitude") != std::string::npos &&
             f.name.find("setpoint") == std::string::npos) {
    sub->decode = Subscription::Decode::kAttitude;
    need(sub->q_off + 16);
    s.kind = SeriesKind::kAttitude;
    s.frame = "NED";
  }
}

float LoadFloat(const char* p) {
  float value;
  std::memcpy(&value, p, 4);
  return value;
}

void ULogParser::OnData(std::string_view body, std::uint64_t offset) {
  (void)offset;
  if (body.size() < 2) {
    ++skipped_data_;
    return;
  }
  std::uint16_t msg_id;
  std::memcpy(&msg_id, body.data(), 2);
  const int index = sub_of_msg_id_[msg_id];
  if (index < 0) {
    ++skipped_data_;
    return;
  }
  const Subscription& sub = *subscriptions_[index];
  const std::string_view payload = body.substr(2);
  SeriesBuilder& b = builders_[sub.builder];
  // Padding at the end of a message may be left out of the log (spec), so
  // only the fields decoded here must be present.
  if (payload.size() < sub.t_off + 8) {
    ++bad_samples_;
    return;
  }
  std::uint64_t time_us;
  std::memcpy(&time_us, payload.data() + sub.t_off, 8);
  const double t_s = static_cast<double>(time_us) * 1e-6;
  b.Count(t_s);
  if (!options_.decode || sub.decode == Subscription::Decode::kNone) return;
  if (payload.size() < sub.min_size) {
    ++bad_samples_;
    return;
  }
  const char* p = payload.data();
  Series& s = b.series;
  // A first pass keeps only a series' first sample (SampleFilter); the
  // checks and counts are made for every message all the same.
  const bool store = keep_all_[sub.builder] || s.t_s.empty();
  auto quaternion = [&]() {
    const char* q = p + sub.q_off;
    return Quaternion{LoadFloat(q), LoadFloat(q + 4), LoadFloat(q + 8),
                      LoadFloat(q + 12)};
  };
  Vector3 v{LoadFloat(p + sub.v_off[0]), LoadFloat(p + sub.v_off[1]),
            LoadFloat(p + sub.v_off[2])};
  switch (sub.decode) {
    case Subscription::Decode::kLocalPosition:
      if (!store) break;
      s.t_s.push_back(t_s);
      s.v_mps.push_back(v);
      break;
    case Subscription::Decode::kAttitude:
      if (!store) break;
      s.t_s.push_back(t_s);
      s.q.push_back(quaternion());
      break;
    case Subscription::Decode::kImu: {
      if (!store) break;
      const char* g = p + sub.gyro_off;
      const char* a = p + sub.accel_off;
      s.t_s.push_back(t_s);
      s.w_rps.push_back({LoadFloat(g), LoadFloat(g + 4), LoadFloat(g + 8)});
      s.f_mps2.push_back({LoadFloat(a), LoadFloat(a + 4), LoadFloat(a + 8)});
      break;
    }
    case Subscription::Decode::kOdometry: {
      const std::uint8_t frame = static_cast<std::uint8_t>(p[sub.frame_off]);
      // PX4 v1.14+: UNKNOWN 0, NED 1, FRD 2, BODY_FRD 3. Before:
      // LOCAL_FRAME_NED 0, LOCAL_FRAME_FRD 1, LOCAL_FRAME_OTHER 2,
      // BODY_FRAME_FRD 3.
      bool body = frame == 3;
      bool world = sub.new_odometry ? (frame == 1 || frame == 2)
                                    : (frame == 0 || frame == 1);
      if (!body && !world) {
        ++unknown_frame_;
        return;
      }
      if (world) {
        const Quaternion q = quaternion();
        if (!std::isfinite(q[0]) || !std::isfinite(q[1]) ||
            !std::isfinite(q[2]) || !std::isfinite(q[3])) {
          ++unknown_frame_;
          return;
        }
        if (store) v = RotateWorldToBody(q, v);
      }
      if (!store) break;
      s.t_s.push_back(t_s);
      s.v_mps.push_back(v);
      break;
    }
    case Subscription::Decode::kNone:
      break;
  }
  if (keep_all_[sub.builder]) filter_.Drain(&s);
}

Status ULogParser::Parse() {
  contents_->format = LogFormat::kULog;
  ByteSource& c = source_;
  c.Seek(0);
  std::string_view header;
  if (!c.Read(16, &header) || std::memcmp(header.data(), kMagic, 7) != 0) {
    return Error(0, c.size() < 16
                        ? "file of " + std::to_string(c.size()) +
                              " bytes is shorter than the 16-byte ULog header"
                        : "no ULog magic; expected 'ULog' 01 12 35");
  }
  bool in_data = false;
  std::vector<std::uint64_t> appended;
  std::size_t next_appended = 0;
  bool first_message = true;
  while (!c.at_end()) {
    const std::uint64_t offset = c.offset();
    // Appended data (flag bits): a message that would run over the next
    // appended offset is cut short by a crash; resume at that offset.
    if (next_appended < appended.size() && offset >= appended[next_appended]) {
      ++next_appended;
    }
    std::uint16_t size = 0;
    std::uint8_t type = 0;
    if (c.remaining() < 3) {
      contents_->notes.push_back(name_ + ": ULog " + At(offset) + ": " +
                                 std::to_string(c.remaining()) +
                                 " trailing bytes, shorter than a message "
                                 "header; ignored");
      break;
    }
    c.Read(&size);
    c.Read(&type);
    if (next_appended < appended.size() &&
        offset + 3 + size > appended[next_appended] && in_data) {
      contents_->notes.push_back(name_ + ": ULog " + At(offset) +
                                 ": message cut by appended data; resumed at "
                                 "offset " + std::to_string(appended[next_appended]));
      c.Seek(appended[next_appended]);
      ++next_appended;
      continue;
    }
    std::string_view body;
    if (!c.Read(size, &body)) {
      if (!in_data) {
        return Error(offset, "truncated definitions: message of type '" +
                     std::string(1, static_cast<char>(type)) + "' needs " +
                     std::to_string(size) + " bytes, " +
                     std::to_string(c.remaining()) + " left");
      }
      contents_->notes.push_back(
          name_ + ": ULog " + At(offset) + ": truncated last message (needs " +
          std::to_string(size) + " bytes, " + std::to_string(c.remaining()) +
          " left); the rest of the file is ignored");
      break;
    }
    if (first_message) {
      first_message = false;
      if (type == 'B') {
        if (size < 40) return Error(offset, "flag bits message shorter than 40 bytes");
        const auto* incompat = reinterpret_cast<const unsigned char*>(body.data() + 8);
        if ((incompat[0] & ~1u) != 0 ||
            std::any_of(incompat + 1, incompat + 8, [](unsigned char b) { return b != 0; })) {
          return Error(offset, "unknown incompatible flag bits; this ULog needs "
                       "a newer reader");
        }
        if (incompat[0] & 1u) {
          for (int i = 0; i < 3; ++i) {
            std::uint64_t a;
            std::memcpy(&a, body.data() + 16 + 8 * i, 8);
            if (a != 0 && a <= c.size()) appended.push_back(a);
          }
          std::sort(appended.begin(), appended.end());
          if (!appended.empty()) {
            contents_->notes.push_back(name_ + ": ULog has appended data at " +
                                       At(appended[0]));
          }
        }
        continue;
      }
    }
    Status status;
    switch (type) {
      case 'F':
        status = OnFormat(body, offset);
        break;
      case 'A':
        in_data = true;
        status = OnSubscribe(body, offset);
        break;
      case 'D':
        in_data = true;
        OnData(body, offset);
        break;
      case 'L':
      case 'C': {
        const std::size_t head = type == 'L' ? 9 : 11;
        if (body.size() >= head) {
          std::uint64_t t_us;
          std::memcpy(&t_us, body.data() + head - 8, 8);
          contents_->texts.push_back(
              {static_cast<double>(t_us) * 1e-6, std::string(body.substr(head))});
        }
        break;
      }
      case 'O':
        if (body.size() >= 2) {
          std::uint16_t ms;
          std::memcpy(&ms, body.data(), 2);
          ++dropouts_;
          dropout_ms_ += ms;
        }
        break;
      case 'R': case 'S': case 'I': case 'M': case 'P': case 'Q': case 'B':
        break;
      default: {
        if (!in_data) {
          return Error(offset, "unknown message type 0x" +
                       [](unsigned v) { char b[3]; std::snprintf(b, 3, "%02x", v); return std::string(b); }(type) +
                       " in the definitions section");
        }
        // Corrupt data: find the next sync message and go on from there.
        const std::string_view sync(reinterpret_cast<const char*>(kSync), 8);
        const std::uint64_t found = c.Find(sync, offset + 1);
        if (found == ByteSource::kNotFound) {
          contents_->notes.push_back(name_ + ": ULog " + At(offset) +
                                     ": corrupt message and no sync marker after "
                                     "it; the rest of the file is ignored");
          c.Seek(c.size());
        } else {
          contents_->notes.push_back(
              name_ + ": ULog " + At(offset) + ": corrupt message; skipped " +
              std::to_string(found - offset) + " bytes to the next sync marker");
          // The sync marker is the body of an 'S' message starting 3 bytes
          // before it.
          c.Seek(found >= 3 && found - 3 > offset ? found - 3 : found + 8);
        }
        break;
      }
    }
    if (!status.ok()) return status;
  }
  if (!c.status().ok()) return c.status();
  if (dropouts_ > 0) {
    contents_->notes.push_back(name_ + ": ULog logs " + std::to_string(dropouts_) +
                               " dropouts, " + std::to_string(dropout_ms_) +
                               " ms in all");
  }
  if (bad_samples_ > 0) {
    contents_->notes.push_back(name_ + ": " + std::to_string(bad_samples_) +
                               " data messages were shorter than their fields; "
                               "skipped");
  }
  if (unknown_frame_ > 0) {
    contents_->notes.push_back(name_ + ": " + std::to_string(unknown_frame_) +
                               " odometry messages with an unknown "
                               "velocity_frame or no attitude; skipped");
  }
  if (skipped_data_ > 0) {
    contents_->notes.push_back(name_ + ": " + std::to_string(skipped_data_) +
                               " data messages of unknown msg_id; skipped");
  }
  MoveSeries(&builders_, contents_);
  return Status::Ok();
}

}  // namespace

Status ParseULog(std::string_view data, const std::string& name,
                 const ReadOptions& options, LogContents* contents) {
  ByteSource source(data);
  return ParseULog(&source, name, options, SampleFilter(), contents);
}

Status ParseULog(ByteSource* source, const std::string& name,
                 const ReadOptions& options, const SampleFilter& filter,
                 LogContents* contents) {
  ULogParser parser(source, name, options, filter, contents);
  return parser.Parse();
}

}  // namespace lostplot::readers::internal
