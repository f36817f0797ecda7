#include "lostplot/base/yaml_reader.h"

#include <limits>
#include <utility>

#include "lostplot/base/number_format.h"

namespace lostplot {
namespace {

// "a, b, c".
std::string CommaList(const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  return list;
}

// The first key given twice in a map of `node` or below it (YAML says keys
// are unique; yaml-cpp keeps both and lookups take the first), as "key 'K'
// given twice: lines A and B"; empty when there is none.
std::string FindDuplicateKey(const YAML::Node& node, const std::string& path,
                             int depth) {
  if (depth > 64) return "";
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      std::string found = FindDuplicateKey(node[i], path + "[" + std::to_string(i) + "]",
                                           depth + 1);
      if (!found.empty()) return found;
    }
    return "";
  }
  if (!node.IsMap()) return "";
  std::vector<std::pair<std::string, int>> seen;
  for (auto it = node.begin(); it != node.end(); ++it) {
    if (!it->first.IsScalar()) continue;
    const std::string name = it->first.Scalar();
    const int line = it->first.Mark().line + 1;
    const std::string key = path.empty() ? name : path + "." + name;
    for (const auto& [other, other_line] : seen) {
      if (other == name) {
        return "line " + std::to_string(line) + ": key '" + key +
               "' given twice (lines " + std::to_string(other_line) + " and " +
               std::to_string(line) + "); keep one";
      }
    }
    seen.emplace_back(name, line);
    std::string found = FindDuplicateKey(it->second, key, depth + 1);
    if (!found.empty()) return found;
  }
  return "";
}

}  // namespace

std::string DescribeYamlValue(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsMap()) return "a map";
  if (node.IsSequence()) return "a list";
  return "null";
}

YamlReader::YamlReader(std::string source, YamlWording wording)
    : source_(std::move(source)), wording_(std::move(wording)) {}

Status YamlReader::Load(const std::string& text, YAML::Node* root) const {
  try {
    *root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Status::Config(source_ + ": line " + std::to_string(e.mark.line + 1) +
                          ": " + wording_.syntax_error + e.msg);
  }
  const std::string duplicate = FindDuplicateKey(*root, "", 0);
  if (!duplicate.empty()) return Status::Config(source_ + ": " + duplicate);
  return Status::Ok();
}

Status YamlReader::Error(const YAML::Node& node, const std::string& key,
                         const std::string& what) const {
  std::string where = source_ + ": ";
  if (node.IsDefined() && node.Mark().line >= 0) {
    where += "line " + std::to_string(node.Mark().line + 1) + ": ";
  }
  if (!key.empty() || wording_.name_empty_key) where += "key '" + key + "': ";
  return Status::Config(where + what);
}

Status YamlReader::Map(const YAML::Node& node, const std::string& key,
                       const std::vector<std::string>& allowed) const {
  if (!node.IsMap()) {
    return Error(node, key.empty() ? wording_.top_level_key : key,
                 "expected a map");
  }
  for (auto it = node.begin(); it != node.end(); ++it) {
    // The key's name; a key that is not a plain name is an error unless the
    // wording leaves it to yaml-cpp's conversion.
    std::string name;
    if (it->first.IsScalar()) {
      name = it->first.Scalar();
    } else if (wording_.non_scalar_key.empty()) {
      name = it->first.as<std::string>();
    } else {
      return Error(it->first, key, wording_.non_scalar_key);
    }
    bool known = false;
    for (const std::string& a : allowed) known = known || name == a;
    if (!known) {
      return Error(it->first, Join(key, name),
                   "unknown key (allowed here: " + CommaList(allowed) + ")");
    }
  }
  return Status::Ok();
}

Status YamlReader::Number(const YAML::Node& map, const std::string& parent,
                          const char* name, bool required, double lo,
                          double hi, double* out) const {
  const YAML::Node node = map[name];
  const std::string key = Join(parent, name);
  if (!node.IsDefined()) {
    return required ? Error(map, key, "missing (required)") : Status::Ok();
  }
  double value = 0.0;
  if (!node.IsScalar() || !ParseNumber(node.Scalar(), &value)) {
    if (node.IsScalar() && IsOutOfDoubleRange(node.Scalar())) {
      return Error(node, key, "'" + node.Scalar() + "' is beyond the range of a double");
    }
    return Error(node, key, "expected a number" + Got(node));
  }
  if (!(value >= lo && value <= hi)) {
    return Error(node, key, "must be in [" + FormatNumber(lo) + ", " +
                                FormatNumber(hi) + "], got " + node.Scalar());
  }
  *out = value;
  return Status::Ok();
}

Status YamlReader::NumberOrNull(const YAML::Node& map,
                                const std::string& parent, const char* name,
                                double lo, double hi, double* out) const {
  const YAML::Node node = map[name];
  if (node.IsDefined() && node.IsNull()) {
    *out = std::numeric_limits<double>::quiet_NaN();
    return Status::Ok();
  }
  return Number(map, parent, name, false, lo, hi, out);
}

Status YamlReader::FiniteNumber(const YAML::Node& map,
                                const std::string& parent, const char* name,
                                double* out) const {
  const YAML::Node node = map[name];
  if (!node.IsDefined()) return Status::Ok();
  double value = 0.0;
  if (!node.IsScalar() || !ParseNumber(node.Scalar(), &value) ||
      !std::isfinite(value)) {
    return Error(node, Join(parent, name),
                 "expected a finite number" + Got(node));
  }
  *out = value;
  return Status::Ok();
}

Status YamlReader::NumberList(const YAML::Node& map, const std::string& parent,
                              const char* name,
                              std::vector<double>* out) const {
  const YAML::Node node = map[name];
  const std::string key = Join(parent, name);
  if (!node.IsDefined()) return Error(map, key, "missing (required)");
  if (!node.IsSequence()) return Error(node, key, "expected a list of numbers");
  out->clear();
  for (std::size_t i = 0; i < node.size(); ++i) {
    double value = 0.0;
    if (!node[i].IsScalar() || !ParseNumber(node[i].Scalar(), &value) ||
        !std::isfinite(value)) {
      return Error(node[i], key + "[" + std::to_string(i) + "]",
                   "expected a finite number" + Got(node[i]));
    }
    out->push_back(value);
  }
  return Status::Ok();
}

Status YamlReader::Bool(const YAML::Node& map, const std::string& parent,
                        const char* name, bool* out) const {
  const YAML::Node node = map[name];
  if (!node.IsDefined()) return Status::Ok();
  if (node.IsScalar() && (node.Scalar() == "true" || node.Scalar() == "false")) {
    *out = node.Scalar() == "true";
    return Status::Ok();
  }
  return Error(node, Join(parent, name), "expected true or false" + Got(node));
}

Status YamlReader::String(const YAML::Node& map, const std::string& parent,
                          const char* name, std::string* out) const {
  const YAML::Node node = map[name];
  if (!node.IsDefined()) return Status::Ok();
  if (node.IsNull() && wording_.null_string_is_empty) {
    out->clear();
    return Status::Ok();
  }
  if (!node.IsScalar()) {
    return Error(node, Join(parent, name), "expected a string" + Got(node));
  }
  *out = node.Scalar();
  return Status::Ok();
}

Status YamlReader::Choice(const YAML::Node& map, const std::string& parent,
                          const char* name,
                          const std::vector<std::string>& names,
                          int* index) const {
  const YAML::Node node = map[name];
  if (!node.IsDefined()) return Status::Ok();
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (node.IsScalar() && node.Scalar() == names[i]) {
      *index = static_cast<int>(i);
      return Status::Ok();
    }
  }
  return Error(node, Join(parent, name),
               "expected one of " + CommaList(names) + Got(node));
}

std::string YamlReader::Join(const std::string& parent,
                             const std::string& name) {
  return parent.empty() ? name : parent + "." + name;
}

std::string YamlReader::Got(const YAML::Node& node) const {
  return wording_.describe ? ", got " + wording_.describe(node) : std::string();
}

}  // namespace lostplot
