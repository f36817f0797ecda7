// Change indication (the PX4 habit): the smoke campaign at fixed seeds, then
// `lostplot calibrate` on its healthy runs and `lostplot evaluate` on its
// faulty ones. The stream digests and the metrics are compared with
// tests/sim/expected/smoke_change_indication.txt, so any change to
// simulation, calibration or detection shows up as a reviewed diff of that
// file, never silently.
//
// To accept a change: LOSTPLOT_UPDATE_EXPECTED=1 ./sim_regression_test, then
// review and commit the diff of the expected file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "lostplot/base/file_io.h"
#include "test_util.h"

namespace {

struct Result {
  int exit_code;
  std::string output;
};

Result RunIn(const std::string& dir, const std::string& arguments) {
  const std::string command =
      "cd '" + dir + "' && '" + LOSTPLOT_EXE + "' -q " + arguments + " 2>&1";
  // stdout and stderr together, through the suites' shared runner.
  const lostplot::testing::CommandResult r = lostplot::testing::RunCommand(command);
  return Result{r.exit_code, r.out};
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  std::string field;
  while (std::getline(in, field, ',')) fields.push_back(field);
  return fields;
}

// The number after "key": in `json`, searched from `from` on; NaN if absent.
double JsonNumber(const std::string& json, const std::string& key,
                  std::size_t from = 0) {
  const std::size_t at = json.find("\"" + key + "\":", from);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

// Metrics to 6 significant digits: they go through FFTW, whose last bits
// may depend on the plan; the streams' digests are exact.
std::string Rounded(double value) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.6g", value);
  return text;
}

TEST(RegressionTest, SmokeCampaignCalibrateEvaluateMatchExpected) {
  const std::string dir = ::testing::TempDir() + "lostplot_change_indication";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string source = LOSTPLOT_SOURCE_DIR;
  // GIVEN the smoke campaign at its fixed seeds
  Result r =
      RunIn(dir, "campaign --config '" + source +
                     "/configs/campaigns/smoke.yaml' --jobs 2 -o campaign");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string index;
  ASSERT_TRUE(lostplot::ReadFile(dir + "/campaign/index.csv", &index).ok());
  std::istringstream lines(index);
  std::string line, healthy, faulty;
  std::getline(lines, line);
  const std::vector<std::string> header = Split(line);
  ASSERT_GE(header.size(), 14u);
  ASSERT_EQ(header[13], "digest");
  std::string actual =
      "# lostplot change indication: smoke campaign -> calibrate -> evaluate.\n"
      "# Regenerate with LOSTPLOT_UPDATE_EXPECTED=1 "
      "(tests/sim/regression_test.cc)\n"
      "# and review the diff.\n";
  while (std::getline(lines, line)) {
    const std::vector<std::string> f = Split(line);
    ASSERT_GE(f.size(), 14u);
    (f[5] == "1" ? healthy : faulty) += " campaign/" + f[4];
    actual += "stream " + f[4] + " " + f[13] + "\n";
  }
  // WHEN calibrated on the healthy runs and evaluated on the faulty ones
  r = RunIn(dir, "calibrate" + healthy + " -o config.yaml");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunIn(dir,
            "evaluate --config config.yaml" + faulty + " --json metrics.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string json;
  ASSERT_TRUE(lostplot::ReadFile(dir + "/metrics.json", &json).ok());
  for (const char* key :
       {"windows", "positives", "true_positives", "false_positives",
        "precision", "recall", "f1", "false_positive_rate", "pr_auc"}) {
    actual += std::string("evaluate ") + key + " " +
              Rounded(JsonNumber(json, key)) + "\n";
  }
  const std::size_t best = json.find("\"best_f1\"");
  for (const char* key : {"threshold", "precision", "recall", "f1"}) {
    actual += std::string("evaluate best_f1.") + key + " " +
              Rounded(JsonNumber(json, key, best)) + "\n";
  }
  const std::size_t events = json.find("\"events\"");
  for (const char* key : {"count", "detected", "median_latency_s"}) {
    actual += std::string("evaluate events.") + key + " " +
              Rounded(JsonNumber(json, key, events)) + "\n";
  }
  // AND scripts/selfcal-table (the README's label-free table) on the same
  // campaign prints the same label-free operating point, beside a best
  // fixed cut-off at least as good (its sweep holds the label-free cut-off)
  {
    const lostplot::testing::CommandResult table = lostplot::testing::RunCommand(
        "LOSTPLOT='" + std::string(LOSTPLOT_EXE) + "' '" + source + "/scripts/selfcal-table' -f '" +
        dir + "/campaign' 2>&1");
    ASSERT_EQ(table.exit_code, 0) << table.out;
    const std::size_t row = table.out.find("| campaign, 100 Hz (2 healthy, 8 faulty) | ");
    ASSERT_NE(row, std::string::npos) << table.out;
    std::vector<std::string> cells;
    std::stringstream in(table.out.substr(row + 2, table.out.find('\n', row) - row - 2));
    for (std::string cell; std::getline(in, cell, '|');) cells.push_back(cell);
    ASSERT_GE(cells.size(), 7u) << table.out;
    std::string config;
    ASSERT_TRUE(lostplot::ReadFile(dir + "/config.yaml", &config).ok());
    const std::size_t cut = config.find("cutoff_hz: ");
    ASSERT_NE(cut, std::string::npos);
    const double cutoff_hz = std::strtod(config.c_str() + cut + 11, nullptr);
    double label_free_hz = 0.0, label_free_auc = 0.0, best_hz = 0.0, best_auc = 0.0;
    ASSERT_EQ(std::sscanf(cells[1].c_str(), " %lf Hz, %lf", &label_free_hz, &label_free_auc), 2)
        << cells[1];
    ASSERT_EQ(std::sscanf(cells[2].c_str(), " %lf Hz, %lf", &best_hz, &best_auc), 2) << cells[2];
    EXPECT_EQ(label_free_hz, cutoff_hz);
    EXPECT_NEAR(label_free_auc, JsonNumber(json, "pr_auc"), 5e-4);
    EXPECT_NEAR(std::strtod(cells[4].c_str(), nullptr), JsonNumber(json, "precision"), 5e-4);
    EXPECT_NEAR(std::strtod(cells[5].c_str(), nullptr), JsonNumber(json, "recall"), 5e-4);
    EXPECT_GE(best_auc, label_free_auc);
    EXPECT_LE(std::strtod(cells[3].c_str(), nullptr), 1.0);
    EXPECT_NE(cells[6].find("% ("), std::string::npos) << cells[6];  // The held-out check.
    // AND its -f table splits exactly evaluate's false flags into the
    // classes, beside evaluate's true flags and precision.
    const std::size_t flags = table.out.find("| campaign, 100 Hz (2 healthy, 8 faulty) | ", row + 1);
    ASSERT_NE(flags, std::string::npos) << table.out;
    std::vector<std::string> f;
    std::stringstream classes(table.out.substr(flags + 2, table.out.find('\n', flags) - flags - 2));
    for (std::string cell; std::getline(classes, cell, '|');) f.push_back(cell);
    ASSERT_GE(f.size(), 11u) << table.out;
    EXPECT_EQ(std::strtod(f[1].c_str(), nullptr), JsonNumber(json, "true_positives"));
    const double false_flags = std::strtod(f[2].c_str(), nullptr);
    EXPECT_EQ(false_flags, JsonNumber(json, "false_positives"));
    double sum = 0.0;
    for (int c = 3; c <= 6; ++c) sum += std::strtod(f[c].c_str(), nullptr);
    EXPECT_EQ(sum, false_flags) << table.out;
    EXPECT_LE(std::strtod(f[7].c_str(), nullptr), false_flags);
    EXPECT_NEAR(std::strtod(f[8].c_str(), nullptr), JsonNumber(json, "precision"), 5e-4);
    EXPECT_GE(std::strtod(f[10].c_str(), nullptr), std::strtod(f[8].c_str(), nullptr));
  }
  // THEN everything matches the checked-in expectation
  const std::string expected_path =
      source + "/tests/sim/expected/smoke_change_indication.txt";
  const char* update = std::getenv("LOSTPLOT_UPDATE_EXPECTED");
  if (update != nullptr && std::string(update) == "1") {
    ASSERT_TRUE(lostplot::WriteFileAtomically(expected_path, actual).ok());
    GTEST_SKIP() << "rewrote " << expected_path
                 << "; review and commit its diff";
  }
  std::string expected;
  ASSERT_TRUE(lostplot::ReadFile(expected_path, &expected).ok())
      << "missing " << expected_path
      << "; create it with LOSTPLOT_UPDATE_EXPECTED=1";
  if (expected != actual) {
    // Name the lines that changed.
    std::istringstream e(expected), a(actual);
    std::string el, al, diff;
    while (true) {
      const bool more_e = static_cast<bool>(std::getline(e, el));
      const bool more_a = static_cast<bool>(std::getline(a, al));
      if (!more_e && !more_a) break;
      if (!more_e) el = "<none>";
      if (!more_a) al = "<none>";
      if (el != al) diff += "  expected: " + el + "\n  actual:   " + al + "\n";
    }
    ADD_FAILURE()
        << "the smoke campaign, calibration or evaluation changed:\n"
        << diff
        << "If the change is intended, run with LOSTPLOT_UPDATE_EXPECTED=1 and "
           "commit the reviewed diff of "
        << expected_path;
  }
}

}  // namespace
