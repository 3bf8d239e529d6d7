#include "calica/refine/refine.h"

#include "calica/refine/bicubic_map.h"
#include "calica/refine/refine_internal.h"

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <future>
#include <limits>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <thread>

#include "core/error.h"
#include "core/timing.h"

namespace calica {

using refine_internal::NearestBin;
using refine_internal::NidDescent;

namespace {

// Ceres' own lookup, for the reference functor FrameResidual only (the
// solve reads the same maps through BicubicMap, to the bit).
using Grid = ceres::Grid2D<uint16_t, 1>;  // RefineFrame::distance; values in steps
using Interpolator = ceres::BiCubicInterpolator<Grid>;
using FrameMaps = std::array<std::unique_ptr<BicubicMap>, kRefineOrientationBins>;

// Index of t_x in the parameter vector x = (omega[3], t[3], g, xi).
constexpr int kTx = 3;

double Scalar(double x) { return x; }
template <typename J>
double Scalar(const J& x) {
  return x.a;
}

// Per-frame interpolators of one level, one per orientation bin; an
// interpolated value times the frame's step_px is the distance [px]
// (RefineDistanceStep of the frame's cap at this level).
struct Level {
  std::vector<FrameMaps> maps;
  std::vector<double> step_px;
};

Level MakeLevel(const std::vector<RefineFrame>& frames, int level) {
  Level l;
  l.maps.resize(frames.size());
  for (size_t fi = 0; fi < frames.size(); ++fi) {
    const RefineFrame& f = frames[fi];
    l.step_px.push_back(RefineDistanceStep(f.caps_px[level]));
    for (int b = 0; b < kRefineOrientationBins; ++b)
      l.maps[fi][b] = std::make_unique<BicubicMap>(f.distance[level][b].ptr<uint16_t>(), f.height, f.width);
  }
  return l;
}

// The orientation bin of an edge point at theta, and its pixel in *uv; -1
// where the point or its across-direction does not project.
int BinAt(const Calibration& theta, const LidarEdgePoint& e, Eigen::Vector2d* uv) {
  const auto a = theta.ProjectLidarPoint(e.point);
  const auto b = theta.ProjectLidarPoint(e.across);
  if (!a || !b || !((*b - *a).norm() > 1e-9)) return -1;
  *uv = *a;
  return NearestBin(b->x() - a->x(), b->y() - a->y());
}

// The orientation bin of every edge point of a frame at theta.
std::vector<int> BinsAt(const RefineFrame& frame, const Calibration& theta) {
  std::vector<int> bins(frame.edge_points.size(), -1);
  Eigen::Vector2d uv;
  for (size_t i = 0; i < bins.size(); ++i) bins[i] = BinAt(theta, frame.edge_points[i], &uv);
  return bins;
}

// Residuals of one frame: the interpolated distance of each edge point's
// bin at its projection (see the header). Points are pre-rotated by the
// start rotation.
struct FrameResidual {
  FrameResidual(const std::array<std::unique_ptr<Interpolator>, kRefineOrientationBins>* interps, double step_px,
                const std::vector<Eigen::Vector3d>* rotated, std::vector<int> bins, const Calibration* base,
                const std::array<double, kRefineOrientationBins>* outside)
      : interps_(interps), step_px_(step_px), rotated_(rotated), bins_(std::move(bins)), base_(base), outside_(outside) {}

  template <typename T>
  bool operator()(const T* x, T* residuals) const {
    // The model's parameter vector at x (Refine admits USM only: f = g (1 + xi)).
    const T g = x[6], xi = x[7];
    const T k[4] = {T(base_->k[0]), T(base_->k[1]), T(base_->k[2]), T(base_->k[3])};
    T params[kMaxCameraParams];
    AssembleCameraParams(base_->model, g * (T(1) + xi), T(base_->cx), T(base_->cy), xi, k, params);
    const double umax = base_->width - 1, vmax = base_->height - 1;
    // R(omega) once per evaluation (column-major); each point then costs a
    // matrix-vector product instead of Rodrigues' formula.
    T rot[9];
    ceres::AngleAxisToRotationMatrix(x, ceres::ColumnMajorAdapter3x3(rot));
    for (size_t i = 0; i < rotated_->size(); ++i) {
      const int bin = bins_[i];
      if (bin < 0) {
        residuals[i] = T((*outside_)[0]);
        continue;
      }
      const Eigen::Vector3d& q = (*rotated_)[i];
      T pc[3];
      for (int r = 0; r < 3; ++r) pc[r] = rot[r] * q.x() + rot[3 + r] * q.y() + rot[6 + r] * q.z() + x[3 + r];
      T uv[2];
      if (!ProjectWith(base_->model, params, pc, uv) || !(Scalar(uv[0]) >= 0 && Scalar(uv[0]) <= umax) ||
          !(Scalar(uv[1]) >= 0 && Scalar(uv[1]) <= vmax)) {
        residuals[i] = T((*outside_)[bin]);
        continue;
      }
      (*interps_)[bin]->Evaluate(uv[1], uv[0], &residuals[i]);
      residuals[i] *= step_px_;
    }
    return true;
  }

  const std::array<std::unique_ptr<Interpolator>, kRefineOrientationBins>* interps_;
  double step_px_;
  const std::vector<Eigen::Vector3d>* rotated_;
  std::vector<int> bins_;
  const Calibration* base_;
  const std::array<double, kRefineOrientationBins>* outside_;
};

// FrameResidual's residuals with their Jacobian by the chain rule (the
// solve's cost; FrameResidual, differentiated by Ceres' Jets, is the
// reference it is tested against: refine_internal::EdgeResiduals). With
// p = R(omega) q + t, (u, v) the camera model's pixel of p at f = g (1 + xi),
// r = step * B(v, u) (B the bicubic map):
//   dr/domega_j = dr/dp (dR/domega_j) q,  dr/dt = dr/dp = dr/duv duv/dp,
//   dr/dg = dr/df (1 + xi),  dr/dxi = dr/dxi|_f + dr/df g.
// The values are FrameResidual's to the bit (the same double operations).
class FrameCost : public ceres::CostFunction {
 public:
  FrameCost(const FrameMaps* maps, double step_px,
            const std::vector<Eigen::Vector3d>* rotated, std::vector<int> bins, const Calibration* base,
            const std::array<double, kRefineOrientationBins>* outside)
      : maps_(maps), step_px_(step_px), rotated_(rotated), bins_(std::move(bins)), base_(base), outside_(outside) {
    set_num_residuals(static_cast<int>(rotated_->size()));
    mutable_parameter_block_sizes()->push_back(8);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const double* x = parameters[0];
    double* jac = jacobians ? jacobians[0] : nullptr;
    const double g = x[6], xi = x[7];
    double params[kMaxCameraParams];
    AssembleCameraParams(base_->model, g * (1.0 + xi), base_->cx, base_->cy, xi, base_->k.data(), params);
    const double umax = base_->width - 1, vmax = base_->height - 1;
    // R(omega) and dR/domega (Jets of the three rotation parameters), column-major.
    using J3 = ceres::Jet<double, 3>;
    const J3 w[3] = {J3(x[0], 0), J3(x[1], 1), J3(x[2], 2)};
    J3 rot[9];
    ceres::AngleAxisToRotationMatrix(w, ceres::ColumnMajorAdapter3x3(rot));
    ProjectionJacobians pj;
    for (size_t i = 0; i < rotated_->size(); ++i) {
      double* row = jac ? jac + 8 * i : nullptr;
      if (row) std::fill(row, row + 8, 0.0);
      const int bin = bins_[i];
      if (bin < 0) {
        residuals[i] = (*outside_)[0];
        continue;
      }
      const Eigen::Vector3d& q = (*rotated_)[i];
      double pc[3];
      for (int r = 0; r < 3; ++r) pc[r] = rot[r].a * q.x() + rot[3 + r].a * q.y() + rot[6 + r].a * q.z() + x[3 + r];
      double uv[2];
      if (!ProjectWith(base_->model, params, pc, uv) || !(uv[0] >= 0 && uv[0] <= umax) || !(uv[1] >= 0 && uv[1] <= vmax)) {
        residuals[i] = (*outside_)[bin];
        continue;
      }
      double value, d_dv, d_du;
      (*maps_)[bin]->Evaluate(uv[1], uv[0], &value, &d_dv, &d_du);
      residuals[i] = value * step_px_;
      if (!row) continue;
      if (!CameraJacobiansAt(base_->model, params, Eigen::Vector3d(pc[0], pc[1], pc[2]), &pj)) return false;
      const Eigen::RowVector2d dr_duv(step_px_ * d_du, step_px_ * d_dv);
      const Eigen::RowVector3d dr_dp = dr_duv * pj.d_point;
      for (int j = 0; j < 3; ++j) {
        const Eigen::Vector3d dp(rot[0].v[j] * q.x() + rot[3].v[j] * q.y() + rot[6].v[j] * q.z(),
                                 rot[1].v[j] * q.x() + rot[4].v[j] * q.y() + rot[7].v[j] * q.z(),
                                 rot[2].v[j] * q.x() + rot[5].v[j] * q.y() + rot[8].v[j] * q.z());
        row[j] = dr_dp.dot(dp);
        row[3 + j] = dr_dp[j];
      }
      // USM's parameter layout (AssembleCameraParams): f, cx, cy, xi, k.
      const double dr_df = dr_duv.dot(pj.d_params.col(0)), dr_dxi = dr_duv.dot(pj.d_params.col(3));
      row[6] = dr_df * (1.0 + xi);
      row[7] = dr_dxi + dr_df * g;
    }
    return true;
  }

 private:
  const FrameMaps* maps_;
  double step_px_;
  const std::vector<Eigen::Vector3d>* rotated_;
  std::vector<int> bins_;
  const Calibration* base_;
  const std::array<double, kRefineOrientationBins>* outside_;
};

struct Parametrised {
  Calibration base;         // cx, cy, k, size; the rotation R_s
  Eigen::Matrix3d r_start;  // R_s
};

Calibration ThetaOf(const Parametrised& p, const double* x) {
  Calibration t = p.base;
  double r[9];
  ceres::AngleAxisToRotationMatrix(x, ceres::ColumnMajorAdapter3x3(r));
  const Eigen::Matrix3d rot = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::ColMajor>>(r) * p.r_start;
  t.cam_from_lidar = Rigid3d(Eigen::Quaterniond(rot).normalized(), Eigen::Vector3d(x[3], x[4], x[5]));
  t.xi = x[7];
  t.f = x[6] * (1.0 + x[7]);
  return t;
}

void XOf(const Calibration& theta, const Eigen::Matrix3d& r_start, double* x) {
  const Eigen::Matrix3d d = theta.cam_from_lidar.rotation.toRotationMatrix() * r_start.transpose();
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(d.data()), x);
  for (int i = 0; i < 3; ++i) x[3 + i] = theta.cam_from_lidar.translation[i];
  x[6] = theta.f / (1.0 + theta.xi);
  x[7] = theta.xi;
}

// Sum of squared residuals (scalar path, no derivatives) at theta, the bins
// taken at theta.
double SumSquares(const std::vector<RefineFrame>& frames, const Level& level, int li, const Calibration& theta,
                  size_t stride, int* in_image) {
  double sum = 0;
  int n_in = 0;
  for (size_t fi = 0; fi < frames.size(); ++fi) {
    const auto& outside = frames[fi].outside_px[li];
    const auto& pts = frames[fi].edge_points;
    for (size_t i = 0; i < pts.size(); i += stride) {
      Eigen::Vector2d uv;
      const int bin = BinAt(theta, pts[i], &uv);
      double r = outside[std::max(bin, 0)];
      if (bin >= 0 && uv.x() >= 0 && uv.x() <= theta.width - 1 && uv.y() >= 0 && uv.y() <= theta.height - 1) {
        r = level.maps[fi][bin]->Value(uv.y(), uv.x());
        r *= level.step_px[fi];
        ++n_in;
      }
      sum += r * r;
    }
  }
  if (in_image) *in_image = n_in;
  return sum;
}

// Camera-side rotation about a camera axis by `rad`.
Calibration Rotated(const Calibration& theta, int axis, double rad) {
  Calibration t = theta;
  const Eigen::Matrix3d r = Eigen::AngleAxisd(rad, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
  t.cam_from_lidar = Rigid3d(Eigen::Quaterniond(r) * theta.cam_from_lidar.rotation, r * theta.cam_from_lidar.translation);
  return t;
}

// Grid scans on `level` (the finest: at coarser caps the scan prefers a
// squeezed sweep): (g, xi) on a log grid of g, g_c exp(a), |a| <=
// scan_g_range, keeping the best `count` hypotheses that differ by > 10 % in
// g or > 0.3 in xi; per hypothesis the best pitch/yaw, then roll, then the
// best (g, xi) within 10 % at that rotation. Returns the hypotheses best
// first. A subsample of the points keeps each evaluation cheap.
std::vector<Calibration> GlobalCandidates(const std::vector<RefineFrame>& frames, const Level& level,
                                          int li, const Calibration& start, const RefineOptions& o, int count) {
  size_t total = 0;
  for (const auto& f : frames) total += f.edge_points.size();
  const size_t stride = std::max<size_t>(1, total / 3000);
  auto cost = [&](const Calibration& t) { return SumSquares(frames, level, li, t, stride, nullptr); };
  // The best `n` (g, xi) grid points within g_range (ln g) of centre's g
  // that differ from each other by > 10 % in g or > 0.3 in xi.
  auto scan_intrinsics = [&](const Calibration& centre, int n, double g_range) {
    std::vector<std::pair<double, Calibration>> grid;
    const double g_c = centre.f / (1.0 + centre.xi);
    const int na = static_cast<int>(std::floor(g_range / o.scan_g_step + 1e-9));
    const int nb = static_cast<int>(std::floor(o.scan_xi_max / o.scan_xi_step + 1e-9));
    for (int ia = -na; ia <= na; ++ia) {
      for (int ib = 0; ib <= nb; ++ib) {
        Calibration t = centre;
        t.xi = ib * o.scan_xi_step;
        t.f = g_c * std::exp(ia * o.scan_g_step) * (1.0 + t.xi);
        grid.emplace_back(cost(t), t);
      }
    }
    std::sort(grid.begin(), grid.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::pair<double, Calibration>> out;
    for (const auto& c : grid) {
      bool distinct = true;
      for (const auto& k : out)
        distinct &= std::abs(std::log((c.second.f / (1 + c.second.xi)) / (k.second.f / (1 + k.second.xi)))) > 0.1 ||
                    std::abs(c.second.xi - k.second.xi) > 0.3;
      if (distinct) out.push_back(c);
      if (static_cast<int>(out.size()) >= n) break;
    }
    return out;
  };
  auto scan_rotation = [&](const Calibration& centre) {
    std::pair<double, Calibration> best{cost(centre), centre};
    const int n = static_cast<int>(std::floor(o.scan_rot_deg / o.scan_rot_step_deg + 1e-9));
    for (int ip = -n; ip <= n; ++ip)
      for (int iy = -n; iy <= n; ++iy) {
        const Calibration t =
            Rotated(Rotated(centre, 0, ip * o.scan_rot_step_deg * M_PI / 180), 1, iy * o.scan_rot_step_deg * M_PI / 180);
        const double c = cost(t);
        if (c < best.first) best = {c, t};
      }
    // Roll (about the optical axis) alone at the best pitch and yaw.
    const Calibration pitched = best.second;
    for (int ir = -n; ir <= n; ++ir) {
      const Calibration t = Rotated(pitched, 2, ir * o.scan_rot_step_deg * M_PI / 180);
      const double c = cost(t);
      if (c < best.first) best = {c, t};
    }
    return best;
  };
  // Per intrinsics hypothesis of the first scan: the best rotation there,
  // then the best intrinsics within 10 % of it at that rotation; the
  // hypotheses ranked by cost.
  std::vector<std::pair<double, Calibration>> ranked;
  for (const auto& h : scan_intrinsics(start, count, o.scan_g_range)) {
    const Calibration turned = scan_rotation(h.second).second;
    ranked.push_back(scan_intrinsics(turned, 1, 0.1).front());
  }
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Calibration> out;
  for (const auto& r : ranked) out.push_back(r.second);
  return out;
}

std::vector<std::vector<Eigen::Vector3d>> RotatedPoints(const std::vector<RefineFrame>& frames, const Eigen::Matrix3d& r) {
  std::vector<std::vector<Eigen::Vector3d>> rotated(frames.size());
  for (size_t fi = 0; fi < frames.size(); ++fi)
    for (const auto& p : frames[fi].edge_points) rotated[fi].push_back(r * p.point);
  return rotated;
}

// Local Levenberg-Marquardt over the levels from `first_level`; `rotated`:
// each frame's edge points turned by R_s; `held` lists the parameter indices
// of x kept constant. Returns the iterations.
int Solve(const std::vector<RefineFrame>& frames, const std::vector<Level>& levels, int first_level,
          const Parametrised& par, const std::vector<std::vector<Eigen::Vector3d>>& rotated, double* x,
          const std::vector<int>& held, const RefineOptions& o) {
  // g within the scan's range around the start's (plus 5 %), xi within
  // [0, scan_xi_max]: far outside, the edge cost falls again as the whole
  // sweep is squeezed into the middle of the image.
  const double g_start = par.base.f / (1.0 + par.base.xi);
  if (held.size() >= 8) return 0;
  int iterations = 0;
  for (size_t li = first_level; li < levels.size(); ++li) {
    const Calibration at = ThetaOf(par, x);
    ceres::Problem problem;
    for (size_t fi = 0; fi < frames.size(); ++fi) {
      if (rotated[fi].empty()) continue;
      auto* cost = new FrameCost(&levels[li].maps[fi], levels[li].step_px[fi], &rotated[fi], BinsAt(frames[fi], at),
                                 &par.base, &frames[fi].outside_px[li]);
      problem.AddResidualBlock(cost, nullptr, x);
    }
    if (problem.NumResidualBlocks() == 0) return iterations;
    if (!held.empty()) problem.SetManifold(x, new ceres::SubsetManifold(8, held));
    problem.SetParameterLowerBound(x, 7, 0.0);
    problem.SetParameterUpperBound(x, 7, std::max(o.scan_xi_max, x[7]));
    // Extrinsics within the search box around the start (rotation vector
    // components, translation per axis): beyond it lie the false minima of
    // a sweep shifted by metres along the optical axis.
    for (int i = 0; i < 3; ++i) {
      const double r = o.scan_rot_deg * M_PI / 180 + 0.02, t = o.max_trans_offset_m;
      problem.SetParameterLowerBound(x, i, std::min(x[i], -r));
      problem.SetParameterUpperBound(x, i, std::max(x[i], r));
      problem.SetParameterLowerBound(x, 3 + i, std::min(x[3 + i], par.base.cam_from_lidar.translation[i] - t));
      problem.SetParameterUpperBound(x, 3 + i, std::max(x[3 + i], par.base.cam_from_lidar.translation[i] + t));
    }
    problem.SetParameterLowerBound(x, 6, std::min(x[6], g_start * std::exp(-o.scan_g_range - 0.05)));
    problem.SetParameterUpperBound(x, 6, std::max(x[6], g_start * std::exp(o.scan_g_range + 0.05)));
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = o.max_iterations;
    so.num_threads = o.threads;
    so.function_tolerance = 1e-7;
    so.parameter_tolerance = 1e-9;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    iterations += static_cast<int>(summary.iterations.size());
  }
  return iterations;
}

// Every sigma of r unknown (+inf), the covariance zero.
void SetSigmasUnknown(RefineResult* r) {
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) r->sigma_rot_deg[i] = r->sigma_trans_m[i] = r->sigma_trans_vertical_m[i] = inf;
  r->sigma_g_px = r->sigma_f_px = r->sigma_xi = inf;
  r->covariance.setZero();
}

struct Uncertainty {
  Eigen::Matrix<double, 8, 8> covariance = Eigen::Matrix<double, 8, 8>::Zero();
  double sigma[8];
  double sigma_vertical[8];  // the same from the vertical edges' points alone
};

// cov = inflation * sigma2 * h^-1 over the parameters in `free` (the rest
// zero; not written where `covariance` is null) and their marginal sigmas;
// held parameters get sigma 0, a direction that h does not see (or sigma2
// not finite) +inf. The inverse is taken over
// the spectrum of the diagonally normalised h: directions below 1e-10 of its
// largest eigenvalue carry no information.
void Invert(const Eigen::Matrix<double, 8, 8>& h, const std::vector<int>& free, double sigma2, double inflation,
            Eigen::Matrix<double, 8, 8>* covariance, double sigma[8]) {
  if (covariance) covariance->setZero();
  for (int i = 0; i < 8; ++i) sigma[i] = 0;
  const int m = static_cast<int>(free.size());
  if (m == 0) return;
  Eigen::MatrixXd hf(m, m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) hf(a, b) = h(free[a], free[b]);
  Eigen::VectorXd d = hf.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd hn = d.asDiagonal() * hf * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(hn);
  const double lmax = std::max(es.eigenvalues().maxCoeff(), 0.0);
  Eigen::MatrixXd inv = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd unseen = Eigen::VectorXd::Zero(m);
  for (int k = 0; k < m; ++k) {
    const double l = es.eigenvalues()[k];
    const Eigen::VectorXd v = es.eigenvectors().col(k);
    if (lmax > 0 && l > 1e-10 * lmax) inv += v * v.transpose() / l;
    else unseen += v.cwiseAbs2();
  }
  const Eigen::MatrixXd cov = d.asDiagonal() * inv * d.asDiagonal() * (sigma2 * inflation);
  for (int a = 0; a < m; ++a) {
    const bool blind = unseen[a] > 1e-6 || hf(a, a) <= 0 || !std::isfinite(sigma2);
    sigma[free[a]] = blind ? std::numeric_limits<double>::infinity() : std::sqrt(std::max(cov(a, a), 0.0));
    if (covariance)
      for (int b = 0; b < m; ++b) (*covariance)(free[a], free[b]) = std::isfinite(sigma2) ? cov(a, b) : 0.0;
  }
}

// Inflated sigma^2 (J^T J)^-1 at x on the finest level (header comment),
// and the marginal sigmas of J^T J over the vertical edges' rows alone.
Uncertainty Covariance(const std::vector<RefineFrame>& frames, const Level& finest, int li, const Parametrised& par,
                       const std::vector<std::vector<Eigen::Vector3d>>& rotated, const double* x,
                       const std::vector<int>& held, double inflation) {
  Uncertainty u;
  const Calibration at = ThetaOf(par, x);
  Eigen::Matrix<double, 8, 8> h = Eigen::Matrix<double, 8, 8>::Zero(), h_vertical = h;
  double ss = 0;
  int n_in = 0;
  for (size_t fi = 0; fi < frames.size(); ++fi) {
    if (rotated[fi].empty()) continue;
    const int n = static_cast<int>(rotated[fi].size());
    const FrameCost cost(&finest.maps[fi], finest.step_px[fi], &rotated[fi], BinsAt(frames[fi], at), &par.base,
                         &frames[fi].outside_px[li]);
    std::vector<double> r(n);
    Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor> j(n, 8);
    double* jac[1] = {j.data()};
    const double* params[1] = {x};
    if (!cost.Evaluate(params, r.data(), jac)) continue;  // a non-finite camera Jacobian: the frame adds nothing
    h += j.transpose() * j;
    const double cap = frames[fi].caps_px[li];
    for (int i = 0; i < n; ++i) {
      if (!frames[fi].edge_points[i].across_rows) h_vertical += j.row(i).transpose() * j.row(i);
      if (r[i] < cap * 0.999 && j.row(i).squaredNorm() > 0) ss += r[i] * r[i], ++n_in;
    }
  }
  std::vector<int> free;
  for (int i = 0; i < 8; ++i)
    if (std::find(held.begin(), held.end(), i) == held.end()) free.push_back(i);
  const int m = static_cast<int>(free.size());
  const double sigma2 = n_in > m ? ss / (n_in - m) : std::numeric_limits<double>::infinity();
  Invert(h, free, sigma2, inflation, &u.covariance, u.sigma);
  Invert(h_vertical, free, sigma2, inflation, nullptr, u.sigma_vertical);
  return u;
}

}  // namespace

namespace refine_internal {

void EdgeResiduals(const std::vector<RefineFrame>& frames, size_t fi, int level, const Calibration& base, const double* x,
                   bool autodiff, std::vector<double>* residuals, std::vector<double>* jacobian) {
  const Level l = MakeLevel(frames, level);
  const Eigen::Matrix3d r_start = base.cam_from_lidar.rotation.toRotationMatrix();
  const std::vector<Eigen::Vector3d> rotated = RotatedPoints(frames, r_start)[fi];
  const int n = static_cast<int>(rotated.size());
  residuals->assign(n, 0.0);
  jacobian->assign(8 * static_cast<size_t>(n), 0.0);
  std::unique_ptr<ceres::CostFunction> cost;
  std::array<std::unique_ptr<Grid>, kRefineOrientationBins> grids;  // Ceres' lookup, for the reference
  std::array<std::unique_ptr<Interpolator>, kRefineOrientationBins> interps;
  if (autodiff) {
    const RefineFrame& f = frames[fi];
    for (int b = 0; b < kRefineOrientationBins; ++b) {
      grids[b] = std::make_unique<Grid>(f.distance[level][b].ptr<uint16_t>(), 0, f.height, 0, f.width);
      interps[b] = std::make_unique<Interpolator>(*grids[b]);
    }
    cost = std::make_unique<ceres::AutoDiffCostFunction<FrameResidual, ceres::DYNAMIC, 8>>(
        new FrameResidual(&interps, l.step_px[fi], &rotated, BinsAt(f, base), &base, &f.outside_px[level]), n);
  } else {
    cost = std::make_unique<FrameCost>(&l.maps[fi], l.step_px[fi], &rotated, BinsAt(frames[fi], base), &base,
                                       &frames[fi].outside_px[level]);
  }
  double* jac[1] = {jacobian->data()};
  const double* params[1] = {x};
  if (!cost->Evaluate(params, residuals->data(), jac)) throw std::runtime_error("EdgeResiduals: evaluation failed");
}

}  // namespace refine_internal

bool RefineAligned(const RefineResult& r) { return r.status == "converged" || r.status == "partial"; }

bool AlignsBetter(const RefineResult& b, const RefineResult& a) {
  return RefineAligned(b) && (!RefineAligned(a) || b.cost_final_px < a.cost_final_px);
}

RefineResult RefineFromPrediction(const std::vector<RefineFrame>& frames, const Calibration& predicted,
                                  const RefineOptions& o, const Calibration& believed, const std::vector<RefineFrame>* earlier) {
  RefineResult first = Refine(frames, predicted, o, &believed, earlier);
  Calibration alt = predicted;
  alt.cam_from_lidar.translation = believed.cam_from_lidar.translation;
  if (first.status == "converged" ||
      (alt.cam_from_lidar.translation - predicted.cam_from_lidar.translation).norm() <= kRefineRetryTranslationM)
    return first;
  RefineResult second = Refine(frames, alt, o, &believed, earlier);
  const double ms = first.ms + second.ms;
  RefineResult& kept = AlignsBetter(second, first) ? second : first;
  kept.ms = ms;
  return kept;
}

Eigen::Matrix<double, 8, 8> TangentCovariance(const RefineResult& r, const Calibration& reference) {
  const Rigid3d delta = r.theta.cam_from_lidar * reference.cam_from_lidar.Inverse();
  const Eigen::Vector3d a = delta.rotation * reference.cam_from_lidar.translation;
  const double g = r.theta.f / (1.0 + r.theta.xi);
  Eigen::Matrix<double, 8, 8> j = Eigen::Matrix<double, 8, 8>::Zero();  // rows (df, dxi, w, v), columns x
  j(0, 6) = 1.0 + r.theta.xi;
  j(0, 7) = g;
  j(1, 7) = 1.0;
  j.block<3, 3>(2, 0).setIdentity();
  j.block<3, 3>(5, 3).setIdentity();
  j.block<3, 3>(5, 0) << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;  // [a]x
  return j * r.covariance * j.transpose();
}

double EffectiveFrames(const std::vector<RefineFrame>& frames, const RefineOptions& o) {
  for (const RefineFrame& f : frames)
    if (!f.world_from_lidar) return static_cast<double>(frames.size());
  double effective = frames.empty() ? 0.0 : 1.0;
  for (size_t k = 1; k < frames.size(); ++k) {
    const std::vector<LidarEdgePoint>& points = frames[k].edge_points;
    if (points.empty()) {
      effective += 1.0;  // nothing to compare: no shared placement error either
      continue;
    }
    // A mean over at most ~256 of the frame's points (a fixed stride): enough
    // for a mean angle, and O(window^2) comparisons stay cheap.
    const size_t stride = std::max<size_t>(1, points.size() / 256);
    double moved_deg = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < k; ++j) {
      const Rigid3d j_from_k = frames[j].world_from_lidar->Inverse() * *frames[k].world_from_lidar;
      double sum = 0;
      size_t n = 0;
      for (size_t i = 0; i < points.size(); i += stride, ++n) {
        const Eigen::Vector3d& p = points[i].point;
        const Eigen::Vector3d q = j_from_k * p;
        sum += std::atan2(p.cross(q).norm(), p.dot(q));
      }
      moved_deg = std::min(moved_deg, sum / n * 180.0 / M_PI);
    }
    effective += std::min(1.0, moved_deg / o.view_decorrelation_deg);
  }
  return effective;
}

double ReverseEdgeScore(const std::vector<RefineFrame>& frames, const Calibration& theta, double cap_px) {
  double ss = 0;
  size_t n = 0;
  for (const RefineFrame& f : frames) {
    cv::Mat zeros(f.height, f.width, CV_8U, cv::Scalar(255));
    for (const LidarEdgePoint& e : f.edge_points) {
      const auto uv = theta.ProjectLidarPoint(e.point);
      if (!uv || !theta.InImage(*uv)) continue;
      zeros.at<uint8_t>(std::clamp<int>(std::lround(uv->y()), 0, f.height - 1),
                        std::clamp<int>(std::lround(uv->x()), 0, f.width - 1)) = 0;
    }
    cv::Mat d;
    cv::distanceTransform(zeros, d, cv::DIST_L2, cv::DIST_MASK_3);
    for (const Eigen::Vector2f& p : f.image_edge_samples) {
      const double v = std::min<double>(cap_px, d.at<float>(static_cast<int>(p.y()), static_cast<int>(p.x())));
      ss += v * v;
      ++n;
    }
  }
  return n ? std::sqrt(ss / n) : std::numeric_limits<double>::infinity();
}

double RefineCost(const std::vector<RefineFrame>& frames, const Calibration& theta, int level) {
  if (frames.empty()) throw std::invalid_argument("RefineCost: no frame");
  for (const auto& f : frames)
    if (level < 0 || level >= static_cast<int>(f.distance.size()) || level >= static_cast<int>(f.caps_px.size()))
      throw std::invalid_argument("RefineCost: no such level");
  size_t n = 0;
  for (const auto& f : frames) n += f.edge_points.size();
  if (n == 0) return std::numeric_limits<double>::infinity();
  const Level l = MakeLevel(frames, level);
  return std::sqrt(SumSquares(frames, l, level, theta, 1, nullptr) / n);
}

namespace {


// The intensity stage (RefineOptions::intensity_stage) on the window
// (`frames_in`; `frames`: the points the start sees, `fine` their finest
// level `li`): NID descents from `hold` and from the start's rotation and g,
// both with xi and t at `hold`'s values; the one from the start is kept
// only when its NID lies min_nid_gain below the other's. Accepted when the
// kept one lies min_nid_gain below both begins and its edge cost is no
// higher than the lower of theirs; then r->theta is it, rotation and g
// observable, no covariance. Sets r->nid_start and r->nid_final (the kept
// descent's NID) when it runs.
bool IntensityStage(const std::vector<RefineFrame>& frames_in, const std::vector<RefineFrame>& frames, const Level& fine,
                    int li, const Calibration& start, const Calibration& hold, const RefineOptions& o, RefineResult* r) {
  Calibration from_start = hold;
  from_start.f = start.f / (1 + start.xi) * (1 + hold.xi);
  from_start.cam_from_lidar = Rigid3d(start.cam_from_lidar.rotation, hold.cam_from_lidar.translation);
  r->nid_start = std::min(IntensityNid(frames_in, hold), IntensityNid(frames_in, from_start));
  if (!(r->nid_start < 1.0)) return false;
  double nid_a = 1, nid_b = 1;
  const Calibration a = NidDescent(frames_in, hold, o, &nid_a);
  const Calibration b = NidDescent(frames_in, from_start, o, &nid_b);
  // The descent from the start wins only by min_nid_gain over the one from
  // `hold`: a NID difference below it is no evidence, and on real frames the
  // start (the net's theta) can be degrees and tens of % of g off with a
  // NID as low (docs/refine.md, "KITTI: the net's begin").
  const bool from_start_wins = nid_b < nid_a - o.min_nid_gain;
  const Calibration& c = from_start_wins ? b : a;
  r->nid_final = from_start_wins ? nid_b : nid_a;
  auto edge = [&](const Calibration& t) { return SumSquares(frames, fine, li, t, 1, nullptr); };
  if (!(r->nid_final <= r->nid_start - o.min_nid_gain && edge(c) <= std::min(edge(hold), edge(from_start)))) return false;
  r->theta = c;
  r->observable[kRefineRotation] = r->observable[kRefineG] = true;
  SetSigmasUnknown(r);
  return true;
}

}  // namespace

RefineResult Refine(const std::vector<RefineFrame>& frames_in, const Calibration& start, const RefineOptions& o,
                    const Calibration* hold_in, const std::vector<RefineFrame>* earlier) {
  const auto t0 = std::chrono::steady_clock::now();
  const Calibration& hold = hold_in ? *hold_in : start;
  if (std::string e = o.Check(); !e.empty()) throw ConfigError(e);
  // The parametrisation (g = f / (1 + xi), xi) and its scans are the USM's.
  for (const Calibration* t : {&start, &hold})
    if (t->model != CameraModelId::kUsm)
      throw ConfigError("refine: the edge refinement optimises USM theta only; camera model is " +
                        CameraModelName(t->model));
  if (frames_in.empty()) throw std::invalid_argument("Refine: no frame");
  for (const auto& f : frames_in) {
    if (f.width != start.width || f.height != start.height)
      throw std::invalid_argument("Refine: a frame's image size is not the start theta's");
    if (f.caps_px != frames_in[0].caps_px || f.distance.size() != f.caps_px.size() || f.outside_px.size() != f.caps_px.size())
      throw std::invalid_argument("Refine: frames made with different caps");
  }
  if (hold.width != start.width || hold.height != start.height)
    throw std::invalid_argument("Refine: the hold theta's image size is not the start's");
  // The points that the start sees in the image, fixed for the solve: a
  // theta then cannot lower the cost by bringing more of the sweep into the
  // image (see the header); points that leave it score the outside value.
  std::vector<RefineFrame> frames;
  for (const RefineFrame& f : frames_in) {
    RefineFrame seen = f;  // cv::Mat copies share their data
    seen.edge_points.clear();
    for (const LidarEdgePoint& e : f.edge_points) {
      const auto uv = start.ProjectLidarPoint(e.point);
      if (uv && start.InImage(*uv)) seen.edge_points.push_back(e);
    }
    frames.push_back(std::move(seen));
  }
  // The window's placement serves the local solve only: with the global
  // scans it made wrong (g, xi) basins align as well as right ones on
  // held-out windows (docs/refine.md, "Placing across-row points with the
  // window").
  if (o.place_frames > 0 && !o.global_start) {
    if (earlier && !earlier->empty()) {
      // The earlier frames lend their returns; only the window's points move.
      const size_t n_earlier = std::min(earlier->size(), static_cast<size_t>(o.place_frames));
      std::vector<RefineFrame> context(earlier->end() - static_cast<std::ptrdiff_t>(n_earlier), earlier->end());
      context.insert(context.end(), frames.begin(), frames.end());
      PlaceEdgePointsWithWindow(&context, o, n_earlier);
      frames.assign(context.end() - static_cast<std::ptrdiff_t>(frames.size()), context.end());
    } else {
      PlaceEdgePointsWithWindow(&frames, o);
    }
  }
  const int n_levels = static_cast<int>(frames[0].caps_px.size());
  const int finest = n_levels - 1;
  std::vector<Level> levels;
  for (int l = 0; l < n_levels; ++l) levels.push_back(MakeLevel(frames, l));

  RefineResult res;
  res.frames = static_cast<int>(frames.size());
  res.effective_frames = EffectiveFrames(frames, o);
  res.theta = hold;
  res.start = start;
  size_t n_points = 0;
  for (const auto& f : frames) n_points += f.edge_points.size();
  const double cost_scale = n_points ? 1.0 / n_points : 0.0;
  int in_start = 0;
  res.cost_start_px = n_points ? std::sqrt(SumSquares(frames, levels[finest], finest, start, 1, &in_start) * cost_scale)
                               : std::numeric_limits<double>::infinity();
  auto finish = [&](const std::string& status) {
    res.status = status;
    res.ms = MsSince(t0);
    return res;
  };
  if (in_start < o.min_edge_points) {
    SetSigmasUnknown(&res);
    res.cost_final_px = res.cost_start_px;
    res.edge_points = in_start;
    return finish("unobservable");
  }

  // Local solves from the start and from the global scan's candidates; the
  // lowest symmetric chamfer score wins.
  std::vector<Calibration> begins = {start};
  if (o.global_start)
    for (const Calibration& c : GlobalCandidates(frames, levels[finest], finest, start, o, o.global_candidates))
      begins.push_back(c);
  const Parametrised par{start, start.cam_from_lidar.rotation.toRotationMatrix()};
  const std::vector<std::vector<Eigen::Vector3d>> rotated = RotatedPoints(frames, par.r_start);
  double x[8], x_hold[8];
  XOf(hold, par.r_start, x_hold);
  std::vector<int> held;
  if (!o.solve_intrinsics) held = {6, 7};
  else if (!o.solve_xi) held = {7};
  double best_cost = std::numeric_limits<double>::infinity();
  for (const Calibration& b : begins) {
    double xb[8];
    XOf(b, par.r_start, xb);
    for (int i : held) xb[i] = x_hold[i];
    res.iterations += Solve(frames, levels, 0, par, rotated, xb, held, o);
    const Calibration tb = ThetaOf(par, xb);
    // Symmetric chamfer score: sweep-to-image (the solved cost, finest cap)
    // plus image-to-sweep (ReverseEdgeScore, coarsest cap: at the finest it
    // saturates for every wrong theta), both as mean squares.
    const double forward = SumSquares(frames, levels[finest], finest, tb, 1, nullptr) * cost_scale;
    const double reverse = begins.size() > 1 ? ReverseEdgeScore(frames_in, tb, frames[0].caps_px[0]) : 0.0;
    const double c = forward + reverse * reverse;
    if (c < best_cost) {
      best_cost = c;
      std::copy(xb, xb + 8, x);
      res.start = b;
    }
  }
  // Correlated views count less (EffectiveFrames).
  const double inflation = o.covariance_inflation * static_cast<double>(frames.size()) / res.effective_frames;
  Uncertainty u = Covariance(frames, levels[finest], finest, par, rotated, x, held, inflation);

  // Groups beyond their sigma limits go back to `hold` and are held; the
  // rest is solved again on the finest level.
  const int group_of[8] = {kRefineRotation, kRefineRotation, kRefineRotation, kRefineTranslation,
                           kRefineTranslation, kRefineTranslation, kRefineG, kRefineXi};
  auto within_limits = [&](int i) {
    switch (group_of[i]) {
      case kRefineRotation: return u.sigma[i] * 180 / M_PI <= o.max_sigma_rot_deg;
      case kRefineTranslation:
        // Lateral translation (x[3] = t_x) also on the vertical edges alone.
        return u.sigma[i] <= o.max_sigma_trans_m &&
               (i != kTx || !o.vertical_translation_test || u.sigma_vertical[i] <= o.max_sigma_trans_m);
      case kRefineG: return u.sigma[i] <= o.max_sigma_g_rel * x_hold[6];
      default: return u.sigma[i] <= o.max_sigma_xi;
    }
  };
  bool changed = false;
  for (int g = 0; g < kRefineGroups; ++g) {
    bool free_here = false, ok = true;
    for (int i = 0; i < 8; ++i) {
      if (group_of[i] != g || std::find(held.begin(), held.end(), i) != held.end()) continue;
      free_here = true;
      ok &= within_limits(i);
    }
    // xi is read as the bend of edges far from the centre at g's scale: with
    // g held (unseen) xi is held too (g is decided first, RefineGroup order).
    if (g == kRefineXi && free_here && !res.observable[kRefineG] && o.solve_xi) ok = false;
    res.observable[g] = free_here && ok;
    if (free_here && !ok) {
      for (int i = 0; i < 8; ++i)
        if (group_of[i] == g) x[i] = x_hold[i], held.push_back(i);
      changed = true;
    }
  }
  if (changed) {
    std::sort(held.begin(), held.end());
    held.erase(std::unique(held.begin(), held.end()), held.end());
    // The free groups are solved again on the finest level from where they
    // stopped. Where the intrinsics were held they may sit where they
    // compensated them (a rotation that made up for a sliding xi: 0.69 deg
    // off on the checkerboard, docs/refine.md), so they are also solved
    // coarse to fine from the winning begin with the held groups at `hold`,
    // and the lower finest-level cost is kept. (The same restart where only
    // translation is held moved the highway's loop to 0.143 deg / 0.047 m /
    // overlay 3.41 px from 0.194 / 0.038 / 3.13: not used there.)
    res.iterations += Solve(frames, levels, finest, par, rotated, x, held, o);
    if (o.solve_intrinsics && !res.observable[kRefineG]) {
      double xr[8];
      XOf(res.start, par.r_start, xr);
      for (int i : held) xr[i] = x_hold[i];
      res.iterations += Solve(frames, levels, 0, par, rotated, xr, held, o);
      if (SumSquares(frames, levels[finest], finest, ThetaOf(par, xr), 1, nullptr) <
          SumSquares(frames, levels[finest], finest, ThetaOf(par, x), 1, nullptr))
        std::copy(xr, xr + 8, x);
    }
    u = Covariance(frames, levels[finest], finest, par, rotated, x, held, inflation);
  }
  res.covariance = u.covariance;
  for (int i = 0; i < 3; ++i) {
    res.sigma_rot_deg[i] = u.sigma[i] * 180.0 / M_PI;
    res.sigma_trans_m[i] = u.sigma[3 + i];
    res.sigma_trans_vertical_m[i] = u.sigma_vertical[3 + i];
  }
  res.sigma_g_px = u.sigma[6];
  res.sigma_xi = u.sigma[7];
  // f = g (1 + xi): first-order propagation with the (g, xi) covariance.
  const double dg = 1.0 + x[7], dxi = x[6];
  const double var_f = dg * dg * u.covariance(6, 6) + 2 * dg * dxi * u.covariance(6, 7) + dxi * dxi * u.covariance(7, 7);
  res.sigma_f_px = std::isfinite(u.sigma[6]) && std::isfinite(u.sigma[7]) ? std::sqrt(std::max(var_f, 0.0))
                                                                          : std::numeric_limits<double>::infinity();
  bool any = false, all = true;
  for (int g = 0; g < kRefineGroups; ++g) any |= res.observable[g], all &= res.observable[g];
  const Calibration solved = ThetaOf(par, x);
  int in_final = 0;
  res.cost_final_px = std::sqrt(SumSquares(frames, levels[finest], finest, solved, 1, &in_final) * cost_scale);
  res.edge_points = in_final;
  double random2 = 0;
  for (const RefineFrame& f : frames)
    for (double v : f.outside_px[finest]) random2 += v * v;
  res.random_px = std::sqrt(random2 / (frames.size() * kRefineOrientationBins));
  res.alignment_ratio = res.random_px > 0 ? res.cost_final_px / res.random_px : std::numeric_limits<double>::infinity();
  if (any && !(res.alignment_ratio <= o.max_alignment_ratio)) {
    for (int g = 0; g < kRefineGroups; ++g) res.observable[g] = false;
    res.theta = hold;
    if (o.intensity_stage && IntensityStage(frames_in, frames, levels[finest], finest, start, hold, o, &res)) {
      res.cost_final_px = std::sqrt(SumSquares(frames, levels[finest], finest, res.theta, 1, nullptr) * cost_scale);
      return finish("intensity");
    }
    return finish("unaligned");
  }
  res.theta = any ? solved : hold;
  return finish(!any ? "unobservable" : all ? "converged" : "partial");
}

}  // namespace calica
