// `calica sim` sequences: the layout reads back through core's loaders, the
// cloud projected with the frame's truth row overlays the depth EXR (and with
// the nominal theta0 it does not once the drift is large), same seed gives
// identical bytes, and shards add up to the whole run.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/image_io.h"
#include "core/kitti_io.h"
#include "core/error.h"
#include "core/point_cloud_io.h"
#include "scenes/description.h"
#include "core/shard.h"
#include "sim/sequence_writer.h"

namespace calica {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 6;
constexpr int kShockFrame = 3;

std::string TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("calica_sequence_test_" + std::to_string(::getpid())) / name;
  fs::create_directories(p.parent_path());
  return p.string();
}

std::string DriftFile() {
  // A large shock (2 deg, 0.15 m, 60 px) at frame 3: frames 0..2 are nominal.
  const std::string path = TempDir("shock.yaml");
  std::ofstream(path) << "components:\n  - {profile: shock, frame: " << kShockFrame
                      << ", f_px: 60, xi: 0.0, rot_deg: 2.0, trans_m: 0.15}\n";
  return path;
}

SequenceOptions Options(const std::string& out) {
  SequenceOptions o;
  o.scene = "city";
  o.frames = kFrames;
  o.seed = 5;
  o.drift = DriftFile();
  o.out = out;
  o.progress = false;
  return o;
}

std::map<std::string, std::string> ReadTree(const std::string& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = ReadFileBytes(e.path().string());
  return files;
}

// Fraction of Lidar points (projected with theta onto non-edge pixels) whose
// camera z agrees with the EXR depth. Tolerance: 1% of the depth or 6 cm
// (3 sigma of the 2 cm range noise), whichever is larger; "non-edge" = the
// 3x3 depth neighbourhood varies by less than 2%, so a sub-pixel offset of the
// projection cannot pick the other side of an edge.
double Agreement(const LidarCloud& cloud, const cv::Mat& depth, const Calibration& theta) {
  int tested = 0, agree = 0;
  for (const LidarPoint& p : cloud) {
    const Eigen::Vector3d in_cam = theta.cam_from_lidar * p.position();
    const auto uv = theta.ProjectLidarPoint(p.position());
    if (!uv) continue;
    const int u = int(std::lround(uv->x())), v = int(std::lround(uv->y()));
    if (u < 1 || v < 1 || u >= depth.cols - 1 || v >= depth.rows - 1) continue;
    float lo = 1e9f, hi = 0;
    for (int dv = -1; dv <= 1; ++dv)
      for (int du = -1; du <= 1; ++du) {
        const float z = depth.at<float>(v + dv, u + du);
        lo = std::min(lo, z), hi = std::max(hi, z);
      }
    if (lo <= 0 || hi > 1.02f * lo) continue;
    ++tested;
    const double z = depth.at<float>(v, u);
    if (std::abs(z - in_cam.z()) < std::max(0.01 * z, 0.06)) ++agree;
  }
  return tested > 0 ? double(agree) / tested : 0.0;
}

class SequenceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    whole_ = TempDir("whole");
    WriteSequence(Options(whole_));
  }
  static void TearDownTestSuite() { fs::remove_all(fs::path(whole_).parent_path()); }
  static std::string whole_;
};
std::string SequenceTest::whole_;

TEST_F(SequenceTest, LayoutReadsBackThroughTheCoreLoaders) {
  const Dataset data = OpenDataset(whole_);
  EXPECT_EQ(data.kind, DatasetKind::kCalicaSequence);
  ASSERT_EQ(static_cast<int>(data.frames.size()), kFrames);
  for (const char* f : {"calib_cam_to_cam.txt", "calib_velo_to_cam.txt", "calib_usm.json", "calibration_truth.csv",
                        "poses.txt", "scene.yaml"})
    EXPECT_TRUE(fs::exists(fs::path(whole_) / f)) << f;
  const Calibration nominal = ReadCalibUsmJson(whole_ + "/calib_usm.json");
  EXPECT_DOUBLE_EQ(nominal.xi, 0.48);
  const std::vector<TruthRow> truth = ReadCalibrationTruthCsv(whole_ + "/calibration_truth.csv", nominal);
  ASSERT_EQ(static_cast<int>(truth.size()), kFrames);
  EXPECT_NEAR(truth[1].time_s, 0.1, 1e-12);
  EXPECT_EQ(truth[0].theta.f, nominal.f);                            // before the shock
  EXPECT_NEAR(std::abs(truth[kShockFrame].theta.f - nominal.f), 60.0, 1e-6);  // after it
  const cv::Mat image = ReadImage(data.frames[0].image_path, cv::Size(1242, 375));
  EXPECT_EQ(image.type(), CV_8UC3);
  EXPECT_GT(ReadVelodyneBin(data.frames[0].cloud_path).size(), 20000u);
  const cv::Mat depth = ReadDepthExr(whole_ + "/depth_02/data/0000000000.exr");
  EXPECT_EQ(depth.cols, 1242);
  // The scene description is re-runnable.
  EXPECT_NO_THROW(LoadSceneDescription(whole_ + "/scene.yaml"));
  // Each frame carries its row of poses.txt; the city's ego drives 8 m/s,
  // 0.8 m between frames (10 Hz).
  const std::vector<Rigid3d> poses = ReadPoses(whole_ + "/poses.txt");
  for (int k = 0; k < kFrames; ++k) {
    ASSERT_TRUE(data.frames[k].world_from_lidar.has_value()) << k;
    EXPECT_EQ(data.frames[k].world_from_lidar->translation, poses[k].translation) << k;
  }
  EXPECT_NEAR((data.frames[1].world_from_lidar->translation - data.frames[0].world_from_lidar->translation).norm(), 0.8, 0.05);
}

// DESIGN.md "Data layout": cv::imread (and so Python's cv2) reads the depth
// in metres, the same values calica's reader gives.
TEST_F(SequenceTest, DepthReadsThroughCvImread) {
  const std::string path = whole_ + "/depth_02/data/0000000001.exr";
  const cv::Mat ours = ReadDepthExr(path);
  const cv::Mat opencv = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  ASSERT_EQ(opencv.type(), CV_32FC1);
  ASSERT_EQ(opencv.size(), ours.size());
  EXPECT_EQ(cv::norm(opencv, ours, cv::NORM_INF), 0.0);
  double lo = 0, hi = 0;
  cv::minMaxLoc(opencv, &lo, &hi);
  EXPECT_EQ(lo, 0.0);  // sky
  EXPECT_GT(hi, 20.0);
  EXPECT_GT(cv::countNonZero(opencv), opencv.total() / 4);
}

TEST_F(SequenceTest, TruthAlignsAndNominalDoesNotAfterTheShock) {
  const Calibration nominal = ReadCalibUsmJson(whole_ + "/calib_usm.json");
  const std::vector<TruthRow> truth = ReadCalibrationTruthCsv(whole_ + "/calibration_truth.csv", nominal);
  for (int frame : {0, kFrames - 1}) {
    char name[16];
    std::snprintf(name, sizeof(name), "%010d", frame);
    const LidarCloud cloud = ReadVelodyneBin(whole_ + "/velodyne_points/data/" + name + ".bin");
    const cv::Mat depth = ReadDepthExr(whole_ + "/depth_02/data/" + name + ".exr");
    const double with_truth = Agreement(cloud, depth, truth[frame].theta);
    const double with_nominal = Agreement(cloud, depth, nominal);
    std::cout << "frame " << frame << ": agreement with truth " << with_truth << ", with nominal " << with_nominal << "\n";
    EXPECT_GT(with_truth, 0.95) << frame;  // the cross-sensor agreement bar (cross_sensor_test.cc)
    if (frame < kShockFrame) {
      EXPECT_EQ(with_truth, with_nominal);  // no drift yet: the same theta
    } else {
      EXPECT_LT(with_nominal, with_truth - 0.2) << frame;  // measured: 0.97 vs 0.13
    }
  }
}

TEST_F(SequenceTest, SameSeedSameBytes) {
  const std::string again = TempDir("again");
  WriteSequence(Options(again));
  EXPECT_EQ(ReadTree(again), ReadTree(whole_));
}

TEST_F(SequenceTest, ShardsAddUpToTheWholeRun) {
  const std::string sharded = TempDir("sharded");
  for (int k = 0; k < 2; ++k) {
    SequenceOptions o = Options(sharded);
    o.shard_index = k;
    o.shard_count = 2;
    WriteSequence(o);
    // After the first shard only its frames exist.
    if (k == 0) {
      EXPECT_FALSE(fs::exists(sharded + "/image_02/data/0000000005.png"));
    }
  }
  EXPECT_EQ(ReadTree(sharded), ReadTree(whole_));
}

TEST(Sequence, OptionsAndShardsAreChecked) {
  int k = 0, n = 0;
  ParseShard("1/4", &k, &n);
  EXPECT_EQ(k, 1);
  EXPECT_EQ(n, 4);
  EXPECT_THROW(ParseShard("4/4", &k, &n), ConfigError);
  EXPECT_THROW(ParseShard("1-4", &k, &n), ConfigError);
  EXPECT_THROW(ParseShard("a/2", &k, &n), ConfigError);
  int begin = 0, end = 0, covered = 0;
  for (int i = 0; i < 3; ++i) {
    ShardRange(10, i, 3, &begin, &end);
    EXPECT_EQ(begin, covered);
    covered = end;
  }
  EXPECT_EQ(covered, 10);
  SequenceOptions o;
  o.out = "x";
  o.frames = 0;
  EXPECT_FALSE(o.Check().empty());
}

TEST(Sequence, RefusesToReplaceAFolderThatIsNotASequence) {
  const std::string dir = TempDir("precious");
  fs::create_directories(dir);
  std::ofstream(dir + "/thesis.tex") << "do not delete";
  SequenceOptions o = Options(dir);
  o.frames = 1;
  EXPECT_THROW(WriteSequence(o), ConfigError);
  EXPECT_TRUE(fs::exists(dir + "/thesis.tex"));
  fs::remove_all(fs::path(dir).parent_path());
}

// A PID that no process has: a child that has exited and been reaped.
pid_t DeadPid() {
  const pid_t pid = fork();
  if (pid == 0) _exit(0);
  int status = 0;
  waitpid(pid, &status, 0);
  return pid;
}

// A killed run leaves ".NAME.tmp-PID" (and during the swap ".NAME.old-PID")
// beside SEQ: the next run into SEQ removes those of dead processes only,
// and nothing that merely looks like them.
TEST(Sequence, NextRunRemovesWorkFoldersOfDeadRunsOnly) {
  const fs::path root = TempDir("stale");
  fs::create_directories(root);
  const std::string dead = std::to_string(DeadPid()), dead2 = std::to_string(DeadPid());
  const std::string live = std::to_string(getppid());
  const fs::path outside = root / "outside";
  fs::create_directories(outside);
  std::ofstream(outside / "keep.txt") << "not ours";
  auto folder = [&](const std::string& name) {
    fs::create_directories(root / name / "image_02/data");
    std::ofstream(root / name / "image_02/data/0000000000.png") << "half a frame";
    return root / name;
  };
  const std::vector<fs::path> removed = {folder(".seq.tmp-" + dead), folder(".seq.old-" + dead2)};
  // An inner symlink of a stale folder is removed, not followed.
  fs::create_directory_symlink(outside, removed[0] / "link");
  const std::vector<fs::path> kept = {folder(".seq.tmp-" + live), folder(".seq.tmp-0" + dead),
                                      folder(".seq.tmp-" + dead + "x"), folder(".other.tmp-" + dead),
                                      folder("seq.tmp-" + dead), folder(".seq.tmp-"), folder(".seq.new-" + dead)};
  const fs::path link = root / (".seq.tmp-" + std::to_string(DeadPid()));
  fs::create_directory_symlink(outside, link);
  std::ofstream(root / (".seq.old-" + dead)) << "a file, not a folder";

  SequenceOptions o = Options((root / "seq").string());
  o.frames = 1;
  WriteSequence(o);
  EXPECT_TRUE(fs::exists(root / "seq/calib_usm.json"));
  for (const fs::path& p : removed) EXPECT_FALSE(fs::exists(fs::symlink_status(p))) << p;
  for (const fs::path& p : kept) EXPECT_TRUE(fs::exists(p / "image_02/data/0000000000.png")) << p;
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_TRUE(fs::exists(outside / "keep.txt"));
  EXPECT_TRUE(fs::is_regular_file(root / (".seq.old-" + dead)));
  // Nothing of this run's own is left beside SEQ.
  for (const auto& e : fs::directory_iterator(root))
    EXPECT_EQ(e.path().filename().string().find(".seq.tmp-" + std::to_string(getpid())), std::string::npos);
  fs::remove_all(root.parent_path());
}

// --raw-sweep: the camera files are byte-identical, and each sweep is the same
// rays expressed in the Lidar frame of their own firing instant. Re-expressing a
// raw point in the reference frame through poses.txt must give the compensated
// point: firing time dt = -azimuth / (2 pi 10 Hz) (lidar_model.h; a raw point is
// range times its laser direction, and hdl64e has no laser azimuth offsets, so
// the point's azimuth is its column's), the pose at t_k + dt interpolated from the
// frame poses k and k+1 (linear translation, slerped rotation). Tolerance 1 cm:
// this interpolation differs from the trajectory's own by its wobble (a 0.5 deg
// yaw and 0.15 m sinusoid) over 50 ms, which at ranges up to 120 m measured 4.2 mm;
// float rounding adds 0.01 mm. A sweep compensated to the wrong instant, or not at
// all, is off by up to 0.4 m.
TEST_F(SequenceTest, RawSweepIsTheCompensatedSweepAtEachFiringTime) {
  const std::string raw_dir = TempDir("raw");
  SequenceOptions o = Options(raw_dir);
  o.motion_compensation = false;
  WriteSequence(o);
  std::ifstream header(raw_dir + "/scene.yaml");
  std::string first_line;
  std::getline(header, first_line);
  EXPECT_NE(first_line.find(" --raw-sweep"), std::string::npos) << first_line;
  const std::vector<Rigid3d> poses = ReadPoses(raw_dir + "/poses.txt");
  ASSERT_EQ(static_cast<int>(poses.size()), kFrames);
  const int k = 2;
  char name[16];
  std::snprintf(name, sizeof(name), "%010d", k);
  for (const std::string& file :
       {"/image_02/data/" + std::string(name) + ".png", "/depth_02/data/" + std::string(name) + ".exr"})
    EXPECT_EQ(ReadFileBytes(raw_dir + file), ReadFileBytes(whole_ + file)) << file;
  const LidarCloud raw = ReadVelodyneBin(raw_dir + "/velodyne_points/data/" + name + ".bin");
  const LidarCloud comp = ReadVelodyneBin(whole_ + "/velodyne_points/data/" + name + ".bin");
  ASSERT_EQ(raw.size(), comp.size());
  ASSERT_GT(raw.size(), 20000u);
  const Rigid3d ref_from_world = poses[k].Inverse();
  const Eigen::Vector3d step = poses[k + 1].translation - poses[k].translation;  // per 0.1 s
  const Eigen::Quaterniond turn = poses[k].rotation.inverse() * poses[k + 1].rotation;
  double worst = 0, moved = 0;
  for (size_t i = 0; i < raw.size(); ++i) {
    const Eigen::Vector3d p = raw[i].position();
    const double dt = -std::atan2(p.y(), p.x()) / (2 * M_PI * 10.0);
    const double a = dt / 0.1;  // fraction of the frame step, in [-0.5, 0.5]
    const Rigid3d world_from_fire(poses[k].rotation * Eigen::Quaterniond::Identity().slerp(a, turn),
                                  poses[k].translation + a * step);
    const Eigen::Vector3d expected = ref_from_world * (world_from_fire * p);
    worst = std::max(worst, (expected - comp[i].position()).norm());
    moved = std::max(moved, (p - comp[i].position()).norm());
    EXPECT_EQ(raw[i].reflectance, comp[i].reflectance);
  }
  std::cout << "raw sweep: largest deviation from the compensated point " << worst << " m, largest shift " << moved
            << " m\n";
  EXPECT_LT(worst, 0.01);
  // The ego moves 8 m/s (the city's speed_mps): a side point fires up to 0.05 s
  // from the reference, so the raw sweep differs by up to 0.4 m.
  EXPECT_GT(moved, 0.3);
  EXPECT_LT(moved, 0.45);
}

}  // namespace
}  // namespace calica
