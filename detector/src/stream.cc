#include "lostplot/detector/stream.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <mutex>
#include <system_error>
#include <thread>

#ifdef LOSTPLOT_HAVE_FAST_FLOAT
#include <fast_float/fast_float.h>
#endif

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"

namespace lostplot {
namespace {

std::string_view Trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) {
    text.remove_prefix(1);
  }
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' ||
                           text.back() == '\r')) {
    text.remove_suffix(1);
  }
  return text;
}

// Splits `line` at commas into `fields` (views into `line`), trimmed.
void SplitFields(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields->push_back(Trim(line.substr(start)));
      return;
    }
    fields->push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

std::string Where(const std::string& source, std::size_t line_number) {
  return source + ":" + std::to_string(line_number) + ": ";
}

// Shows a field in a message, shortened if it is long.
std::string Shown(std::string_view value) {
  if (value.size() > 40) return "'" + std::string(value.substr(0, 40)) + "...'";
  return "'" + std::string(value) + "'";
}

}  // namespace

const std::vector<double>* VelocityStream::FindExtra(
    std::string_view name) const {
  for (std::size_t i = 0; i < extra_names.size(); ++i) {
    if (extra_names[i] == name) return &extra_columns[i];
  }
  return nullptr;
}

void VelocityStream::Append(double t, double vx, double vy, double vz) {
  t_s.push_back(t);
  vx_mps.push_back(vx);
  vy_mps.push_back(vy);
  vz_mps.push_back(vz);
}

StreamCsvParser::StreamCsvParser(std::string source_name, InputLimits limits)
    : source_name_(std::move(source_name)), limits_(limits) {
  fields_.reserve(32);
}

Status StreamCsvParser::ParseHeader(std::string_view line,
                                    std::size_t line_number) {
  std::vector<std::string_view> fields;
  SplitFields(line, &fields);
  const std::string where = Where(source_name_, line_number);
  std::vector<std::string> names;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const std::string name(fields[i]);
    if (name.empty()) {
      return Status::Input(where + "header column " + std::to_string(i + 1) +
                           " has no name");
    }
    if (std::find(names.begin(), names.end(), name) != names.end()) {
      return Status::Input(where + "header names column '" + name + "' twice");
    }
    names.push_back(name);
  }
  auto find = [&](const char* name) {
    auto it = std::find(names.begin(), names.end(), name);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
  };
  const int col_t = find("t");
  const int col_v[3] = {find("vx"), find("vy"), find("vz")};
  const char* required[4] = {"t", "vx", "vy", "vz"};
  const int required_cols[4] = {col_t, col_v[0], col_v[1], col_v[2]};
  for (int i = 0; i < 4; ++i) {
    if (required_cols[i] < 0) {
      const bool bom = line.rfind("\xEF\xBB\xBF", 0) == 0;
      return Status::Input(where + "missing column '" + required[i] +
                           "' (header: " + std::string(Trim(line)) +
                           "); a stream needs t,vx,vy,vz" +
                           (bom ? "; the line starts with a UTF-8 byte-order "
                                  "mark (EF BB BF), which is part of the first "
                                  "column's name: save the file without it"
                                : ""));
    }
  }
  const int col_true[3] = {find("vx_true"), find("vy_true"), find("vz_true")};
  const int true_count = (col_true[0] >= 0) + (col_true[1] >= 0) +
                         (col_true[2] >= 0);
  if (true_count != 0 && true_count != 3) {
    return Status::Input(where +
                         "truth columns must come as all of "
                         "vx_true,vy_true,vz_true or none");
  }
  const int col_label = find("label");
  const int col_fault = find("fault");
  // Commit the header.
  names_ = std::move(names);
  field_count_ = static_cast<int>(names_.size());
  col_t_ = col_t;
  for (int a = 0; a < 3; ++a) {
    col_v_[a] = col_v[a];
    col_true_[a] = col_true[a];
  }
  col_label_ = col_label;
  col_fault_ = col_fault;
  extra_of_column_.assign(names_.size(), -1);
  extra_names_.clear();
  for (int i = 0; i < field_count_; ++i) {
    const bool known = i == col_t_ || i == col_v_[0] || i == col_v_[1] ||
                       i == col_v_[2] || i == col_label_ || i == col_fault_ ||
                       i == col_true_[0] || i == col_true_[1] ||
                       i == col_true_[2];
    if (!known) {
      extra_of_column_[i] = static_cast<int>(extra_names_.size());
      extra_names_.push_back(names_[i]);
    }
  }
  extras_.assign(extra_names_.size(), 0.0);
  column_kind_.assign(names_.size(), Column::kExtra);
  column_kind_[col_t_] = Column::kT;
  const Column v_kinds[3] = {Column::kVx, Column::kVy, Column::kVz};
  const Column true_kinds[3] = {Column::kTrueX, Column::kTrueY,
                                Column::kTrueZ};
  for (int a = 0; a < 3; ++a) {
    column_kind_[col_v_[a]] = v_kinds[a];
    if (col_true_[a] >= 0) column_kind_[col_true_[a]] = true_kinds[a];
  }
  if (col_label_ >= 0) column_kind_[col_label_] = Column::kLabel;
  if (col_fault_ >= 0) column_kind_[col_fault_] = Column::kFault;
  // Only t, vx, vy, vz (in any order): the plain path (ParsePlainRow).
  plain_ = field_count_ == 4;
  for (int i = 0; i < field_count_ && plain_; ++i) {
    const int kind = static_cast<int>(column_kind_[i]);
    plain_ = kind <= static_cast<int>(Column::kVz);
    if (plain_) plain_slot_[i] = kind;  // 0 t, 1..3 vx..vz
  }
  has_header_ = true;
  return Status::Ok();
}

Status StreamCsvParser::ParseLine(std::string_view line,
                                  std::size_t line_number, LineKind* kind,
                                  StreamRow* row) {
  const std::string_view trimmed = Trim(line);
  if (trimmed.empty()) {
    *kind = LineKind::kSkip;
    return Status::Ok();
  }
  if (trimmed.front() == '#') {
    if (!has_header_) comments_.emplace_back(Trim(trimmed.substr(1)));
    *kind = LineKind::kSkip;
    return Status::Ok();
  }
  if (!has_header_) {
    *kind = LineKind::kHeader;
    return ParseHeader(trimmed, line_number);
  }
  SplitFields(trimmed, &fields_);
  if (static_cast<int>(fields_.size()) != field_count_) {
    return Status::Input(Where(source_name_, line_number) + "expected " +
                         std::to_string(field_count_) + " fields, found " +
                         std::to_string(fields_.size()));
  }
  // Numeric fields that must be present, finite and within `limit`
  // (`non_finite`: NaN and +-inf, beyond a double's range too, are values).
  auto number = [&](int col, double limit, const char* unit, double* value,
                    bool non_finite = false) -> Status {
    const std::string_view field = fields_[col];
    if (non_finite && IsOutOfDoubleRange(field)) {
      // Overflow is +-inf; underflow (1e-400) stays an error.
      *value = std::strtod(std::string(field).c_str(), nullptr);
      if (std::isinf(*value)) return Status::Ok();
    }
    if (!ParseNumber(field, value)) {
      return Status::Input(
          Where(source_name_, line_number) + "column '" + names_[col] +
          "' (field " + std::to_string(col + 1) + "): " +
          (field.empty()               ? std::string("empty value")
           : IsOutOfDoubleRange(field) ? "value " + Shown(field) +
                                             " is beyond the range of a double"
                                       : "non-numeric value " + Shown(field)));
    }
    if (non_finite && !std::isfinite(*value)) return Status::Ok();
    if (!std::isfinite(*value)) {
      return Status::Input(Where(source_name_, line_number) + "column '" +
                           names_[col] + "' (field " +
                           std::to_string(col + 1) + "): non-finite value " +
                           Shown(field));
    }
    if (!(std::fabs(*value) <= limit)) {
      return Status::Input(Where(source_name_, line_number) + "column '" +
                           names_[col] + "' (field " +
                           std::to_string(col + 1) + "): value " +
                           ShortNumber(*value) + " " + unit +
                           " is outside the physical range [-" +
                           ShortNumber(limit) + ", " + ShortNumber(limit) +
                           "] " + unit);
    }
    return Status::Ok();
  };
  StreamRow parsed;
  Status status = number(col_t_, limits_.max_time_s, "s", &parsed.t_s);
  for (int a = 0; a < 3 && status.ok(); ++a) {
    status = number(col_v_[a], limits_.max_speed_mps, "m/s", &parsed.v_mps[a],
                    limits_.non_finite_velocity);
  }
  for (int a = 0; a < 3 && status.ok() && col_true_[0] >= 0; ++a) {
    status = number(col_true_[a], limits_.max_speed_mps, "m/s",
                    &parsed.v_true_mps[a]);
  }
  if (!status.ok()) return status;
  if (col_label_ >= 0) {
    const std::string_view field = fields_[col_label_];
    double value = -1.0;
    if (!field.empty() && (!ParseNumber(field, &value) ||
                           !(value == 0.0 || value == 1.0 || value == -1.0))) {
      return Status::Input(Where(source_name_, line_number) +
                           "column 'label' (field " +
                           std::to_string(col_label_ + 1) + "): value " +
                           Shown(field) +
                           " is not 0 (healthy), 1 (faulty), -1 or empty "
                           "(unknown)");
    }
    parsed.label = static_cast<int8_t>(value);
  }
  if (has_last_t_ && !(parsed.t_s > last_t_s_)) {
    return Status::Input(Where(source_name_, line_number) + "column 't' (field " +
                         std::to_string(col_t_ + 1) + "): time " +
                         FormatNumber(parsed.t_s) +
                         " is not after the previous sample's " +
                         FormatNumber(last_t_s_) +
                         " (times must increase strictly)");
  }
  if (col_fault_ >= 0) parsed.fault = fields_[col_fault_];
  for (int i = 0; i < field_count_; ++i) {
    const int extra = extra_of_column_[i];
    if (extra < 0) continue;
    double value;
    extras_[extra] = ParseNumber(fields_[i], &value)
                         ? value
                         : std::numeric_limits<double>::quiet_NaN();
  }
  parsed.extras = &extras_;
  has_last_t_ = true;
  last_t_s_ = parsed.t_s;
  *row = parsed;
  *kind = LineKind::kRow;
  return Status::Ok();
}

namespace {

// std::from_chars, or fast_float's (the same correctly rounded value and
// the same grammar for what the fast path accepts: no '+', no blanks).
inline std::from_chars_result FastFromChars(const char* begin, const char* end,
                                            double* value) {
#ifdef LOSTPLOT_HAVE_FAST_FLOAT
  const fast_float::from_chars_result r =
      fast_float::from_chars(begin, end, *value);
  // fast_float rounds overflow to infinity and underflow to zero where
  // std::from_chars reports them out of range: those (and zeros) are read
  // again by std::from_chars, so that both paths agree on every field.
  if (r.ec == std::errc() &&
      !(std::fabs(*value) >= std::numeric_limits<double>::min() &&
        std::isfinite(*value))) {
    return std::from_chars(begin, end, *value);
  }
  return {r.ptr, r.ec};
#else
  return std::from_chars(begin, end, *value);
#endif
}

// A whole field as a finite number, exactly as ParseNumber reads it (no
// blanks, no '+'; those lines take the slow path).
inline bool FastFinite(const char* begin, const char* end, double* value) {
  const auto result = FastFromChars(begin, end, value);
  return result.ec == std::errc() && result.ptr == end && begin != end &&
         std::isfinite(*value);
}

// What Trim removes at the front and at the back of a field.
inline bool IsBlankFront(char c) { return c == ' ' || c == '\t'; }
inline bool IsBlankBack(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

}  // namespace

bool StreamCsvParser::ParseRowFast(std::string_view line, StreamRow* row) {
  if (!has_header_) return false;
  const char* p = line.data();
  const char* end = p + line.size();
  if (p != end && end[-1] == '\r') --end;
  StreamRow parsed;
  int col = 0;
  while (true) {
    const char* field_end = p;
    while (field_end != end && *field_end != ',') ++field_end;
    if (col >= field_count_) return false;
    switch (column_kind_[col]) {
      case Column::kT:
        if (!FastFinite(p, field_end, &parsed.t_s)) return false;
        break;
      case Column::kVx:
      case Column::kVy:
      case Column::kVz:
        if (!FastFinite(p, field_end,
                        &parsed.v_mps[static_cast<int>(column_kind_[col]) -
                                      static_cast<int>(Column::kVx)])) {
          return false;
        }
        break;
      case Column::kTrueX:
      case Column::kTrueY:
      case Column::kTrueZ:
        if (!FastFinite(p, field_end,
                        &parsed.v_true_mps[static_cast<int>(column_kind_[col]) -
                                           static_cast<int>(Column::kTrueX)])) {
          return false;
        }
        break;
      case Column::kLabel: {
        if (p == field_end) break;  // unknown
        double value;
        if (!FastFinite(p, field_end, &value) ||
            !(value == 0.0 || value == 1.0 || value == -1.0)) {
          return false;
        }
        parsed.label = static_cast<int8_t>(value);
        break;
      }
      case Column::kFault:
        if (p != field_end && (IsBlankFront(*p) || IsBlankBack(field_end[-1]))) {
          return false;
        }
        parsed.fault = std::string_view(p, field_end - p);
        break;
      case Column::kExtra: {
        // Empty is NaN; anything but a plain number (text, blanks, '+')
        // takes the slow path, which decides.
        double value = std::numeric_limits<double>::quiet_NaN();
        if (p != field_end) {
          const auto result = FastFromChars(p, field_end, &value);
          if (result.ec != std::errc() || result.ptr != field_end) {
            return false;
          }
        }
        extras_[extra_of_column_[col]] = value;
        break;
      }
    }
    ++col;
    if (field_end == end) break;
    p = field_end + 1;
  }
  if (col != field_count_) return false;
  if (has_last_t_ && !(parsed.t_s > last_t_s_)) return false;
  // Outside the physical range: the slow path names the value.
  if (!(std::fabs(parsed.t_s) <= limits_.max_time_s)) return false;
  for (int a = 0; a < 3; ++a) {
    if (!(std::fabs(parsed.v_mps[a]) <= limits_.max_speed_mps)) return false;
    if (col_true_[0] >= 0 &&
        !(std::fabs(parsed.v_true_mps[a]) <= limits_.max_speed_mps)) {
      return false;
    }
  }
  parsed.extras = &extras_;
  has_last_t_ = true;
  last_t_s_ = parsed.t_s;
  *row = parsed;
  return true;
}

const char* StreamCsvParser::ParsePlainRow(const char* p, const char* end,
                                           double* values) {
  // Each field is parsed where it starts and must end at the separator:
  // the same fields, and the same values, as ParseRowFast's split then
  // parse (a number never contains ',', '\r' or '\n').
  double parsed[4];
  for (int i = 0; i < 4; ++i) {
    double value;
    const auto result = FastFromChars(p, end, &value);
    if (result.ec != std::errc() || result.ptr == p || !std::isfinite(value)) {
      return nullptr;
    }
    p = result.ptr;
    if (i < 3) {
      if (p == end || *p != ',') return nullptr;
    } else {
      if (p != end && *p == '\r') ++p;
      if (p == end || *p != '\n') return nullptr;
    }
    ++p;
    parsed[plain_slot_[i]] = value;
  }
  if (has_last_t_ && !(parsed[0] > last_t_s_)) return nullptr;
  if (!(std::fabs(parsed[0]) <= limits_.max_time_s)) return nullptr;
  for (int a = 1; a < 4; ++a) {
    if (!(std::fabs(parsed[a]) <= limits_.max_speed_mps)) return nullptr;
  }
  has_last_t_ = true;
  last_t_s_ = parsed[0];
  for (int i = 0; i < 4; ++i) values[i] = parsed[i];
  return p;
}

namespace {

// Sets up the extra columns of `out` for `parser`'s header.
void PrepareColumns(const StreamCsvParser& parser, VelocityStream* out) {
  if (out->extra_names != parser.extra_names()) {
    out->extra_names = parser.extra_names();
  }
  out->extra_columns.resize(out->extra_names.size());
}

// Reserves room for `rows` samples in every column the header has.
void ReserveRows(const StreamCsvParser& parser, std::size_t rows,
                 VelocityStream* out) {
  for (auto* c : {&out->t_s, &out->vx_mps, &out->vy_mps, &out->vz_mps}) {
    c->reserve(rows);
  }
  if (parser.has_label()) out->label.reserve(rows);
  if (parser.has_truth()) {
    for (auto* c : {&out->vx_true_mps, &out->vy_true_mps, &out->vz_true_mps}) {
      c->reserve(rows);
    }
  }
  if (parser.has_fault()) out->fault.reserve(rows);
  for (auto& c : out->extra_columns) c.reserve(rows);
}

// Empties every column of `out`, keeping its capacity.
void ClearRows(VelocityStream* out) {
  for (auto* c : {&out->t_s, &out->vx_mps, &out->vy_mps, &out->vz_mps,
                  &out->vx_true_mps, &out->vy_true_mps, &out->vz_true_mps}) {
    c->clear();
  }
  out->label.clear();
  out->fault.clear();
  for (auto& c : out->extra_columns) c.clear();
}

void AppendRow(const StreamCsvParser& parser, const StreamRow& row,
               VelocityStream* out) {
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

Status NoHeader(const std::string& source_name) {
  return Status::Input(source_name +
                       ": no header row (expected a line such as "
                       "'t,vx,vy,vz')");
}

Status NoData(const std::string& source_name) {
  return Status::Input(source_name + ": the header is followed by no data");
}

// Rows to reserve after the header: the rest of the input over half the
// header's length plus 8 bytes (a row is rarely shorter).
std::size_t RowGuess(std::size_t rest_bytes, std::size_t header_bytes) {
  return rest_bytes / (header_bytes / 2 + 8) + 16;
}

}  // namespace

Status ParseStreamCsv(std::string_view text, const std::string& source_name,
                      VelocityStream* stream, const InputLimits& limits) {
  StreamCsvParser parser(source_name, limits);
  VelocityStream out;
  out.source = source_name;
  std::size_t line_number = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    if (parser.plain()) {
      // Whole t,vx,vy,vz rows in place (StreamCsvReader::Read does the same).
      double values[4];
      const char* next = parser.ParsePlainRow(text.data() + pos,
                                              text.data() + text.size(), values);
      if (next != nullptr) {
        out.Append(values[0], values[1], values[2], values[3]);
        pos = static_cast<std::size_t>(next - text.data());
        ++line_number;
        continue;
      }
    }
    const char* begin = text.data() + pos;
    const void* newline = std::memchr(begin, '\n', text.size() - pos);
    const std::size_t length =
        newline ? static_cast<const char*>(newline) - begin : text.size() - pos;
    const std::string_view line(begin, length);
    pos += length + 1;
    ++line_number;
    StreamRow row;
    if (parser.ParseRowFast(line, &row)) {
      AppendRow(parser, row, &out);
      continue;
    }
    StreamCsvParser::LineKind kind;
    Status status = parser.ParseLine(line, line_number, &kind, &row);
    if (!status.ok()) return status;
    if (kind == StreamCsvParser::LineKind::kHeader) {
      PrepareColumns(parser, &out);
      ReserveRows(parser, RowGuess(text.size() - std::min(pos, text.size()),
                                   line.size()),
                  &out);
      continue;
    }
    if (kind == StreamCsvParser::LineKind::kRow) AppendRow(parser, row, &out);
  }
  if (!parser.has_header()) return NoHeader(source_name);
  if (out.size() == 0) return NoData(source_name);
  out.comments = parser.comments();
  *stream = std::move(out);
  return Status::Ok();
}

Status ReadStreamCsv(const std::string& path, VelocityStream* stream,
                     const InputLimits& limits) {
  std::unique_ptr<StreamCsvReader> reader;
  Status status =
      StreamCsvReader::Open(path, &reader, StreamCsvReader::kBlockBytes, limits);
  if (!status.ok()) return status;
  // One chunk of the whole file: nothing to overlap with.
  reader->set_read_ahead_rows(0);
  VelocityStream out;
  status = reader->Read(std::numeric_limits<std::size_t>::max(), &out);
  if (!status.ok()) return status;
  *stream = std::move(out);
  return Status::Ok();
}

Status StreamCsvReader::Open(const std::string& path,
                             std::unique_ptr<StreamCsvReader>* reader,
                             std::size_t block_bytes,
                             const InputLimits& limits) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return Status::Input(path + ": cannot open: " + std::strerror(errno));
  }
  struct stat info;
  std::size_t bytes = 0;
  if (::fstat(fd, &info) == 0 && S_ISREG(info.st_mode)) {
    bytes = static_cast<std::size_t>(info.st_size);
#ifdef POSIX_FADV_SEQUENTIAL
    ::posix_fadvise(fd, 0, 0, POSIX_FADV_SEQUENTIAL);
#endif
  }
  reader->reset(
      new StreamCsvReader(path, fd, bytes, std::max<std::size_t>(1, block_bytes),
                          limits));
  return Status::Ok();
}

// The read-ahead: buffer b is the thread's to fill while !full[b], the
// caller's to take rows from while full[b]; the thread fills 0, 1, 0, ...
// and stops after an empty buffer (the end) or an error.
struct StreamCsvReader::Ahead {
  std::mutex mutex;
  std::condition_variable changed;
  VelocityStream buffer[2];
  Status status[2];
  std::exception_ptr thrown[2];
  bool full[2] = {false, false};
  bool stop = false;
  int next = 0;            // The buffer the caller takes rows from.
  std::size_t taken = 0;   // Rows of buffer[next] already handed over.
  std::thread thread;
};

StreamCsvReader::StreamCsvReader(std::string path, int fd,
                                 std::size_t file_bytes,
                                 std::size_t block_bytes,
                                 const InputLimits& limits)
    : path_(std::move(path)),
      fd_(fd),
      file_bytes_(file_bytes),
      parser_(path_, limits),
      buffer_(block_bytes),
      // Not on a pipe: the caller gets rows as they come, not a buffer's.
      ahead_rows_(file_bytes > 0 && std::thread::hardware_concurrency() > 1
                      ? kReadAheadRows
                      : 0) {}

StreamCsvReader::~StreamCsvReader() {
  if (ahead_ != nullptr) {
    {
      std::lock_guard<std::mutex> lock(ahead_->mutex);
      ahead_->stop = true;
    }
    ahead_->changed.notify_all();
    ahead_->thread.join();
  }
  if (fd_ >= 0) ::close(fd_);
}

Status StreamCsvReader::Fill(bool* more) {
  // Keep the unparsed tail (a line cut by the block end) at the front.
  if (begin_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  // A line longer than the buffer: grow it (bounded by the longest line).
  if (end_ == buffer_.size()) buffer_.resize(2 * buffer_.size());
  while (true) {
    const ssize_t got =
        ::read(fd_, buffer_.data() + end_, buffer_.size() - end_);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) {
      return Status::Input(path_ + ": read error after byte " +
                           std::to_string(bytes_read_) + ": " +
                           std::strerror(errno));
    }
    end_ += static_cast<std::size_t>(got);
    bytes_read_ += static_cast<std::size_t>(got);
    *more = got > 0;
    if (got == 0) eof_ = true;
    return Status::Ok();
  }
}

namespace {

// Appends rows [begin, begin + count) of every column `from` has to `to`
// (whose extra columns are already laid out as `from`'s).
void AppendRows(const VelocityStream& from, std::size_t begin,
                std::size_t count, VelocityStream* to) {
  if (count == 0) return;
  auto append = [&](const auto& source, auto* target) {
    if (source.size() < begin + count) return;  // a column the file lacks
    target->insert(target->end(), source.begin() + begin,
                   source.begin() + begin + count);
  };
  append(from.t_s, &to->t_s);
  append(from.vx_mps, &to->vx_mps);
  append(from.vy_mps, &to->vy_mps);
  append(from.vz_mps, &to->vz_mps);
  append(from.label, &to->label);
  append(from.vx_true_mps, &to->vx_true_mps);
  append(from.vy_true_mps, &to->vy_true_mps);
  append(from.vz_true_mps, &to->vz_true_mps);
  append(from.fault, &to->fault);
  for (std::size_t e = 0; e < from.extra_columns.size(); ++e) {
    append(from.extra_columns[e], &to->extra_columns[e]);
  }
}

}  // namespace

Status StreamCsvReader::Read(std::size_t max_rows, VelocityStream* chunk) {
  if (ahead_ == nullptr && (ahead_rows_ == 0 || read_without_ahead_)) {
    read_without_ahead_ = true;
    const Status status = ReadNow(max_rows, chunk);
    delivered_ = rows_;
    return status;
  }
  return ReadAhead(max_rows, chunk);
}

void StreamCsvReader::StartReadAhead() {
  ahead_->thread = std::thread([this] {
    Ahead& a = *ahead_;
    for (int b = 0;; b ^= 1) {
      {
        std::unique_lock<std::mutex> lock(a.mutex);
        a.changed.wait(lock, [&] { return a.stop || !a.full[b]; });
        if (a.stop) return;
      }
      Status status;
      std::exception_ptr thrown;
      try {
        status = ReadNow(ahead_rows_, &a.buffer[b]);
      } catch (...) {
        thrown = std::current_exception();
      }
      const bool last = thrown || !status.ok() || a.buffer[b].size() == 0;
      {
        std::lock_guard<std::mutex> lock(a.mutex);
        a.status[b] = std::move(status);
        a.thrown[b] = thrown;
        a.full[b] = true;
      }
      a.changed.notify_all();
      if (last) return;
    }
  });
}

Status StreamCsvReader::ReadAhead(std::size_t max_rows, VelocityStream* chunk) {
  if (ahead_ == nullptr) {
    ahead_.reset(new Ahead);
    try {
      StartReadAhead();
    } catch (const std::system_error&) {
      // No thread to be had (a process or memory limit): read without.
      ahead_.reset();
      read_without_ahead_ = true;
      return Read(max_rows, chunk);
    }
  }
  Ahead& a = *ahead_;
  chunk->source = path_;
  ClearRows(chunk);
  std::size_t got = 0;
  while (true) {
    const int b = a.next;
    {
      std::unique_lock<std::mutex> lock(a.mutex);
      a.changed.wait(lock, [&] { return a.full[b]; });
    }
    const VelocityStream& from = a.buffer[b];
    // The layout and the comments as the reader without read-ahead gives
    // them (copied only when they change).
    if (chunk->extra_names != from.extra_names) {
      chunk->extra_names = from.extra_names;
    }
    chunk->extra_columns.resize(from.extra_names.size());
    if (chunk->comments.size() != from.comments.size()) {
      chunk->comments = from.comments;
    }
    const std::size_t take = std::min(max_rows - got, from.size() - a.taken);
    AppendRows(from, a.taken, take, chunk);
    a.taken += take;
    got += take;
    // A full chunk ends before the next row, even where that row is an
    // error (the next Read gives it, as without read-ahead).
    if (got == max_rows) break;
    // Buffer b is used up: its error, or the end, or hand it back. The end
    // and errors stay, so that every later Read gives them again.
    if (a.thrown[b]) std::rethrow_exception(a.thrown[b]);
    if (!a.status[b].ok()) return a.status[b];
    if (from.size() == 0) break;
    {
      std::lock_guard<std::mutex> lock(a.mutex);
      a.full[b] = false;
    }
    a.changed.notify_all();
    a.next = b ^ 1;
    a.taken = 0;
  }
  delivered_ += got;
  return Status::Ok();
}

Status StreamCsvReader::ReadNow(std::size_t max_rows, VelocityStream* chunk) {
  chunk->source = path_;
  ClearRows(chunk);
  if (parser_.has_header()) PrepareColumns(parser_, chunk);
  std::size_t got = 0;
  while (!done_ && got < max_rows) {
    const char* data = buffer_.data();
    if (parser_.plain()) {
      // The common file: whole rows of t,vx,vy,vz straight into the chunk,
      // without finding the line first. Anything else (a comment, a row cut
      // by the block's end, an error) goes on below, one line at a time.
      const char* p = data + begin_;
      const char* const end = data + end_;
      double values[4];
      while (got < max_rows) {
        const char* next = parser_.ParsePlainRow(p, end, values);
        if (next == nullptr) break;
        chunk->Append(values[0], values[1], values[2], values[3]);
        p = next;
        ++line_number_;
        ++got;
      }
      begin_ = static_cast<std::size_t>(p - data);
      if (got == max_rows) break;
    }
    const void* newline = std::memchr(data + begin_, '\n', end_ - begin_);
    std::string_view line;
    if (newline != nullptr) {
      const std::size_t at = static_cast<const char*>(newline) - data;
      line = std::string_view(data + begin_, at - begin_);
      begin_ = at + 1;
    } else if (!eof_) {
      bool more;
      Status status = Fill(&more);
      if (!status.ok()) return status;
      continue;
    } else if (begin_ < end_) {
      // The last line has no newline (or the file was cut short).
      line = std::string_view(data + begin_, end_ - begin_);
      begin_ = end_;
    } else {
      done_ = true;
      break;
    }
    ++line_number_;
    StreamRow row;
    if (parser_.ParseRowFast(line, &row)) {
      AppendRow(parser_, row, chunk);
      ++got;
      continue;
    }
    StreamCsvParser::LineKind kind;
    Status status = parser_.ParseLine(line, line_number_, &kind, &row);
    if (!status.ok()) return status;
    if (kind == StreamCsvParser::LineKind::kHeader) {
      PrepareColumns(parser_, chunk);
      const std::size_t rest =
          file_bytes_ > bytes_read_ ? file_bytes_ - bytes_read_ : 0;
      ReserveRows(parser_,
                  std::min(max_rows, RowGuess(rest + (end_ - begin_),
                                              line.size())),
                  chunk);
      continue;
    }
    if (kind == StreamCsvParser::LineKind::kRow) {
      AppendRow(parser_, row, chunk);
      ++got;
    }
  }
  rows_ += got;
  if (done_) {
    if (!parser_.has_header()) return NoHeader(path_);
    if (rows_ == 0) return NoData(path_);
  }
  if (chunk->comments.size() != parser_.comments().size()) {
    chunk->comments = parser_.comments();
  }
  return Status::Ok();
}

std::string FormatStreamCsv(const VelocityStream& stream) {
  std::string out;
  out.reserve(stream.size() * 64 + 256);
  for (const std::string& comment : stream.comments) {
    out += "# ";
    out += comment;
    out += '\n';
  }
  out += "t,vx,vy,vz";
  if (stream.has_truth()) out += ",vx_true,vy_true,vz_true";
  if (stream.has_label()) out += ",label";
  if (stream.has_fault()) out += ",fault";
  for (const std::string& name : stream.extra_names) {
    out += ',';
    out += name;
  }
  out += '\n';
  for (std::size_t i = 0; i < stream.size(); ++i) {
    AppendNumber(stream.t_s[i], &out);
    for (double v : {stream.vx_mps[i], stream.vy_mps[i], stream.vz_mps[i]}) {
      out += ',';
      AppendNumber(v, &out);
    }
    if (stream.has_truth()) {
      for (double v : {stream.vx_true_mps[i], stream.vy_true_mps[i],
                       stream.vz_true_mps[i]}) {
        out += ',';
        AppendNumber(v, &out);
      }
    }
    if (stream.has_label()) {
      out += ',';
      AppendInt(stream.label[i], &out);
    }
    if (stream.has_fault()) {
      out += ',';
      out += stream.fault[i];
    }
    for (const auto& column : stream.extra_columns) {
      out += ',';
      if (!std::isnan(column[i])) AppendNumber(column[i], &out);
    }
    out += '\n';
  }
  return out;
}

Status WriteStreamCsv(const std::string& path, const VelocityStream& stream) {
  return WriteFileAtomically(path, FormatStreamCsv(stream));
}

double MedianSampleRateHz(const std::vector<double>& t_s) {
  if (t_s.size() < 2) return 0.0;
  std::vector<double> dt(t_s.size() - 1);
  for (std::size_t i = 1; i < t_s.size(); ++i) dt[i - 1] = t_s[i] - t_s[i - 1];
  const std::size_t mid = dt.size() / 2;
  std::nth_element(dt.begin(), dt.begin() + mid, dt.end());
  double median = dt[mid];
  if (dt.size() % 2 == 0) {
    median = 0.5 * (median + *std::max_element(dt.begin(), dt.begin() + mid));
  }
  return median > 0.0 ? 1.0 / median : 0.0;
}

double NominalRateHz(double median_rate_hz) noexcept {
  const double nearest = std::round(median_rate_hz);
  if (nearest > 0.0 &&
      std::fabs(median_rate_hz - nearest) <= kNominalRateTolerance * nearest) {
    return nearest;
  }
  return median_rate_hz;
}

double StreamRateHz(const VelocityStream& stream) {
  return NominalRateHz(MedianSampleRateHz(stream.t_s));
}

void IntervalMedian::Add(double t_s) {
  if (has_last_ && !overflowed_) {
    const double interval = t_s - last_t_s_;
    ++intervals_;
    if (cached_count_ != nullptr && interval == cached_interval_) {
      ++*cached_count_;
    } else {
      auto [it, inserted] = counts_.try_emplace(interval, 0);
      if (inserted && counts_.size() > kMaxDistinct) {
        overflowed_ = true;
        counts_.clear();
        cached_count_ = nullptr;
      } else {
        cached_interval_ = interval;
        cached_count_ = &it->second;
        ++*cached_count_;
      }
    }
  }
  has_last_ = true;
  last_t_s_ = t_s;
}

double IntervalMedian::RateHz() const {
  if (overflowed_ || intervals_ == 0) return 0.0;
  std::vector<std::pair<double, std::uint64_t>> sorted(counts_.begin(),
                                                       counts_.end());
  std::sort(sorted.begin(), sorted.end());
  // The k-th smallest interval (0-based).
  auto order = [&](std::uint64_t k) {
    for (const auto& [interval, count] : sorted) {
      if (k < count) return interval;
      k -= count;
    }
    return sorted.back().first;
  };
  // As MedianSampleRateHz: the upper middle, averaged with the lower middle
  // for an even count.
  const std::uint64_t mid = intervals_ / 2;
  double median = order(mid);
  if (intervals_ % 2 == 0) median = 0.5 * (median + order(mid - 1));
  return median > 0.0 ? 1.0 / median : 0.0;
}

std::vector<Dropout> FindDropouts(const std::vector<double>& t_s,
                                  double sample_rate_hz) {
  std::vector<Dropout> dropouts;
  const double max_gap_s = 2.5 / sample_rate_hz;
  for (std::size_t i = 1; i < t_s.size(); ++i) {
    if (t_s[i] - t_s[i - 1] > max_gap_s) {
      dropouts.push_back({i, t_s[i - 1], t_s[i]});
    }
  }
  return dropouts;
}

}  // namespace lostplot
