// Sharded validation: `calica validate --shard K/N` runs a deterministic part
// of a suite; `calica validate --merge DIR...` joins the parts into the
// report.json and report.html that one unsharded run writes.
//
// Partition: the suite's scenarios in suite order (after --scenario); the
// i-th belongs to shard i mod N (core/shard.h ShardOwns). Scenarios are
// independent (each renders its own scene from its own seed and runs its own
// tracker), so a scenario's entry does not depend on which shard ran it.
//
// A shard's folder holds its own report.json and report.html (gated on its
// scenarios, with "shard": {"index": K, "count": N, "selected": the names of
// the scenarios the partition split}) and the parts the merge needs:
//   shard.json   {"shard": {...}, "plots": BuildReportPlots(report, frames),
//                 "images": [{"scenario", "caption", "file"}]}
//   images/      the overlay JPEGs, named by "file"
//
// The merge checks that the shards belong together (the same calica_version,
// model, predictor, suite and its sha256, the same N and the same selection;
// every index 0..N-1 exactly once; together exactly the selected scenarios)
// and orders the scenario entries as the selection does. The merged report is the unsharded one: the same
// keys in the same order, no "shard" key; only timing differs: "frames"
// summed, each *_ms_per_frame the frame-weighted mean of the shards', total_s
// the sum of the shards' (machine seconds, not wall time) and "shards": N.
// The gate is applied afterwards, by the caller, with the suite.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "validation/report_html.h"

namespace calica {

// Writes DIR/shard.json and DIR/images/ (atomically, file by file) for a shard
// run. `report` is the shard's report (with its "shard" key).
void WriteShardParts(const std::string& dir, const nlohmann::ordered_json& report, const nlohmann::ordered_json& plots,
                     const std::vector<ReportImage>& images);

struct MergedRun {
  nlohmann::ordered_json report;  // gate not yet applied ("gate": null)
  nlohmann::ordered_json plots;   // BuildReportPlots's shape, in the merged report's scenario order
  std::vector<ReportImage> images;
};

// Reads the shard folders and merges them (see above). InputError naming the
// folder and the problem for a missing or unreadable part, a folder that is
// not a shard, shards that do not belong together, a missing or repeated
// index.
MergedRun MergeShards(const std::vector<std::string>& dirs);

}  // namespace calica
