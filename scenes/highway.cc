// `highway`: feature-poor on purpose. Two wide carriageways of smooth
// low-contrast asphalt with sparse lane markings, a median barrier, guard
// rails, very sparse lighting poles, a flat grass verge and low distant
// hills under an open sky.
#include <cmath>

#include "scenes/generators.h"
#include "scenes/street_kit.h"

namespace calica::scenes_internal {

Scene GenerateHighway(const SceneDescription& d, uint64_t seed) {
  SceneBuilder b("highway");
  const Palette p = AddPalette(&b, d, seed);
  // Dry mown verges close to the asphalt's brightness, smooth far hills and
  // a plain barrier: few edges and little texture.
  Material verge_mat = b.scene().materials[p.grass];
  verge_mat.name = "dry_verge";
  verge_mat.albedo = {0.21f, 0.22f, 0.15f};
  verge_mat.contrast = 0.15f;
  verge_mat.scale = 3.0f;
  const int verge_grass = b.AddMaterial(verge_mat);
  b.scene().materials[p.terrain].contrast = 0.15f;
  Material barrier_mat;
  barrier_mat.name = "barrier";
  barrier_mat.albedo = {0.42f, 0.42f, 0.4f};
  barrier_mat.lidar_reflectivity = 0.35f;
  const int barrier_id = b.AddMaterial(barrier_mat);
  const HighwayParams& h = d.highway;
  const RoadParams& road = d.road;
  const double x0 = SceneBeginX(d), x1 = SceneEndX(d) + 400.0;  // long sight lines
  const double n = road.lanes_per_direction, lw = road.lane_width_m;
  const double inner = h.median_width_m / 2;                     // |y| of the inner lane edge
  const double outer = inner + n * lw;                           // |y| of the outer lane edge
  const double paved = outer + h.shoulder_width_m;
  const float fx0 = float(x0), fx1 = float(x1);

  for (int side : {-1, 1}) {
    Mesh* asphalt = b.NewMesh("carriageway", p.asphalt);
    const float ya = 0.0f, yb = float(side * paved);  // paved median
    const float lo = std::min(ya, yb), hi = std::max(ya, yb);
    AddQuad(asphalt, {fx0, lo, 0}, {fx1, lo, 0}, {fx1, hi, 0}, {fx0, hi, 0}, {fx0, lo}, {fx1, lo}, {fx1, hi}, {fx0, hi});
    // Solid edge lines, dashed lane separators.
    AddLaneLine(&b, p.lane_white, x0, x1, side * (inner + 0.2), 0.15, 0, 0);
    AddLaneLine(&b, p.lane_white, x0, x1, side * (outer - 0.1), 0.2, 0, 0);
    for (int k = 1; k < road.lanes_per_direction; ++k)
      AddLaneLine(&b, p.lane_white, x0, x1, side * (inner + k * lw), 0.15, road.dash_length_m, road.dash_gap_m);
  }
  // Median: a concrete barrier on the paved strip.
  Mesh* barrier = b.NewMesh("median_barrier", barrier_id);
  AddBox(barrier, Eigen::AlignedBox3f(Eigen::Vector3f(fx0, -0.25f, 0), Eigen::Vector3f(fx1, 0.25f, 0.8f)), false);
  // Guard rails on the outer shoulders: a rail on posts every 4 m.
  if (h.guard_rails) {
    for (int side : {-1, 1}) {
      const float y = float(side * (paved - 0.3));
      Mesh* rail = b.NewMesh("guard_rail", p.metal);
      AddBox(rail, Eigen::AlignedBox3f(Eigen::Vector3f(fx0, y - 0.05f, 0.5f), Eigen::Vector3f(fx1, y + 0.05f, 0.8f)));
      Mesh* posts = b.NewMesh("guard_rail_posts", p.metal, rail->object_id);
      for (double x = x0; x < x1; x += 4.0)
        AddBox(posts, Eigen::AlignedBox3f(Eigen::Vector3f(float(x), y + side * 0.05f - 0.06f, 0.0f),
                                          Eigen::Vector3f(float(x) + 0.12f, y + side * 0.05f + 0.06f, 0.7f)),
               false);
    }
  }
  // Sparse lighting poles in the median.
  RandomStream rng(seed, 0, 0, "highway_poles");
  if (h.pole_spacing_m > 0)
    for (double x = x0 + rng.Uniform(0, h.pole_spacing_m); x < x1; x += h.pole_spacing_m)
      AddPole(&b, p, {float(x), 0.0f, 0.8f}, 10.0f, false, &rng);
  // Flat verges, then low smooth hills rising at terrain_distance_m.
  const double verge = paved + h.grass_width_m;
  AddGround(&b, verge_grass, x0, x1, -verge, -paved, -0.01);
  AddGround(&b, verge_grass, x0, x1, paved, verge, -0.01);
  RandomStream hill_rng(seed, 0, 0, "highway_hills");
  const double phase0 = hill_rng.Uniform(0, 2 * M_PI), phase1 = hill_rng.Uniform(0, 2 * M_PI);
  const double d0 = h.terrain_distance_m, far = d0 + 600.0;
  for (int side : {-1, 1}) {
    Mesh* terrain = b.NewMesh("terrain", p.terrain);
    const float ya = float(side * verge), yb = float(side * far);
    const double phase = side > 0 ? phase0 : phase1;
    AddHeightField(terrain, float(x0 - 300), float(x1 + 600), std::min(ya, yb), std::max(ya, yb), 60, 24,
                   [&](float x, float y) {
                     const double t = std::clamp((std::abs(y) - d0) / 250.0, 0.0, 1.0);
                     const double s = t * t * (3 - 2 * t);
                     const double wave = 0.65 + 0.35 * std::sin(x / 170.0 + phase) * std::cos(x / 410.0 + 2 * phase);
                     return float(-0.01 + h.terrain_height_m * s * wave);
                   });
  }
  // Far ground ahead and behind so the horizon is terrain, not a void.
  AddGround(&b, p.terrain, x1, x1 + 3000, -far, far, -0.02);

  Scene scene = b.Finish();
  SetLight(d.light, &scene);
  const double lane_y = -(inner + (d.ego.lane + 0.5) * lw);
  scene.trajectory = MakeEgoTrajectory(d, lane_y, d.ego.start_x_m + road.length_m, seed);
  return scene;
}

}  // namespace calica::scenes_internal
