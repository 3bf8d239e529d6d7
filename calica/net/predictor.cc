#include "calica/net/predictor.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "calica/net/data.h"
#include "calica/net/weights.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/sha256.h"

namespace calica {
using namespace calica::net;

namespace {

// Frames handed over in memory have no file; errors name them so.
constexpr const char* kInMemory = "in-memory frame";

void CheckTheta(const Calibration& theta, const cv::Mat& image, const char* what) {
  if (theta.model != CameraModelId::kUsm)
    throw InputError(kInMemory, "", std::string(what) + " theta: camera model " + CameraModelName(theta.model) +
                                        ": CaLiCaNet predicts USM theta only");
  if (std::string e = theta.Validate(); !e.empty()) throw InputError(kInMemory, "", std::string(what) + " theta: " + e);
  if (image.cols != theta.width || image.rows != theta.height)
    throw InputError(kInMemory, "", "image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) + ", " +
                                        what + " theta says " + std::to_string(theta.width) + "x" +
                                        std::to_string(theta.height));
}

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

struct Predictor::Impl {
  std::string path, sha256;
  int threads = 2;
  CalicaNet model{nullptr};
  bool warmed_up = false;

  // The sample's believed theta is the one the depth image was built with.
  Prediction Run(const BaseFrame& base, const Sample& s, std::chrono::steady_clock::time_point t0) {
    const NetConfig& config = model->config();
    torch::NoGradGuard no_grad;
    const torch::Tensor rgb = s.rgb.unsqueeze(0), depth = s.depth.unsqueeze(0);
    if (!warmed_up) {  // kernel selection and allocations, untimed
      model->forward(rgb, depth);
      warmed_up = true;
    }
    const auto t1 = std::chrono::steady_clock::now();
    const Outputs out = model->forward(rgb, depth);
    Prediction p;
    p.believed = s.believed;
    // CorrectionFromOutputs keeps xi >= 0 (the USM's domain) at the
    // predicted centre magnification: xi_b + max(dxi, -xi_b) >= 0 exactly.
    p.correction = CorrectionFromOutputs(out, 0, s.believed, config);
    p.predicted = ApplyCorrection(s.believed, p.correction);
    p.predicts_intrinsics = config.model.predicts_intrinsics();
    p.predicts_extrinsics = config.model.predicts_extrinsics();
    SetSigmas(out, config, &p);
    const auto t2 = std::chrono::steady_clock::now();
    p.sift_keypoints = base.sift_keypoints;
    p.iou = base.iou;
    if (config.gates.enabled) {
      p.passed_sift = base.sift_keypoints >= config.gates.sift_min_keypoints;
      p.passed_iou = base.iou >= config.gates.iou_min;
    }
    p.prep_ms = Ms(t0, t1);
    p.net_ms = Ms(t1, t2);
    return p;
  }

  // predictor.h, "Uncertainty".
  static void SetSigmas(const Outputs& out, const NetConfig& config, Prediction* p) {
    // exp in the head's float32, as RESULT.json has always reported it.
    const torch::Tensor sig = torch::exp(0.5 * out.log_var[0]).to(torch::kDouble).cpu();
    const NetUncertaintyConfig& u = config.uncertainty;
    const double factor[4] = {u.scale, u.xi, u.rot, u.trans};
    const auto sigma = [&](int k) { return sig[k].item<double>() * factor[k]; };
    const DeviationRanges& r = config.labels.ranges;
    const Calibration& b = p->believed;
    p->sigma_ln_g = sigma(0) * config.labels.scale_range;
    p->sigma_xi = sigma(1) * r.xi;
    // Linearised along the net's own output, before the projection onto
    // xi >= 0: g of the unprojected prediction, f = g (1 + xi).
    const Calibration raw = ApplyCorrection(b, CorrectionFromOutputs(out, 0, b, config, /*project_xi=*/false));
    const double g = raw.f / (1.0 + raw.xi);
    const double a = raw.f * p->sigma_ln_g, c = g * p->sigma_xi;
    p->sigma_f_px = std::hypot(a, c);
    p->corr_f_xi = p->sigma_f_px > 0 ? c / p->sigma_f_px : 0.0;  // cov(f, xi) = g sigma_xi^2
    p->sigma_rot_rad = sigma(2) * r.rot_deg * M_PI / 180.0;
    p->sigma_trans_m = sigma(3) * r.trans_m;
  }
};

Predictor::Predictor(const std::string& model_path, int threads) : impl_(std::make_unique<Impl>()) {
  if (threads < 1) throw ConfigError("threads: must be >= 1, got " + std::to_string(threads));
  impl_->path = model_path;
  impl_->threads = threads;
  torch::set_num_threads(threads);
  impl_->sha256 = Sha256Hex(ReadFileBytes(model_path));
  impl_->model = LoadModel(model_path);
}

Predictor::~Predictor() = default;
Predictor::Predictor(Predictor&&) noexcept = default;
Predictor& Predictor::operator=(Predictor&&) noexcept = default;

Prediction Predictor::Predict(const cv::Mat& image_bgr, const LidarCloud& cloud_in_lidar,
                              const Calibration& believed) const {
  const auto t0 = std::chrono::steady_clock::now();
  CheckTheta(believed, image_bgr, "believed");
  const NetConfig& config = impl_->model->config();
  torch::NoGradGuard no_grad;
  const BaseFrame base = MakeBaseFrame(ToBgr8(image_bgr, kInMemory), CloudTensor(cloud_in_lidar), believed, config);
  return impl_->Run(base, MakeSample(base, Correction{}, config), t0);
}

Prediction Predictor::PredictSimulated(const cv::Mat& image_bgr, const LidarCloud& cloud_in_lidar,
                                       const Calibration& recorded, const Calibration& truth,
                                       const Calibration& believed) const {
  const auto t0 = std::chrono::steady_clock::now();
  CheckTheta(recorded, image_bgr, "recorded");
  CheckTheta(truth, image_bgr, "true");
  CheckTheta(believed, image_bgr, "believed");
  const NetConfig& config = impl_->model->config();
  torch::NoGradGuard no_grad;
  const torch::Tensor cloud = CloudTensor(cloud_in_lidar);
  BaseFrame base = MakeBaseFrame(ToBgr8(image_bgr, kInMemory), cloud, recorded, config);
  // MakeBaseFrame keeps the points the *recorded* camera can reach (plus a
  // margin), enough while believed = recorded; a believed theta with a wider
  // lens (larger xi or smaller f) sees more, so the whole cloud goes in
  // (RenderDepth drops what falls outside the image; same depth image when
  // believed = recorded).
  base.points_in_cam = TransformPoints(cloud, recorded.cam_from_lidar);
  return impl_->Run(base, MakeSampleBetween(base, truth, believed, config), t0);
}

const NetConfig& Predictor::config() const { return impl_->model->config(); }
const NetGateConfig& Predictor::gates() const { return impl_->model->config().gates; }
const DeviationRanges& Predictor::label_ranges() const { return impl_->model->config().labels.ranges; }
const std::string& Predictor::model_path() const { return impl_->path; }
const std::string& Predictor::model_sha256() const { return impl_->sha256; }
int Predictor::threads() const { return impl_->threads; }

}  // namespace calica
