#include "lostplot/sim/campaign_shard.h"

#include <algorithm>
#include <sstream>

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"

namespace lostplot::sim {
namespace {

constexpr const char* kShardTag = "# lostplot_campaign_shard ";
constexpr int kMaxShards = 100000;

bool ParseInt(const std::string& text, long long* value) {
  double v = 0.0;
  if (!ParseNumber(text, &v) ||
      v != static_cast<double>(static_cast<long long>(v))) {
    return false;
  }
  *value = static_cast<long long>(v);
  return true;
}

std::vector<std::string> SplitCommas(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma - start));
    if (comma == std::string::npos) return fields;
    start = comma + 1;
  }
}

RunOutcome OutcomeOf(const std::string& name, bool* ok) {
  *ok = true;
  for (RunOutcome o :
       {RunOutcome::kCompleted, RunOutcome::kCrashed, RunOutcome::kFlyaway}) {
    if (name == RunOutcomeName(o)) return o;
  }
  *ok = false;
  return RunOutcome::kCompleted;
}

// One row of a shard index: the index.csv row text and what the totals need.
struct ShardRow {
  long long run = 0;
  std::string index_row;
  bool healthy = false;
  RunSummary summary;
  std::string where;
};

}  // namespace

Status ParseShardSpec(const std::string& text, ShardSpec* shard) {
  const std::size_t slash = text.find('/');
  long long index = 0, count = 0;
  if (slash == std::string::npos || !ParseInt(text.substr(0, slash), &index) ||
      !ParseInt(text.substr(slash + 1), &count) || count < 1 ||
      count > kMaxShards || index < 0 || index >= count) {
    return Status::Invalid("--shard '" + text +
                           "': expected I/N with 0 <= I < N <= 100000 (I is "
                           "0-based, e.g. 0/4 .. 3/4)");
  }
  shard->index = static_cast<int>(index);
  shard->count = static_cast<int>(count);
  return Status::Ok();
}

std::vector<std::size_t> ShardRuns(const CampaignConfig& campaign,
                                   const ShardSpec& shard) {
  std::vector<std::size_t> runs;
  for (std::size_t i = static_cast<std::size_t>(shard.index);
       i < campaign.runs.size(); i += static_cast<std::size_t>(shard.count)) {
    runs.push_back(i);
  }
  return runs;
}

std::string ShardIndexName(const ShardSpec& shard) {
  return "index.shard-" + std::to_string(shard.index) + "-of-" +
         std::to_string(shard.count) + ".csv";
}

bool LooksLikeShardIndex(const std::string& text) {
  return text.rfind(kShardTag, 0) == 0;
}

Status RunCampaignShard(const CampaignConfig& campaign,
                        const CampaignOptions& options, const ShardSpec& shard,
                        CampaignResult* result) {
  if (shard.count < 1 || shard.count > kMaxShards || shard.index < 0 ||
      shard.index >= shard.count) {
    return Status::Invalid("shard " + std::to_string(shard.index) + "/" +
                           std::to_string(shard.count) + " out of range");
  }
  Status status = RunCampaignSelection(campaign, options,
                                       ShardRuns(campaign, shard), result);
  if (!status.ok()) return status;
  return WriteShardIndex(campaign, options.output_dir, shard, result);
}

Status WriteShardIndex(const CampaignConfig& campaign,
                       const std::string& output_dir, const ShardSpec& shard,
                       CampaignResult* result) {
  const std::vector<std::size_t> runs = ShardRuns(campaign, shard);
  // The shard's index: a tag line, the index.csv header and rows plus the
  // two window counts.
  std::string text = kShardTag + std::to_string(shard.index) + " " +
                     std::to_string(shard.count) + " " +
                     std::to_string(campaign.runs.size()) + " " +
                     campaign.name + "\n";
  text +=
      std::string(CampaignIndexHeader()) + ",label_windows,faulty_windows\n";
  CampaignTotals totals;
  for (std::size_t i : runs) {
    const RunSummary& s = result->summaries[i];
    totals.Add(campaign.runs[i].faults.empty(), s);
    AppendCampaignIndexRow(campaign.runs[i], s, result->digests[i], &text);
    text += "," + std::to_string(s.label_windows) + "," +
            std::to_string(s.faulty_windows) + "\n";
  }
  result->flight_s = totals.flight_s;
  result->crashed = totals.crashed;
  result->flyaway = totals.flyaway;
  return WriteFileAtomically(output_dir + "/" + ShardIndexName(shard), text);
}

Status MergeCampaignShards(const std::vector<std::string>& paths,
                           const std::string& output_dir,
                           ShardMergeSummary* summary) {
  if (paths.empty()) return Status::Invalid("merge: no shard index given");
  *summary = ShardMergeSummary();
  const std::string header =
      std::string(CampaignIndexHeader()) + ",label_windows,faulty_windows";
  const std::vector<std::string> columns = SplitCommas(header);
  const std::size_t kHealthy = 5, kOutcome = 8, kEndTime = 9;
  const std::size_t kLabel = columns.size() - 2, kFaulty = columns.size() - 1;
  long long shards = -1, total_runs = -1;
  std::string name;
  std::vector<std::string> shard_file;
  std::vector<ShardRow> rows;
  for (const std::string& path : paths) {
    std::string text;
    Status status = ReadFile(path, &text);
    if (!status.ok()) return Status::Input(status.message());
    std::istringstream lines(text);
    std::string line;
    // Line 1: the tag with shard, shard count, runs and campaign name.
    std::getline(lines, line);
    if (!LooksLikeShardIndex(line)) {
      return Status::Input(path +
                           ": line 1: not a campaign shard index "
                           "(expected '" +
                           std::string(kShardTag) + "I N RUNS NAME')");
    }
    std::istringstream tag(line.substr(std::string(kShardTag).size()));
    std::string index_text, count_text, runs_text, shard_name;
    tag >> index_text >> count_text >> runs_text;
    std::getline(tag, shard_name);
    if (!shard_name.empty() && shard_name[0] == ' ') shard_name.erase(0, 1);
    long long index = 0, count = 0, runs = 0;
    if (!ParseInt(index_text, &index) || !ParseInt(count_text, &count) ||
        !ParseInt(runs_text, &runs) || count < 1 || index < 0 ||
        index >= count || runs < 0) {
      return Status::Input(path + ": line 1: bad shard tag '" + line + "'");
    }
    if (shards < 0) {
      shards = count;
      total_runs = runs;
      name = shard_name;
      shard_file.assign(static_cast<std::size_t>(count), "");
    } else if (count != shards || runs != total_runs || shard_name != name) {
      return Status::Input(path + ": shard of campaign '" + shard_name + "' (" +
                           std::to_string(count) + " shards, " +
                           std::to_string(runs) + " runs) does not match '" +
                           name + "' (" + std::to_string(shards) + " shards, " +
                           std::to_string(total_runs) + " runs) of " +
                           paths.front());
    }
    if (!shard_file[index].empty()) {
      return Status::Input(path + ": shard " + std::to_string(index) + "/" +
                           std::to_string(count) + " given twice (also " +
                           shard_file[index] + ")");
    }
    shard_file[index] = path;
    // Line 2: the header; then rows.
    std::getline(lines, line);
    if (line != header) {
      return Status::Input(path + ": line 2: expected the header '" + header +
                           "'");
    }
    std::size_t line_number = 2;
    while (std::getline(lines, line)) {
      ++line_number;
      if (line.empty()) continue;
      const std::string where = path + ": line " + std::to_string(line_number);
      const std::vector<std::string> fields = SplitCommas(line);
      if (fields.size() != columns.size()) {
        return Status::Input(where + ": expected " +
                             std::to_string(columns.size()) + " fields, got " +
                             std::to_string(fields.size()));
      }
      ShardRow row;
      row.where = where;
      long long label = 0, faulty = 0;
      bool outcome_ok = false;
      row.summary.outcome = OutcomeOf(fields[kOutcome], &outcome_ok);
      if (!ParseInt(fields[0], &row.run) || row.run < 1 ||
          row.run > total_runs || !outcome_ok ||
          !ParseNumber(fields[kEndTime], &row.summary.end_time_s) ||
          !ParseInt(fields[kLabel], &label) ||
          !ParseInt(fields[kFaulty], &faulty) || label < 0 || faulty < 0 ||
          (fields[kHealthy] != "0" && fields[kHealthy] != "1")) {
        return Status::Input(where + ": malformed row '" + line + "'");
      }
      if ((row.run - 1) % shards != index) {
        return Status::Input(where + ": run " + std::to_string(row.run) +
                             " does not belong to shard " +
                             std::to_string(index) + "/" +
                             std::to_string(shards));
      }
      row.healthy = fields[kHealthy] == "1";
      row.summary.label_windows = static_cast<std::size_t>(label);
      row.summary.faulty_windows = static_cast<std::size_t>(faulty);
      // The index.csv row is the shard row without the two counts.
      std::size_t cut = line.size();
      for (int c = 0; c < 2; ++c) cut = line.rfind(',', cut - 1);
      row.index_row = line.substr(0, cut);
      rows.push_back(std::move(row));
    }
  }
  for (long long s = 0; s < shards; ++s) {
    if (shard_file[s].empty()) {
      return Status::Input(
          "merge: shard " + std::to_string(s) + "/" + std::to_string(shards) +
          " of campaign '" + name + "' is missing (" +
          ShardIndexName({static_cast<int>(s), static_cast<int>(shards)}) +
          ")");
    }
  }
  std::sort(rows.begin(), rows.end(),
            [](const ShardRow& a, const ShardRow& b) { return a.run < b.run; });
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i > 0 && rows[i].run == rows[i - 1].run) {
      return Status::Input(rows[i].where + ": run " +
                           std::to_string(rows[i].run) + " listed twice");
    }
  }
  if (static_cast<long long>(rows.size()) != total_runs) {
    return Status::Input("merge: the shards of campaign '" + name + "' list " +
                         std::to_string(rows.size()) + " of its " +
                         std::to_string(total_runs) +
                         " runs (a shard index is incomplete)");
  }
  std::string index = std::string(CampaignIndexHeader()) + "\n";
  CampaignTotals totals;
  for (const ShardRow& row : rows) {
    totals.Add(row.healthy, row.summary);
    index += row.index_row + "\n";
  }
  summary->campaign_name = name;
  summary->shards = static_cast<int>(shards);
  summary->runs = static_cast<int>(total_runs);
  return WriteCampaignFiles(name, index, totals, output_dir,
                            &summary->campaign_digest);
}

}  // namespace lostplot::sim
