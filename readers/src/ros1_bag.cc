// ROS 1 bag reader, written from the bag format 2.0 specification
// (wiki.ros.org/Bags/Format/2.0): "#ROSBAG V2.0\n", then records of
// uint32 header length, header fields (uint32 length, "name=value"), uint32
// data length and data. Messages (op 0x02) and connections (op 0x07) sit in
// chunks (op 0x05), uncompressed or compressed with bz2 or lz4 (frame
// format). The reader walks the records in file order, so bags without an
// index (an interrupted recording) read as well.
#include <algorithm>
#include <map>

#include "byte_source.h"
#include "internal.h"

namespace lostplot::readers::internal {
namespace {

constexpr std::string_view kMagic = "#ROSBAG V2.0\n";

enum Op : std::uint8_t {
  kMessageData = 0x02, kBagHeader = 0x03, kIndexData = 0x04, kChunk = 0x05,
  kChunkInfo = 0x06, kConnection = 0x07,
};

// Header fields of one record, as views into the file.
struct Fields {
  std::map<std::string_view, std::string_view> values;
  bool Get(std::string_view name, std::string_view* value) const {
    auto it = values.find(name);
    if (it == values.end()) return false;
    *value = it->second;
    return true;
  }
  template <typename T>
  bool GetNumber(std::string_view name, T* value) const {
    std::string_view v;
    if (!Get(name, &v) || v.size() != sizeof(T)) return false;
    std::memcpy(value, v.data(), sizeof(T));
    return true;
  }
};

bool ParseFields(std::string_view header, Fields* fields) {
  ByteCursor c(header);
  while (!c.at_end()) {
    std::uint32_t n;
    std::string_view field;
    if (!c.Read(&n) || !c.ReadBytes(n, &field)) return false;
    const auto eq = field.find('=');
    if (eq == std::string_view::npos) return false;
    fields->values[field.substr(0, eq)] = field.substr(eq + 1);
  }
  return true;
}

class BagParser {
 public:
  BagParser(ByteSource* source, const std::string& name,
            const ReadOptions& options, const SampleFilter& filter,
            LogContents* contents)
      : source_(*source), name_(name), options_(options), filter_(filter),
        contents_(contents) {}

  Status Parse();

 private:
  Status Error(std::uint64_t offset, const std::string& what) const {
    return Status::Input(name_ + ": ROS bag " + At(offset) + ": " + what);
  }
  // Walks the records of `c`: the file (a ByteSource) or a chunk's plain
  // bytes (a ByteCursor).
  template <typename Cursor>
  Status Records(Cursor* c, std::uint64_t chunk_offset);
  Status OnConnection(const Fields& fields, std::string_view data,
                      std::uint64_t offset);
  void OnMessage(std::uint32_t conn, std::uint64_t time, std::string_view data,
                 std::uint64_t offset, std::uint64_t chunk_offset);

  struct Connection {
    int builder = -1;
    RosType type = RosType::kOther;
  };

  ByteSource& source_;
  const std::string& name_;
  const ReadOptions& options_;
  const SampleFilter& filter_;
  LogContents* contents_;
  // Per builder: whether all its decoded samples are kept (SampleFilter).
  std::vector<bool> keep_all_;
  std::map<std::uint32_t, Connection> connections_;
  std::map<std::string, int> builder_of_topic_;
  std::vector<SeriesBuilder> builders_;
  std::uint64_t bad_messages_ = 0, orphan_messages_ = 0;
  std::string first_bad_;
};

Status BagParser::OnConnection(const Fields& fields, std::string_view data,
                               std::uint64_t offset) {
  std::uint32_t conn;
  std::string_view topic;
  if (!fields.GetNumber("conn", &conn) || !fields.Get("topic", &topic)) {
    return Error(offset, "connection record without 'conn' or 'topic'");
  }
  if (connections_.count(conn)) return Status::Ok();
  Fields connection_header;
  std::string_view type;
  if (!ParseFields(data, &connection_header) ||
      !connection_header.Get("type", &type)) {
    return Error(offset, "connection " + std::to_string(conn) + " ('" +
                 std::string(topic) + "') has no readable 'type' field");
  }
  Connection c;
  c.type = RosTypeOf(type);
  const std::string topic_name(topic);
  auto it = builder_of_topic_.find(topic_name);
  if (it == builder_of_topic_.end()) {
    c.builder = static_cast<int>(builders_.size());
    builder_of_topic_[topic_name] = c.builder;
    builders_.emplace_back();
    Series& s = builders_.back().series;
    s.topic = topic_name;
    s.type = std::string(type);
    s.kind = SeriesKindOf(c.type);
    keep_all_.push_back(filter_.KeepsAll(topic_name, -1));
    if (keep_all_.back()) filter_.Reserve(&s, false);
  } else {
    c.builder = it->second;
  }
  connections_[conn] = c;
  return Status::Ok();
}

void BagParser::OnMessage(std::uint32_t conn, std::uint64_t time,
                          std::string_view data, std::uint64_t offset,
                          std::uint64_t chunk_offset) {
  auto it = connections_.find(conn);
  if (it == connections_.end()) {
    ++orphan_messages_;
    return;
  }
  SeriesBuilder& b = builders_[it->second.builder];
  const double record_s = static_cast<double>(time & 0xffffffffu) +
                          static_cast<double>(time >> 32) * 1e-9;
  b.Count(record_s);
  if (!options_.decode || it->second.type == RosType::kOther) return;
  RosSample sample;
  std::string why;
  if (!DecodeRosMessage(data, it->second.type, false, &sample, &why)) {
    if (bad_messages_++ == 0) {
      first_bad_ = "record at " + At(offset) + " of the chunk at " +
                   At(chunk_offset) + " on '" + b.series.topic + "': " + why;
    }
    return;
  }
  // A first pass keeps only a series' first sample (SampleFilter).
  if (!keep_all_[it->second.builder] && !b.series.t_s.empty()) return;
  AddRosSample(sample, it->second.type, record_s, &b);
  if (keep_all_[it->second.builder]) filter_.Drain(&b.series);
}

template <typename Cursor>
Status BagParser::Records(Cursor* c, std::uint64_t chunk_offset) {
  const bool in_chunk = chunk_offset != 0;
  const std::string where = in_chunk ? " in the chunk at " + At(chunk_offset) : "";
  while (!c->at_end()) {
    const std::uint64_t offset = c->offset();
    std::uint32_t header_length, data_length;
    std::string_view header_view, data;
    // The header is copied: a ByteSource's view ends at its next read.
    std::string header_copy;
    const std::size_t left = c->remaining();
    const bool whole = c->Read(&header_length) && c->ReadBytes(header_length, &header_view) &&
                       (header_copy.assign(header_view.data(), header_view.size()), true) &&
                       c->Read(&data_length) && c->ReadBytes(data_length, &data);
    const std::string_view header = header_copy;
    if (!whole) {
      return Error(offset, "truncated record" + where +
                   ": expected header length, header, data length and data; " +
                   std::to_string(left) + " bytes left");
    }
    Fields fields;
    std::uint8_t op;
    if (!ParseFields(header, &fields) || !fields.GetNumber("op", &op)) {
      return Error(offset, "corrupt record header" + where +
                   ": expected length-prefixed 'name=value' fields with 'op'");
    }
    switch (op) {
      case kConnection: {
        Status status = OnConnection(fields, data, offset);
        if (!status.ok()) return status;
        break;
      }
      case kMessageData: {
        std::uint32_t conn;
        std::uint64_t time;
        if (!fields.GetNumber("conn", &conn) || !fields.GetNumber("time", &time)) {
          return Error(offset, "message record" + where +
                       " without 'conn' or 'time'");
        }
        OnMessage(conn, time, data, offset,
                  chunk_offset);
        break;
      }
      case kChunk: {
        if (in_chunk) return Error(offset, "chunk inside a chunk");
        std::string_view compression;
        std::uint32_t size;
        if (!fields.Get("compression", &compression) || !fields.GetNumber("size", &size)) {
          return Error(offset, "chunk without 'compression' or 'size'");
        }
        std::string buffer;
        std::string_view plain = data;
        const std::string what = name_ + ": ROS bag chunk at " + At(offset);
        Status status;
        if (compression == "bz2") {
          status = DecompressBz2(data, size, what, &buffer);
          plain = buffer;
        } else if (compression == "lz4") {
          status = DecompressLz4Frame(data, size, what, &buffer);
          plain = buffer;
        } else if (compression != "none") {
          return Error(offset, "chunk compression '" + std::string(compression) +
                       "'; expected none, bz2 or lz4");
        }
        if (!status.ok()) return status;
        if (plain.size() != size) {
          return Error(offset, "chunk holds " + std::to_string(plain.size()) +
                       " bytes; its header says " + std::to_string(size));
        }
        ByteCursor inner(plain, 0);
        // Offsets inside a chunk are counted from the chunk's data.
        status = Records(&inner, offset);
        if (!status.ok()) return status;
        break;
      }
      case kBagHeader: case kIndexData: case kChunkInfo:
        break;
      default:
        return Error(offset, "unknown record op " + std::to_string(op) + where);
    }
  }
  return Status::Ok();
}

Status BagParser::Parse() {
  contents_->format = LogFormat::kRos1Bag;
  ByteSource& c = source_;
  c.Seek(0);
  std::string_view head;
  c.Read(static_cast<std::size_t>(std::min<std::uint64_t>(c.size(), kMagic.size())), &head);
  if (head != kMagic) {
    if (head.substr(0, 9) == "#ROSBAG V") {
      return Error(0, "bag version '" + std::string(head.substr(8, 3)) +
                   "'; only 2.0 is read");
    }
    return Error(0, "no '#ROSBAG V2.0' line");
  }
  Status status = Records(&c, 0);
  if (status.ok()) status = c.status();
  if (!status.ok()) return status;
  if (orphan_messages_ > 0) {
    contents_->notes.push_back(name_ + ": " + std::to_string(orphan_messages_) +
                               " messages on connections never defined; skipped");
  }
  if (bad_messages_ > 0) {
    contents_->notes.push_back(name_ + ": " + std::to_string(bad_messages_) +
                               " messages could not be decoded and were skipped; "
                               "the first: " + first_bad_);
  }
  MoveSeries(&builders_, contents_);
  return Status::Ok();
}

}  // namespace

Status ParseRos1Bag(std::string_view data, const std::string& name,
                    const ReadOptions& options, LogContents* contents) {
  ByteSource source(data);
  return ParseRos1Bag(&source, name, options, SampleFilter(), contents);
}

Status ParseRos1Bag(ByteSource* source, const std::string& name,
                    const ReadOptions& options, const SampleFilter& filter,
                    LogContents* contents) {
  BagParser parser(source, name, options, filter, contents);
  return parser.Parse();
}

}  // namespace lostplot::readers::internal
