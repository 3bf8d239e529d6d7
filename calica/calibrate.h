// `calica calibrate`: single-pass CaLiCaNet over the frames of a calica
// sequence or KITTI folder; writes RESULT.json (DESIGN.md "RESULT.json of
// calica calibrate") atomically.
#pragma once

#include <cstdint>
#include <string>

namespace calica {

struct CalibrateOptions {
  std::string model_path;
  std::string data_path;
  std::string data_label;     // RESULT.json "data" (empty: data_path), e.g. the bag a folder came from
  std::string frames;         // "A:B" (half-open), empty = all
  std::string believed_path;  // theta JSON; empty = the folder's nominal theta
  std::string out_path;
  std::string camera = "02";
  // >= 0: the paper's KITTI protocol: per frame, inject a deviation drawn
  // within the model's label ranges from (seed, frame) by the label
  // generation (image re-distorted, cloud misaligned); truth = the deviated
  // theta, believed = the frame's calibration. Ignores --believed.
  int64_t inject_seed = -1;
  // Where --inject-seed puts the deviation: "image" (above, the paper's
  // protocol; a truth wider than the recorded lens leaves black borders) or
  // "believed": believed = the frame's truth moved by the deviation, image
  // and cloud as recorded, as in the loop and on a real car.
  std::string inject_into = "image";
  // Deviations drawn within this fraction of the label ranges (0, 1].
  double inject_scale = 1.0;
  // Geometric refinement (calica/refine/refine.h) over consecutive windows of
  // `window` frames: one theta per window, started from the mean of the
  // net's predictions over the window (model_path "none": from the believed
  // theta). With --inject-seed the deviation is drawn once per window (from
  // its first frame), so the frames of a window share one believed theta, as
  // on a car. Needs the images as recorded: not with --inject-into image.
  bool refine = false;
  int window = 10;
  // "global": the (g, xi) and rotation scans before the local solves (a
  // believed theta anywhere in the label ranges); "local": the local solve
  // from the start alone, as the tracker's loop runs it (a start near the
  // solution; about 30x faster).
  std::string refine_start = "global";
  // Multi-pass inference (LCCNet's iterative refinement): pass k + 1 builds
  // the depth image with pass k's prediction as the believed theta and runs
  // the net again; the last pass is the net's prediction. 1 = the paper's
  // single pass (RESULT.json unchanged); with more, each pass's theta and
  // errors are in stages.passes / stage_errors.passes and their means in
  // summary.passes.
  int passes = 1;
  // The isolated pipeline of the paper's ablation: a second model run after
  // `model_path` on each frame, its depth image built with the first
  // model's prediction as the believed theta (an intrinsics-only net's f and
  // xi, then an extrinsics-only net's R and t); the second model's
  // prediction is the net's. Recorded as two passes (stages.passes,
  // stage_errors.passes, summary.pass_means); the deviations of --inject-seed
  // are drawn within the first model's label ranges. Not with passes > 1.
  std::string then_model_path;
  int threads = 2;
  std::string Check() const;
};

int RunCalibrate(const CalibrateOptions& options);

}  // namespace calica
