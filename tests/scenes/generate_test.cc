// Scene generation: every kind builds a well-formed scene, deterministically
// from the seed, with what makes it that kind.
#include <gtest/gtest.h>

#include "scenes/generate.h"
#include "scenes/mesh_builder.h"

namespace calica {
namespace {

TEST(GenerateScene, EveryKindIsWellFormed) {
  for (SceneKind kind : AllSceneKinds()) {
    const SceneDescription d = DefaultSceneDescription(kind);
    const Scene s = GenerateScene(d, 3);
    SCOPED_TRACE(SceneKindName(kind));
    EXPECT_FALSE(s.meshes.empty());
    EXPECT_GE(s.trajectory.times_s.size(), 2u);
    for (const Mesh& m : s.meshes) {
      ASSERT_GE(m.material, 0);
      ASSERT_LT(m.material, static_cast<int>(s.materials.size()));
      EXPECT_GT(m.object_id, 0);
      EXPECT_EQ(m.uvs.size(), m.vertices.size()) << m.name;
      for (const Eigen::Vector3i& t : m.triangles)
        for (int k = 0; k < 3; ++k) ASSERT_LT(t[k], static_cast<int>(m.vertices.size())) << m.name;
      for (const Eigen::Vector3f& v : m.vertices) ASSERT_TRUE(v.allFinite()) << m.name;
    }
    // The Lidar starts above the road at the rig height, inside the scene.
    const Rigid3d start = s.trajectory.At(0.0);
    EXPECT_NEAR(start.translation.z(), d.rig.lidar_height_m, 1e-12);
  }
}

TEST(GenerateScene, SameSeedSameSceneOtherSeedOtherScene) {
  const SceneDescription d = DefaultSceneDescription(SceneKind::kCity);
  const Scene a = GenerateScene(d, 11), b = GenerateScene(d, 11), c = GenerateScene(d, 12);
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  for (size_t i = 0; i < a.meshes.size(); ++i) ASSERT_EQ(a.meshes[i].vertices, b.meshes[i].vertices);
  bool differs = a.meshes.size() != c.meshes.size();
  for (size_t i = 0; !differs && i < a.meshes.size(); ++i) differs = a.meshes[i].vertices != c.meshes[i].vertices;
  EXPECT_TRUE(differs);
}

TEST(GenerateScene, CityIsDenserThanHighway) {
  // Objects (buildings, cars, trees, poles) per metre of road: the highway
  // is sparse on purpose.
  const SceneDescription city = DefaultSceneDescription(SceneKind::kCity);
  const SceneDescription highway = DefaultSceneDescription(SceneKind::kHighway);
  const Scene c = GenerateScene(city, 1), h = GenerateScene(highway, 1);
  const double city_objects = static_cast<double>(c.meshes.size() + c.spheres.size()) / city.road.length_m;
  const double highway_objects = static_cast<double>(h.meshes.size() + h.spheres.size()) / highway.road.length_m;
  EXPECT_GT(city_objects, 20 * highway_objects) << city_objects << " vs " << highway_objects;
}

TEST(GenerateScene, TunnelWallHasAPaintedWallAcrossTheRoad) {
  const SceneDescription d = DefaultSceneDescription(SceneKind::kTunnelWall);
  const Scene s = GenerateScene(d, 1);
  const Mesh* wall = nullptr;
  for (const Mesh& m : s.meshes)
    if (s.materials[m.material].texture == TextureKind::kImage) wall = &m;
  ASSERT_NE(wall, nullptr);
  const Material& mat = s.materials[wall->material];
  ASSERT_TRUE(mat.image);
  EXPECT_EQ(mat.image->width, static_cast<int>(std::lround(d.tunnel_wall.wall_width_m * d.tunnel_wall.texture_px_per_m)));
  for (const Eigen::Vector3f& v : wall->vertices) EXPECT_FLOAT_EQ(v.x(), float(d.tunnel_wall.wall_distance_m));
  // The ego stops stop_distance_m before the wall.
  const Rigid3d end = s.trajectory.At(1e6);
  EXPECT_NEAR(end.translation.x(), d.tunnel_wall.wall_distance_m - d.tunnel_wall.stop_distance_m, 1e-9);
  // The painting is not a flat colour: the tunnel mouth is darker than the sky.
  const ImageTexture& img = *mat.image;
  auto luminance = [&](double u, double v) {
    const Eigen::Vector3f c = mat.Albedo(Eigen::Vector2f(float(u), float(v)));
    return c.sum() / 3;
  };
  EXPECT_GT(luminance(0.5, 0.95), 2 * luminance(0.5, 0.12)) << img.width;
}

TEST(GenerateScene, CheckerboardTargetsMatchTheirMeshes) {
  const SceneDescription d = DefaultSceneDescription(SceneKind::kCheckerboard);
  const Scene s = GenerateScene(d, 5);
  ASSERT_EQ(static_cast<int>(s.checkerboards.size()), d.checkerboard.boards);
  for (const CheckerboardTarget& t : s.checkerboards) {
    EXPECT_EQ(t.squares_x, d.checkerboard.squares_x);
    // The squares mesh of this object spans exactly the squares area, its
    // first vertex is the board origin and its uvs are metres on the board.
    const Mesh* squares = nullptr;
    for (const Mesh& m : s.meshes)
      if (m.object_id == t.object_id && m.name == "checker_squares") squares = &m;
    ASSERT_NE(squares, nullptr);
    EXPECT_LT((squares->vertices[0].cast<double>() - t.world_from_board.translation).norm(), 1e-5);
    const Eigen::Vector3d far_corner = t.world_from_board * Eigen::Vector3d(t.squares_x * t.square_m, t.squares_y * t.square_m, 0);
    EXPECT_LT((squares->vertices[2].cast<double>() - far_corner).norm(), 1e-5);
    // Boards face the sensors: their normal points back towards -x.
    EXPECT_LT((t.world_from_board.rotation * Eigen::Vector3d::UnitZ()).x(), 0.0);
    // Inner corner (0, 0) is one square from the origin along both axes.
    EXPECT_NEAR((t.InnerCornerInWorld(0, 0) - t.world_from_board.translation).norm(), std::sqrt(2.0) * t.square_m, 1e-12);
  }
}

TEST(MeshBuilder, BoxIsClosedWithOutwardNormals) {
  Mesh m;
  AddBox(&m, Eigen::Vector3f(1, 2, 3), Eigen::Vector3f(0.5f, 1.0f, 1.5f), 0.3f, true);
  ASSERT_EQ(m.triangles.size(), 12u);
  // Sum of signed tetrahedron volumes (divergence theorem) = box volume > 0
  // only if every face winds outwards.
  double volume = 0;
  for (const Eigen::Vector3i& t : m.triangles)
    volume += m.vertices[t[0]].cast<double>().dot(m.vertices[t[1]].cast<double>().cross(m.vertices[t[2]].cast<double>())) / 6;
  EXPECT_NEAR(volume, 1.0 * 2.0 * 3.0, 1e-4);
}

TEST(MeshBuilder, CylinderWindsOutwards) {
  Mesh m;
  AddCylinder(&m, Eigen::Vector3f(0, 0, 0), 1.0f, 2.0f, 32);
  // Open at the bottom, so check each side quad's normal points away from the axis.
  for (const Eigen::Vector3i& t : m.triangles) {
    const Eigen::Vector3f a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
    const Eigen::Vector3f n = (b - a).cross(c - a);
    const Eigen::Vector3f centre = (a + b + c) / 3;
    if (std::abs(n.z()) < 1e-6f) EXPECT_GT(n.dot(Eigen::Vector3f(centre.x(), centre.y(), 0)), 0.0f);
    else EXPECT_GT(n.z(), 0.0f);
  }
}

}  // namespace
}  // namespace calica
