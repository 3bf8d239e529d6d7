#include "calica/tracker.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.h"

namespace calica {
namespace {

constexpr double kDeg = M_PI / 180.0;

// The three parameter groups and their place in the 8-vector tangent.
enum Group { kIntrinsics = 0, kRotation = 1, kTranslation = 2 };
constexpr int kOffset[3] = {0, 2, 5};
constexpr int kDim[3] = {2, 3, 3};
constexpr const char* kGroupName[3] = {"intrinsics", "rotation", "translation"};

using Vector8d = Eigen::Matrix<double, 8, 1>;
using Matrix8d = Eigen::Matrix<double, 8, 8>;

// One per-axis 1-sigma per tangent coordinate, in state units (rad, m).
Vector8d PerAxis(double f_px, double xi, double rot_deg, double trans_m) {
  Vector8d v;
  v << f_px, xi, rot_deg * kDeg, rot_deg * kDeg, rot_deg * kDeg, trans_m, trans_m, trans_m;
  return v;
}

// The chi-square quantile from Boost.Math (a library's inverse CDF rather
// than a hand-written series).
double Chi2Quantile(int dof, double probability) {
  return boost::math::quantile(boost::math::chi_squared_distribution<double>(dof), probability);
}

Vector8d Tangent(const Correction& c) {
  Vector8d z;
  z << c.df, c.dxi, RotationVectorFromQuaternion(c.delta.rotation), c.delta.translation;
  return z;
}

Correction FromTangent(const Vector8d& x) {
  Correction c;
  c.df = x[0];
  c.dxi = x[1];
  c.delta = Rigid3d(QuaternionFromRotationVector(x.segment<3>(2)), x.segment<3>(5));
  return c;
}

// Measurement covariance of a prediction in the tangent (tracker.h, "Measurement").
Matrix8d MeasurementNoise(const Prediction& p, const TrackerOptions& o) {
  const double k = o.noise_scale;
  const double sf = std::max(k * p.sigma_f_px, o.noise_floor_f_px);
  const double sxi = std::max(k * p.sigma_xi, o.noise_floor_xi);
  const double sr = std::max(k * p.sigma_rot_rad / std::sqrt(3.0), o.noise_floor_rot_deg * kDeg);
  const double st = std::max(k * p.sigma_trans_m, o.noise_floor_trans_m);
  const double corr = std::clamp(p.corr_f_xi, -0.99, 0.99);  // keeps the 2x2 positive definite
  Matrix8d r = Matrix8d::Zero();
  r(0, 0) = sf * sf;
  r(1, 1) = sxi * sxi;
  r(0, 1) = r(1, 0) = corr * sf * sxi;
  r.block<3, 3>(2, 2) = sr * sr * Eigen::Matrix3d::Identity();
  r.block<3, 3>(5, 5) = st * st * Eigen::Matrix3d::Identity();
  return r;
}

// The predicted-uncertainty gate of group g.
bool TooUncertain(const Prediction& p, const TrackerOptions& o, int g) {
  switch (g) {
    case kIntrinsics: return p.sigma_f_px > o.max_sigma_f_px || p.sigma_xi > o.max_sigma_xi;
    case kRotation: return p.sigma_rot_rad > o.max_sigma_rot_deg * kDeg;
    default:
      return p.sigma_trans_m > o.max_sigma_trans_m ||
             (o.translation_needs_rotation && TooUncertain(p, o, kRotation));
  }
}

std::string Join(const std::vector<std::string>& parts) {
  std::string s;
  for (const std::string& p : parts) s += (s.empty() ? "" : "; ") + p;
  return s;
}

}  // namespace

std::string TrackerOptions::Check() const {
  // Every sigma, threshold and scale: finite and > 0 (>= 0 where zero means
  // "none", the floors and the process noise). Rotations are in degrees; the
  // upper bound of 45 catches radians-sized slips where the filter's
  // small-angle view of the tangent would break anyway.
  struct Bounded {
    const char* name;
    double value;
    bool zero_ok;
    double max;
  };
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const Bounded fields[] = {
      {"max_sigma_f_px", max_sigma_f_px, false, kInf},      {"max_sigma_xi", max_sigma_xi, false, kInf},
      {"max_sigma_rot_deg", max_sigma_rot_deg, false, 45},  {"max_sigma_trans_m", max_sigma_trans_m, false, kInf},
      {"noise_scale", noise_scale, false, kInf},            {"noise_floor_f_px", noise_floor_f_px, true, kInf},
      {"noise_floor_xi", noise_floor_xi, true, kInf},       {"noise_floor_rot_deg", noise_floor_rot_deg, true, 45},
      {"noise_floor_trans_m", noise_floor_trans_m, true, kInf}, {"process_f_px", process_f_px, true, kInf},
      {"process_xi", process_xi, true, kInf},               {"process_rot_deg", process_rot_deg, true, 45},
      {"process_trans_m", process_trans_m, true, kInf},     {"initial_f_px", initial_f_px, false, kInf},
      {"initial_xi", initial_xi, false, kInf},              {"initial_rot_deg", initial_rot_deg, false, 45},
      {"initial_trans_m", initial_trans_m, false, kInf},    {"reset_f_px", reset_f_px, false, kInf},
      {"reset_xi", reset_xi, false, kInf},                  {"reset_rot_deg", reset_rot_deg, false, 45},
      {"reset_trans_m", reset_trans_m, false, kInf},        {"flag_f_px", flag_f_px, false, kInf},
      {"flag_xi", flag_xi, false, kInf},                    {"flag_rot_deg", flag_rot_deg, false, 45},
      {"flag_trans_m", flag_trans_m, false, kInf},          {"starved_f_px", starved_f_px, false, kInf},
      {"starved_xi", starved_xi, false, kInf},              {"starved_rot_deg", starved_rot_deg, false, 45},
      {"starved_trans_m", starved_trans_m, false, kInf},
  };
  for (const Bounded& b : fields) {
    const std::string name = std::string("tracker.") + b.name;
    if (!std::isfinite(b.value)) return name + ": must be finite";
    if (b.zero_ok ? b.value < 0 : b.value <= 0) return name + (b.zero_ok ? ": must be >= 0" : ": must be > 0");
    if (b.value > b.max) return name + ": must be <= 45 (degrees)";
  }
  if (!std::isfinite(iou_min) || iou_min > 1) return "tracker.iou_min: must be <= 1 (< 0: the model's gate)";
  if (!(outlier_probability > 0 && outlier_probability < 1)) return "tracker.outlier_probability: must be in (0, 1)";
  if (outlier_reset_frames < 1) return "tracker.outlier_reset_frames: must be >= 1";
  if (flag_persistence_frames < 1) return "tracker.flag_persistence_frames: must be >= 1";
  if (starved_frames < 1) return "tracker.starved_frames: must be >= 1";
  return "";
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

  // Error-state update, group by group (P is block-diagonal).
  const Vector8d z = Tangent(CorrectionBetween(belief_, prediction.predicted));
  const Matrix8d r = MeasurementNoise(prediction, o);
  Vector8d dx = Vector8d::Zero();
  bool all_updated = true, any_update = false;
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
      if (++consecutive_outliers_[g] < o.outlier_reset_frames) {
        gs.outlier = true;
        reasons.push_back(std::string("outlier: ") + kGroupName[g]);
        all_updated = false;
        continue;
      }
      // The group really stepped (a shock): forget the old belief's certainty.
      const Vector8d sr = PerAxis(o.reset_f_px, o.reset_xi, o.reset_rot_deg, o.reset_trans_m);
      p_.block(at, at, n, n) = sr.segment(at, n).cwiseProduct(sr.segment(at, n)).asDiagonal();
      gs.reset = true;
    }
    consecutive_outliers_[g] = 0;
    const Eigen::MatrixXd pg = p_.block(at, at, n, n);
    const Eigen::MatrixXd k = (pg + rg).ldlt().solve(pg).transpose();  // P S^-1 (P, S symmetric)
    dx.segment(at, n) = k * y;
    // Joseph form: stays symmetric positive definite with rounding.
    const Eigen::MatrixXd i_k = Eigen::MatrixXd::Identity(n, n) - k;
    p_.block(at, at, n, n) = i_k * pg * i_k.transpose() + k * rg * k.transpose();
    gs.updated = true;
    any_update = true;
  }
  if (any_update) {
    belief_ = ApplyCorrection(belief_, FromTangent(dx));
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
  step.f_from_nominal_px = std::abs(step.from_nominal.df);
  step.xi_from_nominal = std::abs(step.from_nominal.dxi);
  step.rot_from_nominal_deg = RotationAngle(step.from_nominal.delta.rotation) / kDeg;
  step.trans_from_nominal_m = step.from_nominal.delta.translation.norm();
  const Vector8d sd = p_.diagonal().cwiseSqrt();
  step.sigma_f_px = sd[0];
  step.sigma_xi = sd[1];
  step.sigma_rot_deg = sd.segment<3>(2).maxCoeff() / kDeg;
  step.sigma_trans_m = sd.segment<3>(5).maxCoeff();

  const bool intrinsics = GroupActive(kIntrinsics);
  step.over_threshold = step.rot_from_nominal_deg > o.flag_rot_deg || step.trans_from_nominal_m > o.flag_trans_m ||
                        (intrinsics && (step.f_from_nominal_px > o.flag_f_px || step.xi_from_nominal > o.flag_xi));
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
