#include "lostplot/detector/stream.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lostplot/base/number_format.h"
#include "test_util.h"

namespace lostplot {
namespace {

Status Parse(const std::string& text, VelocityStream* stream) {
  return ParseStreamCsv(text, "in.csv", stream);
}

TEST(StreamCsvTest, FindsColumnsByNameInAnyOrderAndKeepsExtras) {
  VelocityStream s;
  const Status status = Parse(
      "# made by hand\n# second comment\n"
      "vz,label,t,extra,vy,fault,vx\n"
      "3,0,0.0,7.5,2,,1\n"
      "6,1,0.01,,5,spike,4\n"
      "9,,0.02,x,8,spike,7\n",
      &s);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.vx_mps[1], 4.0);
  EXPECT_EQ(s.vy_mps[2], 8.0);
  EXPECT_EQ(s.vz_mps[0], 3.0);
  EXPECT_EQ(s.t_s[2], 0.02);
  ASSERT_TRUE(s.has_label());
  EXPECT_EQ(s.label[0], kLabelHealthy);
  EXPECT_EQ(s.label[1], kLabelFaulty);
  EXPECT_EQ(s.label[2], kLabelUnknown);
  ASSERT_TRUE(s.has_fault());
  EXPECT_EQ(s.fault[0], "");
  EXPECT_EQ(s.fault[1], "spike");
  EXPECT_FALSE(s.has_truth());
  const std::vector<double>* extra = s.FindExtra("extra");
  ASSERT_NE(extra, nullptr);
  EXPECT_EQ((*extra)[0], 7.5);
  EXPECT_TRUE(std::isnan((*extra)[1]));
  EXPECT_TRUE(std::isnan((*extra)[2]));
  ASSERT_EQ(s.comments.size(), 2u);
  EXPECT_EQ(s.comments[0], "made by hand");
}

TEST(StreamCsvTest, ReadsTruthColumnsAndCrLf) {
  VelocityStream s;
  const Status status = Parse(
      "t,vx,vy,vz,vx_true,vy_true,vz_true\r\n0,1,2,3,1.5,2.5,3.5\r\n", &s);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_TRUE(s.has_truth());
  EXPECT_EQ(s.vz_true_mps[0], 3.5);
}

TEST(StreamCsvTest, WritesWhatItReadsExactly) {
  VelocityStream s;
  s.comments = {"note"};
  s.Append(0.1, 1.0 / 3.0, -2e-300, 1234.56789);
  s.Append(0.2, 0.1 + 0.2, 5e-324, -0.0);
  s.label = {0, 1};
  s.vx_true_mps = {1, 2};
  s.vy_true_mps = {3, 4};
  s.vz_true_mps = {5, 6};
  s.fault = {"", "drift"};
  s.extra_names = {"nis"};
  s.extra_columns = {{1.25, std::nan("")}};
  VelocityStream back;
  ASSERT_TRUE(Parse(FormatStreamCsv(s), &back).ok());
  ASSERT_EQ(back.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back.t_s[i], s.t_s[i]);
    EXPECT_EQ(back.vx_mps[i], s.vx_mps[i]);
    EXPECT_EQ(back.vy_mps[i], s.vy_mps[i]);
    EXPECT_EQ(back.vz_mps[i], s.vz_mps[i]);
    EXPECT_EQ(back.label[i], s.label[i]);
    EXPECT_EQ(back.fault[i], s.fault[i]);
    EXPECT_EQ(back.vz_true_mps[i], s.vz_true_mps[i]);
  }
  EXPECT_EQ(back.extra_columns[0][0], 1.25);
  EXPECT_TRUE(std::isnan(back.extra_columns[0][1]));
}

// Every reader error names the file and the line, and the column and value
// where there is one.
struct BadCase {
  const char* name;
  const char* text;
  std::vector<std::string> expected;  // substrings of the message
};

class StreamCsvErrorTest : public ::testing::TestWithParam<BadCase> {};

TEST_P(StreamCsvErrorTest, NamesFileLineColumnAndValue) {
  VelocityStream s;
  const Status status = Parse(GetParam().text, &s);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), StatusCode::kInputError);
  for (const std::string& part : GetParam().expected) {
    EXPECT_NE(status.message().find(part), std::string::npos)
        << "message '" << status.message() << "' lacks '" << part << "'";
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, StreamCsvErrorTest,
    ::testing::Values(
        BadCase{"missing_column", "# c\nt,vx,vz\n0,1,2\n",
                {"in.csv:2:", "missing column 'vy'"}},
        BadCase{"non_numeric", "t,vx,vy,vz\n0,1,2,3\n0.1,1,abc,3\n",
                {"in.csv:3:", "column 'vy'", "field 3", "'abc'"}},
        BadCase{"empty_value", "t,vx,vy,vz\n0,1,,3\n",
                {"in.csv:2:", "column 'vy'", "empty value"}},
        BadCase{"non_finite", "t,vx,vy,vz\n0,1,2,3\n0.1,nan,2,3\n",
                {"in.csv:3:", "column 'vx'", "non-finite", "'nan'"}},
        BadCase{"infinite", "t,vx,vy,vz\n0,1,2,inf\n",
                {"in.csv:2:", "column 'vz'", "non-finite", "'inf'"}},
        BadCase{"non_increasing", "t,vx,vy,vz\n0,1,2,3\n0.1,1,2,3\n0.1,1,2,3\n",
                {"in.csv:4:", "column 't'", "0.1", "not after"}},
        BadCase{"decreasing", "t,vx,vy,vz\n1,1,2,3\n0.5,1,2,3\n",
                {"in.csv:3:", "0.5", "not after", "1"}},
        BadCase{"field_count", "t,vx,vy,vz\n0,1,2\n",
                {"in.csv:2:", "expected 4 fields, found 3"}},
        BadCase{"bad_label", "t,vx,vy,vz,label\n0,1,2,3,2\n",
                {"in.csv:2:", "column 'label'", "'2'"}},
        BadCase{"duplicate_column", "t,vx,vy,vz,vx\n",
                {"in.csv:1:", "'vx' twice"}},
        BadCase{"partial_truth", "t,vx,vy,vz,vx_true\n0,1,2,3,4\n",
                {"in.csv:1:", "vx_true,vy_true,vz_true"}},
        BadCase{"no_header", "# only a comment\n\n", {"in.csv", "no header"}},
        BadCase{"no_data", "t,vx,vy,vz\n", {"in.csv", "no data"}}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(StreamCsvTest, LineParserReportsAndSkipsABadLineThenGoesOn) {
  StreamCsvParser parser("<stdin>");
  StreamCsvParser::LineKind kind;
  StreamRow row;
  ASSERT_TRUE(parser.ParseLine("t,vx,vy,vz", 1, &kind, &row).ok());
  EXPECT_EQ(kind, StreamCsvParser::LineKind::kHeader);
  ASSERT_TRUE(parser.ParseLine("1,0,0,0", 2, &kind, &row).ok());
  const Status bad = parser.ParseLine("2,x,0,0", 3, &kind, &row);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("<stdin>:3:"), std::string::npos);
  // The bad line changed nothing: time 1.5 is still after 1.
  ASSERT_TRUE(parser.ParseLine("1.5,0,0,0", 4, &kind, &row).ok());
  EXPECT_EQ(kind, StreamCsvParser::LineKind::kRow);
  EXPECT_EQ(row.t_s, 1.5);
}

TEST(StreamCsvTest, ReadFileNamesAMissingFile) {
  VelocityStream s;
  const Status status = ReadStreamCsv("/nonexistent/x.csv", &s);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("/nonexistent/x.csv"), std::string::npos);
}

TEST(StreamTest, MedianRateAndDropouts) {
  std::vector<double> t;
  for (int i = 0; i < 100; ++i) t.push_back(i * 0.01);
  // A gap of 3 periods (> 2.5) after sample 49, one of 2 periods (not a
  // dropout) after sample 79.
  for (int i = 50; i < 100; ++i) t[i] += 0.02;
  for (int i = 80; i < 100; ++i) t[i] += 0.01;
  EXPECT_NEAR(MedianSampleRateHz(t), 100.0, 1e-9);
  const std::vector<Dropout> dropouts = FindDropouts(t, 100.0);
  ASSERT_EQ(dropouts.size(), 1u);
  EXPECT_EQ(dropouts[0].index, 50u);
  EXPECT_NEAR(dropouts[0].end_t_s - dropouts[0].start_t_s, 0.03, 1e-12);
}

TEST(NumberFormatTest, ShortestFormReadsBackExactly) {
  for (double v : {0.1, 1.0 / 3.0, 1e-300, 123456789.125, -2.5e-7, 0.0}) {
    double back;
    ASSERT_TRUE(ParseNumber(FormatNumber(v), &back));
    EXPECT_EQ(back, v);
  }
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  double value;
  EXPECT_TRUE(ParseNumber("+2", &value));
  EXPECT_EQ(value, 2.0);
  EXPECT_FALSE(ParseNumber("2x", &value));
  EXPECT_FALSE(ParseNumber("", &value));
}

}  // namespace
}  // namespace lostplot

namespace lostplot {
namespace {

// Issue 20: samples outside the physical range are errors naming the line,
// the column and the value; the limits are the caller's.
TEST(StreamCsvTest, PhysicalRangeIsCheckedAtTheEdge) {
  VelocityStream s;
  Status st = ParseStreamCsv("t,vx,vy,vz\n0,0,0,0\n0.01,0,-2e4,0\n", "in.csv", &s);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInputError);
  EXPECT_NE(st.message().find("in.csv:3: column 'vy' (field 3): value -20000 m/s"),
            std::string::npos)
      << st.message();
  InputLimits wide;
  wide.max_speed_mps = 1e5;
  EXPECT_TRUE(ParseStreamCsv("t,vx,vy,vz\n0,0,0,0\n0.01,0,-2e4,0\n", "in.csv", &s, wide).ok());
  st = ParseStreamCsv("t,vx,vy,vz,vx_true,vy_true,vz_true\n0,0,0,0,0,0,3e4\n", "in.csv", &s);
  EXPECT_NE(st.message().find("column 'vz_true'"), std::string::npos) << st.message();
  st = ParseStreamCsv("t,vx,vy,vz\n2e11,0,0,0\n", "in.csv", &s);
  EXPECT_NE(st.message().find("column 't' (field 1): value 2e+11 s"), std::string::npos)
      << st.message();
  st = ParseStreamCsv("t,vx,vy,vz\n0,1e999,0,0\n", "in.csv", &s);
  EXPECT_NE(st.message().find("'1e999' is beyond the range of a double"), std::string::npos)
      << st.message();
}

TEST(NumberFormatTest, SaturatingIntAndEscapedBytes) {
  EXPECT_EQ(SaturatingInt(1e20, 0, 99), 99);
  EXPECT_EQ(SaturatingInt(-1e20, 0, 99), 0);
  EXPECT_EQ(SaturatingInt(std::nan(""), -1, 99), -1);
  EXPECT_EQ(SaturatingInt(41.9, 0, 99), 41);
  EXPECT_EQ(ShortNumber(1.7976931348623157e308), "1.79769e+308");
  EXPECT_TRUE(IsOutOfDoubleRange("1e400"));
  EXPECT_TRUE(IsOutOfDoubleRange("-1e400"));
  EXPECT_FALSE(IsOutOfDoubleRange("1e300"));
  EXPECT_FALSE(IsOutOfDoubleRange("abc"));
  // Control bytes and invalid UTF-8 are escaped; valid UTF-8, newlines and
  // tabs are kept; a byte-order mark is shown.
  EXPECT_EQ(EscapeBytes("a\x1b[1mb\x7f"), "a\\x1B[1mb\\x7F");
  EXPECT_EQ(EscapeBytes("caf\xC3\xA9 \xE2\x82\xAC\n\t"), "caf\xC3\xA9 \xE2\x82\xAC\n\t");
  EXPECT_EQ(EscapeBytes("\xFF\xC3"), "\\xFF\\xC3");
  EXPECT_EQ(EscapeBytes("\xEF\xBB\xBFt"), "\\xEF\\xBB\\xBFt");
  EXPECT_EQ(EscapeBytes("\xED\xA0\x80"), "\\xED\\xA0\\x80");  // a surrogate
}

}  // namespace
}  // namespace lostplot
