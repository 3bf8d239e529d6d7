// Per-kernel Google Benchmark timings of sim/ on an analytic street (a
// ground plane and a row of boxes both sides); `calica bench sim` measures
// the default city with its Embree ceiling; BM_CityCameraFrame renders that
// city frame alone and BM_CityLidarSweep its sweep, for profiling each
// without the bench's other parts.
#include <benchmark/benchmark.h>

#include "scenes/description.h"
#include "scenes/generate.h"

#include "sim/camera_renderer.h"
#include "sim/embree_scene.h"
#include "sim/lidar.h"

namespace calica {
namespace {

void AddBox(Scene* scene, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, int material, int id) {
  Mesh m;
  m.name = "box";
  m.material = material;
  m.object_id = id;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (auto& t : f) m.triangles.emplace_back(t[0], t[1], t[2]);
  scene->meshes.push_back(m);
}

const Scene& Street() {
  static const Scene scene = [] {
    Scene s;
    s.name = "analytic street";
    Material ground;
    ground.texture = TextureKind::kAsphalt;
    ground.albedo = Eigen::Vector3f(0.3f, 0.3f, 0.3f);
    Material wall;
    wall.texture = TextureKind::kBrick;
    wall.albedo = Eigen::Vector3f(0.6f, 0.3f, 0.2f);
    s.materials = {ground, wall};
    AddBox(&s, Eigen::Vector3f(-200, -200, -1.83f), Eigen::Vector3f(200, 200, -1.73f), 0, 1);
    for (int i = -10; i < 10; ++i)
      for (float side : {-1.0f, 1.0f})
        AddBox(&s, Eigen::Vector3f(i * 12.0f, side * 9.0f - 3.0f, -1.73f),
               Eigen::Vector3f(i * 12.0f + 10.0f, side * 9.0f + 3.0f, 10.0f + (i & 3) * 4.0f), 1, 2);
    s.trajectory.times_s = {0.0, 10.0};
    s.trajectory.world_from_lidar = {Rigid3d(), Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(80, 0, 0))};
    return s;
  }();
  return scene;
}

Calibration KittiTheta() {
  Calibration theta;
  theta.cam_from_lidar = Rigid3d(Eigen::Quaterniond(Eigen::Matrix3d((Eigen::Matrix3d() << 0, -1, 0, 0, 0, -1, 1, 0, 0).finished())),
                                 Eigen::Vector3d(0.06, -0.08, -0.27));
  return theta;
}

void BM_LidarSweep(benchmark::State& state) {
  const EmbreeScene embree(Street());
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  for (auto _ : state) benchmark::DoNotOptimize(lidar.Simulate(1, LidarOptions()).points.size());
  state.counters["rays"] = static_cast<double>(lidar.model().NumRaysPerSweep());
}
BENCHMARK(BM_LidarSweep)->Unit(benchmark::kMillisecond);

void BM_LidarCeiling(benchmark::State& state) {
  const EmbreeScene embree(Street());
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const RayPackets rays = lidar.SweepPackets(0.1);
  for (auto _ : state) benchmark::DoNotOptimize(embree.IntersectOnly(rays));
}
BENCHMARK(BM_LidarCeiling)->Unit(benchmark::kMillisecond);

void BM_CameraFrame(benchmark::State& state) {
  const EmbreeScene embree(Street());
  const CameraRenderer camera(embree);
  CameraRenderOptions options;
  options.samples_per_pixel = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(camera.Render(1, KittiTheta(), options).rgb.data);
}
BENCHMARK(BM_CameraFrame)->Arg(1)->Arg(4)->Unit(benchmark::kMillisecond);

// What `calica bench sim` times by default: the city of seed 0, its rig, frame 10.
constexpr int kCityFrame = 10;
struct City {
  SceneDescription description;
  Scene scene;
};
const City& DefaultCity() {
  static const City city = [] {
    City c;
    c.description = LoadSceneDescription("city");
    c.scene = GenerateScene(c.description, 0);
    return c;
  }();
  return city;
}

void BM_CityCameraFrame(benchmark::State& state) {
  const City& city = DefaultCity();
  const EmbreeScene embree(city.scene);
  const CameraRenderer camera(embree);
  CameraRenderOptions options;
  options.samples_per_pixel = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(camera.Render(kCityFrame, city.description.rig.theta0, options).rgb.data);
}
BENCHMARK(BM_CityCameraFrame)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_CityLidarSweep(benchmark::State& state) {
  const City& city = DefaultCity();
  const EmbreeScene embree(city.scene);
  const LidarSimulator lidar(embree, LidarModelByName(city.description.rig.lidar));
  LidarSweep sweep;  // reused, as `calica bench sim` and the sequence writer do
  for (auto _ : state) {
    lidar.SimulateAt(kCityFrame * city.scene.frame_period_s, kCityFrame, LidarOptions(), &sweep);
    benchmark::DoNotOptimize(sweep.points.data());
  }
}
BENCHMARK(BM_CityLidarSweep)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace calica
