// Single-pass CaLiCaNet inference on one in-memory frame (torch-free public
// header; the model lives behind a pimpl in predictor.cc).
//
// One call = what `calica calibrate` does per frame: build the network input
// (image scaled to the net resolution, the Lidar cloud projected as a depth
// image with the *believed* theta), one forward pass, the correction scaled
// back to physical units, the depth gates (SIFT key points, IoU of the Lidar
// coverage with the image) and the predicted uncertainty.
//
// The Prediction it returns, with its uncertainty: calica/tracker/prediction.h.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "calica/net/config.h"
#include "calica/tracker/prediction.h"
#include "core/calibration.h"
#include "core/point_cloud_io.h"

namespace calica {

class Predictor {
 public:
  // Not thread-safe: one Predictor per thread (libtorch threads inside).
  // Loads a CaLiCaNet safetensors file (InputError naming the file when it is
  // missing, truncated, corrupt or holds a bad config). `threads` sets
  // libtorch's intra-op thread count (process-wide; ConfigError if < 1).
  explicit Predictor(const std::string& model_path, int threads = 2);
  ~Predictor();
  Predictor(Predictor&&) noexcept;
  Predictor& operator=(Predictor&&) noexcept;

  // A frame as recorded: image_bgr (8-bit, 1/3/4 channels, the size of
  // `believed`) taken by the true camera, the cloud in the Lidar frame, seen
  // through `believed`. InputError (path "in-memory frame") for another image
  // type or size, or a theta failing Calibration::Validate().
  Prediction Predict(const cv::Mat& image_bgr, const LidarCloud& cloud_in_lidar, const Calibration& believed) const;

  // A real frame recorded with `recorded` made to look as if the true theta
  // were `truth` (the label generation of training, used for KITTI with an
  // injected deviation): the image is re-distorted from recorded's to truth's
  // f, xi; the Lidar frame is re-labelled so that truth.cam_from_lidar holds;
  // the depth image is built with `believed` from the whole cloud. With
  // believed == recorded this is `calica calibrate --inject-seed`'s input.
  // The gates are measured on the recorded frame (as the training data
  // build does).
  Prediction PredictSimulated(const cv::Mat& image_bgr, const LidarCloud& cloud_in_lidar, const Calibration& recorded,
                              const Calibration& truth, const Calibration& believed) const;

  const NetConfig& config() const;              // the model's (embedded in the file)
  const NetGateConfig& gates() const;           // config().gates
  const DeviationRanges& label_ranges() const;  // config().labels.ranges: the training ranges
  const std::string& model_path() const;
  const std::string& model_sha256() const;      // of the file's bytes, lower-case hex
  int threads() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace calica
