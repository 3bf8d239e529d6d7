#include "app/command.h"

namespace calica::app {
// Owned by the sim/ work (issue 3).
void RegisterBench(CLI::App& app, Runner& runner) {
  RegisterUnavailable(app, runner, "bench", "Benchmarks: sim, net or all", "calica bench [sim|net|all]", "issue 3");
}
}  // namespace calica::app
