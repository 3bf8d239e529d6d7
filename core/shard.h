// Deterministic work splitting for `--shard K/N` (calica sim, calica
// validate): the union of the N shards is the whole run, each item in
// exactly one shard, whatever machine runs which shard.
#pragma once

#include <string>

namespace calica {

// Parses "K/N" (integers, 0 <= K < N); ConfigError naming --shard otherwise.
void ParseShard(const std::string& text, int* index, int* count);

// Contiguous split (sim frames): shard K of N owns [begin, end) of `items`,
// begin = floor(items K / N), end = floor(items (K + 1) / N).
void ShardRange(int items, int index, int count, int* begin, int* end);

// Round-robin split (validate scenarios, which differ in cost and are listed
// by kind): item i belongs to shard i mod N.
inline bool ShardOwns(int item, int index, int count) { return item % count == index; }

}  // namespace calica
