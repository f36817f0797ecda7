#include "lostplot/base/json_writer.h"

#include <cmath>

#include "lostplot/base/number_format.h"

namespace lostplot {

void JsonWriter::NewLine(std::size_t depth) {
  out_ += '\n';
  out_.append(2 * depth, ' ');
}

void JsonWriter::Separate() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (has_element_.empty()) return;
  if (has_element_.back()) {
    out_ += ',';
    if (layout_ == Layout::kSpaced) out_ += ' ';
  }
  has_element_.back() = true;
  if (layout_ == Layout::kIndented) NewLine(has_element_.size());
}

void JsonWriter::Close(char bracket) {
  const bool had_element = has_element_.back();
  has_element_.pop_back();
  if (layout_ == Layout::kIndented && had_element) {
    NewLine(has_element_.size());
  }
  out_ += bracket;
}

JsonWriter& JsonWriter::BeginObject() {
  Separate();
  out_ += '{';
  has_element_.push_back(false);
  return *this;
}

JsonWriter& JsonWriter::EndObject() {
  Close('}');
  return *this;
}

JsonWriter& JsonWriter::BeginArray() {
  Separate();
  out_ += '[';
  has_element_.push_back(false);
  return *this;
}

JsonWriter& JsonWriter::EndArray() {
  Close(']');
  return *this;
}

JsonWriter& JsonWriter::Key(std::string_view key) {
  Separate();
  AppendString(key);
  out_ += layout_ == Layout::kCompact ? ":" : ": ";
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::Number(double value) {
  if (!std::isfinite(value)) return Null();
  Separate();
  AppendNumber(value, &out_);
  return *this;
}

JsonWriter& JsonWriter::Int(long long value) {
  Separate();
  AppendInt(value, &out_);
  return *this;
}

JsonWriter& JsonWriter::Bool(bool value) {
  Separate();
  out_ += value ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::Null() {
  Separate();
  out_ += "null";
  return *this;
}

JsonWriter& JsonWriter::String(std::string_view value) {
  Separate();
  AppendString(value);
  return *this;
}

void JsonWriter::Reserve(std::size_t bytes, std::size_t depth) {
  out_.reserve(bytes);
  has_element_.reserve(depth);
}

void JsonWriter::Clear() {
  out_.clear();
  has_element_.clear();
  after_key_ = false;
}

void JsonWriter::AppendString(std::string_view value) {
  static const char* kHex = "0123456789abcdef";
  const bool short_escapes = escapes_ == ControlEscapes::kShort;
  out_ += '"';
  for (unsigned char ch : value) {
    if (ch == '"' || ch == '\\') {
      out_ += '\\';
      out_ += static_cast<char>(ch);
    } else if (short_escapes && ch == '\n') {
      out_ += "\\n";
    } else if (short_escapes && ch == '\t') {
      out_ += "\\t";
    } else if (short_escapes && ch == '\r') {
      out_ += "\\r";
    } else if (ch < 0x20) {
      out_ += "\\u00";
      out_ += kHex[ch >> 4];
      out_ += kHex[ch & 15];
    } else {
      out_ += static_cast<char>(ch);
    }
  }
  out_ += '"';
}

}  // namespace lostplot
