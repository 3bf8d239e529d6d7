// calica bench [sim|net|refine|all] [--scene NAME|FILE.yaml] [--seed S] [--repetitions N] [--threads N]
//
// sim: sensor simulation throughput on the default city (bench/sim_bench.h): Lidar
//      sweep, camera frame at 1 and 4 spp, each beside an Embree reference
//      ceiling measured in the same run on the same scene, plus a full
//      `calica sim` frame (render + write).
// net: CaLiCaNet inference, training and label-generation throughput (bench/net_bench.h).
// refine: geometric refinement of a rendered window (bench/refine_bench.h).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "app/command.h"
#include "core/error.h"
#include "scenes/generate.h"
#include "bench/sim_bench.h"
#include "sim/sequence_writer.h"
#ifdef CALICA_HAVE_NET
#include "bench/net_bench.h"
#include "bench/refine_bench.h"
#endif

namespace calica::app {
namespace {

struct BenchArgs {
  std::string what = "sim";
  std::string scene = "city";
  uint64_t seed = 0;
  int repetitions = 15;
  int threads = 0;  // 0: TBB's default (all cores)
  int frame = 10;
  int window = 10;  // bench refine: frames per window
  bool with_sequence_frame = true;
};

int RunBenchSim(const BenchArgs& args) {
  const SceneDescription description = LoadSceneDescription(args.scene);
  const Scene scene = GenerateScene(description, args.seed);
  SimBenchOptions options;
  options.repetitions = args.repetitions;
  options.lidar = description.rig.lidar;
  options.frame = args.frame;
  options.seed = args.seed;
  options.threads = args.threads;
  std::string scratch;
  if (args.with_sequence_frame) {
    scratch = (std::filesystem::temp_directory_path() / "calica-bench-sim").string();
    options.extra.push_back(SequenceFrameBenchCase(args.scene, scratch));
  }
  const SimBenchResult result = RunSimBench(scene, description.rig.theta0, options);
  std::fputs(result.Report().c_str(), stdout);
  if (!scratch.empty()) {
    std::error_code ec;
    std::filesystem::remove_all(scratch, ec);
  }
  return 0;
}

}  // namespace

void RegisterBench(CLI::App& app, Runner& runner) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand("bench", "Benchmarks: sim (sensor simulation), net (CaLiCaNet throughput), refine (geometric refinement) or all");
  cmd->add_option("what", args->what, "sim, net, refine or all")->check(CLI::IsMember({"sim", "net", "refine", "all"}))->capture_default_str();
  cmd->add_option("--scene", args->scene, "Scene for `bench sim` (shipped name or YAML file)")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Scene and noise seed")->capture_default_str();
  cmd->add_option("--repetitions", args->repetitions, "Timed runs per measurement (the median is reported)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, "Worker threads (0: all cores)")
      ->check(ThreadCount(/*zero_means_default=*/true))
      ->capture_default_str();
  cmd->add_option("--frame", args->frame, "Scene frame whose poses are used")->check(CLI::Range(0, 100000))->capture_default_str();
  cmd->add_option("--window", args->window, "Frames per window for `bench refine`")->check(CLI::Range(1, 100))->capture_default_str();
  cmd->add_flag("!--no-sequence-frame", args->with_sequence_frame, "Skip the full `calica sim` frame line");
  cmd->callback([&runner, args] {
    runner = [args] {
      int rc = 0;
      if (args->what == "sim" || args->what == "all") rc = RunBenchSim(*args);
      if (args->what == "net" || args->what == "all") {
#ifdef CALICA_HAVE_NET
        NetBenchOptions net;  // the shipped calica-s config, batch 1 inference on 2 threads unless --threads
        net.threads = args->threads > 0 ? args->threads : 2;
        std::printf("%s", RunNetBench(net).Report().c_str());
#else
        std::printf("calica bench net: not in this build (CALICA_BUILD_NET=OFF)\n");
        if (args->what == "net") rc = 2;
#endif
      }
      if (args->what == "refine" || args->what == "all") {
#ifdef CALICA_HAVE_NET
        RefineBenchOptions refine;
        refine.scene = args->scene;
        refine.window = args->window;
        refine.repetitions = std::min(args->repetitions, 5);
        refine.threads = args->threads > 0 ? args->threads : 1;
        refine.scratch_dir = (std::filesystem::temp_directory_path() / "calica-bench-refine").string();
        std::printf("%s", RunRefineBench(refine).c_str());
#else
        std::printf("calica bench refine: not in this build (CALICA_BUILD_NET=OFF)\n");
        if (args->what == "refine") rc = 2;
#endif
      }
      return rc;
    };
  });
}

}  // namespace calica::app
