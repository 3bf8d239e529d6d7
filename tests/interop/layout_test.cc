// `calica sim --layout` and `calica convert` against the KITTI loaders' file
// rules (tests/interop/kitti_loader_rules.py, written from pykitti's raw /
// odometry classes and the raw devkit, independent of calica's code), applied
// to calica's output and to the real KITTI samples alike; the round trip
// raw -> odometry -> raw; the oxts trajectory against poses.txt; and the
// three layouts read back as the same frames.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "../app/calica_runner.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/kitti_io.h"
#include "interop/kitti_layout.h"

namespace calica {
namespace {

const std::string kRules = std::string(CALICA_SOURCE_DIR) + "/tests/interop/kitti_loader_rules.py";

// Every regular file under `root` (relative path -> bytes).
std::map<std::string, std::string> Tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = Slurp(e.path());
  return files;
}

Result Shell(const std::string& cmd) {
  const std::string out = fs::temp_directory_path() / ("layout_shell_" + std::to_string(getpid()));
  const int status = std::system((cmd + " >'" + out + "' 2>&1").c_str());
  Result r;
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(out);
  fs::remove(out);
  return r;
}

class LayoutTest : public CalicaRunner {
 protected:
  // One 4-frame city sequence with drift, rendered in each layout.
  std::string Sim(const std::string& out, const std::string& extra) const {
    const Result r = Calica("sim --scene city --frames 4 --seed 7 --drift thermal --quiet --out '" + out + "' " + extra);
    EXPECT_EQ(r.rc, 0) << r.out << r.err;
    return r.out;
  }
};

TEST_F(LayoutTest, KittiLoaderRulesPassOnCalicaOutputAndOnRealKitti) {
  Sim(dir_ / "raw", "--layout kitti-raw --kitti-date 2026_01_02 --kitti-drive 5");
  Sim(dir_ / "odo", "--layout kitti-odometry --kitti-drive 3");
  // calica's output: nothing may be missing.
  Result r = Shell("/usr/bin/python3 '" + kRules + "' raw '" + (dir_ / "raw") + "' 2026_01_02 0005");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(r.out.find("SKIP"), std::string::npos) << r.out;
  r = Shell("/usr/bin/python3 '" + kRules + "' odometry '" + (dir_ / "odo") + "' 03");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(r.out.find("SKIP"), std::string::npos) << r.out;
  // The real samples, shipped without timestamps and oxts; the object split's
  // calib/ files are the per-frame form of odometry's calib.txt.
  const std::string kitti = CALICA_KITTI_ROOT;
  if (!fs::exists(kitti + "/raw/2011_09_26")) GTEST_SKIP() << "no KITTI samples at " << kitti;
  r = Shell("/usr/bin/python3 '" + kRules + "' raw '" + kitti + "/raw' 2011_09_26 UNKNOWN --allow-missing timestamps,oxts");
  EXPECT_EQ(r.rc, 0) << r.out;
  for (const char* split : {"training", "testing"}) {
    r = Shell("/usr/bin/python3 '" + kRules + "' odometry '" + kitti + "/object' " + split + " --calib-keys object");
    EXPECT_EQ(r.rc, 0) << split << "\n" << r.out;
  }
}

TEST_F(LayoutTest, TheRulesCatchABrokenFile) {
  // The checker is not vacuous: a sweep cut short and an oxts record with 29
  // fields each fail.
  Sim(dir_ / "raw", "--layout kitti-raw");
  const fs::path drive = fs::path(dir_ / "raw") / "2026_01_01" / "2026_01_01_drive_0001_sync";
  fs::resize_file(drive / "velodyne_points/data/0000000001.bin", fs::file_size(drive / "velodyne_points/data/0000000001.bin") - 3);
  std::string oxts = Slurp(drive / "oxts/data/0000000002.txt");
  oxts = oxts.substr(oxts.find(' ') + 1);
  std::ofstream(drive / "oxts/data/0000000002.txt") << oxts;
  const Result r = Shell("/usr/bin/python3 '" + kRules + "' raw '" + (dir_ / "raw") + "' 2026_01_01 0001");
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("0000000001.bin"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0000000002.txt"), std::string::npos) << r.out;
}

TEST_F(LayoutTest, RawToOdometryAndBackGivesIdenticalFiles) {
  Sim(dir_ / "raw", "--layout kitti-raw --pcd");
  Result r = Calica("convert --data '" + (dir_ / "raw") + "' --layout kitti-odometry --pcd --out '" + (dir_ / "odo") + "'");
  ASSERT_EQ(r.rc, 0) << r.err;
  r = Calica("convert --data '" + (dir_ / "odo") + "' --layout kitti-raw --pcd --out '" + (dir_ / "back") + "'");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto a = Tree(dir_ / "raw"), b = Tree(dir_ / "back");
  ASSERT_GT(a.size(), 4u * 5);  // image, bin, exr, pcd, oxts per frame
  EXPECT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    const auto it = b.find(name);
    ASSERT_NE(it, b.end()) << name << " lost in the round trip";
    EXPECT_TRUE(it->second == bytes) << name << " differs after the round trip";
  }
}

TEST_F(LayoutTest, ThreeLayoutsReadAsTheSameFrames) {
  Sim(dir_ / "seq", "");
  Sim(dir_ / "raw", "--layout kitti-raw");
  Sim(dir_ / "odo", "--layout kitti-odometry");
  const Dataset calica = OpenDataset(dir_ / "seq");
  EXPECT_EQ(calica.layout, "calica");
  // A base folder holding one drive / sequence opens as that one.
  for (const auto& [path, layout] : {std::pair<std::string, std::string>{dir_ / "raw", "kitti-raw"},
                                     {dir_ / "odo", "kitti-odometry"}}) {
    const Dataset ds = OpenDataset(path);
    EXPECT_EQ(ds.kind, DatasetKind::kCalicaSequence);
    EXPECT_EQ(ds.layout, layout);
    ASSERT_EQ(ds.frames.size(), calica.frames.size());
    for (size_t i = 0; i < ds.frames.size(); ++i) {
      const DatasetFrame &f = ds.frames[i], &g = calica.frames[i];
      EXPECT_EQ(Slurp(f.image_path), Slurp(g.image_path)) << layout << " frame " << i;
      EXPECT_EQ(Slurp(f.cloud_path), Slurp(g.cloud_path)) << layout << " frame " << i;
      EXPECT_EQ(Slurp(f.depth_path), Slurp(g.depth_path)) << layout << " frame " << i;
      EXPECT_EQ(CalibrationToJson(f.nominal).dump(), CalibrationToJson(g.nominal).dump());
      ASSERT_TRUE(f.truth && g.truth);
      EXPECT_EQ(CalibrationToJson(*f.truth).dump(), CalibrationToJson(*g.truth).dump());
    }
    const Result info = Calica("info '" + path + "'");
    EXPECT_EQ(info.rc, 0) << info.err;
    EXPECT_NE(info.out.find("layout: " + layout + "\n"), std::string::npos) << info.out;
  }
  // Without calica's truth, the KITTI files alone give the pinhole of the
  // same central magnification f / (1 + xi) and the nominal extrinsics.
  const fs::path odo_seq = fs::path(dir_ / "odo") / "sequences" / "01";
  fs::remove(odo_seq / "calib_usm.json");
  const Dataset kitti = OpenDataset(odo_seq.string());
  EXPECT_EQ(kitti.kind, DatasetKind::kKittiOdometry);
  const Calibration& n = calica.frames[0].nominal;
  EXPECT_NEAR(kitti.frames[0].nominal.f, n.f / (1 + n.xi), 1e-9 * n.f);
  EXPECT_NEAR((kitti.frames[0].nominal.cam_from_lidar.translation - n.cam_from_lidar.translation).norm(), 0, 1e-12);
}

TEST_F(LayoutTest, OxtsGiveTheEgoTrajectoryBack) {
  // The devkit's convertOxtsToPose (OxtsToPoses) of the written oxts equals
  // poses.txt's world_from_lidar * lidar_from_imu relative to frame 0. The
  // bound: 17 significant digits of lat/lon in degrees are ~1e-14 relative,
  // ~1e-7 m at the earth's radius; 1e-6 m and 1e-9 rad leave a margin.
  Sim(dir_ / "raw", "--layout kitti-raw");
  const fs::path drive = fs::path(dir_ / "raw") / "2026_01_01" / "2026_01_01_drive_0001_sync";
  const std::vector<Rigid3d> oxts = OxtsToPoses(ReadOxtsFolder((drive / "oxts").string()));
  const std::vector<Rigid3d> world_from_lidar = ReadPoses((drive / "poses.txt").string());
  ASSERT_EQ(oxts.size(), world_from_lidar.size());
  const Rigid3d imu0_from_world = (world_from_lidar[0] * VeloFromImu()).Inverse();
  for (size_t i = 0; i < oxts.size(); ++i) {
    const Rigid3d expected = imu0_from_world * world_from_lidar[i] * VeloFromImu();
    EXPECT_NEAR((oxts[i].translation - expected.translation).norm(), 0, 1e-6) << "frame " << i;
    EXPECT_NEAR(oxts[i].rotation.angularDistance(expected.rotation), 0, 1e-9) << "frame " << i;
  }
  // The ego speed of the city rig moves the car: the poses are not all equal.
  EXPECT_GT((oxts.back().translation - oxts.front().translation).norm(), 0.1);
  // The velocities agree with the displacement over the sequence.
  const OxtsRecord first = ReadOxtsRecord((drive / "oxts/data/0000000000.txt").string());
  const double speed = std::hypot(first.values[6], first.values[7]);
  const double mean_speed = (oxts.back().translation - oxts.front().translation).norm() / 0.3;
  EXPECT_NEAR(speed, mean_speed, 0.05 * mean_speed);
}

TEST_F(LayoutTest, BadLayoutOptionsAndConflictsExitTwo) {
  ExpectOneLineError("sim --scene city --frames 1 --out '" + (dir_ / "x") + "' --layout kitti", {"--layout"});
  ExpectOneLineError("sim --scene city --frames 1 --out '" + (dir_ / "x") + "' --layout kitti-raw --kitti-date 2026_13_01",
                     {"--kitti-date"});
  ExpectOneLineError("sim --scene city --frames 1 --out '" + (dir_ / "x") + "' --layout kitti-odometry --kitti-drive 100",
                     {"--kitti-drive"});
  ExpectOneLineError("sim --scene city --frames 2 --out '" + (dir_ / "x") + "' --layout kitti-raw --shard 0/2", {"--shard"});
  // A day's calib files belong to one rig: a rig that differs from the one
  // already in the day (here: the file edited) stops before writing.
  Sim(dir_ / "raw", "--layout kitti-raw --kitti-drive 1");
  const std::string day_calib = fs::path(dir_ / "raw") / "2026_01_01" / "calib_cam_to_cam.txt";
  std::ofstream(day_calib, std::ios::app) << "corner_dist_extra: 1\n";
  const std::string before = Slurp(day_calib);
  const Result r = Calica("sim --scene city --frames 1 --quiet --layout kitti-raw --kitti-drive 2 --out '" +
                          (dir_ / "raw") + "'");
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("calib_cam_to_cam.txt"), std::string::npos) << r.err;
  EXPECT_EQ(Slurp(day_calib), before);
  EXPECT_FALSE(fs::exists(fs::path(dir_ / "raw") / "2026_01_01" / "2026_01_01_drive_0002_sync"));
  // A KITTI folder has no calica truth to derive a layout from.
  const std::string kitti = CALICA_KITTI_ROOT;
  if (fs::exists(kitti + "/object/testing"))
    ExpectOneLineError("convert --data '" + kitti + "/object/testing' --layout kitti-raw --out '" + (dir_ / "y") + "'",
                       {"object/testing", "not a calica sequence"});
}

}  // namespace
}  // namespace calica
