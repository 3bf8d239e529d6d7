#include "calica/calibrate.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "calica/net/data.h"
#include "calica/net/predictor.h"
#include "calica/refine/refine.h"
#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/error.h"
#include "core/threads.h"
#include "core/point_cloud_io.h"
#include "core/random.h"
#include "core/timing.h"

namespace calica {
using namespace calica::net;

namespace {

using Json = nlohmann::ordered_json;

double Finite(double v) { return std::isfinite(v) ? v : -1.0; }

// The window's start: the mean of the net's thetas (f, xi, t averaged; the
// rotation as the normalised mean of sign-aligned quaternions, the chordal
// L2 mean, exact for one frame).
Calibration MeanTheta(const std::vector<Calibration>& thetas) {
  Calibration m = thetas.front();
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double f = 0, xi = 0;
  const Eigen::Vector4d q0 = m.cam_from_lidar.rotation.coeffs();
  for (const Calibration& c : thetas) {
    Eigen::Vector4d qc = c.cam_from_lidar.rotation.coeffs();
    if (qc.dot(q0) < 0) qc = -qc;
    q += qc;
    t += c.cam_from_lidar.translation;
    f += c.f;
    xi += c.xi;
  }
  const double n = static_cast<double>(thetas.size());
  m.f = f / n;
  m.xi = xi / n;
  m.cam_from_lidar = Rigid3d(Eigen::Quaterniond(q.normalized()), t / n);
  return m;
}

Json RefineJson(const RefineResult& r) {
  Json obs;
  for (int g = 0; g < kRefineGroups; ++g) obs[RefineGroupName(g)] = r.observable[g];
  return {{"status", r.status},
          {"observable", obs},
          {"sigma_rot_deg", {Finite(r.sigma_rot_deg[0]), Finite(r.sigma_rot_deg[1]), Finite(r.sigma_rot_deg[2])}},
          {"sigma_trans_m", {Finite(r.sigma_trans_m[0]), Finite(r.sigma_trans_m[1]), Finite(r.sigma_trans_m[2])}},
          {"sigma_trans_vertical_m",
           {Finite(r.sigma_trans_vertical_m[0]), Finite(r.sigma_trans_vertical_m[1]), Finite(r.sigma_trans_vertical_m[2])}},
          {"sigma_f_px", Finite(r.sigma_f_px)},
          {"sigma_g_px", Finite(r.sigma_g_px)},
          {"sigma_xi", Finite(r.sigma_xi)},
          {"edge_points", r.edge_points},
          {"effective_frames", Finite(r.effective_frames)},
          {"cost_start_px", Finite(r.cost_start_px)},
          {"cost_final_px", Finite(r.cost_final_px)},
          {"random_px", Finite(r.random_px)},
          {"alignment_ratio", Finite(r.alignment_ratio)},
          {"nid_start", Finite(r.nid_start)},
          {"nid_final", Finite(r.nid_final)},
          {"iterations", r.iterations},
          {"ms", r.ms}};
}

}  // namespace

std::string CalibrateOptions::Check() const {
  if (model_path.empty()) return "--model: required";
  if (data_path.empty()) return "--data: required";
  if (out_path.empty()) return "--out: required";
  if (std::string e = CheckThreadCount("--threads", threads); !e.empty()) return e;
  if (inject_into != "image" && inject_into != "believed") return "--inject-into: must be image or believed";
  if (!(inject_scale > 0 && inject_scale <= 1)) return "--inject-scale: must be in (0, 1]";
  if (model_path == "none" && !refine) return "--model none: needs --refine (nothing else would estimate theta)";
  if (refine && (window < 1 || window > 1000)) return "--window: must be in [1, 1000]";
  if (refine_start != "global" && refine_start != "local") return "--refine-start: must be global or local";
  if (passes < 1 || passes > 20) return "--passes: must be in [1, 20]";
  if (passes > 1 && model_path == "none") return "--passes: needs a model";
  if (!then_model_path.empty() && model_path == "none") return "--then-model: needs --model MODEL (the first net)";
  if (!then_model_path.empty() && passes > 1) return "--then-model: not with --passes (the chain is two passes)";
  if (refine && inject_seed >= 0 && inject_into == "image")
    return "--refine: needs the images as recorded; use --inject-into believed with --inject-seed";
  return "";
}

int RunCalibrate(const CalibrateOptions& o) {
  if (std::string e = o.Check(); !e.empty()) throw ConfigError(e);
  std::unique_ptr<Predictor> predictor;
  if (o.model_path != "none") predictor = std::make_unique<Predictor>(o.model_path, o.threads);
  std::unique_ptr<Predictor> then_predictor;
  if (!o.then_model_path.empty()) then_predictor = std::make_unique<Predictor>(o.then_model_path, o.threads);
  // The net of each pass: --passes K times the model, or the model then --then-model.
  std::vector<const Predictor*> pass_nets;
  if (predictor) pass_nets.assign(static_cast<size_t>(o.passes), predictor.get());
  if (then_predictor) pass_nets.push_back(then_predictor.get());
  const int passes = static_cast<int>(pass_nets.size());
  const Dataset ds = OpenDataset(o.data_path, o.camera);
  const std::vector<DatasetFrame> frames = SelectFrames(ds.frames, o.frames, "--frames");
  if (frames.empty()) throw ConfigError("--frames: selects no frame of " + o.data_path);
  // CaLiCaNet and the edge refinement predict USM theta: another camera
  // model is refused at the file that declares it.
  auto require_usm = [](const Calibration& theta, const std::string& file) {
    if (theta.model != CameraModelId::kUsm)
      throw InputError(file, "", "camera model " + CameraModelName(theta.model) + ": CaLiCaNet predicts USM theta only");
  };
  if (ds.kind == DatasetKind::kCalicaSequence)
    for (const DatasetFrame& f : frames) require_usm(f.nominal, (std::filesystem::path(ds.root) / "calib_usm.json").string());
  std::optional<Calibration> believed_file;
  if (!o.believed_path.empty() && o.inject_seed < 0) believed_file = ReadCalibUsmJson(o.believed_path);
  if (believed_file) require_usm(*believed_file, o.believed_path);
  DeviationRanges ranges = predictor ? predictor->label_ranges() : DeviationRanges();
  ranges.f_px *= o.inject_scale;
  ranges.xi *= o.inject_scale;
  ranges.rot_deg *= o.inject_scale;
  ranges.trans_m *= o.inject_scale;
  RefineOptions refine_options;
  refine_options.threads = o.threads;
  refine_options.global_start = o.refine_start == "global";

  Json result;
  result["model"] = predictor ? Json{{"path", o.model_path}, {"sha256", predictor->model_sha256()}}
                              : Json{{"path", "none"}, {"sha256", nullptr}};
  if (then_predictor)
    result["model"]["then"] = {{"path", o.then_model_path}, {"sha256", then_predictor->model_sha256()}};
  result["data"] = o.data_label.empty() ? o.data_path : o.data_label;
  Json out_frames = Json::array();
  CalibrationErrorSums final_sums, net_sums, refined_sums;
  std::vector<CalibrationErrorSums> pass_sums(static_cast<size_t>(passes > 1 ? passes : 0));
  double net_ms = 0, prep_ms = 0, refine_ms = 0;
  int windows = 0;
  const size_t window = o.refine ? static_cast<size_t>(o.window) : 1;
  for (size_t w0 = 0; w0 < frames.size(); w0 += window) {
    const size_t w1 = std::min(frames.size(), w0 + window);
    ++windows;
    struct Work {
      Calibration believed;
      std::optional<Calibration> truth;
      Prediction p;
      bool has_net = false;
      std::vector<Calibration> pass_thetas;  // with more than one pass: each pass's prediction
    };
    std::vector<Work> work(w1 - w0);
    std::vector<RefineFrame> refine_frames;
    std::optional<Calibration> window_believed;  // with --refine and --inject-seed: one per window
    for (size_t k = w0; k < w1; ++k) {
      const DatasetFrame& f = frames[k];
      Work& wk = work[k - w0];
      const auto t0 = std::chrono::steady_clock::now();
      wk.believed = believed_file ? *believed_file : f.nominal;
      wk.truth = f.truth;
      std::optional<Correction> dev;
      if (o.inject_seed >= 0) {
        if (!f.truth) throw InputError(f.image_path, "", "--inject-seed needs the frame's true calibration");
        const int key_frame = o.refine ? frames[w0].index : f.index;
        dev = SampleDeviationFrom(ranges, f.truth->xi, HashKey(o.inject_seed, key_frame, 0, HashPurpose("inject")));
      } else {
        if (std::string e = wk.believed.Validate(); !e.empty()) throw InputError(o.believed_path, "", "believed theta: " + e);
        if (wk.believed.width != f.nominal.width || wk.believed.height != f.nominal.height)
          throw InputError(o.believed_path, "", "believed theta's image size differs from the frames'");
      }
      const cv::Mat image = ReadFrameImage(f, dev ? *f.truth : wk.believed);
      const LidarCloud cloud = ReadVelodyneBin(f.cloud_path);
      if (dev && o.inject_into == "believed") {
        if (!window_believed || !o.refine) window_believed = ApplyCorrection(*f.truth, *dev);
        wk.believed = *window_believed;
      }
      prep_ms += MsSince(t0);
      if (predictor) {
        if (dev && o.inject_into == "image") {
          wk.believed = *f.truth;
          wk.truth = ApplyCorrection(*f.truth, *dev);
        }
        for (int pass = 0; pass < passes; ++pass) {
          const Predictor& net = *pass_nets[static_cast<size_t>(pass)];
          const Calibration into = pass == 0 ? wk.believed : wk.p.predicted;  // the depth image's theta
          wk.p = dev && o.inject_into == "image" ? net.PredictSimulated(image, cloud, *f.truth, *wk.truth, into)
                                                 : net.Predict(image, cloud, into);
          if (passes > 1) wk.pass_thetas.push_back(wk.p.predicted);
          prep_ms += wk.p.prep_ms;
          net_ms += wk.p.net_ms;
        }
        wk.has_net = true;
      }
      if (o.refine) {
        const auto t1 = std::chrono::steady_clock::now();
        refine_frames.push_back(MakeRefineFrame(image, cloud, refine_options));
        refine_frames.back().world_from_lidar = f.world_from_lidar;
        refine_ms += MsSince(t1);
      }
    }
    std::optional<RefineResult> refined;
    if (o.refine) {
      std::vector<Calibration> starts;
      for (const Work& wk : work) starts.push_back(wk.has_net ? wk.p.predicted : wk.believed);
      const auto t1 = std::chrono::steady_clock::now();
      // Groups the window does not see keep the believed theta (not updated).
      const Calibration start = MeanTheta(starts);
      refined = work.front().has_net ? RefineFromPrediction(refine_frames, start, refine_options, work.front().believed)
                                     : Refine(refine_frames, start, refine_options, &work.front().believed);
      refine_ms += MsSince(t1);
    }
    for (size_t k = w0; k < w1; ++k) {
      const DatasetFrame& f = frames[k];
      const Work& wk = work[k - w0];
      const Calibration predicted = refined ? refined->theta : wk.p.predicted;
      Json fj;
      fj["frame"] = f.index;
      fj["id"] = f.id;
      fj["believed"] = CalibrationToJson(wk.believed);
      fj["predicted"] = CalibrationToJson(predicted);
      fj["truth"] = wk.truth ? Json(CalibrationToJson(*wk.truth)) : Json(nullptr);
      Json stages;
      if (wk.has_net) stages["net"] = CalibrationToJson(wk.p.predicted);
      if (refined) stages["refined"] = CalibrationToJson(refined->theta);
      for (const Calibration& t : wk.pass_thetas) stages["passes"].push_back(CalibrationToJson(t));
      fj["stages"] = stages;
      if (wk.truth) {
        const CalibrationErrors e = ComputeErrors(predicted, *wk.truth);
        fj["errors"] = CalibrationErrorsToJson(e);
        final_sums.Add(e);
        Json se;
        if (wk.has_net) {
          const CalibrationErrors en = ComputeErrors(wk.p.predicted, *wk.truth);
          se["net"] = CalibrationErrorsToJson(en);
          net_sums.Add(en);
        }
        if (refined) {
          se["refined"] = CalibrationErrorsToJson(e);
          refined_sums.Add(e);
        }
        se["none"] = CalibrationErrorsToJson(ComputeErrors(wk.believed, *wk.truth));
        for (size_t k = 0; k < wk.pass_thetas.size(); ++k) {
          const CalibrationErrors ek = ComputeErrors(wk.pass_thetas[k], *wk.truth);
          se["passes"].push_back(CalibrationErrorsToJson(ek));
          pass_sums[k].Add(ek);
        }
        fj["stage_errors"] = se;
      } else {
        fj["errors"] = nullptr;
      }
      if (wk.has_net) {
        // Predicted 1-sigma (predictor.h): f propagated from the scale and xi
        // heads, rotation the RMS geodesic angle, translation per axis.
        fj["confidence"] = {{"sigma_f_px", wk.p.sigma_f_px},
                            {"sigma_xi", wk.p.sigma_xi},
                            {"sigma_rot_deg", wk.p.sigma_rot_rad * 180.0 / M_PI},
                            {"sigma_trans_m", wk.p.sigma_trans_m}};
        fj["gates"] = {{"sift_keypoints", wk.p.sift_keypoints}, {"iou", wk.p.iou}, {"accepted", wk.p.passed_gates()}};
      } else {
        fj["confidence"] = nullptr;
        fj["gates"] = {{"sift_keypoints", nullptr}, {"iou", nullptr}, {"accepted", true}};
      }
      if (refined) {
        fj["refine"] = RefineJson(*refined);
        fj["refine"]["window"] = {frames[w0].index, frames[w1 - 1].index};
      }
      out_frames.push_back(fj);
    }
  }
  result["frames"] = out_frames;
  Json summary;
  final_sums.WriteMeans(&summary);
  if (o.refine || final_sums.n) {
    Json stages;
    if (net_sums.n) net_sums.WriteMeans(&stages["net"]);
    if (refined_sums.n) refined_sums.WriteMeans(&stages["refined"]);
    if (!stages.empty()) summary["stages"] = stages;
  }
  summary["frames"] = static_cast<int>(frames.size());
  summary["frames_with_truth"] = final_sums.n;
  summary["ms_per_frame"] = net_ms / frames.size();
  summary["prep_ms_per_frame"] = prep_ms / frames.size();
  if (o.refine) {
    summary["window"] = o.window;
    summary["refine_start"] = o.refine_start;
    summary["refine_ms_per_window"] = refine_ms / windows;
    summary["refine_ms_per_frame"] = refine_ms / frames.size();
  }
  if (passes > 1) {
    summary["passes"] = passes;
    summary["ms_per_pass"] = net_ms / frames.size() / passes;
    for (const CalibrationErrorSums& sums : pass_sums) {
      Json means;
      if (sums.n) sums.WriteMeans(&means);
      summary["pass_means"].push_back(means);
    }
  }
  summary["threads"] = o.threads;
  if (o.inject_seed >= 0) {
    summary["inject_seed"] = o.inject_seed;
    summary["inject_into"] = o.inject_into;
    summary["inject_scale"] = o.inject_scale;
  }
  result["summary"] = summary;
  WriteFileAtomically(o.out_path, result.dump(2) + "\n");
  std::printf("calica calibrate: %zu frames, %.1f ms/frame (net)%s, result %s\n", frames.size(),
               net_ms / frames.size(),
               o.refine ? (", " + std::to_string(static_cast<int>(refine_ms / windows)) + " ms/window (refine)").c_str() : "",
               o.out_path.c_str());
  return 0;
}

}  // namespace calica
