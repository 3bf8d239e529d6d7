// `checkerboard`: planar calibration targets of known geometry at varied
// poses in front of the ego's start, on an open yard with a wall behind.
// Each board is a white plate (margin) carrying squares_x x squares_y
// squares; Scene::checkerboards lists their exact poses for target-based
// calibration and the reprojection metric.
#include <algorithm>
#include <cmath>
#include <utility>

#include "core/camera_models.h"
#include "scenes/generators.h"
#include "scenes/street_kit.h"

namespace calica::scenes_internal {

namespace {

// Angular extent of the image through the principal point [rad]: azimuth
// (+ = right) along the row v = cy, elevation (+ = up) along the column
// u = cx, from unprojecting the outermost valid pixels.
struct FieldOfView {
  double az_min = 0, az_max = 0, el_min = 0, el_max = 0;
};

FieldOfView CameraFieldOfView(const Calibration& theta) {
  const CameraParams params = theta.Params();
  // The ray of the first valid pixel walking from `edge` towards the centre.
  auto ray = [&](Eigen::Vector2d edge) {
    const Eigen::Vector2d centre(theta.cx, theta.cy);
    for (int step = 0; step < 100; ++step) {
      const Eigen::Vector2d uv = edge + (centre - edge) * (step / 100.0);
      if (const auto r = CamFromImg(theta.model, params.data(), uv)) return *r;
    }
    return Eigen::Vector3d(0, 0, 1);
  };
  const double cy = std::clamp(theta.cy, 0.0, theta.height - 1.0), cx = std::clamp(theta.cx, 0.0, theta.width - 1.0);
  auto azimuth = [](const Eigen::Vector3d& r) { return std::atan2(r.x(), r.z()); };
  auto elevation = [](const Eigen::Vector3d& r) { return std::atan2(-r.y(), std::hypot(r.x(), r.z())); };
  FieldOfView fov;
  fov.az_min = azimuth(ray({0.0, cy}));
  fov.az_max = azimuth(ray({theta.width - 1.0, cy}));
  fov.el_max = elevation(ray({cx, 0.0}));
  fov.el_min = elevation(ray({cx, theta.height - 1.0}));
  return fov;
}

}  // namespace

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

  // Boards are placed in the camera frame of the first frame (the true rig
  // theta0 on the ego's start pose), one per azimuth slot across the
  // camera's whole horizontal field of view: f and xi are only separable
  // from corners far off the axis (near it the USM is a pinhole of focal
  // f / (1 + xi)). Each board is as close as its slot and the vertical field
  // of view allow, so its squares are large in the image, then tilted.
  Trajectory trajectory = MakeEgoTrajectory(d, 0.0, d.ego.start_x_m + d.road.length_m, seed);
  const Calibration& theta = d.rig.theta0;
  const Rigid3d world_from_cam = trajectory.At(0.0) * theta.cam_from_lidar.Inverse();
  const FieldOfView fov = CameraFieldOfView(theta);
  // The outer boards start half the ego's yaw weave inside the image edge;
  // the weave and the ego's approach carry them out of view now and then,
  // which only costs views.
  const double pad = 0.5 * d.ego.yaw_wobble_deg * M_PI / 180.0;
  const double az_lo = fov.az_min + pad, az_hi = fov.az_max - pad;
  const double slot = (az_hi - az_lo) / c.boards;
  const double width = c.squares_x * c.square_m + 2 * c.margin_m;
  const double height = c.squares_y * c.square_m + 2 * c.margin_m;
  RandomStream rng(seed, 0, 0, "checkerboard_poses");
  const double tilt = c.max_tilt_deg * M_PI / 180.0;
  const Eigen::Vector3d up_in_cam = world_from_cam.rotation.inverse() * Eigen::Vector3d::UnitZ();
  for (int i = 0; i < c.boards; ++i) {
    // The board (seen face-on) fills at most 80% of its slot and 70% of the
    // vertical field of view (room for its elevation offset and for the ego
    // creeping closer).
    const double fit_h = 0.5 * width / std::tan(0.8 * 0.5 * slot);
    const double fit_v = 0.5 * height / std::tan(0.7 * 0.5 * (fov.el_max - fov.el_min));
    const double lo = std::clamp(std::max(fit_h, fit_v), c.distance_min_m, c.distance_max_m);
    const double dist = rng.Uniform(lo, std::min(c.distance_max_m, 1.1 * lo));
    const double az = az_lo + (i + 0.5) * slot;  // camera azimuth, + = right
    const double board_el = std::atan(0.5 * height / dist);
    const double el_room = std::max(0.0, 0.5 * (fov.el_max - fov.el_min) - board_el) * 0.5;
    const double el = 0.5 * (fov.el_max + fov.el_min) + rng.Uniform(-el_room, el_room);  // + = up
    const Eigen::Vector3d dir(std::sin(az) * std::cos(el), -std::sin(el), std::cos(az) * std::cos(el));
    // Board frame facing the eye, upright: z towards the eye, x to the
    // camera's right, y up.
    Eigen::Matrix3d facing;
    facing.col(2) = -dir;
    facing.col(0) = up_in_cam.cross(facing.col(2)).normalized();
    facing.col(1) = facing.col(2).cross(facing.col(0));
    // Tilted by 70-100% of max_tilt_deg about an in-plane axis near a
    // diagonal, a different diagonal for each board, plus a small roll:
    // every board then has finite vanishing points in both of its
    // directions, which is what ties f down (Zhang's constraints). Random
    // tilts about the board axes left some seeds' layouts with a 3x larger
    // f error (Monte Carlo over seeds with 0.012 px corner noise).
    const double phi = M_PI / 4 + i * M_PI / 2 + rng.Uniform(-M_PI / 12, M_PI / 12);
    const double tau = rng.Uniform(0.7, 1.0) * tilt;
    const Eigen::Matrix3d tilted_in_cam =
        facing * Eigen::AngleAxisd(tau, Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.0)).toRotationMatrix() *
        Eigen::AngleAxisd(rng.Uniform(-0.2, 0.2), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Matrix3d tilted = world_from_cam.rotation.toRotationMatrix() * tilted_in_cam;
    const Eigen::Vector3d centre = world_from_cam * (dist * dir);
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
  scene.trajectory = std::move(trajectory);
  return scene;
}

}  // namespace calica::scenes_internal
