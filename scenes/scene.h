// The scene description handed from scenes/ (generators) to sim/ (ray caster).
//
// World frame: x forward along the road at the start, y left, z up (metres).
// A scene is triangle meshes and exact spheres with materials, a sun and a
// sky, and the ego trajectory (world_from_lidar over time). Appearance lives
// here (Material::Albedo); sim/ does visibility, lighting and sensor models.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/rigid3.h"

namespace calica {

enum class TextureKind {
  kFlat,          // albedo only
  kAsphalt,       // value noise around albedo
  kLanePaint,     // white/yellow paint (retro-reflective for the Lidar)
  kBrick,         // brick courses with mortar lines
  kConcrete,      // fine noise + panel seams
  kWindows,       // facade grid of dark windows on albedo
  kVegetation,    // high-frequency green noise
  kCarPaint,      // flat, glossy-looking
  kCheckerboard,  // squares of `scale` metres in (u, v)
  kImage,         // `image` sampled at (u, v) in [0, 1]^2 (painted tunnel)
  kFacade,        // building front: floors of `scale` m, bays of windows (glass
                  // albedo2, frames albedo3) over a `wall_texture` wall; the
                  // ground floor has shop windows and doors
};

// An RGB image texture, row-major, linear floats in [0, 1].
struct ImageTexture {
  int width = 0, height = 0;
  std::vector<float> rgb;  // width * height * 3
};

struct Material {
  std::string name;
  TextureKind texture = TextureKind::kFlat;
  Eigen::Vector3f albedo = Eigen::Vector3f(0.5f, 0.5f, 0.5f);  // linear RGB
  Eigen::Vector3f albedo2 = Eigen::Vector3f(0.1f, 0.1f, 0.1f); // second colour (mortar, checker, window)
  float scale = 1.0f;            // texture feature size [m] (brick height, checker square, ...)
  float lidar_reflectivity = 0.3f;  // Lidar albedo at 905 nm, [0, 1]
  bool retroreflective = false;  // lane paint, signs
  uint64_t seed = 0;             // noise seed (from the scene seed)
  std::shared_ptr<const ImageTexture> image;  // for kImage
  // Additions for kFacade and the noise kinds (defaults keep older scenes).
  Eigen::Vector3f albedo3 = Eigen::Vector3f(0.8f, 0.8f, 0.78f);  // third colour (window frames, doors)
  TextureKind wall_texture = TextureKind::kFlat;  // kFacade wall: kFlat, kBrick or kConcrete
  float wall_scale = 0.08f;      // brick course height / concrete feature size of that wall [m]
  float contrast = 1.0f;         // amplitude of the noise of kAsphalt / kVegetation / kConcrete (1: default)

  // Camera albedo at a surface point: `uv` are the surface coordinates of the
  // hit (metres along the surface for procedural kinds, [0,1]^2 for kImage).
  Eigen::Vector3f Albedo(const Eigen::Vector2f& uv) const;
};

// A triangle mesh with one material. `uvs` (per vertex) may be empty, then
// (u, v) is taken from the world position projected on the dominant plane.
struct Mesh {
  std::string name;
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Eigen::Vector2f> uvs;
  int material = 0;
  int object_id = 0;
};

struct Sphere {
  Eigen::Vector3f center = Eigen::Vector3f::Zero();
  float radius = 1.0f;
  int material = 0;
  int object_id = 0;
};

struct Sun {
  Eigen::Vector3f direction_to_sun = Eigen::Vector3f(0.3f, 0.4f, 0.85f).normalized();  // world
  Eigen::Vector3f irradiance = Eigen::Vector3f(1.0f, 0.97f, 0.9f);
  Eigen::Vector3f ambient = Eigen::Vector3f(0.25f, 0.27f, 0.32f);
};

struct Sky {
  Eigen::Vector3f horizon = Eigen::Vector3f(0.75f, 0.82f, 0.9f);
  Eigen::Vector3f zenith = Eigen::Vector3f(0.3f, 0.45f, 0.75f);
};

// Ego trajectory: world_from_lidar at increasing times; At() interpolates
// (linear translation, slerp rotation) and clamps outside the range.
struct Trajectory {
  std::vector<double> times_s;
  std::vector<Rigid3d> world_from_lidar;
  // world_from_lidar at time t_s: interpolated between the samples (slerp,
  // linear translation), held at the ends; the identity when empty.
  Rigid3d At(double t_s) const;
};

// A planar calibration target. Board frame: origin at the outer corner of
// the squares' area, x along the `squares_x` squares, y along the
// `squares_y` squares, z the normal facing the sensors; square (0, 0) is
// dark (albedo2), and a white margin surrounds the squares.
struct CheckerboardTarget {
  Rigid3d world_from_board;
  int squares_x = 8;
  int squares_y = 6;
  double square_m = 0.1;
  double margin_m = 0.1;
  int object_id = 0;
  // Inner corner (i, j), 0 <= i < squares_x - 1, 0 <= j < squares_y - 1, in
  // the world frame: the corner shared by squares (i, j) and (i + 1, j + 1).
  Eigen::Vector3d InnerCornerInWorld(int i, int j) const {
    return world_from_board * Eigen::Vector3d((i + 1) * square_m, (j + 1) * square_m, 0.0);
  }
};

struct Scene {
  std::string name;
  std::vector<Material> materials;
  std::vector<Mesh> meshes;
  std::vector<Sphere> spheres;
  Sun sun;
  Sky sky;
  Trajectory trajectory;
  double frame_period_s = 0.1;  // 10 Hz, as KITTI
  // The ego vehicle's box in the Lidar frame: Lidar returns inside it are
  // self-hits and are dropped.
  Eigen::Vector3f ego_box_min = Eigen::Vector3f(-2.7f, -0.9f, -1.75f);
  Eigen::Vector3f ego_box_max = Eigen::Vector3f(1.2f, 0.9f, -0.05f);
  // Calibration targets present in the scene (their meshes are in `meshes`).
  std::vector<CheckerboardTarget> checkerboards;
};

}  // namespace calica
