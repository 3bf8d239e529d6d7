// Camera rendering over an EmbreeScene, for any model of the camera-model
// table (core/camera_models.h; theta.model).
//
// Geometry: a frame rendered at time t uses the camera pose
//   world_from_cam = world_from_lidar(t) * cam_from_lidar^-1
// (theta.cam_from_lidar, the TRUE calibration of the frame) and, per pixel
// (u, v) (centre of the top-left pixel = (0, 0)), the primary ray
// CamFromImg(theta.model, theta.Params(), (u, v)) (core/camera_models.h). Pixels without a
// valid unprojection are black in `rgb`, 0 in `valid`, 0 in `depth`.
// A Lidar sweep with reference time t (lidar.h) and this frame see the
// same instant, so projecting its (compensated) points with theta overlays
// them on this image.
//
// Sampling: samples_per_pixel = 1 shoots the pixel centre. n > 1 shoots n
// stratified samples on an nx x ny grid (nx = ceil(sqrt(n)), ny = ceil(n / nx),
// sample s in cell (s mod nx, s div nx)), jittered inside the cell from
// RandomStream(seed, frame, pixel * 1024 + s, "camera_aa"); colour is their
// mean. Sample rays are interpolated from the rays through the pixel corners
// (< 1e-3 px from the exact unprojection; exact near the valid rim). The
// depth / normal / object-id buffers always come from the pixel-centre ray.
//
// Shading and sensor model: shading.h. Every pixel's value depends only on
// (scene, theta, options, frame, pixel), never on threads or tile order.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "sim/embree_scene.h"

namespace calica {

struct CameraRenderOptions {
  int samples_per_pixel = 1;
  double exposure = 1.0;     // linear gain before the sensor curve
  bool shadows = true;       // sun occlusion rays
  bool noise = true;         // sensor noise
  double read_noise = 0.004; // std of the additive noise, linear units
  double shot_noise = 0.01;  // std of the signal-dependent noise at signal 1
  bool normals = false;      // fill CameraFrame::normal
  bool object_ids = false;   // fill CameraFrame::object_id
  uint64_t seed = 0;
  std::string Check() const;  // empty when valid, else the message naming the option
};

struct CameraFrame {
  cv::Mat rgb;        // CV_8UC3, channel order R, G, B (convert to BGR for cv::imwrite)
  cv::Mat valid;      // CV_8UC1: 255 where the pixel unprojects (the model's valid region), else 0
  // CV_32FC1: camera-frame z [m] of the centre ray's first hit; 0 = no hit (sky)
  // or invalid pixel. Negative for hits behind the camera plane (USM xi > 1,
  // Kannala-Brandt beyond 90 deg).
  cv::Mat depth;
  cv::Mat normal;     // CV_32FC3 (if requested): unit normal in the camera frame, facing the camera; 0 = none
  cv::Mat object_id;  // CV_32SC1 (if requested): Mesh / Sphere object_id; -1 = none
};

class CameraRenderer {
 public:
  static constexpr int kTileSize = 32;  // pixels; a tile is 8 x 8 packets of 4 x 4 pixels

  // `scene` must outlive the renderer.
  explicit CameraRenderer(const EmbreeScene& scene);

  // Renders the frame at time frame * Scene::frame_period_s with `theta`.
  // Throws ConfigError for invalid options or theta (Calibration::Validate).
  CameraFrame Render(int frame, const Calibration& theta, const CameraRenderOptions& options) const;
  // The same at an explicit time; `frame` only keys the random streams.
  CameraFrame RenderAt(double time_s, int frame, const Calibration& theta, const CameraRenderOptions& options) const;

  // Tile-level access (tests of order independence, distributed rendering):
  // tiles are numbered row-major over ceil(width / 32) x ceil(height / 32).
  static int NumTiles(const Calibration& theta);
  static CameraFrame Allocate(const Calibration& theta, const CameraRenderOptions& options);
  void RenderTiles(double time_s, int frame, const Calibration& theta, const CameraRenderOptions& options,
                   const std::vector<int>& tiles, CameraFrame* out) const;

  // Builds (or finds cached) the primary-ray table for theta's intrinsics;
  // rendering does this itself, so this only moves the cost (and lets the
  // bench time it apart from a frame).
  void PrepareRays(const Calibration& theta, bool corners) const { Rays(theta, corners); }

  // The pixel-centre primary rays in world coordinates, in the renderer's
  // packet order (for the Embree reference ceiling of bench.h).
  RayPackets CentrePackets(double time_s, const Calibration& theta) const;

 private:
  struct RayTable;
  // Unit camera-frame directions of the pixel centres (and, with `corners`,
  // of the pixel corners) for theta's intrinsics; the last table is cached.
  std::shared_ptr<const RayTable> Rays(const Calibration& theta, bool corners) const;

  const EmbreeScene* scene_;
  mutable std::mutex cache_mutex_;
  mutable std::shared_ptr<RayTable> cache_;  // rebuilt in place when unshared
};

}  // namespace calica
