// Reproducible randomness: every stream is derived from a hash of
// (seed, frame, index, purpose), so outputs do not depend on thread count or
// evaluation order. Hand-written (SplitMix64) rather than <random> because the
// standard distributions are implementation-defined and we promise
// byte-identical outputs across standard libraries.
#pragma once

#include <cmath>
#include <cstdint>
#include <string_view>

namespace calica {

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// FNV-1a of a purpose string, so streams can be named ("lidar_noise").
constexpr uint64_t HashPurpose(std::string_view purpose) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (char c : purpose) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001b3ull;
  return h;
}

inline uint64_t HashKey(uint64_t seed, uint64_t frame, uint64_t index, uint64_t purpose) {
  uint64_t h = SplitMix64(seed);
  h = SplitMix64(h ^ frame);
  h = SplitMix64(h ^ index);
  return SplitMix64(h ^ purpose);
}

// A small counter-based stream: each draw hashes (key, counter).
class RandomStream {
 public:
  explicit RandomStream(uint64_t key) : key_(key) {}
  RandomStream(uint64_t seed, uint64_t frame, uint64_t index, std::string_view purpose)
      : key_(HashKey(seed, frame, index, HashPurpose(purpose))) {}

  uint64_t NextU64() { return SplitMix64(key_ ^ SplitMix64(counter_++)); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal by Box-Muller (one value per call; simple beats fast here).
  double Normal() {
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  uint64_t key_;
  uint64_t counter_ = 0;
};

}  // namespace calica
