// ArduPilot DataFlash (.bin) reader. Every message is 0xA3 0x95, a type byte
// and a payload whose layout a FMT message (type 128) defined earlier: Type,
// Length (with the 3-byte header), Name char[4], Format char[16] and Columns
// char[64]. Decoding is driven by those FMT messages only, so any message of
// any ArduPilot version is counted and any column can be decoded.
#include <algorithm>
#include <array>
#include <limits>

#include "byte_source.h"
#include "internal.h"
#include "lostplot/base/number_format.h"

namespace lostplot::readers::internal {
namespace {

constexpr unsigned char kHead1 = 0xA3, kHead2 = 0x95;
constexpr std::uint8_t kFmtType = 128;
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// Size of one DataFlash format character; 0 for an unknown one.
std::size_t FormatCharSize(char c) {
  switch (c) {
    case 'b': case 'B': case 'M': return 1;
    case 'h': case 'H': case 'c': case 'C': return 2;
    case 'i': case 'I': case 'f': case 'e': case 'E': case 'L': case 'n':
      return 4;
    case 'd': case 'q': case 'Q': return 8;
    case 'N': return 16;
    case 'Z': case 'a': return 64;
    default: return 0;
  }
}

// The value of a numeric column, scaled as ArduPilot defines it (c, C, e, E
// hold hundredths; L holds 1e-7 degrees). NaN for text columns.
double LoadValue(char c, const char* p) {
  auto get = [p](auto value) {
    std::memcpy(&value, p, sizeof(value));
    return value;
  };
  switch (c) {
    case 'b': return get(std::int8_t{});
    case 'B': case 'M': return get(std::uint8_t{});
    case 'h': return get(std::int16_t{});
    case 'H': return get(std::uint16_t{});
    case 'c': return get(std::int16_t{}) * 0.01;
    case 'C': return get(std::uint16_t{}) * 0.01;
    case 'i': return get(std::int32_t{});
    case 'I': return get(std::uint32_t{});
    case 'e': return get(std::int32_t{}) * 0.01;
    case 'E': return get(std::uint32_t{}) * 0.01;
    case 'L': return get(std::int32_t{}) * 1e-7;
    case 'f': return get(float{});
    case 'd': return get(double{});
    case 'q': return static_cast<double>(get(std::int64_t{}));
    case 'Q': return static_cast<double>(get(std::uint64_t{}));
    default: return std::numeric_limits<double>::quiet_NaN();
  }
}

struct Column {
  std::string name;
  char type = 0;
  std::size_t offset = 0;
};

struct MessageFormat {
  MessageFormat() { builder_of_instance.fill(-1); }
  bool defined = false;
  std::string name;
  std::string format;
  std::size_t length = 0;  // With the 3-byte header.
  std::vector<Column> columns;
  bool fits = false;       // The columns fit in `length`.
  int time = -1, instance = -1;
  int v[3] = {-1, -1, -1};
  int rpy[3] = {-1, -1, -1};
  int gyr[3] = {-1, -1, -1}, acc[3] = {-1, -1, -1};  // IMU, rad/s and m/s^2.
  int text = -1;
  SeriesKind kind = SeriesKind::kOther;
  std::array<int, 256> builder_of_instance;
};

int ColumnIndex(const MessageFormat& f, std::string_view name) {
  for (std::size_t i = 0; i < f.columns.size(); ++i) {
    if (f.columns[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::string CString(std::string_view bytes) {
  const auto nul = bytes.find('\0');
  return std::string(bytes.substr(0, nul));
}

class DataFlashParser {
 public:
  DataFlashParser(ByteSource* source, const std::string& name,
                  const ReadOptions& options, const SampleFilter& filter,
                  LogContents* contents)
      : source_(*source), name_(name), options_(options), filter_(filter),
        contents_(contents) {
    formats_[kFmtType].defined = true;
    formats_[kFmtType].name = "FMT";
    formats_[kFmtType].length = 89;
  }

  Status Parse();

 private:
  Status OnFmt(const char* p, std::uint64_t offset);
  void OnMessage(MessageFormat& f, const char* p);
  double Value(const MessageFormat& f, int column, const char* p) const {
    const Column& c = f.columns[column];
    return LoadValue(c.type, p + c.offset);
  }

  ByteSource& source_;
  const std::string& name_;
  const ReadOptions& options_;
  const SampleFilter& filter_;
  LogContents* contents_;
  std::array<MessageFormat, 256> formats_;
  std::vector<SeriesBuilder> builders_;
  // Per builder: whether all its decoded samples are kept (SampleFilter).
  std::vector<bool> keep_all_;
};

Status DataFlashParser::OnFmt(const char* p, std::uint64_t offset) {
  const std::uint8_t type = static_cast<std::uint8_t>(p[0]);
  const std::uint8_t length = static_cast<std::uint8_t>(p[1]);
  MessageFormat f;
  f.defined = true;
  f.name = CString(std::string_view(p + 2, 4));
  f.format = CString(std::string_view(p + 6, 16));
  f.length = length;
  f.builder_of_instance.fill(-1);
  if (length < 3) {
    return Status::Input(name_ + ": DataFlash " + At(offset) + ": FMT of '" +
                         f.name + "' has length " + std::to_string(length) +
                         "; expected at least the 3-byte header");
  }
  if (type == kFmtType) return Status::Ok();  // FMT describes itself.
  // Column names, comma separated.
  const std::string columns = CString(std::string_view(p + 22, 64));
  std::vector<std::string> names;
  std::size_t start = 0;
  while (start <= columns.size()) {
    const auto comma = columns.find(',', start);
    names.push_back(columns.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  std::size_t off = 3;
  bool known = true;
  for (std::size_t i = 0; i < f.format.size(); ++i) {
    const std::size_t size = FormatCharSize(f.format[i]);
    if (size == 0) known = false;
    Column c;
    c.name = i < names.size() ? names[i] : "col" + std::to_string(i);
    c.type = f.format[i];
    c.offset = off - 3;
    off += size;
    f.columns.push_back(std::move(c));
  }
  f.fits = known && off <= f.length;
  if (!f.fits) {
    contents_->notes.push_back(name_ + ": DataFlash " + At(offset) + ": FMT of '" +
                               f.name + "' (format '" + f.format + "') does not "
                               "fit its length " + std::to_string(length) +
                               "; its messages are counted, not decoded");
  }
  if (f.fits) {
    f.time = ColumnIndex(f, "TimeUS");
    f.instance = ColumnIndex(f, "C");
    if (f.instance >= 0 && std::string("bBhH").find(f.columns[f.instance].type) == std::string::npos)
      f.instance = -1;
    f.v[0] = ColumnIndex(f, "VN");
    f.v[1] = ColumnIndex(f, "VE");
    f.v[2] = ColumnIndex(f, "VD");
    f.rpy[0] = ColumnIndex(f, "Roll");
    f.rpy[1] = ColumnIndex(f, "Pitch");
    f.rpy[2] = ColumnIndex(f, "Yaw");
    if (f.name == "MSG") f.text = ColumnIndex(f, "Message");
    for (int k = 0; k < 3; ++k) {
      f.gyr[k] = ColumnIndex(f, std::string("Gyr") + "XYZ"[k]);
      f.acc[k] = ColumnIndex(f, std::string("Acc") + "XYZ"[k]);
    }
    const bool has_imu = f.name.rfind("IMU", 0) == 0 && f.gyr[0] >= 0 && f.gyr[1] >= 0 &&
                         f.gyr[2] >= 0 && f.acc[0] >= 0 && f.acc[1] >= 0 && f.acc[2] >= 0;
    // The IMU's instance is its column I (ArduCopter 4.x; older logs name
    // the instances IMU, IMU2, IMU3).
    if (has_imu && f.instance < 0) {
      f.instance = ColumnIndex(f, "I");
      if (f.instance >= 0 && std::string("bBhH").find(f.columns[f.instance].type) == std::string::npos)
        f.instance = -1;
    }
    const bool has_v = f.v[0] >= 0 && f.v[1] >= 0 && f.v[2] >= 0;
    const bool has_rpy = f.rpy[0] >= 0 && f.rpy[1] >= 0 && f.rpy[2] >= 0;
    if (f.time >= 0 && has_v) {
      f.kind = SeriesKind::kVelocityWorld;
    } else if (f.time >= 0 && has_rpy) {
      f.kind = SeriesKind::kAttitude;
    } else if (f.time >= 0 && has_imu) {
      f.kind = SeriesKind::kImu;
    }
  }
  formats_[type] = std::move(f);
  return Status::Ok();
}

void DataFlashParser::OnMessage(MessageFormat& f, const char* p) {
  if (!f.fits) return;
  if (f.text >= 0) {
    const Column& c = f.columns[f.text];
    const double t = f.time >= 0 ? Value(f, f.time, p) * 1e-6 : 0.0;
    contents_->texts.push_back({t, CString(std::string_view(p + c.offset, FormatCharSize(c.type)))});
  }
  int instance = -1;
  // Range-checked (issue 20): a float instance field may hold anything.
  if (f.instance >= 0) {
    instance = SaturatingInt(Value(f, f.instance, p), std::numeric_limits<int>::min(),
                             std::numeric_limits<int>::max()) & 0xff;
  }
  int& index = f.builder_of_instance[instance < 0 ? 255 : instance];
  if (index < 0) {
    index = static_cast<int>(builders_.size());
    builders_.emplace_back();
    Series& s = builders_.back().series;
    s.topic = f.name;
    s.type = f.name + " (" + f.format + ")";
    s.instance = instance;
    keep_all_.push_back(filter_.KeepsAll(s.topic, instance));
    s.kind = f.kind;
    s.frame = f.kind == SeriesKind::kImu ? "FRD" : "NED";
    if (f.kind == SeriesKind::kVelocityWorld) {
      const bool has_rpy = f.rpy[0] >= 0 && f.rpy[1] >= 0 && f.rpy[2] >= 0;
      if (has_rpy) {
        s.note = "NED velocity rotated with the Roll/Pitch/Yaw of the same message";
      } else {
        s.attitude_topic = f.name == "SIM2" ? "SIM" : "ATT";
      }
    }
  }
  SeriesBuilder& b = builders_[index];
  if (b.series.count == 0 && keep_all_[index]) {
    filter_.Reserve(&b.series, f.rpy[0] >= 0 && f.rpy[1] >= 0 && f.rpy[2] >= 0);
  }
  const double t_s = f.time >= 0 ? Value(f, f.time, p) * 1e-6
                                  : std::numeric_limits<double>::quiet_NaN();
  if (f.time >= 0) {
    b.Count(t_s);
  } else {
    ++b.series.count;
  }
  if (!options_.decode || f.kind == SeriesKind::kOther) return;
  Series& s = b.series;
  // A first pass keeps only a series' first sample (SampleFilter).
  if (!keep_all_[index] && !s.t_s.empty()) return;
  s.t_s.push_back(t_s);
  const bool has_rpy = f.rpy[0] >= 0 && f.rpy[1] >= 0 && f.rpy[2] >= 0;
  if (has_rpy) {
    s.q.push_back(QuaternionFromEuler(Value(f, f.rpy[0], p) * kDegToRad,
                                      Value(f, f.rpy[1], p) * kDegToRad,
                                      Value(f, f.rpy[2], p) * kDegToRad));
  }
  if (f.kind == SeriesKind::kImu) {
    s.w_rps.push_back({Value(f, f.gyr[0], p), Value(f, f.gyr[1], p), Value(f, f.gyr[2], p)});
    s.f_mps2.push_back({Value(f, f.acc[0], p), Value(f, f.acc[1], p), Value(f, f.acc[2], p)});
  }
  if (f.kind == SeriesKind::kVelocityWorld) {
    s.v_mps.push_back({Value(f, f.v[0], p), Value(f, f.v[1], p), Value(f, f.v[2], p)});
  }
  if (keep_all_[index]) filter_.Drain(&s);
}

Status DataFlashParser::Parse() {
  contents_->format = LogFormat::kDataFlash;
  ByteSource& source = source_;
  const std::uint64_t n = source.size();
  // The 3-byte header at `at` (false when the content ends before it).
  std::string_view head;
  auto header_at = [&](std::uint64_t at) {
    source.Seek(at);
    return source.Read(3, &head);
  };
  auto byte = [&](int k) { return static_cast<unsigned char>(head[k]); };
  if (n < 3 || !header_at(0) || byte(0) != kHead1 || byte(1) != kHead2) {
    return Status::Input(name_ + ": DataFlash " + At(0) +
                         ": no message header; expected bytes A3 95");
  }
  std::uint64_t pos = 0;
  std::uint64_t skipped = 0, resyncs = 0;
  std::uint64_t first_skip_offset = 0;
  while (pos < n) {
    if (n - pos < 3) {
      contents_->notes.push_back(name_ + ": DataFlash " + At(pos) + ": " +
                                 std::to_string(n - pos) +
                                 " trailing bytes shorter than a header; ignored");
      break;
    }
    if (!header_at(pos)) break;  // The file shrank while read.
    const std::uint8_t type = byte(2);
    MessageFormat& f = formats_[type];
    if (byte(0) != kHead1 || byte(1) != kHead2 || !f.defined) {
      // Resynchronise on the next header whose type is known.
      if (resyncs == 0) first_skip_offset = pos;
      ++resyncs;
      std::uint64_t next = pos + 1;
      while (next + 2 < n && header_at(next) &&
             !(byte(0) == kHead1 && byte(1) == kHead2 && formats_[byte(2)].defined)) {
        ++next;
      }
      if (next + 2 >= n) next = n;
      skipped += next - pos;
      pos = next;
      continue;
    }
    if (n - pos < f.length) {
      contents_->notes.push_back(
          name_ + ": DataFlash " + At(pos) + ": truncated last '" + f.name +
          "' message (needs " + std::to_string(f.length) + " bytes, " +
          std::to_string(n - pos) + " left); ignored");
      break;
    }
    std::string_view body;
    if (!source.Read(f.length - 3, &body)) break;  // The file shrank.
    const char* payload = body.data();
    if (type == kFmtType) {
      Status status = OnFmt(payload, pos);
      if (!status.ok()) return status;
    } else {
      OnMessage(f, payload);
    }
    pos += f.length;
  }
  if (resyncs > 0) {
    contents_->notes.push_back(
        name_ + ": DataFlash: " + std::to_string(skipped) +
        " bytes without a valid message header skipped in " +
        std::to_string(resyncs) + " places, the first at " + At(first_skip_offset));
  }
  if (!source.status().ok()) return source.status();
  MoveSeries(&builders_, contents_);
  return Status::Ok();
}

}  // namespace

Status ParseDataFlash(std::string_view data, const std::string& name,
                      const ReadOptions& options, LogContents* contents) {
  ByteSource source(data);
  return ParseDataFlash(&source, name, options, SampleFilter(), contents);
}

Status ParseDataFlash(ByteSource* source, const std::string& name,
                      const ReadOptions& options, const SampleFilter& filter,
                      LogContents* contents) {
  DataFlashParser parser(source, name, options, filter, contents);
  return parser.Parse();
}

}  // namespace lostplot::readers::internal
