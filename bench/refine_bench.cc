#include "bench/refine_bench.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fmt/format.h>
#include <vector>

#include "calica/refine/refine.h"
#include "core/dataset.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/point_cloud_io.h"
#include "core/timing.h"
#include "sim/sequence_writer.h"

namespace calica {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

std::string RunRefineBench(const RefineBenchOptions& o) {
  if (o.window < 1 || o.window > 100) throw ConfigError("bench refine: --window must be in [1, 100]");
  if (o.repetitions < 1) throw ConfigError("bench refine: --repetitions must be >= 1");
  if (o.scratch_dir.empty()) throw ConfigError("bench refine: no scratch folder");
  SequenceOptions seq;
  seq.scene = o.scene;
  seq.frames = o.window;
  seq.seed = 7;
  seq.out = o.scratch_dir;
  seq.progress = false;
  WriteSequence(seq);
  const Dataset ds = OpenDataset(o.scratch_dir);
  RefineOptions ro;
  ro.threads = o.threads;
  std::vector<cv::Mat> images;
  std::vector<LidarCloud> clouds;
  for (const DatasetFrame& f : ds.frames) {
    images.push_back(ReadImage(f.image_path));
    clouds.push_back(ReadVelodyneBin(f.cloud_path));
  }
  // 0.5 deg and 0.05 m per axis, 20 px and 0.1 of xi: inside the label ranges.
  const Calibration truth = *ds.frames[0].truth;
  Correction dev;
  dev.df = 20;
  dev.dxi = truth.xi >= 0.1 ? -0.1 : 0.1;
  dev.delta = Rigid3d(QuaternionFromEulerXYZ(Eigen::Vector3d(0.5, -0.5, 0.5) * M_PI / 180), Eigen::Vector3d(0.05, -0.05, 0.05));
  const Calibration start = ApplyCorrection(truth, dev);
  std::vector<double> prep_ms, solve_ms, global_ms;
  RefineResult last, last_global;
  RefineOptions local = ro;
  local.global_start = false;
  for (int rep = 0; rep < o.repetitions; ++rep) {
    std::vector<RefineFrame> frames;
    for (size_t i = 0; i < images.size(); ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      frames.push_back(MakeRefineFrame(images[i], clouds[i], ro));
      frames.back().world_from_lidar = ds.frames[i].world_from_lidar;
      prep_ms.push_back(MsSince(t0));
    }
    const auto t0 = std::chrono::steady_clock::now();
    last = Refine(frames, start, local);
    solve_ms.push_back(MsSince(t0));
    const auto t1 = std::chrono::steady_clock::now();
    last_global = Refine(frames, start, ro);
    global_ms.push_back(MsSince(t1));
  }
  std::error_code ec;
  std::filesystem::remove_all(o.scratch_dir, ec);
  const CalibrationErrors e = ComputeErrors(last.theta, truth), eg = ComputeErrors(last_global.theta, truth);
  const double prep = Median(prep_ms), solve = Median(solve_ms), global = Median(global_ms);
  std::string out = fmt::format("refine bench: scene {}, window {} frames, {} repetitions, {} thread(s)\n", o.scene, o.window,
                                o.repetitions, o.threads);
  out += fmt::format("  frame preparation (edges, distance field, edge points): {:.1f} ms per frame (median)\n", prep);
  out += fmt::format("  local solve (the loop's: 3 levels + covariance):         {:.1f} ms per window (median)\n", solve);
  out += fmt::format("  window total, local: {:.1f} ms = {:.1f} ms per frame; {} iterations, {} edge points, status {}\n",
                     prep * o.window + solve, (prep * o.window + solve) / o.window, last.iterations, last.edge_points,
                     last.status);
  out += fmt::format("  with the global start (calibrate's: scans + {} local solves): {:.1f} ms per window (median)\n",
                     ro.global_candidates + 1, global);
  auto line = [](const char* what, const CalibrationErrors& x) {
    return fmt::format("  {} vs frame 0 truth: rot {:.3f} deg, trans {:.3f} m, f {:.2f} px, xi {:.4f}, field {:.2f} px, "
                       "overlay {:.2f} px\n",
                       what, x.rot_axis_mean_deg, x.trans_axis_mean_m, x.f_err_px, x.xi_err, x.field_rms_px, x.overlay_rms_px);
  };
  out += line("local ", e);
  out += line("global", eg);
  return out;
}

}  // namespace calica
