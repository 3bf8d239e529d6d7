#include "validation/gate_metrics.h"

#include <algorithm>
#include <cmath>

#include "core/calib_json.h"

namespace calica {

namespace {

using Json = nlohmann::ordered_json;
using Value = std::optional<Json>;
using Frames = ScoredFrames;

// A JSON number, or null for "not measured" (JSON cannot hold NaN).
template <typename T>
Json NumberOrNull(bool known, T value) {
  return known ? Json(value) : Json(nullptr);
}

// Single passes that count (sim: the depth gates passed; kitti: every
// sample, as the paper evaluates them): sums of core's errors, in frame order.
CalibrationErrorSums SinglePassSums(const Frames& f) {
  CalibrationErrorSums sums;
  for (const auto& e : f.single_pass)
    if (e) sums.Add(*e);
  return sums;
}

// The mean single-pass error `member`, null when no pass counts.
Value SinglePassMean(const Frames& f, double CalibrationErrors::*member) {
  const CalibrationErrorSums sums = SinglePassSums(f);
  return NumberOrNull(sums.n > 0, sums.Mean().*member);
}

// kitti: the mean of `member` over the samples / that of the believed theta
// (no correction); < 1 is an improvement, null without a deviation.
Value OverNoCorrection(const Frames& f, double CalibrationErrors::*member) {
  if (f.tracked) return std::nullopt;
  CalibrationErrorSums none;
  for (const CalibrationErrors& e : f.belief) none.Add(e);
  const double a = SinglePassSums(f).Mean().*member, b = none.Mean().*member;
  return b > 0 ? Json(a / b) : Json(nullptr);
}

// Tracking RMS of an error over the scored frames, sqrt(mean of squares), of
// the belief or (`of` = &ScoredFrames::cadence_floor) of the cadence floor.
Value TrackedRms(const Frames& f, double CalibrationErrors::*member, bool kitti_null,
                 std::vector<CalibrationErrors> ScoredFrames::*of = &ScoredFrames::belief) {
  if (!f.tracked) return kitti_null ? Value(Json(nullptr)) : std::nullopt;
  const std::vector<CalibrationErrors>& errors = f.*of;
  double sum = 0;
  int n = 0;
  for (int i = 0; i < f.size(); ++i)
    if (f.scored[i]) sum += errors[i].*member * (errors[i].*member), ++n;
  return NumberOrNull(n > 0, n ? std::sqrt(sum / n) : 0.0);
}

int ScoredCount(const Frames& f) { return static_cast<int>(std::count(f.scored.begin(), f.scored.end(), true)); }

Value FinalError(const Frames& f, double CalibrationErrors::*member) {
  if (!f.tracked) return Json(nullptr);
  return NumberOrNull(f.size() > 0, f.size() ? f.belief.back().*member : 0.0);
}

// Frames from `shock` until the errors stay under the settle limits for
// settle_hold_frames frames; `settled` false when that never happens before `end`.
int SettleFrames(const Frames& f, int shock, int end, bool* settled) {
  const ScoringOptions& o = f.options;
  int run = 0;
  for (int i = shock; i < end; ++i) {
    const CalibrationErrors& e = f.belief[i];
    const bool under = e.rot_geodesic_deg < o.settle_rot_deg && (o.settle_trans_m <= 0 || e.trans_norm_m < o.settle_trans_m);
    run = under ? run + 1 : 0;
    if (run >= o.settle_hold_frames) {
      *settled = true;
      return i - o.settle_hold_frames + 1 - shock;
    }
  }
  *settled = false;
  return end - shock;
}

// The largest settle time over the shocks (each until the next shock or the end).
struct Settling {
  int frames = 0;
  bool all_settled = true, any_shock = false;
};
Settling Settle(const Frames& f) {
  Settling s;
  const int n = f.size();
  for (size_t k = 0; k < f.shocks.size(); ++k) {
    const int begin = f.shocks[k];
    if (begin < 0 || begin >= n) continue;
    const int end = k + 1 < f.shocks.size() ? std::min(n, f.shocks[k + 1]) : n;
    bool settled = false;
    s.frames = std::max(s.frames, SettleFrames(f, begin, end, &settled));
    s.all_settled = s.all_settled && settled;
    s.any_shock = true;
  }
  return s;
}

bool Exceeds(const FlagDeviation& d, const FlagThresholds& t, double fraction) {
  if (d.rot_deg > fraction * t.rot_deg || d.trans_m > fraction * t.trans_m) return true;
  return t.intrinsics && d.field_px > fraction * t.field_px;
}

// Detection: from the first frame whose true deviation needs a flag to the
// first frame, from then on, with the flag raised (censored at the end).
struct Detection {
  int needs = -1, delay = 0, missed = 0;
};
Detection Detect(const Frames& f) {
  Detection d;
  const int n = f.size();
  for (int i = 0; i < n && d.needs < 0; ++i)
    if (Exceeds(f.truth_deviation[i], f.flags, 1.0)) d.needs = i;
  if (d.needs >= 0) {
    int raised = -1;
    for (int i = d.needs; i < n && raised < 0; ++i)
      if (f.frames()[i].step.miscalibrated) raised = i;
    d.delay = raised >= 0 ? raised - d.needs : n - d.needs;
    d.missed = raised >= 0 ? 0 : 1;
  }
  return d;
}

int FalseAlarms(const Frames& f) {
  int alarms = 0;
  for (int i = 0; i < f.size(); ++i) {
    const bool rising = f.frames()[i].step.miscalibrated && (i == 0 || !f.frames()[i - 1].step.miscalibrated);
    if (rising && !Exceeds(f.truth_deviation[i], f.flags, f.options.false_alarm_fraction)) ++alarms;
  }
  return alarms;
}

// Tracked RMSE / mean single-pass error, both over the scored frames whose
// prediction counts (the same frames on both sides).
Value OverSinglePass(const Frames& f, double CalibrationErrors::*member) {
  if (!f.tracked) return std::nullopt;
  double tracked2 = 0, single = 0;
  int n = 0;
  for (int i = 0; i < f.size(); ++i) {
    if (!f.scored[i] || !f.single_pass[i]) continue;
    single += (*f.single_pass[i]).*member;
    tracked2 += f.belief[i].*member * (f.belief[i].*member);
    ++n;
  }
  const double mean = n ? single / n : 0.0;
  const bool known = n > 0 && mean > 0;
  return NumberOrNull(known, known ? std::sqrt(tracked2 / n) / mean : 0.0);
}

// The largest belief error over the scored frames (with `filter`).
template <typename Filter>
double MaxScored(const Frames& f, double CalibrationErrors::*member, Filter filter) {
  double m = 0;
  for (int i = 0; i < f.size(); ++i)
    if (f.scored[i] && filter(f.frames()[i])) m = std::max(m, f.belief[i].*member);
  return m;
}

template <typename Count>
int CountScored(const Frames& f, Count count) {
  int n = 0;
  for (int i = 0; i < f.size(); ++i)
    if (f.scored[i] && count(f.frames()[i])) ++n;
  return n;
}

// tunnel-wall: a scored frame shows the wall when at least wall_min_fraction
// of its valid pixels see it; the wall keys exist when a frame was measured.
bool WallMeasured(const Frames& f) { return CountScored(f, [](const FrameRecord& r) { return r.wall_fraction >= 0; }) > 0; }
auto InView(const Frames& f) {
  const double min = f.options.wall_min_fraction;
  return [min](const FrameRecord& r) { return r.wall_fraction >= min; };
}

// Frames ending starved_window frames in a row without any filter update
// where the tracker does not say starved.
int UnreportedStarved(const Frames& f) {
  int unreported = 0, no_update_run = 0;
  for (int i = 0; i < f.size(); ++i) {
    const FrameRecord& r = f.frames()[i];
    no_update_run = r.any_update() ? 0 : no_update_run + 1;
    if (f.scored[i] && no_update_run >= f.options.starved_window && !r.step.starved) ++unreported;
  }
  return unreported;
}

// A key of tracked sequences only: absent from a KITTI scenario (`value` is
// not evaluated there; its per-frame facts exist only for sequences).
template <typename Compute>
Value SimOnly(const Frames& f, Compute value) {
  return f.tracked ? Value(value()) : std::nullopt;
}

const auto kAll = [](const FrameRecord&) { return true; };
constexpr auto kRotGeo = &CalibrationErrors::rot_geodesic_deg;
constexpr auto kTransNorm = &CalibrationErrors::trans_norm_m;

}  // namespace

FlagThresholds FlagThresholds::FromTracker(const TrackerOptions& o, bool model_predicts_intrinsics) {
  FlagThresholds t;
  t.field_px = o.flag_field_px;
  t.rot_deg = o.flag_rot_deg;
  t.trans_m = o.flag_trans_m;
  t.intrinsics = o.track_intrinsics && model_predicts_intrinsics;
  return t;
}

const std::vector<ReportMetric>& ReportMetrics() {
  // Default absolute tolerances: about the run-to-run scatter of a metric
  // when the model changes slightly (a few hundredths of a degree, a few
  // millimetres, a pixel, a couple of frames); counts of events have none.
  // Keys without a tolerance are reported, not gated.
  using E = CalibrationErrors;
  const std::nullopt_t kReported = std::nullopt;
  static const std::vector<ReportMetric> metrics = {
      // --- single_pass: mean over the single passes that count of the raw
      // prediction's error against the truth of its frame.
      {"single_pass.rot_axis_mean_deg", "deg", 0.01, "mean per-axis rotation error of single passes",
       [](const Frames& f) { return SinglePassMean(f, &E::rot_axis_mean_deg); }},
      {"single_pass.rot_geodesic_deg", "deg", 0.02, "mean geodesic rotation error of single passes",
       [](const Frames& f) { return SinglePassMean(f, &E::rot_geodesic_deg); }},
      {"single_pass.trans_axis_mean_m", "m", 0.005, "mean per-axis translation error of single passes",
       [](const Frames& f) { return SinglePassMean(f, &E::trans_axis_mean_m); }},
      {"single_pass.trans_norm_m", "m", 0.01, "mean translation error norm of single passes",
       [](const Frames& f) { return SinglePassMean(f, &E::trans_norm_m); }},
      {"single_pass.f_err_px", "px", 1.0, "mean |f error| of single passes",
       [](const Frames& f) { return SinglePassMean(f, &E::f_err_px); }},
      {"single_pass.xi_err", "", 0.005, "mean |xi error| of single passes",
       [](const Frames& f) { return SinglePassMean(f, &E::xi_err); }},
      {"single_pass.field_rms_px", "px", 0.5, "mean intrinsics-only image displacement of single passes (DESIGN.md)",
       [](const Frames& f) { return SinglePassMean(f, &E::field_rms_px); }},
      {"single_pass.overlay_rms_px", "px", 0.5, "mean whole-theta overlay displacement at 10 and 30 m of single passes",
       [](const Frames& f) { return SinglePassMean(f, &E::overlay_rms_px); }},
      {"single_pass.rot_over_no_correction", "", 0.05, "KITTI: mean per-axis rotation error / that of the believed theta",
       [](const Frames& f) { return OverNoCorrection(f, &E::rot_axis_mean_deg); }},
      {"single_pass.trans_over_no_correction", "", 0.05, "KITTI: mean per-axis translation error / that of the believed theta",
       [](const Frames& f) { return OverNoCorrection(f, &E::trans_axis_mean_m); }},
      {"single_pass.reproj_rmse_px", "px", 0.1, "checkerboard reprojection RMSE with predicted intrinsics",
       [](const Frames& f) -> Value { return NumberOrNull(f.reprojection.predicted_px.has_value(), f.reprojection.predicted_px.value_or(0)); }},
      {"single_pass.reproj_rmse_baseline_px", "px", 0.05, "checkerboard reprojection RMSE of the baseline (eps0)",
       [](const Frames& f) -> Value { return NumberOrNull(f.reprojection.baseline_px.has_value(), f.reprojection.baseline_px.value_or(0)); }},
      {"single_pass.frames_scored", "frames", kReported, "single passes that count",
       [](const Frames& f) -> Value { return SinglePassSums(f).n; }},

      // --- tracking: the tracker's belief after each frame against its truth.
      {"tracking.rot_rmse_deg", "deg", 0.02, "RMS geodesic rotation error of the belief (scored frames)",
       [](const Frames& f) { return TrackedRms(f, kRotGeo, true); }},
      {"tracking.trans_rmse_m", "m", 0.005, "RMS translation error of the belief",
       [](const Frames& f) { return TrackedRms(f, kTransNorm, true); }},
      {"tracking.f_rmse_px", "px", 1.0, "RMS f error of the belief",
       [](const Frames& f) { return TrackedRms(f, &E::f_err_px, true); }},
      {"tracking.xi_rmse", "", 0.005, "RMS xi error of the belief",
       [](const Frames& f) { return TrackedRms(f, &E::xi_err, true); }},
      {"tracking.field_rms_px", "px", 0.5, "RMS over scored frames of the belief's field RMS",
       [](const Frames& f) { return TrackedRms(f, &E::field_rms_px, false); }},
      {"tracking.overlay_rms_px", "px", 0.5, "RMS over scored frames of the belief's overlay RMS",
       [](const Frames& f) { return TrackedRms(f, &E::overlay_rms_px, false); }},
      // The floor: a belief equal to the truth of the last measured frame. No
      // tracker that learns only from its measurements can be expected below
      // it where the drift between measurements is unpredictable (a random walk).
      {"tracking.rot_rmse_floor_deg", "deg", kReported, "RMS geodesic rotation error of a perfect measurement at the loop's cadence",
       [](const Frames& f) { return TrackedRms(f, kRotGeo, true, &ScoredFrames::cadence_floor); }},
      {"tracking.trans_rmse_floor_m", "m", kReported, "RMS translation error of a perfect measurement at the loop's cadence",
       [](const Frames& f) { return TrackedRms(f, kTransNorm, true, &ScoredFrames::cadence_floor); }},
      {"tracking.field_rms_floor_px", "px", kReported, "RMS field RMS of a perfect measurement at the loop's cadence",
       [](const Frames& f) { return TrackedRms(f, &E::field_rms_px, false, &ScoredFrames::cadence_floor); }},
      {"tracking.final_rot_err_deg", "deg", 0.05, "rotation error of the belief at the last frame",
       [](const Frames& f) { return FinalError(f, kRotGeo); }},
      {"tracking.final_trans_err_m", "m", 0.01, "translation error of the belief at the last frame",
       [](const Frames& f) { return FinalError(f, kTransNorm); }},
      {"tracking.settle_frames", "frames", 3, "frames after a shock until the error stays under the settle limit",
       [](const Frames& f) -> Value {
         if (!f.tracked) return Json(nullptr);
         const Settling s = Settle(f);
         return NumberOrNull(s.any_shock, s.frames);
       }},
      {"tracking.settled", "", kReported, "every shock settled before the next one or the end (censored: false)",
       [](const Frames& f) -> Value {
         return SimOnly(f, [&] {
           const Settling s = Settle(f);
           return s.any_shock ? Json(s.all_settled) : Json(nullptr);
         });
       }},
      {"tracking.detect_delay_frames", "frames", 3, "frames from the true deviation crossing a flag threshold to the flag",
       [](const Frames& f) -> Value {
         if (!f.tracked) return Json(nullptr);
         const Detection d = Detect(f);
         return NumberOrNull(d.needs >= 0, d.delay);
       }},
      {"tracking.false_alarms", "", 0, "flags raised while the truth is well under the thresholds",
       [](const Frames& f) -> Value { return f.tracked ? Json(FalseAlarms(f)) : Json(nullptr); }},
      {"tracking.missed_detections", "", 0, "1 when the flag never came after the truth crossed a threshold",
       [](const Frames& f) { return SimOnly(f, [&] { return Json(Detect(f).missed); }); }},
      {"tracking.rot_rmse_over_single_pass", "", 0.05, "tracked rotation RMSE / mean single-pass rotation error",
       [](const Frames& f) { return OverSinglePass(f, kRotGeo); }},
      {"tracking.trans_rmse_over_single_pass", "", 0.05, "tracked translation RMSE / mean single-pass translation error",
       [](const Frames& f) { return OverSinglePass(f, kTransNorm); }},
      {"tracking.frames_scored", "frames", kReported, "frames after the warm-up, outside the windows after shocks",
       [](const Frames& f) { return SimOnly(f, [&] { return Json(ScoredCount(f)); }); }},
      {"tracking.reproj_rmse_px", "px", 0.1, "checkerboard reprojection RMSE with the tracked intrinsics",
       [](const Frames& f) -> Value {
         if (!f.tracked || !f.reprojection.baseline_ran) return std::nullopt;
         return NumberOrNull(f.reprojection.tracked_px.has_value(), f.reprojection.tracked_px.value_or(0));
       }},

      // --- robustness (sim): over the scored frames.
      {"robustness.max_rot_err_deg", "deg", 0.05, "largest rotation error of the belief (scored frames)",
       [](const Frames& f) -> Value { return NumberOrNull(ScoredCount(f) > 0, MaxScored(f, kRotGeo, kAll)); }},
      {"robustness.max_trans_err_m", "m", 0.01, "largest translation error of the belief",
       [](const Frames& f) -> Value { return NumberOrNull(ScoredCount(f) > 0, MaxScored(f, kTransNorm, kAll)); }},
      {"robustness.rejected_fraction", "", 0.05, "fraction of scored frames the tracker rejected",
       [](const Frames& f) -> Value {
         const int n = ScoredCount(f), rejected = CountScored(f, [](const FrameRecord& r) { return !r.accepted(); });
         return NumberOrNull(n > 0, n ? double(rejected) / n : 0.0);
       }},
      {"robustness.starved_frames", "frames", kReported, "scored frames the tracker called starved",
       [](const Frames& f) -> Value { return CountScored(f, [](const FrameRecord& r) { return r.step.starved; }); }},
      {"robustness.unreported_starved_frames", "frames", 0, "information-poor frames the tracker did not call starved",
       [](const Frames& f) -> Value { return UnreportedStarved(f); }},
      {"robustness.wall_frames", "frames", kReported, "tunnel-wall: scored frames with the painted wall in view",
       [](const Frames& f) -> Value {
         if (!WallMeasured(f)) return std::nullopt;
         return CountScored(f, InView(f));
       }},
      {"robustness.max_rot_err_in_view_deg", "deg", 0.05, "tunnel-wall: largest rotation error with the wall in view",
       [](const Frames& f) -> Value {
         if (!WallMeasured(f)) return std::nullopt;
         return NumberOrNull(CountScored(f, InView(f)) > 0, MaxScored(f, kRotGeo, InView(f)));
       }},
      {"robustness.max_trans_err_in_view_m", "m", 0.01, "tunnel-wall: largest translation error with the wall in view",
       [](const Frames& f) -> Value {
         if (!WallMeasured(f)) return std::nullopt;
         return NumberOrNull(CountScored(f, InView(f)) > 0, MaxScored(f, kTransNorm, InView(f)));
       }},
      {"robustness.in_view_rejected_fraction", "", kReported, "tunnel-wall: fraction of the in-view frames the tracker rejected",
       [](const Frames& f) -> Value {
         if (!WallMeasured(f)) return std::nullopt;
         const auto in_view = InView(f);
         const int n = CountScored(f, in_view);
         const int rejected = CountScored(f, [&](const FrameRecord& r) { return in_view(r) && !r.accepted(); });
         return NumberOrNull(n > 0, n ? double(rejected) / n : 0.0);
       }},
  };
  return metrics;
}

const std::vector<const ReportMetric*>& GateMetrics() {
  static const std::vector<const ReportMetric*> gated = [] {
    std::vector<const ReportMetric*> out;
    for (const ReportMetric& m : ReportMetrics())
      if (m.gated()) out.push_back(&m);
    return out;
  }();
  return gated;
}

const ReportMetric* FindGateMetric(const std::string& key) {
  for (const ReportMetric* m : GateMetrics())
    if (m->key == key) return m;
  return nullptr;
}

nlohmann::ordered_json SectionJson(const ScoredFrames& frames, const std::string& section) {
  Json j = Json::object();
  for (const ReportMetric& m : ReportMetrics())
    if (m.section() == section)
      if (Value v = m.compute(frames)) j[m.name()] = std::move(*v);
  return j;
}

std::optional<double> MetricValue(const nlohmann::ordered_json& scenario, const std::string& key) {
  const size_t dot = key.find('.');
  if (dot == std::string::npos) return std::nullopt;
  const std::string section = key.substr(0, dot), name = key.substr(dot + 1);
  if (!scenario.is_object() || !scenario.contains(section) || !scenario[section].is_object()) return std::nullopt;
  const Json& s = scenario[section];
  if (!s.contains(name) || !s[name].is_number()) return std::nullopt;
  return s[name].get<double>();
}

}  // namespace calica
