#include "scenes/generate.h"

#include "scenes/scene_kinds.h"

namespace calica {

Scene GenerateScene(const SceneDescription& d, uint64_t seed) {
  return scenes_internal::SceneKindRowOf(d.kind).generate(d, seed);
}

double EgoDriveDuration(const SceneDescription& d) {
  if (d.ego.speed_mps <= 0) return 0.0;
  return scenes_internal::SceneKindRowOf(d.kind).drive_length_m(d) / d.ego.speed_mps;
}

}  // namespace calica
