#include "sim/shading.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace calica {

Eigen::Vector3f SkyRadiance(const Sky& sky, const Eigen::Vector3f& d) {
  const float a = std::sqrt(std::clamp(d.z(), 0.0f, 1.0f));
  return (1.0f - a) * sky.horizon + a * sky.zenith;
}

namespace {
constexpr int kLutSize = 65536;
struct SrgbTable {
  std::array<uint8_t, kLutSize> code;
  SrgbTable() {
    for (int i = 0; i < kLutSize; ++i) {
      const double v = static_cast<double>(i) / (kLutSize - 1);
      const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
      code[i] = static_cast<uint8_t>(std::clamp(std::lround(255.0 * s), 0L, 255L));
    }
  }
};
// Built at load time (before main): no initialisation guard on the hot path.
const SrgbTable kTable;
}  // namespace

uint8_t LinearToSrgb8(float linear) {
  // NaN compares false and lands on 0: no NaN reaches an image.
  const float v = linear > 0.0f ? (linear < 1.0f ? linear : 1.0f) : 0.0f;
  return kTable.code[static_cast<int>(v * (kLutSize - 1) + 0.5f)];
}

}  // namespace calica
