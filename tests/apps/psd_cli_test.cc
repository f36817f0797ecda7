// End-to-end runs of `lostplot psd` through the executable.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "test_util.h"

namespace lostplot {
namespace {

using testing::RunCommand;
using testing::RunLostplot;
using testing::TestDataPath;

std::string Golden(const std::string& name) {
  return "'" + TestDataPath("golden/" + name) + "'";
}

TEST(PsdCliTest, WholeLogEqualsScipyWelch) {
  const auto result = RunLostplot("psd --nperseg 151 " +
                                  Golden("psd_tones_200_L151_input.csv"));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const testing::CsvTable got = testing::ParseCsvTable(result.out);
  const testing::CsvTable want =
      testing::ReadCsvTable(TestDataPath("golden/psd_tones_200_L151_expected.csv"));
  ASSERT_EQ(got.columns, (std::vector<std::string>{"f_hz", "psd_x", "psd_y",
                                                   "psd_z", "psd_sum"}));
  ASSERT_EQ(got.rows.size(), want.rows.size());
  for (std::size_t k = 0; k < want.rows.size(); ++k) {
    for (int c = 0; c < 4; ++c) {
      EXPECT_LE(std::fabs(got.rows[k][c] - want.rows[k][c]),
                1e-9 * std::fabs(want.rows[k][c]))
          << "row " << k << " column " << c;
    }
    EXPECT_NEAR(got.rows[k][4],
                want.rows[k][1] + want.rows[k][2] + want.rows[k][3],
                1e-9 * got.rows[k][4]);
  }
  // The rate was taken from the input (its median interval), and said so.
  EXPECT_NE(result.err.find("200 Hz"), std::string::npos) << result.err;
}

TEST(PsdCliTest, DefaultSegmentIsHalfTheOneSecondWindow) {
  const auto result =
      RunLostplot("psd -q " + Golden("psd_white_200_L100_input.csv"));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_TRUE(result.err.empty()) << "--quiet printed: " << result.err;
  const testing::CsvTable got = testing::ParseCsvTable(result.out);
  EXPECT_EQ(got.rows.size(), 51u);  // L = 100 at 200 Hz
  EXPECT_DOUBLE_EQ(got.rows[1][0], 2.0);
}

TEST(PsdCliTest, SlidingWritesOneRowPerWindowThatMatchesScipy) {
  testing::TempDir dir;
  const std::string out = dir.File("windows.csv");
  const auto result = RunLostplot(
      "psd --sliding --band 10:40 --tail-hz 4,25 " +
      Golden("psd_white_200_L100_input.csv") + " -o '" + out + "'");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const testing::CsvTable got = testing::ReadCsvTable(out);
  const testing::CsvTable want =
      testing::ReadCsvTable(TestDataPath("golden/psd_white_200_L100_windows.csv"));
  ASSERT_EQ(got.columns,
            (std::vector<std::string>{
                "t_end", "speed_mps", "total_power", "centroid_hz",
                "bandwidth_hz", "entropy_bits", "tail_4hz", "tail_25hz",
                "band_10_40hz_power", "band_10_40hz_centroid_hz",
                "band_10_40hz_bandwidth_hz", "band_10_40hz_entropy_bits"}));
  ASSERT_EQ(got.rows.size(), want.rows.size());
  for (std::size_t w = 0; w < want.rows.size(); ++w) {
    EXPECT_NEAR(got.rows[w][1], want.rows[w][1], 1e-12);
    EXPECT_NEAR(got.rows[w][2], want.rows[w][2], 1e-9 * want.rows[w][2]);
    // Tail power over [25, 100] Hz from the golden PSD (bins 12.5.. -> 13..50).
    double tail = 0.0;
    for (int k = 13; k <= 50; ++k) tail += want.rows[w][3 + k] * 2.0;
    EXPECT_NEAR(got.rows[w][7], tail, 1e-9 * tail);
    EXPECT_GT(got.rows[w][9], 10.0);
    EXPECT_LT(got.rows[w][9], 40.0);
  }
}

TEST(PsdCliTest, ErrorsNameTheFileAndLineAndExitNonZero) {
  testing::TempDir dir;
  const std::string bad = dir.File("bad.csv");
  testing::WriteText(bad, "t,vx,vy,vz\n0,0,0,0\n0.01,0,zz,0\n");
  auto result = RunLostplot("psd '" + bad + "'");
  EXPECT_EQ(result.exit_code, 3);
  EXPECT_NE(result.err.find(bad + ":3:"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("'zz'"), std::string::npos) << result.err;

  result = RunLostplot("psd '" + dir.File("missing.csv") + "'");
  EXPECT_EQ(result.exit_code, 3);
  EXPECT_NE(result.err.find("missing.csv"), std::string::npos);

  result = RunLostplot("psd --nperseg 7 " + Golden("psd_white_200_L100_input.csv"));
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("segment_length"), std::string::npos) << result.err;

  result = RunLostplot("psd --no-such-flag x.csv");
  EXPECT_EQ(result.exit_code, 2);
  result = RunLostplot("psd --sliding --band 9:3 " +
                       Golden("psd_white_200_L100_input.csv"));
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("--band '9:3'"), std::string::npos) << result.err;
}

TEST(PsdCliTest, AFailedRunLeavesTheExistingOutputAlone) {
  testing::TempDir dir;
  const std::string out = dir.File("keep.csv");
  testing::WriteText(out, "precious\n");
  const std::string bad = dir.File("bad.csv");
  testing::WriteText(bad, "t,vx,vy,vz\n0,0,0,0\n0,1,1,1\n");
  const auto result = RunLostplot("psd '" + bad + "' -o '" + out + "'");
  EXPECT_EQ(result.exit_code, 3);
  EXPECT_EQ(testing::ReadText(out), "precious\n");
  // And an unwritable destination is an output error (5).
  const auto unwritable = RunLostplot(
      "psd " + Golden("psd_white_200_L100_input.csv") + " -o '" +
      dir.File("no/such/dir/out.csv") + "'");
  EXPECT_EQ(unwritable.exit_code, 5) << unwritable.err;
}

// GIVEN a stream CSV and a binary log WHEN they come on standard input as
// "-" THEN psd writes what it writes for the file, and an empty standard
// input is an input error naming "-".
TEST(PsdCliTest, DashReadsStandardInputLikeTheFile) {
  const std::string csv = Golden("psd_white_200_L100_input.csv");
  const std::string exe = std::string("'") + LOSTPLOT_EXE + "'";
  const auto file = RunLostplot("psd -q " + csv);
  const auto piped = RunCommand("cat " + csv + " | " + exe + " psd -q -");
  const auto redirected = RunCommand(exe + " psd -q - < " + csv);
  ASSERT_EQ(file.exit_code, 0) << file.err;
  EXPECT_EQ(piped.exit_code, 0) << piped.err;
  EXPECT_EQ(piped.out, file.out);
  EXPECT_EQ(redirected.out, file.out);
  const std::string ulog =
      testing::SharedDataPath("px4_ulog_pyulog/sample_log_small.ulg");
  if (testing::FileExists(ulog)) {
    const auto ulog_file = RunLostplot("psd -q '" + ulog + "'");
    const auto ulog_stdin = RunCommand(exe + " psd -q - < '" + ulog + "'");
    EXPECT_EQ(ulog_stdin.exit_code, 0) << ulog_stdin.err;
    EXPECT_EQ(ulog_stdin.out, ulog_file.out);
  } else {
    std::printf("[  SKIPPED ] shared data absent: %s\n", ulog.c_str());
  }
  const auto empty = RunLostplot("psd -");
  EXPECT_EQ(empty.exit_code, 3) << empty.err;
  EXPECT_NE(empty.err.find("-:"), std::string::npos) << empty.err;
}

TEST(PsdCliTest, HelpDocumentsColumnsAndExitCodes) {
  auto result = RunLostplot("psd --help");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("f_hz,psd_x,psd_y,psd_z,psd_sum"), std::string::npos);
  result = RunLostplot("--help");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("Exit codes"), std::string::npos);
}

}  // namespace
}  // namespace lostplot
