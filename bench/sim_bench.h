// `calica bench sim`: sensor simulation throughput on one scene, with an
// Embree reference ceiling measured in the same run on the same scene:
//   - Lidar sweep (full model: packets, decoding, intensity, noise, motion
//     compensation, compaction) vs. the same rays (same poses, 16-lane packets
//     per column) intersected only;
//   - camera frame at 1 and 4 spp (full shading, shadow rays, noise, sRGB)
//     vs. the pixel-centre primary rays (16 = 4 x 4 pixel packets) intersected only.
// Every number is the median over `repetitions` timed runs after `warmup`
// untimed ones; the ratio is median(model) / median(ceiling). A model and
// its ceiling are timed in alternation (ceiling, model, ceiling, ...) so that
// both see the same machine load.
//
// Extra lines (e.g. a full `calica sim` frame, written by the sequence
// writer) are added as ExtraBenchCase: a name and a callable timed like the
// rest; the report prints its median ms and its rate (1000 / ms per second).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "scenes/scene.h"

namespace calica {

struct ExtraBenchCase {
  std::string name;             // e.g. "calica sim frame (render + write)"
  std::function<void()> run;    // one unit of work (one frame)
  std::string rate_unit = "frames/s";
};

struct SimBenchOptions {
  int repetitions = 15;
  int warmup = 2;
  std::string lidar = "hdl64e";  // LidarModelByName
  int frame = 0;                 // the scene frame whose poses are used
  uint64_t seed = 0;
  int threads = 0;               // worker threads; 0: TBB's default (all cores)
  std::vector<ExtraBenchCase> extra;
  std::string Check() const;     // empty when valid
};

struct BenchLine {
  std::string name;
  double median_ms = 0.0;
  double rays = 0.0;       // rays cast per run (primary + shadow where shaded); 0 if not counted
  double ceiling_ms = 0.0; // 0 when the line has no ceiling
  std::string rate_unit;   // for extra lines
};

struct SimBenchResult {
  std::string scene_name;
  std::string embree_version;
  int threads = 0;
  int repetitions = 0;
  int width = 0, height = 0;
  long lidar_rays = 0, lidar_points = 0, camera_primary_rays = 0;
  double ray_table_ms = 0.0;  // median rebuild for new intrinsics (cached while they stay)
  double scene_build_ms = 0.0;
  BenchLine lidar, camera_1spp, camera_4spp, lidar_ceiling, camera_ceiling;
  std::vector<BenchLine> extra;
  // Speed targets on the 2-core reference machine.
  bool LidarWithinTarget() const { return lidar.median_ms <= 2.0 * lidar_ceiling.median_ms; }
  bool CameraWithinTarget() const { return camera_1spp.median_ms <= 3.0 * camera_ceiling.median_ms; }
  std::string Report() const;  // the lines `calica bench sim` prints
};

// Runs the benchmark on `scene` with the camera of `theta` (its intrinsics,
// image size and cam_from_lidar). Throws ConfigError for bad options.
SimBenchResult RunSimBench(const Scene& scene, const Calibration& theta, const SimBenchOptions& options);

// A bench line for `calica bench sim`: one full `calica sim` frame (1242x375
// camera + full sweep, PNG + EXR + .bin written) of `scene_name` rendered
// into a scratch folder `scratch_dir`, each call the next frame
// (sim/sequence_writer.h SequenceFrameWriter).
ExtraBenchCase SequenceFrameBenchCase(const std::string& scene_name, const std::string& scratch_dir);

}  // namespace calica
