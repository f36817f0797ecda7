// The bodies of the text fuzz targets (issue 20): the velocity-stream CSV,
// whole and line by line as `detect -` reads it, and the YAML configs
// (detector; service and simulation where those libraries are linked).
// Shared by the libFuzzer entry point (text_fuzzer.cc, run by scripts/fuzz)
// and the suite's bounded smoke run (tests/readers/fuzz_smoke_test.cc).
// Each parses `bytes`; any crash, hang or sanitizer report is a bug, errors
// returned as Status are expected.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "lostplot/detector/detector.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/stream.h"
#include "lostplot/readers/log_reader.h"
#ifdef LOSTPLOT_FUZZ_HAVE_SERVICE
#include "lostplot/service/service_config.h"
#endif
#ifdef LOSTPLOT_FUZZ_HAVE_SIM
#include "lostplot/sim/config.h"
#endif

namespace lostplot::fuzz {

// The stream CSV: whole, through format detection, and one line at a time
// with the rows pushed into a detector (any finite speed, so that the
// detector's own range check is reached too).
inline void FuzzStreamCsv(std::string_view bytes) {
  (void)readers::DetectFormatFromBytes(bytes, "fuzz.csv");
  VelocityStream stream;
  (void)ParseStreamCsv(bytes, "fuzz", &stream);
  static const std::unique_ptr<Detector> detector = [] {
    DetectorConfig config;
    config.signal.sample_rate_hz = 100.0;
    config.bins.resize(20);
    for (std::size_t b = 0; b < config.bins.size(); ++b) {
      config.bins[b].speed_min_mps = 0.1 * b;
      config.bins[b].speed_max_mps = 0.1 * (b + 1);
      config.bins[b].cutoff_hz = 10.0;
    }
    config.threshold_m2_s2 = 1e-3;
    std::unique_ptr<Detector> d;
    (void)Detector::Create(config, &d);
    return d;
  }();
  InputLimits limits;
  limits.max_speed_mps = 1e300;
  StreamCsvParser parser("fuzz", limits);
  if (detector) detector->Reset();
  std::size_t start = 0, line_number = 0;
  while (start <= bytes.size()) {
    std::size_t end = bytes.find('\n', start);
    if (end == std::string_view::npos) end = bytes.size();
    StreamCsvParser::LineKind kind;
    StreamRow row;
    if (parser.ParseLine(bytes.substr(start, end - start), ++line_number, &kind, &row).ok() &&
        kind == StreamCsvParser::LineKind::kRow && detector) {
      (void)detector->Push(row.t_s, row.v_mps);
    }
    start = end + 1;
  }
}

// A detector config; a valid one also makes a detector.
inline void FuzzDetectorConfig(std::string_view bytes) {
  DetectorConfig config;
  if (!ParseDetectorConfig(bytes, "fuzz.yaml", &config).ok()) return;
  std::unique_ptr<Detector> detector;
  if (!Detector::Create(config, &detector).ok()) return;
  const double v[3] = {0.5, 0.1, 0.0};
  for (int i = 0; i < 8; ++i) (void)detector->Push(i / config.signal.sample_rate_hz, v);
}

#ifdef LOSTPLOT_FUZZ_HAVE_SERVICE
inline void FuzzServiceConfig(std::string_view bytes) {
  service::ServiceConfig config;
  (void)service::ParseServiceConfig(bytes, "fuzz.yaml", "", &config);
}
#endif

#ifdef LOSTPLOT_FUZZ_HAVE_SIM
// A scenario and a fault file (the same bytes as both).
inline void FuzzSimConfigs(std::string_view bytes) {
  sim::ScenarioConfig scenario;
  (void)sim::ParseScenario(std::string(bytes), "fuzz.yaml", "", &scenario);
  std::vector<sim::FaultSpec> faults;
  (void)sim::ParseFaults(std::string(bytes), "fuzz.yaml", &faults);
}
#endif

}  // namespace lostplot::fuzz
