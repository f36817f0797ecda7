// A small streaming JSON writer for the machine-readable outputs of the
// calibration, detection and evaluation commands. Numbers are written in
// shortest round-trip form; non-finite numbers are written as null.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace lostplot {

class JsonWriter {
 public:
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

 private:
  void Separate();
  void AppendString(std::string_view value);
  std::string out_;
  // Per open container: whether it already holds an element.
  std::vector<bool> has_element_;
  bool after_key_ = false;
};

}  // namespace lostplot
