#include "sim/shading.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace calica {

Eigen::Vector3f SkyRadiance(const Sky& sky, const Eigen::Vector3f& d) {
  const float a = std::sqrt(std::clamp(d.z(), 0.0f, 1.0f));
  return (1.0f - a) * sky.horizon + a * sky.zenith;
}

namespace internal {
namespace {

SrgbTables BuildSrgbTables() {
  constexpr int kSteps = 65536;
  std::vector<uint8_t> code(kSteps);
  for (int i = 0; i < kSteps; ++i) {
    const double v = static_cast<double>(i) / (kSteps - 1);
    const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
    code[i] = static_cast<uint8_t>(std::clamp(std::lround(255.0 * s), 0L, 255L));
  }
  SrgbTables t{};
  for (int b = 0; b < 4096; ++b) t.coarse[b] = code[16 * b];
  // code is non-decreasing in i: first_index[k] = first i with code >= k.
  int i = 0;
  for (int k = 0; k <= 256; ++k) {
    while (i < kSteps && code[i] < k) ++i;
    t.first_index[k] = static_cast<uint32_t>(i);
  }
  for (int j = 0; j < kSteps; ++j) {
    const int c = t.coarse[j >> 4];
    const int got = c + (j >= static_cast<int>(t.first_index[c + 1]) ? 1 : 0);
    CALICA_CHECK(got == code[j]);  // at most one code step per 16 indices
  }
  return t;
}

}  // namespace

// Built at load time (before main): no initialisation guard on the hot path.
const SrgbTables kSrgbTables = BuildSrgbTables();

}  // namespace internal

}  // namespace calica
