#include "validation/scene_probes.h"

#include <cstdint>

namespace calica {

namespace {

struct ProbeRow {
  SceneKind kind;
  const char* mesh;                // Mesh::name in the generated scene
  double FrameRecord::*field;      // share of valid pixels on the mesh, [0, 1]
};

constexpr ProbeRow kProbes[] = {
    {SceneKind::kTunnelWall, "painted_wall", &FrameRecord::wall_fraction},
};

// Share of the valid pixels whose centre ray first hits object `id`.
double ObjectFraction(const CameraFrame& frame, int id) {
  long on = 0, valid = 0;
  for (int y = 0; y < frame.valid.rows; ++y) {
    const uint8_t* v = frame.valid.ptr<uint8_t>(y);
    const int32_t* o = frame.object_id.ptr<int32_t>(y);
    for (int x = 0; x < frame.valid.cols; ++x) {
      if (!v[x]) continue;
      ++valid;
      on += o[x] == id ? 1 : 0;
    }
  }
  return valid ? double(on) / valid : 0.0;
}

}  // namespace

SceneProbes::SceneProbes(SceneKind kind, const Scene& scene) {
  for (const ProbeRow& row : kProbes) {
    if (row.kind != kind) continue;
    for (const Mesh& m : scene.meshes)
      if (m.name == row.mesh) {
        if (m.object_id >= 0) active_.push_back({m.object_id, row.field});
        break;
      }
  }
}

void SceneProbes::Measure(const CameraFrame& image, FrameRecord* record) const {
  for (const Active& a : active_) record->*a.field = ObjectFraction(image, a.object_id);
}

}  // namespace calica
