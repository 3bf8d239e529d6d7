#include "core/calibration.h"

#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/random.h"
#include "core/units.h"

namespace calica {

CameraParams Calibration::Params() const {
  CameraParams p{};
  AssembleCameraParams(model, f, cx, cy, xi, k.data(), p.data());
  return p;
}

void Calibration::SetParams(const double* params) {
  f = params[0];
  cx = params[1];
  cy = params[2];
  int o = 3;
  if (CameraModelHasXi(model)) xi = params[o++];
  const int nk = CameraModelNumDistortion(model);
  for (int i = 0; i < nk; ++i) k[i] = params[o + i];
}

std::array<double, UsmModel::kNumParams> Calibration::UsmParams() const {
  CALICA_CHECK(model == CameraModelId::kUsm);
  return {f, cx, cy, xi, k[0], k[1], k[2], k[3]};
}

std::optional<Eigen::Vector2d> Calibration::ProjectLidarPoint(const Eigen::Vector3d& point_in_lidar) const {
  const CameraParams params = Params();
  return ImgFromCam(model, params.data(), cam_from_lidar * point_in_lidar);
}

std::string Calibration::Validate() const {
  if (!IsKnownCameraModel(model)) return "unknown camera model";
  const double values[] = {f, xi, cx, cy, k[0], k[1], k[2], k[3]};
  for (double v : values)
    if (!std::isfinite(v)) return "non-finite intrinsic parameter";
  if (!cam_from_lidar.rotation.coeffs().allFinite() || !cam_from_lidar.translation.allFinite())
    return "non-finite cam_from_lidar";
  if (std::abs(cam_from_lidar.rotation.norm() - 1.0) > 1e-6) return "cam_from_lidar quaternion is not unit";
  if (!(f > 0)) return "f must be > 0";
  const auto bound = [](const char* what, double b) {
    std::ostringstream s;
    s << what << " must be <= " << b;
    return s.str();
  };
  if (f > kMaxFocalPx) return bound("f [px]", kMaxFocalPx);
  if (CameraModelHasXi(model)) {
    if (xi < 0) return "xi must be >= 0";
    if (xi > kMaxXi) return bound("xi", kMaxXi);
  } else if (xi != 0) {
    return "xi must be 0 for camera model " + CameraModelName(model) + " (only USM has xi)";
  }
  for (int i = CameraModelNumDistortion(model); i < 4; ++i)
    if (k[i] != 0) return "k[" + std::to_string(i) + "] must be 0 for camera model " + CameraModelName(model);
  if (width <= 0 || height <= 0) return "image size must be positive";
  if (width > kMaxImageSidePx || height > kMaxImageSidePx) return bound("image sides [px]", kMaxImageSidePx);
  return "";
}

Calibration ApplyCorrection(const Calibration& believed, const Correction& c) {
  Calibration out = believed;
  out.f = believed.f + c.df;
  if (CameraModelHasXi(believed.model)) out.xi = believed.xi + c.dxi;
  out.cam_from_lidar = c.delta * believed.cam_from_lidar;
  return out;
}

Correction CorrectionBetween(const Calibration& believed, const Calibration& truth) {
  Correction c;
  c.df = truth.f - believed.f;
  c.dxi = truth.xi - believed.xi;
  c.delta = truth.cam_from_lidar * believed.cam_from_lidar.Inverse();
  return c;
}

std::string DeviationRanges::Check() const {
  const double v[] = {f_px, xi, rot_deg, trans_m};
  for (double x : v)
    if (!std::isfinite(x) || x < 0) return "deviation ranges must be finite and >= 0";
  if (rot_deg > 90) return "rot_deg must be <= 90";
  return "";
}

Correction SampleDeviation(const DeviationRanges& r, uint64_t key) {
  RandomStream rng(key);
  Correction c;
  c.df = rng.Uniform(-r.f_px, r.f_px);
  c.dxi = rng.Uniform(-r.xi, r.xi);
  Eigen::Vector3d euler, t;
  for (int i = 0; i < 3; ++i) euler[i] = rng.Uniform(-r.rot_deg, r.rot_deg) / kDegPerRad;
  for (int i = 0; i < 3; ++i) t[i] = rng.Uniform(-r.trans_m, r.trans_m);
  c.delta = Rigid3d(QuaternionFromEulerXYZ(euler), t);
  return c;
}

void ImageSpaceErrors(const Calibration& predicted, const Calibration& truth, double* field_rms_px,
                      double* overlay_rms_px) {
  constexpr int kCols = 33, kRows = 13;
  const CameraParams true_params = truth.Params();
  const CameraParams pred_params = predicted.Params();
  const Rigid3d lidar_from_cam = truth.cam_from_lidar.Inverse();
  double field_ss = 0, overlay_ss = 0;
  int field_n = 0, overlay_n = 0;
  for (int j = 0; j < kRows; ++j) {
    for (int i = 0; i < kCols; ++i) {
      const Eigen::Vector2d uv(i * (truth.width - 1.0) / (kCols - 1), j * (truth.height - 1.0) / (kRows - 1));
      const std::optional<Eigen::Vector3d> ray = CamFromImg(truth.model, true_params.data(), uv);
      if (!ray) continue;
      if (const auto p = ImgFromCam(predicted.model, pred_params.data(), *ray)) {
        field_ss += (*p - uv).squaredNorm();
        ++field_n;
      }
      if (!overlay_rms_px) continue;
      for (double range_m : {10.0, 30.0}) {
        if (const auto p = predicted.ProjectLidarPoint(lidar_from_cam * (range_m * *ray))) {
          overlay_ss += (*p - uv).squaredNorm();
          ++overlay_n;
        }
      }
    }
  }
  const double diagonal = std::hypot(double(truth.width), double(truth.height));
  *field_rms_px = field_n ? std::sqrt(field_ss / field_n) : diagonal;
  if (overlay_rms_px) *overlay_rms_px = overlay_n ? std::sqrt(overlay_ss / overlay_n) : diagonal;
}

Correction SampleDeviationFrom(const DeviationRanges& r, double xi0, uint64_t key) {
  Correction c = SampleDeviation(r, key);
  if (xi0 + c.dxi < 0) c.dxi = -c.dxi;
  return c;
}

CalibrationErrors ComputeErrors(const Calibration& predicted, const Calibration& truth) {
  const Rigid3d e = predicted.cam_from_lidar * truth.cam_from_lidar.Inverse();
  CalibrationErrors out;
  out.rot_geodesic_deg = RotationAngle(e.rotation) * kDegPerRad;
  out.rot_axis_deg = EulerXYZFromQuaternion(e.rotation).cwiseAbs() * kDegPerRad;
  out.rot_axis_mean_deg = out.rot_axis_deg.mean();
  out.trans_axis_m = e.translation.cwiseAbs();
  out.trans_norm_m = e.translation.norm();
  out.trans_axis_mean_m = out.trans_axis_m.mean();
  out.f_err_px = std::abs(predicted.f - truth.f);
  out.xi_err = std::abs(predicted.xi - truth.xi);
  ImageSpaceErrors(predicted, truth, &out.field_rms_px, &out.overlay_rms_px);
  return out;
}

}  // namespace calica
