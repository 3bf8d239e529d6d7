// `checkerboard`: planar calibration targets of known geometry at varied
// poses in front of the ego's start, on an open yard with a wall behind.
// Each board is a white plate (margin) carrying squares_x x squares_y
// squares; Scene::checkerboards lists their exact poses for target-based
// calibration and the reprojection metric.
#include <cmath>

#include "scenes/generators.h"
#include "scenes/street_kit.h"

namespace calica::scenes_internal {

Scene GenerateCheckerboard(const SceneDescription& d, uint64_t seed) {
  SceneBuilder b("checkerboard");
  const Palette p = AddPalette(&b, d, seed);
  const CheckerboardParams& c = d.checkerboard;
  const double x0 = SceneBeginX(d), x1 = SceneEndX(d);
  Mesh* yard = b.NewMesh("yard", p.asphalt);
  AddMetricQuad(yard, {float(x0), -60.0f, 0.0f}, {float(x1), -60.0f, 0.0f}, {float(x1), 60.0f, 0.0f},
                {float(x0), 60.0f, 0.0f});
  Material wall_mat;
  wall_mat.name = "yard_wall";
  wall_mat.texture = TextureKind::kConcrete;
  wall_mat.albedo = {0.5f, 0.5f, 0.48f};
  wall_mat.albedo2 = {0.3f, 0.3f, 0.3f};
  wall_mat.scale = 1.0f;
  wall_mat.seed = HashKey(seed, 0, 0, HashPurpose("yard_wall"));
  Mesh* wall = b.NewMesh("yard_wall", b.AddMaterial(wall_mat));
  const float wx = float(d.ego.start_x_m + c.distance_max_m + 12.0);
  AddBox(wall, Eigen::AlignedBox3f(Eigen::Vector3f(wx, -60.0f, 0.0f), Eigen::Vector3f(wx + 1.0f, 60.0f, 6.0f)), false);

  Material squares;
  squares.name = "checker_squares";
  squares.texture = TextureKind::kCheckerboard;
  squares.albedo = {0.03f, 0.03f, 0.03f};   // square (0, 0) dark
  squares.albedo2 = {0.92f, 0.92f, 0.92f};
  squares.scale = float(c.square_m);
  squares.lidar_reflectivity = 0.4f;
  const int squares_mat = b.AddMaterial(squares);
  Material plate;
  plate.name = "checker_plate";
  plate.albedo = {0.92f, 0.92f, 0.92f};
  plate.lidar_reflectivity = 0.6f;
  const int plate_mat = b.AddMaterial(plate);

  // Boards in azimuth slots across the camera's horizontal field of view,
  // each far enough that it fits its slot, so no two overlap in the image
  // from the start pose.
  const double fov_half = 32.0 * M_PI / 180.0;
  const double slot = 2.0 * fov_half / c.boards;
  const double width = c.squares_x * c.square_m + 2 * c.margin_m;
  const double camera_z = d.rig.lidar_height_m - 0.08;
  RandomStream rng(seed, 0, 0, "checkerboard_poses");
  const Eigen::Vector3d eye(d.ego.start_x_m + 0.27, 0.0, camera_z);
  const double tilt = c.max_tilt_deg * M_PI / 180.0;
  for (int i = 0; i < c.boards; ++i) {
    const double azimuth = -fov_half + (i + 0.5) * slot;  // towards +y = left
    const double fit = 0.5 * width / std::tan(0.38 * slot);
    const double lo = std::max(c.distance_min_m, std::min(fit, c.distance_max_m));
    const double dist = rng.Uniform(lo, std::max(lo, c.distance_max_m));
    const double max_dz = 0.6 * dist * std::tan(9.0 * M_PI / 180.0);  // stay inside the vertical field of view
    const Eigen::Vector3d centre =
        eye + Eigen::Vector3d(dist * std::cos(azimuth), dist * std::sin(azimuth), rng.Uniform(-max_dz, max_dz) * 0.5);
    // Board frame facing the eye: x right (-y world), y up, z towards the eye;
    // then tilted about its own axes.
    const double yaw = azimuth;  // turn it to face the eye
    Eigen::Matrix3d facing;
    facing.col(0) = Eigen::Vector3d(std::sin(yaw), -std::cos(yaw), 0.0);
    facing.col(1) = Eigen::Vector3d(0, 0, 1);
    facing.col(2) = facing.col(0).cross(facing.col(1));
    const Eigen::Matrix3d tilted = facing * Eigen::AngleAxisd(rng.Uniform(-tilt, tilt), Eigen::Vector3d::UnitY()) *
                                   Eigen::AngleAxisd(rng.Uniform(-0.6 * tilt, 0.6 * tilt), Eigen::Vector3d::UnitX()) *
                                   Eigen::AngleAxisd(rng.Uniform(-0.2, 0.2), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    CheckerboardTarget target;
    target.squares_x = c.squares_x;
    target.squares_y = c.squares_y;
    target.square_m = c.square_m;
    target.margin_m = c.margin_m;
    const Eigen::Vector3d origin = centre - tilted * Eigen::Vector3d(0.5 * c.squares_x * c.square_m,
                                                                      0.5 * c.squares_y * c.square_m, 0.0);
    target.world_from_board = Rigid3d(Eigen::Quaterniond(tilted), origin);
    target.object_id = b.NewObjectId();
    auto world = [&](double x, double y, double z) {
      return Eigen::Vector3f((target.world_from_board * Eigen::Vector3d(x, y, z)).cast<float>());
    };
    // Squares exactly in the board plane z = 0, uvs in metres from the origin.
    const float sx = float(c.squares_x * c.square_m), sy = float(c.squares_y * c.square_m);
    Mesh* face = b.NewMesh("checker_squares", squares_mat, target.object_id);
    AddQuad(face, world(0, 0, 0), world(sx, 0, 0), world(sx, sy, 0), world(0, sy, 0), {0, 0}, {sx, 0}, {sx, sy}, {0, sy});
    // The white plate 2 mm behind, with the margin all round, 2 cm thick.
    const double m = c.margin_m;
    Mesh* back = b.NewMesh("checker_plate", plate_mat, target.object_id);
    const Eigen::Vector3d plate_centre = Eigen::Vector3d(0.5 * sx, 0.5 * sy, -0.012);
    const Eigen::Vector3d half(0.5 * sx + m, 0.5 * sy + m, 0.01);
    for (int k = 0; k < 1; ++k) {
      // Six faces of the plate box in board coordinates.
      const double xs[2] = {plate_centre.x() - half.x(), plate_centre.x() + half.x()};
      const double ys[2] = {plate_centre.y() - half.y(), plate_centre.y() + half.y()};
      const double zs[2] = {plate_centre.z() - half.z(), plate_centre.z() + half.z()};
      auto v = [&](int ix, int iy, int iz) { return world(xs[ix], ys[iy], zs[iz]); };
      AddMetricQuad(back, v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1));  // front (+z)
      AddMetricQuad(back, v(0, 1, 0), v(1, 1, 0), v(1, 0, 0), v(0, 0, 0));  // back
      AddMetricQuad(back, v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1));  // -y
      AddMetricQuad(back, v(1, 1, 0), v(0, 1, 0), v(0, 1, 1), v(1, 1, 1));  // +y
      AddMetricQuad(back, v(0, 1, 0), v(0, 0, 0), v(0, 0, 1), v(0, 1, 1));  // -x
      AddMetricQuad(back, v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1));  // +x
    }
    // A stand under the plate.
    Mesh* stand = b.NewMesh("checker_stand", p.metal, target.object_id);
    const Eigen::Vector3d bottom = target.world_from_board * Eigen::Vector3d(0.5 * sx, -m, -0.03);
    if (bottom.z() > 0.05) AddCylinder(stand, {float(bottom.x()), float(bottom.y()), 0.0f}, 0.03f, float(bottom.z()), 6);
    b.scene().checkerboards.push_back(target);
  }
  Scene scene = b.Finish();
  SetLight(d.light, &scene);
  scene.trajectory = MakeEgoTrajectory(d, 0.0, d.ego.start_x_m + d.road.length_m, seed);
  return scene;
}

}  // namespace calica::scenes_internal
