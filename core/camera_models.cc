#include "core/camera_models.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace calica {

int CameraModelNumParams(CameraModelId id) {
  switch (id) {
    case CameraModelId::kPinhole: return PinholeModel::kNumParams;
    case CameraModelId::kUsm: return UsmModel::kNumParams;
  }
  return 0;
}

std::string CameraModelName(CameraModelId id) {
  switch (id) {
    case CameraModelId::kPinhole: return PinholeModel::kName;
    case CameraModelId::kUsm: return UsmModel::kName;
  }
  return "UNKNOWN";
}

std::optional<CameraModelId> CameraModelFromName(const std::string& name) {
  if (name == PinholeModel::kName) return CameraModelId::kPinhole;
  if (name == UsmModel::kName) return CameraModelId::kUsm;
  return std::nullopt;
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

}  // namespace

std::optional<Eigen::Vector2d> ImgFromCam(CameraModelId id, const double* params,
                                          const Eigen::Vector3d& point_in_cam) {
  const int n = CameraModelNumParams(id);
  if (!AllFinite(params, n) || !point_in_cam.allFinite()) return std::nullopt;
  Eigen::Vector2d uv;
  bool ok = false;
  switch (id) {
    case CameraModelId::kPinhole: ok = PinholeModel::Project(params, point_in_cam.data(), uv.data()); break;
    case CameraModelId::kUsm: ok = UsmModel::Project(params, point_in_cam.data(), uv.data()); break;
  }
  if (!ok || !uv.allFinite()) return std::nullopt;
  return uv;
}

double UsmFoldRadius2(const double* k) {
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

std::optional<Eigen::Vector2d> UsmUndistort(const double* k, const Eigen::Vector2d& distorted) {
  if (k[0] == 0.0 && k[1] == 0.0 && k[2] == 0.0 && k[3] == 0.0) return distorted;
  // Hand-written rather than cv::undistortPoints: OpenCV's fixed-point
  // iteration stops at ~1e-6 and may land on the far branch of a folding
  // lens; we need 1e-9 rad and the inner branch.
  // 1) Radial-only guess: solve g(r) = r (1 + k1 r^2 + k2 r^4) = |distorted|
  //    on [0, r_fold), where g increases, by safeguarded Newton (bisection
  //    fallback).
  const double fold2 = UsmFoldRadius2(k);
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
    const double mx = m.x(), my = m.y();
    const double r2 = mx * mx + my * my;
    const double radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
    const double drad = 2.0 * (k[0] + 2.0 * k[1] * r2);  // d radial / d(m_i) = drad * m_i
    double dx, dy;
    UsmModel::Distort(k, mx, my, &dx, &dy);
    const Eigen::Vector2d e(dx - distorted.x(), dy - distorted.y());
    jac(0, 0) = radial + mx * mx * drad + 2.0 * k[2] * my + 6.0 * k[3] * mx;
    jac(0, 1) = mx * my * drad + 2.0 * k[2] * mx + 2.0 * k[3] * my;
    jac(1, 0) = jac(0, 1);
    jac(1, 1) = radial + my * my * drad + 6.0 * k[2] * my + 2.0 * k[3] * mx;
    if (e.norm() < 1e-15) break;
    if (!(jac.determinant() > 1e-12)) return std::nullopt;  // at or beyond a fold
    m -= jac.inverse() * e;
    if (!m.allFinite()) return std::nullopt;
  }
  double dx, dy;
  UsmModel::Distort(k, m.x(), m.y(), &dx, &dy);
  if (!(Eigen::Vector2d(dx - distorted.x(), dy - distorted.y()).norm() < 1e-14)) return std::nullopt;
  if (!(m.squaredNorm() < fold2) || !(jac.determinant() > 0.0)) return std::nullopt;
  return m;
}

std::optional<Eigen::Vector3d> CamFromImg(CameraModelId id, const double* params,
                                          const Eigen::Vector2d& uv) {
  const int n = CameraModelNumParams(id);
  if (!AllFinite(params, n) || !uv.allFinite() || !(params[0] > 0.0)) return std::nullopt;
  const Eigen::Vector2d md((uv.x() - params[1]) / params[0], (uv.y() - params[2]) / params[0]);
  switch (id) {
    case CameraModelId::kPinhole:
      return Eigen::Vector3d(md.x(), md.y(), 1.0).normalized();
    case CameraModelId::kUsm: {
      const double xi = params[3];
      if (xi < 0.0) return std::nullopt;
      const auto m = UsmUndistort(params + 4, md);
      if (!m) return std::nullopt;
      return UsmLift(xi, *m);
    }
  }
  return std::nullopt;
}

std::optional<ProjectionJacobians> ImgFromCamWithJacobians(CameraModelId id, const double* params,
                                                           const Eigen::Vector3d& point_in_cam) {
  const auto uv = ImgFromCam(id, params, point_in_cam);
  if (!uv) return std::nullopt;
  ProjectionJacobians out;
  out.uv = *uv;
  const double x = point_in_cam.x(), y = point_in_cam.y(), z = point_in_cam.z();
  const double f = params[0];
  if (id == CameraModelId::kPinhole) {
    out.d_point << f / z, 0.0, -f * x / (z * z), 0.0, f / z, -f * y / (z * z);
    out.d_params.resize(2, 3);
    out.d_params << x / z, 1.0, 0.0, y / z, 0.0, 1.0;
    return out;
  }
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

  const double r2 = mx * mx + my * my;
  const double radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
  const double drad = 2.0 * (k[0] + 2.0 * k[1] * r2);
  Eigen::Matrix2d dd_dm;
  dd_dm(0, 0) = radial + mx * mx * drad + 2.0 * k[2] * my + 6.0 * k[3] * mx;
  dd_dm(0, 1) = mx * my * drad + 2.0 * k[2] * mx + 2.0 * k[3] * my;
  dd_dm(1, 0) = dd_dm(0, 1);
  dd_dm(1, 1) = radial + my * my * drad + 6.0 * k[2] * my + 2.0 * k[3] * mx;
  double dx, dy;
  UsmModel::Distort(k, mx, my, &dx, &dy);

  out.d_point = f * dd_dm * dm_dX;
  out.d_params.setZero(2, 8);
  out.d_params(0, 0) = dx;
  out.d_params(1, 0) = dy;
  out.d_params(0, 1) = 1.0;
  out.d_params(1, 2) = 1.0;
  out.d_params.col(3) = f * dd_dm * dm_dxi;
  // d/d(k1, k2, p1, p2)
  out.d_params(0, 4) = f * mx * r2;
  out.d_params(1, 4) = f * my * r2;
  out.d_params(0, 5) = f * mx * r2 * r2;
  out.d_params(1, 5) = f * my * r2 * r2;
  out.d_params(0, 6) = f * 2.0 * mx * my;
  out.d_params(1, 6) = f * (r2 + 2.0 * my * my);
  out.d_params(0, 7) = f * (r2 + 2.0 * mx * mx);
  out.d_params(1, 7) = f * 2.0 * mx * my;
  if (!out.d_point.allFinite() || !out.d_params.allFinite()) return std::nullopt;
  return out;
}

}  // namespace calica
