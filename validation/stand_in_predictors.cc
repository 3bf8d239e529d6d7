#include "validation/stand_in_predictors.h"

#include <cmath>

#include "core/error.h"
#include "core/random.h"
#include "core/units.h"

namespace calica {

PredictorKind PredictorKindFromName(const std::string& name) {
  if (name == "net") return PredictorKind::kNet;
  if (name == "none") return PredictorKind::kNone;
  if (name == "oracle") return PredictorKind::kOracle;
  throw ConfigError("--predictor: '" + name + "' is not one of: net, none, oracle");
}

const char* PredictorKindName(PredictorKind kind) {
  switch (kind) {
    case PredictorKind::kNet: return "net";
    case PredictorKind::kNone: return "none";
    case PredictorKind::kOracle: return "oracle";
  }
  return "?";
}

FramePredictor::FramePredictor(PredictorKind kind, const std::string& model_path, int threads, const OracleNoise& noise)
    : kind_(kind), noise_(noise) {
  if (kind == PredictorKind::kNet) net_ = std::make_unique<Predictor>(model_path, threads);
}

FramePredictor::~FramePredictor() = default;

DeviationRanges FramePredictor::label_ranges() const { return net_ ? net_->label_ranges() : DeviationRanges{}; }

nlohmann::ordered_json FramePredictor::ModelJson() const {
  if (net_) return {{"path", net_->model_path()}, {"sha256", net_->model_sha256()}};
  return {{"path", nullptr}, {"sha256", nullptr}, {"predictor", PredictorKindName(kind_)}};
}

Prediction FramePredictor::Predict(const cv::Mat& bgr, const LidarCloud& cloud, const Calibration& believed,
                                   const Calibration& truth, const Calibration* recorded, uint64_t seed,
                                   uint64_t frame) const {
  if (net_) return recorded ? net_->PredictSimulated(bgr, cloud, *recorded, truth, believed) : net_->Predict(bgr, cloud, believed);
  Prediction p;
  p.believed = believed;
  if (kind_ == PredictorKind::kOracle) {
    p.correction = CorrectionBetween(believed, truth);
    RandomStream rng(seed, frame, 0, "oracle");
    p.correction.df += noise_.f_px * rng.Normal();
    p.correction.dxi += noise_.xi * rng.Normal();
    Eigen::Vector3d w, v;
    for (int k = 0; k < 3; ++k) w[k] = noise_.rot_deg * kRadPerDeg * rng.Normal();
    for (int k = 0; k < 3; ++k) v[k] = noise_.trans_m * rng.Normal();
    p.correction.delta = Rigid3d(QuaternionFromRotationVector(w), v) * p.correction.delta;
    if (believed.xi + p.correction.dxi < 0) p.correction.dxi = -believed.xi;  // xi >= 0, as the net's output
  }
  p.predicted = ApplyCorrection(believed, p.correction);
  // Stand-ins are as sure of themselves as the oracle's noise.
  p.sigma_f_px = noise_.f_px;
  p.sigma_xi = noise_.xi;
  p.sigma_ln_g = noise_.f_px / believed.f;
  p.sigma_rot_rad = std::sqrt(3.0) * noise_.rot_deg * kRadPerDeg;
  p.sigma_trans_m = noise_.trans_m;
  return p;
}

}  // namespace calica
