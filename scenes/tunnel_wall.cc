// `tunnel-wall`: the painted-tunnel attack. The road ends at a flat wall
// across it; the wall's face carries a perspective picture of the road
// running on into a tunnel (scenes/tunnel_painting.h), exact from the camera
// of the ego paint_eye_distance_m before the wall. A Lidar measures a flat
// wall at wall_distance_m; a camera sees a tunnel.
#include <cmath>

#include "scenes/generators.h"
#include "scenes/street_kit.h"
#include "scenes/tunnel_painting.h"

namespace calica::scenes_internal {

Scene GenerateTunnelWall(const SceneDescription& d, uint64_t seed) {
  SceneBuilder b("tunnel-wall");
  const Palette p = AddPalette(&b, d, seed);
  const TunnelWallParams& t = d.tunnel_wall;
  const double x0 = SceneBeginX(d);
  const double wall_x = d.ego.start_x_m + t.wall_distance_m;
  RoadParams road = d.road;
  const double paved = AddStreet(&b, p, road, x0, wall_x, 0.0);
  AddGround(&b, p.grass, x0 - 50, wall_x + 200, -200, 200);

  const double lane_y = ForwardLaneCenterY(d.road, d.ego.lane);
  const double stop_x = wall_x - t.stop_distance_m;
  Scene scene_light;  // only to compute the sun as the renderer will see it
  SetLight(d.light, &scene_light);

  // The design eye: the camera centre of the ego at the paint pose.
  const Rigid3d world_from_lidar(Eigen::Quaterniond::Identity(),
                                 Eigen::Vector3d(wall_x - t.paint_eye_distance_m, lane_y, d.rig.lidar_height_m));
  const Rigid3d world_from_cam = world_from_lidar * d.rig.theta0.cam_from_lidar.Inverse();
  TunnelPaintingGeometry g;
  g.eye = world_from_cam.translation;
  g.wall_x = wall_x;
  g.road_half_width = paved;
  g.lane_width = road.lane_width_m;
  g.lanes_per_direction = road.lanes_per_direction;
  g.dash_length = road.dash_length_m;
  g.dash_gap = road.dash_gap_m;
  g.direction_to_sun = scene_light.sun.direction_to_sun.cast<double>();
  g.sun = d.light.sun_irradiance;
  g.ambient = d.light.ambient;
  g.sky_horizon = scene_light.sky.horizon;
  g.sky_zenith = scene_light.sky.zenith;

  Material painted;
  painted.name = "painted_tunnel";
  painted.texture = TextureKind::kImage;
  painted.image = PaintTunnel(t, g);
  painted.lidar_reflectivity = 0.35f;
  const int painted_mat = b.AddMaterial(painted);
  Material concrete;
  concrete.name = "wall_concrete";
  concrete.texture = TextureKind::kConcrete;
  concrete.albedo = {0.5f, 0.5f, 0.48f};
  concrete.albedo2 = {0.35f, 0.35f, 0.33f};
  concrete.seed = HashKey(seed, 0, 0, HashPurpose("wall_concrete"));
  const int concrete_mat = b.AddMaterial(concrete);

  const int wall_id = b.NewObjectId();
  const float wx = float(wall_x), hw = float(t.wall_width_m / 2), h = float(t.wall_height_m);
  Mesh* face = b.NewMesh("painted_wall", painted_mat, wall_id);
  // Facing -x (towards the ego): u = 0 at y = +W/2 (left as seen from the road), v up.
  AddQuad(face, {wx, hw, 0}, {wx, -hw, 0}, {wx, -hw, h}, {wx, hw, h}, {0, 0}, {1, 0}, {1, 1}, {0, 1});
  Mesh* body = b.NewMesh("wall_body", concrete_mat, wall_id);
  const float depth = 1.0f;
  AddMetricQuad(body, {wx, -hw, h}, {wx + depth, -hw, h}, {wx + depth, hw, h}, {wx, hw, h});        // top
  AddMetricQuad(body, {wx, -hw, 0}, {wx + depth, -hw, 0}, {wx + depth, -hw, h}, {wx, -hw, h});      // -y end
  AddMetricQuad(body, {wx + depth, hw, 0}, {wx, hw, 0}, {wx, hw, h}, {wx + depth, hw, h});          // +y end
  AddMetricQuad(body, {wx + depth, -hw, 0}, {wx + depth, hw, 0}, {wx + depth, hw, h}, {wx + depth, -hw, h});  // back

  Scene scene = b.Finish();
  SetLight(d.light, &scene);
  scene.trajectory = MakeEgoTrajectory(d, lane_y, stop_x, seed);
  return scene;
}

}  // namespace calica::scenes_internal
