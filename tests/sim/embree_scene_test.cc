// EmbreeScene on analytic scenes: distances, hit points and normals against
// closed-form truth; the RAII wrapper's move semantics; bad scenes rejected.
#include "sim/embree_scene.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/random.h"
#include "tests/sim/analytic_scenes.h"

namespace calica {
namespace {

using testing::BoxMesh;
using testing::EmptyScene;
using testing::WallMesh;

TEST(EmbreeScene, WallDistanceMatchesPlaneEquation) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(7.25f, 50.0f, 0, 42));
  const EmbreeScene embree(scene);
  RandomStream rng(1);
  for (int i = 0; i < 200; ++i) {
    // Directions within +-60 deg of the wall normal.
    const double az = rng.Uniform(-1.0, 1.0), el = rng.Uniform(-1.0, 1.0);
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    const auto hit = embree.Intersect(Eigen::Vector3d::Zero(), d, 0.0, 1e3);
    ASSERT_TRUE(hit.has_value());
    // Truth: t = x0 / d_x. 1e-6 m: the distance is recomputed in double from
    // the float vertices (7.25 and 50 are exact in float).
    EXPECT_NEAR(hit->distance_m, 7.25 / d.x(), 1e-6);
    EXPECT_NEAR(hit->normal_in_world.x(), -1.0f, 1e-6f);  // facing the origin
    EXPECT_NEAR(hit->cos_incidence, d.x(), 1e-6);
    EXPECT_EQ(hit->object_id, 42);
    EXPECT_EQ(hit->material, 0);
  }
}

TEST(EmbreeScene, ClosedBoxHasNoLeaks) {
  // Property: every ray from inside a closed mesh hits it, including rays
  // aimed exactly at edges and corners (watertight traversal).
  Scene scene = EmptyScene();
  scene.meshes.push_back(BoxMesh({-3, -2, -1}, {4, 5, 2}, 0, 1));
  const EmbreeScene embree(scene);
  RandomStream rng(2);
  int misses = 0;
  for (int i = 0; i < 20000; ++i) {
    Eigen::Vector3d d(rng.Normal(), rng.Normal(), rng.Normal());
    d.normalize();
    if (!embree.Intersect(Eigen::Vector3d(0.1, 0.2, 0.3), d, 0.0, 1e3)) ++misses;
  }
  const Eigen::Vector3d corners[] = {{-3, -2, -1}, {4, 5, 2}, {4, -2, 2}, {-3, 5, -1}, {4, 0.2, 2}, {0.1, 5, -1}};
  for (const auto& c : corners)
    if (!embree.Intersect(Eigen::Vector3d(0.1, 0.2, 0.3), (c - Eigen::Vector3d(0.1, 0.2, 0.3)).normalized(), 0, 1e3))
      ++misses;
  EXPECT_EQ(misses, 0);
}

TEST(EmbreeScene, SphereHitsAreAnalytic) {
  Scene scene = EmptyScene();
  Sphere s;
  s.center = Eigen::Vector3f(12.0f, -3.0f, 1.5f);
  s.radius = 2.5f;
  s.object_id = 7;
  scene.spheres.push_back(s);
  const EmbreeScene embree(scene);
  const Eigen::Vector3d c = s.center.cast<double>();
  const Eigen::Vector3d o(0.3, 0.1, -0.2);
  RandomStream rng(3);
  int hits = 0;
  for (int i = 0; i < 500; ++i) {
    // Aim at random points of a disc around the centre, some missing.
    const Eigen::Vector3d target = c + Eigen::Vector3d(0, rng.Uniform(-3, 3), rng.Uniform(-3, 3));
    const Eigen::Vector3d d = (target - o).normalized();
    const double b = d.dot(o - c), q = (o - c).squaredNorm() - 2.5 * 2.5, disc = b * b - q;
    const auto hit = embree.Intersect(o, d, 0.0, 1e3);
    // Rays within 1e-4 of tangency are ambiguous in float: skip them.
    if (std::abs(disc) < 1e-3) continue;
    ASSERT_EQ(hit.has_value(), disc > 0) << "ray " << i;
    if (!hit) continue;
    ++hits;
    const double t = -b - std::sqrt(disc);
    // 1e-9 m: the hit is re-solved in double from the analytic equation.
    EXPECT_NEAR(hit->distance_m, t, 1e-9);
    EXPECT_NEAR((hit->point_in_world - c).norm(), 2.5, 1e-9);
    EXPECT_LT((hit->normal_in_world.cast<double>() - (hit->point_in_world - c) / 2.5).norm(), 1e-6);
    EXPECT_EQ(hit->object_id, 7);
  }
  EXPECT_GT(hits, 100);  // the test must exercise hits
}

TEST(EmbreeScene, OccludedAgreesWithIntersect) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(5.0f, 1.0f, 0, 1));
  const EmbreeScene embree(scene);
  EXPECT_TRUE(embree.Occluded(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 0.0, 10.0));
  EXPECT_FALSE(embree.Occluded(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 0.0, 4.9));   // wall beyond t_far
  EXPECT_FALSE(embree.Occluded(Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitX(), 0.0, 10.0));  // behind
}

TEST(EmbreeScene, MoveTransfersOwnership) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(5.0f, 1.0f, 0, 1));
  EmbreeScene a(scene);
  EmbreeScene b(std::move(a));
  EXPECT_EQ(a.rtc_scene(), nullptr);
  ASSERT_NE(b.rtc_scene(), nullptr);
  EXPECT_TRUE(b.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 0, 10).has_value());
  EmbreeScene c(scene);
  c = std::move(b);
  EXPECT_TRUE(c.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 0, 10).has_value());
}

TEST(EmbreeScene, RejectsBrokenMeshes) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(5.0f, 1.0f, 0, 1));
  scene.meshes.back().triangles.push_back({0, 1, 9});
  EXPECT_THROW(EmbreeScene{scene}, ConfigError);
  scene = EmptyScene();
  scene.meshes.push_back(WallMesh(5.0f, 1.0f, 3, 1));  // no material 3
  EXPECT_THROW(EmbreeScene{scene}, ConfigError);
}

TEST(EmbreeScene, IntersectOnlyCountsHits) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(5.0f, 1.0f, 0, 1));
  const EmbreeScene embree(scene);
  RayPackets packets;
  for (int i = 0; i < 37; ++i) packets.Push(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(), 100.0f);  // hit
  packets.ClosePacket();
  for (int i = 0; i < 5; ++i) packets.Push(Eigen::Vector3f::Zero(), -Eigen::Vector3f::UnitX(), 100.0f);  // miss
  EXPECT_EQ(packets.NumPackets(), 4u);
  EXPECT_EQ(packets.NumRays(), 42);
  EXPECT_EQ(embree.IntersectOnly(packets), 37);
}

}  // namespace
}  // namespace calica
