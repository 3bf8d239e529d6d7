// Camera models as a small table (in the manner of COLMAP's sensor/models.h).
//
// Pixel convention: the centre of the top-left pixel is (0, 0) (OpenCV).
// Camera frame: x right, y down, z forward.
//
// Unified Spherical Model (Mei / USM), the model of DESIGN.md and of
// cv::omnidir:  X = (x, y, z), d = |X|,
//   m  = (x, y) / (z + xi * d)
//   m' = radtan(m; k1, k2, p1, p2)         (OpenCV/Mei radial-tangential)
//   u  = f * m'_x + cx,   v = f * m'_y + cy
// Projection is valid iff z > -w * d with w = xi (xi <= 1) else 1 / xi.
// Unprojection is valid iff xi <= 1 or r^2 <= 1 / (xi^2 - 1), r = |m|.
// Pinhole is the USM with xi = 0 and no distortion.
//
// Every function here either returns a finite value or "no value"; no NaN
// ever leaves this file. `Project` is templated so that it runs with
// ceres::Jet for automatic differentiation.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace calica {

enum class CameraModelId { kPinhole = 0, kUsm = 1 };

// Pinhole: params = [f, cx, cy].
struct PinholeModel {
  static constexpr CameraModelId kId = CameraModelId::kPinhole;
  static constexpr int kNumParams = 3;
  static constexpr const char* kName = "PINHOLE";
  static constexpr const char* kParamsInfo = "f, cx, cy";

  template <typename T>
  static bool Project(const T* params, const T* point_in_cam, T* uv) {
    const T& z = point_in_cam[2];
    if (!(z > T(0))) return false;
    uv[0] = params[0] * point_in_cam[0] / z + params[1];
    uv[1] = params[0] * point_in_cam[1] / z + params[2];
    return true;
  }
};

// USM / Mei: params = [f, cx, cy, xi, k1, k2, p1, p2].
struct UsmModel {
  static constexpr CameraModelId kId = CameraModelId::kUsm;
  static constexpr int kNumParams = 8;
  static constexpr const char* kName = "USM";
  static constexpr const char* kParamsInfo = "f, cx, cy, xi, k1, k2, p1, p2";

  // Validity of a point for projection: z > -w * d, w = xi (xi <= 1) or 1/xi.
  template <typename T>
  static bool IsProjectable(const T& xi, const T* point_in_cam) {
    using std::sqrt;
    const T& x = point_in_cam[0];
    const T& y = point_in_cam[1];
    const T& z = point_in_cam[2];
    const T d2 = x * x + y * y + z * z;
    if (!(d2 > T(0))) return false;
    const T d = sqrt(d2);
    const T w = xi <= T(1) ? xi : T(1) / xi;
    return z > -w * d;
  }

  template <typename T>
  static bool Project(const T* params, const T* point_in_cam, T* uv) {
    using std::sqrt;
    const T& f = params[0];
    const T& xi = params[3];
    if (xi < T(0) || !IsProjectable(xi, point_in_cam)) return false;
    const T& x = point_in_cam[0];
    const T& y = point_in_cam[1];
    const T& z = point_in_cam[2];
    const T d = sqrt(x * x + y * y + z * z);
    const T den = z + xi * d;  // > 0 whenever IsProjectable holds.
    if (!(den > T(0))) return false;
    const T mx = x / den;
    const T my = y / den;
    T dx, dy;
    Distort(params + 4, mx, my, &dx, &dy);
    uv[0] = f * dx + params[1];
    uv[1] = f * dy + params[2];
    return true;
  }

  // Mei radial-tangential distortion, as cv::omnidir: k = [k1, k2, p1, p2].
  template <typename T>
  static void Distort(const T* k, const T& mx, const T& my, T* dx, T* dy) {
    const T r2 = mx * mx + my * my;
    const T radial = T(1) + k[0] * r2 + k[1] * r2 * r2;
    *dx = mx * radial + T(2) * k[2] * mx * my + k[3] * (r2 + T(2) * mx * mx);
    *dy = my * radial + k[2] * (r2 + T(2) * my * my) + T(2) * k[3] * mx * my;
  }
};

// ---------------------------------------------------------------------------
// Run-time dispatch over the table.

int CameraModelNumParams(CameraModelId id);
std::string CameraModelName(CameraModelId id);
// Returns std::nullopt for an unknown name.
std::optional<CameraModelId> CameraModelFromName(const std::string& name);

// Pixel of a point in the camera frame; nullopt outside the valid region.
std::optional<Eigen::Vector2d> ImgFromCam(CameraModelId id, const double* params,
                                          const Eigen::Vector3d& point_in_cam);

// Unit ray direction (camera frame) of a pixel; nullopt outside the valid
// region or when undistortion does not converge.
std::optional<Eigen::Vector3d> CamFromImg(CameraModelId id, const double* params,
                                          const Eigen::Vector2d& uv);

// Analytic Jacobians of ImgFromCam: d(uv)/d(point) (2x3) and d(uv)/d(params)
// (2 x NumParams, row-major in `params` order). nullopt where invalid.
struct ProjectionJacobians {
  Eigen::Vector2d uv;
  Eigen::Matrix<double, 2, 3> d_point;
  Eigen::Matrix<double, 2, Eigen::Dynamic> d_params;
};
std::optional<ProjectionJacobians> ImgFromCamWithJacobians(CameraModelId id, const double* params,
                                                           const Eigen::Vector3d& point_in_cam);

// The radtan map is only injective while its radial part r (1 + k1 r^2 +
// k2 r^4) increases: this returns the squared radius s of its first fold
// (smallest s > 0 with 1 + 3 k1 s + 5 k2 s^2 = 0), +inf when there is none.
// Unprojection only answers on the branch |m|^2 < s.
double UsmFoldRadius2(const double* k);

// Inverse of UsmModel::Distort by Newton iteration; nullopt if it does not
// converge to 1e-14 (normalised units) within the iteration budget, or if
// the solution lies beyond the fold (UsmFoldRadius2).
std::optional<Eigen::Vector2d> UsmUndistort(const double* k, const Eigen::Vector2d& distorted);

}  // namespace calica
