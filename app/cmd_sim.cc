#include "app/command.h"

namespace calica::app {
// Owned by the scenes/ + `calica sim` work (issue 4).
void RegisterSim(CLI::App& app, Runner& runner) {
  RegisterUnavailable(app, runner, "sim", "Render a synthetic sequence in KITTI-raw layout",
                      "calica sim --scene NAME|FILE.yaml [--frames N] [--seed S] [--drift PROFILE|FILE] --out SEQ", "issue 4");
}
}  // namespace calica::app
