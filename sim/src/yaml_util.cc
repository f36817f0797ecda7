#include "yaml_util.h"

#include <cmath>

#include "lostplot/base/number_format.h"
#include "lostplot/base/yaml_reader.h"

namespace lostplot::sim::yaml {
namespace {

// A value as the simulation's messages show it: "'text'", or
// "'<not a scalar>'" for a list, a map or null.
std::string QuotedScalar(const YAML::Node& node) {
  return "'" + (node.IsScalar() ? node.Scalar() : std::string("<not a scalar>")) +
         "'";
}

// The simulation's wording of the shared reader's errors: no key at the top
// level, values quoted by QuotedScalar; a null, list or map key is an error
// (it used to throw yaml-cpp's BadConversion, reported as an internal error).
const YamlWording& SimWording() {
  static const YamlWording wording = [] {
    YamlWording w;
    w.syntax_error = "YAML syntax error: ";
    w.name_empty_key = false;
    w.non_scalar_key = "map keys must be plain names";
    w.describe = &QuotedScalar;
    return w;
  }();
  return wording;
}

YamlReader ReaderFor(const std::string& source) {
  return YamlReader(source, SimWording());
}

}  // namespace

Status Error(const Where& where, const YAML::Node& node,
             const std::string& message) {
  return ReaderFor(where.source).Error(node, where.path, message);
}

Status Parse(const std::string& text, const std::string& source,
             YAML::Node* root) {
  Status status = ReaderFor(source).Load(text, root);
  if (!status.ok()) return status;
  if (!root->IsMap()) {
    return Status::Config(source + ": expected a YAML map at the top level");
  }
  return Status::Ok();
}

Status CheckMap(const YAML::Node& node, const Where& where,
                const std::vector<std::string>& allowed) {
  return ReaderFor(where.source).Map(node, where.path, allowed);
}

Status CheckSchema(const YAML::Node& root, const Where& where) {
  const YAML::Node node = root["schema_version"];
  if (!node)
    return Error(where.Child("schema_version"), root, "missing; must be 1");
  int version = 0;
  Status status = GetInt(root, "schema_version", where, &version);
  if (!status.ok()) return status;
  if (version != 1) {
    return Error(
        where.Child("schema_version"), node,
        "unsupported value " + std::to_string(version) + "; must be 1");
  }
  return Status::Ok();
}

Status GetDouble(const YAML::Node& map, const std::string& key,
                 const Where& where, double* out) {
  return ReaderFor(where.source).FiniteNumber(map, where.path, key.c_str(), out);
}

Status GetInt(const YAML::Node& map, const std::string& key, const Where& where,
              int* out) {
  const YAML::Node node = map[key];
  if (!node) return Status::Ok();
  double value = 0.0;
  if (!node.IsScalar() || !ParseNumber(node.Scalar(), &value) ||
      !std::isfinite(value) || value != std::floor(value) ||
      std::fabs(value) > 2e9) {
    return Error(where.Child(key), node,
                 "expected an integer, got " + QuotedScalar(node));
  }
  *out = static_cast<int>(value);
  return Status::Ok();
}

Status GetBool(const YAML::Node& map, const std::string& key,
               const Where& where, bool* out) {
  const YAML::Node node = map[key];
  if (!node) return Status::Ok();
  const std::string text = node.IsScalar() ? node.Scalar() : "";
  if (text == "true") {
    *out = true;
  } else if (text == "false") {
    *out = false;
  } else {
    return Error(where.Child(key), node,
                 "expected true or false, got '" + text + "'");
  }
  return Status::Ok();
}

Status GetString(const YAML::Node& map, const std::string& key,
                 const Where& where, std::string* out) {
  const YAML::Node node = map[key];
  if (!node) return Status::Ok();
  if (!node.IsScalar() || node.Scalar().empty()) {
    return Error(where.Child(key), node, "expected a non-empty text");
  }
  *out = node.Scalar();
  return Status::Ok();
}

Status GetVector3(const YAML::Node& map, const std::string& key,
                  const Where& where, Eigen::Vector3d* out) {
  const YAML::Node node = map[key];
  if (!node) return Status::Ok();
  if (!node.IsSequence() || node.size() != 3) {
    return Error(where.Child(key), node,
                 "expected a list of 3 numbers [x, y, z]");
  }
  Eigen::Vector3d value;
  for (std::size_t i = 0; i < 3; ++i) {
    double v = 0.0;
    if (!node[i].IsScalar() || !ParseNumber(node[i].Scalar(), &v) ||
        !std::isfinite(v)) {
      return Error(
          where.Child(key), node[i],
          "element " + std::to_string(i) + ": expected a finite number, got '" +
              (node[i].IsScalar() ? node[i].Scalar() : std::string("?")) + "'");
    }
    value[i] = v;
  }
  *out = value;
  return Status::Ok();
}

Status GetStringList(const YAML::Node& map, const std::string& key,
                     const Where& where, std::vector<std::string>* out) {
  const YAML::Node node = map[key];
  if (!node) return Status::Ok();
  out->clear();
  if (node.IsScalar()) {
    out->push_back(node.Scalar());
    return Status::Ok();
  }
  if (!node.IsSequence()) {
    return Error(where.Child(key), node, "expected a list of texts");
  }
  for (std::size_t i = 0; i < node.size(); ++i) {
    if (!node[i].IsScalar() || node[i].Scalar().empty()) {
      return Error(where.Child(key).Index(i), node[i],
                   "expected a non-empty text");
    }
    out->push_back(node[i].Scalar());
  }
  return Status::Ok();
}

std::string DirName(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string Resolve(const std::string& base_dir, const std::string& path) {
  if (!path.empty() && path[0] == '/') return path;
  if (base_dir.empty() || base_dir == ".") return path;
  return base_dir + "/" + path;
}

}  // namespace lostplot::sim::yaml
