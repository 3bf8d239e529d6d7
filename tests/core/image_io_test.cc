// core/image_io: PNG decoding with libpng (ReadImage) gives exactly the
// cv::Mat of cv::imread(IMREAD_UNCHANGED) for every PNG kind calica meets and
// fails (with libpng's reason, never on stderr) where OpenCV fails; depth
// files (ReadDepthExr / WriteExr with kDepthChannel) read back through
// cv::imread in metres, and legacy "Z" depth files still read. Labelled
// `badinput` (corrupt PNGs under ASan/UBSan too).
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "temp_dir.h"

namespace calica {
namespace {

using testing_util::TempDir;

// Equal pixels and type, or both empty (a failed cv::imread keeps a type).
bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

cv::Mat Pattern(int type) {
  cv::Mat m(37, 53, type);
  cv::randu(m, 0, CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255);
  return m;
}

std::string Error(const std::string& path) {
  try {
    ReadImage(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ImageIo, PngDecodesAsCvImreadUnchanged) {
  TempDir dir("calica_image_io_");
  cv::theRNG().state = 7;
  int n = 0;
  auto check = [&](const cv::Mat& image, const std::vector<int>& params) {
    const std::string path = dir / ("p" + std::to_string(n++) + ".png");
    ASSERT_TRUE(cv::imwrite(path, image, params));
    const cv::Mat ours = ReadImage(path), opencv = cv::imread(path, cv::IMREAD_UNCHANGED);
    EXPECT_TRUE(SameMat(ours, opencv)) << path << " type " << image.type() << " -> " << ours.type() << " vs " << opencv.type();
  };
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4}) {
    check(Pattern(type), {});
    check(Pattern(type), {cv::IMWRITE_PNG_COMPRESSION, 9, cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE});
  }
  cv::Mat bilevel = Pattern(CV_8UC1) > 128;
  check(bilevel, {cv::IMWRITE_PNG_BILEVEL, 1});  // 1-bit grey
}

TEST(ImageIo, MutatedPngFailsWhereOpenCvFailsAndAgreesElsewhere) {
  TempDir dir("calica_image_io_");
  const std::string good_path = dir / "good.png";
  cv::theRNG().state = 11;
  ASSERT_TRUE(cv::imwrite(good_path, Pattern(CV_8UC3)));
  const std::string good = ReadFileBytes(good_path);
  std::mt19937 rng(3);
  int failures = 0;
  for (int i = 0; i < 300; ++i) {
    std::string bytes = good;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < flips; ++k) bytes[rng() % bytes.size()] = static_cast<char>(rng());
    if (i % 10 == 0) bytes.resize(rng() % bytes.size());
    const std::string path = dir / "m.png";
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
    cv::Mat ours;
    try {
      ours = ReadImage(path);
    } catch (const InputError& e) {
      ++failures;
      EXPECT_NE(std::string(e.what()).find(path + ": "), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("not a readable"), std::string::npos) << e.what();
    }
    cv::Mat opencv;
    try {
      opencv = cv::imread(path, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception&) {
    }
    EXPECT_TRUE(SameMat(ours, opencv)) << "mutant " << i << ": ours " << ours.size() << " type " << ours.type() << ", opencv " << opencv.size() << " type " << opencv.type();
  }
  EXPECT_GT(failures, 50);  // most mutants break a CRC
}

TEST(ImageIo, BadPngsNameLibpngsReason) {
  TempDir dir("calica_image_io_");
  std::ofstream(dir / "sig.png", std::ios::binary) << "\x89PNG\r\n\x1a\n truncated";
  EXPECT_EQ(Error(dir / "sig.png"), dir / "sig.png" + ": not a readable image (PNG: unexpected end of file)");
  // fuzz_image: an sPLT chunk declaring 1.3 GB in a 57-byte file (libpng
  // allocated it first: 6 s, 1.5 GB); refused before libpng reads it.
  const unsigned char splt[] = {0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44,
                                0x52, 0x00, 0x00, 0x00, 0x10, 0x00, 0x00, 0x00, 0x06, 0x08, 0x02, 0x00, 0x00, 0x00, 0x45,
                                0x1e, 0x89, 0xb0, 0x00, 0x00, 0x00, 0x00, 0x69, 0x43, 0x43, 0x50, 0x0a, 0x57, 0x45, 0x42,
                                0x50, 0x00, 0x0d, 0x0d, 0x73, 0x50, 0x4c, 0x54, 0x45, 0x42, 0x49, 0x54};
  std::ofstream(dir / "splt.png", std::ios::binary).write(reinterpret_cast<const char*>(splt), sizeof(splt));
  EXPECT_EQ(Error(dir / "splt.png"), dir / "splt.png" + ": not a readable image (PNG: unexpected end of file)");
  std::ofstream(dir / "gif.png", std::ios::binary) << "GIF89a not a gif either";
  EXPECT_EQ(Error(dir / "gif.png"), dir / "gif.png" + ": not a readable image (calica reads PNG and JPEG)");
  // fuzz_image: 135 bytes with "DICM" at offset 128 made cv::imdecode hand
  // them to GDCM, whose failed assertion aborted the process. Only PNG and
  // JPEG reach a decoder now.
  const unsigned char dicom[] = {
                                 0xb1, 0x33, 0x50, 0x36, 0x00, 0x00, 0x06, 0x10, 0x00, 0x00, 0x00, 0x00, 0xbf, 0x87, 0x9d,
                                 0x78, 0x00, 0x00, 0x00, 0x8f, 0x49, 0x44, 0x41, 0x54, 0x08, 0x1d, 0x05, 0xc1, 0xb1, 0x6e,
                                 0x41, 0x51, 0x00, 0x00, 0xd0, 0x73, 0x2f, 0x1e, 0xd5, 0x48, 0x18, 0x3b, 0x0c, 0xb5, 0x93,
                                 0x5a, 0x11, 0x89, 0xd9, 0xa2, 0x4b, 0x3b, 0x48, 0x17, 0x61, 0xea, 0x66, 0xf5, 0xb7, 0xfd,
                                 0x09, 0x83, 0x58, 0x58, 0x84, 0x8a, 0x41, 0x5e, 0x9e, 0xf6, 0x12, 0xc5, 0x39, 0xe1, 0x4b,
                                 0x45, 0x55, 0x52, 0x68, 0x98, 0xfa, 0x30, 0xb7, 0xc2, 0xd6, 0x59, 0x52, 0x97, 0xe8, 0x2e,
                                 0x84, 0x92, 0xf3, 0x29, 0x6c, 0x66, 0xeb, 0x5b, 0x5d, 0xcf, 0x41, 0x52, 0x93, 0x0b, 0x43,
                                 0x0d, 0x35, 0xc1, 0xd5, 0x4d, 0x4b, 0xdf, 0xda, 0x8f, 0x81, 0xbd, 0xe4, 0xa6, 0xe2, 0x2c,
                                 0x7c, 0xfa, 0xc7, 0x8b, 0xa3, 0x42, 0x26, 0x6a, 0x44, 0x49, 0x43, 0x4d, 0x95, 0x3d, 0xf9};
  std::ofstream(dir / "dicom.png", std::ios::binary).write(reinterpret_cast<const char*>(dicom), sizeof(dicom));
  EXPECT_EQ(Error(dir / "dicom.png"), dir / "dicom.png" + ": not a readable image (calica reads PNG and JPEG)");
  // JPEG still reads (libjpeg), and another format OpenCV knows is refused.
  cv::Mat grey(16, 24, CV_8UC1, cv::Scalar(90));
  std::vector<uchar> jpg, bmp;
  ASSERT_TRUE(cv::imencode(".jpg", grey, jpg));
  ASSERT_TRUE(cv::imencode(".bmp", grey, bmp));
  std::ofstream(dir / "a.jpg", std::ios::binary).write(reinterpret_cast<const char*>(jpg.data()), jpg.size());
  std::ofstream(dir / "a.bmp", std::ios::binary).write(reinterpret_cast<const char*>(bmp.data()), bmp.size());
  EXPECT_EQ(ReadImage(dir / "a.jpg").size(), cv::Size(24, 16));
  EXPECT_EQ(Error(dir / "a.bmp"), dir / "a.bmp" + ": not a readable image (calica reads PNG and JPEG)");
}

// JPEG through calica's libjpeg decoder: the same cv::Mat as OpenCV's
// cv::imdecode(IMREAD_UNCHANGED) for colour and grey files and for every
// mutant it accepts; corrupt or missing data is an error, not a grey image.
TEST(ImageIo, JpegIsWhatImdecodeGivesOrAnError) {
  TempDir dir("calica_image_io_");
  cv::Mat bgr(37, 53, CV_8UC3), grey(21, 30, CV_8UC1);
  cv::randu(bgr, 0, 255);
  cv::randu(grey, 0, 255);
  std::vector<uchar> colour_jpg, grey_jpg;
  ASSERT_TRUE(cv::imencode(".jpg", bgr, colour_jpg));
  ASSERT_TRUE(cv::imencode(".jpg", grey, grey_jpg));
  const auto write = [&](const std::string& name, const std::vector<uchar>& bytes) {
    std::ofstream(dir / name, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return dir / name;
  };
  for (const auto* bytes : {&colour_jpg, &grey_jpg}) {
    const std::string path = write("ok.jpg", *bytes);
    const cv::Mat ours = ReadImage(path);
    EXPECT_TRUE(SameMat(ours, cv::imdecode(*bytes, cv::IMREAD_UNCHANGED))) << ours.size() << " type " << ours.type();
  }

  // Truncated entropy data: libjpeg warns and fills the rest; here it fails.
  std::vector<uchar> cut(colour_jpg.begin(), colour_jpg.begin() + colour_jpg.size() / 2);
  EXPECT_EQ(Error(write("cut.jpg", cut)), dir / "cut.jpg" + ": not a readable image (JPEG: Premature end of JPEG file)");

  // fuzz_image: 242 bytes whose frame header declared 16724 x 18756 px made
  // OpenCV's path allocate 941 MB and decode for 5 s from nothing (seed
  // regression-jpeg-huge-frame-from-nothing). Built the same way here: a real
  // JPEG's SOF0 set to that size and its entropy data cut to 8 bytes;
  // refused after the header, before any pixel is allocated.
  std::vector<uchar> huge = colour_jpg;
  size_t sof = 2;
  while (sof + 1 < huge.size() && !(huge[sof] == 0xFF && huge[sof + 1] == 0xC0)) ++sof;
  ASSERT_LT(sof + 9, huge.size());
  huge[sof + 5] = 0x49, huge[sof + 6] = 0x44;  // height 18756
  huge[sof + 7] = 0x41, huge[sof + 8] = 0x54;  // width 16724
  size_t sos = sof;
  while (sos + 1 < huge.size() && !(huge[sos] == 0xFF && huge[sos + 1] == 0xDA)) ++sos;
  ASSERT_LT(sos + 14 + 8, huge.size());
  huge.resize(sos + 14 + 8);  // SOS segment (3 components: 14 bytes with its marker), then 8 bytes of data
  EXPECT_EQ(Error(write("huge.jpg", huge)),
            dir / "huge.jpg" + ": not a readable image (JPEG: 16724x18756 px, larger than 2^27 pixels)");

  // Mutants: ours refuses or gives exactly what OpenCV gives. Most hits land
  // in entropy data, which libjpeg only warns about (then decodes garbage)
  // and calica refuses: 4 of the 300 are accepted with this seed.
  std::mt19937 rng(7);
  int accepted = 0;
  for (int i = 0; i < 300; ++i) {
    std::vector<uchar> m = colour_jpg;
    for (int k = 0; k < 3; ++k) m[std::uniform_int_distribution<size_t>(2, m.size() - 1)(rng)] = rng() & 0xFF;
    const std::string path = write("m.jpg", m);
    cv::Mat ours;
    try {
      ours = ReadImage(path);
    } catch (const InputError&) {
      continue;
    }
    ++accepted;
    EXPECT_TRUE(SameMat(ours, cv::imdecode(m, cv::IMREAD_UNCHANGED))) << "mutant " << i;
  }
  EXPECT_GT(accepted, 0);
}

// ReadImageBgr8 gives what cv::imread(IMREAD_COLOR) gives for 8-bit files
// (grey, BGR, BGRA), and refuses 16-bit ones.
TEST(ImageIo, Bgr8IsWhatImreadColorGives) {
  TempDir dir("calica_image_io_");
  cv::Mat grey(5, 7, CV_8UC1), bgra(5, 7, CV_8UC4);
  cv::randu(grey, 0, 255);
  cv::randu(bgra, 0, 255);
  for (const auto& [name, image] : {std::pair<std::string, cv::Mat>{"g.png", grey}, {"c.png", bgra}}) {
    WritePng(dir / name, image);
    const cv::Mat ours = ReadImageBgr8(dir / name), theirs = cv::imread(dir / name, cv::IMREAD_COLOR);
    ASSERT_EQ(ours.type(), CV_8UC3) << name;
    EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0.0) << name;
  }
  WritePng(dir / "d.png", cv::Mat(5, 7, CV_16UC1, cv::Scalar(1000)));
  try {
    ReadImageBgr8(dir / "d.png");
    FAIL() << "a 16-bit image accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir / "d.png" + ": expected an 8-bit image");
  }
}

TEST(ImageIo, DepthFileReadsThroughCvImreadInMetres) {
  TempDir dir("calica_image_io_");
  ExrImage exr;
  exr.width = 64, exr.height = 24;
  cv::Mat depth(exr.height, exr.width, CV_32FC1);
  cv::randu(depth, 0.5, 120.0);
  depth(cv::Rect(0, 0, 10, 5)) = 0.0f;  // sky
  exr.channels[kDepthChannel] = depth;
  const std::string path = dir / "0000000000.exr";
  WriteExr(path, exr);
  const cv::Mat opencv = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  ASSERT_EQ(opencv.type(), CV_32FC1);
  EXPECT_TRUE(SameMat(opencv, depth));
  EXPECT_TRUE(SameMat(cv::imread(path, cv::IMREAD_UNCHANGED), depth));
  EXPECT_TRUE(SameMat(ReadDepthExr(path), depth));
}

TEST(ImageIo, LegacyZDepthFilesStillRead) {
  TempDir dir("calica_image_io_");
  ExrImage exr;
  exr.width = 8, exr.height = 4;
  exr.channels[kLegacyDepthChannel] = cv::Mat(4, 8, CV_32FC1, cv::Scalar(12.5));
  exr.poses["cam_from_lidar"] = Rigid3d();
  WriteExr(dir / "z.exr", exr);
  ExrImage header;
  EXPECT_TRUE(SameMat(ReadDepthExr(dir / "z.exr", &header), exr.channels[kLegacyDepthChannel]));
  EXPECT_EQ(header.poses.count("cam_from_lidar"), 1u);
  exr.channels.clear();
  exr.channels["R"] = cv::Mat(4, 8, CV_32FC1, cv::Scalar(1));
  WriteExr(dir / "rgb.exr", exr);
  try {
    ReadDepthExr(dir / "rgb.exr");
    ADD_FAILURE() << "no depth channel accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir / "rgb.exr" + ":channel Y: missing depth channel 'Y' (or 'Z')");
  }
}

}  // namespace
}  // namespace calica
