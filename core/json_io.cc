#include "core/json_io.h"

#include <set>
#include <vector>

#include "core/error.h"

namespace calica {

nlohmann::json ParseJsonStrict(const std::string& text, const std::string& path, uint64_t offset) {
  using Json = nlohmann::json;
  // The keys seen so far in each open object, innermost last. The callback
  // sees object_start, then for each member a key event, and object_end.
  std::vector<std::set<std::string>> open;
  std::string duplicate;
  const Json::parser_callback_t check = [&](int, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        open.emplace_back();
        break;
      case Json::parse_event_t::object_end:
        if (!open.empty()) open.pop_back();
        break;
      case Json::parse_event_t::key:
        if (!open.empty() && !open.back().insert(parsed.get<std::string>()).second && duplicate.empty())
          duplicate = parsed.get<std::string>();
        break;
      default:
        break;
    }
    return true;
  };
  Json j;
  try {
    j = Json::parse(text, check);
  } catch (const Json::parse_error& e) {
    throw InputError(path, "byte " + std::to_string(offset + e.byte), "invalid JSON");  // e.byte: 1-based
  } catch (const Json::exception& e) {  // out_of_range 406: a number beyond the double range
    throw InputError(path, "", std::string("invalid JSON: ") + e.what());
  }
  if (!duplicate.empty()) {
    std::string shown;
    for (char c : duplicate.substr(0, 40)) shown += (c >= 0x20 && c < 0x7f) ? c : '?';
    throw InputError(path, "", "invalid JSON: duplicate key \"" + shown + "\" in one object");
  }
  return j;
}

}  // namespace calica
