#include "core/exr_header.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/calibration.h"
#include "core/error.h"

namespace calica {

namespace {

constexpr uint32_t kExrMagic = 20000630;
constexpr uint32_t kTiledFlag = 0x200, kLongNamesFlag = 0x400, kDeepFlag = 0x800, kMultipartFlag = 0x1000;
constexpr int kMaxAttributesPerHeader = 10000;  // OpenEXR's own files carry < 100

uint32_t LittleEndian32(const unsigned char* b) {
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}

// Scan lines per chunk of each compression (OpenEXR file layout): NONE, RLE,
// ZIPS 1; ZIP, PXR24 16; PIZ, B44, B44A, DWAA 32; DWAB 256. 0: unknown.
int LinesPerChunk(int compression) {
  switch (compression) {
    case 0: case 1: case 2: return 1;
    case 3: case 5: return 16;
    case 4: case 6: case 7: case 8: return 32;
    case 9: return 256;
    default: return 0;
  }
}

// The value size of OpenEXR's fixed-size attribute types: OpenEXR reads that
// many bytes whatever size the file declares, so a declared size that
// differs would make its parse and this walk part ways. 0: variable size.
int FixedSize(const std::string& type) {
  static const std::pair<const char*, int> kSizes[] = {
      {"int", 4},       {"float", 4},   {"double", 8},   {"compression", 1}, {"lineOrder", 1}, {"envmap", 1},
      {"deepImageState", 1}, {"box2i", 16}, {"box2f", 16}, {"v2i", 8},     {"v2f", 8},      {"v2d", 16},
      {"v3i", 12},      {"v3f", 12},    {"v3d", 24},     {"m33f", 36},       {"m33d", 72},     {"m44f", 64},
      {"m44d", 128},    {"rational", 8}, {"timecode", 8}, {"keycode", 28},   {"chromaticities", 32}, {"tiledesc", 9}};
  for (const auto& [name, size] : kSizes)
    if (type == name) return size;
  return 0;
}

[[noreturn]] void Fail(const std::string& path, uint64_t byte, const std::string& why) {
  throw InputError(path, "", "not a readable EXR file: " + why + " (byte " + std::to_string(byte) + ")");
}

}  // namespace

void CheckExrHeaderBounds(const std::string& path) {
  std::error_code ec;
  const uint64_t file_bytes = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path, "", "not a readable file");
  std::ifstream in(path, std::ios::binary);
  unsigned char start[8];
  if (file_bytes < 8 || !in.read(reinterpret_cast<char*>(start), 8)) Fail(path, 0, "too short");
  if (LittleEndian32(start) != kExrMagic) Fail(path, 0, "bad magic number");
  const uint32_t flags = LittleEndian32(start + 4);
  if (flags & (kTiledFlag | kDeepFlag | kMultipartFlag))
    Fail(path, 4, "only single-part scan-line images are read (tiled, deep or multi-part file)");
  const size_t max_name = (flags & kLongNamesFlag) ? 255 : 31;
  uint64_t pos = 8;
  // A null-terminated string of at most `max` bytes; empty at the header's end.
  auto read_string = [&](size_t max, const char* what) {
    std::string s;
    for (;;) {
      const int c = in.get();
      if (c == EOF) Fail(path, pos, std::string("the header ends inside an attribute ") + what);
      ++pos;
      if (c == 0) return s;
      if (s.size() == max) Fail(path, pos, std::string("attribute ") + what + " too long");
      s.push_back(static_cast<char>(c));
    }
  };
  auto read_bytes = [&](unsigned char* out, size_t n, const char* what) {
    if (!in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n))) Fail(path, pos, std::string("the file ends inside ") + what);
    pos += n;
  };
  int64_t x_min = 0, x_max = 0, y_min = 0, y_max = -1;
  int compression = -1;
  for (int attributes = 0;; ++attributes) {
    const std::string name = read_string(max_name, "name");
    if (name.empty()) break;
    if (attributes == kMaxAttributesPerHeader) Fail(path, pos, "too many attributes");
    const std::string type = read_string(max_name, "type");
    unsigned char size_bytes[4];
    read_bytes(size_bytes, 4, "an attribute size");
    const int32_t size = static_cast<int32_t>(LittleEndian32(size_bytes));
    if (size < 0 || static_cast<uint64_t>(size) > file_bytes - pos)
      Fail(path, pos - 4, "attribute '" + name + "' declares " + std::to_string(size) + " bytes, more than the file holds");
    if (const int fixed = FixedSize(type); fixed > 0 && size != fixed)
      Fail(path, pos - 4, "attribute '" + name + "' of type " + type + " declares " + std::to_string(size) + " bytes, not " +
                              std::to_string(fixed));
    if (name == "dataWindow" && type == "box2i" && size == 16) {
      unsigned char box[16];
      read_bytes(box, 16, "dataWindow");
      x_min = static_cast<int32_t>(LittleEndian32(box));
      y_min = static_cast<int32_t>(LittleEndian32(box + 4));
      x_max = static_cast<int32_t>(LittleEndian32(box + 8));
      y_max = static_cast<int32_t>(LittleEndian32(box + 12));
    } else if (name == "compression" && type == "compression" && size == 1) {
      unsigned char c;
      read_bytes(&c, 1, "compression");
      compression = c;
    } else {
      in.seekg(size, std::ios::cur);
      pos += static_cast<uint64_t>(size);
    }
  }
  // The line offset table: one uint64 per chunk of LinesPerChunk rows; each
  // chunk (int32 y, int32 size, data) must lie inside the file, or OpenEXR
  // allocates the size it declares before reading it.
  const int lines = LinesPerChunk(compression);
  if (lines == 0 || y_max < y_min || x_max < x_min) Fail(path, pos, "no valid dataWindow / compression in the header");
  // OpenEXR sizes its decompression buffers from the data window before it
  // reads a chunk (a 619-byte file made it allocate 2.2 GB; fuzz_exr): the
  // window's sides are bounded like every image calica reads.
  if (int64_t(x_max) - x_min + 1 > kMaxImageSidePx || int64_t(y_max) - y_min + 1 > kMaxImageSidePx)
    Fail(path, pos, "the dataWindow is " + std::to_string(int64_t(x_max) - x_min + 1) + "x" + std::to_string(int64_t(y_max) - y_min + 1) +
                        " px, more than " + std::to_string(kMaxImageSidePx) + " a side");
  const uint64_t chunks = static_cast<uint64_t>((y_max - y_min) / lines + 1);
  if (chunks > (file_bytes - pos) / 8) Fail(path, pos, "the line offset table of " + std::to_string(chunks) + " chunks does not fit in the file");
  std::vector<uint64_t> offsets(chunks);
  for (uint64_t& o : offsets) {
    unsigned char b[8];
    read_bytes(b, 8, "the line offset table");
    o = uint64_t(LittleEndian32(b)) | uint64_t(LittleEndian32(b + 4)) << 32;
  }
  for (const uint64_t o : offsets) {
    if (o < pos || o > file_bytes - 8) Fail(path, pos, "a line offset points outside the file");
    unsigned char chunk[8];
    in.seekg(static_cast<std::streamoff>(o));
    if (!in.read(reinterpret_cast<char*>(chunk), 8)) Fail(path, o, "cannot read a chunk header");
    const int32_t size = static_cast<int32_t>(LittleEndian32(chunk + 4));
    if (size < 0 || static_cast<uint64_t>(size) > file_bytes - o - 8)
      Fail(path, o + 4, "a chunk declares " + std::to_string(size) + " bytes, more than the file holds");
  }
}

}  // namespace calica
