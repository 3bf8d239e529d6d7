#include "scenes/tunnel_painting.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace calica::scenes_internal {

namespace {

double Lit(const Eigen::Vector3d& normal, const TunnelPaintingGeometry& g) {
  return g.sun * std::max(0.0, normal.dot(g.direction_to_sun)) + g.ambient;
}

// Road albedo at a ground point (same layout as AddStreet of street_kit.cc).
Eigen::Vector3f RoadAlbedo(const TunnelPaintingGeometry& g, double x, double y) {
  const Eigen::Vector3f asphalt(0.16f, 0.16f, 0.17f), paint(0.85f, 0.85f, 0.82f), grass(0.22f, 0.38f, 0.12f);
  const double half = g.lanes_per_direction * g.lane_width;
  if (std::abs(y) > g.road_half_width) return grass;
  if (std::abs(std::abs(y) - (half - 0.25)) < 0.075) return paint;  // edge lines
  const double period = g.dash_length + g.dash_gap;
  const bool dash_on = std::fmod(x + 1e4 * period, period) < g.dash_length;
  if (g.lanes_per_direction == 1 && std::abs(y) < 0.06 && dash_on) return paint;
  for (int k = 1; k < g.lanes_per_direction; ++k)
    if (std::abs(std::abs(y) - k * g.lane_width) < 0.06 && dash_on) return paint;
  // Faint large-scale variation so the painted road is not a flat colour.
  const double n = 0.5 + 0.25 * std::sin(0.9 * x) * std::sin(1.3 * y + 0.7 * x);
  return asphalt * float(0.85 + 0.3 * n);
}

Eigen::Vector3f SkyColour(const TunnelPaintingGeometry& g, const Eigen::Vector3d& dir) {
  const float t = float(std::clamp(dir.z(), 0.0, 1.0));
  return g.sky_horizon * (1 - t) + g.sky_zenith * t;
}

}  // namespace

std::shared_ptr<ImageTexture> PaintTunnel(const TunnelWallParams& p, const TunnelPaintingGeometry& g) {
  auto image = std::make_shared<ImageTexture>();
  image->width = std::max(2, static_cast<int>(std::lround(p.wall_width_m * p.texture_px_per_m)));
  image->height = std::max(2, static_cast<int>(std::lround(p.wall_height_m * p.texture_px_per_m)));
  image->rgb.assign(static_cast<size_t>(image->width) * image->height * 3, 0.0f);
  const double portal_x = g.wall_x + p.portal_setback_m;
  const double tunnel_end = portal_x + p.tunnel_length_m;
  const double tw = p.tunnel_width_m / 2, th = p.tunnel_height_m;
  const double spring = th - tw * 0.5;  // arch springs here; elliptical crown up to th
  const double hill_top = th + 14.0;
  const double wall_light = Lit(Eigen::Vector3d(-1, 0, 0), g);
  const Eigen::Vector3f portal_concrete(0.55f, 0.54f, 0.5f), rock(0.33f, 0.3f, 0.24f), tile(0.62f, 0.6f, 0.52f);
  const Eigen::Vector3f ceiling(0.2f, 0.2f, 0.21f), lamp(1.0f, 0.92f, 0.7f), exit_glow(0.95f, 0.95f, 0.9f);

  Material rock_material;  // rough stone: the scene's own concrete noise
  rock_material.texture = TextureKind::kConcrete;
  rock_material.albedo = rock;
  rock_material.albedo2 = rock * 0.6f;
  rock_material.scale = 0.7f;
  rock_material.contrast = 1.6f;
  rock_material.seed = 0x70636b;

  auto inside_opening = [&](double y, double z) {
    if (z < 0 || std::abs(y) > tw) return false;
    if (z <= spring) return true;
    const double ey = y / tw, ez = (z - spring) / (th - spring);
    return ey * ey + ez * ez <= 1.0;
  };

  // Colour (already relit for the wall) seen along the ray from the eye.
  auto shade = [&](const Eigen::Vector3d& dir) -> Eigen::Vector3f {
    const Eigen::Vector3d& e = g.eye;
    const double s_ground = dir.z() < 0 ? -e.z() / dir.z() : std::numeric_limits<double>::infinity();
    const double s_portal = dir.x() > 0 ? (portal_x - e.x()) / dir.x() : std::numeric_limits<double>::infinity();
    const double ground_light = Lit(Eigen::Vector3d::UnitZ(), g) / wall_light;
    if (s_ground < s_portal) {
      const Eigen::Vector3d h = e + s_ground * dir;
      return RoadAlbedo(g, h.x(), h.y()) * float(ground_light);
    }
    const Eigen::Vector3d h = e + s_portal * dir;
    if (!inside_opening(h.y(), h.z())) {
      if (h.z() > hill_top - 3.0 * std::cos(h.y() * 0.15)) return SkyColour(g, dir) * float(1.0 / wall_light);
      // Portal frame of concrete 1.2 m around the opening, rock beyond.
      const bool frame = inside_opening(h.y() * tw / (tw + 1.2), (h.z() * th / (th + 1.2)));
      const Eigen::Vector2f uv(float(h.y()), float(h.z()));
      return (frame ? portal_concrete : rock_material.Albedo(uv)) * float(Lit(Eigen::Vector3d(-1, 0, 0), g) / wall_light);
    }
    // Inside the tunnel: nearest of floor, side walls, ceiling (flat at th
    // beyond the arch springing, approximated by planes), or the exit.
    double s = (tunnel_end - e.x()) / dir.x();
    int surface = 0;  // 0 exit, 1 floor, 2 wall, 3 ceiling
    if (dir.z() < 0) {
      const double sf = -e.z() / dir.z();
      if (sf < s) s = sf, surface = 1;
    }
    if (dir.y() != 0) {
      const double sw = ((dir.y() > 0 ? tw : -tw) - e.y()) / dir.y();
      if (sw > 0 && sw < s) s = sw, surface = 2;
    }
    if (dir.z() > 0) {
      const double sc = (spring + 0.6 * (th - spring) - e.z()) / dir.z();
      if (sc < s) s = sc, surface = 3;
    }
    const Eigen::Vector3d h2 = e + s * dir;
    const double depth = h2.x() - portal_x;
    // Interior light: dim ambient falling off into the tunnel, plus lamps.
    const float dim = float((0.18 + 0.22 * std::exp(-depth / 40.0)) / wall_light);
    switch (surface) {
      case 0: return exit_glow * float(1.0 / wall_light);
      case 1: return RoadAlbedo(g, h2.x(), h2.y()) * dim;
      case 2: {
        const double seam = std::fmod(depth + 1e5, 5.0);
        if (seam < 0.08) return tile * 0.35f * dim;                        // vertical tile joints
        if (std::abs(h2.z() - 1.2) < 0.1) return Eigen::Vector3f(0.1f, 0.1f, 0.1f) * dim;  // dark dado band
        const double lamp_phase = std::fmod(depth + 1e5, 8.0);
        if (std::abs(h2.z() - (spring - 0.4)) < 0.15 && lamp_phase < 1.2) return lamp * float(1.0 / wall_light);
        return tile * dim;
      }
      default: return ceiling * dim;
    }
  };

  for (int row = 0; row < image->height; ++row) {
    const double z = p.wall_height_m * (1.0 - (row + 0.5) / image->height);
    for (int col = 0; col < image->width; ++col) {
      const double y = p.wall_width_m / 2 - p.wall_width_m * (col + 0.5) / image->width;
      const Eigen::Vector3d dir = (Eigen::Vector3d(g.wall_x, y, z) - g.eye).normalized();
      const Eigen::Vector3f c = shade(dir).cwiseMax(0.0f).cwiseMin(1.0f);
      float* out = &image->rgb[(static_cast<size_t>(row) * image->width + col) * 3];
      out[0] = c.x(), out[1] = c.y(), out[2] = c.z();
    }
  }
  return image;
}

}  // namespace calica::scenes_internal
