// Spinning Lidar simulation over an EmbreeScene (firing model: lidar_model.h).
//
// Per ray (laser l, column c) of a sweep with reference time t_ref:
//   - pose: world_from_lidar(t_ref + time_offset(c)) from the scene trajectory
//     (ego motion during the sweep);
//   - first hit within [0, max_range_m]; no hit (sky) or beyond range -> no return;
//   - self-hit: the hit point (in the Lidar frame of that instant) inside
//     Scene::ego_box -> no return; closer than min_range_m -> no return;
//   - return energy E = rho_eff * cos_term / r^2, rho = Material::lidar_reflectivity;
//     Lambertian: rho_eff = rho, cos_term = cos(incidence);
//     retro-reflective (lane paint): rho_eff = min(1, retro_gain * rho),
//     cos_term = cos(incidence)^0.2 (light returns towards the source at any angle);
//     E < min_energy -> no return (drop-out by range / low energy);
//   - with noise: range += sigma * n, n ~ N(0, 1) (inverse normal CDF, Acklam's
//     approximation, relative error < 1.2e-9, of one 53-bit uniform; untruncated up to
//     ~8.3 sigma, the 2^-54 resolution limit) and a detectable return is lost with
//     probability random_dropout, both from RandomStream(seed, frame,
//     laser << 32 | column, purpose) (core/random.h), so the result is
//     independent of thread count and evaluation order;
//   - reflectance = clamp(rho_eff * cos_term * exp(-attenuation_per_m * r), 0, 1).
//
// Output frame: ego-motion compensated (default) = the Lidar frame at t_ref
// (every point re-expressed through the world); raw = each point in the
// Lidar frame at its own firing time (range * laser direction), as an
// uncompensated rolling sweep.
//
// Exact point count: LidarModel::NumRaysPerSweep() rays are cast (133 344 for
// hdl64e); points.size() = num_rays - num_no_hit - num_self_hits -
// num_too_close - num_low_energy - num_random_dropouts. Points are ordered by
// column, then by laser in table order within the column.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/embree_scene.h"
#include "sim/lidar_model.h"

namespace calica {

struct LidarOptions {
  bool noise = true;                // range noise and random drop-out
  bool motion_compensation = true;  // false: raw rolling sweep
  uint64_t seed = 0;
  std::optional<double> range_noise_sigma_m;  // overrides the table's sigma
  std::string Check() const;                  // empty when valid
};

struct LidarSweep {
  int frame = 0;
  double time_s = 0.0;  // reference time t_ref = frame * Scene::frame_period_s
  bool motion_compensated = true;
  // x, y, z [m] in the Lidar frame (see above), reflectance in [0, 1]: the
  // KITTI velodyne .bin record, in that order.
  std::vector<std::array<float, 4>> points;
  std::vector<uint16_t> laser;          // laser id (row of the table) per point
  std::vector<uint32_t> column;         // firing column per point
  std::vector<float> time_offset_s;     // firing time - time_s per point
  // Ray accounting (sum = num_rays).
  long num_rays = 0;
  long num_no_hit = 0;       // sky or beyond max_range_m
  long num_self_hits = 0;    // inside the ego box
  long num_too_close = 0;    // closer than min_range_m
  long num_low_energy = 0;   // below the detection threshold
  long num_random_dropouts = 0;
};

class LidarSimulator {
 public:
  // `scene` must outlive the simulator. Precomputes the per-ray directions.
  LidarSimulator(const EmbreeScene& scene, LidarModel model);

  const LidarModel& model() const { return model_; }

  // One sweep whose reference time is frame * Scene::frame_period_s.
  // Throws ConfigError if options.Check() fails.
  LidarSweep Simulate(int frame, const LidarOptions& options) const;
  // The same with an explicit reference time; `frame` only keys the noise.
  LidarSweep SimulateAt(double time_s, int frame, const LidarOptions& options) const;
  // The same into `sweep`, reusing its buffers (no allocation in steady state).
  void SimulateAt(double time_s, int frame, const LidarOptions& options, LidarSweep* sweep) const;

  // The world-frame rays of a sweep exactly as Simulate casts them (same
  // poses, directions, t_far and 16-lane packets per column), for the Embree
  // reference ceiling of bench.h.
  RayPackets SweepPackets(double time_s) const;

 private:
  const EmbreeScene* scene_;
  LidarModel model_;
  std::vector<std::vector<int>> block_lasers_;
  std::vector<long> column_first_ray_;    // size columns + 1
  std::vector<float> dir_in_lidar_;       // 3 per ray
  std::vector<int> ray_laser_;            // laser id per ray
  std::vector<double> column_time_offset_s_;
  std::vector<int> geom_material_;        // Mesh::material per Embree geometry ID (mesh index)
};

}  // namespace calica
