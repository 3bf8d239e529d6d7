#include "core/shard.h"

#include <stdexcept>

#include "core/error.h"

namespace calica {

void ParseShard(const std::string& text, int* index, int* count) {
  const size_t slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    size_t used = 0;
    *index = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("K");
    const std::string n = text.substr(slash + 1);
    *count = std::stoi(n, &used);
    if (used != n.size()) throw std::invalid_argument("N");
  } catch (const std::exception&) {
    throw ConfigError("--shard: expected K/N with integers 0 <= K < N, got '" + text + "'");
  }
  if (*count < 1 || *index < 0 || *index >= *count)
    throw ConfigError("--shard: expected 0 <= K < N, got '" + text + "'");
}

void ShardRange(int items, int index, int count, int* begin, int* end) {
  CALICA_CHECK(count >= 1 && index >= 0 && index < count && items >= 0);
  *begin = static_cast<int>(static_cast<long long>(items) * index / count);
  *end = static_cast<int>(static_cast<long long>(items) * (index + 1) / count);
}

}  // namespace calica
