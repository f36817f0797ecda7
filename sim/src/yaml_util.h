// Strict YAML reading for the simulation's configs (private to sim/): every
// map's keys are checked against the allowed ones, and errors name the file,
// the key path, the line and the value. The key, map and number checks are
// lostplot's shared YamlReader (lostplot/base/yaml_reader.h) in the
// simulation's wording; this adds the key path type and the sim-only reads.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "lostplot/base/status.h"

namespace lostplot::sim::yaml {

// Where a node is: the file and the key path ("imu.rate_hz").
struct Where {
  std::string source;
  std::string path;
  Where Child(const std::string& key) const {
    return {source, path.empty() ? key : path + "." + key};
  }
  Where Index(std::size_t i) const {
    return {source, path + "[" + std::to_string(i) + "]"};
  }
};

// "FILE: line N: key 'PATH': MESSAGE".
Status Error(const Where& where, const YAML::Node& node,
             const std::string& message);

// Parses `text` into `root`; syntax errors name the file and line.
Status Parse(const std::string& text, const std::string& source,
             YAML::Node* root);

// Checks that `node` is a map whose keys are all in `allowed`.
Status CheckMap(const YAML::Node& node, const Where& where,
                const std::vector<std::string>& allowed);

// Checks `schema_version: 1`.
Status CheckSchema(const YAML::Node& root, const Where& where);

// Each reads map[key] when present (leaving *out alone when absent) and
// fails with a message naming the key and the value when it does not parse.
Status GetDouble(const YAML::Node& map, const std::string& key,
                 const Where& where, double* out);
Status GetInt(const YAML::Node& map, const std::string& key, const Where& where,
              int* out);
Status GetBool(const YAML::Node& map, const std::string& key,
               const Where& where, bool* out);
Status GetString(const YAML::Node& map, const std::string& key,
                 const Where& where, std::string* out);
Status GetVector3(const YAML::Node& map, const std::string& key,
                  const Where& where, Eigen::Vector3d* out);

// Reads a list of strings, or one string as a list of one.
Status GetStringList(const YAML::Node& map, const std::string& key,
                     const Where& where, std::vector<std::string>* out);

// The folder part of a path ("." when it has none).
std::string DirName(const std::string& path);
// `path` if absolute, else base_dir/path.
std::string Resolve(const std::string& base_dir, const std::string& path);

}  // namespace lostplot::sim::yaml
