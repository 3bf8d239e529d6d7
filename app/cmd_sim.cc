// calica sim --scene NAME|FILE.yaml [--frames N] [--seed S] [--drift PROFILE|FILE]
//            --out SEQ [--shard K/N] [--spp N] [--no-camera-noise] [--quiet]
#include <cstdio>
#include <memory>

#include "app/command.h"
#include "core/error.h"
#include "core/shard.h"
#include "sim/sequence_writer.h"

namespace calica::app {

void RegisterSim(CLI::App& app, Runner& runner) {
  auto options = std::make_shared<SequenceOptions>();
  auto shard = std::make_shared<std::string>();
  auto quiet = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("sim", "Render a synthetic sequence in KITTI-raw layout (DESIGN.md \"Data layout\")");
  cmd->add_option("--scene", options->scene,
                  "Shipped scene (city, residential, highway, tunnel-wall, checkerboard) or a scene YAML file")
      ->required();
  cmd->add_option("--frames", options->frames, "Number of frames (10 Hz)")->capture_default_str();
  cmd->add_option("--seed", options->seed, "Seed of the scene, the sensor noise and the drift")->capture_default_str();
  cmd->add_option("--drift", options->drift,
                  "Drift profile: none, random-walk, thermal, shock, ramp, sums (thermal+shock) or a YAML file")
      ->capture_default_str();
  cmd->add_option("--out", options->out, "Output sequence folder SEQ")->required();
  cmd->add_option("--shard", *shard, "Render only slice K of N (0-based), e.g. 0/4; the union of all N is the whole run");
  cmd->add_option("--spp", options->samples_per_pixel, "Camera samples per pixel")->capture_default_str();
  cmd->add_flag("--no-camera-noise{false}", options->camera_noise,
                "Render the camera without sensor noise (e.g. checkerboard baselines on noise-free renders)");
  cmd->add_flag("--quiet", *quiet, "No progress output");
  cmd->callback([&runner, options, shard, quiet] {
    runner = [options, shard, quiet] {
      if (!shard->empty()) ParseShard(*shard, &options->shard_index, &options->shard_count);
      options->progress = !*quiet;
      const std::string why = options->Check();
      if (!why.empty()) throw ConfigError(why);
      const SequenceSummary s = WriteSequence(*options);
      std::printf("wrote %d frames (%d..%d) to %s in %.1f s (%.2f frames/s)\n", s.frames_written, s.first_frame,
                  s.first_frame + s.frames_written - 1, s.out.c_str(), s.seconds, s.FramesPerSecond());
      return 0;
    };
  });
}

}  // namespace calica::app
