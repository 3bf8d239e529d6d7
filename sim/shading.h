// Camera shading and sensor model (all radiometric values linear RGB, in
// units where a white Lambertian surface facing the sun has radiance
// irradiance + ambient):
//   surface: L = albedo * (ambient + irradiance * max(0, n . s) * visible)
//   sky:     L = mix(horizon, zenith, clamp(d_z, 0, 1)^0.5) for a world direction d
//   sensor:  v = exposure * L + noise, noise ~ N(0, read^2 + shot^2 * exposure * L)
//            (approximately normal: per channel an Irwin-Hall sum of four
//            5-bit uniforms, the three channels from one 64-bit hash of the
//            pixel), then the sRGB transfer curve and 8-bit rounding.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "scenes/scene.h"

namespace calica {

Eigen::Vector3f SkyRadiance(const Sky& sky, const Eigen::Vector3f& direction_in_world);

// `n_dot_sun` = dot(unit normal facing the viewer, direction to the sun).
inline Eigen::Vector3f SurfaceRadiance(const Eigen::Vector3f& albedo, const Sun& sun, float n_dot_sun, bool sun_visible) {
  const float direct = (sun_visible && n_dot_sun > 0.0f) ? n_dot_sun : 0.0f;
  return albedo.cwiseProduct(sun.ambient + direct * sun.irradiance);
}

// Three zero-mean, unit-variance, approximately normal draws (one per colour
// channel) from one 64-bit hash: draw c sums the four 5-bit fields of bits
// [20c, 20c + 20) (Irwin-Hall of four discrete uniforms on 32 levels,
// |value| <= 3.36). One hash per pixel instead of one per channel: the
// levels are 0.054 sigma apart, far below one 8-bit code at the noise
// levels of CameraRenderOptions.
inline void ApproxNormal3FromBits(uint64_t bits, float out[3]) {
  // K = sum of four integers uniform on [0, 31]: mean 62, variance
  // 4 * (32^2 - 1) / 12 = 1023 / 3; scale = sqrt(3 / 1023).
  constexpr float kScale = 0.054153036f;
  for (int c = 0; c < 3; ++c) {
    const uint32_t f = static_cast<uint32_t>(bits >> (20 * c));
    const int k = static_cast<int>((f & 31u) + ((f >> 5) & 31u) + ((f >> 10) & 31u) + ((f >> 15) & 31u));
    out[c] = static_cast<float>(k - 62) * kScale;
  }
}

namespace internal {
// LinearToSrgb8's tables (built once at load time in shading.cc). The code
// of grid index i (of 65536 steps over [0, 1]) is coarse[i / 16], plus one
// if i >= first_index[coarse[i / 16] + 1]: the sRGB curve rises by at most
// 255 * 12.92 / 65535 * 16 = 0.8 codes over 16 indices, so a block holds at
// most one step (checked when the tables are built). 4.5 kB that stay in L1,
// where the former 64 kB per-index table did not.
struct SrgbTables {
  uint8_t coarse[4096];
  uint32_t first_index[257];  // first index whose code is >= k; [256] = 65536
};
extern const SrgbTables kSrgbTables;
}  // namespace internal

// The 8-bit sRGB code of grid step `step` in [0, 65535] (LinearToSrgb8).
inline uint8_t SrgbCodeOfStep(int step) {
  const int c = internal::kSrgbTables.coarse[step >> 4];
  return static_cast<uint8_t>(c + (step >= static_cast<int>(internal::kSrgbTables.first_index[c + 1]) ? 1 : 0));
}

// Linear value (clamped to [0, 1]) -> 8-bit sRGB code: rounded
// 255 * sRGB(v) at the nearest of 65536 grid steps. NaN maps to 0.
inline uint8_t LinearToSrgb8(float linear) {
  float v = linear > 0.0f ? linear : 0.0f;  // NaN compares false: 0
  v = v < 1.0f ? v : 1.0f;
  return SrgbCodeOfStep(static_cast<int>(v * 65535.0f + 0.5f));
}

}  // namespace calica
