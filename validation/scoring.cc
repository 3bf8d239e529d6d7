#include "validation/scoring.h"

#include <algorithm>
#include <cmath>

#include "core/calib_json.h"

namespace calica {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

using Json = nlohmann::ordered_json;

// A JSON number, or null for "not measured" (JSON cannot hold NaN).
template <typename T>
Json NumberOrNull(bool known, T value) {
  return known ? Json(value) : Json(nullptr);
}

struct Deviation {
  double f_px, xi, rot_deg, trans_m;
};

// |theta - nominal| in the flag's terms: |df|, |dxi|, geodesic angle, |t|.
Deviation DeviationFrom(const Calibration& theta, const Calibration& nominal) {
  const Correction c = CorrectionBetween(nominal, theta);
  return {std::abs(c.df), std::abs(c.dxi), RotationAngle(c.delta.rotation) * kRadToDeg, c.delta.translation.norm()};
}

bool Exceeds(const Deviation& d, const FlagThresholds& t, double fraction) {
  if (d.rot_deg > fraction * t.rot_deg || d.trans_m > fraction * t.trans_m) return true;
  return t.intrinsics && (d.f_px > fraction * t.f_px || d.xi > fraction * t.xi);
}

// Scored frames: after the warm-up, outside [shock, shock + window).
std::vector<bool> ScoredMask(int n, const std::vector<int>& shocks, const ScoringOptions& o) {
  std::vector<bool> scored(static_cast<size_t>(n), false);
  for (int i = o.warmup_frames; i < n; ++i) scored[static_cast<size_t>(i)] = true;
  for (int s : shocks)
    for (int i = std::max(0, s); i < std::min(n, s + o.shock_settle_frames); ++i) scored[static_cast<size_t>(i)] = false;
  return scored;
}

class Mean {
 public:
  void Add(double x) { sum_ += x, ++n_; }
  bool empty() const { return n_ == 0; }
  int count() const { return n_; }
  double mean() const { return n_ ? sum_ / n_ : 0.0; }
  double rms() const { return n_ ? std::sqrt(sum_ / n_) : 0.0; }  // when fed squares

 private:
  double sum_ = 0;
  int n_ = 0;
};

Json SinglePass(const std::vector<FrameRecord>& records) {
  Mean rot_axis, rot_geo, trans_axis, trans_norm, f, xi, field, overlay;
  for (const FrameRecord& r : records) {
    if (!r.has_prediction || !r.gates_passed) continue;
    const CalibrationErrors e = ComputeErrors(r.predicted, r.truth);
    rot_axis.Add(e.rot_axis_mean_deg), rot_geo.Add(e.rot_geodesic_deg), trans_axis.Add(e.trans_axis_mean_m);
    trans_norm.Add(e.trans_norm_m), f.Add(e.f_err_px), xi.Add(e.xi_err);
    field.Add(e.field_rms_px), overlay.Add(e.overlay_rms_px);
  }
  const bool k = !rot_geo.empty();
  Json j;
  j["rot_axis_mean_deg"] = NumberOrNull(k, rot_axis.mean());
  j["rot_geodesic_deg"] = NumberOrNull(k, rot_geo.mean());
  j["trans_axis_mean_m"] = NumberOrNull(k, trans_axis.mean());
  j["trans_norm_m"] = NumberOrNull(k, trans_norm.mean());
  j["f_err_px"] = NumberOrNull(k, f.mean());
  j["xi_err"] = NumberOrNull(k, xi.mean());
  j["field_rms_px"] = NumberOrNull(k, field.mean());
  j["overlay_rms_px"] = NumberOrNull(k, overlay.mean());
  j["reproj_rmse_px"] = nullptr;           // checkerboard scenarios fill these (runner.h)
  j["reproj_rmse_baseline_px"] = nullptr;
  j["frames_scored"] = rot_geo.count();
  return j;
}

// Frames from `shock` until the errors stay under the limits for `hold`
// frames; `settled` false when that never happens before `end`.
int SettleFrames(const std::vector<CalibrationErrors>& err, int shock, int end, const ScoringOptions& o,
                 bool* settled) {
  int run = 0;
  for (int i = shock; i < end; ++i) {
    const bool under = err[static_cast<size_t>(i)].rot_geodesic_deg < o.settle_rot_deg &&
                       (o.settle_trans_m <= 0 || err[static_cast<size_t>(i)].trans_norm_m < o.settle_trans_m);
    run = under ? run + 1 : 0;
    if (run >= o.settle_hold_frames) {
      *settled = true;
      return i - o.settle_hold_frames + 1 - shock;
    }
  }
  *settled = false;
  return end - shock;
}

}  // namespace

FlagThresholds FlagThresholds::FromTracker(const TrackerOptions& o, bool model_predicts_intrinsics) {
  FlagThresholds t;
  t.f_px = o.flag_f_px;
  t.xi = o.flag_xi;
  t.rot_deg = o.flag_rot_deg;
  t.trans_m = o.flag_trans_m;
  t.intrinsics = o.track_intrinsics && model_predicts_intrinsics;
  return t;
}

std::vector<int> ShockFrames(const DriftSpec& drift, int frames) {
  std::vector<int> shocks;
  for (const DriftComponent& c : drift.components)
    if (c.kind == DriftKind::kShock) shocks.push_back(c.frame < 0 ? frames / 2 : c.frame);
  std::sort(shocks.begin(), shocks.end());
  return shocks;
}

SequenceScore ScoreSequence(const std::vector<FrameRecord>& records, const Calibration& nominal,
                            const std::vector<int>& shock_frames, const FlagThresholds& flags,
                            const ScoringOptions& o) {
  const int n = static_cast<int>(records.size());
  SequenceScore score;
  score.single_pass = SinglePass(records);

  std::vector<CalibrationErrors> err;
  std::vector<Deviation> truth_dev;
  for (const FrameRecord& r : records) {
    err.push_back(ComputeErrors(r.believed, r.truth));
    truth_dev.push_back(DeviationFrom(r.truth, nominal));
  }
  const std::vector<bool> scored = ScoredMask(n, shock_frames, o);

  // Tracking RMSEs and the same-frame single-pass means for the ratios.
  Mean rot2, trans2, f2, xi2, field2, overlay2, sp_rot, sp_trans, tr_rot_g, tr_trans_g;
  double max_rot = 0, max_trans = 0;
  for (int i = 0; i < n; ++i) {
    if (!scored[static_cast<size_t>(i)]) continue;
    const CalibrationErrors& e = err[static_cast<size_t>(i)];
    rot2.Add(e.rot_geodesic_deg * e.rot_geodesic_deg), trans2.Add(e.trans_norm_m * e.trans_norm_m);
    f2.Add(e.f_err_px * e.f_err_px), xi2.Add(e.xi_err * e.xi_err);
    field2.Add(e.field_rms_px * e.field_rms_px), overlay2.Add(e.overlay_rms_px * e.overlay_rms_px);
    max_rot = std::max(max_rot, e.rot_geodesic_deg), max_trans = std::max(max_trans, e.trans_norm_m);
    const FrameRecord& r = records[static_cast<size_t>(i)];
    if (r.has_prediction && r.gates_passed) {
      const CalibrationErrors p = ComputeErrors(r.predicted, r.truth);
      sp_rot.Add(p.rot_geodesic_deg), sp_trans.Add(p.trans_norm_m);
      tr_rot_g.Add(e.rot_geodesic_deg * e.rot_geodesic_deg), tr_trans_g.Add(e.trans_norm_m * e.trans_norm_m);
    }
  }
  Json& t = score.tracking;
  const bool k = !rot2.empty();
  t["rot_rmse_deg"] = NumberOrNull(k, rot2.rms());
  t["trans_rmse_m"] = NumberOrNull(k, trans2.rms());
  t["f_rmse_px"] = NumberOrNull(k, f2.rms());
  t["xi_rmse"] = NumberOrNull(k, xi2.rms());
  t["field_rms_px"] = NumberOrNull(k, field2.rms());
  t["overlay_rms_px"] = NumberOrNull(k, overlay2.rms());
  t["final_rot_err_deg"] = NumberOrNull(n > 0, n ? err.back().rot_geodesic_deg : 0.0);
  t["final_trans_err_m"] = NumberOrNull(n > 0, n ? err.back().trans_norm_m : 0.0);

  // Settling after each shock (until the next shock or the end).
  int settle = 0;
  bool all_settled = true, any_shock = false;
  for (size_t s = 0; s < shock_frames.size(); ++s) {
    const int begin = shock_frames[s];
    if (begin < 0 || begin >= n) continue;
    const int end = s + 1 < shock_frames.size() ? std::min(n, shock_frames[s + 1]) : n;
    bool settled = false;
    settle = std::max(settle, SettleFrames(err, begin, end, o, &settled));
    all_settled = all_settled && settled;
    any_shock = true;
  }
  t["settle_frames"] = NumberOrNull(any_shock, settle);
  t["settled"] = any_shock ? Json(all_settled) : Json(nullptr);

  // Detection delay: from the first frame that needs a flag.
  int needs = -1;
  for (int i = 0; i < n && needs < 0; ++i)
    if (Exceeds(truth_dev[static_cast<size_t>(i)], flags, 1.0)) needs = i;
  int delay = 0, missed = 0;
  if (needs >= 0) {
    int raised = -1;
    for (int i = needs; i < n && raised < 0; ++i)
      if (records[static_cast<size_t>(i)].miscalibrated) raised = i;
    delay = raised >= 0 ? raised - needs : n - needs;
    missed = raised >= 0 ? 0 : 1;
  }
  t["detect_delay_frames"] = NumberOrNull(needs >= 0, delay);
  t["missed_detections"] = missed;

  int false_alarms = 0;
  for (int i = 0; i < n; ++i) {
    const bool rising = records[static_cast<size_t>(i)].miscalibrated &&
                        (i == 0 || !records[static_cast<size_t>(i - 1)].miscalibrated);
    if (rising && !Exceeds(truth_dev[static_cast<size_t>(i)], flags, o.false_alarm_fraction)) ++false_alarms;
  }
  t["false_alarms"] = false_alarms;
  const bool kr = !sp_rot.empty() && sp_rot.mean() > 0;
  const bool kt = !sp_trans.empty() && sp_trans.mean() > 0;
  t["rot_rmse_over_single_pass"] = NumberOrNull(kr, kr ? tr_rot_g.rms() / sp_rot.mean() : 0.0);
  t["trans_rmse_over_single_pass"] = NumberOrNull(kt, kt ? tr_trans_g.rms() / sp_trans.mean() : 0.0);
  t["frames_scored"] = rot2.count();

  // Robustness.
  Json& rb = score.robustness;
  rb["max_rot_err_deg"] = NumberOrNull(k, max_rot);
  rb["max_trans_err_m"] = NumberOrNull(k, max_trans);
  int rejected = 0, starved = 0, unreported = 0, no_update_run = 0;
  int wall_frames = 0, wall_rejected = 0;
  double wall_rot = 0, wall_trans = 0;
  bool wall_measured = false;
  for (int i = 0; i < n; ++i) {
    const FrameRecord& r = records[static_cast<size_t>(i)];
    no_update_run = r.any_update ? 0 : no_update_run + 1;
    if (!scored[static_cast<size_t>(i)]) continue;
    rejected += r.accepted ? 0 : 1;
    starved += r.starved ? 1 : 0;
    if (no_update_run >= o.starved_window && !r.starved) ++unreported;
    if (r.wall_fraction >= 0) wall_measured = true;
    if (r.wall_fraction >= o.wall_min_fraction) {
      ++wall_frames;
      wall_rejected += r.accepted ? 0 : 1;
      wall_rot = std::max(wall_rot, err[static_cast<size_t>(i)].rot_geodesic_deg);
      wall_trans = std::max(wall_trans, err[static_cast<size_t>(i)].trans_norm_m);
    }
  }
  rb["rejected_fraction"] = NumberOrNull(k, k ? double(rejected) / rot2.count() : 0.0);
  rb["starved_frames"] = starved;
  rb["unreported_starved_frames"] = unreported;
  if (wall_measured) {
    rb["wall_frames"] = wall_frames;
    rb["max_rot_err_in_view_deg"] = NumberOrNull(wall_frames > 0, wall_rot);
    rb["max_trans_err_in_view_m"] = NumberOrNull(wall_frames > 0, wall_trans);
    rb["in_view_rejected_fraction"] = NumberOrNull(wall_frames > 0, wall_frames ? double(wall_rejected) / wall_frames : 0.0);
  }
  return score;
}

nlohmann::ordered_json DeviationJson(const Calibration& theta, const Calibration& nominal) {
  const Correction c = CorrectionBetween(nominal, theta);
  const Eigen::Vector3d r = RotationVectorFromQuaternion(c.delta.rotation) * kRadToDeg;
  const Eigen::Vector3d& tr = c.delta.translation;
  return {{"f_px", c.df}, {"xi", c.dxi}, {"rot_deg", {r.x(), r.y(), r.z()}}, {"trans_m", {tr.x(), tr.y(), tr.z()}}};
}

namespace {
Json ErrorJson(const Calibration& theta, const Calibration& truth) {
  const CalibrationErrors e = ComputeErrors(theta, truth);
  return {{"rot_deg", e.rot_geodesic_deg}, {"trans_m", e.trans_norm_m}, {"f_px", e.f_err_px}, {"xi", e.xi_err}};
}
}  // namespace

nlohmann::ordered_json PerFrameJson(const FrameRecord& r, const Calibration& nominal) {
  Json j;
  j["frame"] = r.frame;
  j["true"] = CalibrationToJson(r.truth);
  j["believed"] = CalibrationToJson(r.believed);
  j["predicted"] = r.has_prediction ? CalibrationToJson(r.predicted) : Json(nullptr);
  j["accepted"] = r.accepted;
  j["confidence"] = r.has_prediction ? Json({{"sigma_f_px", r.sigma_f_px},
                                            {"sigma_xi", r.sigma_xi},
                                            {"sigma_rot_deg", r.sigma_rot_deg},
                                            {"sigma_trans_m", r.sigma_trans_m}})
                                     : Json(nullptr);
  j["gates"] = {{"sift_keypoints", r.sift_keypoints}, {"iou", r.iou}, {"passed", r.gates_passed}};
  j["rejected_by"] = r.rejected_by;
  j["miscalibrated"] = r.miscalibrated;
  j["starved"] = r.starved;
  j["deviation"] = {{"true", DeviationJson(r.truth, nominal)},
                    {"believed", DeviationJson(r.believed, nominal)},
                    {"predicted", r.has_prediction ? DeviationJson(r.predicted, nominal) : Json(nullptr)}};
  j["errors"] = {{"believed", ErrorJson(r.believed, r.truth)},
                 {"predicted", r.has_prediction ? ErrorJson(r.predicted, r.truth) : Json(nullptr)}};
  if (r.wall_fraction >= 0) j["wall_fraction"] = r.wall_fraction;
  return j;
}

}  // namespace calica
