// calica calibrate --model M|none --data SEQ|KITTI [--frames A:B] [--believed FILE] [--refine [--window N]] --out RESULT.json
#include "app/command.h"

#ifdef CALICA_HAVE_NET
#include "calica/calibrate.h"
#endif

namespace calica::app {

#ifdef CALICA_HAVE_NET
void RegisterCalibrate(CLI::App& app, Runner& runner) {
  auto opts = std::make_shared<CalibrateOptions>();
  CLI::App* sub = app.add_subcommand("calibrate", "Single-pass calibration of a sequence or KITTI folder");
  sub->add_option("--model", opts->model_path, "CaLiCaNet weights (.safetensors), or 'none' with --refine")->required();
  sub->add_option("--data", opts->data_path, "calica sequence, KITTI raw drive/day or KITTI object folder")->required();
  sub->add_option("--frames", opts->frames, "Frame range A:B (half-open, frame list positions)");
  sub->add_option("--believed", opts->believed_path, "Believed theta (JSON); default: the folder's nominal theta");
  sub->add_option("--out", opts->out_path, "RESULT.json (written atomically)")->required();
  sub->add_option("--camera", opts->camera, "KITTI camera 02 or 03");
  sub->add_option("--inject-seed", opts->inject_seed,
                  "Inject a deviation within the label ranges per frame (paper's KITTI protocol); ignores --believed");
  sub->add_option("--inject-into", opts->inject_into,
                  "With --inject-seed: 'image' (default; the image re-distorted to the deviated truth) or 'believed' "
                  "(believed = truth + deviation, image as recorded)")
      ->check(CLI::IsMember({"image", "believed"}));
  sub->add_option("--inject-scale", opts->inject_scale,
                  "With --inject-seed: draw within this fraction of the label ranges (default 1)");
  sub->add_flag("--refine", opts->refine,
                "Geometric refinement (edges of image and sweep, Ceres) over windows of frames, started by the net "
                "(or by the believed theta with --model none)");
  sub->add_option("--window", opts->window, "With --refine: frames per window, one theta each (default 10)");
  sub->add_option("--refine-start", opts->refine_start,
                  "With --refine: 'global' (default: scans of (g, xi) and rotation, then local solves) or 'local' "
                  "(the local solve from the start alone, as the tracker's loop runs it)")
      ->check(CLI::IsMember({"global", "local"}));
  sub->add_option("--threads", opts->threads, "Inference and refinement threads (default 2)")
      ->check(ThreadCount());
  sub->callback([&runner, opts] { runner = [opts] { return RunCalibrate(*opts); }; });
}
#else
void RegisterCalibrate(CLI::App& app, Runner& runner) {
  RegisterUnavailable(app, runner, "calibrate", "Single-pass calibration of a sequence or KITTI folder",
                      "calica calibrate --model MODEL|none --data SEQ_OR_KITTI [--frames A:B] [--believed FILE] [--refine [--window N]] --out RESULT.json",
                      "built with CALICA_BUILD_NET=OFF");
}
#endif

}  // namespace calica::app
