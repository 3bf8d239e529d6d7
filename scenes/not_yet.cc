#include "core/error.h"
#include "scenes/generators.h"
namespace calica::scenes_internal {
Scene GenerateResidential(const SceneDescription&, uint64_t) { throw ConfigError("residential: not yet"); }
Scene GenerateHighway(const SceneDescription&, uint64_t) { throw ConfigError("highway: not yet"); }
Scene GenerateTunnelWall(const SceneDescription&, uint64_t) { throw ConfigError("tunnel-wall: not yet"); }
Scene GenerateCheckerboard(const SceneDescription&, uint64_t) { throw ConfigError("checkerboard: not yet"); }
}
