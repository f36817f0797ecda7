// Benchmarks of the spectral core, each beside its baseline in the same run.
//
//   BM_SlidingAnalysis       the streaming analyzer over 1 h of 200 Hz 3-axis
//                            velocity, 1 s windows every 0.1 s, L = 100: the
//                            full PSD, total power and speed of every window.
//   BM_SlidingAnalysisNaive  the same windows, each from scratch: copy the
//                            window, Welch each axis (FFTW r2c, plan made
//                            once), no reuse.
//   BM_FftOnlyKernel         only the FFTs the analyzer does for the same
//                            windows (3 complex FFTs of L per window).
//   BM_FftOnlyNaive          only the FFTs the naive way does (9 real FFTs).
//   BM_StreamingPush         per-sample cost of Push in the online path,
//                            mean and worst case over a run.
//   BM_StreamingPushWorst    the worst push without the scheduler: every
//                            push of the first 2 s after a reset timed in
//                            each of 25 runs, the fastest of the runs kept
//                            per push (a preempted push is slow in one run
//                            only), then the slowest push (the first
//                            window, which transforms all M segments) and
//                            the slowest of the later windows.
// items_per_second is input samples per second throughout.
#include <benchmark/benchmark.h>
#include <fftw3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "lostplot/detector/welch.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot {
namespace {

constexpr double kRateHz = 200.0;
constexpr int kHourSamples = 720000;

struct Flight {
  std::vector<double> t, x, y, z;
};

// One hour of a smooth flight with estimator noise.
const Flight& HourFlight() {
  static const Flight flight = [] {
    Flight f;
    std::mt19937_64 rng(42);
    std::normal_distribution<double> noise(0.0, 0.02);
    for (int i = 0; i < kHourSamples; ++i) {
      const double t = i / kRateHz;
      f.t.push_back(t);
      f.x.push_back(1.5 * std::sin(0.2 * t) + noise(rng));
      f.y.push_back(1.0 * std::cos(0.13 * t) + noise(rng));
      f.z.push_back(0.2 * std::sin(0.5 * t) + noise(rng));
    }
    return f;
  }();
  return flight;
}

AnalyzerOptions HourOptions() {
  AnalyzerOptions options;
  options.signal.sample_rate_hz = kRateHz;
  options.signal.window_s = 1.0;
  options.signal.hop_s = 0.1;
  options.signal.segment_length = 100;
  options.compute_band_metrics = false;  // calibration needs only the PSD
  return options;
}

void BM_SlidingAnalysis(benchmark::State& state) {
  const Flight& f = HourFlight();
  std::unique_ptr<WindowAnalyzer> analyzer;
  WindowAnalyzer::Create(HourOptions(), &analyzer);
  std::vector<double> psd_sink(analyzer->geometry().bins);
  long windows = 0;
  for (auto _ : state) {
    analyzer->Reset();
    double power = 0.0, speed = 0.0;
    for (int i = 0; i < kHourSamples; ++i) {
      if (analyzer->Push(f.t[i], f.x[i], f.y[i], f.z[i]) ==
          PushEvent::kWindow) {
        const WindowResult& r = analyzer->result();
        power += r.total_power;
        speed += r.speed_mps;
        std::copy(r.psd, r.psd + r.bins, psd_sink.begin());
        benchmark::DoNotOptimize(psd_sink.data());
        ++windows;
      }
    }
    benchmark::DoNotOptimize(power);
    benchmark::DoNotOptimize(speed);
  }
  state.SetItemsProcessed(state.iterations() * kHourSamples);
  state.counters["windows"] = static_cast<double>(windows) / state.iterations();
}
BENCHMARK(BM_SlidingAnalysis)->Unit(benchmark::kMillisecond);

void BM_SlidingAnalysisNaive(benchmark::State& state) {
  const Flight& f = HourFlight();
  const AnalyzerOptions options = HourOptions();
  const int n = options.WindowSamples(), hop = options.HopSamples();
  std::unique_ptr<WelchPsd> welch;
  WelchPsd::Create(WelchOptions{kRateHz, options.SegmentLength()}, &welch);
  const int bins = welch->geometry().bins;
  const double df = welch->geometry().bin_width_hz;
  for (auto _ : state) {
    double power = 0.0, speed = 0.0;
    for (int end = n; end <= kHourSamples; end += hop) {
      // Copy the window, Welch each axis, sum: the obvious way.
      std::vector<double> x(f.x.begin() + end - n, f.x.begin() + end);
      std::vector<double> y(f.y.begin() + end - n, f.y.begin() + end);
      std::vector<double> z(f.z.begin() + end - n, f.z.begin() + end);
      std::vector<double> px(bins), py(bins), pz(bins), psd(bins);
      welch->Compute(x.data(), n, px.data());
      welch->Compute(y.data(), n, py.data());
      welch->Compute(z.data(), n, pz.data());
      double total = 0.0, speed_sum = 0.0;
      for (int k = 0; k < bins; ++k) {
        psd[k] = px[k] + py[k] + pz[k];
        total += psd[k];
      }
      for (int i = 0; i < n; ++i) {
        speed_sum += std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]);
      }
      power += total * df;
      speed += speed_sum / n;
      benchmark::DoNotOptimize(psd.data());
    }
    benchmark::DoNotOptimize(power);
    benchmark::DoNotOptimize(speed);
  }
  state.SetItemsProcessed(state.iterations() * kHourSamples);
}
BENCHMARK(BM_SlidingAnalysisNaive)->Unit(benchmark::kMillisecond);

// Pure FFT time of the analyzer's kernel for the same windows: with the
// segment cache two new segments per window, x+iy of each and z of both
// packed: three complex FFTs of L per window.
void BM_FftOnlyKernel(benchmark::State& state) {
  const int length = 100;
  const int windows = (kHourSamples - 200) / 20 + 1;
  fftw_complex* in = fftw_alloc_complex(length);
  fftw_complex* out = fftw_alloc_complex(length);
  const fftw_plan plan =
      fftw_plan_dft_1d(length, in, out, FFTW_FORWARD, FFTW_ESTIMATE);
  for (int i = 0; i < length; ++i) {
    in[i][0] = std::sin(i * 0.1);
    in[i][1] = std::cos(i * 0.3);
  }
  for (auto _ : state) {
    for (int w = 0; w < 3 * windows; ++w) {
      fftw_execute_dft(plan, in, out);
      benchmark::DoNotOptimize(out[1][0]);
    }
  }
  state.SetItemsProcessed(state.iterations() * kHourSamples);
  fftw_destroy_plan(plan);
  fftw_free(in);
  fftw_free(out);
}
BENCHMARK(BM_FftOnlyKernel)->Unit(benchmark::kMillisecond);

// Pure FFT time of the naive way: 3 segments x 3 axes real FFTs per window.
void BM_FftOnlyNaive(benchmark::State& state) {
  const int length = 100;
  const int windows = (kHourSamples - 200) / 20 + 1;
  double* in = fftw_alloc_real(length);
  fftw_complex* out = fftw_alloc_complex(length / 2 + 1);
  const fftw_plan plan = fftw_plan_dft_r2c_1d(length, in, out, FFTW_ESTIMATE);
  for (int i = 0; i < length; ++i) in[i] = std::sin(i * 0.1);
  for (auto _ : state) {
    for (int w = 0; w < 9 * windows; ++w) {
      fftw_execute_dft_r2c(plan, in, out);
      benchmark::DoNotOptimize(out[1][0]);
    }
  }
  state.SetItemsProcessed(state.iterations() * kHourSamples);
  fftw_destroy_plan(plan);
  fftw_free(in);
  fftw_free(out);
}
BENCHMARK(BM_FftOnlyNaive)->Unit(benchmark::kMillisecond);

// The online path, one sample at a time: mean and worst-case Push cost,
// the worst case being a hop on which the PSD is computed.
void BM_StreamingPush(benchmark::State& state) {
  const Flight& f = HourFlight();
  std::unique_ptr<WindowAnalyzer> analyzer;
  WindowAnalyzer::Create(HourOptions(), &analyzer);
  const int samples = 200000;
  double worst_ns = 0.0, total_ns = 0.0, window_total_ns = 0.0;
  long pushes = 0, windows = 0;
  for (auto _ : state) {
    analyzer->Reset();
    for (int i = 0; i < samples; ++i) {
      const auto start = std::chrono::steady_clock::now();
      const PushEvent event = analyzer->Push(f.t[i], f.x[i], f.y[i], f.z[i]);
      const double ns = std::chrono::duration<double, std::nano>(
                            std::chrono::steady_clock::now() - start)
                            .count();
      benchmark::DoNotOptimize(event);
      total_ns += ns;
      worst_ns = std::max(worst_ns, ns);
      if (event == PushEvent::kWindow) {
        window_total_ns += ns;
        ++windows;
      }
      ++pushes;
    }
  }
  state.SetItemsProcessed(state.iterations() * samples);
  state.counters["mean_ns"] = total_ns / pushes;
  state.counters["worst_ns"] = worst_ns;
  state.counters["window_push_mean_ns"] = window_total_ns / windows;
  // Share of one core at 200 Hz input.
  state.counters["core_pct_at_200hz"] = total_ns / pushes * 200.0 * 1e-9 * 100;
}
BENCHMARK(BM_StreamingPush)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_StreamingPushWorst(benchmark::State& state) {
  const Flight& f = HourFlight();
  std::unique_ptr<WindowAnalyzer> analyzer;
  WindowAnalyzer::Create(HourOptions(), &analyzer);
  const int samples = 400;  // the first window at 200, then every 20
  const int runs = 25;
  std::vector<double> fastest_ns(samples, 1e300);
  std::vector<bool> window(samples, false);
  for (auto _ : state) {
    for (int run = 0; run < runs; ++run) {
      analyzer->Reset();
      for (int i = 0; i < samples; ++i) {
        const auto start = std::chrono::steady_clock::now();
        const PushEvent event = analyzer->Push(f.t[i], f.x[i], f.y[i], f.z[i]);
        const double ns = std::chrono::duration<double, std::nano>(
                              std::chrono::steady_clock::now() - start)
                              .count();
        benchmark::DoNotOptimize(event);
        fastest_ns[i] = std::min(fastest_ns[i], ns);
        window[i] = event == PushEvent::kWindow;
      }
    }
  }
  double worst_ns = 0.0, worst_later_window_ns = 0.0, other_ns = 0.0;
  int first_window = -1;
  for (int i = 0; i < samples; ++i) {
    worst_ns = std::max(worst_ns, fastest_ns[i]);
    if (window[i] && first_window < 0) {
      first_window = i;
    } else if (window[i]) {
      worst_later_window_ns = std::max(worst_later_window_ns, fastest_ns[i]);
    } else {
      other_ns = std::max(other_ns, fastest_ns[i]);
    }
  }
  state.counters["worst_push_ns"] = worst_ns;
  state.counters["first_window_ns"] = fastest_ns[first_window];
  state.counters["later_window_worst_ns"] = worst_later_window_ns;
  state.counters["no_window_worst_ns"] = other_ns;
}
BENCHMARK(BM_StreamingPushWorst)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace lostplot
