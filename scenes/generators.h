// Internal to scenes/: one generator per scene kind (scenes/<kind>.cc), each
// the `generate` column of its row in the scene-kind table (scenes/scene_kinds.h).
#pragma once

#include <cstdint>

#include "scenes/description.h"
#include "scenes/scene.h"

namespace calica::scenes_internal {

Scene GenerateCity(const SceneDescription& d, uint64_t seed);
Scene GenerateResidential(const SceneDescription& d, uint64_t seed);
Scene GenerateHighway(const SceneDescription& d, uint64_t seed);
Scene GenerateTunnelWall(const SceneDescription& d, uint64_t seed);
Scene GenerateCheckerboard(const SceneDescription& d, uint64_t seed);

// The x range that geometry must cover: from behind the start (the Lidar
// sees 360 degrees) to well past the end of the drive (the camera looks ahead).
inline double SceneBeginX(const SceneDescription& d) { return d.ego.start_x_m - 80.0; }
inline double SceneEndX(const SceneDescription& d) { return d.ego.start_x_m + d.road.length_m + 150.0; }

}  // namespace calica::scenes_internal
