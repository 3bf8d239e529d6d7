// Analytic scenes for the sim/ tests: every geometric truth they need
// (distances, hit points) is known in closed form.
#pragma once

#include <Eigen/Geometry>

#include "core/calibration.h"
#include "scenes/scene.h"

namespace calica::testing {

inline Material FlatMaterial(const Eigen::Vector3f& albedo, float lidar_reflectivity = 0.8f) {
  Material m;
  m.name = "flat";
  m.texture = TextureKind::kFlat;
  m.albedo = albedo;
  m.lidar_reflectivity = lidar_reflectivity;
  return m;
}

// Axis-aligned box [lo, hi] as 12 triangles (outward or inward winding does
// not matter: the ray caster is two-sided).
inline Mesh BoxMesh(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, int material, int object_id) {
  Mesh m;
  m.name = "box";
  m.material = material;
  m.object_id = object_id;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (auto& t : f) m.triangles.emplace_back(t[0], t[1], t[2]);
  return m;
}

// The quad x = x0 (a wall facing the sensor at the origin), |y|, |z| <= half.
inline Mesh WallMesh(float x0, float half, int material, int object_id) {
  Mesh m;
  m.name = "wall";
  m.material = material;
  m.object_id = object_id;
  m.vertices = {{x0, -half, -half}, {x0, half, -half}, {x0, half, half}, {x0, -half, half}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

inline Scene EmptyScene() {
  Scene s;
  s.name = "analytic";
  s.materials = {FlatMaterial(Eigen::Vector3f(0.6f, 0.6f, 0.6f))};
  // A stationary ego at the world origin; the ego box is tiny and far below
  // unless a test wants self-hits.
  s.ego_box_min = Eigen::Vector3f(-0.1f, -0.1f, -10.1f);
  s.ego_box_max = Eigen::Vector3f(0.1f, 0.1f, -10.0f);
  return s;
}

// A street: ground plane at z = -1.73 (KITTI Lidar height), boxes of several
// sizes and distances on it, two walls, a few spheres, textured materials.
inline Scene StreetScene() {
  Scene s = EmptyScene();
  Material asphalt = FlatMaterial(Eigen::Vector3f(0.25f, 0.25f, 0.25f), 0.15f);
  asphalt.texture = TextureKind::kAsphalt;
  Material brick = FlatMaterial(Eigen::Vector3f(0.6f, 0.3f, 0.2f), 0.5f);
  brick.texture = TextureKind::kBrick;
  brick.scale = 0.3f;
  Material paint = FlatMaterial(Eigen::Vector3f(0.2f, 0.3f, 0.7f), 0.6f);
  s.materials = {asphalt, brick, paint};
  s.meshes.push_back(BoxMesh({-100, -100, -1.83f}, {100, 100, -1.73f}, 0, 1));
  s.meshes.push_back(BoxMesh({8, -6, -1.73f}, {12, -2, 1.0f}, 2, 2));
  s.meshes.push_back(BoxMesh({15, 1, -1.73f}, {18, 4, 2.5f}, 1, 3));
  s.meshes.push_back(BoxMesh({25, -4, -1.73f}, {27, 0.5f, 3.0f}, 2, 4));
  s.meshes.push_back(BoxMesh({6, 5, -1.73f}, {40, 8, 9.0f}, 1, 5));
  s.meshes.push_back(BoxMesh({6, -14, -1.73f}, {40, -9, 12.0f}, 1, 6));
  s.meshes.push_back(BoxMesh({45, -14, -1.73f}, {50, 14, 15.0f}, 1, 7));
  s.meshes.push_back(BoxMesh({-20, -3, -1.73f}, {-15, 3, 2.0f}, 2, 8));
  Sphere ball;
  ball.center = Eigen::Vector3f(20, -1.5f, -0.5f);
  ball.radius = 1.0f;
  ball.material = 2;
  ball.object_id = 9;
  s.spheres.push_back(ball);
  return s;
}

// KITTI-like rig: camera 0.27 m ahead of the Lidar, 8 cm lower, looking
// along the Lidar x axis (camera z = Lidar x, camera x = -Lidar y, camera y = -Lidar z).
inline Calibration KittiLikeTheta(double xi = 0.0) {
  Calibration theta;
  theta.width = 1242;
  theta.height = 375;
  theta.f = 721.5377;
  theta.cx = 609.5593;
  theta.cy = 172.854;
  theta.xi = xi;
  if (xi > 0) theta.f = 721.5377 * (1.0 + xi);  // keep a similar field of view in the centre
  Eigen::Matrix3d cam_from_lidar_rot;
  cam_from_lidar_rot << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  theta.cam_from_lidar =
      Rigid3d(Eigen::Quaterniond(cam_from_lidar_rot), cam_from_lidar_rot * Eigen::Vector3d(-0.27, 0.0, 0.08));
  return theta;
}

}  // namespace calica::testing
