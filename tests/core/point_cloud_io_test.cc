// calica's own PCD / PLY readers (core/pcd_reader.cc, core/ply_reader.cc): hand-written
// files with known values in every supported layout, and malformed input
// (the fuzzers' reproducers and equivalent hand-made headers) that
// must give one InputError naming the file and line/byte, never a crash or
// an allocation the file does not justify. The round trip through PCL's
// writers is in io_roundtrip_test.cc.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/point_cloud_io.h"
#include "tests/core/error_of.h"
#include "tests/core/temp_dir.h"

namespace calica {
namespace {

using namespace std::string_literals;

struct TempDir : testing_util::TempDir {
  TempDir() : testing_util::TempDir("calica_pcio_") {}
};

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

using testing_util::ErrorOf;

// Writes bytes to dir/name and reads it through ReadPointCloud (dispatch on
// the extension, as the app does); returns the error message without the path
// prefix, and checks that the message names the file and is one line.
struct Files {
  TempDir dir;
  std::string Error(const std::string& name, const std::string& bytes) {
    const std::string path = dir / name;
    WriteBytes(path, bytes);
    const std::string e = ErrorOf([&] { ReadPointCloud(path); });
    EXPECT_EQ(e.rfind(path + ":", 0), 0u) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    return e.rfind(path + ":", 0) == 0 ? e.substr(path.size() + 1) : e;
  }
  LidarCloud Read(const std::string& name, const std::string& bytes) {
    const std::string path = dir / name;
    WriteBytes(path, bytes);
    return ReadPointCloud(path);
  }
};

template <typename T>
std::string Bytes(T v, bool big_endian = false) {
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &v, sizeof(T));
  const uint16_t one = 1;
  unsigned char host_le;
  std::memcpy(&host_le, &one, 1);
  if (big_endian == (host_le == 1)) std::reverse(s.begin(), s.end());
  return s;
}

void ExpectPoint(const LidarPoint& p, float x, float y, float z, float r) {
  EXPECT_EQ(p.x, x);
  EXPECT_EQ(p.y, y);
  EXPECT_EQ(p.z, z);
  EXPECT_EQ(p.reflectance, r);
}

const std::string kPcdHead =
    "VERSION 0.7\n"
    "FIELDS x y z intensity\n"
    "SIZE 4 4 4 4\n"
    "TYPE F F F F\n"
    "COUNT 1 1 1 1\n";

// ---------------------------------------------------------------------------
// Valid files

TEST(PointCloudIo, AsciiPcdReadsKnownValues) {
  Files f;
  // Fields in another order, an extra COUNT-3 field, a U1 intensity, an F8 z,
  // comments, CRLF line ends, a blank line, '+' and exponents.
  const std::string pcd =
      "# .PCD v0.7 - Point Cloud Data file format\r\n"
      "VERSION 0.7\r\n"
      "FIELDS intensity normal z x y\r\n"
      "SIZE 1 4 8 4 4\r\n"
      "TYPE U F F F F\r\n"
      "COUNT 1 3 1 1 1\r\n"
      "WIDTH 2\r\n"
      "HEIGHT 2\r\n"
      "# a comment in the header\r\n"
      "VIEWPOINT 0 0 0 1 0 0 0\r\n"
      "POINTS 4\r\n"
      "DATA ascii\r\n"
      "255 0 0 1 2.5 1.25 -3\r\n"
      "0 nan nan nan -0.5 +7 1e-3\r\n"
      "\r\n"
      "17 1 2 3 100 -1.5e2 0.1\r\n"
      "1\t0 0 0 0.0 3.4028234e38 -3.4028234e38\r\n";
  const LidarCloud c = f.Read("a.pcd", pcd);
  ASSERT_EQ(c.size(), 4u);
  ExpectPoint(c[0], 1.25f, -3.0f, 2.5f, 255.0f);
  ExpectPoint(c[1], 7.0f, 1e-3f, -0.5f, 0.0f);
  ExpectPoint(c[2], -150.0f, 0.1f, 100.0f, 17.0f);
  ExpectPoint(c[3], 3.4028234e38f, -3.4028234e38f, 0.0f, 1.0f);
  // No intensity field: reflectance 0 (as PCL's PointXYZI default).
  const LidarCloud xyz = f.Read("xyz.pcd",
                                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6");
  ASSERT_EQ(xyz.size(), 2u);
  ExpectPoint(xyz[1], 4, 5, 6, 0);
}

TEST(PointCloudIo, BinaryPcdWithMixedTypesAndPadding) {
  Files f;
  std::string pcd =
      "VERSION 0.7\n"
      "FIELDS _ y intensity z x\n"
      "SIZE 1 4 2 8 4\n"
      "TYPE U F I F F\n"
      "COUNT 3 1 1 1 1\n"
      "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\n";
  pcd += std::string(3, '\x7f') + Bytes(2.0f) + Bytes(int16_t(-300)) + Bytes(0.1) + Bytes(-1.0f);
  pcd += std::string(3, '\0') + Bytes(-0.25f) + Bytes(int16_t(7)) + Bytes(1e300) + Bytes(5.0f);
  // Point 1's z (1e300) is no float: an error naming the point.
  EXPECT_EQ(f.Error("inf.pcd", pcd), "point 1: non-finite value (NaN or Inf) in point 1");
  pcd.replace(pcd.size() - 12, 8, Bytes(-8.5));
  pcd += "trailing bytes are ignored";
  const LidarCloud c = f.Read("b.pcd", pcd);
  ASSERT_EQ(c.size(), 2u);
  ExpectPoint(c[0], -1.0f, 2.0f, static_cast<float>(0.1), -300.0f);
  ExpectPoint(c[1], 5.0f, -0.25f, -8.5f, 7.0f);
}

TEST(PointCloudIo, BinaryCompressedPcdWrittenByPcl) {
  Files f;
  // pcl::PCDWriter::writeBinaryCompressed (PCL 1.13) of three PointXYZI.
  const std::string head_and_data =
    "# .PCD v0.7 - Point Cloud Data file format\n"
    "VERSION 0.7\n"
    "FIELDS x y z intensity\n"
    "SIZE 4 4 4 4\n"
    "TYPE F F F F\n"
    "COUNT 1 1 1 1\n"
    "WIDTH 3\n"
    "HEIGHT 1\n"
    "VIEWPOINT 0 0 0 1 0 0 0\n"
    "POINTS 3\n"
    "DATA binary_compressed\n"
    "*\000\000\0000\000\000\000\006\000\000\000\?\000\000\300 \003\002 @\000`\000\001\200\277 \006"
    "\000\300 \003@\000 \023\000\200 \003@\000\001\200> \005\000\?"s;
  const LidarCloud c = f.Read("c.pcd", head_and_data);
  ASSERT_EQ(c.size(), 3u);
  ExpectPoint(c[0], 0.5f, 0.0f, 0.0f, 0.0f);
  ExpectPoint(c[1], 1.5f, -1.0f, 2.0f, 0.25f);
  ExpectPoint(c[2], 2.5f, -2.0f, 4.0f, 0.5f);
  const size_t data = head_and_data.find("binary_compressed\n") + 18;
  const std::string head = head_and_data.substr(0, data), sizes = head_and_data.substr(data, 8),
                    lzf = head_and_data.substr(data + 8);
  const std::string at = "byte " + std::to_string(data) + ": ";
  EXPECT_EQ(f.Error("cut.pcd", head + sizes + lzf.substr(0, lzf.size() - 1)),
            at + "binary_compressed size 42 bytes exceeds the 41 bytes in the file");
  EXPECT_EQ(f.Error("nosize.pcd", head + "\x2a"), at + "binary_compressed data has no 8-byte size header");
  EXPECT_EQ(f.Error("usize.pcd", head + Bytes(uint32_t(42)) + Bytes(uint32_t(0xfffffff0)) + lzf),
            at + "binary_compressed uncompressed size 4294967280 bytes is not POINTS 3 x 16 bytes per point");
  std::string many = head;  // POINTS 300000 from 42 bytes: more than LZF can expand to
  many.replace(many.find("WIDTH 3"), 7, "WIDTH 300000").replace(many.find("POINTS 3"), 8, "POINTS 300000");
  EXPECT_EQ(f.Error("ratio.pcd", many + Bytes(uint32_t(42)) + Bytes(uint32_t(4800000)) + lzf),
            "byte " + std::to_string(data + 10) + ": binary_compressed: 42 compressed bytes cannot hold 4800000 bytes of points");
  std::string bad = lzf;
  bad[0] = '\xff';  // a back reference before the start of the output
  EXPECT_EQ(f.Error("lzf.pcd", head + sizes + bad), "byte " + std::to_string(data + 8) + ": binary_compressed: corrupt LZF data");
}

TEST(PointCloudIo, AsciiPlyReadsKnownValues) {
  Files f;
  // double x, uchar intensity, an extra property, a face element after vertex.
  const std::string ply =
      "ply\n"
      "format ascii 1.0\n"
      "comment hand-written\n"
      "obj_info whatever\n"
      "element vertex 3\n"
      "property double x\n"
      "property float32 y\n"
      "property uint8 intensity\n"
      "property int16 label\n"
      "property float z\n"
      "element face 1\n"
      "property list uchar int vertex_indices\n"
      "end_header\n"
      "0.5 -1 200 -7 3\n"
      "1e2 2.25 0 32767 -4\n"
      "\n"
      "-0.125 0 1 -32768 1e-3\n"
      "3 0 1 2\n";
  const LidarCloud c = f.Read("a.ply", ply);
  ASSERT_EQ(c.size(), 3u);
  ExpectPoint(c[0], 0.5f, -1.0f, 3.0f, 200.0f);
  ExpectPoint(c[1], 100.0f, 2.25f, -4.0f, 0.0f);
  ExpectPoint(c[2], -0.125f, 0.0f, 1e-3f, 1.0f);
  // Without intensity: reflectance 0; "scalar_intensity" is not intensity
  // (neither for PCL's reader).
  const LidarCloud s = f.Read("s.ply",
                              "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                              "property float z\nproperty float scalar_intensity\nend_header\n1 2 3 0.5\n");
  ASSERT_EQ(s.size(), 1u);
  ExpectPoint(s[0], 1, 2, 3, 0);
}

TEST(PointCloudIo, BinaryPlyBothEndiannesses) {
  Files f;
  for (const bool big : {false, true}) {
    SCOPED_TRACE(big);
    std::string ply = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                      " 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty double z\n"
                      "property ushort intensity\nproperty char pad\nelement face 0\n"
                      "property list uchar int vertex_indices\nend_header\n";
    ply += Bytes(1.5f, big) + Bytes(-2.0f, big) + Bytes(0.1, big) + Bytes(uint16_t(65535), big) + "\x80";
    ply += Bytes(0.0f, big) + Bytes(1e-7f, big) + Bytes(-3.0, big) + Bytes(uint16_t(1), big) + "\x01";
    const LidarCloud c = f.Read("b.ply", ply);
    ASSERT_EQ(c.size(), 2u);
    ExpectPoint(c[0], 1.5f, -2.0f, static_cast<float>(0.1), 65535.0f);
    ExpectPoint(c[1], 0.0f, 1e-7f, -3.0f, 1.0f);
  }
}

// ---------------------------------------------------------------------------
// Malformed input

TEST(PointCloudIo, FuzzReproducersGiveInputErrors) {
  // The fuzzers' reproducers: PCL 1.13 overflowed
  // a heap buffer, allocated 24 GB .. 4 EB, or bound a null reference.
  Files f;
  EXPECT_EQ(f.Error("alloc.pcd",
    std::string(
        "VERSION\344\321 \377 N\344\321\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000"
        "\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000"
        "\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000"
        "\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000 \377SION\344"
        "\321 \377 RSION\344\3212\n"
        "FIELDS!x\003\000\000\000@`\000\000INTS\001\000\000\000\000\000RSION\344\034y intensity x 0 "
        "F2 z y intensity x y F 0\n"
        "POINTS\001\000\000\000 99999999999999991",
        219)),
            "line 1: not a PCD file: unknown header keyword 'VERSION\?\?'");
  EXPECT_EQ(f.Error("overflow.pcd",
    std::string(
        "VERSION .7\n"
        "FIELDS x y z\n"
        "SIZE 4 GHT 1\n"
        "POINTS 12\n"
        "DATDETAcii\n"
        "# .PCD v0.7 - Point 49Clo.ud7\n"
        "FIELDS x y7\n"
        "FIELDS x y0z i iVEointRSIONy0.ntS\030ION 0.7\n"
        "FIELDS x y7\n"
        "FIELDS x y0z iVEoint\n"
        "FIELDS x y0z i iVEointRSIONy0.ntS\030ION 0.7\n"
        "FIELDS x y7\n"
        "FIELDS x y0z iVEointRS",
        251)),
            "line 5: not a PCD file: unknown header keyword 'DATDETAcii'");
  EXPECT_EQ(f.Error("oom.pcd",
    std::string(
        "VERSION .7\n"
        "FIELDS xy \202 \365file form\245t\n"
        "VERSION 0.7\n"
        "FIELDS x y z intensit\001\000\000\000y\n"
        "SIZE 4 4 4444444444444444444444444444\322 4\n"
        "TYPE F F F F\n"
        "COUNT 1 1 1VE\322 4\n"
        "WIDTH 12\n"
        "HEIGHT 1\n"
        "VIEWPOINT 0 0VE 0 1 0 0 0\n"
        "POINTS 12\n"
        "\245\272\337\312F F F\n"
        "COIG",
        214)),
            "line 3: duplicate VERSION line (first on line 1)");
  EXPECT_EQ(f.Error("null_data.ply",
    std::string(
        "ply\n"
        "format binary_big_endian 1.0\n"
        "comment cal\n"
        "element vertex 24\n"
        "prope\362ty float . 1.operty float y\n"
        "proper. 1.0\n"
        "comment calica fuzz seed\n"
        "elem\n"
        "end_header\n"
        "prBF\024{A\265X\020@\003C\226\000\000\000\000BE\266 binary_big_endian 1.0\n"
        "comment cal\n"
        "element vertex 24\n"
        "prope\362ty float x\n"
        "property f\?A\265\256\024\?\373dZ\000\000\000\000B9\277}A\266\377\377`\000\000\000\020\000\302"
        "\217B8L\315A\2665\?\?\3717L>8Q\354B7\371\333A\266\233\246\303\365mat &inary_big_endian 1.0\n"
        "comment calica fuzz s\000\000\000\000",
        357)),
            "line 5: unknown PLY header line 'prope\?ty'");
  EXPECT_EQ(f.Error("null_points.ply",
    std::string(
        "ply\n"
        "format binary_big_endian 1.0\n"
        "comment cal\n"
        "element \260ertexvertex 12\n"
        "prproperty float y\n"
        "property float z\n"
        "property float intensity\n"
        "end_header\n"
        "prBF\024{A\265X\020@\003C\226\000\000\000\000BE\266FA\266\203\022@\00333\000\000\000\000B@b"
        "NA\265C\226@\000r\260=L\314\315B\?@\203A\265\254\010\?\377\337;\000\000\000\000B@P\345A\270+\002"
        "@\000\304\234\000\000\000\000B@\330\020A\272+\002@\0017L\000\000\000\000B:\265\?A\265\256\024"
        "\?\373dZ\000\000\000\000B9\277}A\266\377\377`\000\000\000\020\000\302\217B8L\315A\2665\?\?\371"
        "7L>8Q\354B7\371\333A\270ff\?\370r\260\000\000\000\000",
        303)),
            "line 5: unknown PLY header line 'prproperty'");
}

TEST(PointCloudIo, PcdDataShorterThanItsHeader) {
  Files f;
  const std::string head = kPcdHead + "WIDTH 12\nHEIGHT 1\nPOINTS 12\n";
  // The heap overflow's condition with a well-formed header: fewer ascii
  // points, or fewer values per point, than the header declares.
  const std::string head3 = kPcdHead + "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n";
  EXPECT_EQ(f.Error("few.pcd", head3 + "1 2 3 0\n4 5 6 0\n"),
            "line 11: ascii data ends after 2 points, the header declares POINTS 3");
  EXPECT_EQ(f.Error("narrow.pcd", head3 + "1 2 3 0\n1 2 3\n1 2 3 0\n"), "line 11: point 1 has 3 values, the header declares 4");
  EXPECT_EQ(f.Error("many.pcd", kPcdHead + "WIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3 4\n5 6 7 8\n"),
            "line 10: more ascii data lines than POINTS 1");
  EXPECT_EQ(f.Error("word.pcd", kPcdHead + "WIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3 x\n"),
            "line 9: point 0 value 3 'x' is not a F4 number");
  EXPECT_EQ(f.Error("nan.pcd", kPcdHead + "WIDTH 2\nPOINTS 2\nDATA ascii\n1 2 3 4\n1 nan 3 4\n"),
            "point 1: non-finite value (NaN or Inf) in point 1");
  // Binary: 12 points x 16 bytes = 192, the file has 191 after DATA.
  EXPECT_EQ(f.Error("short.pcd", head + "DATA binary\n" + std::string(191, '\0')),
            "byte " + std::to_string(head.size() + 12) + ": binary data has 191 bytes, POINTS 12 x 16 bytes per point needs more");
  // A field layout that disagrees with the data: COUNT makes the point 4 GB.
  EXPECT_EQ(f.Error("count.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 4294967295\nWIDTH 1\nPOINTS 1\n"
                                 "DATA binary\n" + std::string(64, '\0')),
            "line 4: field 'z' has COUNT 4294967295, expected 1");
  const std::string pad = "FIELDS x y z _\nSIZE 4 4 4 8\nTYPE F F F U\nCOUNT 1 1 1 4294967295\nWIDTH 1\nPOINTS 1\n";
  EXPECT_EQ(f.Error("pad.pcd", pad + "DATA binary\n" + std::string(64, '\0')),
            "byte " + std::to_string(pad.size() + 12) + ": binary data has 64 bytes, POINTS 1 x 34359738372 bytes per point needs more");
  EXPECT_EQ(f.Error("padascii.pcd", "FIELDS x y z _\nSIZE 4 4 4 8\nTYPE F F F U\nCOUNT 1 1 1 4294967295\nWIDTH 1\n"
                                    "POINTS 1\nDATA ascii\n1 2 3 4\n"),
            "line 8: POINTS 1 with 4294967298 values each cannot fit in the 8 bytes of ascii data");
}

TEST(PointCloudIo, PcdHeadersWithAbsurdSizes) {
  Files f;
  const std::string tail = "TYPE F F F F\nWIDTH 12\nPOINTS 12\nDATA binary\n" + std::string(192, '\0');
  // The 24 GB reproducer's SIZE line, in an otherwise valid header.
  EXPECT_EQ(f.Error("size.pcd", "FIELDS x y z intensity\nSIZE 4 4 4444444444 4\n" + tail),
            "line 2: SIZE of field 'z' is '4444444444', expected 1, 2, 4 or 8");
  EXPECT_EQ(f.Error("size3.pcd", "FIELDS x y z intensity\nSIZE 4 4 3 4\n" + tail),
            "line 2: SIZE of field 'z' is '3', expected 1, 2, 4 or 8");
  EXPECT_EQ(f.Error("f2.pcd", "FIELDS x y z intensity\nSIZE 4 4 2 4\n" + tail),
            "line 3: field 'z' has TYPE F and SIZE 2, expected SIZE 4 or 8");
  EXPECT_EQ(f.Error("len.pcd", "FIELDS x y z intensity\nSIZE 4 4 4\n" + tail), "line 2: SIZE has 3 values, FIELDS has 4");
  EXPECT_EQ(f.Error("count0.pcd", kPcdHead.substr(0, kPcdHead.size() - 8) + "1 1 1 0\nWIDTH 1\nPOINTS 1\nDATA binary\n"),
            "line 5: COUNT of field 'intensity' is '0', expected an integer >= 1");
  EXPECT_EQ(f.Error("int.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F I F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
            "line 3: field 'y' has TYPE I, expected F (float)");
  EXPECT_EQ(f.Error("xx.pcd", "FIELDS x x z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
            "line 1: field 'x' is listed twice in FIELDS");
  EXPECT_EQ(f.Error("noz.pcd", "FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n"),
            "line 1: PCD has no field z (needs x y z, intensity optional)");
  // WIDTH x HEIGHT overflows 64 bits / disagrees with POINTS / is absurd for the file.
  EXPECT_EQ(f.Error("wh.pcd", kPcdHead + "WIDTH 4294967296\nHEIGHT 4294967296\nPOINTS 0\nDATA binary\n"),
            "line 8: POINTS 0 is not WIDTH 4294967296 x HEIGHT 4294967296");
  EXPECT_EQ(f.Error("points.pcd", kPcdHead + "WIDTH 12\nHEIGHT 1\nPOINTS 99999999999999991\nDATA binary\n"),
            "line 8: POINTS 99999999999999991 is not WIDTH 12 x HEIGHT 1");
  EXPECT_EQ(f.Error("zero.pcd", kPcdHead + "WIDTH 0\nPOINTS 0\nDATA binary\n"), "line 7: PCD file has no points (POINTS 0)");
  const std::string huge = kPcdHead + "WIDTH 4000000000\nHEIGHT 4000000000\nPOINTS 16000000000000000000\nDATA binary\n";
  EXPECT_EQ(f.Error("huge.pcd", huge + std::string(64, '\0')),
            "byte " + std::to_string(huge.size()) +
                ": binary data has 64 bytes, POINTS 16000000000000000000 x 16 bytes per point needs more");
  EXPECT_EQ(f.Error("hugeascii.pcd", kPcdHead + "WIDTH 1000000000000\nPOINTS 1000000000000\nDATA ascii\n1 2 3 4\n"),
            "line 9: POINTS 1000000000000 with 4 values each cannot fit in the 8 bytes of ascii data");
  EXPECT_EQ(f.Error("neg.pcd", kPcdHead + "WIDTH -1\nPOINTS 1\nDATA binary\n"), "line 6: WIDTH must be one non-negative integer");
  // Other header errors.
  EXPECT_EQ(f.Error("junk.pcd", "not a pcd\n"), "line 1: not a PCD file: unknown header keyword 'not'");
  EXPECT_EQ(f.Error("nodata.pcd", kPcdHead + "WIDTH 1\nPOINTS 1\n"), "line 7: not a PCD file: the header ends without a DATA line");
  EXPECT_EQ(f.Error("mode.pcd", kPcdHead + "WIDTH 1\nPOINTS 1\nDATA text\n1 2 3 4\n"),
            "line 8: DATA must be ascii, binary or binary_compressed");
  EXPECT_EQ(f.Error("notype.pcd", "FIELDS x y z\nSIZE 4 4 4\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
            "line 5: PCD header has no TYPE line before DATA");
  EXPECT_EQ(f.Error("view.pcd", kPcdHead + "WIDTH 1\nVIEWPOINT 0 0 0 1 0 0\nPOINTS 1\nDATA ascii\n1 2 3 4\n"),
            "line 7: VIEWPOINT must have 7 values (tx ty tz qw qx qy qz)");
  EXPECT_NE(f.Error("empty.pcd", "").find("empty file"), std::string::npos);
}

TEST(PointCloudIo, PlyVertexCountOrPropertiesThatDoNotMatchTheData) {
  Files f;
  const std::string props = "property float x\nproperty float y\nproperty float z\nproperty float intensity\n";
  const std::string le = "ply\nformat binary_little_endian 1.0\n";
  // The null-reference reproducers' condition with a well-formed header:
  // element vertex 24, 12 vertices of data.
  const std::string head24 = le + "element vertex 24\n" + props + "end_header\n";
  EXPECT_EQ(f.Error("short.ply", head24 + std::string(12 * 16, '\0')),
            "byte " + std::to_string(head24.size()) + ": binary data has 192 bytes, element vertex 24 x 16 bytes per vertex needs more");
  const std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 2\n" + props + "end_header\n";
  EXPECT_EQ(f.Error("shortbe.ply", be + std::string(31, '\0')),
            "byte " + std::to_string(be.size()) + ": binary data has 31 bytes, element vertex 2 x 16 bytes per vertex needs more");
  EXPECT_EQ(f.Error("huge.ply", le + "element vertex 18446744073709551615\n" + props + "end_header\n" + std::string(64, '\0')),
            "byte " + std::to_string(le.size() + 36 + props.size() + 11) +
                ": binary data has 64 bytes, element vertex 18446744073709551615 x 16 bytes per vertex needs more");
  EXPECT_EQ(f.Error("mangled.ply", le + "element vertex 1x2\n" + props + "end_header\n"),
            "line 3: element must be 'element NAME COUNT' with COUNT a non-negative integer");
  EXPECT_EQ(f.Error("big.ply", le + "element vertex 99999999999999999999\n" + props + "end_header\n"),
            "line 3: element must be 'element NAME COUNT' with COUNT a non-negative integer");
  const std::string ascii = "ply\nformat ascii 1.0\nelement vertex 3\n" + props + "end_header\n";
  EXPECT_EQ(f.Error("few.ply", ascii + "1 2 3 4\n5 6 7 8\n"), "line 10: ascii data ends after 2 points, the header declares element vertex 3");
  EXPECT_EQ(f.Error("narrow.ply", ascii + "1 2 3 4\n5 6 7\n1 2 3 4\n"), "line 10: point 1 has 3 values, the header declares 4");
  EXPECT_EQ(f.Error("hugeascii.ply", "ply\nformat ascii 1.0\nelement vertex 1000000\n" + props + "end_header\n1 2 3 4\n"),
            "line 9: element vertex 1000000 with 4 values each cannot fit in the 8 bytes of ascii data");
  EXPECT_EQ(f.Error("range.ply", "ply\nformat ascii 1.0\nelement vertex 1\n" + props.substr(0, 51) +
                                     "property uchar intensity\nend_header\n1 2 3 256\n"),
            "line 9: point 0 value 3 '256' is not a U1 number");
  // Properties that do not match.
  EXPECT_EQ(f.Error("noz.ply", le + "element vertex 1\nproperty float x\nproperty float y\nend_header\n" + std::string(8, '\0')),
            "line 3: element vertex has no property z (needs x y z, intensity optional)");
  EXPECT_EQ(f.Error("list.ply", le + "element vertex 1\n" + props + "property list uchar int idx\nend_header\n"),
            "line 8: list property 'idx' in element vertex is not supported");
  EXPECT_EQ(f.Error("type.ply", le + "element vertex 1\nproperty flaot x\nend_header\n"),
            "line 4: property must be 'property TYPE NAME' with TYPE char, uchar, short, ushort, int, uint, float, double (or int8 ... float64)");
  EXPECT_EQ(f.Error("intx.ply", le + "element vertex 1\nproperty int x\nend_header\n"), "line 4: vertex property 'x' must be float or double");
  EXPECT_EQ(f.Error("twice.ply", le + "element vertex 1\n" + props + "property float x\nend_header\n"),
            "line 8: vertex property 'x' is declared twice");
  EXPECT_EQ(f.Error("first.ply", le + "element face 1\nproperty list uchar int idx\nelement vertex 1\n" + props + "end_header\n"),
            "line 5: element vertex must be the first element (elements before it are not supported)");
  EXPECT_EQ(f.Error("novertex.ply", le + "element face 0\nend_header\n"), "line 4: PLY has no element vertex");
  EXPECT_EQ(f.Error("format.ply", "ply\nformat binary_middle_endian 1.0\n"), "line 2: unknown PLY format 'binary_middle_endian'");
  EXPECT_EQ(f.Error("version.ply", "ply\nformat ascii 2.0\n"),
            "line 2: format must be 'format ascii|binary_little_endian|binary_big_endian 1.0'");
  EXPECT_EQ(f.Error("noend.ply", le + "element vertex 1\n" + props), "line 7: PLY header ends without an end_header line");
  EXPECT_EQ(f.Error("junk.ply", "not a ply\n"), "line 1: not a PLY file (the first line is not 'ply')");
  EXPECT_EQ(f.Error("inf.ply", "ply\nformat ascii 1.0\nelement vertex 2\n" + props + "end_header\n1 2 3 4\n1 2 3 inf\n"),
            "point 1: non-finite value (NaN or Inf) in point 1");
}

}  // namespace
}  // namespace calica
