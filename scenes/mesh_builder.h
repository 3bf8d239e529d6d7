// Small mesh primitives with texture coordinates in metres, and a builder
// that collects meshes, materials and object ids into a calica::Scene.
//
// Conventions: world frame x forward, y left, z up. Every primitive carries
// per-vertex uvs (vertices are duplicated per face so that each face has its
// own chart): for a vertical face u runs along the face horizontally and v up
// (both in metres, so a facade texture of `scale` metres tiles correctly); for
// a horizontal face u = x and v = y of the world. Triangles are wound
// counter-clockwise seen from outside (normals point outwards).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <map>
#include <string>

#include "scenes/scene.h"

namespace calica {

// A planar quad p0, p1, p2, p3 (counter-clockwise seen from the front) with
// uvs uv0..uv3 at the corners.
void AddQuad(Mesh* mesh, const Eigen::Vector3f& p0, const Eigen::Vector3f& p1, const Eigen::Vector3f& p2,
             const Eigen::Vector3f& p3, const Eigen::Vector2f& uv0, const Eigen::Vector2f& uv1,
             const Eigen::Vector2f& uv2, const Eigen::Vector2f& uv3);

// A quad with uvs in metres along its edges: u along p1 - p0, v along p3 - p0.
void AddMetricQuad(Mesh* mesh, const Eigen::Vector3f& p0, const Eigen::Vector3f& p1, const Eigen::Vector3f& p2,
                   const Eigen::Vector3f& p3, const Eigen::Vector2f& uv_origin = Eigen::Vector2f::Zero());

// An oriented box: `center`, `half_size` along the box axes, rotated by `yaw`
// about z. `bottom` = false omits the bottom face (boxes standing on ground).
void AddBox(Mesh* mesh, const Eigen::Vector3f& center, const Eigen::Vector3f& half_size, float yaw = 0.0f,
            bool bottom = true);

// An axis-aligned box given by its corners.
inline void AddBox(Mesh* mesh, const Eigen::AlignedBox3f& box, bool bottom = true) {
  AddBox(mesh, box.center(), 0.5f * box.sizes(), 0.0f, bottom);
}

// A vertical cylinder (capped) from `base` up by `height`, `segments` sides;
// u runs around the circumference (metres), v up.
void AddCylinder(Mesh* mesh, const Eigen::Vector3f& base, float radius, float height, int segments = 12);

// A gable roof (triangular prism) over the rectangle centred at `center`
// (z = eave height), `half_x` along the ridge, `half_y` across, rotated by
// `yaw` about z, ridge `rise` metres above the eaves.
void AddGableRoof(Mesh* mesh, const Eigen::Vector3f& center, float half_x, float half_y, float rise, float yaw = 0.0f);

// A regular grid height field over [x0, x1] x [y0, y1] with `nx` x `ny` cells,
// height from `height(x, y)`; uvs are (x, y).
template <typename HeightFn>
void AddHeightField(Mesh* mesh, float x0, float x1, float y0, float y1, int nx, int ny, HeightFn height) {
  const int base = static_cast<int>(mesh->vertices.size());
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const float x = x0 + (x1 - x0) * i / nx, y = y0 + (y1 - y0) * j / ny;
      mesh->vertices.emplace_back(x, y, height(x, y));
      mesh->uvs.emplace_back(x, y);
    }
  }
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = base + j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      mesh->triangles.emplace_back(a, b, d);
      mesh->triangles.emplace_back(a, d, c);
    }
  }
}

// Collects the parts of a scene: materials by name, meshes with fresh object
// ids (one id per physical object; 0 is reserved for "no object").
class SceneBuilder {
 public:
  explicit SceneBuilder(std::string name) { scene_.name = std::move(name); }

  // Adds (or returns the index of the already added) material `m.name`.
  int AddMaterial(const Material& material);
  int MaterialIndex(const std::string& name) const;  // CHECKs it exists

  int NewObjectId() { return next_object_id_++; }
  // A new empty mesh with `material` and `object_id` (0: a fresh id). The
  // pointer stays valid until Finish().
  Mesh* NewMesh(const std::string& name, int material, int object_id = 0);
  void AddSphere(const Eigen::Vector3f& center, float radius, int material, int object_id = 0);

  Scene& scene() { return scene_; }
  // Moves the non-empty meshes into the scene and returns it.
  Scene Finish();

 private:
  Scene scene_;
  std::deque<Mesh> meshes_;  // stable addresses while building
  std::map<std::string, int> material_index_;
  int next_object_id_ = 1;
};

}  // namespace calica
