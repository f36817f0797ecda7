// MCAP reader, written from the MCAP specification (mcap.dev/spec): magic
// 0x89 "MCAP0\r\n", then records framed by an opcode byte and a uint64
// length. Schema (0x03), Channel (0x04) and Message (0x05) records may sit
// in Chunk records (0x06) compressed with lz4 (frame format) or zstd. The
// reader walks the data section in order up to DataEnd (0x0F) or Footer
// (0x02); the summary section is not needed.
#include <map>

#ifdef LOSTPLOT_HAVE_ZLIB
#include <zlib.h>
#endif

#include "byte_source.h"
#include "internal.h"

namespace lostplot::readers::internal {
namespace {

constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Opcode : std::uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04,
  kMessage = 0x05, kChunk = 0x06, kDataEnd = 0x0F,
};

bool ReadString(ByteCursor* c, std::string* s) {
  std::uint32_t n;
  std::string_view bytes;
  if (!c->Read(&n) || !c->ReadBytes(n, &bytes)) return false;
  *s = std::string(bytes);
  return true;
}

class McapParser {
 public:
  McapParser(ByteSource* source, const std::string& name,
             const ReadOptions& options, const SampleFilter& filter,
             LogContents* contents)
      : source_(*source), name_(name), options_(options), filter_(filter),
        contents_(contents) {}

  Status Parse();

 private:
  Status Error(std::uint64_t offset, const std::string& what) const {
    return Status::Input(name_ + ": MCAP " + At(offset) + ": " + what);
  }
  // Walks the records of `c` (the file, a ByteSource, or a chunk's plain
  // bytes, a ByteCursor); `in_chunk` names the chunk for messages.
  template <typename Cursor>
  Status Records(Cursor* c, bool in_chunk, std::uint64_t chunk_offset,
                 bool* done);
  Status OnRecord(std::uint8_t op, std::string_view body, std::uint64_t offset,
                  bool in_chunk, std::uint64_t chunk_offset, bool* done);

  struct Channel {
    int builder = -1;
    RosType type = RosType::kOther;
    bool cdr = false;
  };
  struct Schema {
    std::string name, encoding;
  };

  ByteSource& source_;
  const std::string& name_;
  const ReadOptions& options_;
  const SampleFilter& filter_;
  LogContents* contents_;
  // Per builder: whether all its decoded samples are kept (SampleFilter).
  std::vector<bool> keep_all_;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::map<std::string, int> builder_of_topic_;
  std::vector<SeriesBuilder> builders_;
  std::uint64_t bad_messages_ = 0, orphan_messages_ = 0;
  std::string first_bad_;
};

template <typename Cursor>
Status McapParser::Records(Cursor* c, bool in_chunk,
                           std::uint64_t chunk_offset, bool* done) {
  while (!c->at_end() && !*done) {
    const std::uint64_t offset = c->offset();
    std::uint8_t op;
    std::uint64_t length;
    std::string_view body;
    const std::size_t left = c->remaining();
    if (!c->Read(&op) || !c->Read(&length) || !c->ReadBytes(length, &body)) {
      return Error(offset, std::string("truncated record") +
                   (in_chunk ? " in the chunk at " + At(chunk_offset) : "") +
                   ": expected opcode, uint64 length and that many bytes, " +
                   std::to_string(left) + " bytes left");
    }
    Status status = OnRecord(op, body, offset, in_chunk, chunk_offset, done);
    if (!status.ok()) return status;
  }
  return Status::Ok();
}

Status McapParser::OnRecord(std::uint8_t op, std::string_view body,
                            std::uint64_t offset, bool in_chunk,
                            std::uint64_t chunk_offset, bool* done) {
  ByteCursor c(body, offset + 9);
  const std::string where = in_chunk ? " (in the chunk at " + At(chunk_offset) + ")" : "";
  switch (op) {
    case kSchema: {
      std::uint16_t id;
      Schema s;
      if (!c.Read(&id) || !ReadString(&c, &s.name) || !ReadString(&c, &s.encoding)) {
        return Error(offset, "bad Schema record" + where +
                     ": expected id, name and encoding");
      }
      schemas_[id] = s;
      break;
    }
    case kChannel: {
      std::uint16_t id, schema_id;
      std::string topic, encoding;
      if (!c.Read(&id) || !c.Read(&schema_id) || !ReadString(&c, &topic) ||
          !ReadString(&c, &encoding)) {
        return Error(offset, "bad Channel record" + where +
                     ": expected id, schema_id, topic and message_encoding");
      }
      if (channels_.count(id)) break;  // Repeated in another chunk.
      Channel channel;
      std::string type;
      auto schema = schemas_.find(schema_id);
      if (schema != schemas_.end()) type = schema->second.name;
      channel.type = RosTypeOf(type);
      channel.cdr = encoding == "cdr";
      if (!channel.cdr && encoding != "ros1") channel.type = RosType::kOther;
      auto it = builder_of_topic_.find(topic);
      if (it == builder_of_topic_.end()) {
        channel.builder = static_cast<int>(builders_.size());
        builder_of_topic_[topic] = channel.builder;
        builders_.emplace_back();
        Series& s = builders_.back().series;
        s.topic = topic;
        s.type = type.empty() ? "(no schema, " + encoding + ")" : type;
        s.kind = SeriesKindOf(channel.type);
        keep_all_.push_back(filter_.KeepsAll(topic, -1));
        if (keep_all_.back()) filter_.Reserve(&s, false);
      } else {
        channel.builder = it->second;
      }
      channels_[id] = channel;
      break;
    }
    case kMessage: {
      std::uint16_t channel_id;
      std::uint32_t sequence;
      std::uint64_t log_time, publish_time;
      if (!c.Read(&channel_id) || !c.Read(&sequence) || !c.Read(&log_time) ||
          !c.Read(&publish_time)) {
        return Error(offset, "bad Message record" + where +
                     " of " + std::to_string(body.size()) + " bytes; expected at least 22");
      }
      auto it = channels_.find(channel_id);
      if (it == channels_.end()) {
        ++orphan_messages_;
        break;
      }
      const Channel& channel = it->second;
      SeriesBuilder& b = builders_[channel.builder];
      const double record_s = static_cast<double>(log_time) * 1e-9;
      b.Count(record_s);
      if (!options_.decode || channel.type == RosType::kOther) break;
      RosSample sample;
      std::string why;
      if (!DecodeRosMessage(body.substr(22), channel.type, channel.cdr, &sample, &why)) {
        if (bad_messages_++ == 0) {
          first_bad_ = At(offset) + where + " on '" + b.series.topic + "': " + why;
        }
        break;
      }
      // A first pass keeps only a series' first sample (SampleFilter).
      if (!keep_all_[channel.builder] && !b.series.t_s.empty()) break;
      AddRosSample(sample, channel.type, record_s, &b);
      if (keep_all_[channel.builder]) filter_.Drain(&b.series);
      break;
    }
    case kChunk: {
      if (in_chunk) return Error(offset, "chunk inside a chunk");
      std::uint64_t start, end, size, records_length;
      std::uint32_t crc;
      std::string compression;
      std::string_view records;
      if (!c.Read(&start) || !c.Read(&end) || !c.Read(&size) || !c.Read(&crc) ||
          !ReadString(&c, &compression) || !c.Read(&records_length) ||
          !c.ReadBytes(records_length, &records)) {
        return Error(offset, "bad Chunk record: its fields run past its length " +
                     std::to_string(body.size()));
      }
      if (size > kMaxChunkBytes) {
        return Error(offset, "chunk claims " + std::to_string(size) +
                     " uncompressed bytes; at most " + std::to_string(kMaxChunkBytes));
      }
      std::string buffer;
      std::string_view plain = records;
      const std::string what = name_ + ": MCAP chunk at " + At(offset);
      Status status;
      if (compression == "lz4") {
        status = DecompressLz4Frame(records, size, what, &buffer);
        plain = buffer;
      } else if (compression == "zstd") {
        status = DecompressZstd(records, size, what, &buffer);
        plain = buffer;
      } else if (!compression.empty()) {
        return Error(offset, "chunk compression '" + compression +
                     "'; expected '', 'lz4' or 'zstd'");
      }
      if (!status.ok()) return status;
#ifdef LOSTPLOT_HAVE_ZLIB
      // CRC-32 of the uncompressed records; 0 means the writer left it out.
      if (crc != 0) {
        uLong actual = crc32(0L, Z_NULL, 0);
        for (std::size_t done = 0; done < plain.size();) {
          const std::size_t n = std::min<std::size_t>(plain.size() - done, 1u << 30);
          actual = crc32(actual, reinterpret_cast<const Bytef*>(plain.data() + done),
                         static_cast<uInt>(n));
          done += n;
        }
        if (actual != crc) {
          return Error(offset, "chunk records have CRC-32 " + std::to_string(actual) +
                       "; the chunk says " + std::to_string(crc) + " (corrupt chunk)");
        }
      }
#endif
      ByteCursor inner(plain, 0);
      return Records(&inner, true, offset, done);
    }
    case kDataEnd:
    case kFooter:
      if (!in_chunk) *done = true;
      break;
    default:
      break;  // Header, indexes, attachments, metadata, statistics.
  }
  return Status::Ok();
}

Status McapParser::Parse() {
  contents_->format = LogFormat::kMcap;
  ByteSource& c = source_;
  c.Seek(0);
  std::string_view head;
  if (!c.Read(8, &head) || std::memcmp(head.data(), kMagic, 8) != 0) {
    return Error(0, "no MCAP magic; expected 89 'MCAP0' 0d 0a");
  }
  bool done = false;
  Status status = Records(&c, false, 0, &done);
  if (status.ok()) status = c.status();
  if (!status.ok()) return status;
  if (!done) {
    contents_->notes.push_back(name_ + ": MCAP has no DataEnd or Footer record "
                               "(an unfinished recording); read all whole records");
  }
  if (orphan_messages_ > 0) {
    contents_->notes.push_back(name_ + ": " + std::to_string(orphan_messages_) +
                               " messages on channels never defined; skipped");
  }
  if (bad_messages_ > 0) {
    contents_->notes.push_back(name_ + ": " + std::to_string(bad_messages_) +
                               " messages could not be decoded and were skipped; "
                               "the first at " + first_bad_);
  }
  MoveSeries(&builders_, contents_);
  return Status::Ok();
}

}  // namespace

Status ParseMcap(std::string_view data, const std::string& name,
                 const ReadOptions& options, LogContents* contents) {
  ByteSource source(data);
  return ParseMcap(&source, name, options, SampleFilter(), contents);
}

Status ParseMcap(ByteSource* source, const std::string& name,
                 const ReadOptions& options, const SampleFilter& filter,
                 LogContents* contents) {
  McapParser parser(source, name, options, filter, contents);
  return parser.Parse();
}

}  // namespace lostplot::readers::internal
