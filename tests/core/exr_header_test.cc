// The EXR header bounds check (core/exr_header.h) on files OpenEXR wrote and
// on those same files with an attribute size raised past the end of the file
// (the fuzz_exr finding: OpenEXR 3.1 would allocate the declared size first).
#include "core/calibration.h"
#include "core/exr_header.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/image_io.h"
#include "tests/core/temp_dir.h"

namespace calica {
namespace {

std::string Slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string WriteSmallExr(const testing_util::TempDir& dir) {
  ExrImage image;
  image.width = 4;
  image.height = 3;
  image.channels["Y"] = cv::Mat(3, 4, CV_32F, cv::Scalar(2.5f));
  image.strings["note"] = "calica";
  const std::string p = dir / "a.exr";
  WriteExr(p, image);
  return p;
}

TEST(ExrHeader, FilesOpenExrWrotePass) {
  const testing_util::TempDir dir("calica_exr_");
  const std::string p = WriteSmallExr(dir);
  EXPECT_NO_THROW(CheckExrHeaderBounds(p));
  EXPECT_NO_THROW(ReadExr(p));
}

TEST(ExrHeader, AnAttributeLargerThanTheFileIsRejectedBeforeOpenExrReadsIt) {
  const testing_util::TempDir dir("calica_exr_");
  std::string bytes = Slurp(WriteSmallExr(dir));
  // The first attribute: name\0 type\0 size. Its size field follows the
  // second NUL after byte 8.
  size_t pos = bytes.find('\0', 8);
  pos = bytes.find('\0', pos + 1) + 1;
  const std::string bad = dir / "bad.exr";
  for (const uint32_t size : {0x7fffffffu, 0xffffffffu, static_cast<uint32_t>(bytes.size())}) {
    std::memcpy(&bytes[pos], &size, 4);  // little-endian host (x86)
    std::ofstream(bad, std::ios::binary) << bytes;
    try {
      CheckExrHeaderBounds(bad);
      FAIL() << "size " << size << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(bad + ": not a readable EXR file: attribute", 0), 0u) << e.what();
      EXPECT_NE(std::string(e.what()).find("(byte " + std::to_string(pos) + ")"), std::string::npos) << e.what();
    }
    EXPECT_THROW(ReadExr(bad), InputError);
  }
}

// OpenEXR reads a fixed-size type's own size whatever the file declares, so
// a box2i declaring 7 bytes made its parse and the walk part ways (fuzz_exr:
// it then read a 1.9 GB size from the middle of another attribute).
TEST(ExrHeader, AFixedSizeTypeWithAnotherSizeIsRejected) {
  const testing_util::TempDir dir("calica_exr_");
  std::string bytes = Slurp(WriteSmallExr(dir));
  const std::string key("dataWindow\0box2i\0", 17);
  const size_t pos = bytes.find(key) + key.size();
  ASSERT_NE(bytes.find(key), std::string::npos);
  const uint32_t seven = 7;
  std::memcpy(&bytes[pos], &seven, 4);
  const std::string bad = dir / "box.exr";
  std::ofstream(bad, std::ios::binary) << bytes;
  try {
    CheckExrHeaderBounds(bad);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("attribute 'dataWindow' of type box2i declares 7 bytes, not 16"), std::string::npos)
        << e.what();
  }
}

// fuzz_exr: a 619-byte file whose data window was millions of pixels wide
// made OpenEXR size its decompression buffer at 2.2 GB before reading a
// chunk. The window's sides are bounded like every image (kMaxImageSidePx).
TEST(ExrHeader, ADataWindowWiderThanAnyImageIsRejected) {
  const testing_util::TempDir dir("calica_exr_");
  std::string bytes = Slurp(WriteSmallExr(dir));
  const std::string key("dataWindow\0box2i\0", 17);
  ASSERT_NE(bytes.find(key), std::string::npos);
  const size_t box = bytes.find(key) + key.size() + 4;  // after the int32 size: xMin, yMin, xMax, yMax
  const int32_t x_max = kMaxImageSidePx;                 // xMin 0: one pixel too wide
  std::memcpy(&bytes[box + 8], &x_max, 4);
  const std::string bad = dir / "wide.exr";
  std::ofstream(bad, std::ios::binary) << bytes;
  try {
    CheckExrHeaderBounds(bad);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the dataWindow is 16385x3 px, more than 16384 a side"), std::string::npos) << e.what();
  }
  // The window of a file OpenEXR wrote stays accepted.
  EXPECT_NO_THROW(CheckExrHeaderBounds(WriteSmallExr(dir)));
}

TEST(ExrHeader, TruncatedAndForeignFilesAreRejected) {
  const testing_util::TempDir dir("calica_exr_");
  const std::string bytes = Slurp(WriteSmallExr(dir));
  const std::string p = dir / "t.exr";
  for (const size_t n : {0ul, 5ul, 12ul, 40ul}) {
    std::ofstream(p, std::ios::binary) << bytes.substr(0, n);
    EXPECT_THROW(CheckExrHeaderBounds(p), InputError) << n;
  }
  std::ofstream(p, std::ios::binary) << "\x89PNG\r\n\x1a\n0000";
  EXPECT_THROW(CheckExrHeaderBounds(p), InputError);
}

}  // namespace
}  // namespace calica
