// Scene descriptions: the parsed, validated form of a scene YAML file
// (assets/scenes/<name>.yaml or a user file), and its resolved YAML form.
//
// A file names its kind and overrides any of the defaults of that kind:
//
//   scene: city                 # city | residential | highway | tunnel-wall | checkerboard
//   road:  {length_m: 240, lanes_per_direction: 1, lane_width_m: 3.5, ...}
//   ego:   {speed_mps: 8, lane: 0, ...}
//   light: {sun_azimuth_deg: 35, sun_elevation_deg: 50, ...}
//   rig:   {lidar: hdl64e, lidar_height_m: 1.73,
//           camera: {model, width, height, f, xi, cx, cy, k: [k1, k2, p1, p2]},
//             (model: USM (default), PINHOLE_RADTAN or KANNALA_BRANDT; xi
//             is USM's only, k the model's coefficients)
//           cam_from_lidar: {q: [w, x, y, z], t: [x, y, z]}}
//   city:  {...}                # the section of the kind (only that one)
//
// Units: metres, metres per second, and degrees where the key says `_deg`
// (converted to radians by the generators). Unknown keys, wrong types and
// out-of-range values raise calica::InputError "FILE:LINE: key 'a.b': reason".
// The keys, their defaults and ranges are listed by ResolvedYaml() of the
// defaults, which is what the shipped assets/scenes/*.yaml contain.
#pragma once

#include <string>
#include <vector>

#include "core/calibration.h"

namespace calica {

// One row each in the scene-kind table (scenes/scene_kinds.h, which lists
// the files a new kind touches).
enum class SceneKind { kCity, kResidential, kHighway, kTunnelWall, kCheckerboard };

// "city", "residential", "highway", "tunnel-wall", "checkerboard".
const char* SceneKindName(SceneKind kind);
const std::vector<SceneKind>& AllSceneKinds();

struct RoadParams {
  double length_m = 240.0;          // drivable length ahead of the start
  int lanes_per_direction = 1;
  double lane_width_m = 3.5;
  double sidewalk_width_m = 3.5;    // 0: none (shoulder instead)
  double curb_height_m = 0.15;
  double asphalt_contrast = 1.0;    // amplitude of the asphalt noise (1: default texture)
  double dash_length_m = 3.0;       // centre-line dashes
  double dash_gap_m = 6.0;
};

// The ego vehicle drives along +x in lane `lane` (0: the rightmost lane of
// its direction) at constant speed; the Lidar origin is `lidar_height_m`
// above the road. It stops at the end of the road.
struct EgoParams {
  double speed_mps = 8.0;
  int lane = 0;
  double start_x_m = 0.0;
  double lateral_wobble_m = 0.15;   // slow sinusoidal weave inside the lane (amplitude)
  double yaw_wobble_deg = 0.5;      // heading weave amplitude
};

struct LightParams {
  double sun_azimuth_deg = 35.0;    // from +x towards +y
  double sun_elevation_deg = 50.0;
  double sun_irradiance = 1.0;
  double ambient = 0.28;
};

struct RigParams {
  std::string lidar = "hdl64e";     // Lidar table name or .yaml (sim/ LidarModelByName resolves it)
  double lidar_height_m = 1.73;     // KITTI: 1.73 m
  Calibration theta0;               // nominal calibration (camera + cam_from_lidar)
};

struct CityParams {
  double building_height_min_m = 9.0;
  double building_height_max_m = 30.0;
  double building_width_min_m = 8.0;
  double building_width_max_m = 22.0;
  double building_depth_m = 14.0;
  double gap_probability = 0.12;    // chance of an alley between buildings
  double floor_height_m = 3.2;
  std::string facade_texture = "mixed";  // mixed | brick | concrete | plaster
  double parked_cars_per_100m = 7.0;     // per side
  double tree_spacing_m = 16.0;          // 0: no trees
  double pole_spacing_m = 24.0;          // 0: no poles
  double sign_probability = 0.35;        // chance that a pole carries a sign
};

struct ResidentialParams {
  double lot_width_m = 18.0;
  double house_width_min_m = 8.0;
  double house_width_max_m = 13.0;
  double house_depth_m = 10.0;
  double front_yard_m = 7.0;
  int storeys_max = 2;
  double fence_probability = 0.5;
  double hedge_probability = 0.3;
  double trees_per_lot = 1.2;
  double parked_cars_per_100m = 4.0;
  double driveway_width_m = 3.0;
};

struct HighwayParams {
  double shoulder_width_m = 3.0;
  double median_width_m = 4.0;
  bool guard_rails = true;
  double pole_spacing_m = 90.0;     // sparse lighting poles; 0: none
  double terrain_distance_m = 160.0;  // distance of the low hills from the road
  double terrain_height_m = 18.0;
  double grass_width_m = 40.0;      // flat verge beyond the shoulder
};

// A road ending at a flat wall across it at x = wall_distance_m (from the
// ego start). The wall's texture is a perspective picture of the road
// continuing into a tunnel, exact when seen from the camera of the ego at
// x = wall_distance_m - paint_eye_distance_m.
struct TunnelWallParams {
  double wall_distance_m = 70.0;
  double wall_width_m = 70.0;
  double wall_height_m = 24.0;
  double paint_eye_distance_m = 40.0;  // where the illusion is exact
  double stop_distance_m = 8.0;        // ego stops this far in front of the wall
  double portal_setback_m = 8.0;       // painted road before the painted portal
  double tunnel_width_m = 12.0;
  double tunnel_height_m = 7.5;
  double tunnel_length_m = 600.0;
  double texture_px_per_m = 40.0;
};

// Planar checkerboards (white margin, squares_x x squares_y squares of
// square_m) at varied poses in front of the sensors, one per azimuth slot
// across the camera's whole field of view, each as close as its slot allows
// (within [distance_min_m, distance_max_m]); the ego creeps along +x.
struct CheckerboardParams {
  int boards = 3;
  int squares_x = 10;
  int squares_y = 7;
  double square_m = 0.12;
  double margin_m = 0.1;
  double distance_min_m = 2.0;
  double distance_max_m = 8.0;
  double max_tilt_deg = 35.0;
};

struct SceneDescription {
  SceneKind kind = SceneKind::kCity;
  std::string source;  // file it was read from ("" for built-in defaults)
  RoadParams road;
  EgoParams ego;
  LightParams light;
  RigParams rig;
  CityParams city;
  ResidentialParams residential;
  HighwayParams highway;
  TunnelWallParams tunnel_wall;
  CheckerboardParams checkerboard;
};

// The defaults of a kind (what a file with only `scene: KIND` gives).
SceneDescription DefaultSceneDescription(SceneKind kind);

// Loads a shipped scene by name (city, residential, highway, tunnel-wall,
// checkerboard: SceneAssetsDir()/scenes/<name>.yaml) or a YAML file by path
// (anything ending in .yaml/.yml or containing a '/'). Throws InputError for
// bad files, ConfigError for an unknown scene name.
SceneDescription LoadSceneDescription(const std::string& name_or_yaml_path);
// Parses YAML text; `source` names it in error messages.
SceneDescription ParseSceneDescription(const std::string& yaml_text, const std::string& source);

// The fully resolved description (every key, in a fixed order) as YAML that
// LoadSceneDescription reads back to an identical description.
std::string ResolvedYaml(const SceneDescription& description);

// The assets folder: $CALICA_ASSETS (or $CALICA_ASSETS_DIR) if set, else
// the source tree's assets/ (compile definition CALICA_ASSETS_DIR).
std::string SceneAssetsDir();

}  // namespace calica
