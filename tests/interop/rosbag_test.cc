// ROS 1 bags: what `calica sim --out X.bag` writes, read back by an
// independent reader (Debian's python3-rosbag, tests/interop/read_bag.py);
// `calica calibrate` on a bag against the same frames as a folder (a calica
// sequence and the real KITTI samples); a third-party bag (rgb8, uint8
// intensity, NaN points, a tf chain) through ExtractBag; bad bags.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "tests/app/bounded_runner.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/point_cloud_io.h"
#include "interop/kitti_layout.h"
#include "interop/rosbag_io.h"
#include "tests/interop/third_party_bag.h"

namespace calica {
namespace {

using nlohmann::json;
using testing_util::BagSpec;
using testing_util::WriteThirdPartyBag;

const std::string kModel = std::string(CALICA_ASSETS_DIR) + "/models/calica-s.safetensors";

json ReadBagWithPython(const std::string& bag) {
  const std::string out = bag + ".json";
  const std::string cmd = "/usr/bin/python3 '" + std::string(CALICA_SOURCE_DIR) + "/tests/interop/read_bag.py' '" + bag +
                          "' > '" + out + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return json::parse(Slurp(out));
}

// The per-frame numbers of a RESULT.json (all but the frame's file id).
json Predictions(const std::string& result_path) {
  json r = json::parse(Slurp(result_path));
  json frames = r.at("frames");
  for (auto& f : frames) f.erase("id");
  return frames;
}

class BagTest : public BoundedRunner {
 protected:
  void Sim(const std::string& out) const {
    const Result r = Calica("sim --scene city --frames 3 --seed 11 --drift thermal --quiet --out '" + out + "'");
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  // RESULT.json of `calibrate` on `data` in the loop protocol (believed
  // deviated, image as recorded), so the net corrects something.
  std::string Calibrate(const std::string& data, const std::string& name) const {
    const std::string out = dir_ / name;
    const Result r = Calica("calibrate --model '" + kModel + "' --data '" + data +
                            "' --inject-seed 5 --inject-into believed --threads 1 --out '" + out + "'");
    EXPECT_EQ(r.rc, 0) << r.err;
    return out;
  }
};

TEST_F(BagTest, SimBagHasTheTopicsCountsStampsAndEncodings) {
  Sim(dir_ / "seq");
  Sim(dir_ / "x.bag");
  const json bag = ReadBagWithPython(dir_ / "x.bag");
  const Dataset ds = OpenDataset(dir_ / "seq");
  ASSERT_EQ(ds.frames.size(), 3u);
  const std::vector<TruthRow> rows =
      ReadCalibrationTruthCsv(dir_ / "seq/calibration_truth.csv", ds.frames[0].nominal);
  const BagTopics topics;
  for (const auto& [topic, type] : std::vector<std::pair<std::string, std::string>>{
           {topics.image, "sensor_msgs/Image"},
           {topics.cloud, "sensor_msgs/PointCloud2"},
           {topics.camera_info, "sensor_msgs/CameraInfo"},
           {"/calica/truth", "std_msgs/String"}}) {
    ASSERT_TRUE(bag.contains(topic)) << topic << " missing in " << bag.dump();
    EXPECT_EQ(bag[topic]["type"], type);
    EXPECT_EQ(bag[topic]["count"], 3);
    for (size_t i = 0; i < 3; ++i)  // header stamps: 2026-01-01 12:00:00 UTC + t_i
      EXPECT_EQ(bag[topic]["stamps"][i].get<int64_t>(), 1767268800LL * 1000000000LL + std::llround(rows[i].time_s * 1e9))
          << topic << " message " << i;
  }
  EXPECT_EQ(bag["/tf_static"]["count"], 1);
  EXPECT_EQ(bag["/calica/calib_usm"]["count"], 1);
  const Calibration& nominal = ds.frames[0].nominal;
  for (size_t i = 0; i < 3; ++i) {
    const json& image = bag[topics.image]["messages"][i];
    EXPECT_EQ(image["encoding"], "bgr8");
    EXPECT_EQ(image["width"], nominal.width);
    EXPECT_EQ(image["height"], nominal.height);
    EXPECT_EQ(image["step"], 3 * nominal.width);
    EXPECT_EQ(image["bytes"], 3 * nominal.width * nominal.height);
    const json& cloud = bag[topics.cloud]["messages"][i];
    EXPECT_EQ(cloud["fields"], json::parse(R"([["x",0,7,1],["y",4,7,1],["z",8,7,1],["intensity",12,7,1]])"));
    EXPECT_EQ(cloud["point_step"], 16);
    EXPECT_EQ(cloud["is_bigendian"], false);
    EXPECT_EQ(cloud["width"].get<size_t>(), VelodyneBinPointCount(ds.frames[i].cloud_path));
    EXPECT_EQ(cloud["bytes"].get<size_t>(), fs::file_size(ds.frames[i].cloud_path));  // the .bin's bytes
    const json truth = json::parse(bag["/calica/truth"]["messages"][i]["data"].get<std::string>());
    EXPECT_EQ(truth["theta"], json::parse(CalibrationToJson(*ds.frames[i].truth).dump()));
  }
  // The camera info is the pinhole of the same central magnification.
  const json& info = bag[topics.camera_info]["messages"][0];
  EXPECT_DOUBLE_EQ(info["K"][0].get<double>(), nominal.f / (1 + nominal.xi));
  EXPECT_DOUBLE_EQ(info["K"][2].get<double>(), nominal.cx);
  // tf_static: parent = camera optical frame, child = Lidar, cam_from_lidar.
  const json& tf = bag["/tf_static"]["messages"][0]["transforms"][0];
  EXPECT_EQ(tf[0], bag[topics.image]["messages"][0]["frame_id"]);
  EXPECT_EQ(tf[1], bag[topics.cloud]["messages"][0]["frame_id"]);
  EXPECT_DOUBLE_EQ(tf[2][0].get<double>(), nominal.cam_from_lidar.translation.x());
  EXPECT_EQ(bag["/calica/calib_usm"]["messages"][0]["data"], Slurp(dir_ / "seq/calib_usm.json"));
  const Result info_cmd = Calica("info '" + (dir_ / "x.bag") + "'");
  EXPECT_EQ(info_cmd.rc, 0) << info_cmd.err;
  EXPECT_NE(info_cmd.out.find(topics.cloud), std::string::npos) << info_cmd.out;
  EXPECT_NE(info_cmd.out.find("sensor_msgs/PointCloud2"), std::string::npos) << info_cmd.out;
}

TEST_F(BagTest, CalibrateOnTheBagEqualsCalibrateOnTheFolder) {
  Sim(dir_ / "seq");
  Sim(dir_ / "x.bag");
  EXPECT_EQ(Predictions(Calibrate(dir_ / "x.bag", "bag.json")), Predictions(Calibrate(dir_ / "seq", "seq.json")));
  EXPECT_EQ(json::parse(Slurp(dir_ / "bag.json"))["data"], dir_ / "x.bag");
}

TEST_F(BagTest, RealKittiSamplesThroughABagCalibrateAsFromTheFolder) {
  const std::string kitti = CALICA_KITTI_ROOT;
  if (!fs::exists(kitti + "/raw/2011_09_26")) GTEST_SKIP() << "no KITTI samples at " << kitti;
  for (const std::string& folder : {kitti + "/raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync", kitti + "/object/testing"}) {
    const std::string bag = dir_ / "kitti.bag";
    const Result r = Calica("convert --data '" + folder + "' --out '" + bag + "'");
    ASSERT_EQ(r.rc, 0) << r.err;
    EXPECT_EQ(Predictions(Calibrate(bag, "bag.json")), Predictions(Calibrate(folder, "folder.json"))) << folder;
  }
  // The object training split mixes three days' calibrations: one bag holds one rig.
  ExpectOneLineError("convert --data '" + kitti + "/object/training' --out '" + (dir_ / "t.bag") + "'",
                     {"different nominal calibrations"});
}

TEST_F(BagTest, ThirdPartyBagExtractsWithTheTfChainAndTheDriversConventions) {
  WriteThirdPartyBag(dir_ / "car.bag", BagSpec());
  BagReadOptions options;
  options.topics = {"/cam/image", "/velodyne_points", "/cam/info"};
  ASSERT_EQ(ExtractBag(dir_ / "car.bag", options, dir_ / "seq"), 3);
  const Dataset ds = OpenDataset(dir_ / "seq");
  ASSERT_EQ(ds.frames.size(), 3u);
  const Calibration& theta = ds.frames[0].nominal;
  EXPECT_EQ(theta.f, 50);
  EXPECT_EQ(theta.xi, 0);
  EXPECT_FALSE(ds.frames[0].truth) << "a car's bag knows no truth";
  // cam_from_lidar = optical_from_base * base_from_velodyne: the Lidar origin
  // (base z 1.7) seen from the camera (base x 0.3, z 1.6): right 0, down
  // -0.1, forward -0.3.
  const Eigen::Vector3d origin = theta.cam_from_lidar * Eigen::Vector3d::Zero();
  EXPECT_NEAR((origin - Eigen::Vector3d(0, -0.1, -0.3)).norm(), 0, 1e-12);
  // A point 10 m ahead of the Lidar lies 10 m ahead of the camera.
  EXPECT_NEAR((theta.cam_from_lidar * Eigen::Vector3d(10, 0, 0)).z(), 9.7, 1e-12);
  const LidarCloud cloud = ReadVelodyneBin(ds.frames[0].cloud_path);
  ASSERT_EQ(cloud.size(), 2u) << "the NaN point (no return) is dropped";
  EXPECT_FLOAT_EQ(cloud[0].reflectance, 1.0f);   // uint8 255 / 255
  EXPECT_FLOAT_EQ(cloud[1].reflectance, 0.2f);   // 51 / 255
  const cv::Mat bgr = ReadImageBgr8(ds.frames[0].image_path);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 100, 200)) << "rgb8 stored as BGR";
}

TEST_F(BagTest, BadBagsExitTwoNamingTheTopic) {
  const std::string base = "calibrate --model none --refine --out '" + (dir_ / "r.json") +
                           "' --image-topic /cam/image --cloud-topic /velodyne_points --camera-info-topic /cam/info ";
  WriteThirdPartyBag(dir_ / "ok.bag", BagSpec());
  ExpectOneLineError("calibrate --model none --refine --out '" + (dir_ / "r.json") + "' --data '" + (dir_ / "ok.bag") +
                         "' --image-topic /nope --cloud-topic /velodyne_points",
                     {"ok.bag", "topic /nope", "no messages", "/cam/image"});
  BagSpec wrong_type;
  wrong_type.cloud_as_string = true;
  WriteThirdPartyBag(dir_ / "type.bag", wrong_type);
  ExpectOneLineError(base + "--data '" + (dir_ / "type.bag") + "'", {"type.bag", "topic /velodyne_points", "std_msgs/String"});
  BagSpec unsorted;
  unsorted.image_times = {1.0, 1.2, 1.1};
  WriteThirdPartyBag(dir_ / "unsorted.bag", unsorted);
  ExpectOneLineError(base + "--data '" + (dir_ / "unsorted.bag") + "'", {"topic /cam/image", "go back at message 2"});
  BagSpec unpaired;
  unpaired.cloud_times = {1.0, 1.2};  // the image at 1.1 s has none within 0.05 s
  WriteThirdPartyBag(dir_ / "unpaired.bag", unpaired);
  ExpectOneLineError(base + "--data '" + (dir_ / "unpaired.bag") + "'", {"topic /cam/image", "no cloud", "--pair-tolerance"});
  BagSpec no_tf;
  no_tf.tf = false;
  WriteThirdPartyBag(dir_ / "notf.bag", no_tf);
  ExpectOneLineError(base + "--data '" + (dir_ / "notf.bag") + "'", {"/tf_static", "--believed"});
  std::ofstream(dir_ / "junk.bag") << "#ROSBAG V2.0\nnot really";
  ExpectOneLineError(base + "--data '" + (dir_ / "junk.bag") + "'", {"junk.bag"});
  ExpectOneLineError("info '" + (dir_ / "junk.bag") + "'", {"junk.bag", "not a ROS 1 bag"});
  EXPECT_FALSE(fs::exists(dir_ / "r.json"));
}

}  // namespace
}  // namespace calica
