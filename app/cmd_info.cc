#include "app/command.h"

namespace calica::app {
// Owned by the core I/O work (issue 2).
void RegisterInfo(CLI::App& app, Runner& runner) {
  RegisterUnavailable(app, runner, "info", "Summarise a sequence, a KITTI folder or a model file", "calica info PATH",
                      "issue 2");
}
}  // namespace calica::app
