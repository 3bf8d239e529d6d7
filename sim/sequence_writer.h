// `calica sim`: renders a scene under a drifting calibration and writes a
// sequence folder in the KITTI-raw layout of DESIGN.md "Data layout":
//
//   SEQ/calib_cam_to_cam.txt, calib_velo_to_cam.txt   nominal theta0 (KITTI
//        cannot hold xi: P_rect_02 carries the pinhole of the same central
//        magnification, f / (1 + xi), k = 0; calib_usm.json is the real thing)
//   SEQ/calib_usm.json                 nominal theta0 incl. xi
//   SEQ/calibration_truth.csv          true theta(t) per frame (the drift)
//   SEQ/image_02/data/NNNNNNNNNN.png   8-bit RGB rendered with the TRUE theta(t)
//   SEQ/velodyne_points/data/N.bin     float32 x y z reflectance, Lidar frame
//                                      (ego-motion compensated to the frame time)
//   SEQ/depth_02/data/N.exr            camera z-depth [m] of the centre ray, channel
//                                      "Y" (cv::imread reads it; 0 = sky / invalid pixel;
//                                      older files: "Z", see ReadDepthExr); header pose
//                                      "world_from_camera" and "cam_from_lidar" (true)
//   SEQ/poses.txt                      world_from_lidar per frame (3x4 row-major)
//   SEQ/scene.yaml                     the resolved scene description (re-runnable
//                                      with --scene SEQ/scene.yaml; the command line is
//                                      in its header comment)
//
// Frame i is at time i * Scene::frame_period_s. Everything in a frame depends
// only on (scene description, seed, drift, i): a shard --shard K/N renders the
// contiguous frames [K*F/N, (K+1)*F/N) and writes the shared files of the
// whole sequence too, so the union of the N shards is byte for byte the
// single run.
//
// Atomicity: a single run renders into a temporary folder beside SEQ and
// renames it to SEQ at the end (an existing SEQ is replaced only then). A
// shard writes every file atomically (temporary name, rename) into SEQ, so
// shards may run at once into the same folder.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "scenes/scene.h"

namespace calica {

struct SequenceOptions {
  std::string scene = "city";  // shipped name or YAML path (LoadSceneDescription)
  int frames = 100;
  uint64_t seed = 0;
  std::string drift = "none";  // profile name, sum, or YAML (LoadDriftSpec)
  std::string out;             // SEQ folder
  int shard_index = 0;         // K of --shard K/N
  int shard_count = 1;         // N
  int samples_per_pixel = 1;
  bool camera_noise = true;    // sensor noise of the camera (false: --no-camera-noise, noise-free renders)
  bool motion_compensation = true;  // false (--raw-sweep): each point in the Lidar frame of its firing
                                    // time, an uncompensated rolling sweep as KITTI records (sim/lidar.h)
  bool progress = true;        // progress bar / lines on stderr
  std::string Check() const;   // empty when valid, else the message naming the option
};

struct SequenceSummary {
  std::string out;
  int first_frame = 0;
  int frames_written = 0;
  double seconds = 0.0;
  double FramesPerSecond() const { return seconds > 0 ? frames_written / seconds : 0.0; }
};

// Renders and writes the sequence. Throws ConfigError for bad options,
// InputError for bad scene / drift files or unwritable outputs.
SequenceSummary WriteSequence(const SequenceOptions& options);

// One full `calica sim` frame per call (the scene's camera and full sweep,
// PNG + EXR + .bin written) of `scene_name`, rendered into `scratch_dir`,
// each call the next frame (`calica bench sim` times it).
std::function<void()> SequenceFrameWriter(const std::string& scene_name, const std::string& scratch_dir);

}  // namespace calica
