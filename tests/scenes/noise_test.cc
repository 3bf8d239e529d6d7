// The four-lane fBm against its one-octave-at-a-time reference: same bits
// (the textures of every rendered frame depend on it), over coordinates that
// cross lattice lines, are negative, are integers, or are too large for the
// lanes (the scalar fallback).
#include "scenes/noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "core/random.h"

namespace calica::noise {
namespace {

uint32_t Bits(float v) {
  uint32_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

TEST(Noise, FourLaneFbmEqualsTheScalarReferenceBitForBit) {
  if (!FbmUsesLanes()) GTEST_SKIP() << "this CPU has no SSE4.1: Fbm is the scalar reference itself";
  RandomStream rng(HashKey(1, 2, 3, HashPurpose("noise_test")));
  std::vector<std::pair<float, float>> points;
  for (int k = 0; k < 20000; ++k) {
    const double scale = std::pow(10.0, rng.Uniform(-2.0, 4.0));  // 0.01 .. 10 km, both signs
    points.emplace_back(static_cast<float>(rng.Uniform(-1.0, 1.0) * scale),
                        static_cast<float>(rng.Uniform(-1.0, 1.0) * scale));
  }
  // Lattice lines, negative integers and values whose higher octaves leave
  // the lanes' 2^23 range (the scalar fallback).
  for (float v : {0.0f, -0.0f, 1.0f, -1.0f, -2.5f, 123456.0f, -3.0e6f, 7.9e6f, 2.0e7f, -5.0e8f})
    for (float w : {0.0f, -1.0f, 0.5f, 4.0e6f}) points.emplace_back(v, w);
  int compared = 0;
  for (int octaves = 1; octaves <= 6; ++octaves) {
    for (const auto& [x, y] : points) {
      const uint64_t seed = 1000 + octaves;
      const float lanes = Fbm(seed, x, y, octaves), scalar = FbmScalar(seed, x, y, octaves);
      ASSERT_EQ(Bits(lanes), Bits(scalar)) << "octaves " << octaves << " at (" << x << ", " << y << "): " << lanes
                                           << " vs " << scalar;
      ASSERT_GE(scalar, 0.0f);
      ASSERT_LE(scalar, 1.0f);
      ++compared;
    }
  }
  EXPECT_EQ(compared, 6 * static_cast<int>(points.size()));
}

TEST(Noise, ValueNoiseIsContinuousAcrossLatticeLines) {
  // Smoothstep interpolation: the value at a lattice line is the corner
  // value from both sides (to float rounding).
  for (float x : {-3.0f, 0.0f, 5.0f}) {
    const float below = ValueNoise(7, std::nextafter(x, -1e9f), 0.3f), at = ValueNoise(7, x, 0.3f);
    EXPECT_NEAR(below, at, 1e-5f) << x;
  }
}

}  // namespace
}  // namespace calica::noise
