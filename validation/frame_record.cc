#include "validation/frame_record.h"

#include "core/calib_json.h"
#include "core/theta_tangent.h"
#include "core/units.h"

namespace calica {

namespace {

using Json = nlohmann::ordered_json;

Json ErrorJson(const CalibrationErrors& e) {
  return {{"rot_deg", e.rot_geodesic_deg}, {"trans_m", e.trans_norm_m}, {"f_px", e.f_err_px}, {"xi", e.xi_err}};
}

Json GatesJson(const Prediction& p) {
  return {{"sift_keypoints", p.sift_keypoints}, {"iou", p.iou}, {"passed", p.passed_gates()}};
}

}  // namespace

FrameErrors FrameErrorsOf(const FrameRecord& r) {
  FrameErrors e;
  e.believed = ComputeErrors(r.believed(), r.truth);
  if (r.has_prediction) e.predicted = ComputeErrors(r.predicted(), r.truth);
  if (r.net) e.net = ComputeErrors(*r.net, r.truth);
  return e;
}

nlohmann::ordered_json DeviationJson(const Calibration& theta, const Calibration& nominal) {
  const ThetaTangent x = ThetaTangent::Between(nominal, theta);
  const Eigen::Vector3d r = x.rot * kDegPerRad;
  return {{"f_px", x.df}, {"xi", x.dxi}, {"rot_deg", {r.x(), r.y(), r.z()}}, {"trans_m", {x.trans.x(), x.trans.y(), x.trans.z()}}};
}

nlohmann::ordered_json PerFrameJson(const FrameRecord& r, const FrameErrors& e, const Calibration& nominal) {
  const Prediction& p = r.prediction;
  Json j;
  j["frame"] = r.frame;
  j["true"] = CalibrationToJson(r.truth);
  j["believed"] = CalibrationToJson(r.believed());
  j["predicted"] = r.has_prediction ? CalibrationToJson(r.predicted()) : Json(nullptr);
  j["accepted"] = r.accepted();
  j["confidence"] = r.has_prediction ? Json({{"sigma_f_px", p.sigma_f_px},
                                            {"sigma_xi", p.sigma_xi},
                                            {"sigma_rot_deg", p.sigma_rot_rad * kDegPerRad},
                                            {"sigma_trans_m", p.sigma_trans_m}})
                                     : Json(nullptr);
  j["gates"] = GatesJson(p);
  j["rejected_by"] = r.step.rejected_by;
  j["miscalibrated"] = r.step.miscalibrated;
  j["starved"] = r.step.starved;
  j["deviation"] = {{"true", DeviationJson(r.truth, nominal)},
                    {"believed", DeviationJson(r.believed(), nominal)},
                    {"predicted", r.has_prediction ? DeviationJson(r.predicted(), nominal) : Json(nullptr)}};
  j["errors"] = {{"believed", ErrorJson(e.believed)}, {"predicted", e.predicted ? ErrorJson(*e.predicted) : Json(nullptr)}};
  if (r.wall_fraction >= 0) j["wall_fraction"] = r.wall_fraction;
  return j;
}

nlohmann::ordered_json KittiPerFrameJson(const FrameRecord& r, const FrameErrors& e) {
  Json j;
  j["frame"] = r.kitti_frame;
  j["deviation"] = r.deviation;
  j["true"] = CalibrationToJson(r.truth);
  j["believed"] = CalibrationToJson(r.believed());
  if (r.net) {
    j["net"] = CalibrationToJson(*r.net);
    j["net_errors"] = CalibrationErrorsToJson(*e.net);
    j["refine"] = {{"status", r.refine.status}, {"alignment_ratio", r.refine.alignment_ratio},
                   {"nid_start", r.refine.nid_start}, {"nid_final", r.refine.nid_final}, {"ms", r.refine.ms}};
  }
  j["predicted"] = CalibrationToJson(r.predicted());
  j["accepted"] = r.gates_passed();
  j["gates"] = GatesJson(r.prediction);
  j["errors"] = CalibrationErrorsToJson(*e.predicted);
  j["no_correction_errors"] = CalibrationErrorsToJson(e.believed);
  return j;
}

}  // namespace calica
