// calica calibrate --model M|none --data SEQ|KITTI [--frames A:B] [--believed FILE] [--refine [--window N]] --out RESULT.json
// --data X.bag: the bag's paired frames are extracted (interop/rosbag_io.h)
// into a temporary calica-layout folder that the calibration then reads.
#include <cstdlib>
#include <filesystem>

#include "app/command.h"
#include "core/calib_json.h"
#include "core/error.h"
#include "interop/rosbag_io.h"

#ifdef CALICA_HAVE_NET
#include "calica/calibrate.h"
#endif

namespace calica::app {

#ifdef CALICA_HAVE_NET
namespace {

// A temporary folder, removed with its contents when the scope ends.
struct TempFolder {
  std::string path;
  TempFolder() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/calica-bag-XXXXXX";
    if (!mkdtemp(pattern.data())) throw ConfigError("cannot create a temporary folder under " + pattern);
    path = pattern;
  }
  ~TempFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

int RunCalibrateBag(CalibrateOptions opts, const BagReadOptions& bag_options_in) {
  if (std::string e = opts.Check(); !e.empty()) throw ConfigError(e);
  BagReadOptions bag_options = bag_options_in;
  if (!opts.believed_path.empty()) bag_options.fallback = ReadCalibUsmJson(opts.believed_path);
  const TempFolder folder;
  ExtractBag(opts.data_path, bag_options, folder.path);
  const Calibration nominal = ReadCalibUsmJson(folder.path + "/calib_usm.json");
  if (nominal.model != CameraModelId::kUsm)
    throw InputError(opts.data_path, "topic " + bag_options.topics.camera_info,
                     "camera model " + CameraModelName(nominal.model) + ": CaLiCaNet predicts USM theta only");
  opts.data_label = opts.data_path;
  opts.data_path = folder.path;
  return RunCalibrate(opts);
}

}  // namespace

void RegisterCalibrate(CLI::App& app, Runner& runner) {
  auto opts = std::make_shared<CalibrateOptions>();
  auto bag = std::make_shared<BagReadOptions>();
  CLI::App* sub = app.add_subcommand("calibrate", "Single-pass calibration of a sequence or KITTI folder");
  sub->add_option("--model", opts->model_path, "CaLiCaNet weights (.safetensors), or 'none' with --refine")->required();
  sub->add_option("--data", opts->data_path,
                  "calica sequence (any layout), KITTI raw drive/day, odometry sequence or object folder, or a ROS 1 "
                  "bag (X.bag)")
      ->required();
  sub->add_option("--image-topic", bag->topics.image, "Bag: sensor_msgs/Image or CompressedImage topic")
      ->capture_default_str();
  sub->add_option("--cloud-topic", bag->topics.cloud, "Bag: sensor_msgs/PointCloud2 topic")->capture_default_str();
  sub->add_option("--camera-info-topic", bag->topics.camera_info,
                  "Bag: sensor_msgs/CameraInfo topic (intrinsics; extrinsics from /tf_static, else --believed)")
      ->capture_default_str();
  sub->add_option("--pair-tolerance", bag->pair_tolerance_s,
                  "Bag: largest |image stamp - cloud stamp| [s] of a frame")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 10.0));
  sub->add_option("--frames", opts->frames, "Frame range A:B (half-open, frame list positions)");
  sub->add_option("--believed", opts->believed_path, "Believed theta (JSON); default: the folder's nominal theta");
  sub->add_option("--out", opts->out_path, "RESULT.json (written atomically)")->required();
  sub->add_option("--camera", opts->camera, "KITTI camera 02 or 03");
  sub->add_option("--inject-seed", opts->inject_seed,
                  "Inject a deviation within the label ranges per frame (paper's KITTI protocol); ignores --believed");
  sub->add_option("--inject-into", opts->inject_into,
                  "With --inject-seed: 'image' (default; the image re-distorted to the deviated truth) or 'believed' "
                  "(believed = truth + deviation, image as recorded)")
      ->check(CLI::IsMember({"image", "believed"}));
  sub->add_option("--inject-scale", opts->inject_scale,
                  "With --inject-seed: draw within this fraction of the label ranges (default 1)");
  sub->add_flag("--refine", opts->refine,
                "Geometric refinement (edges of image and sweep, Ceres) over windows of frames, started by the net "
                "(or by the believed theta with --model none)");
  sub->add_option("--window", opts->window, "With --refine: frames per window, one theta each (default 10)");
  sub->add_option("--refine-start", opts->refine_start,
                  "With --refine: 'global' (default: scans of (g, xi) and rotation, then local solves) or 'local' "
                  "(the local solve from the start alone, as the tracker's loop runs it)")
      ->check(CLI::IsMember({"global", "local"}));
  sub->add_option("--passes", opts->passes,
                  "Net passes per frame: each re-projects the depth with the previous prediction (default 1, the "
                  "paper's single pass)");
  sub->add_option("--then-model", opts->then_model_path,
                  "A second model run after --model on each frame, its depth built with the first one's prediction "
                  "(the isolated pair: an intrinsics-only net, then an extrinsics-only net)");
  sub->add_option("--threads", opts->threads, "Inference and refinement threads (default 2)")
      ->check(ThreadCount());
  sub->callback([&runner, opts, bag] {
    runner = [opts, bag] {
      if (std::filesystem::path(opts->data_path).extension() == ".bag") return RunCalibrateBag(*opts, *bag);
      return RunCalibrate(*opts);
    };
  });
}
#else
void RegisterCalibrate(CLI::App& app, Runner& runner) {
  RegisterUnavailable(app, runner, "calibrate", "Single-pass calibration of a sequence or KITTI folder",
                      "calica calibrate --model MODEL|none --data SEQ_OR_KITTI [--frames A:B] [--believed FILE] [--refine [--window N]] --out RESULT.json",
                      "built with CALICA_BUILD_NET=OFF");
}
#endif

}  // namespace calica::app
