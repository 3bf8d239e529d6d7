#include "validation/scoring.h"

#include <algorithm>

#include "core/calib_json.h"
#include "core/units.h"

namespace calica {

namespace {

using Json = nlohmann::ordered_json;

// |theta - nominal| in the flag's terms: field RMS [px], geodesic angle, |t|.
FlagDeviation DeviationFrom(const Calibration& theta, const Calibration& nominal) {
  const Correction c = CorrectionBetween(nominal, theta);
  double field_px = 0;
  ImageSpaceErrors(theta, nominal, &field_px, nullptr);
  return {field_px, RotationAngle(c.delta.rotation) * kDegPerRad, c.delta.translation.norm()};
}

// Scored frames: after the warm-up, outside [shock, shock + window).
std::vector<bool> ScoredMask(int n, const std::vector<int>& shocks, const ScoringOptions& o) {
  std::vector<bool> scored(static_cast<size_t>(n), false);
  for (int i = o.warmup_frames; i < n; ++i) scored[static_cast<size_t>(i)] = true;
  for (int s : shocks)
    for (int i = std::max(0, s); i < std::min(n, s + o.shock_settle_frames); ++i) scored[static_cast<size_t>(i)] = false;
  return scored;
}

// The per-frame errors every metric reads (gate_metrics.h), from each
// frame's FrameErrors (computed once, in `errors`). `gated`: a single pass
// counts only when its depth gates passed.
ScoredFrames ScoreFrames(const std::vector<FrameRecord>& records, bool gated, std::vector<FrameErrors>* errors) {
  ScoredFrames f;
  f.records = &records;
  errors->clear();
  for (const FrameRecord& r : records) {
    errors->push_back(FrameErrorsOf(r));
    const FrameErrors& e = errors->back();
    f.belief.push_back(e.believed);
    const bool counts = r.has_prediction && (!gated || r.gates_passed());
    f.single_pass.push_back(counts ? e.predicted : std::nullopt);
  }
  return f;
}

}  // namespace

std::vector<int> ShockFrames(const DriftSpec& drift, int frames) {
  std::vector<int> shocks;
  for (const DriftComponent& c : drift.components)
    if (c.kind == DriftKind::kShock) shocks.push_back(c.frame < 0 ? frames / 2 : c.frame);
  std::sort(shocks.begin(), shocks.end());
  return shocks;
}

SequenceScore ScoreSequence(const std::vector<FrameRecord>& records, const Calibration& nominal,
                            const std::vector<int>& shock_frames, const FlagThresholds& flags,
                            const ScoringOptions& o, const ReprojectionScore& reprojection) {
  SequenceScore score;
  ScoredFrames f = ScoreFrames(records, /*gated=*/true, &score.frames);
  for (const FrameRecord& r : records) f.truth_deviation.push_back(DeviationFrom(r.truth, nominal));
  const FrameRecord* last_measured = nullptr;
  for (const FrameRecord& r : records) {
    if (r.measured) last_measured = &r;
    f.cadence_floor.push_back(last_measured ? ComputeErrors(last_measured->truth, r.truth) : CalibrationErrors{});
  }
  f.scored = ScoredMask(f.size(), shock_frames, o);
  f.shocks = shock_frames;
  f.flags = flags;
  f.options = o;
  f.reprojection = reprojection;
  score.single_pass = SectionJson(f, "single_pass");
  score.tracking = SectionJson(f, "tracking");
  score.robustness = SectionJson(f, "robustness");
  return score;
}

KittiScore ScoreKitti(const std::vector<FrameRecord>& records) {
  // The paper evaluates every injected sample (the gates are reported, not applied).
  KittiScore k;
  ScoredFrames f = ScoreFrames(records, /*gated=*/false, &k.frames);
  f.tracked = false;
  f.scored.assign(records.size(), false);
  k.single_pass = SectionJson(f, "single_pass");
  k.tracking = SectionJson(f, "tracking");
  CalibrationErrorSums single, none, net;
  int gates_passed = 0;
  for (size_t i = 0; i < records.size(); ++i) {
    single.Add(*f.single_pass[i]);
    none.Add(f.belief[i]);
    if (k.frames[i].net) net.Add(*k.frames[i].net);
    gates_passed += records[i].gates_passed() ? 1 : 0;
  }
  k.no_correction = CalibrationErrorsToJson(none.Mean());
  k.net = net.n > 0 ? CalibrationErrorsToJson(net.Mean()) : Json(nullptr);
  const CalibrationErrors mean = single.Mean();
  // DESIGN.md "The paper in one paragraph": KITTI single pass 0.154 deg, 0.059 m.
  k.paper_table = {{"samples", single.n},
                   {"gates_passed", gates_passed},
                   {"rot_axis_mean_deg", mean.rot_axis_mean_deg},
                   {"roll_deg", mean.rot_axis_deg.x()},
                   {"pitch_deg", mean.rot_axis_deg.y()},
                   {"yaw_deg", mean.rot_axis_deg.z()},
                   {"trans_axis_mean_m", mean.trans_axis_mean_m},
                   {"x_m", mean.trans_axis_m.x()},
                   {"y_m", mean.trans_axis_m.y()},
                   {"z_m", mean.trans_axis_m.z()},
                   {"f_err_px", mean.f_err_px},
                   {"xi_err", mean.xi_err},
                   {"paper_rot_axis_mean_deg", 0.154},
                   {"paper_trans_axis_mean_m", 0.059}};
  return k;
}

}  // namespace calica
