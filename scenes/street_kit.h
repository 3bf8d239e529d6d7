// Internal to scenes/: parts shared by the generators (road cross-sections,
// cars, trees, poles, the ego trajectory, the sun). Not a public header.
#pragma once

#include <cstdint>
#include <string>

#include "core/random.h"
#include "scenes/description.h"
#include "scenes/mesh_builder.h"

namespace calica::scenes_internal {

// Named materials every generator may use (added on first use by name).
struct Palette {
  int asphalt, lane_white, lane_yellow, sidewalk, curb, grass, car_glass, tyre, bark, foliage, metal, sign_red,
      sign_blue, sign_white, terrain, gravel;
  int car_paint[6];
};
Palette AddPalette(SceneBuilder* builder, const SceneDescription& d, uint64_t seed);

// Road along x from x0 to x1 centred on y = 0: asphalt of
// 2 * lanes_per_direction lanes (plus `extra_half_width` each side), a
// dashed centre line, edge lines, and (if sidewalk_width_m > 0) curbs and
// sidewalks. Returns the outer y of the paved area (sidewalk edge).
double AddStreet(SceneBuilder* builder, const Palette& p, const RoadParams& road, double x0, double x1,
                 double extra_half_width = 0.0);
// A dashed or solid painted line centred at y, width w, on top of the road.
void AddLaneLine(SceneBuilder* builder, int material, double x0, double x1, double y, double width, double dash,
                 double gap, double phase = 0.0);

// Half width of the carriageway (lanes only) and the y of the centre of
// forward lane `lane` (0 = rightmost, driving on the right, y < 0).
double CarriagewayHalfWidth(const RoadParams& road);
double ForwardLaneCenterY(const RoadParams& road, int lane);

void AddCar(SceneBuilder* builder, const Palette& p, const Eigen::Vector3f& ground_center, float yaw,
            RandomStream* rng);
void AddTree(SceneBuilder* builder, const Palette& p, const Eigen::Vector3f& base, RandomStream* rng);
// A pole of `height` at `base`; with `sign`, a plate near the top facing
// oncoming traffic of the ego direction (normal -x).
void AddPole(SceneBuilder* builder, const Palette& p, const Eigen::Vector3f& base, float height, bool sign,
             RandomStream* rng);
// A flat ground plane (grass or gravel) covering [x0, x1] x [y0, y1] at z.
void AddGround(SceneBuilder* builder, int material, double x0, double x1, double y0, double y1, double z = -0.01);

// Straight drive along +x in y = lane_y from start_x_m to end_x at the
// ego speed, with the configured weave; Lidar at lidar_height_m.
Trajectory MakeEgoTrajectory(const SceneDescription& d, double lane_y, double end_x, uint64_t seed);
void SetLight(const LightParams& light, Scene* scene);

}  // namespace calica::scenes_internal
