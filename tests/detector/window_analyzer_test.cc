#include "lostplot/detector/window_analyzer.h"

#include <fftw3.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>

#include "alloc_counter.h"
#include "lostplot/base/sha256.h"
#include "test_util.h"

namespace lostplot {
namespace {

std::unique_ptr<WindowAnalyzer> MakeAnalyzer(const AnalyzerOptions& options) {
  std::unique_ptr<WindowAnalyzer> analyzer;
  const Status status = WindowAnalyzer::Create(options, &analyzer);
  EXPECT_TRUE(status.ok()) << status.message();
  return analyzer;
}

VelocityStream NoisyFlight(double fs, int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  VelocityStream s;
  for (int i = 0; i < n; ++i) {
    const double t = i / fs;
    s.Append(100.0 + t, std::sin(0.7 * t) + noise(rng),
             0.5 * std::cos(0.3 * t) + noise(rng), 0.1 + noise(rng));
  }
  return s;
}

class AnalyzerGoldenTest : public ::testing::TestWithParam<const char*> {};

// Every window's PSD equals scipy.signal.welch of that window (1e-9 relative
// on every bin), and so do its speed and total power.
TEST_P(AnalyzerGoldenTest, WindowsEqualScipyWelch) {
  const std::string name = GetParam();
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(
      testing::TestDataPath("golden/psd_" + name + "_input.csv"), &stream).ok());
  const testing::CsvTable golden = testing::ReadCsvTable(
      testing::TestDataPath("golden/psd_" + name + "_windows.csv"));
  const double fs = std::stod(name.substr(name.find('_') + 1));
  const int length = std::stoi(name.substr(name.find("_L") + 2));
  AnalyzerOptions options;
  options.signal.sample_rate_hz = fs;
  options.signal.segment_length = length;
  StreamAnalysis analysis;
  ASSERT_TRUE(AnalyzeStream(stream, options, true, &analysis).ok());
  ASSERT_EQ(analysis.windows.size(), golden.rows.size());
  for (std::size_t w = 0; w < golden.rows.size(); ++w) {
    const auto& row = golden.rows[w];
    EXPECT_EQ(analysis.windows[w].end_index, static_cast<long>(row[0]));
    EXPECT_NEAR(analysis.windows[w].speed_mps, row[1], 1e-12 * row[1]);
    EXPECT_NEAR(analysis.windows[w].total_power, row[2], 1e-9 * row[2]);
    ASSERT_EQ(static_cast<int>(row.size()) - 3, analysis.bins);
    const double* psd = analysis.Psd(w);
    for (int k = 0; k < analysis.bins; ++k) {
      EXPECT_LE(std::fabs(psd[k] - row[3 + k]), 1e-9 * row[3 + k])
          << name << " window " << w << " bin " << k;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, AnalyzerGoldenTest,
                         ::testing::Values("white_200_L100", "tones_200_L151",
                                           "walk_100_L50", "white_30_L15",
                                           "tones_250_L125"));

struct Geometry {
  double fs;
  double window_s;
  double hop_s;
  int segment_length;
};

class AnalyzerBatchTest : public ::testing::TestWithParam<Geometry> {};

// The streaming analyzer (segment cache, packed FFTs) gives the windows that
// a from-scratch Welch of each window gives.
TEST_P(AnalyzerBatchTest, StreamingEqualsFromScratchWelch) {
  const Geometry g = GetParam();
  AnalyzerOptions options;
  options.signal.sample_rate_hz = g.fs;
  options.signal.window_s = g.window_s;
  options.signal.hop_s = g.hop_s;
  options.signal.segment_length = g.segment_length;
  auto analyzer = MakeAnalyzer(options);
  const int n = analyzer->window_samples();
  std::unique_ptr<WelchPsd> welch;
  ASSERT_TRUE(WelchPsd::Create(
      WelchOptions{g.fs, analyzer->geometry().segment_length}, &welch).ok());
  const VelocityStream s = NoisyFlight(g.fs, 8 * n + 17, 5);
  std::vector<double> px(welch->geometry().bins), py(px), pz(px);
  int windows = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (analyzer->Push(s.t_s[i], s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]) !=
        PushEvent::kWindow) {
      continue;
    }
    ++windows;
    const std::size_t first = i + 1 - n;
    welch->Compute(s.vx_mps.data() + first, n, px.data());
    welch->Compute(s.vy_mps.data() + first, n, py.data());
    welch->Compute(s.vz_mps.data() + first, n, pz.data());
    const WindowResult& r = analyzer->result();
    EXPECT_EQ(r.t_end_s, s.t_s[i]);
    EXPECT_EQ(r.t_start_s, s.t_s[first]);
    for (int k = 0; k < r.bins; ++k) {
      const double want = px[k] + py[k] + pz[k];
      EXPECT_LE(std::fabs(r.psd[k] - want), 1e-10 * want) << "bin " << k;
    }
  }
  EXPECT_EQ(windows, (static_cast<int>(s.size()) - n) /
                             analyzer->hop_samples() + 1);
}

INSTANTIATE_TEST_SUITE_P(
    Geometries, AnalyzerBatchTest,
    ::testing::Values(Geometry{200, 1.0, 0.1, 0}, Geometry{200, 1.0, 0.1, 137},
                      Geometry{200, 1.0, 0.1, 200}, Geometry{100, 1.0, 0.1, 0},
                      Geometry{30, 1.0, 0.1, 0}, Geometry{250, 1.0, 0.1, 125},
                      Geometry{1000, 1.0, 0.1, 0}, Geometry{10, 1.0, 0.1, 0},
                      Geometry{200, 2.0, 0.05, 301}, Geometry{60, 1.0, 0.2, 31}));

// Largest relative difference, over every bin of every window, between the
// analyzer's PSD and a from-scratch Welch of each axis of the same window
// (the naive path: every segment transformed by itself, no reuse, no
// packing). Counts the windows into `windows`.
double MaxRelativeToNaive(const AnalyzerOptions& options,
                          const VelocityStream& s, int* windows) {
  auto analyzer = MakeAnalyzer(options);
  const int n = analyzer->window_samples();
  std::unique_ptr<WelchPsd> welch;
  EXPECT_TRUE(WelchPsd::Create(WelchOptions{options.signal.sample_rate_hz,
                                            analyzer->geometry().segment_length},
                               &welch)
                  .ok());
  std::vector<double> px(welch->geometry().bins), py(px), pz(px);
  double worst = 0.0;
  *windows = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (analyzer->Push(s.t_s[i], s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]) !=
        PushEvent::kWindow) {
      continue;
    }
    ++*windows;
    const std::size_t first = i + 1 - n;
    welch->Compute(s.vx_mps.data() + first, n, px.data());
    welch->Compute(s.vy_mps.data() + first, n, py.data());
    welch->Compute(s.vz_mps.data() + first, n, pz.data());
    const WindowResult& r = analyzer->result();
    // Relative to the bin; a bin more than 1e3 below the window's largest
    // is measured against 1e-3 of that peak (so 1e-12 there means 1e-15 of
    // the peak: the rounding floor of an FFT of doubles).
    double peak = 0.0;
    for (int k = 0; k < r.bins; ++k) {
      peak = std::max(peak, px[k] + py[k] + pz[k]);
    }
    for (int k = 0; k < r.bins; ++k) {
      const double want = px[k] + py[k] + pz[k];
      worst = std::max(worst, std::fabs(r.psd[k] - want) /
                                  std::max(want, 1e-3 * peak));
    }
  }
  return worst;
}

// Random geometries (rates 30-1000 Hz, windows 0.5-2 s, hops 0.05-0.5 s,
// any allowed segment length): the segment-reuse kernel equals the naive
// per-window Welch to 1e-12 relative on every bin (see MaxRelativeToNaive
// for bins far below the peak), where segments align
// (reused) and where they do not (the fallback).
TEST(WindowAnalyzerTest, ReuseKernelEqualsNaiveOnRandomGeometries) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> rate(30.0, 1000.0), window(0.5, 2.0),
      hop(0.05, 0.5);
  int reused = 0, fallback = 0;
  for (int c = 0; c < 40; ++c) {
    AnalyzerOptions options;
    options.signal.sample_rate_hz = rate(rng);
    options.signal.window_s = window(rng);
    options.signal.hop_s = std::min(hop(rng), options.signal.window_s);
    if (c % 2) {
      // Half the cases on round numbers, where hops and segments align.
      const double windows[4] = {0.5, 1.0, 1.5, 2.0};
      const double hops[4] = {0.05, 0.1, 0.2, 0.25};
      options.signal.sample_rate_hz = 40.0 * std::round(options.signal.sample_rate_hz / 40.0);
      options.signal.window_s = windows[rng() % 4];
      options.signal.hop_s = std::min(hops[rng() % 4], options.signal.window_s);
    }
    options.compute_band_metrics = false;
    ASSERT_TRUE(options.Validate().ok());
    const int n = options.WindowSamples();
    if (c % 4 == 2) {
      options.signal.segment_length =
          n / 2 + static_cast<int>(rng() % static_cast<unsigned>(n - n / 2 + 1));
    }
    auto probe = MakeAnalyzer(options);
    (probe->reuses_segments() ? reused : fallback) += 1;
    const VelocityStream s = NoisyFlight(
        options.signal.sample_rate_hz, 2 * n + 12 * options.HopSamples() + 11,
        static_cast<unsigned>(c));
    int windows = 0;
    const double worst = MaxRelativeToNaive(options, s, &windows);
    EXPECT_GT(windows, 10);
    EXPECT_LE(worst, 1e-12) << "fs " << options.signal.sample_rate_hz << " W "
                            << options.signal.window_s << " H " << options.signal.hop_s
                            << " L " << options.SegmentLength();
  }
  EXPECT_GE(reused, 8);
  EXPECT_GE(fallback, 10);
}

// The same on the golden cases' inputs and geometries.
TEST_P(AnalyzerGoldenTest, ReuseKernelEqualsNaiveToTheLastDigits) {
  const std::string name = GetParam();
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(
      testing::TestDataPath("golden/psd_" + name + "_input.csv"), &stream).ok());
  AnalyzerOptions options;
  options.signal.sample_rate_hz = std::stod(name.substr(name.find('_') + 1));
  options.signal.segment_length = std::stoi(name.substr(name.find("_L") + 2));
  int windows = 0;
  EXPECT_LE(MaxRelativeToNaive(options, stream, &windows), 1e-12);
  EXPECT_GT(windows, 0);
}

// Change indication (as PX4's replay of a recorded input): the analyzer's
// output bits on the golden inputs, five geometries each (the file's own,
// the defaults, 2 s windows every 0.05 s, a hop of 0.105 s that shares no
// segment, 0.5 s windows every 0.25 s), hashed. Recorded from main's kernel
// at 03fc14a and kept by every rewrite since: the printed outputs (psd,
// psd --sliding, detect, calibrate) are shortest round-trip numbers, so a
// kernel change that moves one bit moves an output. The bits depend on
// FFTW's plan (its build and the processor's SIMD): each case runs where
// FFTW's estimate plan for its length is the recorded one, and says so
// where it is not. LOSTPLOT_PRINT_BITS=1 prints the table.
struct RecordedBits {
  const char* input;  // golden/psd_<input>_input.csv
  double window_s, hop_s;
  int segment_length;  // 0: the default N/2
  int windows;
  const char* plan_sha;  // first 16 hex digits of fftw_sprint_plan's text
  const char* bits_sha;  // first 16 hex digits over every window's bits
};

std::string Sha16(const std::string& bytes) { return Sha256Hex(bytes).substr(0, 16); }

// The text of FFTW's estimate plan of the analyzer's complex FFT of L.
std::string PlanSha(int length) {
  fftw_complex* in = fftw_alloc_complex(length);
  fftw_complex* out = fftw_alloc_complex(length);
  const fftw_plan plan =
      fftw_plan_dft_1d(length, in, out, FFTW_FORWARD, FFTW_ESTIMATE);
  char* text = fftw_sprint_plan(plan);
  const std::string sha = Sha16(text);
  std::free(text);
  fftw_destroy_plan(plan);
  fftw_free(in);
  fftw_free(out);
  return sha;
}

TEST(WindowAnalyzerTest, OutputBitsAreTheRecordedOnes) {
  const RecordedBits recorded[] = {
#include "window_analyzer_bits.inc"
  };
  const bool print = std::getenv("LOSTPLOT_PRINT_BITS") != nullptr;
  int checked = 0;
  for (const RecordedBits& r : recorded) {
    VelocityStream stream;
    const std::string name = r.input;
    ASSERT_TRUE(ReadStreamCsv(
        testing::TestDataPath("golden/psd_" + name + "_input.csv"), &stream).ok());
    AnalyzerOptions options;
    options.signal.sample_rate_hz = std::stod(name.substr(name.find('_') + 1));
    options.signal.window_s = r.window_s;
    options.signal.hop_s = r.hop_s;
    options.signal.segment_length = r.segment_length;
    auto analyzer = MakeAnalyzer(options);
    std::string bits;
    int windows = 0;
    for (std::size_t i = 0; i < stream.size(); ++i) {
      if (analyzer->Push(stream.t_s[i], stream.vx_mps[i], stream.vy_mps[i],
                         stream.vz_mps[i]) != PushEvent::kWindow) {
        continue;
      }
      ++windows;
      const WindowResult& w = analyzer->result();
      const double values[] = {w.t_start_s, w.t_end_s, w.speed_mps,
                               w.total_power, w.band.power, w.band.centroid_hz,
                               w.band.bandwidth_hz, w.band.entropy_bits};
      bits.append(reinterpret_cast<const char*>(values), sizeof(values));
      bits.append(reinterpret_cast<const char*>(w.psd), sizeof(double) * w.bins);
    }
    const std::string plan = PlanSha(options.SegmentLength());
    if (print) {
      std::printf("    {\"%s\", %g, %g, %d, %d, \"%s\", \"%s\"},\n", r.input,
                  r.window_s, r.hop_s, r.segment_length, windows, plan.c_str(),
                  Sha16(bits).c_str());
    }
    if (plan != r.plan_sha) {
      std::printf("[ SKIPPED  ] %s L %d: FFTW's plan here is not the recorded "
                  "one; its bits are not comparable\n",
                  r.input, options.SegmentLength());
      continue;
    }
    ++checked;
    EXPECT_EQ(windows, r.windows) << name << " " << r.window_s << " " << r.hop_s;
    EXPECT_EQ(Sha16(bits), r.bits_sha)
        << name << " window " << r.window_s << " s, hop " << r.hop_s
        << " s, L " << options.SegmentLength() << ": the output bits moved";
  }
  std::printf("%d of %zu recorded cases checked bit for bit\n", checked,
              sizeof(recorded) / sizeof(recorded[0]));
}

// At the defaults window k's third segment is window k+5's first: the
// kernel transforms two new segments per window, not three.
TEST(WindowAnalyzerTest, DefaultGeometryReusesSegments) {
  AnalyzerOptions options;
  options.signal.sample_rate_hz = 200.0;
  auto analyzer = MakeAnalyzer(options);
  EXPECT_TRUE(analyzer->reuses_segments());
  EXPECT_EQ(analyzer->new_segments_per_window(), 2);
  // A hop of 0.105 s (21 samples) against a step of 50: no window shares a
  // segment with another, so the analyzer keeps no cache.
  options.signal.hop_s = 0.105;
  auto unaligned = MakeAnalyzer(options);
  EXPECT_FALSE(unaligned->reuses_segments());
  EXPECT_EQ(unaligned->new_segments_per_window(), 3);
  // 100 s windows at 1 kHz would share segments, but the cache (1001
  // periodograms of 25001 bins, 200 MB) exceeds kMaxCacheBytes: fallback.
  options.signal.sample_rate_hz = 1000.0;
  options.signal.window_s = 100.0;
  options.signal.hop_s = 0.1;
  auto large = MakeAnalyzer(options);
  EXPECT_FALSE(large->reuses_segments());
  EXPECT_EQ(large->new_segments_per_window(), 3);
}

TEST(WindowAnalyzerTest, BatchAnalysisEqualsPushingOneSampleAtATime) {
  AnalyzerOptions options;
  options.signal.sample_rate_hz = 200;
  const VelocityStream s = NoisyFlight(200, 3000, 9);
  StreamAnalysis batch;
  ASSERT_TRUE(AnalyzeStream(s, options, true, &batch).ok());
  auto analyzer = MakeAnalyzer(options);
  std::size_t w = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (analyzer->Push(s.t_s[i], s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]) !=
        PushEvent::kWindow) {
      continue;
    }
    ASSERT_LT(w, batch.windows.size());
    const WindowResult& r = analyzer->result();
    EXPECT_EQ(r.t_end_s, batch.windows[w].t_end_s);
    EXPECT_EQ(r.speed_mps, batch.windows[w].speed_mps);
    EXPECT_EQ(r.total_power, batch.windows[w].total_power);
    for (int k = 0; k < r.bins; ++k) EXPECT_EQ(r.psd[k], batch.Psd(w)[k]);
    ++w;
  }
  EXPECT_EQ(w, batch.windows.size());
}

TEST(WindowAnalyzerTest, LowRatesGrowTheWindowToTwentySamples) {
  AnalyzerOptions options;
  options.signal.sample_rate_hz = 10.0;
  ASSERT_TRUE(options.Validate().ok());
  EXPECT_EQ(options.WindowSamples(), 20);
  EXPECT_DOUBLE_EQ(options.WindowSeconds(), 2.0);
  EXPECT_EQ(options.HopSamples(), 1);
  EXPECT_EQ(options.SegmentLength(), 10);
}

TEST(WindowAnalyzerTest, AGapResetsTheWindowAndIsReportedAsADropout) {
  AnalyzerOptions options;
  options.signal.sample_rate_hz = 100.0;
  auto analyzer = MakeAnalyzer(options);
  int windows = 0;
  for (int i = 0; i < 150; ++i) {
    windows += analyzer->Push(i * 0.01, 1, 0, 0) == PushEvent::kWindow;
  }
  EXPECT_EQ(windows, 6);  // at 100, 110, ..., 150 samples
  // 2 periods of gap is not a dropout, 3 periods is.
  EXPECT_EQ(analyzer->Push(1.51, 1, 0, 0), PushEvent::kNone);
  EXPECT_EQ(analyzer->Push(1.54, 1, 0, 0), PushEvent::kDropout);
  EXPECT_EQ(analyzer->fill(), 1);
  // The next window needs a whole new window of samples.
  int first_window_at = -1;
  for (int i = 1; i <= 100; ++i) {
    if (analyzer->Push(1.54 + i * 0.01, 1, 0, 0) == PushEvent::kWindow) {
      first_window_at = i;
      break;
    }
  }
  EXPECT_EQ(first_window_at, 99);
  EXPECT_NEAR(analyzer->result().t_start_s, 1.54, 1e-12);
}

TEST(WindowAnalyzerTest, RejectsBadSamplesWithoutChangingState) {
  AnalyzerOptions options;
  options.signal.sample_rate_hz = 50.0;
  auto analyzer = MakeAnalyzer(options);
  for (int i = 0; i < 10; ++i) analyzer->Push(i * 0.02, 0, 1, 0);
  EXPECT_EQ(analyzer->Push(0.18, 0, 1, 0), PushEvent::kRejected);
  EXPECT_EQ(analyzer->Push(0.2, std::nan(""), 1, 0), PushEvent::kRejected);
  EXPECT_EQ(analyzer->Push(INFINITY, 0, 1, 0), PushEvent::kRejected);
  EXPECT_EQ(analyzer->fill(), 10);
  EXPECT_EQ(analyzer->Push(0.2, 0, 1, 0), PushEvent::kNone);
  EXPECT_EQ(analyzer->fill(), 11);
}

TEST(WindowAnalyzerTest, OptionsValidationNamesTheField) {
  std::unique_ptr<WindowAnalyzer> analyzer;
  AnalyzerOptions options;
  options.signal.sample_rate_hz = 200;
  options.signal.segment_length = 99;  // below N/2 = 100
  Status status = WindowAnalyzer::Create(options, &analyzer);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("segment_length"), std::string::npos);
  options.signal.segment_length = 0;
  options.signal.hop_s = 2.0;
  status = WindowAnalyzer::Create(options, &analyzer);
  EXPECT_NE(status.message().find("hop_s"), std::string::npos);
  options.signal.hop_s = 0.1;
  options.signal.sample_rate_hz = -1;
  status = WindowAnalyzer::Create(options, &analyzer);
  EXPECT_NE(status.message().find("sample_rate_hz"), std::string::npos);
}

// The real-time rule: after Create, Push allocates nothing, whatever happens
// (windows, dropouts, rejected samples).
TEST(WindowAnalyzerTest, PushAllocatesNothingOverALongRun) {
  // With the segment cache (hop 0.1 s) and without it (0.105 s).
  for (double hop_s : {0.1, 0.105}) {
    AnalyzerOptions options;
    options.signal.sample_rate_hz = 200.0;
    options.signal.hop_s = hop_s;
    auto analyzer = MakeAnalyzer(options);
    EXPECT_EQ(analyzer->reuses_segments(), hop_s == 0.1);
    std::mt19937_64 rng(1);
    std::normal_distribution<double> noise(0.0, 0.1);
    std::vector<double> v(3 * 4096);
    for (double& x : v) x = noise(rng);
    const long before = testing::AllocationCount();
    long windows = 0;
    double t = 0.0;
    for (int i = 0; i < 200000; ++i) {
      t += (i % 50000 == 49999) ? 0.5 : 0.005;  // a few dropouts
      const double* s = v.data() + 3 * (i % 4096);
      windows += analyzer->Push(t, s[0], s[1], s[2]) == PushEvent::kWindow;
      if (i % 70001 == 0) analyzer->Push(t, NAN, 0, 0);  // rejected
    }
    const long after = testing::AllocationCount();
    EXPECT_GT(windows, 9000);
    EXPECT_EQ(after - before, 0) << "Push allocated";
  }
}

}  // namespace
}  // namespace lostplot
