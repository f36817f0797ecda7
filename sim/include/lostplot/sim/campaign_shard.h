// Campaign shards: a deterministic part of a campaign's runs for one job of
// a scheduler (a Slurm job array, GNU parallel, Kubernetes jobs), and the
// merge of the shards' indexes into the index.csv and summary.json that one
// process over the whole campaign writes.
//
// Shard I of N (0 <= I < N) holds the runs whose 0-based position p in the
// campaign has p % N == I. Runs keep their run ids, seeds and file names, so
// a stream written by a shard is byte-identical to the same run's stream in
// a whole campaign. A shard writes its streams under DIR/streams/ and its
// part of the index as DIR/index.shard-I-of-N.csv: the index.csv columns
// plus label_windows,faulty_windows (what summary.json needs), after one
// comment line `# lostplot_campaign_shard I N RUNS NAME`.
#pragma once

#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/sim/campaign.h"

namespace lostplot::sim {

// One shard of a campaign. Valid when 0 <= index < count <= 100000.
struct ShardSpec {
  int index = 0;
  int count = 1;
};

// Parses "I/N" (0 <= I < N); errors quote the text.
Status ParseShardSpec(const std::string& text, ShardSpec* shard);

// The 0-based run positions of `shard`, ascending.
std::vector<std::size_t> ShardRuns(const CampaignConfig& campaign,
                                   const ShardSpec& shard);

// The file name of a shard's index, "index.shard-I-of-N.csv".
std::string ShardIndexName(const ShardSpec& shard);

// Runs the runs of `shard` on options.jobs threads, writes their streams and
// DIR/ShardIndexName(shard). Fills result->summaries/digests for the
// shard's runs and the shard's totals.
Status RunCampaignShard(const CampaignConfig& campaign,
                        const CampaignOptions& options, const ShardSpec& shard,
                        CampaignResult* result);

// Writes DIR/ShardIndexName(shard) from result->summaries and digests of
// the shard's runs; sets the result's totals (of the shard).
Status WriteShardIndex(const CampaignConfig& campaign,
                       const std::string& output_dir, const ShardSpec& shard,
                       CampaignResult* result);

// What a merge found.
struct ShardMergeSummary {
  std::string campaign_name;
  int shards = 0;
  int runs = 0;
  std::string campaign_digest;
};

// Merges the shard indexes `paths` (every shard of one campaign, each once,
// any order) into `output_dir`/index.csv and summary.json, byte-identical to
// a single-process campaign's. The streams must be in `output_dir` (the
// campaign digest reads them). Errors name the file and line of a shard
// index that is malformed, missing, repeated or from another campaign.
Status MergeCampaignShards(const std::vector<std::string>& paths,
                           const std::string& output_dir,
                           ShardMergeSummary* summary);

// Whether `text` starts like a shard index (its first line).
bool LooksLikeShardIndex(const std::string& text);

}  // namespace lostplot::sim
