// Benchmarks of the velocity-stream CSV reader, each beside its baseline in
// the same run, on a 1-hour 200 Hz stream CSV (720,000 rows, about 49 MB,
// shortest round-trip numbers as numpy's repr writes them) made in the
// temporary folder when the benchmark starts.
//
//   BM_CsvPlainRead      read(2) of the file's bytes in 1 MiB blocks, nothing
//                        else: the page-cache speed.
//   BM_CsvLineByLine     the line-by-line parser alone (StreamCsvParser::
//                        ParseLine on every line of the text in memory): the
//                        path every row took before the fast path.
//   BM_CsvReadStream     ReadStreamCsv: the file into the stream's columns.
//   BM_CsvIntoAnalysis   StreamCsvReader in chunks of 65,536 rows into the
//                        window analyzer (1 s windows every 0.1 s, the
//                        PSD of every window): reading into the analysis,
//                        the reader's thread parsing ahead (the default).
//   BM_CsvIntoAnalysisNoReadAhead  the same with read-ahead off: parsing
//                        and analysis take turns on one thread.
// bytes_per_second is file bytes per second throughout. The two
// IntoAnalysis benchmarks run on two threads when read-ahead is on, so they
// are timed by the wall clock (UseRealTime) and their CPU column is the
// whole process's: on a shared machine the wall clock is the noisy one.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/stream.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot {
namespace {

struct HourCsv {
  std::string path;
  std::size_t bytes = 0;
};

// CPU seconds of `clock` (a thread's or the process's).
double CpuSeconds(clockid_t clock) {
  timespec now;
  clock_gettime(clock, &now);
  return now.tv_sec + 1e-9 * now.tv_nsec;
}

const HourCsv& HourFile() {
  static const HourCsv file = [] {
    HourCsv f;
    const char* tmp = std::getenv("TMPDIR");
    f.path = std::string(tmp ? tmp : "/tmp") + "/lostplot_bench_hour_" +
             std::to_string(::getpid()) + ".csv";
    std::mt19937_64 rng(1);
    std::normal_distribution<double> noise(0.0, 0.02);
    std::string text = "t,vx,vy,vz\n";
    for (int i = 0; i < 720000; ++i) {
      const double t = i / 200.0;
      AppendNumber(t, &text);
      text += ',';
      AppendNumber(1.5 * std::sin(0.2 * t) + noise(rng), &text);
      text += ',';
      AppendNumber(std::cos(0.13 * t) + noise(rng), &text);
      text += ',';
      AppendNumber(0.2 * std::sin(0.5 * t) + noise(rng), &text);
      text += '\n';
    }
    WriteFileAtomically(f.path, text);
    f.bytes = text.size();
    std::atexit([] { std::remove(HourFile().path.c_str()); });
    return f;
  }();
  return file;
}

void BM_CsvPlainRead(benchmark::State& state) {
  const HourCsv& f = HourFile();
  std::vector<char> block(1 << 20);
  for (auto _ : state) {
    const int fd = ::open(f.path.c_str(), O_RDONLY);
    std::size_t total = 0;
    ssize_t got;
    while ((got = ::read(fd, block.data(), block.size())) > 0) total += got;
    ::close(fd);
    benchmark::DoNotOptimize(total);
  }
  state.SetBytesProcessed(state.iterations() * f.bytes);
}
BENCHMARK(BM_CsvPlainRead)->Unit(benchmark::kMillisecond)->MinTime(1.0);

void BM_CsvLineByLine(benchmark::State& state) {
  const HourCsv& f = HourFile();
  std::string text;
  ReadFile(f.path, &text);
  for (auto _ : state) {
    StreamCsvParser parser(f.path);
    std::size_t pos = 0, line_number = 0;
    double sum = 0.0;
    while (pos < text.size()) {
      std::size_t nl = text.find('\n', pos);
      if (nl == std::string::npos) nl = text.size();
      StreamCsvParser::LineKind kind;
      StreamRow row;
      parser.ParseLine(std::string_view(text).substr(pos, nl - pos),
                       ++line_number, &kind, &row);
      if (kind == StreamCsvParser::LineKind::kRow) sum += row.v_mps[0];
      pos = nl + 1;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetBytesProcessed(state.iterations() * f.bytes);
}
BENCHMARK(BM_CsvLineByLine)->Unit(benchmark::kMillisecond)->MinTime(1.0);

void BM_CsvReadStream(benchmark::State& state) {
  const HourCsv& f = HourFile();
  for (auto _ : state) {
    VelocityStream stream;
    if (!ReadStreamCsv(f.path, &stream).ok()) state.SkipWithError("read");
    benchmark::DoNotOptimize(stream.vz_mps.data());
  }
  state.SetBytesProcessed(state.iterations() * f.bytes);
}
BENCHMARK(BM_CsvReadStream)->Unit(benchmark::kMillisecond)->MinTime(1.0);

void CsvIntoAnalysis(benchmark::State& state, std::size_t ahead_rows) {
  const HourCsv& f = HourFile();
  AnalyzerOptions options;
  options.signal.sample_rate_hz = 200.0;
  std::unique_ptr<WindowAnalyzer> analyzer;
  WindowAnalyzer::Create(options, &analyzer);
  long windows = 0;
  double caller_cpu_s = 0.0, process_cpu_s = 0.0;
  for (auto _ : state) {
    const double caller_start = CpuSeconds(CLOCK_THREAD_CPUTIME_ID);
    const double process_start = CpuSeconds(CLOCK_PROCESS_CPUTIME_ID);
    analyzer->Reset();
    std::unique_ptr<StreamCsvReader> reader;
    StreamCsvReader::Open(f.path, &reader);
    reader->set_read_ahead_rows(ahead_rows);
    VelocityStream chunk;
    double power = 0.0;
    while (reader->Read(65536, &chunk).ok() && chunk.size() > 0) {
      for (std::size_t i = 0; i < chunk.size(); ++i) {
        if (analyzer->Push(chunk.t_s[i], chunk.vx_mps[i], chunk.vy_mps[i],
                           chunk.vz_mps[i]) == PushEvent::kWindow) {
          power += analyzer->result().total_power;
          ++windows;
        }
      }
    }
    benchmark::DoNotOptimize(power);
    reader.reset();  // joins the read-ahead thread
    caller_cpu_s += CpuSeconds(CLOCK_THREAD_CPUTIME_ID) - caller_start;
    process_cpu_s += CpuSeconds(CLOCK_PROCESS_CPUTIME_ID) - process_start;
  }
  state.SetBytesProcessed(state.iterations() * f.bytes);
  state.counters["windows"] = static_cast<double>(windows) / state.iterations();
  // CPU seconds of the caller's thread (analysis, taking rows) and of the
  // rest of the process (the read-ahead's parsing), per pass; on two free
  // cores a pass takes about the larger, so bytes over it is the rate the
  // wall clock shows on an idle machine (on a loaded one it shows less).
  const double caller = caller_cpu_s / state.iterations();
  const double other = process_cpu_s / state.iterations() - caller;
  state.counters["caller_cpu_ms"] = 1e3 * caller;
  state.counters["other_cpu_ms"] = 1e3 * other;
  state.counters["two_core_MBps"] = f.bytes / std::max(caller, other) / 1e6;
}

void BM_CsvIntoAnalysis(benchmark::State& state) {
  CsvIntoAnalysis(state, StreamCsvReader::kReadAheadRows);
}
BENCHMARK(BM_CsvIntoAnalysis)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

void BM_CsvIntoAnalysisNoReadAhead(benchmark::State& state) {
  CsvIntoAnalysis(state, 0);
}
BENCHMARK(BM_CsvIntoAnalysisNoReadAhead)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

}  // namespace
}  // namespace lostplot
