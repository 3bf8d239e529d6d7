// Internal to calica_core, not a public header: what calica's own PCD and
// PLY readers share (core/point_cloud_parse.cc), and the two parsers that
// ReadPcd / ReadPly (core/point_cloud_io.cc) run on a file's bytes
// (core/pcd_reader.cc, core/ply_reader.cc).
//
// Hand-written rather than PCL's PCDReader / PLYReader because PCL 1.13's
// readers are not memory-safe on malformed input (found by fuzz/fuzz_pcd and
// fuzz/fuzz_ply under ASan/UBSan):
//  1. out-of-bounds reads: pcl::fromPCLPointCloud2 copies past the end of (or
//     indexes into an empty) data buffer when the data is shorter than the
//     header's layout says: an ASCII PCD, a FIELDS/SIZE/COUNT layout that
//     disagrees with the data, a PLY whose `element vertex N` or properties do
//     not match its data (PLYReader then returns success with no data);
//  2. unbounded allocation: PCDReader::readHeader allocates
//     WIDTH*HEIGHT*point_step bytes straight from the header, unchecked
//     against the file size (a 200-byte file with `SIZE 4 4 4444444444` asks
//     for 24 GB).
// These parsers check the whole header, and that the file holds all the data
// it declares (64-bit products, overflow-checked), before allocating anything
// but the file's own bytes and the points it provably holds (binary: POINTS x
// point_step bytes present; ascii: at least one byte per value present;
// binary_compressed: no more than LZF's 88x expansion of the compressed bytes
// present, and exactly POINTS x point_step). Every failure is
// an InputError naming the line ("line N") or byte offset ("byte N"). PCL's
// writers are still used (core/point_cloud_io.cc): the round-trip tests read
// their output back, an independent check of these readers.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "core/point_cloud_io.h"

namespace calica::point_cloud_internal {

// PCD / PLY bytes (the whole file at path, used for messages only) -> the
// cloud, with the checks and errors of ReadPcd / ReadPly (point_cloud_io.h).
LidarCloud ParsePcd(const std::string& path, const std::string& buf);  // core/pcd_reader.cc
LidarCloud ParsePly(const std::string& path, const std::string& buf);  // core/ply_reader.cc

inline bool IsLittleEndian() {
  const uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

// InputError naming path and the first point with a NaN or Inf.
void CheckFinite(const LidarCloud& cloud, const std::string& path);

inline bool MulOverflows(uint64_t a, uint64_t b, uint64_t* out) { return __builtin_mul_overflow(a, b, out); }
inline bool AddOverflows(uint64_t a, uint64_t b, uint64_t* out) { return __builtin_add_overflow(a, b, out); }

// A header token quoted in a message: at most 40 characters, non-printable
// bytes as '?', so the message stays one readable line.
std::string Quote(std::string_view s);

// Splits a line at blanks into *tokens (reused; views into the line).
void Split(std::string_view line, std::vector<std::string_view>* tokens);

// Lines of a buffer from an offset: without '\n' (a '\r' before it is a blank
// for Split), numbered from 1.
class LineReader {
 public:
  explicit LineReader(std::string_view buf, size_t pos = 0, int line_no = 0) : buf_(buf), pos_(pos), line_no_(line_no) {}
  bool Next(std::string_view* line) {
    if (pos_ >= buf_.size()) return false;
    const size_t end = buf_.find('\n', pos_);
    const size_t stop = end == std::string_view::npos ? buf_.size() : end;
    *line = buf_.substr(pos_, stop - pos_);
    pos_ = end == std::string_view::npos ? buf_.size() : end + 1;
    ++line_no_;
    return true;
  }
  size_t pos() const { return pos_; }  // first byte after the last line read
  int line_no() const { return line_no_; }
  std::string where() const { return "line " + std::to_string(line_no_); }

 private:
  std::string_view buf_;
  size_t pos_;
  int line_no_;
};

// A whole non-empty decimal token -> *out; false otherwise (or on overflow).
bool ParseU64(std::string_view s, uint64_t* out);

// One numeric type of a PCD field or PLY property: kind 'F' (IEEE float),
// 'U' (unsigned) or 'I' (signed integer), size 1, 2, 4 or 8 bytes.
struct ScalarType {
  char kind = 0;
  unsigned char size = 0;
  std::string Name() const { return std::string(1, kind) + std::to_string(size); }
};

// double -> float without UB: out of float's range is +-Inf (rejected later
// as non-finite), NaN stays NaN.
inline float NarrowToFloat(double d) {
  if (std::isnan(d)) return std::numeric_limits<float>::quiet_NaN();
  if (d > std::numeric_limits<float>::max()) return std::numeric_limits<float>::infinity();
  if (d < -std::numeric_limits<float>::max()) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(d);
}

// The value at p (t.size bytes, little-endian unless big_endian) as float.
inline float BinaryValue(const char* p, ScalarType t, bool big_endian) {
  unsigned char b[8];
  std::memcpy(b, p, t.size);
  if (big_endian == IsLittleEndian()) std::reverse(b, b + t.size);
  if (t.kind == 'F') {
    if (t.size == 4) {
      float f;
      std::memcpy(&f, b, 4);
      return f;
    }
    double d;
    std::memcpy(&d, b, 8);
    return NarrowToFloat(d);
  }
  if (t.kind == 'U') {
    switch (t.size) {
      case 1: return static_cast<float>(b[0]);
      case 2: { uint16_t v; std::memcpy(&v, b, 2); return static_cast<float>(v); }
      case 4: { uint32_t v; std::memcpy(&v, b, 4); return static_cast<float>(v); }
      default: { uint64_t v; std::memcpy(&v, b, 8); return static_cast<float>(v); }
    }
  }
  switch (t.size) {
    case 1: { int8_t v; std::memcpy(&v, b, 1); return static_cast<float>(v); }
    case 2: { int16_t v; std::memcpy(&v, b, 2); return static_cast<float>(v); }
    case 4: { int32_t v; std::memcpy(&v, b, 4); return static_cast<float>(v); }
    default: { int64_t v; std::memcpy(&v, b, 8); return static_cast<float>(v); }
  }
}

// One ASCII value of type t (the whole token, locale-independent); false if
// the token is not a number of that type (or an integer out of its range).
// F4 is parsed as float directly (correctly rounded, as PCL's reader does).
bool AsciiValue(std::string_view tok, ScalarType t, float* out);

// Where x, y, z and the optional intensity sit in a record (PCD point / PLY
// vertex): byte offset, type, and index among the record's ASCII values.
struct Slot {
  bool present = false;
  uint64_t offset = 0;
  uint64_t token = 0;
  ScalarType type;
};
struct PointLayout {
  Slot slot[4];  // x, y, z, intensity
  LidarPoint Binary(const char* record, bool big_endian) const {
    float v[4] = {0, 0, 0, 0};
    for (int k = 0; k < 4; ++k)
      if (slot[k].present) v[k] = BinaryValue(record + slot[k].offset, slot[k].type, big_endian);
    return {v[0], v[1], v[2], v[3]};
  }
};
inline constexpr const char* kSlotNames[4] = {"x", "y", "z", "intensity"};

// The slot (0..3) of a field / property name, -1 for none of x y z intensity.
int SlotOf(std::string_view name);

// The ASCII data of a PCD or PLY: n records, one a line (blank lines
// skipped), each with exactly types.size() values, starting at buf[pos] on
// line line_no + 1. types[j] is the type of value j; values outside the
// layout are checked for type and dropped. Lines after the n-th are left to
// the caller when more_may_follow, else an error.
LidarCloud ReadAsciiRecords(const std::string& path, std::string_view buf, size_t pos, int line_no, uint64_t n,
                            const std::vector<ScalarType>& types, const PointLayout& layout, bool more_may_follow,
                            const char* what);

}  // namespace calica::point_cloud_internal
