// Internal to scenes/: the painted tunnel of the `tunnel-wall` scene.
//
// A trompe-l'oeil: for every texel P of the flat wall x = wall_x, the ray
// from the design eye E through P is continued past the wall into a virtual
// world (analytic ray casting, no sim/): the road carries on for
// portal_setback_m, meets a portal face with a tunnel opening in a hillside,
// and the tunnel (floor, walls with tile seams and a row of lamps, ceiling)
// recedes to its exit. Seen from E the wall therefore shows a road and a
// tunnel continuing in perspective; every line parallel to x in the virtual
// world converges to the vanishing point of +x. The stored albedo is the
// virtual surface's albedo scaled by (its lighting / the wall's lighting), so
// after the renderer lights the wall, the picture has the virtual scene's
// brightness.
#pragma once

#include <memory>

#include "scenes/description.h"
#include "scenes/scene.h"

namespace calica::scenes_internal {

struct TunnelPaintingGeometry {
  Eigen::Vector3d eye;     // design eye in the world [m]
  double wall_x = 0;       // wall plane
  double road_half_width = 0;
  double lane_width = 3.5;
  int lanes_per_direction = 1;
  double dash_length = 3, dash_gap = 6;
  Eigen::Vector3d direction_to_sun = Eigen::Vector3d::UnitZ();
  double sun = 1.0, ambient = 0.28;
  Eigen::Vector3f sky_horizon, sky_zenith;
};

// The texture for the wall face spanning y in [-W/2, W/2] (u = 0 at +W/2, the
// left seen from the road) and z in [0, H] (v = 0 at the ground).
std::shared_ptr<ImageTexture> PaintTunnel(const TunnelWallParams& params, const TunnelPaintingGeometry& geometry);

}  // namespace calica::scenes_internal
