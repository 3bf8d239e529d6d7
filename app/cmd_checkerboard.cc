#include <cstdio>
#include <memory>

#include "app/command.h"
#include "validation/checkerboard.h"

namespace calica::app {

void RegisterCheckerboard(CLI::App& app, Runner& runner) {
  auto opts = std::make_shared<SequenceCheckerboardOptions>();
  CLI::App* sub = app.add_subcommand("checkerboard", "Target-based baseline calibration (f, xi, cx, cy, board poses; eps0)");
  sub->add_option("--data", opts->data, "Sequence folder of a checkerboard scene (scene.yaml)")->required()->check(CLI::ExistingDirectory);
  sub->add_option("--out", opts->out, "Output CALIB.json")->required();
  sub->add_option("--max-frames", opts->max_frames, "Use at most this many frames (0 = all)")->check(CLI::NonNegativeNumber);
  sub->add_flag("--distortion", opts->calibration.estimate_distortion, "Also estimate k1 k2 p1 p2");
  sub->add_option("--score", opts->score_path,
                  "RESULT.json of calica calibrate: score its predicted intrinsics on these corners and board poses "
                  "(eps_pred per frame; CALIB.json \"scored\")");
  sub->callback([&runner, opts] {
    runner = [opts] {
      const CheckerboardResult r = RunSequenceCheckerboard(*opts);
      std::printf("%s\nwrote %s\n", r.BriefReport().c_str(), opts->out.c_str());
      if (!opts->score_path.empty()) std::printf("scored %s (CALIB.json \"scored\")\n", opts->score_path.c_str());
      return 0;
    };
  });
}

}  // namespace calica::app
