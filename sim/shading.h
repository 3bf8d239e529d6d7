// Camera shading and sensor model (all radiometric values linear RGB, in
// units where a white Lambertian surface facing the sun has radiance
// irradiance + ambient):
//   surface: L = albedo * (ambient + irradiance * max(0, n . s) * visible)
//   sky:     L = mix(horizon, zenith, clamp(d_z, 0, 1)^0.5) for a world direction d
//   sensor:  v = exposure * L + noise, noise ~ N(0, read^2 + shot^2 * exposure * L)
//            (approximately normal: Irwin-Hall sum of four uniforms from a
//            hashed stream), then the sRGB transfer curve and 8-bit rounding.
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

// A zero-mean, unit-variance, approximately normal draw from 64 hashed bits
// (sum of four 16-bit uniforms; |value| <= 2 sqrt(3)).
inline float ApproxNormalFromBits(uint64_t bits) {
  float sum = 0.0f;
  for (int i = 0; i < 4; ++i) sum += static_cast<float>((bits >> (16 * i)) & 0xFFFFu) * (1.0f / 65536.0f);
  return (sum - 2.0f + 2.0f / 65536.0f) * 1.7320508f;
}

// Linear value (clamped to [0, 1]) -> 8-bit sRGB code, by a 65536-entry table.
uint8_t LinearToSrgb8(float linear);

}  // namespace calica
