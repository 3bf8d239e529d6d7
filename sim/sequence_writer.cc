#include "sim/sequence_writer.h"

#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <future>
#include <memory>
#include <sstream>

#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/kitti_io.h"
#include "core/point_cloud_io.h"
#include "core/progress.h"
#include "core/shard.h"
#include "scenes/description.h"
#include "scenes/drift.h"
#include "scenes/generate.h"
#include "sim/camera_renderer.h"
#include "sim/embree_scene.h"
#include "sim/lidar.h"
#include "sim/lidar_model.h"

namespace calica {

namespace fs = std::filesystem;

namespace {

std::string FrameName(int frame, const char* extension) {
  char name[32];
  std::snprintf(name, sizeof(name), "%010d%s", frame, extension);
  return name;
}

// Everything needed to render frames of one sequence; built once.
class FrameSource {
 public:
  // From `options`: frames, seed, samples_per_pixel, camera_noise and
  // motion_compensation (the rest is the writer's).
  FrameSource(const SceneDescription& description, const DriftSpec& drift, const SequenceOptions& options)
      : description_(description),
        scene_(GenerateScene(description, options.seed)),
        embree_(scene_),
        lidar_(embree_, LidarModelByName(description.rig.lidar)),
        camera_(embree_),
        thetas_(DriftedCalibrations(drift, description.rig.theta0, options.frames, scene_.frame_period_s,
                                    options.seed)) {
    camera_options_.samples_per_pixel = options.samples_per_pixel;
    camera_options_.noise = options.camera_noise;
    camera_options_.seed = options.seed;
    lidar_options_.seed = options.seed;
    lidar_options_.motion_compensation = options.motion_compensation;
    const std::string why = camera_options_.Check();
    if (!why.empty()) throw ConfigError(why);
  }

  const Scene& scene() const { return scene_; }
  const std::vector<Calibration>& thetas() const { return thetas_; }
  double TimeOf(int frame) const { return frame * scene_.frame_period_s; }

  struct Rendered {
    int frame = 0;
    cv::Mat bgr;
    ExrImage depth;
    LidarCloud cloud;
  };

  Rendered Render(int frame) const {
    Rendered r;
    r.frame = frame;
    const Calibration& theta = thetas_[static_cast<size_t>(frame)];
    CameraFrame image = camera_.Render(frame, theta, camera_options_);
    r.bgr.create(image.rgb.size(), CV_8UC3);
    const int rgb_to_bgr[] = {0, 2, 1, 1, 2, 0};
    cv::mixChannels(&image.rgb, 1, &r.bgr, 1, rgb_to_bgr, 3);
    r.depth.width = theta.width;
    r.depth.height = theta.height;
    r.depth.channels[kDepthChannel] = image.depth;
    const Rigid3d world_from_lidar = scene_.trajectory.At(TimeOf(frame));
    r.depth.poses["world_from_camera"] = world_from_lidar * theta.cam_from_lidar.Inverse();
    r.depth.poses["cam_from_lidar"] = theta.cam_from_lidar;
    const LidarSweep sweep = lidar_.Simulate(frame, lidar_options_);
    r.cloud.resize(sweep.points.size());
    for (size_t i = 0; i < sweep.points.size(); ++i) {
      const auto& p = sweep.points[i];
      r.cloud[i] = LidarPoint{p[0], p[1], p[2], p[3]};
    }
    return r;
  }

  static void Write(const Rendered& r, const std::string& dir) {
    WritePng(dir + "/image_02/data/" + FrameName(r.frame, ".png"), r.bgr);
    WriteExr(dir + "/depth_02/data/" + FrameName(r.frame, ".exr"), r.depth);
    WriteVelodyneBin(dir + "/velodyne_points/data/" + FrameName(r.frame, ".bin"), r.cloud);
  }

 private:
  SceneDescription description_;
  Scene scene_;
  EmbreeScene embree_;
  LidarSimulator lidar_;
  CameraRenderer camera_;
  std::vector<Calibration> thetas_;
  CameraRenderOptions camera_options_;
  LidarOptions lidar_options_;
};

void MakeFrameFolders(const std::string& dir) {
  for (const char* sub : {"image_02/data", "velodyne_points/data", "depth_02/data"}) {
    std::error_code ec;
    fs::create_directories(fs::path(dir) / sub, ec);
    if (ec) throw InputError(dir + "/" + sub, "", "cannot create folder: " + ec.message());
  }
}

// The files shared by all frames (identical in every shard).
void WriteSharedFiles(const std::string& dir, const SceneDescription& description, const SequenceOptions& options,
                      const DriftSpec& drift, const FrameSource& source) {
  const Calibration& theta0 = description.rig.theta0;
  // KITTI files cannot hold xi: the pinhole of the same central magnification.
  WriteKittiRawCalib(dir, KittiPinhole(theta0));
  WriteCalibUsmJson(dir + "/calib_usm.json", theta0);
  std::vector<TruthRow> rows;
  std::vector<Rigid3d> poses;
  for (int i = 0; i < options.frames; ++i) {
    rows.push_back(TruthRow{i, source.TimeOf(i), source.thetas()[static_cast<size_t>(i)]});
    poses.push_back(source.scene().trajectory.At(source.TimeOf(i)));
  }
  WriteCalibrationTruthCsv(dir + "/calibration_truth.csv", rows);
  WritePoses(dir + "/poses.txt", poses);
  std::ostringstream yaml;
  yaml << "# Written by: calica sim --scene " << description.source << " --frames " << options.frames << " --seed "
       << options.seed << " --drift " << options.drift << (options.camera_noise ? "" : " --no-camera-noise")
       << (options.motion_compensation ? "" : " --raw-sweep") << "\n";
  yaml << "# Re-run with --scene <this file> and the same --frames/--seed/--drift.\n";
  yaml << "# Drift profile (resolved):\n";
  std::istringstream drift_lines(DriftSpecYaml(drift));
  for (std::string line; std::getline(drift_lines, line);) yaml << "#   " << line << "\n";
  yaml << ResolvedYaml(description);
  WriteFileAtomically(dir + "/scene.yaml", yaml.str());
}

// Renders frames [begin, end) into `dir`; the encoding and writing of frame
// i overlaps the rendering of frame i + 1.
void RenderFrames(const FrameSource& source, int begin, int end, const std::string& dir, ProgressReporter* progress) {
  std::future<void> pending;
  for (int i = begin; i < end; ++i) {
    auto rendered = std::make_shared<FrameSource::Rendered>(source.Render(i));
    if (pending.valid()) {
      pending.get();
      progress->Update(i - begin);
    }
    pending = std::async(std::launch::async, [rendered, dir] { FrameSource::Write(*rendered, dir); });
  }
  if (pending.valid()) pending.get();
  progress->Update(end - begin);
}

// The names of the folders a single run keeps beside SEQ while it works:
// ".NAME.tmp-PID" (the sequence being written) and ".NAME.old-PID" (the SEQ
// it replaces, during the swap); NAME is SEQ's folder name, PID the writer's.
fs::path WorkFolder(const fs::path& out, const char* kind, pid_t pid) {
  return out.parent_path() / ("." + out.filename().string() + "." + kind + "-" + std::to_string(pid));
}

// The PID of `entry` when it is exactly ".NAME.tmp-PID" or ".NAME.old-PID"
// (PID in canonical decimal, > 0); 0 otherwise.
pid_t WorkFolderPid(const std::string& entry, const std::string& name) {
  for (const char* kind : {".tmp-", ".old-"}) {
    const std::string prefix = "." + name + kind;
    if (entry.size() <= prefix.size() || entry.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string digits = entry.substr(prefix.size());
    if (digits.size() > 9 || digits[0] == '0' || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    return static_cast<pid_t>(std::stol(digits));
  }
  return 0;
}

// Removes the work folders of runs into `out` that died (killed, power
// loss): those whose PID is not a live process (kill(PID, 0) fails with
// ESRCH; a process of another user counts as live). Only real folders
// matching the names exactly; symlinks are neither followed nor removed.
void RemoveStaleWorkFolders(const fs::path& out) {
  std::error_code ec;
  for (fs::directory_iterator it(out.parent_path(), ec), end; !ec && it != end; it.increment(ec)) {
    const pid_t pid = WorkFolderPid(it->path().filename().string(), out.filename().string());
    if (pid <= 0 || !fs::is_directory(it->symlink_status())) continue;
    if (::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code remove_ec;
    fs::remove_all(it->path(), remove_ec);  // does not follow symlinks inside
  }
}

bool LooksLikeSequence(const fs::path& p) {
  std::error_code ec;
  if (!fs::exists(p, ec)) return false;
  if (fs::is_directory(p, ec) && fs::is_empty(p, ec)) return true;
  return fs::exists(p / "calib_usm.json", ec) && fs::exists(p / "calibration_truth.csv", ec);
}

}  // namespace

std::string SequenceOptions::Check() const {
  if (frames < 1) return "--frames must be >= 1 (got " + std::to_string(frames) + ")";
  if (out.empty()) return "--out is required";
  if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count)
    return "--shard K/N needs 0 <= K < N (got " + std::to_string(shard_index) + "/" + std::to_string(shard_count) + ")";
  if (samples_per_pixel < 1 || samples_per_pixel > 64) return "--spp must be in [1, 64]";
  return "";
}

SequenceSummary WriteSequence(const SequenceOptions& options) {
  const std::string why = options.Check();
  if (!why.empty()) throw ConfigError(why);
  const auto start = std::chrono::steady_clock::now();
  const SceneDescription description = LoadSceneDescription(options.scene);
  const DriftSpec drift = LoadDriftSpec(options.drift);
  const FrameSource source(description, drift, options);
  int begin = 0, end = 0;
  ShardRange(options.frames, options.shard_index, options.shard_count, &begin, &end);

  const fs::path out = fs::absolute(fs::path(options.out)).lexically_normal();
  const std::string label = "calica sim " + std::string(SceneKindName(description.kind)) +
                            (options.shard_count > 1 ? " shard " + std::to_string(options.shard_index) + "/" +
                                                           std::to_string(options.shard_count)
                                                     : "");
  ProgressReporter progress(label, end - begin, "frames", options.progress);
  RemoveStaleWorkFolders(out);
  if (options.shard_count > 1) {
    // Shards write straight into SEQ, file by file atomically.
    MakeFrameFolders(out.string());
    WriteSharedFiles(out.string(), description, options, drift, source);
    RenderFrames(source, begin, end, out.string(), &progress);
  } else {
    std::error_code ec;
    if (fs::exists(out, ec) && !LooksLikeSequence(out))
      throw ConfigError("--out " + out.string() + " exists and is not a calica sequence; refusing to replace it");
    fs::create_directories(out.parent_path(), ec);
    const fs::path tmp = WorkFolder(out, "tmp", getpid());
    fs::remove_all(tmp, ec);
    try {
      MakeFrameFolders(tmp.string());
      WriteSharedFiles(tmp.string(), description, options, drift, source);
      RenderFrames(source, begin, end, tmp.string(), &progress);
      // Swap in: move an old SEQ aside, rename, then delete the old one.
      const fs::path old = WorkFolder(out, "old", getpid());
      const bool had_old = fs::exists(out, ec);
      if (had_old) fs::rename(out, old);
      fs::rename(tmp, out);
      if (had_old) fs::remove_all(old, ec);
    } catch (const fs::filesystem_error& e) {
      fs::remove_all(tmp, ec);
      throw InputError(out.string(), "", std::string("cannot write the sequence: ") + e.what());
    } catch (...) {
      fs::remove_all(tmp, ec);
      throw;
    }
  }
  SequenceSummary summary;
  summary.out = out.string();
  summary.first_frame = begin;
  summary.frames_written = end - begin;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

std::function<void()> SequenceFrameWriter(const std::string& scene_name, const std::string& scratch_dir) {
  constexpr int kFrames = 1000;  // frames available to successive calls (wraps)
  const SceneDescription description = LoadSceneDescription(scene_name);
  SequenceOptions options;  // seed 0, 1 sample per pixel, camera noise, compensated sweeps
  options.frames = kFrames;
  auto source = std::make_shared<FrameSource>(description, LoadDriftSpec("none"), options);
  MakeFrameFolders(scratch_dir);
  auto next = std::make_shared<int>(0);
  return [source, next, scratch_dir] {
    const FrameSource::Rendered r = source->Render((*next)++ % kFrames);
    FrameSource::Write(r, scratch_dir);
  };
}

}  // namespace calica
