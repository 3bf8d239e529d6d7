#include "core/calibration.h"

#include <cmath>
#include <sstream>

#include "core/random.h"

namespace calica {

namespace {
constexpr double kDegPerRad = 180.0 / M_PI;
}

std::optional<Eigen::Vector2d> Calibration::ProjectLidarPoint(const Eigen::Vector3d& point_in_lidar) const {
  const auto params = UsmParams();
  return ImgFromCam(CameraModelId::kUsm, params.data(), cam_from_lidar * point_in_lidar);
}

std::string Calibration::Validate() const {
  const double values[] = {f, xi, cx, cy, k[0], k[1], k[2], k[3]};
  for (double v : values)
    if (!std::isfinite(v)) return "non-finite intrinsic parameter";
  if (!cam_from_lidar.rotation.coeffs().allFinite() || !cam_from_lidar.translation.allFinite())
    return "non-finite cam_from_lidar";
  if (std::abs(cam_from_lidar.rotation.norm() - 1.0) > 1e-6) return "cam_from_lidar quaternion is not unit";
  if (!(f > 0)) return "f must be > 0";
  if (xi < 0) return "xi must be >= 0";
  if (width <= 0 || height <= 0) return "image size must be positive";
  return "";
}

Calibration ApplyCorrection(const Calibration& believed, const Correction& c) {
  Calibration out = believed;
  out.f = believed.f + c.df;
  out.xi = believed.xi + c.dxi;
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
  return out;
}

}  // namespace calica
