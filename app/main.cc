#include <cstdio>
#include <exception>

#include "app/command.h"
#include "core/error.h"
#include "core/version.h"

namespace {

// --verbose, accepted before or after the sub-command (`calica --verbose sim
// ...`, `calica sim ... --verbose`): third-party diagnostics and plain
// progress lines on stderr through calica's logger (core/log.h).
void AddVerboseFlag(CLI::App& app, bool* verbose) {
  const char* help = "Diagnostics on stderr: libraries' messages (libpng, Ceres/glog, libtorch) and progress lines";
  app.add_flag("--verbose", *verbose, help);
  for (CLI::App* sub : app.get_subcommands({})) sub->add_flag("--verbose", *verbose, help);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace calica;
  app::InitThirdPartyLogging(argv[0]);
  CLI::App app{"calica: Lidar-camera self-calibration with simulation in the loop (CaLiCaNet)", "calica"};
  app.set_version_flag("--version", std::string(kCalicaVersion));
  app.require_subcommand(1);
  app.fallthrough(false);
  app::Runner runner;
  app::RegisterSim(app, runner);
  app::RegisterTrain(app, runner);
  app::RegisterCalibrate(app, runner);
  app::RegisterValidate(app, runner);
  app::RegisterCheckerboard(app, runner);
  app::RegisterBench(app, runner);
  app::RegisterInfo(app, runner);
  app::RegisterConvert(app, runner);
  bool verbose = false;
  AddVerboseFlag(app, &verbose);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One clear line; usage errors are exit code 2 (DESIGN.md).
    std::fprintf(stderr, "calica: %s (see calica --help)\n", e.what());
    return 2;
  }
  if (!runner) return 2;
  app::SetThirdPartyVerbose(verbose);
  try {
    return runner();
  } catch (const InputError& e) {
    std::fprintf(stderr, "calica: error: %s\n", e.what());
    return 2;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "calica: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calica: error: %s\n", e.what());
    return 2;
  }
}
