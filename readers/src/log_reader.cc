// Reading a log: dispatch to the per-format readers and the series they
// build, and the optional decoders of this build. Format detection is in
// format_detection.cc, the choice of the velocity in velocity_selection.cc,
// the inspect report in inspect_report.cc.
#include "lostplot/readers/log_reader.h"

#include <limits>
#include <memory>

#include "lostplot/base/file_io.h"
#include "byte_source.h"
#include "internal.h"

namespace lostplot::readers {

using internal::SeriesBuilder;

namespace {

std::size_t BlockBytes(const ReadOptions& options) {
  return options.block_bytes > 0 ? options.block_bytes : internal::ByteSource::kBlockBytes;
}

// Whether `format` is parsed from a ByteSource (read in blocks).
bool ReadsInBlocks(LogFormat format) {
  return format == LogFormat::kULog || format == LogFormat::kDataFlash ||
         format == LogFormat::kRos1Bag || format == LogFormat::kMcap;
}

// The parser of `format` (one that ReadsInBlocks) over `source`.
Status ParseSource(LogFormat format, internal::ByteSource* source, const std::string& path,
                   const ReadOptions& options, const internal::SampleFilter& filter,
                   LogContents* contents) {
  contents->path = path;
  switch (format) {
    case LogFormat::kULog: return internal::ParseULog(source, path, options, filter, contents);
    case LogFormat::kDataFlash:
      return internal::ParseDataFlash(source, path, options, filter, contents);
    case LogFormat::kRos1Bag:
      return internal::ParseRos1Bag(source, path, options, filter, contents);
    default: return internal::ParseMcap(source, path, options, filter, contents);
  }
}

}  // namespace

namespace internal {

bool ReadsForSelectionInBlocks(const LogInput& input) {
  return !input.buffered && ReadsInBlocks(input.format);
}

Status ParseFirstPass(const LogInput& input, const ReadOptions& options,
                      std::unique_ptr<ByteSource>* source, LogContents* first) {
  LOSTPLOT_RETURN_IF_ERROR(ByteSource::Open(input.path, BlockBytes(options), source));
  SampleFilter filter;
  filter.first_only = true;
  first->path = input.path;
  return ParseSource(input.format, source->get(), input.path, options, filter, first);
}

Status ParseSecondPass(const LogInput& input, const ReadOptions& options,
                       const SampleFilter& filter, ByteSource* source,
                       LogContents* contents) {
  return ParseSource(input.format, source, input.path, options, filter, contents);
}

Status ReadLogForSelection(const LogInput& input, const ReadOptions& options,
                           LogContents* contents) {
  if (!ReadsForSelectionInBlocks(input)) return ReadLog(input, options, contents);
  std::unique_ptr<ByteSource> source;
  // Pass 1: every count, time and note, and one sample per series.
  LogContents first;
  LOSTPLOT_RETURN_IF_ERROR(ParseFirstPass(input, options, &source, &first));
  SampleFilter filter;
  filter.first_only = true;
  // What SelectVelocity will use: the chosen series, every instance of its
  // attitude topic, and the IMU channel's IMU and attitude. A choice that
  // fails here fails the same way in SelectVelocity, after pass 2.
  const Series* chosen = nullptr;
  std::string why;
  if (ChooseSeries(first, options, &chosen, &why).ok()) {
    filter.keep_all.insert({chosen->topic, chosen->instance});
    for (const Series& s : first.series) {
      if (!chosen->attitude_topic.empty() && s.topic == chosen->attitude_topic) {
        filter.keep_all.insert({s.topic, s.instance});
      }
    }
    ImuChoice choice;
    if (SelectImu(first, options, *chosen, &choice).ok()) {
      for (const Series* s : {choice.imu, choice.attitude_series}) {
        if (s != nullptr) filter.keep_all.insert({s->topic, s->instance});
      }
    }
  }
  for (const Series& s : first.series) {
    if (filter.keep_all.count({s.topic, s.instance})) {
      filter.counts[{s.topic, s.instance}] = s.count;
    }
  }
  // Pass 2: the same parse, keeping every sample of those series only.
  return ParseSecondPass(input, options, filter, source.get(), contents);
}

void MoveSeries(std::vector<SeriesBuilder>* builders, LogContents* contents) {
  for (SeriesBuilder& b : *builders) {
    if (!b.has_time) {
      b.series.first_t_s = std::numeric_limits<double>::quiet_NaN();
      b.series.last_t_s = std::numeric_limits<double>::quiet_NaN();
    }
    contents->series.push_back(std::move(b.series));
  }
  builders->clear();
}

}  // namespace internal

const Series* LogContents::Find(std::string_view topic, int instance) const {
  const Series* found = nullptr;
  int matches = 0;
  for (const Series& s : series) {
    if (s.topic != topic) continue;
    if (instance >= 0 && s.instance == instance) return &s;
    if (instance < 0) {
      found = &s;
      ++matches;
    }
  }
  return matches == 1 ? found : nullptr;
}

Status ParseLogBuffer(std::string_view data, LogFormat format,
                      const std::string& name, const ReadOptions& options,
                      LogContents* contents) {
  contents->path = name;
  switch (format) {
    case LogFormat::kULog: return internal::ParseULog(data, name, options, contents);
    case LogFormat::kDataFlash:
      return internal::ParseDataFlash(data, name, options, contents);
    case LogFormat::kRos1Bag:
      return internal::ParseRos1Bag(data, name, options, contents);
    case LogFormat::kMcap: return internal::ParseMcap(data, name, options, contents);
    case LogFormat::kRos2Db3:
      return internal::ParseDb3Buffer(data, name, options, contents);
    case LogFormat::kEurocCsv:
    case LogFormat::kOpenVinsCsv:
    case LogFormat::kVinsMonoCsv:
    case LogFormat::kTumTrajectory:
      return internal::ParseTextLog(data, format, name, options, contents);
    default:
      break;
  }
  return Status::Invalid(name + ": format " + FormatName(format) +
                         " cannot be parsed from memory");
}

Status ReadLog(const std::string& path, const ReadOptions& options,
               LogContents* contents) {
  LogInput input;
  LOSTPLOT_RETURN_IF_ERROR(OpenLogInput(path, &input));
  return ReadLog(input, options, contents);
}

Status ReadLog(const LogInput& input, const ReadOptions& options,
               LogContents* contents) {
  const std::string& path = input.path;
  const LogFormat format = input.format;
  contents->path = path;
  if (format == LogFormat::kRos2BagDir) {
    return internal::ReadRos2BagDir(path, options, contents);
  }
  if (format == LogFormat::kRos2Db3) {
    return internal::ReadRos2Db3(path, options, contents);
  }
  if (format == LogFormat::kStreamCsv) {
    return Status::Invalid(path + ": a velocity-stream CSV; read it with "
                           "ReadStreamCsv");
  }
  if (input.buffered) return ParseLogBuffer(input.data, format, path, options, contents);
  if (ReadsInBlocks(format)) {
    // Read in blocks: the file's bytes are never held whole.
    std::unique_ptr<internal::ByteSource> source;
    LOSTPLOT_RETURN_IF_ERROR(internal::ByteSource::Open(
        path, BlockBytes(options), &source));
    return ParseSource(format, source.get(), path, options, internal::SampleFilter(),
                       contents);
  }
  std::string data;
  LOSTPLOT_RETURN_IF_ERROR(ReadFile(path, &data));
  return ParseLogBuffer(data, format, path, options, contents);
}

std::vector<std::pair<std::string, bool>> OptionalFeatures() {
  return {
#ifdef LOSTPLOT_HAVE_LZ4
      {"lz4", true},
#else
      {"lz4", false},
#endif
#ifdef LOSTPLOT_HAVE_ZSTD
      {"zstd", true},
#else
      {"zstd", false},
#endif
#ifdef LOSTPLOT_HAVE_BZ2
      {"bz2", true},
#else
      {"bz2", false},
#endif
#ifdef LOSTPLOT_HAVE_SQLITE3
      {"sqlite3", true},
#else
      {"sqlite3", false},
#endif
  };
}

}  // namespace lostplot::readers
