// Every writer of core/ against its reader: what is written reads back
// (bit-exactly for text formats printed with 17 digits, to the stated
// tolerance otherwise), writes are atomic, and malformed input names the file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include <ImfInputFile.h>
#include <ImfHeader.h>
#include <ImfMatrixAttribute.h>

#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/error.h"
#include "tests/core/error_of.h"
#include "tests/core/temp_dir.h"
#include "core/image_io.h"
#include "core/kitti_io.h"
#include "core/point_cloud_io.h"
#include "core/random.h"

namespace calica {
namespace {

namespace fs = std::filesystem;

// Scratch folders named calica_io_<pid>_<test>.
struct TempDir : testing_util::TempDir {
  TempDir() : testing_util::TempDir("calica_io_") {}
};

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

Calibration RandomTheta(uint64_t seed, double xi = 0.0) {
  RandomStream rng(seed, 0, 0, "io_theta");
  Calibration t;
  t.camera = "02";
  t.width = 1242;
  t.height = 375;
  t.f = rng.Uniform(500, 1200);
  t.cx = rng.Uniform(500, 700);
  t.cy = rng.Uniform(150, 200);
  t.xi = xi;
  t.cam_from_lidar = Rigid3d(QuaternionFromRotationVector(Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal())),
                             Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()));
  return t;
}

// Same theta, with rotations compared as matrices (q and -q are one rotation).
void ExpectSameTheta(const Calibration& a, const Calibration& b, double tol) {
  EXPECT_EQ(a.camera, b.camera);
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_NEAR(a.f, b.f, tol);
  EXPECT_NEAR(a.xi, b.xi, tol);
  EXPECT_NEAR(a.cx, b.cx, tol);
  EXPECT_NEAR(a.cy, b.cy, tol);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a.k[i], b.k[i], tol);
  EXPECT_LT((a.cam_from_lidar.ToMatrix() - b.cam_from_lidar.ToMatrix()).cwiseAbs().maxCoeff(), tol);
}

using testing_util::ErrorOf;

// ---------------------------------------------------------------------------
// KITTI calibration

TEST(KittiCalibIo, RawWriterReadsBackToTheSameTheta) {
  TempDir dir;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    Calibration theta = RandomTheta(seed);
    theta.camera = seed % 2 ? "03" : "02";
    WriteKittiRawCalib(dir.path().string(), theta);
    const Calibration back = ReadKittiRawTheta(dir / "calib_cam_to_cam.txt", dir / "calib_velo_to_cam.txt", theta.camera);
    // 17-digit numbers read back exactly; what remains is the matrix ->
    // quaternion -> matrix conversion, a few ulps of 1 (1e-12 is the brief's bound).
    ExpectSameTheta(theta, back, 1e-12);
  }
  // Nothing but the two files (no temporary left behind).
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 2);
}

TEST(KittiCalibIo, ObjectWriterReadsBackToTheSameTheta) {
  TempDir dir;
  const Calibration theta = RandomTheta(7);
  const Rigid3d velo_from_imu(QuaternionFromRotationVector(Eigen::Vector3d(0.01, -0.02, 0.03)), Eigen::Vector3d(-0.8, 0.3, -0.8));
  WriteKittiObjectCalib(dir / "000001.txt", theta, velo_from_imu);
  const KittiCalibFile f = KittiCalibFile::Read(dir / "000001.txt");
  ExpectSameTheta(theta, ThetaFromKittiObject(f, "02", 1242, 375), 1e-12);
  EXPECT_LT((f.Matrix<3, 4>("Tr_imu_to_velo") - velo_from_imu.ToMatrix()).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(KittiCalibIo, WritersRefuseWhatKittiCannotHold) {
  TempDir dir;
  EXPECT_THROW(WriteKittiRawCalib(dir.path().string(), RandomTheta(1, /*xi=*/0.5)), ConfigError);
  Calibration nan = RandomTheta(1);
  nan.f = NAN;
  EXPECT_THROW(WriteKittiObjectCalib(dir / "x.txt", nan), ConfigError);
  EXPECT_FALSE(fs::exists(dir / "x.txt"));
}

TEST(KittiCalibIo, BaselineIsFoldedIntoTheTranslation) {
  // P = K [I | b] with b = (-0.54, 0, 0) (a right camera): t must gain b.
  const std::string cam =
      "P_rect_03: 700 0 600 -378 0 700 180 0 0 0 1 0\nR_rect_00: 1 0 0 0 1 0 0 0 1\nS_rect_03: 1200 360\n";
  const std::string velo = "R: 1 0 0 0 1 0 0 0 1\nT: 0.1 0.2 0.3\n";
  const Calibration t =
      ThetaFromKittiRaw(KittiCalibFile::Parse(cam, "cam.txt"), KittiCalibFile::Parse(velo, "velo.txt"), "03");
  EXPECT_NEAR((t.cam_from_lidar.translation - Eigen::Vector3d(0.1 - 0.54, 0.2, 0.3)).norm(), 0, 1e-15);
  EXPECT_EQ(t.width, 1200);
  EXPECT_EQ(t.height, 360);
}

TEST(KittiCalibIo, ErrorsNameFileLineAndKey) {
  const KittiCalibFile f = KittiCalibFile::Parse("calib_time: 09-Jan-2012\n\nP_rect_02: 1 2 abc\nR: 1 2\n", "c.txt");
  EXPECT_EQ(f.Text("calib_time"), "09-Jan-2012");  // non-numeric keys are fine until asked for
  EXPECT_EQ(ErrorOf([&] { f.Numbers("P_rect_02", 3); }), "c.txt:line 3: key P_rect_02: value 3 'abc' is not a finite number");
  EXPECT_EQ(ErrorOf([&] { f.Numbers("R", 9); }), "c.txt:line 4: key R: expected 9 numbers, got 2");
  EXPECT_EQ(ErrorOf([&] { f.Numbers("T", 3); }), "c.txt:key T: missing key T");
  EXPECT_EQ(ErrorOf([&] { KittiCalibFile::Parse("A: 1\nA: 2\n", "d.txt"); }), "d.txt:line 2: duplicate key A (first at line 1)");
  EXPECT_EQ(ErrorOf([&] { KittiCalibFile::Parse("  \n", "e.txt"); }), "e.txt: empty file, expected KITTI 'key: values' lines");
  EXPECT_NE(ErrorOf([&] { KittiCalibFile::Parse("\x89PNG\r\n", "f.txt"); }).find("f.txt:line 1: expected 'key: values'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { KittiCalibFile::Parse("x: nan inf\n", "g.txt").Numbers("x", 2); }).find("not a finite number"),
            std::string::npos);
  // fx != fy is not a USM/pinhole camera of theta.
  const auto cam = KittiCalibFile::Parse("P_rect_02: 700 0 600 0 0 701 180 0 0 0 1 0\nR_rect_00: 1 0 0 0 1 0 0 0 1\n"
                                         "S_rect_02: 1 1\n", "h.txt");
  const auto velo = KittiCalibFile::Parse("R: 1 0 0 0 1 0 0 0 1\nT: 0 0 0\n", "v.txt");
  EXPECT_NE(ErrorOf([&] { ThetaFromKittiRaw(cam, velo, "02"); }).find("h.txt:key P_rect_02: fx != fy"), std::string::npos);
}

TEST(KittiCalibIo, RotationsMustBeRotations) {
  // A zero, a scaled and a reflected matrix where KITTI has rotations; each
  // would otherwise become some rotation through the quaternion conversion.
  const std::string p2 = "P2: 700 0 600 0 0 700 180 0 0 0 1 0\n";
  const std::string eye = "1 0 0 0 1 0 0 0 1";
  const std::string tr_eye = "1 0 0 0 0 1 0 0 0 0 1 0";
  struct Case { std::string r0, tr, key; };
  const std::vector<Case> cases = {
      {eye, "0 0 0 0 0 0 0 0 0 0 0 0", "Tr_velo_to_cam"},
      {"0 0 0 0 0 0 0 0 0", tr_eye, "R0_rect"},
      {"1.01 0 0 0 1.01 0 0 0 1.01", tr_eye, "R0_rect"},
      {eye, "-1 0 0 0 0 1 0 0 0 0 1 0", "Tr_velo_to_cam"},  // det -1
  };
  for (const Case& c : cases) {
    const auto f = KittiCalibFile::Parse(p2 + "R0_rect: " + c.r0 + "\nTr_velo_to_cam: " + c.tr + "\n", "o.txt");
    const std::string e = ErrorOf([&] { ThetaFromKittiObject(f, "02", 1242, 375); });
    EXPECT_EQ(e.rfind("o.txt:key " + c.key + ": not a rotation matrix", 0), 0u) << e;
  }
  // Raw: R_rect_00 and velo_to_cam's R.
  const auto cam = KittiCalibFile::Parse("P_rect_02: 700 0 600 0 0 700 180 0 0 0 1 0\nR_rect_00: " + eye +
                                             "\nS_rect_02: 1242 375\n", "c.txt");
  const auto velo = KittiCalibFile::Parse("R: 0 0 0 0 0 0 0 0 0\nT: 0 0 0\n", "v.txt");
  EXPECT_EQ(ErrorOf([&] { ThetaFromKittiRaw(cam, velo, "02"); }).rfind("v.txt:key R: not a rotation matrix", 0), 0u);
  // KITTI's own files (7 significant digits) pass: KittiData.EveryCalibrationFileLoads.
}

// ---------------------------------------------------------------------------
// Poses

TEST(PosesIo, PosesTxtRoundTrip) {
  TempDir dir;
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 10; ++i) poses.push_back(RandomTheta(100 + i).cam_from_lidar);
  WritePoses(dir / "poses.txt", poses);
  const auto back = ReadPoses(dir / "poses.txt");
  ASSERT_EQ(back.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i)
    EXPECT_LT((back[i].ToMatrix() - poses[i].ToMatrix()).cwiseAbs().maxCoeff(), 1e-14);  // a few ulps
  WriteText(dir / "bad.txt", "1 0 0 0 0 1 0 0 0 0 1\n");
  EXPECT_EQ(ErrorOf([&] { ReadPoses(dir / "bad.txt"); }), dir / "bad.txt" + ":line 1: expected 12 numbers (3x4 world_from_lidar), got 11");
}

TEST(PosesIo, OxtsFollowTheDevkitMercatorConvention) {
  TempDir dir;
  fs::create_directories(dir.path() / "oxts" / "data");
  // Record 0 at 49 deg N heading east; record 1 0.0001 deg further east,
  // 2 m higher, turned to heading north (yaw = 90 deg).
  auto record = [](double lat, double lon, double alt, double yaw) {
    char buf[200];
    std::snprintf(buf, sizeof(buf), "%.17g %.17g %.17g 0 0 %.17g", lat, lon, alt, yaw);
    std::string s = buf;
    for (int i = 6; i < 30; ++i) s += " 0";
    return s + "\n";
  };
  WriteText((dir.path() / "oxts/data/0000000000.txt").string(), record(49.0, 8.4, 110.0, 0.0));
  WriteText((dir.path() / "oxts/data/0000000001.txt").string(), record(49.0, 8.4001, 112.0, M_PI / 2));
  const auto poses = OxtsToPoses(ReadOxtsFolder((dir.path() / "oxts").string()));
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_LT(poses[0].ToMatrix().cwiseAbs().maxCoeff() - 1.0, 1e-15);
  // Independent truth: along a parallel the devkit's scaled Mercator x is the
  // arc length er * cos(lat) * dlon (exact for the scale cos(lat0), lat = lat0).
  const double east = 6378137.0 * std::cos(49.0 * M_PI / 180) * 0.0001 * M_PI / 180;  // ~7.30 m
  EXPECT_NEAR(poses[1].translation.x(), east, 1e-6);  // 1e-6 m: double rounding of 4e6 m coordinates
  EXPECT_NEAR(poses[1].translation.y(), 0.0, 1e-6);
  EXPECT_NEAR(poses[1].translation.z(), 2.0, 1e-9);
  EXPECT_LT((poses[1].rotation * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);  // faces north
  WriteText(dir / "short.txt", "49 8.4 110\n");
  EXPECT_NE(ErrorOf([&] { ReadOxtsRecord(dir / "short.txt"); }).find("expected 30 oxts values, got 3"), std::string::npos);
}

// ---------------------------------------------------------------------------
// Point clouds

LidarCloud RandomCloud(int n) {
  RandomStream rng(3, 0, 0, "io_cloud");
  LidarCloud c(n);
  for (auto& p : c) p = {float(rng.Uniform(-80, 80)), float(rng.Uniform(-80, 80)), float(rng.Uniform(-3, 3)), float(rng.Uniform())};
  return c;
}

void ExpectSameCloud(const LidarCloud& a, const LidarCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {  // float32 in all three formats: exact
    ASSERT_EQ(a[i].x, b[i].x) << i;
    ASSERT_EQ(a[i].y, b[i].y) << i;
    ASSERT_EQ(a[i].z, b[i].z) << i;
    ASSERT_EQ(a[i].reflectance, b[i].reflectance) << i;
  }
}

TEST(PointCloudIo, BinPcdPlyRoundTripExactly) {
  TempDir dir;
  const LidarCloud cloud = RandomCloud(1000);
  WriteVelodyneBin(dir / "a.bin", cloud);
  EXPECT_EQ(fs::file_size(dir / "a.bin"), 16000u);
  ExpectSameCloud(cloud, ReadVelodyneBin(dir / "a.bin"));
  WritePcd(dir / "a.pcd", cloud);
  ExpectSameCloud(cloud, ReadPcd(dir / "a.pcd"));
  WritePly(dir / "a.ply", cloud);
  ExpectSameCloud(cloud, ReadPly(dir / "a.ply"));
  ExpectSameCloud(cloud, ReadPointCloud(dir / "a.ply"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 3);  // no temporaries
}

TEST(PointCloudIo, BadBinFilesNameFileAndReason) {
  TempDir dir;
  WriteText(dir / "odd.bin", std::string(33, '\0'));
  EXPECT_EQ(ErrorOf([&] { ReadVelodyneBin(dir / "odd.bin"); }),
            dir / "odd.bin" + ":byte 32: size 33 bytes is not a multiple of 16 (float32 x,y,z,reflectance)");
  WriteText(dir / "empty.bin", "");
  EXPECT_NE(ErrorOf([&] { ReadVelodyneBin(dir / "empty.bin"); }).find("empty file"), std::string::npos);
  LidarCloud cloud = RandomCloud(5);
  WriteVelodyneBin(dir / "nan.bin", cloud);
  {  // corrupt point 3's y in place
    std::fstream f(dir / "nan.bin", std::ios::in | std::ios::out | std::ios::binary);
    const float nan = NAN;
    f.seekp(3 * 16 + 4);
    f.write(reinterpret_cast<const char*>(&nan), 4);
  }
  EXPECT_EQ(ErrorOf([&] { ReadVelodyneBin(dir / "nan.bin"); }), dir / "nan.bin" + ":point 3: non-finite value (NaN or Inf) in point 3");
  cloud[2].z = INFINITY;
  EXPECT_THROW(WriteVelodyneBin(dir / "inf.bin", cloud), InputError);
  EXPECT_FALSE(fs::exists(dir / "inf.bin"));
  // Junk and truncated PCD/PLY: an InputError naming the file, never a crash
  // (PCL 1.13's reader segfaults on the first one; calica's own readers and
  // their malformed-input tests: point_cloud_io_test.cc).
  WriteText(dir / "junk.pcd", "not a pcd\n");
  EXPECT_NE(ErrorOf([&] { ReadPcd(dir / "junk.pcd"); }).find(dir / "junk.pcd"), std::string::npos);
  WritePcd(dir / "ok.pcd", RandomCloud(100));
  const std::string pcd = ReadFileBytes(dir / "ok.pcd");
  WriteText(dir / "cut.pcd", pcd.substr(0, pcd.size() - 100));
  EXPECT_NE(ErrorOf([&] { ReadPcd(dir / "cut.pcd"); }).find(dir / "cut.pcd"), std::string::npos);
  WriteText(dir / "junk.ply", "not a ply\n");
  EXPECT_NE(ErrorOf([&] { ReadPly(dir / "junk.ply"); }).find(dir / "junk.ply"), std::string::npos);
  WritePly(dir / "ok.ply", RandomCloud(100));
  const std::string ply = ReadFileBytes(dir / "ok.ply");
  WriteText(dir / "cut.ply", ply.substr(0, ply.size() - 100));
  EXPECT_NE(ErrorOf([&] { ReadPly(dir / "cut.ply"); }).find(dir / "cut.ply"), std::string::npos);
}

TEST(AtomicFile, FailedWriteLeavesTheOldFileAndNoTemporary) {
  TempDir dir;
  WriteFileAtomically(dir / "out.txt", "old");
  EXPECT_THROW(WriteAtomically(dir / "out.txt",
                               [](const std::string& tmp) {
                                 WriteText(tmp, "half");
                                 throw InputError(tmp, "", "simulated failure");
                               }),
               InputError);
  EXPECT_EQ(ReadFileBytes(dir / "out.txt"), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

// ---------------------------------------------------------------------------
// Images

TEST(ImageIo, PngRoundTripAndSizeCheck) {
  TempDir dir;
  cv::Mat image(37, 53, CV_8UC3);
  cv::randu(image, 0, 255);
  WritePng(dir / "a.png", image);
  const cv::Mat back = ReadImage(dir / "a.png", cv::Size(53, 37));
  EXPECT_EQ(cv::norm(image, back, cv::NORM_INF), 0);  // PNG is lossless
  EXPECT_EQ(ReadPngSize(dir / "a.png"), cv::Size(53, 37));
  EXPECT_EQ(ErrorOf([&] { ReadImage(dir / "a.png", cv::Size(1242, 375)); }), dir / "a.png" + ": image size 53x37, expected 1242x375");
  WriteText(dir / "fake.png", "this is not a png");
  EXPECT_EQ(ErrorOf([&] { ReadImage(dir / "fake.png"); }), dir / "fake.png" + ": not a readable image (calica reads PNG and JPEG)");
  EXPECT_NE(ErrorOf([&] { ReadPngSize(dir / "fake.png"); }).find("not a readable image"), std::string::npos);
}

TEST(ImageIo, ExrRoundTripWithChannelsAndPose) {
  TempDir dir;
  ExrImage exr;
  exr.width = 31;
  exr.height = 17;
  for (const char* name : {"Z", "N.X", "N.Y", "N.Z", "id"}) {
    cv::Mat m(exr.height, exr.width, CV_32FC1);
    cv::randu(m, -100.f, 100.f);
    exr.channels[name] = m;
  }
  const Rigid3d world_from_camera(QuaternionFromRotationVector(Eigen::Vector3d(0.1, -0.7, 2.0)), Eigen::Vector3d(12.5, -3.25, 1.75));
  exr.poses["world_from_camera"] = world_from_camera;
  exr.strings["calica_frame"] = "0000000042";
  WriteExr(dir / "d.exr", exr);
  const ExrImage back = ReadExr(dir / "d.exr");
  EXPECT_EQ(back.width, 31);
  EXPECT_EQ(back.height, 17);
  ASSERT_EQ(back.channels.size(), 5u);
  for (const auto& [name, m] : exr.channels) EXPECT_EQ(cv::norm(m, back.Channel(name), cv::NORM_INF), 0) << name;  // float32, lossless ZIP
  ASSERT_EQ(back.poses.count("world_from_camera"), 1u);
  // M44d holds doubles: exact up to the quaternion <-> matrix conversion.
  EXPECT_LT((back.poses.at("world_from_camera").ToMatrix() - world_from_camera.ToMatrix()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(back.strings.at("calica_frame"), "0000000042");
  {  // The documented layout, read with OpenEXR directly: Imath row-vector
     // convention, translation in row 3, R transposed in the top-left block.
    Imf::InputFile raw((dir / "d.exr").c_str());
    const auto* m = raw.header().findTypedAttribute<Imf::M44dAttribute>("world_from_camera");
    ASSERT_NE(m, nullptr);
    EXPECT_EQ(m->value()[3][0], 12.5);
    EXPECT_EQ(m->value()[3][1], -3.25);
    EXPECT_EQ(m->value()[3][2], 1.75);
    const Eigen::Matrix3d r = world_from_camera.rotation.toRotationMatrix();
    EXPECT_NEAR(m->value()[0][1], r(1, 0), 1e-15);
    EXPECT_EQ(m->value()[0][3], 0.0);
    EXPECT_EQ(m->value()[3][3], 1.0);
  }
  // Selected channels only; a missing one is named.
  EXPECT_EQ(ReadExr(dir / "d.exr", {"Z"}).channels.size(), 1u);
  EXPECT_EQ(ErrorOf([&] { ReadExr(dir / "d.exr", {"Z", "depth"}); }), dir / "d.exr" + ":channel depth: missing EXR channel 'depth'");
  EXPECT_EQ(ErrorOf([&] { back.Channel("rgb", dir / "d.exr"); }), dir / "d.exr" + ":channel rgb: missing EXR channel 'rgb'");
  WriteText(dir / "bad.exr", "not an exr");
  EXPECT_NE(ErrorOf([&] { ReadExr(dir / "bad.exr"); }).find(dir / "bad.exr" + ": not a readable EXR file"), std::string::npos);
  // NaN never reaches a file.
  exr.channels["Z"].at<float>(3, 4) = NAN;
  EXPECT_THROW(WriteExr(dir / "nan.exr", exr), ConfigError);
  EXPECT_FALSE(fs::exists(dir / "nan.exr"));
}

// ---------------------------------------------------------------------------
// calib_usm.json and calibration_truth.csv

TEST(CalibJson, CalibUsmJsonRoundTripsAndHasTheDesignLayout) {
  TempDir dir;
  Calibration theta = RandomTheta(11, /*xi=*/0.48);
  theta.k = {0.01, -0.002, 1e-4, -2e-4};
  WriteCalibUsmJson(dir / "calib_usm.json", theta);
  ExpectSameTheta(theta, ReadCalibUsmJson(dir / "calib_usm.json"), 1e-15);  // shortest round-trip doubles
  const auto j = nlohmann::json::parse(ReadFileBytes(dir / "calib_usm.json"));
  for (const char* key : {"camera", "width", "height", "f", "xi", "cx", "cy", "k", "cam_from_lidar"}) EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["cam_from_lidar"]["q"][0].get<double>(), theta.cam_from_lidar.rotation.w());  // w first
  // The DESIGN.md example verbatim.
  WriteText(dir / "design.json",
            R"({"camera": "02", "width": 1242, "height": 375, "f": 1067.9, "xi": 0.48,
 "cx": 609.6, "cy": 172.9, "k": [0, 0, 0, 0],
 "cam_from_lidar": {"q": [1, 0, 0, 0], "t": [0.1, 0.2, 0.3]}})");
  const Calibration d = ReadCalibUsmJson(dir / "design.json");
  EXPECT_EQ(d.f, 1067.9);
  EXPECT_EQ(d.xi, 0.48);
  EXPECT_EQ(d.cam_from_lidar.translation.z(), 0.3);
}

TEST(CalibJson, ErrorsNameFileAndKey) {
  TempDir dir;
  WriteText(dir / "a.json", R"({"camera": "02", "width": 10, "height": 10, "f": 1, "xi": 0, "cx": 1, "cy": 1,
                                 "cam_from_lidar": {"q": [1, 0, 0], "t": [0, 0, 0]}})");
  EXPECT_EQ(ErrorOf([&] { ReadCalibUsmJson(dir / "a.json"); }),
            dir / "a.json" + ":key cam_from_lidar.q: cam_from_lidar.q must be an array of 4 numbers");
  WriteText(dir / "b.json", R"({"camera": "02", "width": 10, "height": 10, "xi": 0})");
  EXPECT_EQ(ErrorOf([&] { ReadCalibUsmJson(dir / "b.json"); }), dir / "b.json" + ":key f: missing key f");
  WriteText(dir / "c.json", "{\"camera\": ");
  EXPECT_NE(ErrorOf([&] { ReadCalibUsmJson(dir / "c.json"); }).find("invalid JSON"), std::string::npos);
  // A key twice (nlohmann keeps the last silently), a number beyond the
  // double range, and xi outside the model's domain: each names the file.
  const std::string good = R"("camera": "02", "width": 10, "height": 10, "f": 1, "cx": 1, "cy": 1,
                               "cam_from_lidar": {"q": [1, 0, 0, 0], "t": [0, 0, 0]})";
  WriteText(dir / "dup.json", "{" + good + R"(, "xi": 0, "xi": 0.5})");
  EXPECT_EQ(ErrorOf([&] { ReadCalibUsmJson(dir / "dup.json"); }),
            dir / "dup.json" + ": invalid JSON: duplicate key \"xi\" in one object");
  WriteText(dir / "dup2.json", R"({"camera": "02", "width": 10, "height": 10, "f": 1, "xi": 0, "cx": 1, "cy": 1,
                                    "cam_from_lidar": {"q": [1, 0, 0, 0], "t": [0, 0, 0], "t": [1, 0, 0]}})");
  EXPECT_NE(ErrorOf([&] { ReadCalibUsmJson(dir / "dup2.json"); }).find("duplicate key \"t\""), std::string::npos);
  WriteText(dir / "big.json", "{" + good + R"(, "xi": 1e400})");
  EXPECT_EQ(ErrorOf([&] { ReadCalibUsmJson(dir / "big.json"); }).rfind(dir / "big.json" + ": invalid JSON", 0), 0u);
  WriteText(dir / "xi.json", "{" + good + R"(, "xi": 5})");
  EXPECT_EQ(ErrorOf([&] { ReadCalibUsmJson(dir / "xi.json"); }), dir / "xi.json" + ": invalid calibration: xi must be <= 3");
  Calibration bad = RandomTheta(1);
  bad.cx = NAN;
  EXPECT_THROW(WriteCalibUsmJson(dir / "d.json", bad), ConfigError);
  EXPECT_FALSE(fs::exists(dir / "d.json"));
}

TEST(CalibJson, TruthCsvRoundTrip) {
  TempDir dir;
  const Calibration nominal = RandomTheta(20, 0.3);
  std::vector<TruthRow> rows;
  for (int i = 0; i < 5; ++i) rows.push_back({i, 0.1 * i, RandomTheta(21 + i, 0.3 + 0.01 * i)});
  WriteCalibrationTruthCsv(dir / "calibration_truth.csv", rows);
  EXPECT_EQ(ReadFileBytes(dir / "calibration_truth.csv").substr(0, 45), std::string(kTruthCsvHeader) + "\n");
  const auto back = ReadCalibrationTruthCsv(dir / "calibration_truth.csv", nominal);
  ASSERT_EQ(back.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(back[i].frame, rows[i].frame);
    EXPECT_EQ(back[i].time_s, rows[i].time_s);
    ExpectSameTheta(rows[i].theta, back[i].theta, 1e-15);
  }
  WriteText(dir / "bad.csv", std::string(kTruthCsvHeader) + "\n0,0,700,0,600,180,1,0,0,0,0,x,0\n");
  EXPECT_EQ(ErrorOf([&] { ReadCalibrationTruthCsv(dir / "bad.csv", nominal); }),
            dir / "bad.csv" + ":line 2: column ty: 'x' is not a finite number");
}

}  // namespace
}  // namespace calica
