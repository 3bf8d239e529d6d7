// ROS 1 bags in and out (Debian's librosbag-dev, sensor_msgs, tf2_msgs).
//
// Written by `calica sim --out X.bag` and `calica convert --out X.bag`, one
// message per frame on each topic, stamped (header and bag time) with the
// frame's time: unix time of LayoutOptions::date 12:00:00 UTC + t [s]:
//   IMAGE   sensor_msgs/Image        "bgr8", frame_id "calica_camera_<cam>_optical"
//   INFO    sensor_msgs/CameraInfo   K, P of the nominal pinhole f/(1+xi), D empty,
//                                    distortion_model "plumb_bob"
//   CLOUD   sensor_msgs/PointCloud2  x y z intensity (float32, reflectance 0..1),
//                                    frame_id "calica_lidar"
//   /tf_static tf2_msgs/TFMessage    the nominal camera_from_lidar (once)
//   /calica/calib_usm   std_msgs/String  calib_usm.json of the nominal theta incl. xi (once)
//   /calica/truth       std_msgs/String  per frame {"frame", "time_s", "theta"} (true theta)
// (the last two only where the source knows them).
//
// Read (`calica calibrate --data X.bag`, `calica info X.bag`): IMAGE is
// sensor_msgs/Image (bgr8, rgb8, mono8, bgra8, rgba8) or CompressedImage
// (png, jpeg); CLOUD is PointCloud2 with float32/float64 x, y, z and an
// optional numeric intensity (float intensities above 1 anywhere in a cloud
// are taken as 0..255 and divided by 255; integer ones by their type's
// maximum); non-finite points are dropped (ROS's "no return"). Each topic's
// header stamps must not decrease. Images pair with the cloud of the nearest
// stamp within `pair_tolerance_s`, each cloud at most once; images before the
// first or after the last cloud are dropped, any other unpaired image is an
// error. The nominal theta is /calica/calib_usm if present, else INFO's K
// (fx == fy; D all zero -> pinhole, plumb_bob / equidistant with D -> that
// model) with the camera_from_lidar of /tf_static (or /tf) between the image's
// and the cloud's frame_id (composed along the tree), else `fallback`.
// Errors (missing topic, wrong type, bad fields, stamps going back, no pair)
// are InputError naming the bag and the topic. Before rosbag opens a bag,
// CheckBagBounds (bag_bounds.h) checks it against its own size.
#pragma once

#include <optional>
#include <string>

#include "core/calibration.h"
#include "core/dataset.h"

namespace calica {

struct BagTopics {
  std::string image = "/calica/camera_02/image_raw";
  std::string cloud = "/calica/velodyne/points";
  std::string camera_info = "/calica/camera_02/camera_info";
};

// Writes every frame of `ds` (any layout) to `bag_path` (atomically). Times:
// calibration_truth.csv of a calica sequence, else 0.1 s per frame index.
void WriteBag(const Dataset& ds, const std::string& bag_path, const BagTopics& topics = BagTopics(),
              const std::string& date = "2026_01_01");

struct BagReadOptions {
  BagTopics topics;
  double pair_tolerance_s = 0.05;        // half a 10 Hz period
  std::optional<Calibration> fallback;   // nominal theta when the bag has none (--believed)
};

// Extracts the paired frames of `bag_path` into a calica-layout sequence
// folder `out_dir` (created; PNG images, .bin clouds, calib_usm.json of the
// nominal theta, calibration_truth.csv when /calica/truth is present), which
// OpenDataset then reads. Returns the number of frames.
int ExtractBag(const std::string& bag_path, const BagReadOptions& options, const std::string& out_dir);

// `calica info X.bag`: topics with type, message count and rate, and the
// time span.
std::string BagInfo(const std::string& bag_path);

}  // namespace calica
