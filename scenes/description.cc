#include "scenes/description.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <type_traits>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/yaml_fields.h"
#include "scenes/scene_kinds.h"

#ifndef CALICA_ASSETS_DIR
#define CALICA_ASSETS_DIR "assets"
#endif

namespace calica {

namespace {

using yaml_fields::LoadYamlMap;
using yaml_fields::Reader;
using yaml_fields::Writer;

// ---------------------------------------------------------------------------
// One list of keys, defaults and ranges, walked by both the reader and the
// writer (so the two cannot disagree).

template <typename V>
void VisitCamera(V& v, Calibration& c) {
  // "model": a camera-model table name (core/camera_models.h), USM when
  // absent; written only for other models, so a USM scene resolves as ever.
  if (!std::is_same_v<V, Writer> || c.model != CameraModelId::kUsm) {
    std::string model = CameraModelName(c.model);
    v.Field("model", model);
    if (const auto id = CameraModelFromName(model)) c.model = *id;
    else v.Fail("model", "unknown camera model '" + model + "' (known: " + CameraModelNames() + ")");
  }
  v.Field("width", c.width, 16, kMaxImageSidePx);
  v.Field("height", c.height, 16, kMaxImageSidePx);
  v.Field("f", c.f, 1.0, kMaxFocalPx);
  v.Field("xi", c.xi, 0.0, kMaxXi);
  v.Field("cx", c.cx, -1e5, 1e5);
  v.Field("cy", c.cy, -1e5, 1e5);
  v.Field("k", c.k, -10.0, 10.0);
}

template <typename V>
void VisitExtrinsics(V& v, Rigid3d& cam_from_lidar) {
  std::array<double, 4> q = {cam_from_lidar.rotation.w(), cam_from_lidar.rotation.x(), cam_from_lidar.rotation.y(),
                             cam_from_lidar.rotation.z()};
  std::array<double, 3> t = {cam_from_lidar.translation.x(), cam_from_lidar.translation.y(),
                             cam_from_lidar.translation.z()};
  v.Field("q", q, -1.0, 1.0);
  v.Field("t", t, -10.0, 10.0);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(norm - 1.0) > 1e-3) v.Fail("q", "quaternion [w, x, y, z] must have unit norm (got " + std::to_string(norm) + ")");
  cam_from_lidar = Rigid3d(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), Eigen::Vector3d(t[0], t[1], t[2]));
}

template <typename V>
void VisitRoad(V& v, RoadParams& p) {
  v.Field("length_m", p.length_m, 20.0, 5000.0);
  v.Field("lanes_per_direction", p.lanes_per_direction, 1, 6);
  v.Field("lane_width_m", p.lane_width_m, 2.0, 6.0);
  v.Field("sidewalk_width_m", p.sidewalk_width_m, 0.0, 10.0);
  v.Field("curb_height_m", p.curb_height_m, 0.0, 0.5);
  v.Field("asphalt_contrast", p.asphalt_contrast, 0.0, 2.0);
  v.Field("dash_length_m", p.dash_length_m, 0.5, 20.0);
  v.Field("dash_gap_m", p.dash_gap_m, 0.0, 50.0);
}

template <typename V>
void VisitEgo(V& v, EgoParams& p, const RoadParams& road) {
  v.Field("speed_mps", p.speed_mps, 0.0, 60.0);
  v.Field("lane", p.lane, 0, road.lanes_per_direction - 1);
  v.Field("start_x_m", p.start_x_m, 0.0, 1000.0);
  v.Field("lateral_wobble_m", p.lateral_wobble_m, 0.0, 1.0);
  v.Field("yaw_wobble_deg", p.yaw_wobble_deg, 0.0, 5.0);
}

template <typename V>
void VisitLight(V& v, LightParams& p) {
  v.Field("sun_azimuth_deg", p.sun_azimuth_deg, -360.0, 360.0);
  v.Field("sun_elevation_deg", p.sun_elevation_deg, 1.0, 90.0);
  v.Field("sun_irradiance", p.sun_irradiance, 0.0, 5.0);
  v.Field("ambient", p.ambient, 0.0, 2.0);
}

template <typename V>
void VisitRig(V& v, RigParams& p) {
  v.Field("lidar", p.lidar);  // a table name (hdl64e, hdl32e, vlp16, os1_128) or a .yaml file
  v.Field("lidar_height_m", p.lidar_height_m, 0.3, 5.0);
  v.Section("camera", [&] { VisitCamera(v, p.theta0); });
  v.Section("cam_from_lidar", [&] { VisitExtrinsics(v, p.theta0.cam_from_lidar); });
  const std::string why = p.theta0.Validate();
  if (!why.empty()) v.Fail("camera", why);
}

template <typename V>
void VisitDescription(V& v, SceneDescription& d) {
  v.Section("road", [&] { VisitRoad(v, d.road); });
  v.Section("ego", [&] { VisitEgo(v, d.ego, d.road); });
  v.Section("light", [&] { VisitLight(v, d.light); });
  v.Section("rig", [&] { VisitRig(v, d.rig); });
  scenes_internal::VisitKindSection(v, d);  // the kind's own section (scenes/scene_kinds.h)
}

std::optional<SceneKind> KindFromName(const std::string& name) {
  for (SceneKind k : AllSceneKinds())
    if (name == SceneKindName(k)) return k;
  return std::nullopt;
}

std::string ShippedNames() {
  std::string s;
  for (SceneKind k : AllSceneKinds()) s += (s.empty() ? "" : ", ") + std::string(SceneKindName(k));
  return s;
}

}  // namespace

const char* SceneKindName(SceneKind kind) { return scenes_internal::SceneKindRowOf(kind).name; }

const std::vector<SceneKind>& AllSceneKinds() {
  static const std::vector<SceneKind> kinds = [] {
    std::vector<SceneKind> all;
    for (const scenes_internal::SceneKindRow& row : scenes_internal::SceneKindTable()) all.push_back(row.kind);
    return all;
  }();
  return kinds;
}

SceneDescription DefaultSceneDescription(SceneKind kind) {
  SceneDescription d;
  d.kind = kind;
  // Nominal rig: a USM camera with KITTI's field of view (f_usm = f_pinhole
  // * (1 + xi) keeps the central magnification of KITTI's 721.5 px) and the
  // KITTI-like mounting: camera axes x right, y down, z forward; the Lidar 6 cm
  // left, 8 cm above and 27 cm behind the camera.
  Calibration& c = d.rig.theta0;
  c.width = 1242;
  c.height = 375;
  c.xi = 0.48;
  c.f = 1067.9;
  c.cx = 609.6;
  c.cy = 172.9;
  Eigen::Matrix3d cam_r_lidar;
  cam_r_lidar << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  c.cam_from_lidar = Rigid3d(Eigen::Quaterniond(cam_r_lidar), Eigen::Vector3d(-0.06, -0.08, -0.27));
  scenes_internal::SceneKindRowOf(kind).set_defaults(d);
  return d;
}

SceneDescription ParseSceneDescription(const std::string& text, const std::string& source) {
  const YAML::Node root = LoadYamlMap(text, source, "a 'scene' key");
  Reader reader(root, source);
  const YAML::Node kind_node = root["scene"];
  reader.MarkSeen("scene");
  if (!kind_node || !kind_node.IsScalar()) reader.Throw(root, "scene", "missing; one of: " + ShippedNames());
  const std::optional<SceneKind> kind = KindFromName(kind_node.Scalar());
  if (!kind) reader.Throw(kind_node, "scene", "value '" + kind_node.Scalar() + "' is not one of: " + ShippedNames());
  SceneDescription d = DefaultSceneDescription(*kind);
  d.source = source;
  VisitDescription(reader, d);
  reader.CheckNoUnknownKeys();
  return d;
}

std::string SceneAssetsDir() {
  // CALICA_ASSETS_DIR is also the name sim/ reads for its Lidar tables.
  for (const char* name : {"CALICA_ASSETS", "CALICA_ASSETS_DIR"}) {
    const char* env = std::getenv(name);
    if (env && *env) return env;
  }
  return CALICA_ASSETS_DIR;
}

SceneDescription LoadSceneDescription(const std::string& name_or_path) {
  auto ends_with = [&](const char* suffix) {
    const std::string s = suffix;
    return name_or_path.size() >= s.size() && name_or_path.compare(name_or_path.size() - s.size(), s.size(), s) == 0;
  };
  std::string path = name_or_path;
  if (!ends_with(".yaml") && !ends_with(".yml") && name_or_path.find('/') == std::string::npos) {
    if (!KindFromName(name_or_path))
      throw ConfigError("--scene: unknown scene '" + name_or_path + "' (shipped: " + ShippedNames() +
                        "; or give a .yaml file)");
    path = SceneAssetsDir() + "/scenes/" + name_or_path + ".yaml";
  }
  return ParseSceneDescription(ReadFileBytes(path, "scene description"), path);
}

std::string ResolvedYaml(const SceneDescription& description) {
  SceneDescription d = description;
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "scene" << YAML::Value << SceneKindName(d.kind);
  Writer writer(out);
  VisitDescription(writer, d);
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace calica
