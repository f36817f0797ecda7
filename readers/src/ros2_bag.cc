// ROS 2 bags: the sqlite3 storage (.db3: tables topics(id, name, type,
// serialization_format) and messages(topic_id, timestamp, data), data in
// CDR) and the bag folder whose metadata.yaml lists its files (.db3 or
// .mcap, optionally zstd-compressed whole, "*.zstd").
#include <algorithm>
#include <filesystem>
#include <map>

#include <yaml-cpp/yaml.h>

#ifdef LOSTPLOT_HAVE_SQLITE3
#include <sqlite3.h>
#endif

#include "lostplot/base/file_io.h"
#include "internal.h"

namespace lostplot::readers::internal {
namespace {

#ifdef LOSTPLOT_HAVE_SQLITE3
// Reads the topics and messages of an open database.
Status ReadDatabase(sqlite3* db, const std::string& name,
                    const ReadOptions& options, LogContents* contents) {
  contents->format = LogFormat::kRos2Db3;
  struct Topic {
    int builder;
    RosType type;
    bool cdr;
  };
  std::map<std::int64_t, Topic> topics;
  std::vector<SeriesBuilder> builders;
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db, "SELECT id, name, type, serialization_format FROM topics",
                         -1, &stmt, nullptr) != SQLITE_OK) {
    const std::string why = sqlite3_errmsg(db);
    sqlite3_finalize(stmt);
    return Status::Input(name + ": not a ROS 2 bag database: " + why +
                         "; expected table topics(id, name, type, "
                         "serialization_format)");
  }
  int rc;
  while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) {
    const auto text = [stmt](int i) {
      const unsigned char* s = sqlite3_column_text(stmt, i);
      return s ? std::string(reinterpret_cast<const char*>(s)) : std::string();
    };
    Topic t;
    t.builder = static_cast<int>(builders.size());
    const std::string type = text(2);
    t.type = RosTypeOf(type);
    t.cdr = text(3) == "cdr";
    if (!t.cdr) t.type = RosType::kOther;
    topics[sqlite3_column_int64(stmt, 0)] = t;
    builders.emplace_back();
    Series& s = builders.back().series;
    s.topic = text(1);
    s.type = type;
    s.kind = SeriesKindOf(t.type);
  }
  sqlite3_finalize(stmt);
  if (rc != SQLITE_DONE) {
    return Status::Input(name + ": reading table topics: " + sqlite3_errmsg(db));
  }
  if (sqlite3_prepare_v2(db, "SELECT id, topic_id, timestamp, data FROM messages "
                         "ORDER BY timestamp", -1, &stmt, nullptr) != SQLITE_OK) {
    const std::string why = sqlite3_errmsg(db);
    sqlite3_finalize(stmt);
    return Status::Input(name + ": not a ROS 2 bag database: " + why +
                         "; expected table messages(id, topic_id, timestamp, data)");
  }
  std::uint64_t bad = 0, orphans = 0;
  std::string first_bad;
  while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) {
    auto it = topics.find(sqlite3_column_int64(stmt, 1));
    if (it == topics.end()) {
      ++orphans;
      continue;
    }
    SeriesBuilder& b = builders[it->second.builder];
    const double record_s = static_cast<double>(sqlite3_column_int64(stmt, 2)) * 1e-9;
    b.Count(record_s);
    if (!options.decode || it->second.type == RosType::kOther) continue;
    const void* blob = sqlite3_column_blob(stmt, 3);
    const int size = sqlite3_column_bytes(stmt, 3);
    const std::string_view data(static_cast<const char*>(blob), blob ? size : 0);
    RosSample sample;
    std::string why;
    if (!DecodeRosMessage(data, it->second.type, true, &sample, &why)) {
      if (bad++ == 0) {
        first_bad = "messages row id " + std::to_string(sqlite3_column_int64(stmt, 0)) +
                    " on '" + b.series.topic + "': " + why;
      }
      continue;
    }
    AddRosSample(sample, it->second.type, record_s, &b);
  }
  sqlite3_finalize(stmt);
  if (rc != SQLITE_DONE) {
    return Status::Input(name + ": reading table messages: " + sqlite3_errmsg(db));
  }
  if (orphans > 0) {
    contents->notes.push_back(name + ": " + std::to_string(orphans) +
                              " messages of unknown topic_id; skipped");
  }
  if (bad > 0) {
    contents->notes.push_back(name + ": " + std::to_string(bad) +
                              " messages could not be decoded and were skipped; "
                              "the first: " + first_bad);
  }
  MoveSeries(&builders, contents);
  return Status::Ok();
}
#endif

// Appends the series of `part` to `all`, merging topics of the same name.
void Merge(LogContents&& part, LogContents* all) {
  for (Series& s : part.series) {
    auto it = std::find_if(all->series.begin(), all->series.end(),
                           [&](const Series& a) { return a.topic == s.topic; });
    if (it == all->series.end()) {
      all->series.push_back(std::move(s));
      continue;
    }
    it->count += s.count;
    if (s.count > 0) {
      it->first_t_s = std::isnan(it->first_t_s) ? s.first_t_s : std::min(it->first_t_s, s.first_t_s);
      it->last_t_s = std::isnan(it->last_t_s) ? s.last_t_s : std::max(it->last_t_s, s.last_t_s);
    }
    it->t_s.insert(it->t_s.end(), s.t_s.begin(), s.t_s.end());
    it->v_mps.insert(it->v_mps.end(), s.v_mps.begin(), s.v_mps.end());
    it->q.insert(it->q.end(), s.q.begin(), s.q.end());
    it->p_m.insert(it->p_m.end(), s.p_m.begin(), s.p_m.end());
  }
  all->notes.insert(all->notes.end(), part.notes.begin(), part.notes.end());
}

}  // namespace

Status ReadRos2Db3(const std::string& path, const ReadOptions& options,
                   LogContents* contents) {
#ifdef LOSTPLOT_HAVE_SQLITE3
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    const std::string why = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return Status::Input(path + ": cannot open as sqlite3: " + why);
  }
  Status status = ReadDatabase(db, path, options, contents);
  sqlite3_close(db);
  return status;
#else
  (void)options; (void)contents;
  return Status::Unavailable(path + ": ROS 2 .db3 bags need libsqlite3; this "
                             "lostplot was built without it (install "
                             "libsqlite3-dev and rebuild)");
#endif
}

Status ParseDb3Buffer(std::string_view data, const std::string& name,
                      const ReadOptions& options, LogContents* contents) {
#ifdef LOSTPLOT_HAVE_SQLITE3
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(":memory:", &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return Status::Input(name + ": cannot open an in-memory sqlite3 database");
  }
  // sqlite3_deserialize takes memory from sqlite3_malloc64 when it may free it.
  auto* copy = static_cast<unsigned char*>(sqlite3_malloc64(data.size() ? data.size() : 1));
  if (copy == nullptr) {
    sqlite3_close(db);
    return Status::Input(name + ": out of memory");
  }
  std::memcpy(copy, data.data(), data.size());
  if (sqlite3_deserialize(db, "main", copy, data.size(), data.size(),
                          SQLITE_DESERIALIZE_FREEONCLOSE |
                              SQLITE_DESERIALIZE_READONLY) != SQLITE_OK) {
    sqlite3_close(db);
    return Status::Input(name + ": not a sqlite3 database");
  }
  Status status = ReadDatabase(db, name, options, contents);
  sqlite3_close(db);
  return status;
#else
  (void)data; (void)options; (void)contents;
  return Status::Unavailable(name + ": ROS 2 .db3 bags need libsqlite3; this "
                             "lostplot was built without it (install "
                             "libsqlite3-dev and rebuild)");
#endif
}

Status ReadRos2BagDir(const std::string& path, const ReadOptions& options,
                      LogContents* contents) {
  namespace fs = std::filesystem;
  contents->format = LogFormat::kRos2BagDir;
  const fs::path dir(path);
  const fs::path metadata = dir / "metadata.yaml";
  std::vector<std::string> files;
  std::error_code ec;
  if (fs::exists(metadata, ec)) {
    try {
      const YAML::Node root = YAML::LoadFile(metadata.string());
      const YAML::Node info = root["rosbag2_bagfile_information"];
      if (!info || !info["relative_file_paths"] ||
          !info["relative_file_paths"].IsSequence()) {
        return Status::Input(metadata.string() + ": expected "
                             "rosbag2_bagfile_information.relative_file_paths");
      }
      for (const auto& f : info["relative_file_paths"]) {
        files.push_back(f.as<std::string>());
      }
    } catch (const YAML::Exception& e) {
      return Status::Input(metadata.string() + ": line " +
                           std::to_string(e.mark.line + 1) + ": " + e.msg);
    }
  } else {
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string ext = entry.path().extension().string();
      if (ext == ".db3" || ext == ".mcap") files.push_back(entry.path().filename().string());
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) {
      return Status::Input(path + ": a folder without metadata.yaml and without "
                           ".db3 or .mcap files; expected a ROS 2 bag folder");
    }
    contents->notes.push_back(path + ": no metadata.yaml; read the " +
                              std::to_string(files.size()) + " bag files found");
  }
  if (files.empty()) {
    return Status::Input(metadata.string() + ": relative_file_paths is empty");
  }
  for (const std::string& relative : files) {
    const fs::path file = dir / relative;
    const std::string file_name = file.string();
    std::string name = relative;
    bool zstd = false;
    if (name.size() > 5 && name.substr(name.size() - 5) == ".zstd") {
      zstd = true;
      name.resize(name.size() - 5);
    }
    const bool is_mcap = name.size() > 5 && name.substr(name.size() - 5) == ".mcap";
    const bool is_db3 = name.size() > 4 && name.substr(name.size() - 4) == ".db3";
    if (!is_mcap && !is_db3) {
      return Status::Input(file_name + ": listed in metadata.yaml but neither "
                           ".db3 nor .mcap");
    }
    LogContents part;
    part.path = file_name;
    Status status;
    if (!zstd && is_db3) {
      if (!fs::exists(file, ec)) {
        return Status::Input(file_name + ": listed in metadata.yaml but missing");
      }
      status = ReadRos2Db3(file_name, options, &part);
    } else {
      std::string data;
      status = ReadFile(file_name, &data);
      if (!status.ok()) return status;
      if (zstd) {
        std::string plain;
        status = DecompressZstd(data, 0, file_name, &plain);
        if (!status.ok()) return status;
        data.swap(plain);
      }
      status = is_mcap ? ParseMcap(data, file_name, options, &part)
                       : ParseDb3Buffer(data, file_name, options, &part);
    }
    if (!status.ok()) return status;
    Merge(std::move(part), contents);
  }
  return Status::Ok();
}

}  // namespace lostplot::readers::internal
