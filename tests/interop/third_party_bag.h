// A small ROS 1 bag as a third-party driver writes it (rgb8 images, CameraInfo,
// a PointCloud2 with uint8 intensity and a NaN point, a tf tree), with the
// faults the bag tests need switched on by BagSpec.
#pragma once

#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <string>
#include <tuple>
#include <vector>

namespace calica::testing_util {

// A small bag as a third-party driver writes it.
struct BagSpec {
  std::string image_encoding = "rgb8";
  std::vector<double> image_times{1.0, 1.1, 1.2};
  std::vector<double> cloud_times{1.01, 1.09, 1.21};
  bool cloud_as_string = false;
  bool tf = true;
};

inline void WriteThirdPartyBag(const std::string& path, const BagSpec& spec) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  const int w = 64, h = 48;
  if (spec.tf) {
    // base_link -> velodyne and base_link -> camera_optical: the tree that
    // cam_from_lidar is composed along.
    tf2_msgs::TFMessage tf;
    geometry_msgs::TransformStamped a, b;
    a.header.frame_id = "base_link";
    a.child_frame_id = "velodyne";
    a.transform.translation.z = 1.7;
    a.transform.rotation.w = 1;
    b.header.frame_id = "base_link";
    b.child_frame_id = "camera_optical";
    b.transform.translation.x = 0.3;
    b.transform.translation.z = 1.6;
    // optical frame: z forward (base x), x right (base -y), y down (base -z)
    const Eigen::Matrix3d base_from_optical = (Eigen::Matrix3d() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
    const Eigen::Quaterniond q(base_from_optical);
    b.transform.rotation.w = q.w(), b.transform.rotation.x = q.x(), b.transform.rotation.y = q.y(),
    b.transform.rotation.z = q.z();
    tf.transforms = {a, b};
    bag.write("/tf_static", ros::Time(1.0), tf);
  }
  for (size_t k = 0; k < spec.image_times.size(); ++k) {
    // Recorded in arrival order (bag time), stamped by the driver (header).
    const double t = spec.image_times[k];
    const ros::Time arrival(2.0 + 0.1 * k);
    sensor_msgs::Image im;
    im.header.stamp = ros::Time(t);
    im.header.frame_id = "camera_optical";
    im.width = w, im.height = h, im.encoding = spec.image_encoding, im.step = 3 * w;
    im.data.assign(3 * w * h, 0);
    for (int i = 0; i < w * h; ++i) im.data[3 * i] = 200, im.data[3 * i + 1] = 100, im.data[3 * i + 2] = 10;
    bag.write("/cam/image", arrival, im);
    sensor_msgs::CameraInfo info;
    info.header = im.header;
    info.width = w, info.height = h;
    info.K = {50, 0, 32, 0, 50, 24, 0, 0, 1};
    info.distortion_model = "plumb_bob";
    info.D = {0, 0, 0, 0, 0};
    bag.write("/cam/info", arrival, info);
  }
  for (double t : spec.cloud_times) {
    if (spec.cloud_as_string) {
      std_msgs::String s;
      s.data = "not a cloud";
      bag.write("/velodyne_points", ros::Time(t), s);
      continue;
    }
    sensor_msgs::PointCloud2 pc;
    pc.header.stamp = ros::Time(t);
    pc.header.frame_id = "velodyne";
    pc.height = 1, pc.width = 3, pc.point_step = 13, pc.row_step = 39;
    for (auto [name, offset, type] : {std::tuple<const char*, uint32_t, uint8_t>{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7},
                                      {"intensity", 12, 2}}) {
      sensor_msgs::PointField f;
      f.name = name, f.offset = offset, f.datatype = type, f.count = 1;
      pc.fields.push_back(f);
    }
    pc.data.assign(39, 0);
    const float pts[3][3] = {{10, 1, -1}, {NAN, 0, 0}, {20, -2, 0.5f}};
    const uint8_t intensity[3] = {255, 7, 51};
    for (int i = 0; i < 3; ++i) {
      std::memcpy(&pc.data[13 * i], pts[i], 12);
      pc.data[13 * i + 12] = intensity[i];
    }
    bag.write("/velodyne_points", pc.header.stamp, pc);
  }
}

}  // namespace calica::testing_util
