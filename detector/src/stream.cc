#include "lostplot/detector/stream.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "lostplot/detector/file_io.h"
#include "lostplot/detector/number_format.h"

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
  // Numeric fields that must be present, finite and within `limit`.
  auto number = [&](int col, double limit, const char* unit,
                    double* value) -> Status {
    const std::string_view field = fields_[col];
    if (!ParseNumber(field, value)) {
      return Status::Input(
          Where(source_name_, line_number) + "column '" + names_[col] +
          "' (field " + std::to_string(col + 1) + "): " +
          (field.empty()               ? std::string("empty value")
           : IsOutOfDoubleRange(field) ? "value " + Shown(field) +
                                             " is beyond the range of a double"
                                       : "non-numeric value " + Shown(field)));
    }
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
    status = number(col_v_[a], limits_.max_speed_mps, "m/s", &parsed.v_mps[a]);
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

Status ParseStreamCsv(std::string_view text, const std::string& source_name,
                      VelocityStream* stream, const InputLimits& limits) {
  StreamCsvParser parser(source_name, limits);
  VelocityStream out;
  out.source = source_name;
  std::size_t line_number = 0;
  std::size_t pos = 0;
  bool columns_ready = false;
  while (pos < text.size()) {
    const char* begin = text.data() + pos;
    const void* newline = std::memchr(begin, '\n', text.size() - pos);
    const std::size_t length =
        newline ? static_cast<const char*>(newline) - begin : text.size() - pos;
    const std::string_view line(begin, length);
    pos += length + 1;
    ++line_number;
    StreamCsvParser::LineKind kind;
    StreamRow row;
    Status status = parser.ParseLine(line, line_number, &kind, &row);
    if (!status.ok()) return status;
    if (kind == StreamCsvParser::LineKind::kHeader && !columns_ready) {
      // Reserve from the size of the rest of the text and the header length.
      // (pos is past the end when the header is the last line without a
      // newline.)
      const std::size_t rest = pos < text.size() ? text.size() - pos : 0;
      const std::size_t guess = rest / (line.size() / 2 + 8) + 16;
      out.t_s.reserve(guess);
      out.vx_mps.reserve(guess);
      out.vy_mps.reserve(guess);
      out.vz_mps.reserve(guess);
      out.extra_names = parser.extra_names();
      out.extra_columns.assign(out.extra_names.size(), {});
      columns_ready = true;
      continue;
    }
    if (kind != StreamCsvParser::LineKind::kRow) continue;
    out.Append(row.t_s, row.v_mps[0], row.v_mps[1], row.v_mps[2]);
    if (parser.has_label()) out.label.push_back(row.label);
    if (parser.has_truth()) {
      out.vx_true_mps.push_back(row.v_true_mps[0]);
      out.vy_true_mps.push_back(row.v_true_mps[1]);
      out.vz_true_mps.push_back(row.v_true_mps[2]);
    }
    if (parser.has_fault()) out.fault.emplace_back(row.fault);
    for (std::size_t e = 0; e < out.extra_columns.size(); ++e) {
      out.extra_columns[e].push_back((*row.extras)[e]);
    }
  }
  if (!parser.has_header()) {
    return Status::Input(source_name +
                         ": no header row (expected a line such as "
                         "'t,vx,vy,vz')");
  }
  if (out.size() == 0) {
    return Status::Input(source_name + ": the header is followed by no data");
  }
  out.comments = parser.comments();
  *stream = std::move(out);
  return Status::Ok();
}

Status ReadStreamCsv(const std::string& path, VelocityStream* stream,
                     const InputLimits& limits) {
  std::string text;
  Status status = ReadFile(path, &text);
  if (!status.ok()) return status;
  return ParseStreamCsv(text, path, stream, limits);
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
