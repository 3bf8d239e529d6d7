// Strict JSON parsing for every JSON file calica reads.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace calica {

// Parses `text` (found at byte `offset` of the file `path`, which names the
// file in errors) as one JSON document. InputError("PATH:byte N: invalid
// JSON ...") on a syntax error, a number out of the double range (1e400), or
// a key that appears twice in one object (nlohmann would keep the last one
// silently).
nlohmann::json ParseJsonStrict(const std::string& text, const std::string& path, uint64_t offset = 0);

}  // namespace calica
