// The helpers shared by calica's PCD and PLY readers (see point_cloud_parse.h).
#include "core/point_cloud_parse.h"

#include <charconv>

#include "core/error.h"

namespace calica::point_cloud_internal {

namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

}  // namespace

void CheckFinite(const LidarCloud& cloud, const std::string& path) {
  for (size_t i = 0; i < cloud.size(); ++i) {
    const LidarPoint& p = cloud[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(p.reflectance))
      throw InputError(path, "point " + std::to_string(i), "non-finite value (NaN or Inf) in point " + std::to_string(i));
  }
}

std::string Quote(std::string_view s) {
  std::string out = "'";
  for (size_t i = 0; i < s.size() && i < 40; ++i) out += (s[i] >= 0x20 && s[i] < 0x7f) ? s[i] : '?';
  if (s.size() > 40) out += "...";
  return out + "'";
}

void Split(std::string_view line, std::vector<std::string_view>* tokens) {
  tokens->clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    const size_t b = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    if (i > b) tokens->push_back(line.substr(b, i - b));
  }
}

bool ParseU64(std::string_view s, uint64_t* out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
}

bool AsciiValue(std::string_view tok, ScalarType t, float* out) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b != e && *b == '+') ++b;  // from_chars takes no '+'
  if (b == e || *b == '+' || (*b == '-' && tok[0] == '+')) return false;
  if (t.kind == 'F') {
    if (t.size == 4) {
      float f;
      const auto r = std::from_chars(b, e, f);
      if (r.ptr != e) return false;
      if (r.ec == std::errc()) return *out = f, true;
      if (r.ec != std::errc::result_out_of_range) return false;
    }
    double d;  // F8, or an F4 outside float's range (underflow -> 0, overflow -> Inf)
    const auto r = std::from_chars(b, e, d);
    if (r.ec != std::errc() || r.ptr != e) return false;
    return *out = NarrowToFloat(d), true;
  }
  const int bits = 8 * t.size;
  if (t.kind == 'U') {
    uint64_t v;
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e || (bits < 64 && v >> bits != 0)) return false;
    return *out = static_cast<float>(v), true;
  }
  int64_t v;
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e) return false;
  if (bits < 64 && (v < -(int64_t(1) << (bits - 1)) || v >= (int64_t(1) << (bits - 1)))) return false;
  return *out = static_cast<float>(v), true;
}

int SlotOf(std::string_view name) {
  for (int k = 0; k < 4; ++k)
    if (name == kSlotNames[k]) return k;
  return -1;
}

LidarCloud ReadAsciiRecords(const std::string& path, std::string_view buf, size_t pos, int line_no, uint64_t n,
                            const std::vector<ScalarType>& types, const PointLayout& layout, bool more_may_follow,
                            const char* what) {
  // Every value takes at least one byte: bound n before reserving.
  uint64_t min_bytes = 0;
  if (MulOverflows(n, types.size(), &min_bytes) || min_bytes > buf.size() - pos)
    throw InputError(path, "line " + std::to_string(line_no + 1),
                     std::string(what) + " " + std::to_string(n) + " with " + std::to_string(types.size()) +
                         " values each cannot fit in the " + std::to_string(buf.size() - pos) + " bytes of ascii data");
  uint64_t token_of[4];
  for (int k = 0; k < 4; ++k) token_of[k] = layout.slot[k].present ? layout.slot[k].token : UINT64_MAX;
  LidarCloud cloud;
  cloud.reserve(static_cast<size_t>(n));
  LineReader lines(buf, pos, line_no);
  std::string_view line;
  std::vector<std::string_view> tok;
  while (cloud.size() < n && lines.Next(&line)) {
    Split(line, &tok);
    if (tok.empty()) continue;
    if (tok.size() != types.size())
      throw InputError(path, lines.where(),
                       "point " + std::to_string(cloud.size()) + " has " + std::to_string(tok.size()) +
                           " values, the header declares " + std::to_string(types.size()));
    float v[4] = {0, 0, 0, 0};
    for (size_t j = 0; j < tok.size(); ++j) {
      float value;
      if (!AsciiValue(tok[j], types[j], &value))
        throw InputError(path, lines.where(),
                         "point " + std::to_string(cloud.size()) + " value " + std::to_string(j) + " " + Quote(tok[j]) +
                             " is not a " + types[j].Name() + " number");
      for (int k = 0; k < 4; ++k)
        if (token_of[k] == j) v[k] = value;
    }
    cloud.push_back({v[0], v[1], v[2], v[3]});
  }
  if (cloud.size() < n)
    throw InputError(path, lines.where(),
                     "ascii data ends after " + std::to_string(cloud.size()) + " points, the header declares " +
                         std::string(what) + " " + std::to_string(n));
  if (!more_may_follow)
    while (lines.Next(&line)) {
      Split(line, &tok);
      if (!tok.empty())
        throw InputError(path, lines.where(), std::string("more ascii data lines than ") + what + " " + std::to_string(n));
    }
  return cloud;
}

}  // namespace calica::point_cloud_internal
