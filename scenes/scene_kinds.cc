#include "scenes/scene_kinds.h"

#include <algorithm>

#include "core/error.h"
#include "core/yaml_fields.h"
#include "scenes/generators.h"

namespace calica::scenes_internal {

namespace {

using yaml_fields::Reader;
using yaml_fields::Writer;

constexpr double kMinTreeSpacingM = 2.0;  // [m]
constexpr double kMinPoleSpacingM = 5.0;  // [m]

// ---------------------------------------------------------------------------
// Each kind's section: one list of keys, defaults and ranges, walked by both
// the reader and the writer.

template <typename V>
void VisitCity(V& v, SceneDescription& d) {
  CityParams& p = d.city;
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
void VisitResidential(V& v, SceneDescription& d) {
  ResidentialParams& p = d.residential;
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
void VisitHighway(V& v, SceneDescription& d) {
  HighwayParams& p = d.highway;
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
void VisitTunnelWall(V& v, SceneDescription& d) {
  TunnelWallParams& p = d.tunnel_wall;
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
void VisitCheckerboard(V& v, SceneDescription& d) {
  CheckerboardParams& p = d.checkerboard;
  v.Field("boards", p.boards, 1, 32);
  v.Field("squares_x", p.squares_x, 3, 30);
  v.Field("squares_y", p.squares_y, 3, 30);
  v.Field("square_m", p.square_m, 0.01, 2.0);
  v.Field("margin_m", p.margin_m, 0.0, 2.0);
  v.Field("distance_min_m", p.distance_min_m, 1.0, 100.0);
  v.Field("distance_max_m", p.distance_max_m, p.distance_min_m, 100.0);
  v.Field("max_tilt_deg", p.max_tilt_deg, 0.0, 70.0);
}

// ---------------------------------------------------------------------------
// Each kind's overrides of the common defaults (DefaultSceneDescription).

void CityDefaults(SceneDescription&) {}

void ResidentialDefaults(SceneDescription& d) {
  d.road.lane_width_m = 3.2;
  d.road.sidewalk_width_m = 2.0;
  d.ego.speed_mps = 7.0;
  d.light.sun_azimuth_deg = -50.0;
  d.light.sun_elevation_deg = 40.0;
}

void HighwayDefaults(SceneDescription& d) {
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
}

void TunnelWallDefaults(SceneDescription& d) {
  d.road.length_m = 70.0;
  d.road.sidewalk_width_m = 0.0;
  d.road.curb_height_m = 0.0;
  d.ego.speed_mps = 6.0;
  d.ego.lateral_wobble_m = 0.0;
  d.ego.yaw_wobble_deg = 0.0;
  d.light.sun_azimuth_deg = 160.0;  // sun behind the ego: the wall is lit
  d.light.sun_elevation_deg = 45.0;
}

void CheckerboardDefaults(SceneDescription& d) {
  d.road.length_m = 40.0;
  d.road.sidewalk_width_m = 0.0;
  d.road.curb_height_m = 0.0;
  d.ego.speed_mps = 0.2;  // creeps: the boards, ~3 m ahead, stay in view for tens of frames
  d.ego.lateral_wobble_m = 0.0;
  d.ego.yaw_wobble_deg = 2.0;
  d.light.sun_azimuth_deg = 180.0;
  d.light.sun_elevation_deg = 55.0;
}

// ---------------------------------------------------------------------------
// How far the ego drives [m].

// To the end of the road.
double RoadLengthM(const SceneDescription& d) { return d.road.length_m; }

// To stop_distance_m in front of the wall.
double TunnelWallDriveM(const SceneDescription& d) {
  return std::max(0.0, d.tunnel_wall.wall_distance_m - d.tunnel_wall.stop_distance_m - d.ego.start_x_m);
}

}  // namespace

// The table (recipe for a new kind: scenes/scene_kinds.h). Columns: kind,
// name, YAML section, section read, section written, default overrides,
// generator, drive length.
const std::vector<SceneKindRow>& SceneKindTable() {
  static const std::vector<SceneKindRow> rows = {
      {SceneKind::kCity, "city", "city", VisitCity<Reader>, VisitCity<Writer>, CityDefaults, GenerateCity,
       RoadLengthM},
      {SceneKind::kResidential, "residential", "residential", VisitResidential<Reader>, VisitResidential<Writer>,
       ResidentialDefaults, GenerateResidential, RoadLengthM},
      {SceneKind::kHighway, "highway", "highway", VisitHighway<Reader>, VisitHighway<Writer>, HighwayDefaults,
       GenerateHighway, RoadLengthM},
      {SceneKind::kTunnelWall, "tunnel-wall", "tunnel_wall", VisitTunnelWall<Reader>, VisitTunnelWall<Writer>,
       TunnelWallDefaults, GenerateTunnelWall, TunnelWallDriveM},
      {SceneKind::kCheckerboard, "checkerboard", "checkerboard", VisitCheckerboard<Reader>, VisitCheckerboard<Writer>,
       CheckerboardDefaults, GenerateCheckerboard, RoadLengthM},
  };
  return rows;
}

const SceneKindRow& SceneKindRowOf(SceneKind kind) {
  const std::vector<SceneKindRow>& rows = SceneKindTable();
  const size_t i = static_cast<size_t>(kind);
  CALICA_CHECK(i < rows.size() && rows[i].kind == kind);  // rows in enum order
  return rows[i];
}

void VisitKindSection(Reader& v, SceneDescription& d) {
  const SceneKindRow& row = SceneKindRowOf(d.kind);
  v.Section(row.section, [&] { row.read(v, d); });
}

void VisitKindSection(Writer& v, SceneDescription& d) {
  const SceneKindRow& row = SceneKindRowOf(d.kind);
  v.Section(row.section, [&] { row.write(v, d); });
}

}  // namespace calica::scenes_internal
