// The predictor a validation run asks for each frame: the model under test
// (kNet), or one of two debugging stand-ins that need no model:
//   kNone    predicts "no correction" (a broken model: the belief never moves);
//   kOracle  predicts the exact correction plus Gaussian noise of the given
//            1-sigma per axis from RandomStream(seed, frame, 0, "oracle").
// Stand-ins report the oracle's noise as their sigmas. Only built with
// CALICA_BUILD_NET (the predictor lives in calica_net).
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>

#include "calica/net/predictor.h"
#include "core/calibration.h"
#include "core/point_cloud_io.h"

namespace calica {

enum class PredictorKind { kNet, kNone, kOracle };
// "net", "none", "oracle"; ConfigError naming --predictor otherwise.
PredictorKind PredictorKindFromName(const std::string& name);
const char* PredictorKindName(PredictorKind kind);

// kOracle noise, 1-sigma per axis (about the paper's single-pass errors).
struct OracleNoise {
  double f_px = 4.0, xi = 0.01, rot_deg = 0.15, trans_m = 0.05;
};

class FramePredictor {
 public:
  // kNet loads `model_path` (InputError naming it) with `threads` libtorch threads.
  FramePredictor(PredictorKind kind, const std::string& model_path, int threads, const OracleNoise& noise);
  ~FramePredictor();

  // The model's label ranges (KITTI deviations); the default ranges for a stand-in.
  DeviationRanges label_ranges() const;
  // report.json "model": {path, sha256} of the model, or nulls and the stand-in's name.
  nlohmann::ordered_json ModelJson() const;

  // One frame seen through `believed`. `truth` only feeds the oracle;
  // `recorded` != nullptr: KITTI injection (Predictor::PredictSimulated).
  Prediction Predict(const cv::Mat& bgr, const LidarCloud& cloud, const Calibration& believed, const Calibration& truth,
                     const Calibration* recorded, uint64_t seed, uint64_t frame) const;

 private:
  PredictorKind kind_;
  OracleNoise noise_;
  std::unique_ptr<Predictor> net_;
};

}  // namespace calica
