// The text fuzz targets (fuzz/text_fuzz_bodies.h: stream
// CSV, detector, service and simulation YAML) run for a bounded time in
// every test run: their seeds, then deterministic mutations of them (byte
// flips, cut and repeated lines, hostile tokens such as 1e400, NaN, a
// byte-order mark, control bytes, duplicated keys). scripts/fuzz runs the
// libFuzzer targets of the same bodies under ASan and UBSan for longer.
// Passing means no crash, hang or exception escaped a parser.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "test_util.h"
#include "text_fuzz_bodies.h"

namespace lostplot::test {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> Seeds(const std::vector<std::string>& folders) {
  std::vector<std::string> seeds;
  for (const std::string& folder : folders) {
    const fs::path dir = fs::path(LOSTPLOT_SOURCE_DIR) / folder;
    if (!fs::exists(dir)) continue;
    for (const auto& file : fs::directory_iterator(dir)) {
      if (file.is_regular_file()) seeds.push_back(testing::ReadText(file.path().string()));
    }
  }
  return seeds;
}

// One mutation of `text`, chosen by `rng`.
std::string Mutate(std::string text, std::mt19937_64* rng) {
  static const char* kTokens[] = {
      "1e400", "-1e400", "nan", "inf", "1e20", "-0", "1.7976931348623157e308",
      "\xEF\xBB\xBF", "\x1B[31m", "\xFF\xFE", "\r", ",", ",,", ":", ": ", "- ",
      "{", "}", "[", "]", "&a", "*a", "!!binary", "estimator: x\n", "\n\n",
      "t,vx,vy,vz\n", "99999999999999999999", "0x10", "\t", "#", "'", "\""};
  std::uniform_int_distribution<int> kind(0, 6);
  auto at = [&](std::size_t n) {
    return n == 0 ? std::size_t{0} : std::uniform_int_distribution<std::size_t>(0, n - 1)(*rng);
  };
  switch (kind(*rng)) {
    case 0:  // Flip a byte.
      if (!text.empty()) text[at(text.size())] ^= static_cast<char>(1 + at(255));
      break;
    case 1: {  // Insert a hostile token.
      const char* token = kTokens[at(sizeof(kTokens) / sizeof(kTokens[0]))];
      text.insert(at(text.size() + 1), token);
      break;
    }
    case 2:  // Cut the tail (a truncated file).
      text.resize(at(text.size() + 1));
      break;
    case 3: {  // Repeat a line (duplicate keys, repeated times).
      const std::size_t from = text.rfind('\n', at(text.size() + 1));
      const std::size_t begin = from == std::string::npos ? 0 : from + 1;
      const std::size_t end = text.find('\n', begin);
      const std::string line = text.substr(begin, end == std::string::npos ? end : end - begin + 1);
      text.insert(begin, line);
      break;
    }
    case 4: {  // Delete a range.
      const std::size_t begin = at(text.size() + 1);
      text.erase(begin, at(64));
      break;
    }
    case 5: {  // Replace a number-looking run with a hostile token.
      const std::size_t p = text.find_first_of("0123456789", at(text.size() + 1));
      if (p != std::string::npos) {
        const std::size_t q = text.find_first_not_of("0123456789.e-", p);
        text.replace(p, (q == std::string::npos ? text.size() : q) - p,
                     kTokens[at(7)]);
      }
      break;
    }
    default:  // A raw control byte.
      text.insert(at(text.size() + 1), 1, static_cast<char>(at(32)));
      break;
  }
  return text;
}

// Runs `body` on every seed and then on mutations for about `budget_s` of
// wall time (at most `max_runs`), stacking up to four mutations per run.
int Smoke(const std::vector<std::string>& seeds,
          const std::function<void(std::string_view)>& body, double budget_s,
          int max_runs) {
  for (const std::string& seed : seeds) body(seed);
  std::mt19937_64 rng(20);
  const auto start = std::chrono::steady_clock::now();
  int runs = 0;
  while (runs < max_runs &&
         std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() <
             budget_s) {
    std::string input = seeds[runs % seeds.size()];
    const int mutations = 1 + static_cast<int>(rng() % 4);
    for (int m = 0; m < mutations; ++m) input = Mutate(std::move(input), &rng);
    body(input);
    ++runs;
  }
  return runs;
}

TEST(FuzzSmoke, StreamCsv) {
  const auto seeds = Seeds({"tests/readers/fuzz_corpus/stream_csv"});
  ASSERT_FALSE(seeds.empty());
  const int runs = Smoke(seeds, fuzz::FuzzStreamCsv, 2.0, 20000);
  EXPECT_GT(runs, 100);
}

TEST(FuzzSmoke, DetectorConfig) {
  const auto seeds = Seeds({"configs/detector"});
  ASSERT_FALSE(seeds.empty());
  EXPECT_GT(Smoke(seeds, fuzz::FuzzDetectorConfig, 2.0, 5000), 20);
}

#ifdef LOSTPLOT_FUZZ_HAVE_SERVICE
TEST(FuzzSmoke, ServiceConfig) {
  const auto seeds = Seeds({"configs/service"});
  ASSERT_FALSE(seeds.empty());
  EXPECT_GT(Smoke(seeds, fuzz::FuzzServiceConfig, 1.5, 5000), 20);
}
#endif

#ifdef LOSTPLOT_FUZZ_HAVE_SIM
TEST(FuzzSmoke, ScenarioAndFaultConfigs) {
  const auto seeds = Seeds({"configs/sim", "configs/faults"});
  ASSERT_FALSE(seeds.empty());
  EXPECT_GT(Smoke(seeds, fuzz::FuzzSimConfigs, 1.5, 5000), 20);
}
#endif

}  // namespace
}  // namespace lostplot::test
