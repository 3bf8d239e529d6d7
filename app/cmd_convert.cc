// calica convert --data SRC --out DST [--layout calica|kitti-raw|kitti-odometry]
//                [--kitti-date YYYY_MM_DD] [--kitti-drive N] [--pcd] [--camera 02|03]
// A calica sequence (any layout) into another layout, or any dataset folder
// (calica, KITTI raw / odometry / object of one calibration) into a ROS 1 bag
// (DST ending in .bag). interop/kitti_layout.h and interop/rosbag_io.h say
// what is written.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "app/command.h"
#include "core/dataset.h"
#include "core/error.h"
#include "interop/kitti_layout.h"
#include "interop/rosbag_io.h"

namespace calica::app {

void RegisterConvert(CLI::App& app, Runner& runner) {
  struct Options {
    std::string data, out, layout = "calica", camera = "02";
    LayoutOptions layout_options;
    BagTopics topics;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("convert", "Write a sequence in another folder layout or as a ROS 1 bag");
  cmd->add_option("--data", o->data, "Source: a calica sequence (any layout), or any dataset folder for a .bag")
      ->required();
  cmd->add_option("--out", o->out, "Base folder of the layout, or X.bag")->required();
  cmd->add_option("--layout", o->layout, "calica, kitti-raw or kitti-odometry (folders only)")->capture_default_str();
  cmd->add_option("--kitti-date", o->layout_options.date, "kitti-raw day YYYY_MM_DD (and the bag's date)")
      ->capture_default_str();
  cmd->add_option("--kitti-drive", o->layout_options.drive, "kitti-raw drive / kitti-odometry sequence number")
      ->capture_default_str();
  cmd->add_flag("--pcd", o->layout_options.pcd, "Also write each sweep as PCD (folders only)");
  cmd->add_option("--camera", o->camera, "Camera of a KITTI source for a bag: 02 or 03")->capture_default_str();
  cmd->add_option("--image-topic", o->topics.image, "Bag topic of the images")->capture_default_str();
  cmd->add_option("--cloud-topic", o->topics.cloud, "Bag topic of the sweeps")->capture_default_str();
  cmd->add_option("--camera-info-topic", o->topics.camera_info, "Bag topic of the camera info")->capture_default_str();
  cmd->callback([&runner, o] {
    runner = [o] {
      o->layout_options.layout = ParseSequenceLayout(o->layout);
      if (const std::string why = o->layout_options.Check(); !why.empty()) throw ConfigError(why);
      if (std::filesystem::path(o->out).extension() == ".bag") {
        if (o->layout != "calica" || o->layout_options.pcd) throw ConfigError("--layout / --pcd: a .bag has no folder layout");
        const Dataset ds = OpenDataset(o->data, o->camera);
        WriteBag(ds, o->out, o->topics, o->layout_options.date);
        std::printf("wrote %zu frames of %s to %s\n", ds.frames.size(), ds.root.c_str(), o->out.c_str());
        return 0;
      }
      ConvertSequence(o->data, o->out, o->layout_options);
      std::printf("wrote %s (%s layout)\n", SequenceFolder(o->out, o->layout_options).c_str(), o->layout.c_str());
      return 0;
    };
  });
}

}  // namespace calica::app
