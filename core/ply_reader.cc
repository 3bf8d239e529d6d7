// calica's own PLY reader: ParsePly (point_cloud_parse.h).
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/point_cloud_parse.h"

namespace calica::point_cloud_internal {

namespace {

bool PlyType(std::string_view name, ScalarType* t) {
  static const std::pair<const char*, ScalarType> kTypes[] = {
      {"char", {'I', 1}},  {"int8", {'I', 1}},   {"uchar", {'U', 1}},  {"uint8", {'U', 1}},
      {"short", {'I', 2}}, {"int16", {'I', 2}},  {"ushort", {'U', 2}}, {"uint16", {'U', 2}},
      {"int", {'I', 4}},   {"int32", {'I', 4}},  {"uint", {'U', 4}},   {"uint32", {'U', 4}},
      {"float", {'F', 4}}, {"float32", {'F', 4}}, {"double", {'F', 8}}, {"float64", {'F', 8}}};
  for (const auto& [n, type] : kTypes)
    if (name == n) return *t = type, true;
  return false;
}

}  // namespace

LidarCloud ParsePly(const std::string& path, const std::string& buf) {
  LineReader lines(buf);
  std::string_view line;
  std::vector<std::string_view> tok;
  if (!lines.Next(&line) || (Split(line, &tok), tok.size() != 1 || tok[0] != "ply"))
    throw InputError(path, "line 1", "not a PLY file (the first line is not 'ply')");
  enum Format { kNone, kAscii, kLittle, kBig } format = kNone;
  bool in_vertex = false, vertex_done = false, other_element = false;
  uint64_t vertices = 0, stride = 0;
  int vertex_line = 0;
  std::vector<ScalarType> vertex_types;
  PointLayout layout;
  while (true) {
    if (!lines.Next(&line)) throw InputError(path, lines.where(), "PLY header ends without an end_header line");
    Split(line, &tok);
    if (tok.empty()) continue;
    const std::string_view key = tok[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "end_header") {
      if (tok.size() != 1) throw InputError(path, lines.where(), "end_header takes no values");
      break;
    }
    if (key == "format") {
      if (format != kNone) throw InputError(path, lines.where(), "duplicate format line");
      if (tok.size() != 3 || tok[2] != "1.0")
        throw InputError(path, lines.where(), "format must be 'format ascii|binary_little_endian|binary_big_endian 1.0'");
      format = tok[1] == "ascii" ? kAscii : tok[1] == "binary_little_endian" ? kLittle : tok[1] == "binary_big_endian" ? kBig : kNone;
      if (format == kNone) throw InputError(path, lines.where(), "unknown PLY format " + Quote(tok[1]));
      continue;
    }
    if (format == kNone) throw InputError(path, lines.where(), "PLY header needs the format line before " + Quote(key));
    if (key == "element") {
      uint64_t count = 0;
      if (tok.size() != 3 || !ParseU64(tok[2], &count))
        throw InputError(path, lines.where(), "element must be 'element NAME COUNT' with COUNT a non-negative integer");
      if (in_vertex) vertex_done = true;
      in_vertex = false;
      if (tok[1] == "vertex") {
        if (vertex_done) throw InputError(path, lines.where(), "duplicate element vertex");
        if (other_element)
          throw InputError(path, lines.where(), "element vertex must be the first element (elements before it are not supported)");
        in_vertex = true;
        vertices = count;
        vertex_line = lines.line_no();
      } else {
        other_element = true;  // e.g. face: allowed after vertex, ignored
      }
      continue;
    }
    if (key == "property") {
      if (!in_vertex && !other_element) throw InputError(path, lines.where(), "property before any element");
      ScalarType type;
      if (tok.size() >= 2 && tok[1] == "list") {
        ScalarType count_type, item_type;
        if (tok.size() != 5 || !PlyType(tok[2], &count_type) || !PlyType(tok[3], &item_type))
          throw InputError(path, lines.where(), "property list must be 'property list COUNT_TYPE ITEM_TYPE NAME'");
        if (in_vertex) throw InputError(path, lines.where(), "list property " + Quote(tok[4]) + " in element vertex is not supported");
        continue;
      }
      if (tok.size() != 3 || !PlyType(tok[1], &type))
        throw InputError(path, lines.where(),
                         "property must be 'property TYPE NAME' with TYPE char, uchar, short, ushort, int, uint, float, "
                         "double (or int8 ... float64)");
      if (!in_vertex) continue;
      const int k = SlotOf(tok[2]);
      if (k >= 0) {
        Slot& s = layout.slot[k];
        if (s.present) throw InputError(path, lines.where(), "vertex property " + Quote(tok[2]) + " is declared twice");
        if (k < 3 && type.kind != 'F')
          throw InputError(path, lines.where(), "vertex property " + Quote(tok[2]) + " must be float or double");
        s.present = true;
        s.offset = stride;
        s.token = vertex_types.size();
        s.type = type;
      }
      stride += static_cast<uint64_t>(type.size);  // <= 8 per header line: no overflow
      vertex_types.push_back(type);
      continue;
    }
    throw InputError(path, lines.where(), "unknown PLY header line " + Quote(key));
  }
  if (vertex_line == 0) throw InputError(path, lines.where(), "PLY has no element vertex");
  for (int k = 0; k < 3; ++k)
    if (!layout.slot[k].present)
      throw InputError(path, "line " + std::to_string(vertex_line),
                       std::string("element vertex has no property ") + kSlotNames[k] + " (needs x y z, intensity optional)");
  const size_t data_offset = lines.pos();
  const uint64_t available = buf.size() - data_offset;
  LidarCloud cloud;
  if (format == kAscii) {
    cloud = ReadAsciiRecords(path, buf, data_offset, lines.line_no(), vertices, vertex_types, layout, true, "element vertex");
  } else {
    uint64_t need = 0;
    if (MulOverflows(vertices, stride, &need) || need > available)
      throw InputError(path, "byte " + std::to_string(data_offset),
                       "binary data has " + std::to_string(available) + " bytes, element vertex " + std::to_string(vertices) +
                           " x " + std::to_string(stride) + " bytes per vertex needs more");
    cloud.resize(static_cast<size_t>(vertices));
    const char* base = buf.data() + data_offset;
    for (size_t i = 0; i < cloud.size(); ++i) cloud[i] = layout.Binary(base + i * stride, format == kBig);
  }
  CheckFinite(cloud, path);
  return cloud;
}

}  // namespace calica::point_cloud_internal
