#include "scenes/mesh_builder.h"

#include <cmath>

#include "core/error.h"

namespace calica {

void AddQuad(Mesh* mesh, const Eigen::Vector3f& p0, const Eigen::Vector3f& p1, const Eigen::Vector3f& p2,
             const Eigen::Vector3f& p3, const Eigen::Vector2f& uv0, const Eigen::Vector2f& uv1,
             const Eigen::Vector2f& uv2, const Eigen::Vector2f& uv3) {
  const int base = static_cast<int>(mesh->vertices.size());
  mesh->vertices.insert(mesh->vertices.end(), {p0, p1, p2, p3});
  mesh->uvs.insert(mesh->uvs.end(), {uv0, uv1, uv2, uv3});
  mesh->triangles.emplace_back(base, base + 1, base + 2);
  mesh->triangles.emplace_back(base, base + 2, base + 3);
}

void AddMetricQuad(Mesh* mesh, const Eigen::Vector3f& p0, const Eigen::Vector3f& p1, const Eigen::Vector3f& p2,
                   const Eigen::Vector3f& p3, const Eigen::Vector2f& o) {
  const Eigen::Vector3f eu = p1 - p0, ev = p3 - p0;
  const float lu = eu.norm(), lv = ev.norm();
  const Eigen::Vector3f du = lu > 0 ? Eigen::Vector3f(eu / lu) : Eigen::Vector3f::Zero();
  // v measured perpendicular to u inside the quad's plane (handles trapezoids).
  auto uv = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector3f d = p - p0;
    const float u = d.dot(du);
    return Eigen::Vector2f(o.x() + u, o.y() + (d - u * du).norm());
  };
  (void)lv;
  AddQuad(mesh, p0, p1, p2, p3, uv(p0), uv(p1), uv(p2), uv(p3));
}

void AddBox(Mesh* mesh, const Eigen::Vector3f& c, const Eigen::Vector3f& h, float yaw, bool bottom) {
  const Eigen::Matrix3f r = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  auto corner = [&](float sx, float sy, float sz) {
    return Eigen::Vector3f(c + r * Eigen::Vector3f(sx * h.x(), sy * h.y(), sz * h.z()));
  };
  // Corners: bottom a..d counter-clockwise from above, top e..h.
  const Eigen::Vector3f a = corner(-1, -1, -1), b = corner(1, -1, -1), cc = corner(1, 1, -1), d = corner(-1, 1, -1);
  const Eigen::Vector3f e = corner(-1, -1, 1), f = corner(1, -1, 1), g = corner(1, 1, 1), hh = corner(-1, 1, 1);
  // Side faces (counter-clockwise seen from outside), u along the face, v up.
  AddMetricQuad(mesh, a, b, f, e);    // -y face
  AddMetricQuad(mesh, b, cc, g, f);   // +x face
  AddMetricQuad(mesh, cc, d, hh, g);  // +y face
  AddMetricQuad(mesh, d, a, e, hh);   // -x face
  // Top and bottom: world-plane uvs.
  auto xy = [](const Eigen::Vector3f& p) { return Eigen::Vector2f(p.x(), p.y()); };
  AddQuad(mesh, e, f, g, hh, xy(e), xy(f), xy(g), xy(hh));
  if (bottom) AddQuad(mesh, a, d, cc, b, xy(a), xy(d), xy(cc), xy(b));
}

void AddCylinder(Mesh* mesh, const Eigen::Vector3f& base, float radius, float height, int segments) {
  CALICA_CHECK(segments >= 3);
  const float circumference = 2.0f * static_cast<float>(M_PI) * radius;
  for (int i = 0; i < segments; ++i) {
    const float a0 = 2.0f * static_cast<float>(M_PI) * i / segments;
    const float a1 = 2.0f * static_cast<float>(M_PI) * (i + 1) / segments;
    const Eigen::Vector3f p0 = base + radius * Eigen::Vector3f(std::cos(a0), std::sin(a0), 0);
    const Eigen::Vector3f p1 = base + radius * Eigen::Vector3f(std::cos(a1), std::sin(a1), 0);
    const Eigen::Vector3f up(0, 0, height);
    const float u0 = circumference * i / segments, u1 = circumference * (i + 1) / segments;
    AddQuad(mesh, p0, p1, p1 + up, p0 + up, {u0, 0}, {u1, 0}, {u1, height}, {u0, height});
    // Top cap fan triangle.
    const int k = static_cast<int>(mesh->vertices.size());
    const Eigen::Vector3f top = base + up;
    mesh->vertices.insert(mesh->vertices.end(), {top, p0 + up, p1 + up});
    mesh->uvs.insert(mesh->uvs.end(), {Eigen::Vector2f(top.x(), top.y()), Eigen::Vector2f(p0.x(), p0.y()),
                                       Eigen::Vector2f(p1.x(), p1.y())});
    mesh->triangles.emplace_back(k, k + 1, k + 2);
  }
}

void AddGableRoof(Mesh* mesh, const Eigen::Vector3f& c, float hx, float hy, float rise, float yaw) {
  const Eigen::Matrix3f r = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  auto p = [&](float x, float y, float z) { return Eigen::Vector3f(c + r * Eigen::Vector3f(x, y, z)); };
  const Eigen::Vector3f a = p(-hx, -hy, 0), b = p(hx, -hy, 0), cc = p(hx, hy, 0), d = p(-hx, hy, 0);
  const Eigen::Vector3f r0 = p(-hx, 0, rise), r1 = p(hx, 0, rise);
  AddMetricQuad(mesh, a, b, r1, r0);   // -y slope
  AddMetricQuad(mesh, cc, d, r0, r1);  // +y slope
  // Gable triangles (as degenerate-free triangles with metric uvs).
  auto tri = [&](const Eigen::Vector3f& p0, const Eigen::Vector3f& p1, const Eigen::Vector3f& p2) {
    const int k = static_cast<int>(mesh->vertices.size());
    const Eigen::Vector3f du = (p1 - p0).normalized();
    auto uv = [&](const Eigen::Vector3f& q) {
      const Eigen::Vector3f dd = q - p0;
      const float u = dd.dot(du);
      return Eigen::Vector2f(u, (dd - u * du).norm());
    };
    mesh->vertices.insert(mesh->vertices.end(), {p0, p1, p2});
    mesh->uvs.insert(mesh->uvs.end(), {uv(p0), uv(p1), uv(p2)});
    mesh->triangles.emplace_back(k, k + 1, k + 2);
  };
  tri(b, cc, r1);  // +x gable
  tri(d, a, r0);   // -x gable
}

int SceneBuilder::AddMaterial(const Material& material) {
  const auto it = material_index_.find(material.name);
  if (it != material_index_.end()) return it->second;
  const int index = static_cast<int>(scene_.materials.size());
  scene_.materials.push_back(material);
  material_index_[material.name] = index;
  return index;
}

int SceneBuilder::MaterialIndex(const std::string& name) const {
  const auto it = material_index_.find(name);
  CALICA_CHECK(it != material_index_.end());
  return it->second;
}

Mesh* SceneBuilder::NewMesh(const std::string& name, int material, int object_id) {
  CALICA_CHECK(material >= 0 && material < static_cast<int>(scene_.materials.size()));
  Mesh mesh;
  mesh.name = name;
  mesh.material = material;
  mesh.object_id = object_id > 0 ? object_id : NewObjectId();
  meshes_.push_back(std::move(mesh));
  return &meshes_.back();
}

void SceneBuilder::AddSphere(const Eigen::Vector3f& center, float radius, int material, int object_id) {
  Sphere s;
  s.center = center;
  s.radius = radius;
  s.material = material;
  s.object_id = object_id > 0 ? object_id : NewObjectId();
  scene_.spheres.push_back(s);
}

Scene SceneBuilder::Finish() {
  for (Mesh& m : meshes_)
    if (!m.triangles.empty()) scene_.meshes.push_back(std::move(m));
  meshes_.clear();
  return std::move(scene_);
}

}  // namespace calica
