// Procedural scene generation: a SceneDescription (scenes/description.h)
// and a seed give a calica::Scene (scenes/scene.h) with meshes, materials,
// sun, sky and the ego trajectory. Same description and seed -> identical
// scene (every random choice comes from core/random.h streams keyed by the
// seed and a purpose; nothing depends on thread count or call order).
//
//   const SceneDescription d = LoadSceneDescription("city");
//   const Scene scene = GenerateScene(d, /*seed=*/7);
//   Calibration theta = d.rig.theta0;   // nominal rig of the scene
#pragma once

#include <cstdint>

#include "scenes/description.h"
#include "scenes/scene.h"

namespace calica {

Scene GenerateScene(const SceneDescription& description, uint64_t seed);

// How long the ego drives before it reaches the end of the road [s]
// (the trajectory stands still afterwards).
double EgoDriveDuration(const SceneDescription& description);

}  // namespace calica
