// A small streaming JSON writer for the machine-readable outputs of the
// calibration, detection and evaluation commands, the inspect report, the
// campaign summary and the service's JSON lines. Numbers are written in
// shortest round-trip form; non-finite numbers are written as null.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace lostplot {

class JsonWriter {
 public:
  // How a document is laid out.
  enum class Layout {
    // No blanks: {"a":1,"b":[2,3]} (files, JSON lines).
    kCompact,
    // One line, a blank after each comma and colon: {"a": 1, "b": [2, 3]}.
    kSpaced,
    // One member or element per line, indented by two spaces per level, a
    // blank after each colon (as Python's json.dumps(..., indent=2)); empty
    // containers stay {} and [].
    kIndented,
  };
  // How control characters (below 0x20) in strings are escaped. Quotes and
  // backslashes are always escaped with a backslash.
  enum class ControlEscapes {
    // \n, \t and \r as such, every other one as \u00XX.
    kShort,
    // Every one as \u00XX.
    kUnicode,
  };

  // A compact writer with short escapes.
  JsonWriter() = default;
  explicit JsonWriter(Layout layout,
                      ControlEscapes escapes = ControlEscapes::kShort)
      : layout_(layout), escapes_(escapes) {}

  // Containers. Keys are given with Key() before a value inside objects.
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(std::string_view key);
  // Values.
  JsonWriter& Number(double value);
  JsonWriter& Int(long long value);
  JsonWriter& Bool(bool value);
  JsonWriter& String(std::string_view value);
  JsonWriter& Null();

  // The document so far, with a final newline.
  std::string str() const { return out_ + "\n"; }
  // The document so far, without the final newline; valid until the next
  // call that writes.
  std::string_view text() const { return out_; }

  // Reserves room for `bytes` of text and `depth` nested containers, so
  // that documents within both (after Clear()) allocate nothing.
  void Reserve(std::size_t bytes, std::size_t depth);
  // Empties the document (for the next of several, one per line), keeping
  // the memory.
  void Clear();

 private:
  void Separate();
  void NewLine(std::size_t depth);
  void Close(char bracket);
  void AppendString(std::string_view value);
  Layout layout_ = Layout::kCompact;
  ControlEscapes escapes_ = ControlEscapes::kShort;
  std::string out_;
  // Per open container: whether it already holds an element.
  std::vector<bool> has_element_;
  bool after_key_ = false;
};

}  // namespace lostplot
