#include "sim/lidar.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/random.h"
#include "sim/embree_packet.h"
#include "sim/shading.h"

namespace calica {

namespace {

enum class RayStatus : uint8_t { kPoint, kNoHit, kSelfHit, kTooClose, kLowEnergy, kDropout };


constexpr uint64_t kNoisePurpose = HashPurpose("lidar_noise");

// Standard normal quantile, Acklam's rational approximation (relative error
// < 1.15e-9 over (0, 1)). Used instead of the polar / Box-Muller method
// because it turns ONE 53-bit uniform into an (essentially exact) N(0, 1)
// variate: the central region (p in [0.02425, 0.97575], ~95% of draws) is a
// degree-5/5 rational in p - 0.5 (no log, sqrt or rejection), and only the
// ~5% tail draws pay one log and one sqrt. The previous Irwin-Hall sum of
// four uniforms was cheaper still but truncated at 3.46 sigma, which the
// issue's "Gaussian range noise" does not allow.
double InverseNormalCdf(uint64_t bits) {
  static constexpr double a[6] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                                  1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[5] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                                  6.680131188771972e+01, -1.328068155288572e+01};
  static constexpr double c[6] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                  -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[4] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                                  3.754408661907416e+00};
  constexpr double kLow = 0.02425;
  // p = (k + 1/2) 2^-53 with k the top 53 bits: strictly inside (0, 1), and
  // 1 - p = (2^53 - k - 1/2) 2^-53 is exact, so both tails are symmetric and
  // never take log(0).
  const uint64_t k = bits >> 11;
  const double p = (static_cast<double>(k) + 0.5) * 0x1.0p-53;
  const double q = p - 0.5;
  if (std::abs(q) <= 0.5 - kLow) {
    const double r = q * q;
    return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
           (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
  }
  const double tail = q < 0.0 ? p : (static_cast<double>((uint64_t{1} << 53) - k) - 0.5) * 0x1.0p-53;
  const double t = std::sqrt(-2.0 * std::log(tail));
  const double x = (((((c[0] * t + c[1]) * t + c[2]) * t + c[3]) * t + c[4]) * t + c[5]) /
                   ((((d[0] * t + d[1]) * t + d[2]) * t + d[3]) * t + 1.0);
  return q < 0.0 ? x : -x;
}

// The per-ray noise: draw k is SplitMix64(key + k) with key =
// HashKey(seed, frame, laser << 32 | column, "lidar_noise") (one hash per draw).
// The range noise is InverseNormalCdf of the 53-bit uniform of draw 0: one
// hash per ray (the polar method cost ~2.5 hashes, a log, a sqrt and a
// rejection branch per ray -- a large share of the sweep beyond the Embree
// ceiling). The drop-out draw is draw 1.
struct RayNoise {
  uint64_t key;
  double Normal() const { return InverseNormalCdf(SplitMix64(key)); }
  double Uniform() const { return static_cast<double>(SplitMix64(key + 1) >> 11) * 0x1.0p-53; }
};

bool InBox(const Eigen::Vector3d& p, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  return p.x() >= lo.x() && p.y() >= lo.y() && p.z() >= lo.z() && p.x() <= hi.x() && p.y() <= hi.y() &&
         p.z() <= hi.z();
}

}  // namespace

std::string LidarOptions::Check() const {
  if (range_noise_sigma_m && !(*range_noise_sigma_m >= 0.0 && std::isfinite(*range_noise_sigma_m)))
    return "lidar option range_noise_sigma_m must be finite and >= 0";
  return "";
}

LidarSimulator::LidarSimulator(const EmbreeScene& scene, LidarModel model) : scene_(&scene), model_(std::move(model)) {
  const std::string problem = model_.Check();
  if (!problem.empty()) throw ConfigError("lidar model '" + model_.name + "': " + problem);
  block_lasers_ = model_.BlockLasers();
  // Material per Embree geometry ID (= mesh index), so that the sweep's hit
  // decode touches no Mesh (see SimulateAt).
  const Scene& sc = scene.scene();
  geom_material_.assign(sc.meshes.size(), 0);
  for (size_t g = 0; g < sc.meshes.size(); ++g) geom_material_[g] = sc.meshes[g].material;
  const int n = model_.columns_per_revolution;
  column_first_ray_.assign(n + 1, 0);
  column_time_offset_s_.resize(n);
  for (int c = 0; c < n; ++c) {
    const auto& lasers = block_lasers_[c % model_.num_blocks];
    column_first_ray_[c + 1] = column_first_ray_[c] + static_cast<long>(lasers.size());
    const double azimuth = M_PI - 2.0 * M_PI * (c + 0.5) / n;
    column_time_offset_s_[c] = -azimuth / (2.0 * M_PI * model_.rotation_hz);
    for (int l : lasers) {
      const LidarLaser& laser = model_.lasers[l];
      const double a = azimuth + laser.azimuth_offset_rad, e = laser.elevation_rad;
      dir_in_lidar_.push_back(static_cast<float>(std::cos(e) * std::cos(a)));
      dir_in_lidar_.push_back(static_cast<float>(std::cos(e) * std::sin(a)));
      dir_in_lidar_.push_back(static_cast<float>(std::sin(e)));
      ray_laser_.push_back(l);
    }
  }
}

LidarSweep LidarSimulator::Simulate(int frame, const LidarOptions& options) const {
  return SimulateAt(frame * scene_->scene().frame_period_s, frame, options);
}

RayPackets LidarSimulator::SweepPackets(double time_s) const {
  const Scene& scene = scene_->scene();
  RayPackets packets;
  for (int c = 0; c < model_.columns_per_revolution; ++c) {
    const Rigid3d world_from_lidar = scene.trajectory.At(time_s + column_time_offset_s_[c]);
    const Eigen::Matrix3d rot = world_from_lidar.rotation.toRotationMatrix();
    const Eigen::Vector3f origin = world_from_lidar.translation.cast<float>();
    for (long r = column_first_ray_[c]; r < column_first_ray_[c + 1]; ++r) {
      const Eigen::Vector3d d = rot * Eigen::Map<const Eigen::Vector3f>(&dir_in_lidar_[3 * r]).cast<double>();
      packets.Push(origin, d.cast<float>(), static_cast<float>(model_.max_range_m));
    }
    packets.ClosePacket();  // packets never straddle columns, as in Simulate
  }
  return packets;
}

LidarSweep LidarSimulator::SimulateAt(double time_s, int frame, const LidarOptions& options) const {
  LidarSweep sweep;
  SimulateAt(time_s, frame, options, &sweep);
  return sweep;
}

void LidarSimulator::SimulateAt(double time_s, int frame, const LidarOptions& options, LidarSweep* out) const {
  const std::string problem = options.Check();
  if (!problem.empty()) throw ConfigError(problem);
  const Scene& scene = scene_->scene();
  const LidarModel& m = model_;
  const double sigma = options.range_noise_sigma_m.value_or(m.range_noise_sigma_m);
  const Rigid3d lidar_ref_from_world = scene.trajectory.At(time_s).Inverse();
  const long num_rays = column_first_ray_.back();
  // Dense per-ray outputs, compacted after tracing; `out`'s buffers are reused.
  LidarSweep& sweep = *out;
  sweep.num_no_hit = sweep.num_self_hits = sweep.num_too_close = sweep.num_low_energy = sweep.num_random_dropouts = 0;
  sweep.points.resize(num_rays);
  // Per-thread scratch, kept across sweeps: a fresh 130 kB buffer is an mmap
  // whose pages fault in at ~35 us each on the 2-core VM (~1 ms a sweep).
  // (A thread_local is not captured by the lambda below: workers reach it
  // through this pointer.)
  thread_local std::vector<RayStatus> status_scratch;
  status_scratch.resize(num_rays);
  RayStatus* const status = status_scratch.data();
  RTCScene rtc = internal::ToRtc(scene_->rtc_scene());
  const unsigned sphere_geom = scene_->sphere_geom_id();
  // HashKey(seed, frame, index, purpose) with its (seed, frame) half hoisted
  // out of the ray loop: the same keys (same bytes out), two hashes a ray
  // fewer.
  const uint64_t key_prefix = SplitMix64(SplitMix64(options.seed) ^ static_cast<uint64_t>(frame));

  auto trace_columns = [&](const tbb::blocked_range<int>& range) {
    RTCIntersectContext context = internal::CoherentContext();
    alignas(64) RTCRayHit16 packet;
    alignas(64) int valid[internal::kPacketSize];
    for (int c = range.begin(); c != range.end(); ++c) {
      const Rigid3d world_from_lidar = scene.trajectory.At(time_s + column_time_offset_s_[c]);
      const Rigid3d lidar_ref_from_lidar = lidar_ref_from_world * world_from_lidar;
      // Motion compensation as a matrix: one 3x3 product a point instead of
      // the quaternion's two cross products (a tenth of the decode cost).
      const Eigen::Matrix3d comp_rot = lidar_ref_from_lidar.rotation.toRotationMatrix();
      const Eigen::Vector3d& comp_t = lidar_ref_from_lidar.translation;
      const Eigen::Matrix3d rot = world_from_lidar.rotation.toRotationMatrix();
      const Eigen::Vector3d& origin = world_from_lidar.translation;
      const Eigen::Vector3d origin_error = origin.cast<float>().cast<double>() - origin;
      const long first = column_first_ray_[c], last = column_first_ray_[c + 1];
      for (long p0 = first; p0 < last; p0 += internal::kPacketSize) {
        const int lanes = static_cast<int>(std::min<long>(internal::kPacketSize, last - p0));
        Eigen::Vector3d dir_in_world[internal::kPacketSize];
        for (int i = 0; i < internal::kPacketSize; ++i) {
          if (i < lanes) {
            dir_in_world[i] = rot * Eigen::Map<const Eigen::Vector3f>(&dir_in_lidar_[3 * (p0 + i)]).cast<double>();
            internal::SetRay16(packet.ray, i, static_cast<float>(origin.x()), static_cast<float>(origin.y()),
                               static_cast<float>(origin.z()), static_cast<float>(dir_in_world[i].x()),
                               static_cast<float>(dir_in_world[i].y()), static_cast<float>(dir_in_world[i].z()), 0.0f,
                               static_cast<float>(m.max_range_m));
            valid[i] = -1;
          } else {
            internal::SetInactive16(packet.ray, i);
            valid[i] = 0;
          }
        }
        internal::ClearHit16(packet.hit);
        rtcIntersect16(valid, rtc, &context, &packet);
        // The noise draws of the packet's rays in one loop of independent
        // iterations (they depend on laser and column only), so the CPU
        // overlaps the rational's divisions; per ray inside the decode
        // below, each waited on its own. Unused for rays without a point.
        double normal_draw[internal::kPacketSize], uniform_draw[internal::kPacketSize];
        if (options.noise) {
          for (int i = 0; i < lanes; ++i) {
            const long r = p0 + i;
            const RayNoise rng{SplitMix64(
                SplitMix64(key_prefix ^ ((static_cast<uint64_t>(ray_laser_[r]) << 32) | static_cast<uint64_t>(c))) ^
                kNoisePurpose)};
            normal_draw[i] = rng.Normal();
            uniform_draw[i] = rng.Uniform();
          }
        }
        for (int i = 0; i < lanes; ++i) {
          const long r = p0 + i;
          RayStatus& out = status[r];
          if (packet.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
            out = RayStatus::kNoHit;
            continue;
          }
          // Light decode. Triangles (almost every return): the range is
          // Embree's own float tfar, the incidence from its geometric normal
          // Ng, the material from a per-geomID table -- no re-read of the
          // mesh's triangle and vertices (in double), which under callgrind
          // was the whole gap to the ceiling: the sweep was memory-bound on
          // those cache misses, not on instructions. tfar is accurate to
          // ~1e-7 relative (~1e-5 m at 120 m), inside the 1e-4 m no-noise
          // tolerance; the one larger error, the float rounding of a large
          // world origin, is removed below to first order from Ng. Spheres
          // (rare) keep DecodeHit's exact double re-solve.
          const unsigned geom = packet.hit.geomID[i];
          double range;
          float cos_inc;
          int material;
          if (geom == sphere_geom) {
            const float ng[3] = {packet.hit.Ng_x[i], packet.hit.Ng_y[i], packet.hit.Ng_z[i]};
            const SurfaceHit hit = scene_->DecodeHit(origin, dir_in_world[i], geom, packet.hit.primID[i],
                                                     packet.hit.u[i], packet.hit.v[i], ng, packet.ray.tfar[i], false);
            range = hit.distance_m;
            cos_inc = hit.cos_incidence;
            material = hit.material;
          } else {
            const double nx = packet.hit.Ng_x[i], ny = packet.hit.Ng_y[i], nz = packet.hit.Ng_z[i];
            const double n_dot_d = nx * dir_in_world[i].x() + ny * dir_in_world[i].y() + nz * dir_in_world[i].z();
            const double n_len = std::sqrt(nx * nx + ny * ny + nz * nz);
            range = packet.ray.tfar[i];
            // The ray started at the float origin; the plane n.x = c is at
            // t = tfar + n.(o_float - o) / n.d from the exact origin.
            if (std::abs(n_dot_d) > 1e-3 * n_len)
              range += (nx * origin_error.x() + ny * origin_error.y() + nz * origin_error.z()) / n_dot_d;
            cos_inc = n_len > 0.0 ? std::clamp(static_cast<float>(std::abs(n_dot_d) / n_len), 0.0f, 1.0f) : 1.0f;
            material = geom_material_[geom];
          }
          const Eigen::Vector3d dir_lidar = Eigen::Map<const Eigen::Vector3f>(&dir_in_lidar_[3 * r]).cast<double>();
          if (range > m.max_range_m) {
            out = RayStatus::kNoHit;
            continue;
          }
          if (InBox(range * dir_lidar, scene.ego_box_min, scene.ego_box_max)) {
            out = RayStatus::kSelfHit;
            continue;
          }
          if (range < m.min_range_m) {
            out = RayStatus::kTooClose;
            continue;
          }
          const Material& mat = scene.materials[material];
          const double rho = std::clamp(static_cast<double>(mat.lidar_reflectivity), 0.0, 1.0);
          const double rho_eff = mat.retroreflective ? std::min(1.0, m.retro_gain * rho) : rho;
          const double cos_term = mat.retroreflective ? std::pow(cos_inc, 0.2) : cos_inc;
          if (rho_eff * cos_term < m.min_energy * range * range) {
            out = RayStatus::kLowEnergy;
            continue;
          }
          double measured = range;
          if (options.noise) {
            measured = std::max(0.0, range + sigma * normal_draw[i]);
            if (m.random_dropout > 0.0 && uniform_draw[i] < m.random_dropout) {
              out = RayStatus::kDropout;
              continue;
            }
          }
          const Eigen::Vector3d p_lidar = measured * dir_lidar;
          const Eigen::Vector3d p = options.motion_compensation ? Eigen::Vector3d(comp_rot * p_lidar + comp_t) : p_lidar;
          const double reflectance = std::clamp(rho_eff * cos_term * std::exp(-m.attenuation_per_m * range), 0.0, 1.0);
          sweep.points[r] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
                      static_cast<float>(reflectance)};
          out = RayStatus::kPoint;
        }
      }
    }
  };
  // Each column writes only its own ray slots: the output does not
  // depend on how TBB splits the range.
  tbb::parallel_for(tbb::blocked_range<int>(0, m.columns_per_revolution, 32), trace_columns);

  sweep.frame = frame;
  sweep.time_s = time_s;
  sweep.motion_compensated = options.motion_compensation;
  sweep.num_rays = num_rays;
  sweep.laser.resize(num_rays);
  sweep.column.resize(num_rays);
  sweep.time_offset_s.resize(num_rays);
  long w = 0;  // write index: compaction in place, in ray order
  for (int c = 0; c < m.columns_per_revolution; ++c) {
    for (long r = column_first_ray_[c]; r < column_first_ray_[c + 1]; ++r) {
      switch (status[r]) {
        case RayStatus::kPoint:
          sweep.points[w] = sweep.points[r];
          sweep.laser[w] = static_cast<uint16_t>(ray_laser_[r]);
          sweep.column[w] = static_cast<uint32_t>(c);
          sweep.time_offset_s[w] = static_cast<float>(column_time_offset_s_[c]);
          ++w;
          break;
        case RayStatus::kNoHit: ++sweep.num_no_hit; break;
        case RayStatus::kSelfHit: ++sweep.num_self_hits; break;
        case RayStatus::kTooClose: ++sweep.num_too_close; break;
        case RayStatus::kLowEnergy: ++sweep.num_low_energy; break;
        case RayStatus::kDropout: ++sweep.num_random_dropouts; break;
      }
    }
  }
  sweep.points.resize(w);
  sweep.laser.resize(w);
  sweep.column.resize(w);
  sweep.time_offset_s.resize(w);
}

}  // namespace calica
