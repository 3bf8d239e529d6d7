#include "calica/tracker/tracker.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/theta_tangent.h"
#include "core/units.h"

namespace calica {
namespace {

// The three parameter groups and their place in the 8-vector tangent
// (core/theta_tangent.h).
enum Group { kIntrinsics = 0, kRotation = 1, kTranslation = 2 };
constexpr int kOffset[3] = {ThetaTangent::kIntrinsics, ThetaTangent::kRotation, ThetaTangent::kTranslation};
constexpr int kDim[3] = {2, 3, 3};
constexpr const char* kGroupName[3] = {"intrinsics", "rotation", "translation"};

using Vector8d = ThetaTangent::Vector;
using Matrix8d = Eigen::Matrix<double, ThetaTangent::kDim, ThetaTangent::kDim>;

// One per-axis 1-sigma per tangent coordinate, in state units (rad, m).
Vector8d PerAxis(double f_px, double xi, double rot_deg, double trans_m) {
  Vector8d v;
  v << f_px, xi, rot_deg * kRadPerDeg, rot_deg * kRadPerDeg, rot_deg * kRadPerDeg, trans_m, trans_m, trans_m;
  return v;
}

// The chi-square quantile from Boost.Math (a library's inverse CDF rather
// than a hand-written series).
double Chi2Quantile(int dof, double probability) {
  return boost::math::quantile(boost::math::chi_squared_distribution<double>(dof), probability);
}

// Measurement covariance of a prediction in the tangent (tracker.h, "Measurement").
Matrix8d MeasurementNoise(const Prediction& p, const TrackerOptions& o) {
  const double k = o.noise_scale;
  const double sf = std::max(k * p.sigma_f_px, o.noise_floor_f_px);
  const double sxi = std::max(k * p.sigma_xi, o.noise_floor_xi);
  const double sr = std::max(k * p.sigma_rot_rad / std::sqrt(3.0), o.noise_floor_rot_deg * kRadPerDeg);
  const double st = std::max(k * p.sigma_trans_m, o.noise_floor_trans_m);
  const double corr = std::clamp(p.corr_f_xi, -0.99, 0.99);  // keeps the 2x2 positive definite
  Matrix8d r = Matrix8d::Zero();
  r(0, 0) = sf * sf;
  r(1, 1) = sxi * sxi;
  r(0, 1) = r(1, 0) = corr * sf * sxi;
  r.block<3, 3>(2, 2) = sr * sr * Eigen::Matrix3d::Identity();
  r.block<3, 3>(5, 5) = st * st * Eigen::Matrix3d::Identity();
  if (!p.has_covariance) return r;
  // R = D C D: C the estimate's correlations, D its per-axis sigmas times
  // noise_scale, floored; coordinates it has no variance for keep the rows
  // above, uncorrelated.
  const Vector8d floor = PerAxis(o.noise_floor_f_px, o.noise_floor_xi, o.noise_floor_rot_deg, o.noise_floor_trans_m);
  Vector8d d = r.diagonal().cwiseSqrt();
  const Vector8d var = p.covariance.diagonal();
  std::vector<int> known;
  for (int i = 0; i < ThetaTangent::kDim; ++i)
    if (var[i] > 0 && std::isfinite(var[i])) d[i] = std::max(k * std::sqrt(var[i]), floor[i]), known.push_back(i);
  for (int i : known) r.row(i).setZero(), r.col(i).setZero();
  for (int i : known)
    for (int j : known) r(i, j) = d[i] * d[j] * p.covariance(i, j) / std::sqrt(var[i] * var[j]);
  return r;
}

// The predicted-uncertainty gate of group g.
bool TooUncertain(const Prediction& p, const TrackerOptions& o, int g) {
  switch (g) {
    case kIntrinsics: return p.sigma_f_px > o.max_sigma_f_px || p.sigma_xi > o.max_sigma_xi;
    case kRotation: return p.sigma_rot_rad > o.max_sigma_rot_deg * kRadPerDeg;
    default:
      return p.sigma_trans_m > o.max_sigma_trans_m ||
             (o.translation_needs_rotation && TooUncertain(p, o, kRotation));
  }
}

// Whether measurements y_j (noise R_j) of one quantity agree: the chi-square
// of their deviations from the weighted mean, sum (y_j - m)^T R_j^-1 (y_j - m)
// with m = (sum R_j^-1)^-1 sum R_j^-1 y_j, within the `probability` quantile
// of n (k - 1) degrees of freedom (k measurements of dimension n).
bool Consistent(const std::vector<OutlierMeasurement>& ms, double probability) {
  if (ms.size() < 2) return true;
  const Eigen::Index n = ms[0].y.size();
  std::vector<Eigen::MatrixXd> r_inv;
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  for (const auto& m : ms) {
    r_inv.push_back(m.r.ldlt().solve(Eigen::MatrixXd::Identity(n, n)));
    info += r_inv.back();
    b += r_inv.back() * m.y;
  }
  const Eigen::VectorXd mean = info.ldlt().solve(b);
  double chi2 = 0;
  for (size_t j = 0; j < ms.size(); ++j) chi2 += (ms[j].y - mean).dot(r_inv[j] * (ms[j].y - mean));
  return chi2 <= Chi2Quantile(static_cast<int>(n * (static_cast<Eigen::Index>(ms.size()) - 1)), probability);
}

std::string Join(const std::vector<std::string>& parts) {
  std::string s;
  for (const std::string& p : parts) s += (s.empty() ? "" : "; ") + p;
  return s;
}

}  // namespace

std::string TrackerOptionError(TrackerOptionDomain domain, double value) {
  using D = TrackerOptionDomain;
  switch (domain) {
    case D::kGateLimit: return std::isfinite(value) && value <= 1 ? "" : "must be <= 1 (< 0: the model's gate)";
    case D::kProbability: return value > 0 && value < 1 ? "" : "must be in (0, 1)";
    default: break;
  }
  const bool zero_ok = domain == D::kNonNegative || domain == D::kNonNegativeDeg;
  const bool degrees = domain == D::kPositiveDeg || domain == D::kNonNegativeDeg;
  if (!std::isfinite(value)) return "must be finite";
  if (zero_ok ? value < 0 : value <= 0) return zero_ok ? "must be >= 0" : "must be > 0";
  if (degrees && value > 45) return "must be <= 45 (degrees)";
  return "";
}

std::string TrackerCountError(int min, int value) {
  return value >= min ? "" : "must be >= " + std::to_string(min);
}

namespace {

// The first failing option of the field list, as "tracker.NAME: reason".
struct CheckVisitor {
  std::string error;
  void Note(const char* name, const std::string& reason) {
    if (error.empty() && !reason.empty()) error = std::string("tracker.") + name + ": " + reason;
  }
  void Real(const char* name, double value, TrackerOptionDomain domain) { Note(name, TrackerOptionError(domain, value)); }
  void Count(const char* name, int value, int min) { Note(name, TrackerCountError(min, value)); }
  void Flag(const char*, bool) {}
};

}  // namespace

std::string TrackerOptions::Check() const {
  CheckVisitor v;
  VisitTrackerOptions(v, *this);
  return v.error;
}

Tracker::Tracker(const Calibration& nominal, const TrackerOptions& options)
    : options_(options), nominal_(nominal), belief_(nominal) {
  if (std::string e = options.Check(); !e.empty()) throw ConfigError(e);
  if (std::string e = nominal.Validate(); !e.empty()) throw ConfigError("tracker nominal theta: " + e);
  const Vector8d s0 = PerAxis(options.initial_f_px, options.initial_xi, options.initial_rot_deg, options.initial_trans_m);
  p_ = s0.cwiseProduct(s0).asDiagonal();
}

void Tracker::AddProcessNoise() {
  const TrackerOptions& o = options_;
  const Vector8d q = PerAxis(o.process_f_px, o.process_xi, o.process_rot_deg, o.process_trans_m);
  p_ += q.cwiseProduct(q).asDiagonal();
}

bool Tracker::GroupActive(int g) const {
  if (g == kIntrinsics) return options_.track_intrinsics && predicts_intrinsics_;
  return predicts_extrinsics_;
}

TrackerStep Tracker::Update(const Prediction& prediction) {
  const TrackerOptions& o = options_;
  TrackerStep step;
  step.frame = frame_;
  AddProcessNoise();
  predicts_intrinsics_ = prediction.predicts_intrinsics;
  predicts_extrinsics_ = prediction.predicts_extrinsics;

  std::vector<std::string> reasons;
  const bool sift_ok = o.sift_min_keypoints < 0 ? prediction.passed_sift : prediction.sift_keypoints >= o.sift_min_keypoints;
  const bool iou_ok = o.iou_min < 0 ? prediction.passed_iou : prediction.iou >= o.iou_min;
  if (!sift_ok) reasons.push_back("sift");
  if (!iou_ok) reasons.push_back("iou");
  TrackerGroupStep* groups[3] = {&step.intrinsics, &step.rotation, &step.translation};
  for (int g = 0; g < 3; ++g) groups[g]->active = GroupActive(g);
  if (!reasons.empty()) {
    step.rejected_by = Join(reasons);
    return Finish(step, false);
  }

  // The groups' tests on their marginals, then one joint update of the
  // groups that pass.
  const Vector8d z = ThetaTangent::Between(belief_, prediction.predicted).ToVector();
  const Matrix8d r = MeasurementNoise(prediction, o);
  std::vector<int> used;  // tangent coordinates measured in this update
  // Whether rotation and translation are coupled, in P or in R (below).
  const bool mount_coupled = !p_.block<3, 3>(kOffset[kRotation], kOffset[kTranslation]).isZero(0) ||
                             !r.block<3, 3>(kOffset[kRotation], kOffset[kTranslation]).isZero(0);
  bool all_updated = true;
  for (int g = 0; g < 3; ++g) {
    TrackerGroupStep& gs = *groups[g];
    if (!gs.active) continue;
    const int at = kOffset[g], n = kDim[g];
    if (TooUncertain(prediction, o, g)) {
      gs.uncertain = true;
      reasons.push_back(std::string("uncertainty: ") + kGroupName[g]);
      all_updated = false;
      continue;
    }
    const Eigen::VectorXd y = z.segment(at, n);
    const Eigen::MatrixXd rg = r.block(at, at, n, n);
    gs.chi2_limit = Chi2Quantile(n, o.outlier_probability);
    gs.mahalanobis2 = y.dot((p_.block(at, at, n, n) + rg).ldlt().solve(y));
    if (o.outlier_test && gs.mahalanobis2 > gs.chi2_limit) {
      // The running outliers of the group; a step is taken when
      // outlier_reset_frames of them agree with each other (or the caller
      // confirmed it). Scattered outliers are bad measurements: the oldest
      // is dropped.
      std::vector<OutlierMeasurement>& recent = recent_outliers_[g];
      recent.push_back({y, rg});
      const bool full = static_cast<int>(recent.size()) >= o.outlier_reset_frames;
      const bool confirmed = prediction.confirmed_step && g != kIntrinsics;  // prediction.h
      if (!confirmed && !(full && Consistent(recent, o.outlier_probability))) {
        if (full) recent.erase(recent.begin());
        gs.outlier = true;
        reasons.push_back(std::string("outlier: ") + kGroupName[g]);
        all_updated = false;
        continue;
      }
      // The group really stepped (a shock).
      ResetGroup(g);
      gs.reset = true;
    }
    recent_outliers_[g].clear();
    for (int i = 0; i < n; ++i) used.push_back(at + i);
    gs.updated = true;
  }
  // Where rotation and translation are coupled, a reset of one also resets
  // the other (a mount steps as a rigid body): the other's stale certainty
  // would pull the stepped group through the coupling. Uncoupled, the other
  // group keeps its certainty, as its own test passed.
  if (mount_coupled && groups[kRotation]->reset != groups[kTranslation]->reset)
    for (int g : {kRotation, kTranslation})
      if (!groups[g]->reset && groups[g]->active) ResetGroup(g), recent_outliers_[g].clear(), groups[g]->reset = true;
  const bool any_update = !used.empty();
  if (any_update) {
    // H selects the used coordinates: K = P H^T (H P H^T + R_u)^-1, and the
    // Joseph form (I - K H) P (I - K H)^T + K R_u K^T stays symmetric
    // positive definite with rounding.
    const Eigen::Index m = static_cast<Eigen::Index>(used.size());
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(m, ThetaTangent::kDim);
    for (Eigen::Index a = 0; a < m; ++a) h(a, used[static_cast<size_t>(a)]) = 1.0;
    const Eigen::MatrixXd ru = h * r * h.transpose();
    const Eigen::MatrixXd ph = p_ * h.transpose();
    const Eigen::MatrixXd k = (h * ph + ru).ldlt().solve(ph.transpose()).transpose();
    const Vector8d dx = k * (h * z);
    const Matrix8d i_kh = Matrix8d::Identity() - k * h;
    p_ = i_kh * p_ * i_kh.transpose() + k * ru * k.transpose();
    p_ = 0.5 * (p_ + p_.transpose()).eval();
    belief_ = ApplyCorrection(belief_, ThetaTangent::FromVector(dx).ToCorrection());
    // xi >= 0 is the USM's domain. An update that steps below it is projected
    // onto xi = 0 at its centre magnification f / (1 + xi), the quantity the
    // image constrains best (as the predictor does, CorrectionFromOutputs).
    if (belief_.xi < 0) {
      belief_.f /= 1.0 + belief_.xi;
      belief_.xi = 0;
    }
  }
  step.accepted = any_update && all_updated;
  step.rejected_by = Join(reasons);
  if (!any_update && reasons.empty()) step.rejected_by = "no active parameter group";
  return Finish(step, any_update);
}

// Forgets group g's certainty and its correlations with the other groups:
// its rows and columns of P become diag(reset_*^2).
void Tracker::ResetGroup(int g) {
  const TrackerOptions& o = options_;
  const int at = kOffset[g], n = kDim[g];
  const Vector8d sr = PerAxis(o.reset_f_px, o.reset_xi, o.reset_rot_deg, o.reset_trans_m);
  p_.middleRows(at, n).setZero();
  p_.middleCols(at, n).setZero();
  p_.block(at, at, n, n) = sr.segment(at, n).cwiseProduct(sr.segment(at, n)).asDiagonal();
}

TrackerStep Tracker::Skip(const std::string& reason) {
  TrackerStep step;
  step.frame = frame_;
  AddProcessNoise();
  step.intrinsics.active = GroupActive(kIntrinsics);
  step.rotation.active = GroupActive(kRotation);
  step.translation.active = GroupActive(kTranslation);
  step.rejected_by = reason.empty() ? "no prediction" : reason;
  return Finish(step, false);
}

TrackerStep Tracker::Finish(TrackerStep step, bool any_update) {
  const TrackerOptions& o = options_;
  frames_without_update_ = any_update ? 0 : frames_without_update_ + 1;
  ++frame_;

  step.belief = belief_;
  step.from_nominal = CorrectionBetween(nominal_, belief_);
  ImageSpaceErrors(belief_, nominal_, &step.field_from_nominal_px, nullptr);
  step.rot_from_nominal_deg = RotationAngle(step.from_nominal.delta.rotation) / kRadPerDeg;
  step.trans_from_nominal_m = step.from_nominal.delta.translation.norm();
  const Vector8d sd = p_.diagonal().cwiseSqrt();
  step.sigma_f_px = sd[0];
  step.sigma_xi = sd[1];
  step.sigma_rot_deg = sd.segment<3>(2).maxCoeff() / kRadPerDeg;
  step.sigma_trans_m = sd.segment<3>(5).maxCoeff();

  const bool intrinsics = GroupActive(kIntrinsics);
  step.over_threshold = step.rot_from_nominal_deg > o.flag_rot_deg || step.trans_from_nominal_m > o.flag_trans_m ||
                        (intrinsics && step.field_from_nominal_px > o.flag_field_px);
  over_threshold_run_ = step.over_threshold ? over_threshold_run_ + 1 : 0;
  step.miscalibrated = over_threshold_run_ >= o.flag_persistence_frames;

  step.frames_without_update = frames_without_update_;
  const bool extrinsics = GroupActive(kRotation);
  step.starved = frames_without_update_ >= o.starved_frames ||
                 (extrinsics && (step.sigma_rot_deg > o.starved_rot_deg || step.sigma_trans_m > o.starved_trans_m)) ||
                 (intrinsics && (step.sigma_f_px > o.starved_f_px || step.sigma_xi > o.starved_xi));
  return step;
}

}  // namespace calica
