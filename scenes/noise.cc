#include "scenes/noise.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <smmintrin.h>
#endif

#include <cmath>

#include "core/random.h"

namespace calica::noise {

namespace {

// A lattice point's hash: one multiply-xorshift finaliser (Wang/"lowbias32"
// constants) over the two coordinates folded into a per-texture key (one
// round: deterministic and well enough mixed for visual texture; HashKey's
// five 64-bit rounds per lattice point dominated the texture cost).
inline uint32_t LatticeHash(uint32_t key, int64_t i, int64_t j) {
  uint32_t h = key ^ (static_cast<uint32_t>(i) * 0x9E3779B1u) ^ (static_cast<uint32_t>(j) * 0x85EBCA77u);
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}

// The per-texture key of LatticeHash: one full SplitMix64 of (seed, purpose).
inline uint32_t LatticeKey(uint64_t seed, uint64_t purpose) {
  return static_cast<uint32_t>(SplitMix64(seed ^ (purpose * 0x9E3779B97F4A7C15ull)) >> 32);
}

inline float LatticeValue(uint32_t key, int64_t i, int64_t j) {
  return static_cast<float>(LatticeHash(key, i, j) >> 8) * (1.0f / 16777216.0f);  // [0, 1), 24 bits
}

#if defined(__x86_64__) && defined(__GNUC__)
#define CALICA_NOISE_LANES 1
// The four-lane path needs SSE4.1's pmulld (a 32-bit lane product; from
// SSE2's pmuludq it took ~7 instructions and was no faster than scalar
// code). The build targets baseline x86-64, so this code is compiled for
// SSE4.1 alone and chosen at run time (HasLanes).
#define CALICA_SSE41 __attribute__((target("sse4.1")))

CALICA_SSE41 inline __m128 LatticeValue4(__m128i key, __m128i i_c1, __m128i j_c2) {
  __m128i h = _mm_xor_si128(key, _mm_xor_si128(i_c1, j_c2));
  h = _mm_xor_si128(h, _mm_srli_epi32(h, 16));
  h = _mm_mullo_epi32(h, _mm_set1_epi32(0x7FEB352D));
  h = _mm_xor_si128(h, _mm_srli_epi32(h, 15));
  h = _mm_mullo_epi32(h, _mm_set1_epi32(static_cast<int>(0x846CA68Bu)));
  h = _mm_xor_si128(h, _mm_srli_epi32(h, 16));
  // h >> 8 < 2^24 is exact as a signed int32 and as a float.
  return _mm_mul_ps(_mm_cvtepi32_ps(_mm_srli_epi32(h, 8)), _mm_set1_ps(1.0f / 16777216.0f));
}

// ValueNoise of four (key, x, y) at once; |x|, |y| < 2^23 (the caller
// checks), where truncation and SSE4.1's roundps both are exact.
CALICA_SSE41 inline __m128 ValueNoise4(__m128i key, __m128 x, __m128 y) {
  const __m128 fx = _mm_floor_ps(x), fy = _mm_floor_ps(y);
  // The hash uses the low 32 bits of the cell index: int32 = int64 here.
  const __m128i ix = _mm_cvttps_epi32(fx), iy = _mm_cvttps_epi32(fy);
  const __m128i c1 = _mm_set1_epi32(static_cast<int>(0x9E3779B1u)), c2 = _mm_set1_epi32(static_cast<int>(0x85EBCA77u));
  // (i + 1) * c = i * c + c modulo 2^32.
  const __m128i i0 = _mm_mullo_epi32(ix, c1), i1 = _mm_add_epi32(i0, c1);
  const __m128i j0 = _mm_mullo_epi32(iy, c2), j1 = _mm_add_epi32(j0, c2);
  const __m128 tx = _mm_sub_ps(x, fx), ty = _mm_sub_ps(y, fy);
  const __m128 two = _mm_set1_ps(2.0f), three = _mm_set1_ps(3.0f), unit = _mm_set1_ps(1.0f);
  const __m128 sx = _mm_mul_ps(_mm_mul_ps(tx, tx), _mm_sub_ps(three, _mm_mul_ps(two, tx)));
  const __m128 sy = _mm_mul_ps(_mm_mul_ps(ty, ty), _mm_sub_ps(three, _mm_mul_ps(two, ty)));
  const __m128 a = LatticeValue4(key, i0, j0), b = LatticeValue4(key, i1, j0);
  const __m128 c = LatticeValue4(key, i0, j1), d = LatticeValue4(key, i1, j1);
  const __m128 rx = _mm_sub_ps(unit, sx), ry = _mm_sub_ps(unit, sy);
  const __m128 lo = _mm_add_ps(_mm_mul_ps(a, rx), _mm_mul_ps(b, sx));
  const __m128 hi = _mm_add_ps(_mm_mul_ps(c, rx), _mm_mul_ps(d, sx));
  return _mm_add_ps(_mm_mul_ps(lo, ry), _mm_mul_ps(hi, sy));
}

bool HasLanes() {
  // __builtin_cpu_init: the CPU model may not be set up yet if the first
  // texture lookup runs in a static initialiser.
  static const bool has = (__builtin_cpu_init(), __builtin_cpu_supports("sse4.1"));
  return has;
}

// The octaves' lattice keys, LatticeKey(seed + o, 0), for the last seed
// this thread asked for: a material's pixels come in runs, and the keys
// (one 64-bit SplitMix64 each) were a third of the four-lane path.
struct OctaveKeys {
  uint64_t seed = 0;
  bool filled = false;
  alignas(16) uint32_t keys[8];
};

const uint32_t* KeysFor(uint64_t seed) {
  thread_local OctaveKeys cache;
  if (!cache.filled || cache.seed != seed) {
    for (int o = 0; o < 8; ++o) cache.keys[o] = LatticeKey(seed + o, 0);
    cache.seed = seed;
    cache.filled = true;
  }
  return cache.keys;
}
#endif

}  // namespace

float ValueNoise(uint64_t seed, float x, float y) {
  const float fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  const uint32_t key = LatticeKey(seed, 0);
  const float tx = x - fx, ty = y - fy;
  const float sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const float a = LatticeValue(key, ix, iy), b = LatticeValue(key, ix + 1, iy);
  const float c = LatticeValue(key, ix, iy + 1), d = LatticeValue(key, ix + 1, iy + 1);
  return (a * (1 - sx) + b * sx) * (1 - sy) + (c * (1 - sx) + d * sx) * sy;
}

float FbmScalar(uint64_t seed, float x, float y, int octaves) {
  float sum = 0, amp = 0.5f, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * ValueNoise(seed + o, x, y);
    norm += amp;
    x *= 2.03f;
    y *= 2.03f;
    amp *= 0.5f;
  }
  return sum / norm;
}

#if defined(CALICA_NOISE_LANES)
namespace {

// Fbm in lanes: octaves o0 .. o0 + 3 side by side. The coordinates are built
// in registers (scalar stores read back as one vector stall store
// forwarding) by the same sequence of float products as FbmScalar.
CALICA_SSE41 float FbmLanes(uint64_t seed, float x, float y, int octaves) {
  const uint32_t* keys = KeysFor(seed);
  const __m128 limit = _mm_set1_ps(8388608.0f);  // 2^23
  const __m128 sign = _mm_set1_ps(-0.0f);
  float sum = 0, amp = 0.5f, norm = 0;
  for (int o0 = 0; o0 < octaves; o0 += 4) {
    // Lanes past the last octave compute a value that is not used.
    const float x1 = x * 2.03f, x2 = x1 * 2.03f, x3 = x2 * 2.03f;
    const float y1 = y * 2.03f, y2 = y1 * 2.03f, y3 = y2 * 2.03f;
    const __m128 xs = _mm_set_ps(x3, x2, x1, x), ys = _mm_set_ps(y3, y2, y1, y);
    const __m128 in_range = _mm_and_ps(_mm_cmplt_ps(_mm_andnot_ps(sign, xs), limit),
                                       _mm_cmplt_ps(_mm_andnot_ps(sign, ys), limit));
    alignas(16) float n[4];
    if (_mm_movemask_ps(in_range) == 0xF) {
      _mm_store_ps(n, ValueNoise4(_mm_load_si128(reinterpret_cast<const __m128i*>(keys + o0)), xs, ys));
    } else {
      const float xl[4] = {x, x1, x2, x3}, yl[4] = {y, y1, y2, y3};
      for (int l = 0; l < 4; ++l) n[l] = ValueNoise(seed + o0 + l, xl[l], yl[l]);
    }
    for (int l = 0; l < 4 && o0 + l < octaves; ++l) {
      sum += amp * n[l];
      norm += amp;
      amp *= 0.5f;
    }
    x = x3 * 2.03f;
    y = y3 * 2.03f;
  }
  return sum / norm;
}

}  // namespace
#endif

float Fbm(uint64_t seed, float x, float y, int octaves) {
#if defined(CALICA_NOISE_LANES)
  if (octaves <= 8 && HasLanes()) return FbmLanes(seed, x, y, octaves);
#endif
  return FbmScalar(seed, x, y, octaves);
}

bool FbmUsesLanes() {
#if defined(CALICA_NOISE_LANES)
  return HasLanes();
#else
  return false;
#endif
}

float CellHash(uint64_t seed, int64_t i, int64_t j, uint64_t purpose) {
  return LatticeValue(LatticeKey(seed, purpose), i, j);
}

}  // namespace calica::noise
