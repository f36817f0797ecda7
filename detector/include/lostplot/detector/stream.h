// Velocity streams and the velocity-stream CSV interchange format.
//
// The format (DESIGN.md): '#' comment lines may precede a header row; columns
// are found by name in any order: `t` (s, strictly increasing), `vx,vy,vz`
// (m/s, body frame); optional `label` (0 healthy, 1 faulty, empty or -1
// unknown), `vx_true,vy_true,vz_true` (m/s) and `fault` (name of the active
// injected fault, empty if none). Further columns are kept as numbers (NaN
// where a field is empty or not numeric) and otherwise ignored. Fields are
// separated by commas and are not quoted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "lostplot/base/status.h"

namespace lostplot {

// Per-sample label values.
inline constexpr int8_t kLabelHealthy = 0;
inline constexpr int8_t kLabelFaulty = 1;
inline constexpr int8_t kLabelUnknown = -1;

// A whole velocity log held in memory, one vector per column.
struct VelocityStream {
  // Where the stream came from (a file name), for messages and provenance.
  std::string source;
  // Sample times on the log's own clock, seconds, strictly increasing.
  std::vector<double> t_s;
  // Estimated velocity in the body frame, m/s.
  std::vector<double> vx_mps, vy_mps, vz_mps;
  // Per-sample labels; empty when the input has no label column.
  std::vector<int8_t> label;
  // True velocity in the body frame, m/s; empty when absent.
  std::vector<double> vx_true_mps, vy_true_mps, vz_true_mps;
  // Name of the active injected fault per sample ("" if none); empty when the
  // input has no fault column.
  std::vector<std::string> fault;
  // Further numeric columns, by name (for example covariance or NIS).
  std::vector<std::string> extra_names;
  std::vector<std::vector<double>> extra_columns;
  // The '#' comment lines before the header, without the '#'.
  std::vector<std::string> comments;

  std::size_t size() const { return t_s.size(); }
  bool has_label() const { return !label.empty(); }
  bool has_truth() const { return !vx_true_mps.empty(); }
  bool has_fault() const { return !fault.empty(); }
  // Returns the extra column called `name`, or nullptr.
  const std::vector<double>* FindExtra(std::string_view name) const;
  // Appends one sample with no label, truth, fault or extras. Only valid on a
  // stream without those columns.
  void Append(double t_s_value, double vx, double vy, double vz);
};

// The physical range an input sample must lie in for the method to use it
// (issue 20): a diverged estimator writes finite but absurd numbers (1e20
// m/s), which no speed bin, PSD or integer conversion downstream can take.
// Readers refuse a sample outside it with an error naming the file, the line
// (or sample) and the value; live paths give the window an "invalid" status.
struct InputLimits {
  // Largest magnitude of each velocity component (estimate and truth), m/s;
  // > 0. The default is far beyond any robot and far below where squared
  // speeds or speed-bin indices overflow.
  double max_speed_mps = 1e4;
  // Largest magnitude of a sample time, s; > 0. 1e11 s is over 3000 years,
  // so nanosecond stamps written as seconds (1.7e18) are refused.
  double max_time_s = 1e11;
  // Live paths (`detect -`) set it: a velocity field (vx, vy, vz) that
  // reads as NaN or +-inf ("nan", "inf", or beyond a double's range like
  // "1e400") is passed on as that value, for the detector to give an
  // "invalid" decision, instead of being an error. Times and truth columns
  // must still be finite.
  bool non_finite_velocity = false;
};

// One parsed data row of a stream CSV. Views point into the parsed line and
// into the parser and are valid until the next call to ParseLine.
struct StreamRow {
  double t_s = 0.0;
  double v_mps[3] = {0.0, 0.0, 0.0};
  int8_t label = kLabelUnknown;
  double v_true_mps[3] = {0.0, 0.0, 0.0};
  std::string_view fault;
  // Values of the extra columns, in header order (NaN where empty).
  const std::vector<double>* extras = nullptr;
};

// Parses a stream CSV one line at a time, for whole files and for live
// streams alike. Allocates only when the header is parsed.
class StreamCsvParser {
 public:
  enum class LineKind { kSkip, kHeader, kRow };

  // `source_name` prefixes every error message (a file name or "<stdin>").
  // Samples outside `limits` are errors naming the line, column and value.
  explicit StreamCsvParser(std::string source_name,
                           InputLimits limits = InputLimits());

  // Parses one line (without its newline; a trailing '\r' is ignored).
  // `line_number` is 1-based and only used in messages. On success sets
  // `kind`; for kRow fills `row`. On error returns a message naming the
  // source, the line, the column and the value, and changes no state, so a
  // live reader can report the line and go on with the next.
  Status ParseLine(std::string_view line, std::size_t line_number,
                   LineKind* kind, StreamRow* row);

  // The fast path for the common line: a data row with the header's field
  // count, no blanks or '+' around its numbers and valid values. Returns
  // true and fills `row` (as ParseLine would) for such a line; returns
  // false, changing nothing, for any other line (comment, blank, header,
  // padded or malformed), which the caller then gives to ParseLine for the
  // result or the exact error. Allocates nothing.
  bool ParseRowFast(std::string_view line, StreamRow* row);

  // Whether the header is exactly t, vx, vy and vz (in any order), which
  // ParsePlainRow reads.
  bool plain() const { return plain_; }
  // The fastest path, for plain() headers: parses the row starting at `p`
  // (text up to `end`, no line split first) into values[0..4) = t, vx, vy,
  // vz and returns the position after its newline; returns nullptr,
  // changing nothing, for anything ParseRowFast would not take and for a
  // row without its newline before `end`. Allocates nothing.
  const char* ParsePlainRow(const char* p, const char* end, double* values);

  bool has_header() const { return has_header_; }
  bool has_label() const { return col_label_ >= 0; }
  bool has_truth() const { return col_true_[0] >= 0; }
  bool has_fault() const { return col_fault_ >= 0; }
  const std::vector<std::string>& extra_names() const { return extra_names_; }
  const std::vector<std::string>& comments() const { return comments_; }
  const std::string& source_name() const { return source_name_; }
  // Time of the last accepted row (for the strictly-increasing check).
  double last_t_s() const { return last_t_s_; }

 private:
  Status ParseHeader(std::string_view line, std::size_t line_number);

  // What each column of the header is, for ParseRowFast.
  enum class Column : uint8_t {
    kT, kVx, kVy, kVz, kTrueX, kTrueY, kTrueZ, kLabel, kFault, kExtra
  };

  std::string source_name_;
  InputLimits limits_;
  std::vector<Column> column_kind_;
  bool has_header_ = false;
  int field_count_ = 0;
  int col_t_ = -1;
  int col_v_[3] = {-1, -1, -1};
  int col_label_ = -1;
  int col_true_[3] = {-1, -1, -1};
  int col_fault_ = -1;
  std::vector<std::string> names_;
  // Column index -> index into extras (or -1).
  std::vector<int> extra_of_column_;
  std::vector<std::string> extra_names_;
  std::vector<double> extras_;
  std::vector<std::string_view> fields_;
  std::vector<std::string> comments_;
  bool has_last_t_ = false;
  double last_t_s_ = 0.0;
  bool plain_ = false;
  int plain_slot_[4] = {0, 1, 2, 3};  // field -> 0 t, 1..3 vx..vz
};

// Parses a whole stream CSV held in memory; samples outside `limits` are
// errors.
Status ParseStreamCsv(std::string_view text, const std::string& source_name,
                      VelocityStream* stream,
                      const InputLimits& limits = InputLimits());

// Reads a stream CSV file. Errors name the file, line, column and value.
// The file is read in large blocks straight into the columns (its text is
// never held whole); samples outside `limits` are errors.
Status ReadStreamCsv(const std::string& path, VelocityStream* stream,
                     const InputLimits& limits = InputLimits());

// Reads a stream CSV front to back in large blocks (kBlockBytes), a chunk of
// rows at a time, so that a caller can analyse a log of any length in
// bounded memory: the block, the longest line and one chunk. The file is
// read once (a pipe works too). Not thread-safe; one reader per file.
class StreamCsvReader {
 public:
  // Bytes asked of the operating system per read.
  static constexpr std::size_t kBlockBytes = 1 << 20;

  // Opens `path`; fails (naming it) when it cannot be opened.
  // `block_bytes` (>= 1) is the read size; tests make it small to cut lines
  // at every place.
  // Samples outside `limits` are errors naming the line, column and value.
  static Status Open(const std::string& path,
                     std::unique_ptr<StreamCsvReader>* reader,
                     std::size_t block_bytes = kBlockBytes,
                     const InputLimits& limits = InputLimits());
  ~StreamCsvReader();
  StreamCsvReader(const StreamCsvReader&) = delete;
  StreamCsvReader& operator=(const StreamCsvReader&) = delete;

  // Replaces `chunk`'s samples with the next rows, at most `max_rows` of
  // them (max_rows >= 1), keeping the vectors' capacity: after the first
  // chunk it allocates only for fault names longer than a short string.
  // `chunk` gets the source, the column layout, the extra names and the
  // comments of the file. At the end of the data it returns Ok with an empty
  // chunk. Errors are ReadStreamCsv's, naming the file, line, column and
  // value; a file without a header or without data rows is an error at its
  // end.
  //
  // Read-ahead (on by default for a regular file, not empty, where the
  // machine has two or more cores; off on a pipe, whose rows the caller
  // should get as they come): a second thread owned by the reader parses
  // the next kReadAheadRows rows while the caller works on the chunk it
  // has (two buffers, filled in turn). Read then hands the same rows, the
  // same errors at the same row and the same end as the reader without
  // read-ahead, whatever max_rows the caller asks for.
  Status Read(std::size_t max_rows, VelocityStream* chunk);

  // Rows a read-ahead buffer holds: large enough that handing a buffer
  // over costs little beside parsing it, small enough to stay in cache.
  static constexpr std::size_t kReadAheadRows = 16384;
  // Sets the read-ahead buffer's rows (0: no second thread, every row is
  // parsed inside Read). Only before the first Read; tests make it small.
  void set_read_ahead_rows(std::size_t rows) { ahead_rows_ = rows; }
  std::size_t read_ahead_rows() const { return ahead_rows_; }

  // Data rows handed to the caller so far.
  std::size_t rows() const { return delivered_; }
  // Size of the file in bytes when it is a regular file, else 0.
  std::size_t file_bytes() const { return file_bytes_; }

 private:
  StreamCsvReader(std::string path, int fd, std::size_t file_bytes,
                  std::size_t block_bytes, const InputLimits& limits);
  // Reads more bytes after the unparsed tail; false at the end of the file.
  Status Fill(bool* more);
  // Read without read-ahead (on the caller's thread or the read-ahead's).
  Status ReadNow(std::size_t max_rows, VelocityStream* chunk);
  // Read from the read-ahead buffers.
  Status ReadAhead(std::size_t max_rows, VelocityStream* chunk);
  // Starts the read-ahead thread; throws std::system_error without one.
  void StartReadAhead();

  std::string path_;
  int fd_ = -1;
  std::size_t file_bytes_ = 0;
  StreamCsvParser parser_;
  std::vector<char> buffer_;
  std::size_t begin_ = 0, end_ = 0;  // Unparsed bytes [begin_, end_).
  bool eof_ = false;
  bool done_ = false;
  std::size_t line_number_ = 0;
  std::size_t rows_ = 0;
  std::size_t bytes_read_ = 0;
  struct Ahead;  // the read-ahead thread and its two buffers
  std::unique_ptr<Ahead> ahead_;
  std::size_t ahead_rows_ = 0;
  bool read_without_ahead_ = false;  // a Read ran without it: stay so
  std::size_t delivered_ = 0;
};

// Formats `stream` as CSV text with all its columns.
std::string FormatStreamCsv(const VelocityStream& stream);

// Writes `stream` to `path` atomically (a temporary file, then rename).
Status WriteStreamCsv(const std::string& path, const VelocityStream& stream);

// The median sample rate of `t_s` (1 / median interval), Hz; 0 if fewer than
// two samples.
double MedianSampleRateHz(const std::vector<double>& t_s);

// Relative distance from an integer within which a measured rate is taken
// as that integer: 1e-4 (100 ppm, the drift of a crystal clock and the
// jitter of nanosecond stamps; float rounding alone is far smaller).
inline constexpr double kNominalRateTolerance = 1e-4;

// The nominal sample rate of a measured (median) rate, Hz: the nearest
// integer when within kNominalRateTolerance of it, else the rate itself
// (0 stays 0). The one rule by which calibrate, the statistics, psd,
// detect, evaluate and the live rate monitor name a stream's rate.
double NominalRateHz(double median_rate_hz) noexcept;

// The sample rate of a stream: NominalRateHz of its median rate; 0 with
// fewer than two samples.
double StreamRateHz(const VelocityStream& stream);

// The median sample rate of a stream seen one sample at a time, exactly as
// MedianSampleRateHz gives it for all the times at once, in memory bounded
// by the number of distinct intervals (a steady clock has few). Past
// kMaxDistinct distinct intervals it stops counting and says so.
class IntervalMedian {
 public:
  static constexpr std::size_t kMaxDistinct = 1 << 16;

  // Takes the next sample time, s (strictly increasing).
  void Add(double t_s);
  // Whether more than kMaxDistinct distinct intervals were seen (the median
  // is then unknown).
  bool overflowed() const { return overflowed_; }
  // MedianSampleRateHz of every time added; 0 with fewer than two, or after
  // an overflow.
  double RateHz() const;

 private:
  bool has_last_ = false;
  bool overflowed_ = false;
  double last_t_s_ = 0.0;
  std::uint64_t intervals_ = 0;
  double cached_interval_ = 0.0;
  std::uint64_t* cached_count_ = nullptr;
  std::unordered_map<double, std::uint64_t> counts_;
};

// A gap in the samples longer than 2.5 nominal sample periods (METHOD.md):
// it resets the analysis window and is reported, never scored.
struct Dropout {
  std::size_t index;   // Index of the first sample after the gap.
  double start_t_s;    // Time of the last sample before the gap.
  double end_t_s;      // Time of the first sample after the gap.
};

// Returns the gaps of `t_s` longer than 2.5 / sample_rate_hz.
std::vector<Dropout> FindDropouts(const std::vector<double>& t_s,
                                  double sample_rate_hz);

}  // namespace lostplot
