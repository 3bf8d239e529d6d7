#include "interop/rosbag_io.h"

#include <console_bridge/console.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/json_io.h"
#include "core/kitti_io.h"
#include "core/point_cloud_io.h"
#include "interop/bag_bounds.h"
#include "interop/kitti_layout.h"

namespace calica {

namespace fs = std::filesystem;

namespace {

constexpr const char* kTfStatic = "/tf_static";
constexpr const char* kTf = "/tf";
constexpr const char* kCalibTopic = "/calica/calib_usm";
constexpr const char* kTruthTopic = "/calica/truth";
constexpr const char* kLidarFrame = "calica_lidar";

// rosbag reports through console_bridge on stderr before it throws; calica
// reports the exception as its one line instead.
void SilenceRosConsole() { console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE); }

std::string CameraFrame(const std::string& camera) { return "calica_camera_" + camera + "_optical"; }

ros::Time RosTime(int64_t unix_ns) {
  ros::Time t;
  t.fromNSec(static_cast<uint64_t>(unix_ns));
  return t;
}

// Frame times [s] of a dataset: calibration_truth.csv of a calica sequence,
// else 0.1 s per frame.
std::vector<double> FrameTimes(const Dataset& ds) {
  std::vector<double> times;
  const fs::path csv = fs::path(ds.root) / "calibration_truth.csv";
  std::vector<TruthRow> rows;
  if (ds.kind == DatasetKind::kCalicaSequence && fs::exists(csv) && !ds.frames.empty())
    rows = ReadCalibrationTruthCsv(csv.string(), ds.frames.front().nominal);
  for (const DatasetFrame& f : ds.frames)
    times.push_back(static_cast<size_t>(f.index) < rows.size() ? rows[f.index].time_s : 0.1 * f.index);
  return times;
}

bool SameTheta(const Calibration& a, const Calibration& b) {
  return CalibrationToJson(a).dump() == CalibrationToJson(b).dump();
}

}  // namespace

void WriteBag(const Dataset& ds, const std::string& bag_path, const BagTopics& topics, const std::string& date) {
  if (ds.frames.empty()) throw InputError(ds.root, "", "no frames to write to " + bag_path);
  const Calibration& nominal = ds.frames.front().nominal;
  for (const DatasetFrame& f : ds.frames)
    if (!SameTheta(f.nominal, nominal))
      throw InputError(f.image_path, "",
                       "frames carry different nominal calibrations (e.g. a KITTI object split mixing days); a bag "
                       "holds one rig: convert the frames of one calibration");
  const std::vector<double> times = FrameTimes(ds);
  // The calib_usm.json bytes of a calica sequence travel verbatim.
  const fs::path usm_file = fs::path(ds.root) / "calib_usm.json";
  const std::string usm_text = ds.kind == DatasetKind::kCalicaSequence && fs::exists(usm_file)
                                   ? ReadFileBytes(usm_file.string())
                                   : CalibrationToJson(nominal).dump(2) + "\n";
  const std::string camera_frame = CameraFrame(ds.camera);
  SilenceRosConsole();
  WriteAtomically(bag_path, [&](const std::string& tmp) {
    try {
      rosbag::Bag bag(tmp, rosbag::bagmode::Write);
      const ros::Time t0 = RosTime(LayoutUnixNs(date, times.front()));
      tf2_msgs::TFMessage tf;
      geometry_msgs::TransformStamped ts;
      ts.header.stamp = t0;
      ts.header.frame_id = camera_frame;  // parent: the camera; child: the Lidar
      ts.child_frame_id = kLidarFrame;
      const Rigid3d& cl = nominal.cam_from_lidar;
      ts.transform.translation.x = cl.translation.x();
      ts.transform.translation.y = cl.translation.y();
      ts.transform.translation.z = cl.translation.z();
      ts.transform.rotation.w = cl.rotation.w();
      ts.transform.rotation.x = cl.rotation.x();
      ts.transform.rotation.y = cl.rotation.y();
      ts.transform.rotation.z = cl.rotation.z();
      tf.transforms.push_back(ts);
      bag.write(kTfStatic, t0, tf);
      std_msgs::String usm;
      usm.data = usm_text;
      bag.write(kCalibTopic, t0, usm);
      // The pinhole of the same central magnification (as the KITTI files).
      const double f = KittiPinhole(nominal).f;
      for (size_t i = 0; i < ds.frames.size(); ++i) {
        const DatasetFrame& frame = ds.frames[i];
        const ros::Time stamp = RosTime(LayoutUnixNs(date, times[i]));
        const cv::Mat bgr = ReadImageBgr8(frame.image_path);
        sensor_msgs::Image image;
        image.header.stamp = stamp;
        image.header.frame_id = camera_frame;
        image.height = static_cast<uint32_t>(bgr.rows);
        image.width = static_cast<uint32_t>(bgr.cols);
        image.encoding = "bgr8";
        image.step = static_cast<uint32_t>(bgr.cols * 3);
        image.data.resize(static_cast<size_t>(image.step) * image.height);
        for (int r = 0; r < bgr.rows; ++r) std::memcpy(&image.data[r * image.step], bgr.ptr(r), image.step);
        bag.write(topics.image, stamp, image);

        sensor_msgs::CameraInfo info;
        info.header = image.header;
        info.width = image.width;
        info.height = image.height;
        info.distortion_model = "plumb_bob";
        info.K = {f, 0, nominal.cx, 0, f, nominal.cy, 0, 0, 1};
        info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        info.P = {f, 0, nominal.cx, 0, 0, f, nominal.cy, 0, 0, 0, 1, 0};
        bag.write(topics.camera_info, stamp, info);

        const LidarCloud cloud = ReadVelodyneBin(frame.cloud_path);
        sensor_msgs::PointCloud2 pc;
        pc.header.stamp = stamp;
        pc.header.frame_id = kLidarFrame;
        pc.height = 1;
        pc.width = static_cast<uint32_t>(cloud.size());
        const char* names[] = {"x", "y", "z", "intensity"};
        for (int k = 0; k < 4; ++k) {
          sensor_msgs::PointField field;
          field.name = names[k];
          field.offset = static_cast<uint32_t>(4 * k);
          field.datatype = sensor_msgs::PointField::FLOAT32;
          field.count = 1;
          pc.fields.push_back(field);
        }
        pc.is_bigendian = false;
        pc.point_step = 16;
        pc.row_step = 16 * pc.width;
        pc.is_dense = true;
        pc.data.resize(static_cast<size_t>(pc.row_step));
        static_assert(sizeof(LidarPoint) == 16, "LidarPoint is x y z reflectance float32");
        if (!cloud.empty()) std::memcpy(pc.data.data(), cloud.data(), pc.data.size());
        bag.write(topics.cloud, stamp, pc);

        if (frame.truth) {
          nlohmann::ordered_json j;
          j["frame"] = frame.index;
          j["time_s"] = times[i];
          j["theta"] = CalibrationToJson(*frame.truth);
          std_msgs::String truth;
          truth.data = j.dump();
          bag.write(kTruthTopic, stamp, truth);
        }
      }
      bag.close();
    } catch (const rosbag::BagException& e) {
      throw InputError(bag_path, "", std::string("cannot write the bag: ") + e.what());
    }
  });
}

// ---------------------------------------------------------------------------
// Reading

namespace {

// Checks the bag against its size (bag_bounds.h), then opens it for reading.
void OpenBag(const std::string& path, rosbag::Bag* bag) {
  SilenceRosConsole();
  CheckBagBounds(path);
  try {
    bag->open(path, rosbag::bagmode::Read);
  } catch (const std::exception& e) {
    throw InputError(path, "", std::string("not a readable ROS 1 bag: ") + e.what());
  }
}

struct Stamped {
  int64_t ns = 0;  // header stamp
  size_t index = 0;  // message position on its topic
};

std::string Where(const std::string& topic) { return "topic " + topic; }

double Seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

// The messages of one topic, checked to be of one of `types`.
std::vector<rosbag::MessageInstance> TopicMessages(rosbag::Bag& bag, const std::string& path, const std::string& topic,
                                                   const std::set<std::string>& types, bool required) {
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  std::vector<rosbag::MessageInstance> out;
  for (const rosbag::MessageInstance& m : view) {
    if (!types.count(m.getDataType())) {
      std::string list;
      for (const auto& t : types) list += (list.empty() ? "" : " or ") + t;
      throw InputError(path, Where(topic), "has type " + m.getDataType() + ", expected " + list);
    }
    out.push_back(m);
  }
  if (required && out.empty()) {
    std::string have;
    rosbag::View all(bag);
    std::set<std::string> seen;
    for (const rosbag::ConnectionInfo* c : all.getConnections())
      if (seen.insert(c->topic).second) have += (have.empty() ? "" : ", ") + c->topic;
    throw InputError(path, Where(topic), "no messages (the bag has: " + (have.empty() ? "nothing" : have) + ")");
  }
  return out;
}

template <typename Msg>
boost::shared_ptr<Msg> Instantiate(const rosbag::MessageInstance& m, const std::string& path) {
  boost::shared_ptr<Msg> msg = m.instantiate<Msg>();
  if (!msg) throw InputError(path, Where(m.getTopic()), "cannot read a " + m.getDataType() + " message");
  return msg;
}

int64_t StampOf(const rosbag::MessageInstance& m, const std::string& path) {
  if (m.getDataType() == "sensor_msgs/Image") return Instantiate<sensor_msgs::Image>(m, path)->header.stamp.toNSec();
  if (m.getDataType() == "sensor_msgs/CompressedImage")
    return Instantiate<sensor_msgs::CompressedImage>(m, path)->header.stamp.toNSec();
  return Instantiate<sensor_msgs::PointCloud2>(m, path)->header.stamp.toNSec();
}

std::vector<Stamped> Stamps(const std::vector<rosbag::MessageInstance>& msgs, const std::string& path,
                            const std::string& topic) {
  std::vector<Stamped> out;
  for (size_t i = 0; i < msgs.size(); ++i) {
    const int64_t ns = StampOf(msgs[i], path);
    if (!out.empty() && ns < out.back().ns)
      throw InputError(path, Where(topic),
                       "header stamps go back at message " + std::to_string(i) + " (" + std::to_string(Seconds(ns)) +
                           " s after " + std::to_string(Seconds(out.back().ns)) + " s)");
    out.push_back({ns, i});
  }
  return out;
}

cv::Mat DecodeImage(const rosbag::MessageInstance& m, const std::string& path, const fs::path& scratch) {
  const std::string topic = m.getTopic();
  if (m.getDataType() == "sensor_msgs/CompressedImage") {
    const auto msg = Instantiate<sensor_msgs::CompressedImage>(m, path);
    const bool png = msg->format.find("png") != std::string::npos;
    const bool jpeg = msg->format.find("jpeg") != std::string::npos || msg->format.find("jpg") != std::string::npos;
    if (!png && !jpeg) throw InputError(path, Where(topic), "compressed format '" + msg->format + "' is not png or jpeg");
    const std::string file = (scratch / (png ? "compressed.png" : "compressed.jpg")).string();
    WriteFileAtomically(file, std::string(msg->data.begin(), msg->data.end()));
    try {
      return ReadImageBgr8(file);
    } catch (const InputError& e) {
      throw InputError(path, Where(topic), std::string("cannot decode an image: ") + e.what());
    }
  }
  const auto msg = Instantiate<sensor_msgs::Image>(m, path);
  static const std::map<std::string, int> kChannels = {
      {"bgr8", 3}, {"rgb8", 3}, {"mono8", 1}, {"bgra8", 4}, {"rgba8", 4}};
  const auto it = kChannels.find(msg->encoding);
  if (it == kChannels.end())
    throw InputError(path, Where(topic), "image encoding '" + msg->encoding + "' (calica reads bgr8, rgb8, mono8, bgra8, rgba8)");
  const int channels = it->second;
  if (msg->width == 0 || msg->height == 0 || msg->width > 16384 || msg->height > 16384)
    throw InputError(path, Where(topic), "image size " + std::to_string(msg->width) + " x " + std::to_string(msg->height) +
                                             " outside 1 .. 16384 px");
  if (msg->step < msg->width * static_cast<uint32_t>(channels) ||
      msg->data.size() < static_cast<size_t>(msg->step) * msg->height)
    throw InputError(path, Where(topic), "image data shorter than step x height");
  const cv::Mat raw(static_cast<int>(msg->height), static_cast<int>(msg->width), CV_8UC(channels),
                    const_cast<uint8_t*>(msg->data.data()), msg->step);
  cv::Mat bgr;
  if (msg->encoding == "bgr8") bgr = raw.clone();
  else if (msg->encoding == "rgb8") cv::cvtColor(raw, bgr, cv::COLOR_RGB2BGR);
  else if (msg->encoding == "mono8") cv::cvtColor(raw, bgr, cv::COLOR_GRAY2BGR);
  else if (msg->encoding == "bgra8") cv::cvtColor(raw, bgr, cv::COLOR_BGRA2BGR);
  else cv::cvtColor(raw, bgr, cv::COLOR_RGBA2BGR);
  return bgr;
}

// One numeric field of a PointCloud2 point as double.
struct FieldReader {
  uint32_t offset = 0;
  uint8_t datatype = 0;
  bool present = false;
  double Read(const uint8_t* point) const {
    auto get = [&](auto v) {
      std::memcpy(&v, point + offset, sizeof(v));
      return static_cast<double>(v);
    };
    switch (datatype) {
      case sensor_msgs::PointField::INT8: return get(int8_t{});
      case sensor_msgs::PointField::UINT8: return get(uint8_t{});
      case sensor_msgs::PointField::INT16: return get(int16_t{});
      case sensor_msgs::PointField::UINT16: return get(uint16_t{});
      case sensor_msgs::PointField::INT32: return get(int32_t{});
      case sensor_msgs::PointField::UINT32: return get(uint32_t{});
      case sensor_msgs::PointField::FLOAT32: return get(float{});
      default: return get(double{});
    }
  }
};

size_t FieldSize(uint8_t datatype) {
  switch (datatype) {
    case sensor_msgs::PointField::INT8:
    case sensor_msgs::PointField::UINT8: return 1;
    case sensor_msgs::PointField::INT16:
    case sensor_msgs::PointField::UINT16: return 2;
    case sensor_msgs::PointField::INT32:
    case sensor_msgs::PointField::UINT32:
    case sensor_msgs::PointField::FLOAT32: return 4;
    case sensor_msgs::PointField::FLOAT64: return 8;
  }
  return 0;
}

LidarCloud DecodeCloud(const rosbag::MessageInstance& m, const std::string& path) {
  const std::string topic = m.getTopic();
  const auto msg = Instantiate<sensor_msgs::PointCloud2>(m, path);
  if (msg->is_bigendian) throw InputError(path, Where(topic), "big-endian point clouds are not supported");
  std::map<std::string, FieldReader> fields;
  for (const auto& f : msg->fields) {
    const size_t size = FieldSize(f.datatype);
    if (size == 0) throw InputError(path, Where(topic), "field '" + f.name + "' has unknown datatype " + std::to_string(f.datatype));
    if (static_cast<size_t>(f.offset) + size > msg->point_step)
      throw InputError(path, Where(topic), "field '" + f.name + "' lies beyond point_step");
    fields[f.name] = FieldReader{f.offset, f.datatype, true};
  }
  for (const char* name : {"x", "y", "z"}) {
    const auto it = fields.find(name);
    if (it == fields.end()) throw InputError(path, Where(topic), std::string("no field '") + name + "'");
    if (it->second.datatype != sensor_msgs::PointField::FLOAT32 && it->second.datatype != sensor_msgs::PointField::FLOAT64)
      throw InputError(path, Where(topic), std::string("field '") + name + "' is not float32 or float64");
  }
  const uint64_t n = static_cast<uint64_t>(msg->width) * msg->height;
  if (msg->point_step == 0 || msg->row_step < static_cast<uint64_t>(msg->point_step) * msg->width ||
      msg->data.size() < static_cast<uint64_t>(msg->row_step) * msg->height)
    throw InputError(path, Where(topic), "point data shorter than row_step x height (or point_step 0)");
  const FieldReader x = fields["x"], y = fields["y"], z = fields["z"];
  const auto ii = fields.find("intensity");
  const FieldReader intensity = ii != fields.end() ? ii->second : FieldReader{};
  double scale = 1.0;
  if (intensity.present) {
    switch (intensity.datatype) {
      case sensor_msgs::PointField::UINT8: scale = 1.0 / 255.0; break;
      case sensor_msgs::PointField::UINT16: scale = 1.0 / 65535.0; break;
      case sensor_msgs::PointField::FLOAT32:
      case sensor_msgs::PointField::FLOAT64: {
        double hi = 0;
        for (uint32_t r = 0; r < msg->height; ++r)
          for (uint32_t c = 0; c < msg->width; ++c) {
            const double v = intensity.Read(&msg->data[r * msg->row_step + c * msg->point_step]);
            if (std::isfinite(v)) hi = std::max(hi, v);
          }
        if (hi > 1.0) scale = 1.0 / 255.0;  // 0..255 as Velodyne drivers publish
        break;
      }
      default: scale = 1.0 / 255.0;
    }
  }
  LidarCloud cloud;
  cloud.reserve(n);
  for (uint32_t r = 0; r < msg->height; ++r)
    for (uint32_t c = 0; c < msg->width; ++c) {
      const uint8_t* p = &msg->data[r * msg->row_step + c * msg->point_step];
      const double px = x.Read(p), py = y.Read(p), pz = z.Read(p);
      if (!std::isfinite(px) || !std::isfinite(py) || !std::isfinite(pz)) continue;  // no return
      double v = intensity.present ? intensity.Read(p) * scale : 0.0;
      if (!std::isfinite(v)) v = 0.0;
      cloud.push_back(LidarPoint{static_cast<float>(px), static_cast<float>(py), static_cast<float>(pz),
                                 static_cast<float>(std::clamp(v, 0.0, 1.0))});
    }
  return cloud;
}

Rigid3d RigidOf(const geometry_msgs::Transform& t) {
  return Rigid3d(Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z).normalized(),
                 Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z));
}

// to_from_from along the tf tree (edges parent_from_child both ways).
std::optional<Rigid3d> LookupTransform(const std::vector<geometry_msgs::TransformStamped>& edges, const std::string& to,
                                       const std::string& from) {
  std::map<std::string, std::vector<std::pair<std::string, Rigid3d>>> graph;  // a -> (b, a_from_b)
  for (const auto& e : edges) {
    const Rigid3d parent_from_child = RigidOf(e.transform);
    graph[e.header.frame_id].push_back({e.child_frame_id, parent_from_child});
    graph[e.child_frame_id].push_back({e.header.frame_id, parent_from_child.Inverse()});
  }
  std::map<std::string, Rigid3d> to_from;  // breadth-first from `to`
  to_from[to] = Rigid3d();
  std::vector<std::string> queue{to};
  for (size_t q = 0; q < queue.size(); ++q) {
    const std::string a = queue[q];
    for (const auto& [b, a_from_b] : graph[a]) {
      if (to_from.count(b)) continue;
      to_from[b] = to_from[a] * a_from_b;
      queue.push_back(b);
    }
  }
  const auto it = to_from.find(from);
  if (it == to_from.end()) return std::nullopt;
  return it->second;
}

std::string FrameIdOf(const rosbag::MessageInstance& m, const std::string& path) {
  if (m.getDataType() == "sensor_msgs/Image") return Instantiate<sensor_msgs::Image>(m, path)->header.frame_id;
  if (m.getDataType() == "sensor_msgs/CompressedImage")
    return Instantiate<sensor_msgs::CompressedImage>(m, path)->header.frame_id;
  return Instantiate<sensor_msgs::PointCloud2>(m, path)->header.frame_id;
}

// The nominal theta from INFO + tf, or nullopt when the bag lacks either.
std::optional<Calibration> ThetaFromRos(rosbag::Bag& bag, const std::string& path, const BagReadOptions& options,
                                        const rosbag::MessageInstance& image, const rosbag::MessageInstance& cloud) {
  const auto infos = TopicMessages(bag, path, options.topics.camera_info, {"sensor_msgs/CameraInfo"}, false);
  if (infos.empty()) return std::nullopt;
  const auto info = Instantiate<sensor_msgs::CameraInfo>(infos.front(), path);
  const std::string where = Where(options.topics.camera_info);
  const double fx = info->K[0], fy = info->K[4];
  if (!(fx > 0) || std::abs(fx - fy) > 1e-6 * fx)
    throw InputError(path, where, "K has fx " + std::to_string(fx) + ", fy " + std::to_string(fy) +
                                      ": calica's camera models need square pixels (fx == fy > 0)");
  Calibration theta;
  theta.camera = "02";
  theta.width = static_cast<int>(info->width);
  theta.height = static_cast<int>(info->height);
  theta.f = fx;
  theta.cx = info->K[2];
  theta.cy = info->K[5];
  theta.xi = 0.0;
  const bool zero_d = std::all_of(info->D.begin(), info->D.end(), [](double d) { return d == 0.0; });
  if (!zero_d) {
    if (info->distortion_model == "plumb_bob" && info->D.size() >= 4) {
      theta.model = CameraModelId::kPinholeRadtan;
    } else if (info->distortion_model == "equidistant" && info->D.size() >= 4) {
      theta.model = CameraModelId::kKannalaBrandt;
    } else {
      throw InputError(path, where, "distortion_model '" + info->distortion_model + "' with " +
                                        std::to_string(info->D.size()) + " coefficients is not one calica reads");
    }
    for (int k = 0; k < 4; ++k) theta.k[k] = info->D[k];
  }
  std::vector<geometry_msgs::TransformStamped> edges;
  for (const char* topic : {kTfStatic, kTf})
    for (const auto& m : TopicMessages(bag, path, topic, {"tf2_msgs/TFMessage"}, false)) {
      const auto tf = Instantiate<tf2_msgs::TFMessage>(m, path);
      edges.insert(edges.end(), tf->transforms.begin(), tf->transforms.end());
    }
  const std::string camera_frame = FrameIdOf(image, path), lidar_frame = FrameIdOf(cloud, path);
  const auto cam_from_lidar = LookupTransform(edges, camera_frame, lidar_frame);
  if (!cam_from_lidar) {
    if (options.fallback) return std::nullopt;
    throw InputError(path, "topic /tf_static",
                     "no transform from '" + lidar_frame + "' to '" + camera_frame + "'; pass --believed FILE");
  }
  theta.cam_from_lidar = *cam_from_lidar;
  if (const std::string why = theta.Validate(); !why.empty()) throw InputError(path, where, "invalid calibration: " + why);
  return theta;
}

}  // namespace

int ExtractBag(const std::string& bag_path, const BagReadOptions& options, const std::string& out_dir) {
  rosbag::Bag bag;
  OpenBag(bag_path, &bag);
  try {
    const auto images = TopicMessages(bag, bag_path, options.topics.image,
                                      {"sensor_msgs/Image", "sensor_msgs/CompressedImage"}, true);
    const auto clouds = TopicMessages(bag, bag_path, options.topics.cloud, {"sensor_msgs/PointCloud2"}, true);
    const std::vector<Stamped> image_stamps = Stamps(images, bag_path, options.topics.image);
    const std::vector<Stamped> cloud_stamps = Stamps(clouds, bag_path, options.topics.cloud);
    // Pairing: the nearest cloud within the tolerance, each cloud once.
    const int64_t tol = std::llround(options.pair_tolerance_s * 1e9);
    std::vector<std::pair<size_t, size_t>> pairs;  // (image, cloud)
    std::set<size_t> used;
    for (const Stamped& im : image_stamps) {
      const auto it = std::lower_bound(cloud_stamps.begin(), cloud_stamps.end(), im.ns,
                                       [](const Stamped& s, int64_t ns) { return s.ns < ns; });
      size_t best = SIZE_MAX;
      int64_t best_dt = std::numeric_limits<int64_t>::max();
      for (auto c = it == cloud_stamps.begin() ? it : it - 1; c != cloud_stamps.end() && c <= it; ++c) {
        const int64_t dt = std::llabs(c->ns - im.ns);
        if (dt < best_dt) best_dt = dt, best = c->index;
      }
      const bool outside = im.ns < cloud_stamps.front().ns - tol || im.ns > cloud_stamps.back().ns + tol;
      if (best_dt <= tol) {
        if (used.insert(best).second) pairs.push_back({im.index, best});
      } else if (!outside) {
        throw InputError(bag_path, Where(options.topics.image),
                         "image at " + std::to_string(Seconds(im.ns)) + " s has no cloud on " + options.topics.cloud +
                             " within " + std::to_string(options.pair_tolerance_s) + " s (nearest " +
                             std::to_string(Seconds(best_dt)) + " s; --pair-tolerance)");
      }
    }
    if (pairs.empty())
      throw InputError(bag_path, Where(options.topics.image),
                       "no image pairs with a cloud on " + options.topics.cloud + " within " +
                           std::to_string(options.pair_tolerance_s) + " s");
    // The nominal theta.
    std::optional<Calibration> nominal;
    std::string usm_text;
    const auto calib = TopicMessages(bag, bag_path, kCalibTopic, {"std_msgs/String"}, false);
    if (!calib.empty()) {
      usm_text = Instantiate<std_msgs::String>(calib.front(), bag_path)->data;
      nominal = CalibrationFromJson(ParseJsonStrict(usm_text, bag_path + ":" + kCalibTopic), bag_path + ":" + kCalibTopic);
    } else {
      nominal = ThetaFromRos(bag, bag_path, options, images[pairs.front().first], clouds[pairs.front().second]);
      if (!nominal) nominal = options.fallback;
      if (!nominal)
        throw InputError(bag_path, Where(options.topics.camera_info), "no messages, and no --believed theta given");
      usm_text = CalibrationToJson(*nominal).dump(2) + "\n";
    }
    // Truth per stamp (calica's own bags).
    std::map<int64_t, std::pair<double, Calibration>> truth;
    for (const auto& m : TopicMessages(bag, bag_path, kTruthTopic, {"std_msgs/String"}, false)) {
      const std::string where = bag_path + ":" + kTruthTopic;
      const nlohmann::json j = ParseJsonStrict(Instantiate<std_msgs::String>(m, bag_path)->data, where);
      if (!j.is_object() || !j.contains("theta") || !j.contains("time_s") || !j["time_s"].is_number())
        throw InputError(bag_path, Where(kTruthTopic), "message is not {\"frame\", \"time_s\", \"theta\"}");
      truth[m.getTime().toNSec()] = {j["time_s"].get<double>(), CalibrationFromJson(j["theta"], where, "theta")};
    }

    const fs::path out(out_dir);
    const std::string cam = nominal->camera;
    std::error_code ec;
    fs::create_directories(out / ("image_" + cam) / "data", ec);
    if (!ec) fs::create_directories(out / "velodyne_points" / "data", ec);
    if (ec) throw InputError(out_dir, "", "cannot create folder: " + ec.message());
    std::vector<TruthRow> rows;
    for (size_t j = 0; j < pairs.size(); ++j) {
      char name[32];
      std::snprintf(name, sizeof(name), "%010zu", j);
      const auto& image_msg = images[pairs[j].first];
      WritePng((out / ("image_" + cam) / "data" / (std::string(name) + ".png")).string(),
               DecodeImage(image_msg, bag_path, out));
      WriteVelodyneBin((out / "velodyne_points" / "data" / (std::string(name) + ".bin")).string(),
                       DecodeCloud(clouds[pairs[j].second], bag_path));
      if (truth.empty()) continue;
      const auto t = truth.find(image_msg.getTime().toNSec());
      if (t == truth.end()) throw InputError(bag_path, Where(kTruthTopic), "no message at the stamp of image " + std::to_string(j));
      rows.push_back(TruthRow{static_cast<int>(j), t->second.first, t->second.second});
    }
    fs::remove(out / "compressed.png", ec);
    fs::remove(out / "compressed.jpg", ec);
    WriteFileAtomically((out / "calib_usm.json").string(), usm_text);
    if (!rows.empty()) WriteCalibrationTruthCsv((out / "calibration_truth.csv").string(), rows);
    return static_cast<int>(pairs.size());
  } catch (const InputError&) {
    throw;
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {  // rosbag::BagException, ros::Exception (message deserialisation), ...
    throw InputError(bag_path, "", std::string("cannot read the bag: ") + e.what());
  }
}

namespace {

std::string TopicTable(rosbag::Bag& bag, const std::string& bag_path) {
  rosbag::View view(bag);
  struct Topic {
    std::string type;
    size_t count = 0;
    ros::Time first, last;
  };
  std::map<std::string, Topic> topics;
  for (const rosbag::ConnectionInfo* c : view.getConnections()) topics[c->topic].type = c->datatype;
  for (auto& [name, topic] : topics) {
    rosbag::View v(bag, rosbag::TopicQuery(name));
    topic.count = v.size();
    topic.first = v.getBeginTime();
    topic.last = v.getEndTime();
  }
  std::string s = "kind: ros1_bag\npath: " + bag_path + "\n";
  char line[512];
  std::snprintf(line, sizeof(line), "duration [s]: %.3f\ntopics: %zu\n", (view.getEndTime() - view.getBeginTime()).toSec(),
                topics.size());
  s += line;
  for (const auto& [name, t] : topics) {
    const double span = (t.last - t.first).toSec();
    const double rate = t.count > 1 && span > 0 ? (t.count - 1) / span : 0.0;
    std::snprintf(line, sizeof(line), "  %-36s %-28s %6zu msgs  %7.2f Hz\n", name.c_str(), t.type.c_str(), t.count, rate);
    s += line;
  }
  return s;
}

}  // namespace

std::string BagInfo(const std::string& bag_path) {
  rosbag::Bag bag;
  OpenBag(bag_path, &bag);
  try {
    return TopicTable(bag, bag_path);
  } catch (const std::exception& e) {
    throw InputError(bag_path, "", std::string("cannot read the bag: ") + e.what());
  }
}

}  // namespace calica
