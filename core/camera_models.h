// Camera models: one table (CALICA_CAMERA_MODEL_CASES, in the manner of
// COLMAP's CAMERA_MODEL_CASES) that every run-time dispatch expands.
//
// Pixel convention: the centre of the top-left pixel is (0, 0) (OpenCV).
// Camera frame: x right, y down, z forward. Every model's parameter vector
// starts with [f, cx, cy] (one focal length: fx = fy = f, no skew), so that
// Calibration's named f, cx, cy mean the same for every model.
//
// Every function here either returns a finite value or "no value"; no NaN
// ever leaves this file. `Project` is templated so that it runs with
// ceres::Jet for automatic differentiation (validity tests use the scalar
// part of a Jet).
//
// Adding a camera model (one table row + one test):
//  1. core/camera_models.h: an enumerator in CameraModelId, a struct with
//     kId, kName, kNumParams (<= kMaxCameraParams), kParamsInfo, kHasXi,
//     kNumDistortion (<= 4, stored in Calibration::k), kDistortionInfo and a
//     templated Project(params, point, uv), and its row in
//     CALICA_CAMERA_MODEL_CASES.
//  2. core/camera_models.cc: the model's Unproject (CamFromImg) and
//     Jacobians (ImgFromCamWithJacobians) definitions.
//  3. tests/core/camera_model_harness_test.cc: a traits struct (an OpenCV
//     reference projection where one exists, parameter and point samplers,
//     the validity boundary) added to the typed test's type list.
//  Everything else goes through the table: Calibration::Params / SetParams /
//  Validate, calib JSON ("model": kName), the scene YAML's camera.model, the
//  renderer, the checkerboard scene, ImageSpaceErrors and the Ceres
//  checkerboard baseline. Optional: an OpenCV cross-check in
//  validation/checkerboard.cc (CrossCheckWithOpenCv), which otherwise says
//  "no OpenCV reference". The edge refinement (calica/refine/refine.cc) and the
//  net (CaLiCaNet) are USM only and refuse other models.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace calica {

// Numbers are stable (they never appear in files: names do).
enum class CameraModelId { kUsm = 1, kPinholeRadtan = 2, kKannalaBrandt = 3 };

// The longest parameter vector of the table.
inline constexpr int kMaxCameraParams = 8;
using CameraParams = std::array<double, kMaxCameraParams>;

// The scalar part of a double or a ceres::Jet (used for validity tests,
// which are not differentiated).
inline double ScalarPart(double x) { return x; }
template <typename J>
double ScalarPart(const J& j) {
  return j.a;
}

// OpenCV / Mei radial-tangential distortion of a normalised point m,
// k = [k1, k2, p1, p2]:
//   r^2 = mx^2 + my^2,  radial = 1 + k1 r^2 + k2 r^4
//   dx = mx radial + 2 p1 mx my + p2 (r^2 + 2 mx^2)
//   dy = my radial + p1 (r^2 + 2 my^2) + 2 p2 mx my
template <typename T>
void RadtanDistort(const T* k, const T& mx, const T& my, T* dx, T* dy) {
  const T r2 = mx * mx + my * my;
  const T radial = T(1) + k[0] * r2 + k[1] * r2 * r2;
  *dx = mx * radial + T(2) * k[2] * mx * my + k[3] * (r2 + T(2) * mx * mx);
  *dy = my * radial + k[2] * (r2 + T(2) * my * my) + T(2) * k[3] * mx * my;
}

// The radtan map is only injective while its radial part r (1 + k1 r^2 +
// k2 r^4) increases: this returns the squared radius s of its first fold
// (smallest s > 0 with 1 + 3 k1 s + 5 k2 s^2 = 0), +inf when there is none.
// Unprojection only answers on the branch |m|^2 < s.
double RadtanFoldRadius2(const double* k);

// Inverse of RadtanDistort by Newton iteration; nullopt if it does not
// converge to 1e-14 (normalised units) within the iteration budget, or if
// the solution lies beyond the fold (RadtanFoldRadius2).
std::optional<Eigen::Vector2d> RadtanUndistort(const double* k, const Eigen::Vector2d& distorted);

// Analytic Jacobians of ImgFromCam: d(uv)/d(point) (2x3) and d(uv)/d(params)
// (2 x NumParams, in `params` order).
struct ProjectionJacobians {
  Eigen::Vector2d uv;
  Eigen::Matrix<double, 2, 3> d_point;
  Eigen::Matrix<double, 2, Eigen::Dynamic> d_params;
};

// ---------------------------------------------------------------------------
// USM / Mei (the net's model; cv::omnidir):
//   params = [f, cx, cy, xi, k1, k2, p1, p2];  X = (x, y, z), d = |X|,
//   m  = (x, y) / (z + xi * d),  m' = radtan(m; k1, k2, p1, p2),
//   u  = f * m'_x + cx,   v = f * m'_y + cy.
// Projection is valid iff xi >= 0 and z > -w * d with w = xi (xi <= 1) else
// 1 / xi. Unprojection is valid iff xi <= 1 or r^2 <= 1 / (xi^2 - 1), r = |m|,
// and m lies inside the radtan fold. Pinhole is the USM with xi = 0.
struct UsmModel {
  static constexpr CameraModelId kId = CameraModelId::kUsm;
  static constexpr int kNumParams = 8;
  static constexpr const char* kName = "USM";
  static constexpr const char* kParamsInfo = "f, cx, cy, xi, k1, k2, p1, p2";
  static constexpr bool kHasXi = true;
  static constexpr int kNumDistortion = 4;
  static constexpr const char* kDistortionInfo = "k1 k2 p1 p2 (Mei radtan)";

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
    RadtanDistort(params + 4, mx, my, &dx, &dy);
    uv[0] = f * dx + params[1];
    uv[1] = f * dy + params[2];
    return true;
  }

  static std::optional<Eigen::Vector3d> Unproject(const double* params, const Eigen::Vector2d& uv);
  static bool Jacobians(const double* params, const Eigen::Vector3d& point_in_cam, ProjectionJacobians* out);
};

// ---------------------------------------------------------------------------
// Pinhole with radial-tangential distortion (cv::projectPoints with
// fx = fy = f, k3 = 0):
//   params = [f, cx, cy, k1, k2, p1, p2];  m = (x, y) / z,
//   m' = radtan(m; k1, k2, p1, p2),  u = f * m'_x + cx,  v = f * m'_y + cy.
// Valid iff z > 0 and |m|^2 < RadtanFoldRadius2(k) (beyond the fold two
// rays share a pixel: every pixel it answers unprojects to the point's ray).
struct PinholeRadtanModel {
  static constexpr CameraModelId kId = CameraModelId::kPinholeRadtan;
  static constexpr int kNumParams = 7;
  static constexpr const char* kName = "PINHOLE_RADTAN";
  static constexpr const char* kParamsInfo = "f, cx, cy, k1, k2, p1, p2";
  static constexpr bool kHasXi = false;
  static constexpr int kNumDistortion = 4;
  static constexpr const char* kDistortionInfo = "k1 k2 p1 p2 (OpenCV radtan, k3 = 0)";

  template <typename T>
  static bool Project(const T* params, const T* point_in_cam, T* uv) {
    const T& z = point_in_cam[2];
    if (!(z > T(0))) return false;
    const T mx = point_in_cam[0] / z;
    const T my = point_in_cam[1] / z;
    const double k[4] = {ScalarPart(params[3]), ScalarPart(params[4]), ScalarPart(params[5]), ScalarPart(params[6])};
    const double r2 = ScalarPart(mx * mx + my * my);
    if (!(r2 < RadtanFoldRadius2(k))) return false;
    T dx, dy;
    RadtanDistort(params + 3, mx, my, &dx, &dy);
    uv[0] = params[0] * dx + params[1];
    uv[1] = params[0] * dy + params[2];
    return true;
  }

  static std::optional<Eigen::Vector3d> Unproject(const double* params, const Eigen::Vector2d& uv);
  static bool Jacobians(const double* params, const Eigen::Vector3d& point_in_cam, ProjectionJacobians* out);
};

// The largest incidence angle a Kannala-Brandt lens images one to one: the
// first theta in (0, pi] where d theta_d / d theta = 1 + 3 k1 t^2 + 5 k2 t^4
// + 7 k3 t^6 + 9 k4 t^8 reaches 0, else pi. k = [k1, k2, k3, k4].
double KannalaBrandtMaxTheta(const double* k);

// ---------------------------------------------------------------------------
// Kannala-Brandt / equidistant fisheye (cv::fisheye with fx = fy = f, no skew):
//   params = [f, cx, cy, k1, k2, k3, k4];  theta = atan2(|(x, y)|, z),
//   theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//   m' = theta_d (x, y) / |(x, y)|,  u = f * m'_x + cx,  v = f * m'_y + cy.
// Valid iff theta < KannalaBrandtMaxTheta(k) (<= pi: behind the camera too,
// where cv::fisheye, which takes theta = atan(|(x, y)| / z), cannot go):
// there theta_d increases, so every pixel with |m'| < theta_d(theta_max)
// unprojects to exactly one ray.
struct KannalaBrandtModel {
  static constexpr CameraModelId kId = CameraModelId::kKannalaBrandt;
  static constexpr int kNumParams = 7;
  static constexpr const char* kName = "KANNALA_BRANDT";
  static constexpr const char* kParamsInfo = "f, cx, cy, k1, k2, k3, k4";
  static constexpr bool kHasXi = false;
  static constexpr int kNumDistortion = 4;
  static constexpr const char* kDistortionInfo = "k1 k2 k3 k4 (theta_d polynomial, cv::fisheye)";

  template <typename T>
  static bool Project(const T* params, const T* point_in_cam, T* uv) {
    using std::atan2;
    using std::sqrt;
    const T& x = point_in_cam[0];
    const T& y = point_in_cam[1];
    const T& z = point_in_cam[2];
    const T rho2 = x * x + y * y;
    T mx, my;
    // Near the axis theta_d / rho = 1 / z to a relative 1e-16 (theta^2 / 3
    // with theta < 1e-8): the pinhole form, which also keeps the Jet's
    // derivatives finite where sqrt(rho2) has none.
    if (ScalarPart(z) > 0 && ScalarPart(rho2) < 1e-16 * ScalarPart(z * z)) {
      mx = x / z;
      my = y / z;
    } else {
      if (!(ScalarPart(rho2) > 0)) return false;  // on the axis behind the camera (theta = pi) or X = 0
      const double k[4] = {ScalarPart(params[3]), ScalarPart(params[4]), ScalarPart(params[5]), ScalarPart(params[6])};
      const T rho = sqrt(rho2);
      const T theta = atan2(rho, z);
      if (!(ScalarPart(theta) < KannalaBrandtMaxTheta(k))) return false;
      const T t2 = theta * theta;
      const T theta_d = theta * (T(1) + t2 * (params[3] + t2 * (params[4] + t2 * (params[5] + t2 * params[6]))));
      mx = theta_d * x / rho;
      my = theta_d * y / rho;
    }
    uv[0] = params[0] * mx + params[1];
    uv[1] = params[0] * my + params[2];
    return true;
  }

  static std::optional<Eigen::Vector3d> Unproject(const double* params, const Eigen::Vector2d& uv);
  static bool Jacobians(const double* params, const Eigen::Vector3d& point_in_cam, ProjectionJacobians* out);
};

// ---------------------------------------------------------------------------
// The table. Every dispatch below (and Calibration's) expands it.

#define CALICA_CAMERA_MODEL_CASES          \
  CALICA_CAMERA_MODEL_CASE(UsmModel)           \
  CALICA_CAMERA_MODEL_CASE(PinholeRadtanModel) \
  CALICA_CAMERA_MODEL_CASE(KannalaBrandtModel)

#define CALICA_CAMERA_MODEL_CASE(Model)                                                          \
  static_assert(Model::kNumParams <= kMaxCameraParams, #Model ": too many parameters");            \
  static_assert(Model::kNumDistortion <= 4, #Model ": Calibration::k holds 4 coefficients");       \
  static_assert(Model::kNumParams == 3 + (Model::kHasXi ? 1 : 0) + Model::kNumDistortion,          \
                #Model ": params must be [f, cx, cy, (xi,) distortion]");
CALICA_CAMERA_MODEL_CASES
#undef CALICA_CAMERA_MODEL_CASE

// Every model of the table, in table order.
std::vector<CameraModelId> AllCameraModels();
// False for a value outside the table (a corrupt enum).
bool IsKnownCameraModel(CameraModelId id);
int CameraModelNumParams(CameraModelId id);
std::string CameraModelName(CameraModelId id);
bool CameraModelHasXi(CameraModelId id);
int CameraModelNumDistortion(CameraModelId id);
std::string CameraModelParamsInfo(CameraModelId id);
std::string CameraModelDistortionInfo(CameraModelId id);
// Returns std::nullopt for an unknown name.
std::optional<CameraModelId> CameraModelFromName(const std::string& name);
// "USM, PINHOLE_RADTAN, KANNALA_BRANDT" (for messages).
std::string CameraModelNames();

// The parameter vector of model `id` from the named quantities every theta
// carries: [f, cx, cy, (xi if the model has it), the model's distortion
// coefficients k[0..]]. `params` must hold CameraModelNumParams(id) values.
template <typename T>
void AssembleCameraParams(CameraModelId id, const T& f, const T& cx, const T& cy, const T& xi, const T* k, T* params) {
  bool has_xi = false;
  int nk = 0;
  switch (id) {
#define CALICA_CAMERA_MODEL_CASE(Model) \
  case Model::kId:                      \
    has_xi = Model::kHasXi;             \
    nk = Model::kNumDistortion;         \
    break;
    CALICA_CAMERA_MODEL_CASES
#undef CALICA_CAMERA_MODEL_CASE
  }
  params[0] = f;
  params[1] = cx;
  params[2] = cy;
  int o = 3;
  if (has_xi) params[o++] = xi;
  for (int i = 0; i < nk; ++i) params[o + i] = k[i];
}

// Model::Project of model `id` (templated: ceres::Jet runs through it).
template <typename T>
bool ProjectWith(CameraModelId id, const T* params, const T* point_in_cam, T* uv) {
  switch (id) {
#define CALICA_CAMERA_MODEL_CASE(Model) \
  case Model::kId:                      \
    return Model::Project(params, point_in_cam, uv);
    CALICA_CAMERA_MODEL_CASES
#undef CALICA_CAMERA_MODEL_CASE
  }
  return false;
}

// Pixel of a point in the camera frame; nullopt outside the valid region.
std::optional<Eigen::Vector2d> ImgFromCam(CameraModelId id, const double* params,
                                          const Eigen::Vector3d& point_in_cam);

// Unit ray direction (camera frame) of a pixel; nullopt outside the valid
// region or when undistortion does not converge.
std::optional<Eigen::Vector3d> CamFromImg(CameraModelId id, const double* params,
                                          const Eigen::Vector2d& uv);

// ImgFromCam with its analytic Jacobians; nullopt where invalid.
std::optional<ProjectionJacobians> ImgFromCamWithJacobians(CameraModelId id, const double* params,
                                                           const Eigen::Vector3d& point_in_cam);

// The analytic Jacobians alone (out->d_point, out->d_params; out->uv is not
// written) at a point where ImgFromCam answers, reusing out's storage (no
// allocation once out->d_params has the model's size); false where they are
// not finite.
bool CameraJacobiansAt(CameraModelId id, const double* params, const Eigen::Vector3d& point_in_cam,
                       ProjectionJacobians* out);

}  // namespace calica
