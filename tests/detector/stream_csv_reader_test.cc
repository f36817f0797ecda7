// The block reader and the fast row path of the stream CSV: the same
// samples and the same errors as the line-by-line parser, wherever blocks
// and chunks cut the file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>
#include <string>

#include "lostplot/base/number_format.h"
#include "lostplot/detector/stream.h"
#include "test_util.h"

namespace lostplot {
namespace {

// A stream CSV with comments, labels, truth, a fault and extra columns, some
// fields padded, signed with '+' or in CRLF lines (which take the slow path).
std::string MixedCsv(int rows) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::string text = "# a comment\n#another\n\nvz,label,t,nis,vy,fault,vx,vx_true,vy_true,vz_true\n";
  for (int i = 0; i < rows; ++i) {
    const double t = 0.005 * i;
    std::string row;
    for (int c = 0; c < 10; ++c) {
      if (c) row += ',';
      switch (c) {
        case 1: row += i % 7 == 0 ? "" : (i % 5 == 0 ? "1" : "0"); break;
        case 2: AppendNumber(t, &row); break;
        case 3:
          if (i % 11 == 0) row += "x";
          else if (i % 41 == 0) row += "1e-400";
          else if (i % 43 == 0) row += "1e400";
          else if (i % 47 == 0) row += "4.9e-324";
          else if (i % 13 == 0) row += " 2.5";
          else if (i % 17 == 0) row += "";
          else AppendNumber(noise(rng), &row);
          break;
        case 5: row += i % 9 == 0 ? "spikes" : (i % 19 == 0 ? " drift " : ""); break;
        default: {
          const double v = noise(rng);
          if (i % 23 == 0 && c == 0 && v >= 0.0) row += "+";
          AppendNumber(v, &row);
        }
      }
    }
    if (i % 29 == 0) row += "\r";
    if (i % 31 == 0) row = "  " + row + " ";
    text += row + "\n";
    if (i % 37 == 0) text += "# inside\n";
  }
  return text;
}

void ExpectSameStream(const VelocityStream& a, const VelocityStream& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.t_s, b.t_s);
  EXPECT_EQ(a.vx_mps, b.vx_mps);
  EXPECT_EQ(a.vy_mps, b.vy_mps);
  EXPECT_EQ(a.vz_mps, b.vz_mps);
  EXPECT_EQ(a.label, b.label);
  EXPECT_EQ(a.vx_true_mps, b.vx_true_mps);
  EXPECT_EQ(a.vz_true_mps, b.vz_true_mps);
  EXPECT_EQ(a.fault, b.fault);
  EXPECT_EQ(a.extra_names, b.extra_names);
  ASSERT_EQ(a.extra_columns.size(), b.extra_columns.size());
  for (std::size_t e = 0; e < a.extra_columns.size(); ++e) {
    ASSERT_EQ(a.extra_columns[e].size(), b.extra_columns[e].size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      const double x = a.extra_columns[e][i], y = b.extra_columns[e][i];
      EXPECT_TRUE(x == y || (std::isnan(x) && std::isnan(y))) << i;
    }
  }
  EXPECT_EQ(a.comments, b.comments);
}

// The reference: every line through ParseLine alone (no fast path).
Status ParseLineByLine(const std::string& text, const std::string& name,
                       VelocityStream* out) {
  StreamCsvParser parser(name);
  out->source = name;
  std::size_t line_number = 0, pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    const std::string_view line(text.data() + pos, nl - pos);
    pos = nl + 1;
    StreamCsvParser::LineKind kind;
    StreamRow row;
    Status status = parser.ParseLine(line, ++line_number, &kind, &row);
    if (!status.ok()) return status;
    if (kind == StreamCsvParser::LineKind::kHeader) {
      out->extra_names = parser.extra_names();
      out->extra_columns.assign(out->extra_names.size(), {});
    }
    if (kind != StreamCsvParser::LineKind::kRow) continue;
    out->Append(row.t_s, row.v_mps[0], row.v_mps[1], row.v_mps[2]);
    if (parser.has_label()) out->label.push_back(row.label);
    if (parser.has_truth()) {
      out->vx_true_mps.push_back(row.v_true_mps[0]);
      out->vy_true_mps.push_back(row.v_true_mps[1]);
      out->vz_true_mps.push_back(row.v_true_mps[2]);
    }
    if (parser.has_fault()) out->fault.emplace_back(row.fault);
    for (std::size_t e = 0; e < out->extra_columns.size(); ++e) {
      out->extra_columns[e].push_back((*row.extras)[e]);
    }
  }
  if (!parser.has_header()) return Status::Input(name + ": no header row");
  if (out->size() == 0) return Status::Input(name + ": no data");
  out->comments = parser.comments();
  return Status::Ok();
}

std::string WriteText(const testing::TempDir& dir, const std::string& name,
                      const std::string& text) {
  const std::string path = dir.path() + "/" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// Reads `path` in chunks of `chunk_rows` with blocks of `block_bytes` and
// read-ahead buffers of `ahead_rows` (0: none), appending every chunk.
Status ReadChunked(const std::string& path, std::size_t block_bytes,
                   std::size_t chunk_rows, VelocityStream* all,
                   std::size_t ahead_rows = StreamCsvReader::kReadAheadRows) {
  std::unique_ptr<StreamCsvReader> reader;
  Status status = StreamCsvReader::Open(path, &reader, block_bytes);
  if (!status.ok()) return status;
  reader->set_read_ahead_rows(ahead_rows);
  VelocityStream chunk;
  bool first = true;
  while (true) {
    status = reader->Read(chunk_rows, &chunk);
    if (!status.ok()) return status;
    if (chunk.size() == 0) break;
    EXPECT_LE(chunk.size(), chunk_rows);
    if (first) {
      *all = chunk;
      first = false;
      continue;
    }
    auto append = [](auto* to, const auto& from) {
      to->insert(to->end(), from.begin(), from.end());
    };
    append(&all->t_s, chunk.t_s);
    append(&all->vx_mps, chunk.vx_mps);
    append(&all->vy_mps, chunk.vy_mps);
    append(&all->vz_mps, chunk.vz_mps);
    append(&all->label, chunk.label);
    append(&all->vx_true_mps, chunk.vx_true_mps);
    append(&all->vy_true_mps, chunk.vy_true_mps);
    append(&all->vz_true_mps, chunk.vz_true_mps);
    append(&all->fault, chunk.fault);
    for (std::size_t e = 0; e < chunk.extra_columns.size(); ++e) {
      append(&all->extra_columns[e], chunk.extra_columns[e]);
    }
    all->comments = chunk.comments;
  }
  EXPECT_EQ(reader->rows(), all->size());
  return Status::Ok();
}

TEST(StreamCsvReaderTest, FastPathEqualsLineByLineParsing) {
  const std::string text = MixedCsv(3000);
  VelocityStream fast, slow;
  ASSERT_TRUE(ParseStreamCsv(text, "m.csv", &fast).ok());
  ASSERT_TRUE(ParseLineByLine(text, "m.csv", &slow).ok());
  ExpectSameStream(fast, slow);
  EXPECT_EQ(fast.size(), 3000u);
  // The padded and signed fields took the slow path and were still read.
  EXPECT_EQ(fast.extra_columns[0][13], 2.5);
  EXPECT_EQ(fast.fault[19], "drift");
}

TEST(StreamCsvReaderTest, ChunksAndBlocksCutAnywhereGiveTheWholeFile) {
  testing::TempDir dir;
  const std::string text = MixedCsv(400);
  const std::string path = WriteText(dir, "m.csv", text);
  VelocityStream whole;
  ASSERT_TRUE(ParseStreamCsv(text, path, &whole).ok());
  VelocityStream read;
  ASSERT_TRUE(ReadStreamCsv(path, &read).ok());
  ExpectSameStream(read, whole);
  // Every block size up to a few lines cuts every line at every place.
  for (std::size_t block : {1, 2, 3, 5, 8, 13, 21, 34, 55, 89, 144, 233, 4096}) {
    for (std::size_t rows : {1, 7, 64, 1000}) {
      // Read-ahead buffers smaller and larger than a chunk, and none.
      for (std::size_t ahead : {0, 3, 64, 16384}) {
        VelocityStream chunked;
        const Status status = ReadChunked(path, block, rows, &chunked, ahead);
        ASSERT_TRUE(status.ok()) << status.message();
        ExpectSameStream(chunked, whole);
      }
    }
  }
}

// A file of only t, vx, vy, vz (out of order), the plain path's kind,
// with every line that path must leave to the others: comments, blank
// lines, padded and '+' fields, CRLF and doubled '\r', the smallest normal
// numbers, zeros and a last line without its newline.
std::string PlainCsv(int rows) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::string text = "# plain\nvz,t,vx,vy\n";
  for (int i = 0; i < rows; ++i) {
    std::string row;
    for (int c = 0; c < 4; ++c) {
      if (c) row += ',';
      if (c == 1) {
        AppendNumber(0.005 * i + 1.0, &row);
        continue;
      }
      if (c == 0 && i % 11 == 0) row += "2.2250738585072014e-308";
      else if (c == 2 && i % 13 == 0) row += "-1e-300";
      else if (c == 3 && i % 17 == 0) row += "0";
      else if (c == 3 && i % 19 == 0) row += "-0.0";
      else if (c == 0 && i % 23 == 0) row += "+0.5";
      else if (c == 2 && i % 29 == 0) row += " 0.25";
      else if (c == 3 && i % 31 == 0) row += "1.5E+1";
      else AppendNumber(noise(rng), &row);
    }
    if (i % 37 == 0) row += "\r";
    if (i % 41 == 0) row += " ";
    if (i % 47 == 0) row += "\r\r";
    if (i % 43 == 0) text += "\n# inside\n";
    text += row + (i + 1 == rows ? "" : "\n");
  }
  return text;
}

TEST(StreamCsvReaderTest, PlainFilesEqualLineByLineWhereverCut) {
  testing::TempDir dir;
  const std::string text = PlainCsv(500);
  const std::string path = WriteText(dir, "p.csv", text);
  VelocityStream slow;
  const Status parsed = ParseLineByLine(text, path, &slow);
  ASSERT_TRUE(parsed.ok()) << parsed.message();
  ASSERT_EQ(slow.size(), 500u);
  VelocityStream in_memory;
  ASSERT_TRUE(ParseStreamCsv(text, path, &in_memory).ok());
  ExpectSameStream(in_memory, slow);
  for (std::size_t block : {1, 2, 3, 5, 8, 13, 21, 34, 55, 89, 144, 4096, 1 << 20}) {
    for (std::size_t rows : {1, 7, 64, 1000}) {
      for (std::size_t ahead : {0, 3, 64, 16384}) {
        VelocityStream chunked;
        const Status status = ReadChunked(path, block, rows, &chunked, ahead);
        ASSERT_TRUE(status.ok()) << status.message();
        ExpectSameStream(chunked, slow);
      }
    }
  }
  // A time going back, a value beyond the speed limit, one beyond a
  // double's range (over and under), an empty and an extra field give the
  // line-by-line parser's error, at every block size.
  for (const char* bad : {"0.1,1.3,0.1,0.2", "0.1,9,2e4,0.2", "1e-400,9,0.3,0.2",
                          "0.1,9,1e400,0.2", "0.1,9,0.3,", "0.1,9,0.3,0.2,"}) {
    std::string broken = text.substr(0, text.find('\n', text.size() / 2) + 1);
    const std::size_t line = std::count(broken.begin(), broken.end(), '\n') + 1;
    broken += std::string(bad) + "\n0.1,99,0.1,0.1\n";
    const std::string bad_path = WriteText(dir, "b.csv", broken);
    VelocityStream unused;
    const Status expected = ParseLineByLine(broken, bad_path, &unused);
    ASSERT_FALSE(expected.ok()) << bad;
    EXPECT_NE(expected.message().find(bad_path + ":" + std::to_string(line) + ":"),
              std::string::npos)
        << expected.message();
    EXPECT_EQ(ParseStreamCsv(broken, bad_path, &unused).message(),
              expected.message());
    for (std::size_t block : {1, 7, 64, 4096}) {
      for (std::size_t ahead : {0, 1, 50, 64, 16384}) {
        const Status status = ReadChunked(bad_path, block, 50, &unused, ahead);
        EXPECT_EQ(status.message(), expected.message())
            << bad << " block " << block << " ahead " << ahead;
      }
    }
  }
}

TEST(StreamCsvReaderTest, ErrorsAtABlockBoundaryNameTheRightLine) {
  testing::TempDir dir;
  std::string text = "t,vx,vy,vz\n";
  for (int i = 0; i < 60; ++i) {
    text += FormatNumber(0.01 * i) + (i == 41 ? ",0.1,abc,0.3\n" : ",0.1,0.2,0.3\n");
  }
  const std::string path = WriteText(dir, "bad.csv", text);
  VelocityStream whole;
  const Status expected = ParseStreamCsv(text, path, &whole);
  ASSERT_FALSE(expected.ok());
  EXPECT_NE(expected.message().find(path + ":43: column 'vy' (field 3): "
                                           "non-numeric value 'abc'"),
            std::string::npos)
      << expected.message();
  for (std::size_t block = 1; block <= 40; ++block) {
    for (std::size_t ahead : {0, 2, 5, 41, 42, 16384}) {
      VelocityStream chunked;
      const Status status = ReadChunked(path, block, 5, &chunked, ahead);
      EXPECT_EQ(status.code(), StatusCode::kInputError);
      EXPECT_EQ(status.message(), expected.message())
          << "block " << block << " ahead " << ahead;
    }
  }
}

// The read-ahead thread parses a later buffer than the one the caller
// reads: an error there reaches the caller after exactly the rows before
// it, in the chunk where the reader without read-ahead gives it, and the
// chunks before are the same.
TEST(StreamCsvReaderTest, ReadAheadGivesTheSameChunksAndLaterErrors) {
  testing::TempDir dir;
  const int rows = 3 * static_cast<int>(StreamCsvReader::kReadAheadRows) + 11;
  const int bad_row = 2 * static_cast<int>(StreamCsvReader::kReadAheadRows) + 7;
  std::string good = "t,vx,vy,vz\n", bad = good;
  for (int i = 0; i < rows; ++i) {
    const std::string row = FormatNumber(0.005 * i) + ",0.125," +
                            FormatNumber(0.001 * (i % 97)) + ",-0.5\n";
    good += row;
    bad += i == bad_row ? FormatNumber(0.005 * i) + ",0.125,1e5,-0.5\n" : row;
  }
  const std::string good_path = WriteText(dir, "good.csv", good);
  const std::string bad_path = WriteText(dir, "late.csv", bad);
  VelocityStream whole;
  const Status expected = ParseStreamCsv(bad, bad_path, &whole);
  ASSERT_FALSE(expected.ok());
  EXPECT_NE(expected.message().find(bad_path + ":" +
                                    std::to_string(bad_row + 2) +
                                    ": column 'vy' (field 3): value 100000 m/s"),
            std::string::npos)
      << expected.message();
  for (std::size_t chunk_rows : {1000, 16384, 32775, 65536}) {
    for (const std::string& path : {good_path, bad_path}) {
      std::unique_ptr<StreamCsvReader> ahead, plain;
      ASSERT_TRUE(StreamCsvReader::Open(path, &ahead).ok());
      ASSERT_TRUE(StreamCsvReader::Open(path, &plain).ok());
      ahead->set_read_ahead_rows(StreamCsvReader::kReadAheadRows);
      plain->set_read_ahead_rows(0);
      VelocityStream a, p;
      std::size_t delivered = 0;
      while (true) {
        const Status sa = ahead->Read(chunk_rows, &a);
        const Status sp = plain->Read(chunk_rows, &p);
        ASSERT_EQ(sa.ok(), sp.ok()) << path << " after " << delivered;
        if (!sp.ok()) {
          EXPECT_EQ(path, bad_path);
          EXPECT_EQ(sa.message(), expected.message());
          EXPECT_EQ(sp.message(), expected.message());
          // The rows before the error, in the chunk that reached it.
          ASSERT_EQ(a.size(), p.size());
          EXPECT_EQ(delivered + a.size(), static_cast<std::size_t>(bad_row));
          break;
        }
        ExpectSameStream(a, p);
        if (a.size() == 0) break;
        delivered += a.size();
        EXPECT_EQ(ahead->rows(), delivered);
      }
      if (path == good_path) {
        EXPECT_EQ(delivered, static_cast<std::size_t>(rows));
      }
    }
  }
}

// A file cut at every byte of its last rows gives the samples or the error
// that the whole-text parser gives for the same bytes.
// Also for a plain t,vx,vy,vz file (the in-place path), cut anywhere in
// its last rows.
TEST(StreamCsvReaderTest, ATruncatedFileGivesTheSameClearError) {
  testing::TempDir dir;
  for (const bool plain : {false, true}) {
    std::string text = plain ? "t,vx,vy,vz\n" : "t,vx,vy,vz,label\n";
    for (int i = 0; i < 30; ++i) {
      text += FormatNumber(0.01 * i) + ",0.125,-0.25,0.5" +
              (plain ? "" : (i % 2 ? ",1" : ",0")) + "\n";
    }
    int errors = 0;
    for (std::size_t cut = text.size() - 60; cut <= text.size(); ++cut) {
      const std::string part = text.substr(0, cut);
      const std::string path = WriteText(dir, "cut.csv", part);
      VelocityStream whole, chunked;
      const Status expected = ParseStreamCsv(part, path, &whole);
      const Status status = ReadChunked(path, 16, 4, &chunked);
      EXPECT_EQ(status.ok(), expected.ok()) << cut;
      EXPECT_EQ(status.message(), expected.message()) << cut;
      // And the line parser alone agrees (its end-of-file wording differs).
      VelocityStream slow;
      const Status reference = ParseLineByLine(part, path, &slow);
      EXPECT_EQ(reference.ok(), expected.ok()) << cut;
      if (reference.ok() && expected.ok()) ExpectSameStream(slow, whole);
      if (!expected.ok()) {
        ++errors;
        EXPECT_NE(expected.message().find(path + ":"), std::string::npos);
      } else {
        ExpectSameStream(chunked, whole);
      }
    }
    // A cut inside "label" or before it is an error; a plain row cut inside
    // a number is still a row, so only cuts before its last field are.
    EXPECT_GT(errors, plain ? 3 : 10);
  }
}

TEST(StreamCsvReaderTest, EmptyAndHeaderOnlyFilesAreErrorsAtTheEnd) {
  testing::TempDir dir;
  for (const char* text : {"", "# only a comment\n", "t,vx,vy,vz\n"}) {
    const std::string path = WriteText(dir, "e.csv", text);
    VelocityStream s;
    const Status status = ReadStreamCsv(path, &s);
    EXPECT_EQ(status.code(), StatusCode::kInputError) << text;
    EXPECT_EQ(status.message().rfind(path + ": ", 0), 0u) << status.message();
  }
  VelocityStream s;
  const Status missing = ReadStreamCsv(dir.path() + "/none.csv", &s);
  EXPECT_NE(missing.message().find("cannot open"), std::string::npos);
}

// The streamed median rate equals MedianSampleRateHz over all the times, for
// even and odd counts, a steady clock and a jittery one.
TEST(IntervalMedianTest, EqualsTheMedianOfAllIntervals) {
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> jitter(-40, 40);
  for (int n : {2, 3, 10, 11, 1000, 1001, 20000}) {
    for (bool steady : {true, false}) {
      std::vector<double> t;
      double now = 3.0;
      for (int i = 0; i < n; ++i) {
        now = steady ? 3.0 + i / 200.0 : now + (5000 + jitter(rng)) * 1e-6;
        if (i % 97 == 96) now += 0.1;  // a dropout
        t.push_back(now);
      }
      IntervalMedian median;
      for (double x : t) median.Add(x);
      EXPECT_FALSE(median.overflowed());
      EXPECT_EQ(median.RateHz(), MedianSampleRateHz(t)) << n << steady;
    }
  }
  IntervalMedian none;
  none.Add(1.0);
  EXPECT_EQ(none.RateHz(), 0.0);
}

TEST(IntervalMedianTest, TooManyDistinctIntervalsOverflow) {
  IntervalMedian median;
  double t = 0.0;
  for (std::size_t i = 0; i <= IntervalMedian::kMaxDistinct + 1; ++i) {
    t += 1e-3 + 1e-9 * static_cast<double>(i);
    median.Add(t);
  }
  EXPECT_TRUE(median.overflowed());
  EXPECT_EQ(median.RateHz(), 0.0);
}

}  // namespace
}  // namespace lostplot
