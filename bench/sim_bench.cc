#include "bench/sim_bench.h"

#include <tbb/info.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdarg>
#include <cstdio>
#include <optional>
#include <sstream>
#include <utility>

#include "core/error.h"
#include "core/timing.h"
#include "sim/camera_renderer.h"
#include "sim/embree_scene.h"
#include "sim/lidar.h"
#include "sim/sequence_writer.h"

namespace calica {

const char* EmbreeVersionString();  // version.cc

namespace {

using Clock = std::chrono::steady_clock;


template <typename F>
double MedianMs(int warmup, int repetitions, F&& work) {
  for (int i = 0; i < warmup; ++i) work();
  std::vector<double> ms(repetitions);
  for (int i = 0; i < repetitions; ++i) {
    const auto start = Clock::now();
    work();
    ms[i] = MsSince(start);
  }
  std::nth_element(ms.begin(), ms.begin() + repetitions / 2, ms.end());
  double median = ms[repetitions / 2];
  if (repetitions % 2 == 0) {
    const double lower = *std::max_element(ms.begin(), ms.begin() + repetitions / 2);
    median = 0.5 * (median + lower);
  }
  return median;
}

// Medians of two workloads timed in alternation (a, b, a, b, ...): on a
// shared, loaded machine both see the same load, so their ratio (what the
// targets are stated in) is stable even when the absolute times are not.
template <typename A, typename B>
std::pair<double, double> PairedMedianMs(int warmup, int repetitions, A&& a, B&& b) {
  for (int i = 0; i < warmup; ++i) {
    a();
    b();
  }
  std::vector<double> ms_a(repetitions), ms_b(repetitions);
  for (int i = 0; i < repetitions; ++i) {
    ms_a[i] = MedianMs(0, 1, a);
    ms_b[i] = MedianMs(0, 1, b);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  return {median(ms_a), median(ms_b)};
}

std::string Line(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string Line(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, args);
  va_end(args);
  return std::string(buf) + "\n";
}

}  // namespace

std::string SimBenchOptions::Check() const {
  if (repetitions < 1) return "bench option repetitions must be >= 1";
  if (warmup < 0) return "bench option warmup must be >= 0";
  if (threads < 0) return "bench option threads must be >= 0";
  for (const ExtraBenchCase& e : extra)
    if (e.name.empty() || !e.run) return "bench extra cases need a name and a callable";
  return "";
}

SimBenchResult RunSimBench(const Scene& scene, const Calibration& theta, const SimBenchOptions& options) {
  if (const std::string p = options.Check(); !p.empty()) throw ConfigError(p);
  std::optional<tbb::global_control> thread_limit;
  if (options.threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, options.threads);
  SimBenchResult r;
  r.scene_name = scene.name;
  r.embree_version = EmbreeVersionString();
  r.threads = static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  r.repetitions = options.repetitions;
  r.width = theta.width;
  r.height = theta.height;

  auto start = Clock::now();
  const EmbreeScene embree(scene);
  r.scene_build_ms = MsSince(start);
  const LidarSimulator lidar(embree, LidarModelByName(options.lidar));
  const CameraRenderer camera(embree);
  const double time_s = options.frame * scene.frame_period_s;

  // Lidar: full model vs. the same rays intersected only.
  LidarOptions lidar_options;
  lidar_options.seed = options.seed;
  const RayPackets sweep_rays = lidar.SweepPackets(time_s);
  r.lidar_rays = sweep_rays.NumRays();
  LidarSweep sweep;  // reused across runs, as a sequence writer would
  const auto [lidar_ceiling_ms, lidar_ms] = PairedMedianMs(
      options.warmup, options.repetitions, [&] { embree.IntersectOnly(sweep_rays); },
      [&] { lidar.SimulateAt(time_s, options.frame, lidar_options, &sweep); });
  r.lidar_ceiling = {"embree ceiling, lidar rays", lidar_ceiling_ms, static_cast<double>(r.lidar_rays), 0.0, ""};
  r.lidar = {"lidar sweep (" + options.lidar + ")", lidar_ms, static_cast<double>(r.lidar_rays), lidar_ceiling_ms, ""};
  r.lidar_points = static_cast<long>(sweep.points.size());

  // Camera: the ray table is built once per intrinsics (every frame under a
  // drifting f / xi); time a rebuild apart, alternating f so the cache misses.
  Calibration drifted = theta;
  int flip = 0;
  r.ray_table_ms = MedianMs(options.warmup, options.repetitions, [&] {
    drifted.f = theta.f + ((flip++ & 1) ? 0.5 : -0.5);
    camera.PrepareRays(drifted, false);
  });
  const RayPackets pixel_rays = camera.CentrePackets(time_s, theta);
  r.camera_primary_rays = pixel_rays.NumRays();
  CameraRenderOptions cam_options;
  cam_options.seed = options.seed;
  cam_options.samples_per_pixel = 1;
  const auto [camera_ceiling_ms, camera_ms] = PairedMedianMs(
      options.warmup, options.repetitions, [&] { embree.IntersectOnly(pixel_rays); },
      [&] { camera.RenderAt(time_s, options.frame, theta, cam_options); });
  r.camera_ceiling = {"embree ceiling, camera rays", camera_ceiling_ms, static_cast<double>(r.camera_primary_rays), 0.0, ""};
  r.camera_1spp = {"camera frame 1 spp", camera_ms, 0.0, camera_ceiling_ms, ""};
  cam_options.samples_per_pixel = 4;
  r.camera_4spp = {"camera frame 4 spp", MedianMs(options.warmup, options.repetitions, [&] {
                     camera.RenderAt(time_s, options.frame, theta, cam_options);
                   }), 0.0, 0.0, ""};

  for (const ExtraBenchCase& e : options.extra)
    r.extra.push_back({e.name, MedianMs(options.warmup, options.repetitions, e.run), 0.0, 0.0, e.rate_unit});
  return r;
}

std::string SimBenchResult::Report() const {
  std::string s;
  s += Line("calica bench sim: scene '%s', Embree %s, %d threads, median of %d runs", scene_name.c_str(),
            embree_version.c_str(), threads, repetitions);
  s += Line("  scene build (BVH)              %8.2f ms (once per scene)", scene_build_ms);
  s += Line("  %-30s %8.2f ms  %ld rays, %ld points  ratio %.2fx ceiling (target <= 2x: %s)", lidar.name.c_str(),
            lidar.median_ms, lidar_rays, lidar_points, lidar.median_ms / lidar_ceiling.median_ms,
            LidarWithinTarget() ? "met" : "NOT met");
  s += Line("  %-30s %8.2f ms  %.1f Mrays/s", lidar_ceiling.name.c_str(), lidar_ceiling.median_ms,
            lidar_rays / lidar_ceiling.median_ms / 1e3);
  s += Line("  %-30s %8.2f ms  %dx%d  ratio %.2fx ceiling (target <= 3x: %s)", camera_1spp.name.c_str(),
            camera_1spp.median_ms, width, height, camera_1spp.median_ms / camera_ceiling.median_ms,
            CameraWithinTarget() ? "met" : "NOT met");
  s += Line("  %-30s %8.2f ms  %dx%d  ratio %.2fx ceiling", camera_4spp.name.c_str(), camera_4spp.median_ms, width,
            height, camera_4spp.median_ms / camera_ceiling.median_ms);
  s += Line("  %-30s %8.2f ms  %ld primary rays, %.1f Mrays/s", camera_ceiling.name.c_str(), camera_ceiling.median_ms,
            camera_primary_rays, camera_primary_rays / camera_ceiling.median_ms / 1e3);
  s += Line("  camera ray table (USM unproject) %6.2f ms (rebuilt when f / xi change, cached otherwise)", ray_table_ms);
  for (const BenchLine& e : extra)
    s += Line("  %-30s %8.2f ms  %.2f %s", e.name.c_str(), e.median_ms, 1000.0 / e.median_ms, e.rate_unit.c_str());
  return s;
}

ExtraBenchCase SequenceFrameBenchCase(const std::string& scene_name, const std::string& scratch_dir) {
  ExtraBenchCase c;
  c.name = "calica sim frame (" + scene_name + ", 1242x375 1 spp + full sweep, PNG+EXR+bin written)";
  c.run = SequenceFrameWriter(scene_name, scratch_dir);
  return c;
}

}  // namespace calica
