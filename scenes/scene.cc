#include "scenes/scene.h"

#include <algorithm>
#include <cmath>

#include "core/random.h"

namespace calica {

namespace {

// Smooth value noise in [0, 1] on a unit lattice, hashed from (seed, cell).
float ValueNoise(uint64_t seed, float x, float y) {
  const float fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  auto lattice = [seed](int64_t i, int64_t j) {
    return static_cast<float>(SplitMix64(HashKey(seed, static_cast<uint64_t>(i), static_cast<uint64_t>(j), 0)) >> 40) *
           (1.0f / 16777216.0f);
  };
  const float tx = x - fx, ty = y - fy;
  const float sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const float a = lattice(ix, iy), b = lattice(ix + 1, iy), c = lattice(ix, iy + 1), d = lattice(ix + 1, iy + 1);
  return (a * (1 - sx) + b * sx) * (1 - sy) + (c * (1 - sx) + d * sx) * sy;
}

float Fbm(uint64_t seed, float x, float y, int octaves) {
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

}  // namespace

Eigen::Vector3f Material::Albedo(const Eigen::Vector2f& uv) const {
  const float s = scale > 0 ? scale : 1.0f;
  const float u = uv.x() / s, v = uv.y() / s;
  switch (texture) {
    case TextureKind::kFlat:
    case TextureKind::kCarPaint:
    case TextureKind::kLanePaint:
      return albedo;
    case TextureKind::kAsphalt: {
      const float n = Fbm(seed, u * 4, v * 4, 4);
      return albedo * (0.7f + 0.6f * n);
    }
    case TextureKind::kVegetation: {
      const float n = Fbm(seed, u * 3, v * 3, 5);
      return albedo * (0.4f + 1.2f * n);
    }
    case TextureKind::kConcrete: {
      const float n = Fbm(seed, u * 2, v * 2, 3);
      const bool seam = std::fmod(std::abs(u), 3.0f) < 0.03f || std::fmod(std::abs(v), 3.0f) < 0.03f;
      return seam ? albedo2 : Eigen::Vector3f(albedo * (0.85f + 0.3f * n));
    }
    case TextureKind::kBrick: {
      // Courses of height 1 (in units of scale), bricks 2 long, offset every other row.
      const float row = std::floor(v);
      const float uu = u * 0.5f + (static_cast<int64_t>(row) % 2 == 0 ? 0.0f : 0.5f);
      const bool mortar = (v - row) < 0.12f || (uu - std::floor(uu)) < 0.06f;
      if (mortar) return albedo2;
      const float n = ValueNoise(seed, std::floor(uu), row);
      return albedo * (0.8f + 0.4f * n);
    }
    case TextureKind::kWindows: {
      // Window cells 1x1 (scale), glass in the middle 60% x 55%.
      const float cu = u - std::floor(u), cv = v - std::floor(v);
      const bool glass = cu > 0.2f && cu < 0.8f && cv > 0.25f && cv < 0.8f;
      return glass ? albedo2 : albedo;
    }
    case TextureKind::kCheckerboard: {
      const int64_t a = static_cast<int64_t>(std::floor(u)), b = static_cast<int64_t>(std::floor(v));
      return ((a + b) & 1) ? albedo2 : albedo;
    }
    case TextureKind::kImage: {
      if (!image || image->width <= 0 || image->height <= 0) return albedo;
      const float x = std::clamp(uv.x(), 0.0f, 1.0f) * (image->width - 1);
      const float y = std::clamp(1.0f - uv.y(), 0.0f, 1.0f) * (image->height - 1);  // v up
      const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
      const int x1 = std::min(x0 + 1, image->width - 1), y1 = std::min(y0 + 1, image->height - 1);
      const float tx = x - x0, ty = y - y0;
      Eigen::Vector3f out;
      for (int c = 0; c < 3; ++c) {
        auto px = [&](int xx, int yy) { return image->rgb[(static_cast<size_t>(yy) * image->width + xx) * 3 + c]; };
        out[c] = (px(x0, y0) * (1 - tx) + px(x1, y0) * tx) * (1 - ty) + (px(x0, y1) * (1 - tx) + px(x1, y1) * tx) * ty;
      }
      return out;
    }
  }
  return albedo;
}

Rigid3d Trajectory::At(double t) const {
  if (times_s.empty()) return Rigid3d();
  if (t <= times_s.front()) return world_from_lidar.front();
  if (t >= times_s.back()) return world_from_lidar.back();
  const auto it = std::upper_bound(times_s.begin(), times_s.end(), t);
  const size_t i = static_cast<size_t>(it - times_s.begin()) - 1;
  const double a = (t - times_s[i]) / (times_s[i + 1] - times_s[i]);
  const Rigid3d& p = world_from_lidar[i];
  const Rigid3d& q = world_from_lidar[i + 1];
  return Rigid3d(p.rotation.slerp(a, q.rotation), (1 - a) * p.translation + a * q.translation);
}

}  // namespace calica
