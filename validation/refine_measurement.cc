#include "validation/refine_measurement.h"

#include <algorithm>
#include <cmath>

namespace calica {

double RefineReuse(const RefineLoop& loop) {
  if (!loop.enabled) return 1.0;
  return std::max(1.0, static_cast<double>(loop.window) / loop.every);
}

Prediction MeasurementFromRefine(const RefineResult& r, const Calibration& belief, double reuse) {
  constexpr double kUnseen = 1e3;
  Prediction m;
  m.believed = belief;
  m.predicted = r.theta;
  m.correction = CorrectionBetween(belief, r.theta);
  const Eigen::Vector3d s_rot(r.sigma_rot_deg[0], r.sigma_rot_deg[1], r.sigma_rot_deg[2]);
  const Eigen::Vector3d s_t(r.sigma_trans_m[0], r.sigma_trans_m[1], r.sigma_trans_m[2]);
  m.sigma_rot_rad = r.observable[kRefineRotation] ? s_rot.norm() * M_PI / 180.0 : kUnseen;  // RMS geodesic angle
  m.sigma_trans_m = r.observable[kRefineTranslation] ? s_t.maxCoeff() : kUnseen;
  const bool intrinsics = r.observable[kRefineG] && r.observable[kRefineXi];
  m.sigma_f_px = intrinsics ? r.sigma_f_px : kUnseen;
  m.sigma_xi = intrinsics ? r.sigma_xi : kUnseen;
  m.sigma_ln_g = r.observable[kRefineG] ? r.sigma_g_px / (r.theta.f / (1.0 + r.theta.xi)) : kUnseen;
  // The correlations, f with xi and across groups (xi with t_z), come with
  // the full covariance (tracker.h, "Measurement"); corr_f_xi stays unused.
  m.has_covariance = true;
  m.covariance = reuse * TangentCovariance(r, belief);
  return m;
}

}  // namespace calica
