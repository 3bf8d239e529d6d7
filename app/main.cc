#include <malloc.h>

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

// glibc's allocator policy for this process. Images, distance maps and
// tensors of 0.2-30 MB are allocated and freed many times a frame (the
// refinement's frame preparation makes ~40 maps of 1.9 MB for a 1242 x 375
// image). With glibc's defaults many of them are mmapped or trimmed back to
// the kernel on free, and every reuse page-faults the whole buffer afresh.
// Serving blocks up to 32 MB from the heap and keeping up to 128 MB of free
// heap, on the 2-core development machine (docs/refine.md, "Speed"): frame
// preparation 103 -> 32 ms where each frame is freed before the next, the
// loop's net input 214 -> 50 ms a frame. The cost: up to 128 MB more
// resident memory.
void TuneAllocator() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace calica;
  TuneAllocator();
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
