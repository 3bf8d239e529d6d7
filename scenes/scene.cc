#include "scenes/scene.h"

#include <algorithm>
#include <cmath>

#include "scenes/noise.h"

namespace calica {

namespace {

using noise::CellHash;
using noise::Fbm;
using noise::ValueNoise;

Eigen::Vector3f Brick(const Eigen::Vector3f& brick, const Eigen::Vector3f& mortar, uint64_t seed, float contrast,
                      float u, float v) {
  // Courses of height 1, bricks 2 long, offset every other row.
  const float row = std::floor(v);
  const float uu = u * 0.5f + (static_cast<int64_t>(row) % 2 == 0 ? 0.0f : 0.5f);
  const bool is_mortar = (v - row) < 0.12f || (uu - std::floor(uu)) < 0.06f;
  if (is_mortar) return mortar;
  const float n = ValueNoise(seed, std::floor(uu), row);
  return brick * (1.0f + contrast * (0.4f * n - 0.2f));
}

Eigen::Vector3f Concrete(const Eigen::Vector3f& base, const Eigen::Vector3f& seam_colour, uint64_t seed, float contrast,
                         float u, float v) {
  const float n = Fbm(seed, u * 2, v * 2, 3);
  const bool seam = std::fmod(std::abs(u), 3.0f) < 0.03f || std::fmod(std::abs(v), 3.0f) < 0.03f;
  return seam ? seam_colour : Eigen::Vector3f(base * (1.0f + contrast * (0.3f * n - 0.15f)));
}

// A building front in metres: floors of height `floor_h`, bays as wide as a
// floor is high. Colours: wall (m.albedo over m.wall_texture), glass
// (m.albedo2, varied per window), frames and doors (m.albedo3).
Eigen::Vector3f Facade(const Material& m, float u, float v) {
  const float floor_h = m.scale > 0 ? m.scale : 3.0f;
  const float fu = u / floor_h, fv = v / floor_h;
  const int64_t bay = static_cast<int64_t>(std::floor(fu)), level = static_cast<int64_t>(std::floor(fv));
  const float cu = fu - std::floor(fu), cv = fv - std::floor(fv);
  auto wall = [&]() -> Eigen::Vector3f {
    const float ws = m.wall_scale > 0 ? m.wall_scale : 0.08f;
    switch (m.wall_texture) {
      case TextureKind::kBrick: return Brick(m.albedo, m.albedo * 0.55f + Eigen::Vector3f::Constant(0.3f), m.seed, m.contrast, u / ws * 0.5f, v / ws);
      case TextureKind::kConcrete: return Concrete(m.albedo, m.albedo * 0.6f, m.seed, m.contrast, u / ws, v / ws);
      default: return Eigen::Vector3f(m.albedo * (0.9f + 0.2f * m.contrast * Fbm(m.seed, u * 0.7f, v * 0.7f, 3)));
    }
  };
  // A cornice band at every floor line.
  if (cv < 0.05f && level > 0) return m.albedo3 * 0.85f;
  const float glass_tint = CellHash(m.seed, bay, level, 1);
  const Eigen::Vector3f glass = m.albedo2 * (0.6f + 0.9f * glass_tint);
  if (level == 0) {
    // Ground floor: every third-ish bay a door, the others shop windows.
    const bool door = CellHash(m.seed, bay, 0, 2) < 0.3f;
    if (door) {
      if (cu > 0.3f && cu < 0.7f && cv < 0.72f) return (cu > 0.33f && cu < 0.67f && cv < 0.69f) ? m.albedo3 * 0.45f : m.albedo3;
      return wall();
    }
    if (cu > 0.08f && cu < 0.92f && cv > 0.12f && cv < 0.82f) {
      const bool frame = cu < 0.11f || cu > 0.89f || cv < 0.15f || cv > 0.79f || std::abs(cu - 0.5f) < 0.015f;
      return frame ? m.albedo3 : glass;
    }
    return wall();
  }
  // Upper floors: one window per bay with frame and a mullion.
  if (cu > 0.24f && cu < 0.76f && cv > 0.28f && cv < 0.82f) {
    const bool frame = cu < 0.27f || cu > 0.73f || cv < 0.31f || cv > 0.79f || std::abs(cu - 0.5f) < 0.012f;
    if (frame) return m.albedo3;
    // Some windows have a lighter blind in the upper half.
    if (CellHash(m.seed, bay, level, 3) < 0.25f && cv > 0.6f) return m.albedo3 * 0.7f;
    return glass;
  }
  // A sill under each window.
  if (cu > 0.22f && cu < 0.78f && cv > 0.24f && cv <= 0.28f) return m.albedo3 * 0.9f;
  return wall();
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
      return albedo * (1.0f + contrast * (0.6f * n - 0.3f));
    }
    case TextureKind::kVegetation: {
      const float n = Fbm(seed, u * 3, v * 3, 5);
      return albedo * (1.0f + contrast * (1.2f * n - 0.6f));
    }
    case TextureKind::kConcrete:
      return Concrete(albedo, albedo2, seed, contrast, u, v);
    case TextureKind::kBrick:
      return Brick(albedo, albedo2, seed, contrast, u, v);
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
    case TextureKind::kFacade:
      return Facade(*this, uv.x(), uv.y());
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
