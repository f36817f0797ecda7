// Benchmarks of the log readers, each beside its baseline in the same run.
//
//   BM_ReadFileBaseline/ulog|bag   reading the file into memory (fread in
//                                  64 KiB blocks, lostplot::ReadFile): the
//                                  disk-or-page-cache speed.
//   BM_MemcpyBaseline/ulog|bag     copying the bytes once in memory.
//   BM_ReadVelocity/ulog|bag       lostplot::readers::ReadVelocity on the
//                                  same file: read, parse every message,
//                                  decode and rotate the velocity.
//   BM_ParseBuffer/ulog|bag        the parse and selection alone, from memory.
// The ~100 MB ULog (vehicle_local_position at 250 Hz, vehicle_attitude at
// 500 Hz, and a 1 kHz sensor_combined that is only counted) and the ~100 MB
// ROS 1 bag (nav_msgs/Odometry in uncompressed 768 KiB chunks) are written
// to the temporary folder when the benchmark starts. bytes_per_second is
// file bytes per second of wall-clock time throughout.
#ifdef LOSTPLOT_HAVE_READERS

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "../tests/readers/log_writers.h"
#include "lostplot/base/file_io.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot {
namespace {

constexpr std::size_t kTargetBytes = 100u << 20;

std::string TempPath(const char* name) {
  return (std::filesystem::temp_directory_path() / name).string();
}

void Save(const std::string& path, const std::string& data) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return;
  std::fwrite(data.data(), 1, data.size(), f);
  std::fclose(f);
}

const std::string& UlogPath() {
  static const std::string path = [] {
    test::ULogWriter w;
    w.Format(test::ULogWriter::kLocalPosition);
    w.Format(test::ULogWriter::kAttitude);
    w.Format("sensor_combined:uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;"
             "int32_t accelerometer_timestamp_relative;float[3] accelerometer_m_s2;"
             "uint32_t accelerometer_integral_dt;uint8_t accelerometer_clipping;"
             "uint8_t[3] _padding0;");
    w.Subscribe(0, 1, "vehicle_local_position");
    w.Subscribe(0, 2, "vehicle_attitude");
    w.Subscribe(0, 3, "sensor_combined");
    const std::string sensor(8 + 12 + 4 + 4 + 12 + 4 + 1, '\0');
    for (std::uint64_t t_us = 0; w.data().size() < kTargetBytes; t_us += 1000) {
      std::string s = sensor;
      std::memcpy(&s[0], &t_us, 8);
      w.Data(3, s);
      if (t_us % 2000 == 0) w.Data(2, test::ULogWriter::Attitude(t_us, {0.9f, 0.1f, 0.2f, 0.37f}));
      if (t_us % 4000 == 0) {
        w.Data(1, test::ULogWriter::LocalPosition(t_us, 1.f, 2.f, 0.1f));
      }
    }
    const std::string p = TempPath("lostplot_readers_bench.ulg");
    Save(p, w.data());
    return p;
  }();
  return path;
}

const std::string& BagPath() {
  static const std::string path = [] {
    test::BagWriter w("none");
    const auto odom = w.Connection("/odom", "nav_msgs/Odometry");
    test::RosMessage m;
    std::size_t bytes = 0, in_chunk = 0;
    for (std::uint32_t i = 0; bytes < kTargetBytes; ++i) {
      m.sec = 1000 + i / 200;
      m.nsec = (i % 200) * 5000000u;
      m.v = {0.001 * (i % 1000), 0.2, 0.0};
      const std::string data = test::Ros1Serialize(m, test::RosKind::kOdometry);
      w.Message(odom, m.sec, m.nsec, data);
      bytes += data.size() + 60;
      in_chunk += data.size() + 60;
      if (in_chunk > (768u << 10)) {
        w.FlushChunk();
        in_chunk = 0;
      }
    }
    const std::string p = TempPath("lostplot_readers_bench.bag");
    Save(p, w.Finish());
    return p;
  }();
  return path;
}

const std::string& PathOf(int which) { return which == 0 ? UlogPath() : BagPath(); }

std::size_t FileBytes(const std::string& path) {
  return static_cast<std::size_t>(std::filesystem::file_size(path));
}

void BM_ReadFileBaseline(benchmark::State& state) {
  const std::string& path = PathOf(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    std::string data;
    if (!ReadFile(path, &data).ok()) state.SkipWithError("cannot read");
    benchmark::DoNotOptimize(data.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * FileBytes(path)));
}

void BM_MemcpyBaseline(benchmark::State& state) {
  std::string data;
  ReadFile(PathOf(static_cast<int>(state.range(0))), &data);
  std::string copy(data.size(), '\0');
  for (auto _ : state) {
    std::memcpy(copy.data(), data.data(), data.size());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * data.size()));
}

void BM_ReadVelocity(benchmark::State& state) {
  const std::string& path = PathOf(static_cast<int>(state.range(0)));
  std::size_t samples = 0;
  for (auto _ : state) {
    VelocityStream stream;
    std::vector<std::string> notes;
    const Status s = readers::ReadVelocity(path, {}, &stream, &notes);
    if (!s.ok()) state.SkipWithError(s.message().c_str());
    samples = stream.size();
  }
  state.counters["samples"] = static_cast<double>(samples);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * FileBytes(path)));
}

void BM_ParseBuffer(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  std::string data;
  ReadFile(PathOf(which), &data);
  const readers::LogFormat format = which == 0 ? readers::LogFormat::kULog
                                               : readers::LogFormat::kRos1Bag;
  for (auto _ : state) {
    readers::LogContents contents;
    VelocityStream stream;
    std::vector<std::string> notes;
    Status s = readers::ParseLogBuffer(data, format, "bench", {}, &contents);
    if (s.ok()) s = readers::SelectVelocity(contents, {}, &stream, &notes);
    if (!s.ok()) state.SkipWithError(s.message().c_str());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * data.size()));
}

// Argument 0: the ULog; 1: the bag.
BENCHMARK(BM_ReadFileBaseline)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0)->UseRealTime();
BENCHMARK(BM_MemcpyBaseline)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0)->UseRealTime();
BENCHMARK(BM_ReadVelocity)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0)->UseRealTime();
BENCHMARK(BM_ParseBuffer)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0)->UseRealTime();

}  // namespace
}  // namespace lostplot

#endif  // LOSTPLOT_HAVE_READERS
