// The real KITTI samples of ../shared/data/kitti (SOURCES.md) through the
// core readers: every file loads, every frame's own theta projects its cloud
// into its image, and the raw and object calibration of 2011_09_26 agree.
// Skips with a message when the folder is absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "core/dataset.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/kitti_io.h"
#include "core/point_cloud_io.h"

namespace calica {
namespace {

namespace fs = std::filesystem;

const fs::path kRoot = CALICA_KITTI_ROOT;

#define SKIP_WITHOUT_KITTI()                                                                          \
  if (!fs::is_directory(kRoot / "object")) GTEST_SKIP() << "KITTI samples not found at " << kRoot     \
                                                        << " (see DESIGN.md: ../shared/data/kitti)"

std::vector<fs::path> FilesWithExtension(const std::string& ext) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(kRoot))
    if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(KittiData, EveryCalibrationFileLoads) {
  SKIP_WITHOUT_KITTI();
  // Raw day calibrations (both colour cameras where cam_to_cam exists).
  for (const char* cam : {"02", "03"}) {
    const Calibration t = ReadKittiRawTheta((kRoot / "raw/2011_09_26/calib_cam_to_cam.txt").string(),
                                            (kRoot / "raw/2011_09_26/calib_velo_to_cam.txt").string(), cam);
    EXPECT_EQ(t.Validate(), "");
    EXPECT_EQ(t.width, 1242);
    EXPECT_EQ(t.height, 375);
  }
  // 2011_09_28: reformatted file (blank lines, trailing spaces), no velo_to_cam of that day.
  const KittiCalibFile c28 = KittiCalibFile::Read((kRoot / "raw/2011_09_28/calib_cam_to_cam.txt").string());
  EXPECT_EQ(c28.Text("calib_time"), "09-Jan-2012 13:58:50");
  EXPECT_EQ(c28.Numbers("T_02", 3)[2], 4.637624e-03);  // the line with trailing spaces
  EXPECT_EQ(c28.Numbers("S_rect_02", 2), (std::vector<double>{1224, 370}));
  const KittiCalibFile v03 = KittiCalibFile::Read((kRoot / "raw/2011_10_03/calib_velo_to_cam.txt").string());
  EXPECT_EQ(v03.Numbers("T", 3)[2], -2.918589e-01);
  const KittiCalibFile imu = KittiCalibFile::Read((kRoot / "raw/2011_09_26/calib_imu_to_velo.txt").string());
  EXPECT_EQ(imu.Numbers("R", 9).size(), 9u);
  // Every object calib (training, testing, the raw frame's shipped copy), both cameras.
  int object_files = 0;
  for (const fs::path& p : FilesWithExtension(".txt")) {
    const std::string parent = p.parent_path().filename().string();
    if (parent != "calib" && p.filename() != "calib_object_format_as_shipped.txt") continue;
    const KittiCalibFile f = KittiCalibFile::Read(p.string());
    for (const char* cam : {"02", "03"}) EXPECT_EQ(ThetaFromKittiObject(f, cam, 1242, 375).Validate(), "") << p;
    EXPECT_EQ(f.Numbers("Tr_imu_to_velo", 12).size(), 12u);
    ++object_files;
  }
  EXPECT_EQ(object_files, 13 + 4 + 1);  // SOURCES.md: 13 training, 4 testing, 1 raw frame copy
}

TEST(KittiData, EveryVelodyneScanLoads) {
  SKIP_WITHOUT_KITTI();
  const auto files = FilesWithExtension(".bin");
  EXPECT_EQ(files.size(), 13u + 4u + 1u);
  for (const fs::path& p : files) {
    const LidarCloud cloud = ReadVelodyneBin(p.string());
    EXPECT_EQ(cloud.size() * 16, fs::file_size(p)) << p;
    // SOURCES.md checks: 110k-127k points, |x|,|y| <= 80 m, reflectance in [0, 0.99].
    EXPECT_GE(cloud.size(), 110000u) << p;
    EXPECT_LE(cloud.size(), 127000u) << p;
    for (const LidarPoint& q : cloud) {
      ASSERT_LE(std::abs(q.x), 80.f) << p;
      ASSERT_LE(std::abs(q.y), 80.f) << p;
      ASSERT_GE(q.reflectance, 0.f) << p;
      ASSERT_LE(q.reflectance, 1.f) << p;
    }
  }
}

TEST(KittiData, EveryImageLoads) {
  SKIP_WITHOUT_KITTI();
  const auto files = FilesWithExtension(".png");
  EXPECT_EQ(files.size(), 13u + 4u + 2u);
  const std::vector<cv::Size> kittiSizes = {{1242, 375}, {1224, 370}, {1238, 374}};  // SOURCES.md
  for (const fs::path& p : files) {
    const cv::Mat image = ReadImage(p.string());
    EXPECT_EQ(image.type(), CV_8UC3) << p;
    EXPECT_EQ(ReadPngSize(p.string()), image.size()) << p;  // IHDR parser vs full decode
    EXPECT_NE(std::find(kittiSizes.begin(), kittiSizes.end(), image.size()), kittiSizes.end()) << p;
  }
}

// 2011_09_26 raw day files vs the object-format file of a 2011_09_26 frame.
// SOURCES.md states the numbers are identical (max difference 0.0), so the
// two code paths must agree to rounding: 1e-9 is far above double rounding
// of a 3x3 product (~1e-15) and far below any real calibration difference.
TEST(KittiData, RawAndObjectCalibrationOfTheSameDayAgree) {
  SKIP_WITHOUT_KITTI();
  for (const char* cam : {"02", "03"}) {
    const Calibration raw = ReadKittiRawTheta((kRoot / "raw/2011_09_26/calib_cam_to_cam.txt").string(),
                                              (kRoot / "raw/2011_09_26/calib_velo_to_cam.txt").string(), cam);
    const Calibration obj =
        ThetaFromKittiObject(KittiCalibFile::Read((kRoot / "object/training/calib/000001.txt").string()), cam, 1242, 375);
    EXPECT_NEAR(raw.f, obj.f, 1e-9);
    EXPECT_NEAR(raw.cx, obj.cx, 1e-9);
    EXPECT_NEAR(raw.cy, obj.cy, 1e-9);
    EXPECT_EQ(raw.xi, 0.0);
    EXPECT_LT((raw.cam_from_lidar.ToMatrix() - obj.cam_from_lidar.ToMatrix()).cwiseAbs().maxCoeff(), 1e-9) << cam;
  }
}

// Independent truth for theta: the devkit's projection y = P * R0 * Tr * x
// (readme: "Y = P_rect_xx * R_rect_00 * (R|T)_velo_to_cam * X") built from
// the raw numbers of the file, without the K [I | b] factorisation.
TEST(KittiData, ThetaReproducesTheDevkitProjection) {
  SKIP_WITHOUT_KITTI();
  const KittiCalibFile f = KittiCalibFile::Read((kRoot / "object/training/calib/000000.txt").string());
  Eigen::Matrix4d r0 = Eigen::Matrix4d::Identity(), tr = Eigen::Matrix4d::Identity();
  r0.topLeftCorner<3, 3>() = f.Matrix<3, 3>("R0_rect");
  tr.topRows<3>() = f.Matrix<3, 4>("Tr_velo_to_cam");
  const LidarCloud cloud = ReadVelodyneBin((kRoot / "object/training/velodyne/000000.bin").string());
  for (const char* cam : {"02", "03"}) {
    const Eigen::Matrix<double, 3, 4> p = f.Matrix<3, 4>(std::string(cam) == "02" ? "P2" : "P3");
    const Calibration theta = ThetaFromKittiObject(f, cam, 1224, 370);
    double max_err = 0;
    int checked = 0;
    for (size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3d y = p * r0 * tr * cloud[i].position().homogeneous();
      if (y.z() < 1.0 || !theta.InImage(y.hnormalized())) continue;  // in view, >= 1 m ahead
      const auto uv = theta.ProjectLidarPoint(cloud[i].position());
      ASSERT_TRUE(uv.has_value());
      max_err = std::max(max_err, (*uv - y.hnormalized()).norm());
      ++checked;
    }
    EXPECT_GT(checked, 15000);
    // R0_rect and Tr_velo_to_cam are orthonormal only to ~1e-7 and Rigid3d
    // re-orthonormalises them; for a point in view (|X| / z < 1.4) that moves
    // its pixel by about f * 1e-7 * |X| / z ~ 1e-4 px. 1e-3 px leaves 10x margin
    // and still fails for any real error (a missing baseline is ~60 px).
    EXPECT_LT(max_err, 1e-3) << cam;
  }
}

// Points of each frame's cloud inside its image, projected with the frame's
// own theta (Calibration::ProjectLidarPoint + InImage, pixel centres at
// integers so the image spans [-0.5, w - 0.5) x [-0.5, h - 0.5)).
// Golden counts: measured with this loader on 2026-12-14 (total points of the
// scan in the comment). Cross-checks:
//  - ThetaReproducesTheDevkitProjection above: theta agrees with the devkit
//    formula P2 * R0_rect * Tr_velo_to_cam to < 1e-3 px for points in view;
//  - SOURCES.md: for training 000000-000009 the in-image points under that
//    projection equal NVIDIA CUDA-PointPillars' velodyne_reduced scans
//    exactly (those files are not in the shared folder, so the counts here
//    are ours, with the [-0.5, w - 0.5) border convention of DESIGN.md).
// Asserted exactly: the computation is deterministic and any loader change
// (byte order, a dropped point, a wrong baseline or rectification) moves it.
const std::map<std::string, int> kInImageGolden = {
    {"object/training/000000", 20259},  // total 115384 (2011_09_28, 1224x370)
    {"object/training/000001", 18608},  // total 120268
    {"object/training/000002", 20181},  // total 126891
    {"object/training/000003", 18893},  // total 113110
    {"object/training/000004", 19044},  // total 115976
    {"object/training/000005", 19935},  // total 125086
    {"object/training/000006", 19451},  // total 110089 (2011_09_29, 1238x374)
    {"object/training/000007", 19398},  // total 122798
    {"object/training/000008", 17212},  // total 122555
    {"object/training/000009", 19392},  // total 123928
    {"object/training/000010", 16439},  // total 115875
    {"object/training/000021", 19801},  // total 125260
    {"object/training/000114", 19439},  // total 120002
    {"object/testing/000000", 20514},   // total 125635
    {"object/testing/000001", 19313},   // total 122109
    {"object/testing/000002", 17667},   // total 115604
    {"object/testing/000007", 18379},   // total 115236
    {"raw/2011_09_26_drive_UNKNOWN_sync/0000000001", 19264},  // total 116631
};

TEST(KittiData, FrameCloudsProjectIntoTheirImages) {
  SKIP_WITHOUT_KITTI();
  const std::vector<std::pair<std::string, Dataset>> datasets = {
      {"object/training", OpenDataset((kRoot / "object/training").string())},
      {"object/testing", OpenDataset((kRoot / "object/testing").string())},
      {"raw/2011_09_26_drive_UNKNOWN_sync", OpenDataset((kRoot / "raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync").string())}};
  size_t frames = 0;
  for (const auto& [name, dataset] : datasets) {
    for (const DatasetFrame& frame : dataset.frames) {
      const std::string key = name + "/" + frame.id;
      const LidarCloud cloud = ReadVelodyneBin(frame.cloud_path);
      const Calibration& theta = frame.nominal;
      // "Forward" points: azimuth within +-35 deg and elevation within +-10 deg
      // of the Lidar x axis, i.e. at least 3 deg inside the camera's half
      // fields of view (atan(cx / f) >= 40 deg, atan(cy / f) >= 13.4 deg on
      // all three KITTI days): nearly all of them must land in the image.
      int forward = 0, forward_in = 0, in_image = 0;
      for (const LidarPoint& p : cloud) {
        const auto uv = theta.ProjectLidarPoint(p.position());
        const bool in = uv && theta.InImage(*uv);
        in_image += in;
        if (p.x > 0 && std::abs(std::atan2(p.y, p.x)) < 35.0 * M_PI / 180 &&
            std::abs(std::atan2(p.z, std::hypot(p.x, p.y))) < 10.0 * M_PI / 180) {
          ++forward;
          forward_in += in;
        }
      }
      ASSERT_TRUE(kInImageGolden.count(key)) << key;
      EXPECT_EQ(in_image, kInImageGolden.at(key)) << key;
      EXPECT_GT(forward, 10000) << key;
      // Only points within ~0.3 m of the sensors can leave the image through
      // the Lidar-camera parallax; 0.99 allows for them.
      EXPECT_GE(forward_in, 0.99 * forward) << key << ": " << forward_in << " of " << forward;
      ++frames;
    }
  }
  EXPECT_EQ(frames, kInImageGolden.size());
}

}  // namespace
}  // namespace calica
