// Scene probes: per-frame measurements a scene kind asks of the runner
// beyond the sensors (what scoring needs to judge that scene), looked up by
// scene kind so the runner's loop has no scene names in it. One row per
// probe in scene_probes.cc: the scene kind, the mesh it watches, and the
// FrameRecord field it fills. Today: tunnel-wall's painted wall, the share
// of the valid image pixels whose centre ray first hits it
// (FrameRecord::wall_fraction, robustness.*_in_view in gate_metrics.cc).
#pragma once

#include <vector>

#include "scenes/description.h"
#include "scenes/scene.h"
#include "sim/camera_renderer.h"
#include "validation/frame_record.h"

namespace calica {

class SceneProbes {
 public:
  // The probes of `kind` whose mesh `scene` has.
  SceneProbes(SceneKind kind, const Scene& scene);
  // The renderer must fill CameraFrame::object_id (CameraRenderOptions::object_ids).
  bool needs_object_ids() const { return !active_.empty(); }
  // Fills the record's probe fields from the frame's image.
  void Measure(const CameraFrame& image, FrameRecord* record) const;

 private:
  struct Active {
    int object_id;
    double FrameRecord::*field;
  };
  std::vector<Active> active_;
};

}  // namespace calica
