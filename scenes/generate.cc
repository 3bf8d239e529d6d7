#include "scenes/generate.h"

#include <algorithm>

#include "core/error.h"
#include "scenes/generators.h"

namespace calica {

Scene GenerateScene(const SceneDescription& d, uint64_t seed) {
  using namespace scenes_internal;
  switch (d.kind) {
    case SceneKind::kCity: return GenerateCity(d, seed);
    case SceneKind::kResidential: return GenerateResidential(d, seed);
    case SceneKind::kHighway: return GenerateHighway(d, seed);
    case SceneKind::kTunnelWall: return GenerateTunnelWall(d, seed);
    case SceneKind::kCheckerboard: return GenerateCheckerboard(d, seed);
  }
  CALICA_CHECK(false);
  return Scene();
}

double EgoDriveDuration(const SceneDescription& d) {
  if (d.ego.speed_mps <= 0) return 0.0;
  double length = d.road.length_m;
  if (d.kind == SceneKind::kTunnelWall)
    length = std::max(0.0, d.tunnel_wall.wall_distance_m - d.tunnel_wall.stop_distance_m - d.ego.start_x_m);
  return length / d.ego.speed_mps;
}

}  // namespace calica
