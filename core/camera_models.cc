#include "core/camera_models.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/units.h"

namespace calica {

std::vector<CameraModelId> AllCameraModels() {
  return {
#define CALICA_CAMERA_MODEL_CASE(Model) Model::kId,
      CALICA_CAMERA_MODEL_CASES
#undef CALICA_CAMERA_MODEL_CASE
  };
}

bool IsKnownCameraModel(CameraModelId id) {
  switch (id) {
#define CALICA_CAMERA_MODEL_CASE(Model) \
  case Model::kId:                      \
    return true;
    CALICA_CAMERA_MODEL_CASES
#undef CALICA_CAMERA_MODEL_CASE
  }
  return false;
}

// One accessor per table column: CALICA_COLUMN names the column.
#define CALICA_CAMERA_MODEL_COLUMN(Function, Type, fallback) \
  Type Function(CameraModelId id) {                         \
    switch (id) { CALICA_CAMERA_MODEL_CASES }               \
    return fallback;                                        \
  }
#define CALICA_CAMERA_MODEL_CASE(Model) \
  case Model::kId:                      \
    return Model::CALICA_COLUMN;

#define CALICA_COLUMN kNumParams
CALICA_CAMERA_MODEL_COLUMN(CameraModelNumParams, int, 0)
#undef CALICA_COLUMN
#define CALICA_COLUMN kName
CALICA_CAMERA_MODEL_COLUMN(CameraModelName, std::string, "UNKNOWN")
#undef CALICA_COLUMN
#define CALICA_COLUMN kHasXi
CALICA_CAMERA_MODEL_COLUMN(CameraModelHasXi, bool, false)
#undef CALICA_COLUMN
#define CALICA_COLUMN kNumDistortion
CALICA_CAMERA_MODEL_COLUMN(CameraModelNumDistortion, int, 0)
#undef CALICA_COLUMN
#define CALICA_COLUMN kParamsInfo
CALICA_CAMERA_MODEL_COLUMN(CameraModelParamsInfo, std::string, "")
#undef CALICA_COLUMN
#define CALICA_COLUMN kDistortionInfo
CALICA_CAMERA_MODEL_COLUMN(CameraModelDistortionInfo, std::string, "")
#undef CALICA_COLUMN
#undef CALICA_CAMERA_MODEL_CASE
#undef CALICA_CAMERA_MODEL_COLUMN

std::optional<CameraModelId> CameraModelFromName(const std::string& name) {
#define CALICA_CAMERA_MODEL_CASE(Model) \
  if (name == Model::kName) return Model::kId;
  CALICA_CAMERA_MODEL_CASES
#undef CALICA_CAMERA_MODEL_CASE
  return std::nullopt;
}

std::string CameraModelNames() {
  std::string out;
  for (CameraModelId id : AllCameraModels()) out += (out.empty() ? "" : ", ") + CameraModelName(id);
  return out;
}

namespace {

bool AllFinite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// Lifts an undistorted normalised point m to the unit sphere (Mei):
//   X = (eta m, eta - xi), eta = (xi + sqrt(1 + (1 - xi^2) r^2)) / (r^2 + 1).
std::optional<Eigen::Vector3d> UsmLift(double xi, const Eigen::Vector2d& m) {
  const double r2 = m.squaredNorm();
  const double disc = 1.0 + (1.0 - xi * xi) * r2;
  if (!(disc >= 0.0)) return std::nullopt;  // r^2 > 1 / (xi^2 - 1)
  const double eta = (xi + std::sqrt(disc)) / (r2 + 1.0);
  Eigen::Vector3d ray(eta * m.x(), eta * m.y(), eta - xi);
  const double n = ray.norm();
  if (!(n > 0.0) || !std::isfinite(n)) return std::nullopt;
  ray /= n;
  // The lifted point must lie in the projectable region, else it is not the
  // pre-image of this pixel (xi > 1 near the rim).
  if (!UsmModel::IsProjectable(xi, ray.data())) return std::nullopt;
  return ray;
}

// d(radtan)/dm (2x2) and d(radtan)/dk (2x4) at m, k = [k1, k2, p1, p2].
void RadtanJacobians(const double* k, double mx, double my, Eigen::Matrix2d* dd_dm, Eigen::Matrix<double, 2, 4>* dd_dk) {
  const double r2 = mx * mx + my * my;
  const double radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
  const double drad = 2.0 * (k[0] + 2.0 * k[1] * r2);  // d radial / d(m_i) = drad * m_i
  (*dd_dm)(0, 0) = radial + mx * mx * drad + 2.0 * k[2] * my + 6.0 * k[3] * mx;
  (*dd_dm)(0, 1) = mx * my * drad + 2.0 * k[2] * mx + 2.0 * k[3] * my;
  (*dd_dm)(1, 0) = (*dd_dm)(0, 1);
  (*dd_dm)(1, 1) = radial + my * my * drad + 6.0 * k[2] * my + 2.0 * k[3] * mx;
  if (dd_dk) {
    *dd_dk << mx * r2, mx * r2 * r2, 2.0 * mx * my, r2 + 2.0 * mx * mx,  //
        my * r2, my * r2 * r2, r2 + 2.0 * my * my, 2.0 * mx * my;
  }
}

// theta_d(theta) = theta (1 + k1 t^2 + k2 t^4 + k3 t^6 + k4 t^8) and its derivative.
double KbThetaD(const double* k, double t) {
  const double t2 = t * t;
  return t * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
}
double KbThetaDPrime(const double* k, double t) {
  const double t2 = t * t;
  return 1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])));
}

// p(s) = sum c[i] s^i, degree n.
double Poly(const double* c, int n, double s) {
  double v = c[n];
  for (int i = n - 1; i >= 0; --i) v = v * s + c[i];
  return v;
}

// The smallest root of p (degree n <= 4) in (a, b], +inf when none: the
// roots of p' split [a, b] into monotone pieces, each bisected to the last
// bit where p changes sign (exact isolation, no sampling step to miss).
double SmallestRootIn(const double* c, int n, double a, double b) {
  const double inf = std::numeric_limits<double>::infinity();
  while (n > 0 && c[n] == 0.0) --n;
  if (n == 0) return c[0] == 0.0 ? a : inf;
  std::vector<double> cuts = {a};
  if (n >= 2) {
    double d[4];
    for (int i = 1; i <= n; ++i) d[i - 1] = i * c[i];
    // Every root of p' in (a, b), in increasing order.
    double lo = a;
    for (;;) {
      const double r = SmallestRootIn(d, n - 1, lo, b);
      if (!(r < b) || r <= lo) break;
      cuts.push_back(r);
      lo = r;
    }
  }
  cuts.push_back(b);
  for (size_t i = 0; i + 1 < cuts.size(); ++i) {
    double lo = cuts[i], hi = cuts[i + 1];
    const double plo = Poly(c, n, lo), phi = Poly(c, n, hi);
    if (phi == 0.0 && hi > a) return hi;
    if ((plo > 0) == (phi > 0) || plo == 0.0) continue;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (!(mid > lo && mid < hi)) break;
      if ((Poly(c, n, mid) > 0) == (plo > 0)) lo = mid; else hi = mid;
    }
    return hi;
  }
  return inf;
}

}  // namespace

double RadtanFoldRadius2(const double* k) {
  const double a = 5.0 * k[1], b = 3.0 * k[0];
  double s = std::numeric_limits<double>::infinity();
  if (a == 0.0) {
    if (b < 0.0) s = -1.0 / b;
    return s;
  }
  const double disc = b * b - 4.0 * a;
  if (disc < 0.0) return s;
  const double sq = std::sqrt(disc);
  for (double root : {(-b - sq) / (2 * a), (-b + sq) / (2 * a)})
    if (root > 0.0) s = std::min(s, root);
  return s;
}

std::optional<Eigen::Vector2d> RadtanUndistort(const double* k, const Eigen::Vector2d& distorted) {
  if (k[0] == 0.0 && k[1] == 0.0 && k[2] == 0.0 && k[3] == 0.0) return distorted;
  // Hand-written rather than cv::undistortPoints: OpenCV's fixed-point
  // iteration stops at ~1e-6 and may land on the far branch of a folding
  // lens; we need 1e-9 rad and the inner branch.
  // 1) Radial-only guess: solve g(r) = r (1 + k1 r^2 + k2 r^4) = |distorted|
  //    on [0, r_fold), where g increases, by safeguarded Newton (bisection
  //    fallback).
  const double fold2 = RadtanFoldRadius2(k);
  const double rd = distorted.norm();
  Eigen::Vector2d m = distorted;
  if (rd > 0.0) {
    auto g = [k](double r) { const double s = r * r; return r * (1.0 + k[0] * s + k[1] * s * s); };
    auto dg = [k](double r) { const double s = r * r; return 1.0 + 3.0 * k[0] * s + 5.0 * k[1] * s * s; };
    double hi = std::isfinite(fold2) ? std::sqrt(fold2) : 1e3;
    if (!std::isfinite(fold2))
      while (g(hi) < rd && hi < 1e12) hi *= 2.0;
    double lo = 0.0, r = std::min(rd, hi);
    // Past the radial maximum (tangential terms can push a pixel there) the
    // guess is the fold itself; step 2 decides whether a solution exists.
    for (int it = 0; it < 200 && g(hi) >= rd; ++it) {
      const double e = g(r) - rd;
      if (e > 0) hi = r; else lo = r;
      const double d = dg(r);
      double next = d > 0 ? r - e / d : 0.5 * (lo + hi);
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      if (std::abs(next - r) <= 1e-16 * std::max(1.0, r)) { r = next; break; }
      r = next;
    }
    if (!(g(hi) >= rd)) r = hi * (1.0 - 1e-9);
    m = distorted * (r / rd);
  }
  // 2) Newton on the full radtan map (tangential terms), from that guess.
  Eigen::Matrix2d jac;
  for (int it = 0; it < 50; ++it) {
    double dx, dy;
    RadtanDistort(k, m.x(), m.y(), &dx, &dy);
    const Eigen::Vector2d e(dx - distorted.x(), dy - distorted.y());
    RadtanJacobians(k, m.x(), m.y(), &jac, nullptr);
    if (e.norm() < 1e-15) break;
    if (!(jac.determinant() > 1e-12)) return std::nullopt;  // at or beyond a fold
    m -= jac.inverse() * e;
    if (!m.allFinite()) return std::nullopt;
  }
  double dx, dy;
  RadtanDistort(k, m.x(), m.y(), &dx, &dy);
  if (!(Eigen::Vector2d(dx - distorted.x(), dy - distorted.y()).norm() < 1e-14)) return std::nullopt;
  if (!(m.squaredNorm() < fold2) || !(jac.determinant() > 0.0)) return std::nullopt;
  return m;
}

double KannalaBrandtMaxTheta(const double* k) {
  // Cache of the last lens per thread: the renderer and the projections of
  // one theta ask for the same k millions of times.
  thread_local std::array<double, 4> last_k = {0, 0, 0, 0};
  thread_local double last_theta = kPi;
  if (k[0] == last_k[0] && k[1] == last_k[1] && k[2] == last_k[2] && k[3] == last_k[3]) return last_theta;
  // d theta_d / d theta = p(s), s = theta^2: p(s) = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 + 9 k4 s^4.
  const double c[5] = {1.0, 3.0 * k[0], 5.0 * k[1], 7.0 * k[2], 9.0 * k[3]};
  double theta = kPi;
  if (!(k[0] >= 0 && k[1] >= 0 && k[2] >= 0 && k[3] >= 0)) {  // else p >= 1 everywhere
    const double s = SmallestRootIn(c, 4, 0.0, kPi * kPi);
    if (s < kPi * kPi) theta = std::sqrt(s);
  }
  last_k = {k[0], k[1], k[2], k[3]};
  last_theta = theta;
  return theta;
}

// ---------------------------------------------------------------------------
// Unprojections.

std::optional<Eigen::Vector3d> UsmModel::Unproject(const double* params, const Eigen::Vector2d& uv) {
  const Eigen::Vector2d md((uv.x() - params[1]) / params[0], (uv.y() - params[2]) / params[0]);
  const double xi = params[3];
  if (xi < 0.0) return std::nullopt;
  const auto m = RadtanUndistort(params + 4, md);
  if (!m) return std::nullopt;
  return UsmLift(xi, *m);
}

std::optional<Eigen::Vector3d> PinholeRadtanModel::Unproject(const double* params, const Eigen::Vector2d& uv) {
  const Eigen::Vector2d md((uv.x() - params[1]) / params[0], (uv.y() - params[2]) / params[0]);
  const auto m = RadtanUndistort(params + 3, md);
  if (!m || !(m->squaredNorm() < RadtanFoldRadius2(params + 3))) return std::nullopt;
  return Eigen::Vector3d(m->x(), m->y(), 1.0).normalized();
}

std::optional<Eigen::Vector3d> KannalaBrandtModel::Unproject(const double* params, const Eigen::Vector2d& uv) {
  const Eigen::Vector2d md((uv.x() - params[1]) / params[0], (uv.y() - params[2]) / params[0]);
  const double* k = params + 3;
  const double theta_d = md.norm();
  if (theta_d == 0.0) return Eigen::Vector3d(0, 0, 1);
  const double theta_max = KannalaBrandtMaxTheta(k);
  if (!(theta_d < KbThetaD(k, theta_max))) return std::nullopt;
  // theta_d(theta) increases on [0, theta_max): safeguarded Newton.
  double lo = 0.0, hi = theta_max, theta = std::min(theta_d, 0.5 * theta_max);
  for (int it = 0; it < 200; ++it) {
    const double e = KbThetaD(k, theta) - theta_d;
    if (e > 0) hi = theta; else lo = theta;
    const double d = KbThetaDPrime(k, theta);
    double next = d > 0 ? theta - e / d : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const bool done = std::abs(next - theta) <= 1e-16 * std::max(1.0, theta);
    theta = next;
    if (done) break;
  }
  if (!(std::abs(KbThetaD(k, theta) - theta_d) <= 1e-14 * std::max(1.0, theta_d)) || !(theta < theta_max))
    return std::nullopt;
  const double s = std::sin(theta) / theta_d;
  return Eigen::Vector3d(s * md.x(), s * md.y(), std::cos(theta)).normalized();
}

// ---------------------------------------------------------------------------
// Jacobians (out->uv already set by the caller).

namespace {

// The shared tail of the radtan models, uv = f * distort(m) + (cx, cy) with
// m = (mx, my) a function of the camera point (dm_dX): fills d_point and the
// columns f, cx, cy and k1 k2 p1 p2 (the model's last four parameters) of
// d_params (zero elsewhere, num_params wide); returns dd_dm, so a model's own
// parameters of m (the USM's xi) chain through f * dd_dm.
Eigen::Matrix2d RadtanStageJacobians(const double* k, double f, double mx, double my,
                                     const Eigen::Matrix<double, 2, 3>& dm_dX, int num_params,
                                     ProjectionJacobians* out) {
  Eigen::Matrix2d dd_dm;
  Eigen::Matrix<double, 2, 4> dd_dk;
  RadtanJacobians(k, mx, my, &dd_dm, &dd_dk);
  double dx, dy;
  RadtanDistort(k, mx, my, &dx, &dy);
  out->d_point = f * dd_dm * dm_dX;
  out->d_params.setZero(2, num_params);
  out->d_params.col(0) << dx, dy;
  out->d_params(0, 1) = 1.0;
  out->d_params(1, 2) = 1.0;
  out->d_params.rightCols<4>() = f * dd_dk;
  return dd_dm;
}

}  // namespace

bool UsmModel::Jacobians(const double* params, const Eigen::Vector3d& point_in_cam, ProjectionJacobians* out) {
  const double x = point_in_cam.x(), y = point_in_cam.y(), z = point_in_cam.z();
  const double f = params[0];
  const double xi = params[3];
  const double* k = params + 4;
  const double d = point_in_cam.norm();
  const double den = z + xi * d;
  const double mx = x / den, my = y / den;
  // d(den)/dX = e_z + xi * X / d
  const Eigen::RowVector3d dden(xi * x / d, xi * y / d, 1.0 + xi * z / d);
  Eigen::Matrix<double, 2, 3> dm_dX;
  dm_dX.row(0) = Eigen::RowVector3d(1.0 / den, 0.0, 0.0) - (mx / den) * dden;
  dm_dX.row(1) = Eigen::RowVector3d(0.0, 1.0 / den, 0.0) - (my / den) * dden;
  const Eigen::Vector2d dm_dxi(-mx * d / den, -my * d / den);
  const Eigen::Matrix2d dd_dm = RadtanStageJacobians(k, f, mx, my, dm_dX, kNumParams, out);
  out->d_params.col(3) = f * dd_dm * dm_dxi;
  return true;
}

bool PinholeRadtanModel::Jacobians(const double* params, const Eigen::Vector3d& point_in_cam, ProjectionJacobians* out) {
  const double x = point_in_cam.x(), y = point_in_cam.y(), z = point_in_cam.z();
  const double f = params[0];
  const double* k = params + 3;
  const double mx = x / z, my = y / z;
  Eigen::Matrix<double, 2, 3> dm_dX;
  dm_dX << 1.0 / z, 0.0, -x / (z * z), 0.0, 1.0 / z, -y / (z * z);
  RadtanStageJacobians(k, f, mx, my, dm_dX, kNumParams, out);
  return true;
}

bool KannalaBrandtModel::Jacobians(const double* params, const Eigen::Vector3d& point_in_cam, ProjectionJacobians* out) {
  const double x = point_in_cam.x(), y = point_in_cam.y(), z = point_in_cam.z();
  const double f = params[0];
  const double* k = params + 3;
  const double rho2 = x * x + y * y;
  out->d_params.setZero(2, kNumParams);
  out->d_params(0, 1) = 1.0;
  out->d_params(1, 2) = 1.0;
  if (z > 0 && rho2 < 1e-16 * z * z) {  // Project's near-axis branch: the pinhole
    out->d_point << f / z, 0.0, -f * x / (z * z), 0.0, f / z, -f * y / (z * z);
    out->d_params.col(0) << x / z, y / z;
    return true;  // d/dk ~ f theta^3 < 1e-24 f
  }
  const double rho = std::sqrt(rho2), d2 = rho2 + z * z;
  const double theta = std::atan2(rho, z);
  const double theta_d = KbThetaD(k, theta), dtheta_d = KbThetaDPrime(k, theta);
  const Eigen::Vector2d dir(x / rho, y / rho);
  // d theta / dX = (z x / rho, z y / rho, -rho) / d^2;
  // d dir / dX = [[y^2, -x y, 0], [-x y, x^2, 0]] / rho^3.
  const Eigen::RowVector3d dtheta(z * x / (rho * d2), z * y / (rho * d2), -rho / d2);
  Eigen::Matrix<double, 2, 3> ddir;
  ddir << y * y, -x * y, 0.0, -x * y, x * x, 0.0;
  ddir /= rho * rho2;
  out->d_point = f * (dir * (dtheta_d * dtheta) + theta_d * ddir);
  out->d_params.col(0) = theta_d * dir;
  double tp = theta;  // theta^(2 i + 1) for i = 1..4
  const double t2 = theta * theta;
  for (int i = 0; i < 4; ++i) {
    tp *= t2;
    out->d_params.col(3 + i) = f * tp * dir;
  }
  return true;
}

// ---------------------------------------------------------------------------
// Dispatch.

std::optional<Eigen::Vector2d> ImgFromCam(CameraModelId id, const double* params,
                                          const Eigen::Vector3d& point_in_cam) {
  const int n = CameraModelNumParams(id);
  if (n == 0 || !AllFinite(params, n) || !point_in_cam.allFinite()) return std::nullopt;
  Eigen::Vector2d uv;
  if (!ProjectWith(id, params, point_in_cam.data(), uv.data()) || !uv.allFinite()) return std::nullopt;
  return uv;
}

std::optional<Eigen::Vector3d> CamFromImg(CameraModelId id, const double* params,
                                          const Eigen::Vector2d& uv) {
  const int n = CameraModelNumParams(id);
  if (n == 0 || !AllFinite(params, n) || !uv.allFinite() || !(params[0] > 0.0)) return std::nullopt;
  std::optional<Eigen::Vector3d> ray;
  switch (id) {
#define CALICA_CAMERA_MODEL_CASE(Model) \
  case Model::kId:                      \
    ray = Model::Unproject(params, uv); \
    break;
    CALICA_CAMERA_MODEL_CASES
#undef CALICA_CAMERA_MODEL_CASE
  }
  if (ray && !ray->allFinite()) return std::nullopt;
  return ray;
}

std::optional<ProjectionJacobians> ImgFromCamWithJacobians(CameraModelId id, const double* params,
                                                           const Eigen::Vector3d& point_in_cam) {
  const auto uv = ImgFromCam(id, params, point_in_cam);
  if (!uv) return std::nullopt;
  ProjectionJacobians out;
  out.uv = *uv;
  if (!CameraJacobiansAt(id, params, point_in_cam, &out)) return std::nullopt;
  return out;
}

bool CameraJacobiansAt(CameraModelId id, const double* params, const Eigen::Vector3d& point_in_cam,
                       ProjectionJacobians* out) {
  bool ok = false;
  switch (id) {
#define CALICA_CAMERA_MODEL_CASE(Model)                 \
  case Model::kId:                                      \
    ok = Model::Jacobians(params, point_in_cam, out);   \
    break;
    CALICA_CAMERA_MODEL_CASES
#undef CALICA_CAMERA_MODEL_CASE
  }
  return ok && out->d_point.allFinite() && out->d_params.allFinite();
}

}  // namespace calica
