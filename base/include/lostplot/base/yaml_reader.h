// Strict reading of lostplot's YAML configs, shared by the detector config,
// the service config and the simulation's files. Every map's keys are checked
// against the allowed ones, and every error names the file, the line, the key
// path and (as the caller's wording asks) the offending value:
// "<source>: line L: key 'K': <what>".
//
// Used by every config reader of lostplot (detector, service, simulation).
// This header exposes yaml-cpp types, so lostplot_base links yaml-cpp
// publicly. A YamlReader is immutable after construction.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <string>
#include <vector>

#include "lostplot/base/status.h"

namespace lostplot {

// Describes a value for an error message: "'text'" for a scalar, "a map",
// "a list" or "null" otherwise.
std::string DescribeYamlValue(const YAML::Node& node);

// The few points on which lostplot's config readers word their errors
// differently; each reader keeps its own. The defaults are the detector
// config's wording.
struct YamlWording {
  // Put between "<source>: line L: " and yaml-cpp's message on a syntax error.
  std::string syntax_error = "not valid YAML: ";
  // The key named when the top level (key "") is not a map.
  std::string top_level_key;
  // True: an error at key "" says "key '': "; false: it names no key.
  bool name_empty_key = true;
  // The error for a map key that is null, a list or a map. Empty: keys are
  // read as yaml-cpp's as<std::string>() reads them, so a null key reads as
  // "null" and a list or map key throws YAML::BadConversion.
  std::string non_scalar_key = "map keys must be plain names";
  // Describes an offending value, appended as ", got <description>" to type
  // errors; nullptr leaves that part out.
  std::string (*describe)(const YAML::Node& node) = &DescribeYamlValue;
  // True: null where a string is expected reads as ""; false: an error.
  bool null_string_is_empty = false;
};

// Reads values out of a YAML document, one key at a time, and reports what is
// wrong with them as a Status::Config naming the key and its line.
//
// Keys are given as the parent's path ("" at the top level, "signal",
// "bins[2]") and the name within it; the message names "parent.name". A key
// that is absent leaves *out unchanged unless the reader says otherwise.
class YamlReader {
 public:
  // `source` names the file in every message (a path, or a name for text
  // that did not come from a file).
  explicit YamlReader(std::string source, YamlWording wording = YamlWording());

  // Parses `text` into *root; a syntax error names the line.
  Status Load(const std::string& text, YAML::Node* root) const;

  // "<source>: line L: key 'K': <what>". The line is left out when `node` is
  // absent; key "" is named or left out as the wording says.
  Status Error(const YAML::Node& node, const std::string& key,
               const std::string& what) const;

  // Checks that `node` (called `key`) is a map whose keys are all in
  // `allowed`; an unknown key is named with the list of allowed ones.
  Status Map(const YAML::Node& node, const std::string& key,
             const std::vector<std::string>& allowed) const;

  // A number in [lo, hi]. Absent: an error ("missing (required)", at the line
  // of `map`) if `required`, else *out is left unchanged.
  Status Number(const YAML::Node& map, const std::string& parent,
                const char* name, bool required, double lo, double hi,
                double* out) const;

  // A number in [lo, hi], or null (stored as NaN). Absent leaves *out.
  Status NumberOrNull(const YAML::Node& map, const std::string& parent,
                      const char* name, double lo, double hi,
                      double* out) const;

  // An integer in [lo, hi], read as Number() reads it and then checked to be
  // whole. *out is the value used when the key is absent.
  template <typename Int>
  Status Integer(const YAML::Node& map, const std::string& parent,
                 const char* name, bool required, double lo, double hi,
                 Int* out) const;

  // Any finite number (no range). Absent leaves *out.
  Status FiniteNumber(const YAML::Node& map, const std::string& parent,
                      const char* name, double* out) const;

  // A required list of finite numbers; *out is replaced.
  Status NumberList(const YAML::Node& map, const std::string& parent,
                    const char* name, std::vector<double>* out) const;

  // `true` or `false`. Absent leaves *out.
  Status Bool(const YAML::Node& map, const std::string& parent,
              const char* name, bool* out) const;

  // Any scalar as text (null as the wording says). Absent leaves *out.
  Status String(const YAML::Node& map, const std::string& parent,
                const char* name, std::string* out) const;

  // One of `names`; sets *index to its position. Absent leaves *index.
  Status Choice(const YAML::Node& map, const std::string& parent,
                const char* name, const std::vector<std::string>& names,
                int* index) const;

  // "parent.name", or "name" when `parent` is "".
  static std::string Join(const std::string& parent, const std::string& name);

  // ", got <description of node>", or "" when the wording leaves it out.
  std::string Got(const YAML::Node& node) const;

 private:
  std::string source_;
  YamlWording wording_;
};

template <typename Int>
Status YamlReader::Integer(const YAML::Node& map, const std::string& parent,
                           const char* name, bool required, double lo,
                           double hi, Int* out) const {
  double value = static_cast<double>(*out);
  Status status = Number(map, parent, name, required, lo, hi, &value);
  if (!status.ok()) return status;
  if (value != std::floor(value)) {
    return Error(map[name], Join(parent, name),
                 "expected an integer" + Got(map[name]));
  }
  *out = static_cast<Int>(value);
  return Status::Ok();
}

}  // namespace lostplot
