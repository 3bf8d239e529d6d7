// Determinism (DESIGN.md): same scene, theta and seed -> byte-identical
// outputs whatever the thread count, tile order or frame order.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstring>

#include "core/random.h"
#include "sim/camera_renderer.h"
#include "sim/lidar.h"
#include "tests/sim/analytic_scenes.h"

namespace calica {
namespace {

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size == b.size && a.type() == b.type() && a.isContinuous() && b.isContinuous() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

bool SameSweep(const LidarSweep& a, const LidarSweep& b) {
  return a.points.size() == b.points.size() &&
         std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(a.points[0])) == 0 &&
         a.laser == b.laser && a.column == b.column && a.time_offset_s == b.time_offset_s &&
         a.num_random_dropouts == b.num_random_dropouts;
}

Scene MovingStreet() {
  Scene scene = testing::StreetScene();
  scene.trajectory.times_s = {0.0, 1.0};
  scene.trajectory.world_from_lidar = {
      Rigid3d(), Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(6, 0, 0))};
  return scene;
}

CameraRenderOptions FullOptions() {
  CameraRenderOptions o;
  o.samples_per_pixel = 4;  // exercises the jitter streams
  o.normals = true;
  o.object_ids = true;
  o.seed = 99;
  return o;
}

TEST(Determinism, OneAndTwoThreadsGiveIdenticalBytes) {
  const Scene scene = MovingStreet();
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const CameraRenderer camera(embree);
  const Calibration theta = testing::KittiLikeTheta(0.48);
  LidarOptions lidar_options;
  lidar_options.seed = 99;
  LidarSweep sweeps[2];
  CameraFrame frames[2];
  for (int threads : {1, 2}) {
    tbb::task_arena arena(threads);
    arena.execute([&] {
      sweeps[threads - 1] = lidar.Simulate(2, lidar_options);
      frames[threads - 1] = camera.Render(2, theta, FullOptions());
    });
  }
  ASSERT_GT(sweeps[0].points.size(), 10000u);
  EXPECT_TRUE(SameSweep(sweeps[0], sweeps[1]));
  EXPECT_TRUE(SameBytes(frames[0].rgb, frames[1].rgb));
  EXPECT_TRUE(SameBytes(frames[0].depth, frames[1].depth));
  EXPECT_TRUE(SameBytes(frames[0].normal, frames[1].normal));
  EXPECT_TRUE(SameBytes(frames[0].object_id, frames[1].object_id));
  EXPECT_TRUE(SameBytes(frames[0].valid, frames[1].valid));
}

TEST(Determinism, TilesInAnyOrderGiveIdenticalBytes) {
  const Scene scene = MovingStreet();
  const EmbreeScene embree(scene);
  const CameraRenderer camera(embree);
  const Calibration theta = testing::KittiLikeTheta(0.48);
  const CameraRenderOptions options = FullOptions();
  const CameraFrame whole = camera.Render(1, theta, options);
  // Shuffle the tiles with a hashed stream and render them one at a time.
  std::vector<int> tiles(CameraRenderer::NumTiles(theta));
  for (size_t i = 0; i < tiles.size(); ++i) tiles[i] = static_cast<int>(i);
  RandomStream rng(7);
  for (size_t i = tiles.size() - 1; i > 0; --i) std::swap(tiles[i], tiles[rng.NextU64() % (i + 1)]);
  CameraFrame pieces = CameraRenderer::Allocate(theta, options);
  for (int t : tiles) camera.RenderTiles(1 * scene.frame_period_s, 1, theta, options, {t}, &pieces);
  EXPECT_TRUE(SameBytes(whole.rgb, pieces.rgb));
  EXPECT_TRUE(SameBytes(whole.depth, pieces.depth));
  EXPECT_TRUE(SameBytes(whole.normal, pieces.normal));
  EXPECT_TRUE(SameBytes(whole.object_id, pieces.object_id));
}

TEST(Determinism, FramesInAnyOrderGiveIdenticalBytes) {
  const Scene scene = MovingStreet();
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const Calibration theta = testing::KittiLikeTheta(0.0);
  LidarOptions lidar_options;
  lidar_options.seed = 3;
  CameraRenderOptions options;
  options.seed = 3;
  std::vector<LidarSweep> forward_sweeps, backward_sweeps(3);
  std::vector<CameraFrame> forward, backward(3);
  {
    const CameraRenderer camera(embree);
    for (int f = 0; f < 3; ++f) {
      forward_sweeps.push_back(lidar.Simulate(f, lidar_options));
      forward.push_back(camera.Render(f, theta, options));
    }
  }
  {
    const CameraRenderer camera(embree);  // fresh ray-table cache
    for (int f = 2; f >= 0; --f) {
      backward_sweeps[f] = lidar.Simulate(f, lidar_options);
      backward[f] = camera.Render(f, theta, options);
    }
  }
  for (int f = 0; f < 3; ++f) {
    EXPECT_TRUE(SameSweep(forward_sweeps[f], backward_sweeps[f])) << f;
    EXPECT_TRUE(SameBytes(forward[f].rgb, backward[f].rgb)) << f;
    EXPECT_TRUE(SameBytes(forward[f].depth, backward[f].depth)) << f;
  }
  // And frames do differ (noise is keyed by frame, the ego moves): the
  // comparison above is not trivially true.
  EXPECT_FALSE(SameBytes(forward[0].rgb, forward[1].rgb));
  EXPECT_FALSE(SameSweep(forward_sweeps[0], forward_sweeps[1]));
}

TEST(Determinism, SeedChangesTheNoise) {
  const Scene scene = MovingStreet();
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  LidarOptions a, b;
  a.seed = 1;
  b.seed = 2;
  EXPECT_FALSE(SameSweep(lidar.Simulate(0, a), lidar.Simulate(0, b)));
  EXPECT_TRUE(SameSweep(lidar.Simulate(0, a), lidar.Simulate(0, a)));
}

}  // namespace
}  // namespace calica
