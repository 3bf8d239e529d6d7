// calica sim --scene NAME|FILE.yaml [--frames N] [--seed S] [--drift PROFILE|FILE]
//            --out SEQ|BASE|X.bag [--layout calica|kitti-raw|kitti-odometry]
//            [--kitti-date YYYY_MM_DD] [--kitti-drive N] [--pcd]
//            [--shard K/N] [--spp N] [--no-camera-noise] [--raw-sweep] [--quiet]
// Another layout or a bag: the sequence is rendered in calica's layout into a
// work folder beside the output, then written by interop/ (kitti_layout.h,
// rosbag_io.h) and the work folder removed.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include "app/command.h"
#include "core/error.h"
#include "core/shard.h"
#include "core/dataset.h"
#include "interop/kitti_layout.h"
#include "interop/rosbag_io.h"
#include "sim/sequence_writer.h"

namespace calica::app {

void RegisterSim(CLI::App& app, Runner& runner) {
  auto options = std::make_shared<SequenceOptions>();
  auto shard = std::make_shared<std::string>();
  auto quiet = std::make_shared<bool>(false);
  auto layout_name = std::make_shared<std::string>("calica");
  auto layout = std::make_shared<LayoutOptions>();
  CLI::App* cmd = app.add_subcommand("sim", "Render a synthetic sequence (DESIGN.md \"Data layout\")");
  cmd->add_option("--scene", options->scene,
                  "Shipped scene (city, residential, highway, tunnel-wall, checkerboard) or a scene YAML file")
      ->required();
  cmd->add_option("--frames", options->frames, "Number of frames (10 Hz)")->capture_default_str();
  cmd->add_option("--seed", options->seed, "Seed of the scene, the sensor noise and the drift")->capture_default_str();
  cmd->add_option("--drift", options->drift,
                  "Drift profile: none, random-walk, thermal, shock, ramp, sums (thermal+shock) or a YAML file")
      ->capture_default_str();
  cmd->add_option("--out", options->out,
                  "Output: the sequence folder (calica layout), the base folder of a KITTI layout, or a ROS 1 bag "
                  "(a path ending in .bag)")
      ->required();
  cmd->add_option("--layout", *layout_name,
                  "Folder layout: calica (default: one folder that every calica command takes), kitti-raw "
                  "(BASE/DATE/DATE_drive_NNNN_sync, calibs at the date level, timestamps, oxts) or kitti-odometry "
                  "(BASE/sequences/NN, calib.txt, times.txt, BASE/poses/NN.txt)")
      ->capture_default_str();
  cmd->add_option("--kitti-date", layout->date, "kitti-raw day folder and timestamp date YYYY_MM_DD")->capture_default_str();
  cmd->add_option("--kitti-drive", layout->drive, "kitti-raw drive number / kitti-odometry sequence number")
      ->capture_default_str();
  cmd->add_flag("--pcd", layout->pcd, "Also write each sweep as PCD (x y z intensity) for point-cloud viewers");
  cmd->add_option("--shard", *shard, "Render only slice K of N (0-based), e.g. 0/4; the union of all N is the whole run");
  cmd->add_option("--spp", options->samples_per_pixel, "Camera samples per pixel")->capture_default_str();
  cmd->add_flag("--no-camera-noise{false}", options->camera_noise,
                "Render the camera without sensor noise (e.g. checkerboard baselines on noise-free renders)");
  cmd->add_flag("--raw-sweep{false}", options->motion_compensation,
                "Write each sweep uncompensated (points in the Lidar frame of their firing time, as KITTI records)");
  cmd->add_flag("--quiet", *quiet, "No progress output");
  cmd->callback([&runner, options, shard, quiet, layout_name, layout] {
    runner = [options, shard, quiet, layout_name, layout] {
      namespace fs = std::filesystem;
      if (!shard->empty()) ParseShard(*shard, &options->shard_index, &options->shard_count);
      options->progress = !*quiet;
      layout->layout = ParseSequenceLayout(*layout_name);
      const bool bag = fs::path(options->out).extension() == ".bag";
      if (bag && *layout_name != "calica") throw ConfigError("--layout: a .bag output has no folder layout");
      const bool direct = !bag && layout->layout == SequenceLayout::kCalica && !layout->pcd;
      if (!direct && options->shard_count > 1)
        throw ConfigError("--shard writes the calica layout only; run `calica convert` once the shards are done");
      if (const std::string why = layout->Check(); !why.empty()) throw ConfigError(why);
      const std::string why = options->Check();
      if (!why.empty()) throw ConfigError(why);
      const std::string final_out = options->out;
      std::string work;
      if (!direct) {
        const fs::path out = fs::absolute(final_out).lexically_normal();
        work = (out.parent_path() / ("." + out.filename().string() + ".sim-" + std::to_string(getpid()))).string();
        options->out = work;
      }
      SequenceSummary s;
      try {
        s = WriteSequence(*options);
        if (bag) {
          WriteBag(OpenDataset(work), final_out, BagTopics(), layout->date);
          s.out = final_out;
        } else if (!direct) {
          ConvertSequence(work, final_out, *layout, /*move_files=*/true);
          s.out = SequenceFolder(final_out, *layout);
        }
      } catch (...) {
        std::error_code ec;
        if (!work.empty()) fs::remove_all(work, ec);
        throw;
      }
      std::error_code ec;
      if (!work.empty()) fs::remove_all(work, ec);
      std::printf("wrote %d frames (%d..%d) to %s in %.1f s (%.2f frames/s)\n", s.frames_written, s.first_frame,
                  s.first_frame + s.frames_written - 1, s.out.c_str(), s.seconds, s.FramesPerSecond());
      return 0;
    };
  });
}

}  // namespace calica::app
