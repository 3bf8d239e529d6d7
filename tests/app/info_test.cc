// `calica info PATH` end to end, through the real binary: good folders exit
// 0 with a summary; every kind of bad input exits 2 with exactly one stderr
// line that names the offending file (DESIGN.md "Errors"). Labelled
// `badinput` so CI also runs it under ASan/UBSan.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "calica_runner.h"

#include "core/calib_json.h"
#include "core/image_io.h"
#include "core/kitti_io.h"
#include "core/point_cloud_io.h"

namespace calica {
namespace {

namespace fs = std::filesystem;

class InfoTest : public CalicaRunner {
 protected:
  std::string Path(const std::string& name) const { return dir_ / name; }
  void Write(const std::string& name, const std::string& bytes) const {
    fs::create_directories(fs::path(dir_ / name).parent_path());
    std::ofstream(dir_ / name, std::ios::binary) << bytes;
  }

  Result Info(const std::string& path) const { return Calica("info '" + path + "'"); }

  // Exit 2, one line on stderr, naming `file`.
  void ExpectBadInput(const std::string& path, const std::string& file, const std::string& reason) const {
    const Result r = Info(path);
    EXPECT_EQ(r.rc, 2) << path << "\n" << r.err;
    ASSERT_FALSE(r.err.empty()) << path;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.back(), '\n');
    EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(reason), std::string::npos) << r.err;
  }
};

const std::string kCamToCam =
    "calib_time: 09-Jan-2012 13:57:47\n"
    "S_rect_02: 1.242000e+03 3.750000e+02\n"
    "R_rect_00: 9.999239e-01 9.837760e-03 -7.445048e-03 -9.869795e-03 9.999421e-01 -4.278459e-03 7.402527e-03 "
    "4.351614e-03 9.999631e-01\n"
    "P_rect_02: 7.215377e+02 0.000000e+00 6.095593e+02 4.485728e+01 0.000000e+00 7.215377e+02 1.728540e+02 "
    "2.163791e-01 0.000000e+00 0.000000e+00 1.000000e+00 2.745884e-03\n";
const std::string kVeloToCam =
    "calib_time: 15-Mar-2012 11:37:16\n"
    "R: 7.533745e-03 -9.999714e-01 -6.166020e-04 1.480249e-02 7.280733e-04 -9.998902e-01 9.998621e-01 7.523790e-03 "
    "1.480755e-02\n"
    "T: -4.069766e-03 -7.631618e-02 -2.717806e-01\n";

TEST_F(InfoTest, OddSizedBin) {
  Write("odd.bin", std::string(16 * 3 + 5, '\0'));
  ExpectBadInput(Path("odd.bin"), Path("odd.bin"), "53 bytes is not a multiple of 16");
}

TEST_F(InfoTest, TruncatedBinInADriveFolder) {
  // A good drive whose only scan lost its last 7 bytes.
  Write("day/calib_cam_to_cam.txt", kCamToCam);
  Write("day/calib_velo_to_cam.txt", kVeloToCam);
  fs::create_directories(dir_ / "day/d_sync/image_02/data");
  WritePng(Path("day/d_sync/image_02/data/0000000000.png"), cv::Mat(375, 1242, CV_8UC3, cv::Scalar(0)));
  fs::create_directories(dir_ / "day/d_sync/velodyne_points/data");
  WriteVelodyneBin(Path("day/d_sync/velodyne_points/data/0000000000.bin"), LidarCloud(10, LidarPoint{5, 0, 0, 0.1f}));
  const Result good = Info(Path("day/d_sync"));
  EXPECT_EQ(good.rc, 0) << good.err;
  EXPECT_NE(good.out.find("kind: kitti_raw_drive"), std::string::npos) << good.out;
  EXPECT_NE(good.out.find("points per scan: 10..10"), std::string::npos) << good.out;
  EXPECT_NE(good.out.find("f [px]: 721.537700"), std::string::npos) << good.out;
  fs::resize_file(dir_ / "day/d_sync/velodyne_points/data/0000000000.bin", 160 - 7);
  ExpectBadInput(Path("day/d_sync"), Path("day/d_sync/velodyne_points/data/0000000000.bin"), "not a multiple of 16");
}

TEST_F(InfoTest, NanPointInBin) {
  LidarCloud cloud(4, LidarPoint{1, 2, 3, 0.5f});
  WriteVelodyneBin(Path("nan.bin"), cloud);
  std::fstream f(Path("nan.bin"), std::ios::in | std::ios::out | std::ios::binary);
  const float nan = NAN;
  f.seekp(2 * 16);
  f.write(reinterpret_cast<const char*>(&nan), 4);
  f.close();
  ExpectBadInput(Path("nan.bin"), Path("nan.bin"), "point 2");
}

TEST_F(InfoTest, CalibMissingPRect02) {
  std::string cam = kCamToCam.substr(0, kCamToCam.find("P_rect_02"));
  Write("calib_cam_to_cam.txt", cam);
  Write("calib_velo_to_cam.txt", kVeloToCam);
  ExpectBadInput(Path("calib_cam_to_cam.txt"), Path("calib_cam_to_cam.txt"), "missing key P_rect_02");
}

TEST_F(InfoTest, CalibNonNumericValue) {
  std::string cam = kCamToCam;
  cam.replace(cam.find("1.728540e+02"), 12, "1.72854e+O2");  // letter O instead of zero
  Write("calib_cam_to_cam.txt", cam);
  ExpectBadInput(Path("calib_cam_to_cam.txt"), Path("calib_cam_to_cam.txt") + ":line 4", "'1.72854e+O2' is not a finite number");
}

TEST_F(InfoTest, EmptyFiles) {
  for (const char* name : {"calib_cam_to_cam.txt", "empty.bin", "empty.png", "empty.safetensors", "calib_usm.json"}) {
    Write(name, "");
    ExpectBadInput(Path(name), Path(name), "");
  }
}

TEST_F(InfoTest, PngThatIsNotAnImage) {
  Write("fake.png", "GIF89a this is not a PNG at all");
  ExpectBadInput(Path("fake.png"), Path("fake.png"), "not a readable image");
  // The same file as a frame of a KITTI object split: named by the listing.
  Write("obj/image_2/000001.png", "\x89PNG\r\n\x1a\n truncated");
  Write("obj/velodyne/000001.bin", std::string(32, '\0'));
  fs::create_directories(dir_ / "obj/calib");
  WriteKittiObjectCalib(Path("obj/calib/000001.txt"), Calibration());
  ExpectBadInput(Path("obj"), Path("obj/image_2/000001.png"), "not a readable image");
}

TEST_F(InfoTest, CorruptSafetensors) {
  // Header length 1000 in a 40-byte file.
  std::string bytes = std::string("\xe8\x03\0\0\0\0\0\0", 8) + "{\"w\": {\"dtype\": \"F32\"}}" + std::string(9, '\0');
  Write("model.safetensors", bytes);
  ExpectBadInput(Path("model.safetensors"), Path("model.safetensors"), "header length 1000 does not fit");
  // Valid length, offsets beyond the data.
  const std::string header = R"({"w": {"dtype": "F32", "shape": [4], "data_offsets": [0, 16]}})";
  bytes = std::string(8, '\0') + header + std::string(8, '\0');
  bytes[0] = static_cast<char>(header.size());
  Write("model.safetensors", bytes);
  ExpectBadInput(Path("model.safetensors"), Path("model.safetensors"), "outside the data buffer");
  // And a good one.
  bytes += std::string(8, '\0');
  Write("good.safetensors", bytes);
  const Result r = Info(Path("good.safetensors"));
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("tensors: 1\nparameters: 4\n"), std::string::npos) << r.out;
}

// A model whose config asks for a 1e9 px input: `calibrate` would ask libtorch
// for hundreds of GB; `info` rejects it as the loader does (needs the net).
TEST_F(InfoTest, ModelConfigOutOfBoundsIsRejectedAsTheLoaderDoes) {
#if !CALICA_TEST_HAVE_NET
  GTEST_SKIP() << "built without the network";
#else
  nlohmann::json header;
  header["w"] = {{"dtype", "F32"}, {"shape", {1}}, {"data_offsets", {0, 4}}};
  header["__metadata__"] = {{"format", "calica-net/1"}, {"config_yaml", "name: x\nmodel:\n  input_width: 1000000000\n"}};
  std::string json = header.dump();
  std::string bytes(8, '\0');
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<char>((json.size() >> (8 * i)) & 0xff);
  bytes += json + std::string(4, '\0');
  Write("huge.safetensors", bytes);
  ExpectBadInput(Path("huge.safetensors"), Path("huge.safetensors"), "model.input_width/input_height: must be in [32, 2048]");
#endif
}

TEST_F(InfoTest, MissingPath) { ExpectBadInput(Path("no_such_thing"), Path("no_such_thing"), "no such file or folder"); }

TEST_F(InfoTest, KittiSamplesSummarise) {
  const fs::path kitti = CALICA_KITTI_ROOT;
  if (!fs::is_directory(kitti / "object")) GTEST_SKIP() << "KITTI samples not found at " << kitti;
  const Result r = Info((kitti / "object/training").string());
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("kind: kitti_object\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("frames: 13\n"), std::string::npos) << r.out;
  // SOURCES.md: 110k-127k points per scan; measured min/max of the 13 scans.
  EXPECT_NE(r.out.find("points per scan: 110089..126891"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace calica
