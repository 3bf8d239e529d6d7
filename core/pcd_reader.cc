// calica's own PCD reader: ParsePcd (point_cloud_parse.h), with the LZF
// decoder of DATA binary_compressed.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "core/point_cloud_parse.h"

namespace calica::point_cloud_internal {

namespace {

uint32_t ReadU32Le(const char* p) {
  uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(p[k]);
  return v;
}

// LZF (liblzf's format, as PCL writes binary_compressed PCD): decodes exactly
// out_len bytes from in[0, in_len) into out; false on any malformed input
// (every read and back-reference bounds-checked).
bool LzfDecompress(const unsigned char* in, size_t in_len, unsigned char* out, size_t out_len) {
  size_t ip = 0, op = 0;
  while (ip < in_len) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {  // literal run of ctrl + 1 bytes
      const size_t len = ctrl + 1;
      if (len > in_len - ip || len > out_len - op) return false;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {  // back reference: length (ctrl >> 5) + 2, distance 13 bits + 1
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_len) return false;
        len += in[ip++];
      }
      if (ip >= in_len) return false;
      const size_t back = ((size_t(ctrl) & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (back > op || len > out_len - op) return false;
      for (size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];
    }
  }
  return op == out_len;
}
// Longest output of one LZF input byte (a 3-byte back reference of 264).
constexpr uint64_t kLzfMaxExpansion = 88;

// A header line: its number and the values after the keyword.
struct PcdHeaderLine {
  int line = 0;
  std::vector<std::string_view> values;
};

constexpr const char* kPcdKeywords[] = {"VERSION", "FIELDS", "SIZE",      "TYPE",   "COUNT",
                                        "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};

}  // namespace

LidarCloud ParsePcd(const std::string& path, const std::string& buf) {
  // Header: keyword lines up to and including DATA; '#' starts a comment line.
  std::map<std::string, PcdHeaderLine, std::less<>> header;
  LineReader lines(buf);
  std::string_view line;
  std::vector<std::string_view> tok;
  while (true) {
    if (!lines.Next(&line))
      throw InputError(path, lines.where(), "not a PCD file: the header ends without a DATA line");
    Split(line, &tok);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string_view key = tok[0];
    if (std::find_if(std::begin(kPcdKeywords), std::end(kPcdKeywords), [&](const char* k) { return key == k; }) ==
        std::end(kPcdKeywords))
      throw InputError(path, lines.where(), "not a PCD file: unknown header keyword " + Quote(key));
    if (const auto it = header.find(key); it != header.end())
      throw InputError(path, lines.where(),
                       "duplicate " + std::string(key) + " line (first on line " + std::to_string(it->second.line) + ")");
    header[std::string(key)] = {lines.line_no(), std::vector<std::string_view>(tok.begin() + 1, tok.end())};
    if (key == "DATA") break;
  }
  const size_t data_offset = lines.pos();
  const int data_line = lines.line_no();
  const auto at = [&](int line_no) { return "line " + std::to_string(line_no); };
  const auto get = [&](const char* key) -> const PcdHeaderLine* {
    const auto it = header.find(key);
    return it == header.end() ? nullptr : &it->second;
  };
  const auto require = [&](const char* key) -> const PcdHeaderLine& {
    const PcdHeaderLine* h = get(key);
    if (!h) throw InputError(path, at(data_line), std::string("PCD header has no ") + key + " line before DATA");
    return *h;
  };
  const auto single_u64 = [&](const PcdHeaderLine& h, const char* key) {
    uint64_t v = 0;
    if (h.values.size() != 1 || !ParseU64(h.values[0], &v))
      throw InputError(path, at(h.line), std::string(key) + " must be one non-negative integer");
    return v;
  };

  if (const PcdHeaderLine* h = get("VERSION"); h && h->values.size() != 1)
    throw InputError(path, at(h->line), "VERSION must have one value");
  if (const PcdHeaderLine* h = get("VIEWPOINT")) {
    double d;
    for (const std::string_view v : h->values) {
      const auto r = std::from_chars(v.data(), v.data() + v.size(), d);
      if (r.ec != std::errc() || r.ptr != v.data() + v.size() || !std::isfinite(d))
        throw InputError(path, at(h->line), "VIEWPOINT value " + Quote(v) + " is not a finite number");
    }
    if (h->values.size() != 7) throw InputError(path, at(h->line), "VIEWPOINT must have 7 values (tx ty tz qw qx qy qz)");
  }

  // Fields: FIELDS, SIZE, TYPE and COUNT (default 1 each) of equal length.
  const PcdHeaderLine& fields = require("FIELDS");
  const PcdHeaderLine& sizes = require("SIZE");
  const PcdHeaderLine& types = require("TYPE");
  const PcdHeaderLine* counts = get("COUNT");
  const size_t nf = fields.values.size();
  if (nf == 0) throw InputError(path, at(fields.line), "FIELDS lists no fields");
  for (const PcdHeaderLine* h : {&sizes, &types, counts})
    if (h && h->values.size() != nf)
      throw InputError(path, at(h->line),
                       (h == &sizes ? "SIZE" : h == &types ? "TYPE" : "COUNT") + std::string(" has ") +
                           std::to_string(h->values.size()) + " values, FIELDS has " + std::to_string(nf));
  PointLayout layout;
  std::vector<ScalarType> field_type(nf);
  std::vector<uint64_t> field_count(nf, 1), field_offset(nf);
  uint64_t point_step = 0, values_per_point = 0;
  for (size_t f = 0; f < nf; ++f) {
    const std::string_view name = fields.values[f];
    uint64_t size = 0;
    if (!ParseU64(sizes.values[f], &size) || (size != 1 && size != 2 && size != 4 && size != 8))
      throw InputError(path, at(sizes.line), "SIZE of field " + Quote(name) + " is " + Quote(sizes.values[f]) + ", expected 1, 2, 4 or 8");
    const std::string_view type = types.values[f];
    if (type != "F" && type != "U" && type != "I")
      throw InputError(path, at(types.line), "TYPE of field " + Quote(name) + " is " + Quote(type) + ", expected F, U or I");
    if (type == "F" && size != 4 && size != 8)
      throw InputError(path, at(types.line), "field " + Quote(name) + " has TYPE F and SIZE " + std::to_string(size) + ", expected SIZE 4 or 8");
    field_type[f] = {type[0], static_cast<unsigned char>(size)};
    if (counts && (!ParseU64(counts->values[f], &field_count[f]) || field_count[f] == 0 || field_count[f] > UINT32_MAX))
      throw InputError(path, at(counts->line), "COUNT of field " + Quote(name) + " is " + Quote(counts->values[f]) + ", expected an integer >= 1");
    field_offset[f] = point_step;
    uint64_t bytes = 0;
    if (MulOverflows(size, field_count[f], &bytes) || AddOverflows(point_step, bytes, &point_step) ||
        AddOverflows(values_per_point, field_count[f], &values_per_point))
      throw InputError(path, at(fields.line), "fields too large (point size overflows 64 bits)");
    const int k = SlotOf(name);
    if (k < 0) continue;
    Slot& s = layout.slot[k];
    if (s.present) throw InputError(path, at(fields.line), "field " + Quote(name) + " is listed twice in FIELDS");
    if (k < 3 && type != "F")
      throw InputError(path, at(types.line), "field " + Quote(name) + " has TYPE " + std::string(type) + ", expected F (float)");
    if (field_count[f] != 1)
      throw InputError(path, at(counts->line), "field " + Quote(name) + " has COUNT " + std::to_string(field_count[f]) + ", expected 1");
    s.present = true;
    s.offset = field_offset[f];
    s.token = values_per_point - 1;
    s.type = field_type[f];
  }
  for (int k = 0; k < 3; ++k)
    if (!layout.slot[k].present)
      throw InputError(path, at(fields.line), std::string("PCD has no field ") + kSlotNames[k] + " (needs x y z, intensity optional)");

  // Size: WIDTH * HEIGHT (default 1) == POINTS.
  const uint64_t width = single_u64(require("WIDTH"), "WIDTH");
  const PcdHeaderLine* height_line = get("HEIGHT");
  const uint64_t height = height_line ? single_u64(*height_line, "HEIGHT") : 1;
  const PcdHeaderLine& points_line = require("POINTS");
  const uint64_t points = single_u64(points_line, "POINTS");
  uint64_t wh = 0;
  if (MulOverflows(width, height, &wh) || wh != points)
    throw InputError(path, at(points_line.line),
                     "POINTS " + std::to_string(points) + " is not WIDTH " + std::to_string(width) + " x HEIGHT " + std::to_string(height));
  if (points == 0) throw InputError(path, at(points_line.line), "PCD file has no points (POINTS 0)");

  const PcdHeaderLine& data = require("DATA");
  const std::string_view mode = data.values.size() == 1 ? data.values[0] : std::string_view();
  const std::string byte_at = "byte " + std::to_string(data_offset);
  const uint64_t available = buf.size() - data_offset;
  LidarCloud cloud;
  if (mode == "ascii") {
    std::vector<ScalarType> value_type;
    uint64_t min_bytes = 0;  // bound the per-value table by the file first
    if (MulOverflows(points, values_per_point, &min_bytes) || min_bytes > available)
      throw InputError(path, at(data_line + 1),
                       "POINTS " + std::to_string(points) + " with " + std::to_string(values_per_point) +
                           " values each cannot fit in the " + std::to_string(available) + " bytes of ascii data");
    value_type.reserve(static_cast<size_t>(values_per_point));
    for (size_t f = 0; f < nf; ++f) value_type.insert(value_type.end(), static_cast<size_t>(field_count[f]), field_type[f]);
    cloud = ReadAsciiRecords(path, buf, data_offset, data_line, points, value_type, layout, false, "POINTS");
  } else if (mode == "binary") {
    uint64_t need = 0;
    if (MulOverflows(points, point_step, &need) || need > available)
      throw InputError(path, byte_at,
                       "binary data has " + std::to_string(available) + " bytes, POINTS " + std::to_string(points) +
                           " x " + std::to_string(point_step) + " bytes per point needs more");
    cloud.resize(static_cast<size_t>(points));
    const char* base = buf.data() + data_offset;
    for (size_t i = 0; i < cloud.size(); ++i) cloud[i] = layout.Binary(base + i * point_step, false);
  } else if (mode == "binary_compressed") {
    // uint32 compressed size, uint32 uncompressed size, LZF data of the
    // fields one after the other (all points' x, then all y, ...).
    if (available < 8) throw InputError(path, byte_at, "binary_compressed data has no 8-byte size header");
    const uint64_t compressed = ReadU32Le(buf.data() + data_offset), uncompressed = ReadU32Le(buf.data() + data_offset + 4);
    if (compressed > available - 8)
      throw InputError(path, byte_at,
                       "binary_compressed size " + std::to_string(compressed) + " bytes exceeds the " +
                           std::to_string(available - 8) + " bytes in the file");
    uint64_t need = 0;
    if (MulOverflows(points, point_step, &need) || need != uncompressed)
      throw InputError(path, byte_at,
                       "binary_compressed uncompressed size " + std::to_string(uncompressed) + " bytes is not POINTS " +
                           std::to_string(points) + " x " + std::to_string(point_step) + " bytes per point");
    if (need > kLzfMaxExpansion * compressed)
      throw InputError(path, byte_at,
                       "binary_compressed: " + std::to_string(compressed) + " compressed bytes cannot hold " +
                           std::to_string(need) + " bytes of points");
    std::vector<unsigned char> raw(static_cast<size_t>(need));
    if (!LzfDecompress(reinterpret_cast<const unsigned char*>(buf.data() + data_offset + 8), static_cast<size_t>(compressed),
                       raw.data(), raw.size()))
      throw InputError(path, "byte " + std::to_string(data_offset + 8), "binary_compressed: corrupt LZF data");
    cloud.resize(static_cast<size_t>(points));
    for (size_t i = 0; i < cloud.size(); ++i) {
      float v[4] = {0, 0, 0, 0};
      for (int k = 0; k < 4; ++k) {
        const Slot& s = layout.slot[k];  // field block at offset * points, COUNT 1
        if (s.present)
          v[k] = BinaryValue(reinterpret_cast<const char*>(raw.data()) + s.offset * points + i * s.type.size, s.type, false);
      }
      cloud[i] = {v[0], v[1], v[2], v[3]};
    }
  } else {
    throw InputError(path, at(data_line), "DATA must be ascii, binary or binary_compressed");
  }
  CheckFinite(cloud, path);
  return cloud;
}

}  // namespace calica::point_cloud_internal
