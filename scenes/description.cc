#include "scenes/description.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <type_traits>

#include "core/error.h"
#include "scenes/yaml_fields.h"

#ifndef CALICA_ASSETS_DIR
#define CALICA_ASSETS_DIR "assets"
#endif

namespace calica {

namespace {

using scenes_internal::LoadYamlMap;
using scenes_internal::Reader;
using scenes_internal::Writer;

constexpr double kMinTreeSpacingM = 2.0;  // [m]
constexpr double kMinPoleSpacingM = 5.0;  // [m]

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
void VisitCity(V& v, CityParams& p) {
  v.Field("building_height_min_m", p.building_height_min_m, 3.0, 200.0);
  v.Field("building_height_max_m", p.building_height_max_m, p.building_height_min_m, 200.0);
  v.Field("building_width_min_m", p.building_width_min_m, 3.0, 100.0);
  v.Field("building_width_max_m", p.building_width_max_m, p.building_width_min_m, 100.0);
  v.Field("building_depth_m", p.building_depth_m, 3.0, 100.0);
  v.Field("gap_probability", p.gap_probability, 0.0, 1.0);
  v.Field("floor_height_m", p.floor_height_m, 2.2, 6.0);
  v.Field("facade_texture", p.facade_texture, {"mixed", "brick", "concrete", "plaster"});
  v.Field("parked_cars_per_100m", p.parked_cars_per_100m, 0.0, 20.0);
  v.Field("tree_spacing_m", p.tree_spacing_m, 0.0, 500.0);
  v.Field("pole_spacing_m", p.pole_spacing_m, 0.0, 500.0);
  v.Field("sign_probability", p.sign_probability, 0.0, 1.0);
  // Spacings bound the object count (a 5 km road, both sides: <= 5000 trees,
  // 2000 poles); 0 turns the object off.
  if (p.tree_spacing_m > 0 && p.tree_spacing_m < kMinTreeSpacingM) v.Fail("tree_spacing_m", "must be 0 (no trees) or >= 2 m");
  if (p.pole_spacing_m > 0 && p.pole_spacing_m < kMinPoleSpacingM) v.Fail("pole_spacing_m", "must be 0 (no poles) or >= 5 m");
}

template <typename V>
void VisitResidential(V& v, ResidentialParams& p) {
  v.Field("lot_width_m", p.lot_width_m, 8.0, 100.0);
  v.Field("house_width_min_m", p.house_width_min_m, 4.0, p.lot_width_m);
  v.Field("house_width_max_m", p.house_width_max_m, p.house_width_min_m, p.lot_width_m);
  v.Field("house_depth_m", p.house_depth_m, 4.0, 40.0);
  v.Field("front_yard_m", p.front_yard_m, 1.0, 50.0);
  v.Field("storeys_max", p.storeys_max, 1, 4);
  v.Field("fence_probability", p.fence_probability, 0.0, 1.0);
  v.Field("hedge_probability", p.hedge_probability, 0.0, 1.0);
  v.Field("trees_per_lot", p.trees_per_lot, 0.0, 10.0);
  v.Field("parked_cars_per_100m", p.parked_cars_per_100m, 0.0, 20.0);
  v.Field("driveway_width_m", p.driveway_width_m, 0.0, 10.0);
}

template <typename V>
void VisitHighway(V& v, HighwayParams& p) {
  v.Field("shoulder_width_m", p.shoulder_width_m, 0.0, 10.0);
  v.Field("median_width_m", p.median_width_m, 0.5, 50.0);
  v.Field("guard_rails", p.guard_rails);
  v.Field("pole_spacing_m", p.pole_spacing_m, 0.0, 1000.0);
  if (p.pole_spacing_m > 0 && p.pole_spacing_m < kMinPoleSpacingM) v.Fail("pole_spacing_m", "must be 0 (no poles) or >= 5 m");
  v.Field("terrain_distance_m", p.terrain_distance_m, 30.0, 2000.0);
  v.Field("terrain_height_m", p.terrain_height_m, 0.0, 300.0);
  v.Field("grass_width_m", p.grass_width_m, 0.0, 500.0);
}

template <typename V>
void VisitTunnelWall(V& v, TunnelWallParams& p) {
  v.Field("wall_distance_m", p.wall_distance_m, 10.0, 1000.0);
  v.Field("wall_width_m", p.wall_width_m, 10.0, 500.0);
  v.Field("wall_height_m", p.wall_height_m, 4.0, 200.0);
  v.Field("paint_eye_distance_m", p.paint_eye_distance_m, 2.0, p.wall_distance_m);
  v.Field("stop_distance_m", p.stop_distance_m, 1.0, p.wall_distance_m);
  v.Field("portal_setback_m", p.portal_setback_m, 0.0, 500.0);
  v.Field("tunnel_width_m", p.tunnel_width_m, 4.0, 40.0);
  v.Field("tunnel_height_m", p.tunnel_height_m, 3.0, 30.0);
  v.Field("tunnel_length_m", p.tunnel_length_m, 20.0, 10000.0);
  v.Field("texture_px_per_m", p.texture_px_per_m, 2.0, 200.0);
}

template <typename V>
void VisitCheckerboard(V& v, CheckerboardParams& p) {
  v.Field("boards", p.boards, 1, 32);
  v.Field("squares_x", p.squares_x, 3, 30);
  v.Field("squares_y", p.squares_y, 3, 30);
  v.Field("square_m", p.square_m, 0.01, 2.0);
  v.Field("margin_m", p.margin_m, 0.0, 2.0);
  v.Field("distance_min_m", p.distance_min_m, 1.0, 100.0);
  v.Field("distance_max_m", p.distance_max_m, p.distance_min_m, 100.0);
  v.Field("max_tilt_deg", p.max_tilt_deg, 0.0, 70.0);
}

template <typename V>
void VisitDescription(V& v, SceneDescription& d) {
  v.Section("road", [&] { VisitRoad(v, d.road); });
  v.Section("ego", [&] { VisitEgo(v, d.ego, d.road); });
  v.Section("light", [&] { VisitLight(v, d.light); });
  v.Section("rig", [&] { VisitRig(v, d.rig); });
  switch (d.kind) {
    case SceneKind::kCity: v.Section("city", [&] { VisitCity(v, d.city); }); break;
    case SceneKind::kResidential: v.Section("residential", [&] { VisitResidential(v, d.residential); }); break;
    case SceneKind::kHighway: v.Section("highway", [&] { VisitHighway(v, d.highway); }); break;
    case SceneKind::kTunnelWall: v.Section("tunnel_wall", [&] { VisitTunnelWall(v, d.tunnel_wall); }); break;
    case SceneKind::kCheckerboard: v.Section("checkerboard", [&] { VisitCheckerboard(v, d.checkerboard); }); break;
  }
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

const char* SceneKindName(SceneKind kind) {
  switch (kind) {
    case SceneKind::kCity: return "city";
    case SceneKind::kResidential: return "residential";
    case SceneKind::kHighway: return "highway";
    case SceneKind::kTunnelWall: return "tunnel-wall";
    case SceneKind::kCheckerboard: return "checkerboard";
  }
  return "?";
}

const std::vector<SceneKind>& AllSceneKinds() {
  static const std::vector<SceneKind> kinds = {SceneKind::kCity, SceneKind::kResidential, SceneKind::kHighway,
                                               SceneKind::kTunnelWall, SceneKind::kCheckerboard};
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
  switch (kind) {
    case SceneKind::kCity: break;
    case SceneKind::kResidential:
      d.road.lane_width_m = 3.2;
      d.road.sidewalk_width_m = 2.0;
      d.ego.speed_mps = 7.0;
      d.light.sun_azimuth_deg = -50.0;
      d.light.sun_elevation_deg = 40.0;
      break;
    case SceneKind::kHighway:
      d.road.length_m = 1200.0;
      d.road.lanes_per_direction = 3;
      d.road.lane_width_m = 3.75;
      d.road.sidewalk_width_m = 0.0;
      d.road.curb_height_m = 0.0;
      d.road.asphalt_contrast = 0.2;  // smooth new asphalt: few features
      d.road.dash_length_m = 6.0;
      d.road.dash_gap_m = 12.0;
      d.ego.speed_mps = 25.0;
      d.ego.lane = 1;
      d.light.sun_elevation_deg = 60.0;
      break;
    case SceneKind::kTunnelWall:
      d.road.length_m = 70.0;
      d.road.sidewalk_width_m = 0.0;
      d.road.curb_height_m = 0.0;
      d.ego.speed_mps = 6.0;
      d.ego.lateral_wobble_m = 0.0;
      d.ego.yaw_wobble_deg = 0.0;
      d.light.sun_azimuth_deg = 160.0;  // sun behind the ego: the wall is lit
      d.light.sun_elevation_deg = 45.0;
      break;
    case SceneKind::kCheckerboard:
      d.road.length_m = 40.0;
      d.road.sidewalk_width_m = 0.0;
      d.road.curb_height_m = 0.0;
      d.ego.speed_mps = 0.2;  // creeps: the boards, ~3 m ahead, stay in view for tens of frames
      d.ego.lateral_wobble_m = 0.0;
      d.ego.yaw_wobble_deg = 2.0;
      d.light.sun_azimuth_deg = 180.0;
      d.light.sun_elevation_deg = 55.0;
      break;
  }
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
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "cannot open scene description");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseSceneDescription(buffer.str(), path);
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
