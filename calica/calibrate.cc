#include "calica/calibrate.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "calica/data.h"
#include "calica/predictor.h"
#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/error.h"
#include "core/point_cloud_io.h"
#include "core/random.h"

namespace calica {
using namespace calica::net;

namespace {

nlohmann::ordered_json ErrorsJson(const CalibrationErrors& e) {
  return {{"rot_axis_mean_deg", e.rot_axis_mean_deg}, {"rot_geodesic_deg", e.rot_geodesic_deg},
          {"trans_axis_mean_m", e.trans_axis_mean_m}, {"trans_norm_m", e.trans_norm_m},
          {"f_err_px", e.f_err_px},                   {"xi_err", e.xi_err}};
}

}  // namespace

std::string CalibrateOptions::Check() const {
  if (model_path.empty()) return "--model: required";
  if (data_path.empty()) return "--data: required";
  if (out_path.empty()) return "--out: required";
  if (threads < 1) return "--threads: must be >= 1";
  if (inject_into != "image" && inject_into != "believed") return "--inject-into: must be image or believed";
  return "";
}

int RunCalibrate(const CalibrateOptions& o) {
  if (std::string e = o.Check(); !e.empty()) throw ConfigError(e);
  const Predictor predictor(o.model_path, o.threads);
  const Dataset ds = OpenDataset(o.data_path, o.camera);
  const std::vector<DatasetFrame> frames = SelectFrames(ds.frames, o.frames, "--frames");
  if (frames.empty()) throw ConfigError("--frames: selects no frame of " + o.data_path);
  std::optional<Calibration> believed_file;
  if (!o.believed_path.empty() && o.inject_seed < 0) believed_file = ReadCalibUsmJson(o.believed_path);

  nlohmann::ordered_json result;
  result["model"] = {{"path", o.model_path}, {"sha256", predictor.model_sha256()}};
  result["data"] = o.data_path;
  nlohmann::ordered_json out_frames = nlohmann::ordered_json::array();
  double sums[6] = {0, 0, 0, 0, 0, 0};
  int n_truth = 0;
  double net_ms = 0, prep_ms = 0;
  for (const DatasetFrame& f : frames) {
    const auto t0 = std::chrono::steady_clock::now();
    Calibration believed = believed_file ? *believed_file : f.nominal;
    std::optional<Calibration> truth = f.truth;
    Prediction p;
    if (o.inject_seed >= 0) {
      if (!f.truth) throw InputError(f.image_path, "", "--inject-seed needs the frame's true calibration");
      const Correction dev =
          DrawDeviation(predictor.config(), *f.truth, HashKey(o.inject_seed, f.index, 0, HashPurpose("inject")));
      const cv::Mat image = ReadFrameImage(f, *f.truth);
      const LidarCloud cloud = ReadVelodyneBin(f.cloud_path);
      prep_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (o.inject_into == "believed") {
        believed = ApplyCorrection(*f.truth, dev);
        p = predictor.Predict(image, cloud, believed);
      } else {
        believed = *f.truth;
        truth = ApplyCorrection(*f.truth, dev);
        p = predictor.PredictSimulated(image, cloud, *f.truth, *truth, believed);
      }
    } else {
      if (std::string e = believed.Validate(); !e.empty()) throw InputError(o.believed_path, "", "believed theta: " + e);
      if (believed.width != f.nominal.width || believed.height != f.nominal.height)
        throw InputError(o.believed_path, "", "believed theta's image size differs from the frames'");
      const cv::Mat image = ReadFrameImage(f, believed);
      const LidarCloud cloud = ReadVelodyneBin(f.cloud_path);
      prep_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      p = predictor.Predict(image, cloud, believed);
    }
    prep_ms += p.prep_ms;
    net_ms += p.net_ms;
    nlohmann::ordered_json fj;
    fj["frame"] = f.index;
    fj["id"] = f.id;
    fj["believed"] = CalibrationToJson(believed);
    fj["predicted"] = CalibrationToJson(p.predicted);
    fj["truth"] = truth ? nlohmann::ordered_json(CalibrationToJson(*truth)) : nlohmann::ordered_json(nullptr);
    if (truth) {
      const CalibrationErrors e = ComputeErrors(p.predicted, *truth);
      fj["errors"] = ErrorsJson(e);
      const double v[6] = {e.rot_axis_mean_deg, e.rot_geodesic_deg, e.trans_axis_mean_m, e.trans_norm_m, e.f_err_px, e.xi_err};
      for (int i = 0; i < 6; ++i) sums[i] += v[i];
      ++n_truth;
    } else {
      fj["errors"] = nullptr;
    }
    // Predicted 1-sigma (predictor.h): f propagated from the scale and xi
    // heads, rotation the RMS geodesic angle, translation per axis.
    fj["confidence"] = {{"sigma_f_px", p.sigma_f_px},
                        {"sigma_xi", p.sigma_xi},
                        {"sigma_rot_deg", p.sigma_rot_rad * 180.0 / M_PI},
                        {"sigma_trans_m", p.sigma_trans_m}};
    fj["gates"] = {{"sift_keypoints", p.sift_keypoints}, {"iou", p.iou}, {"accepted", p.passed_gates()}};
    out_frames.push_back(fj);
  }
  result["frames"] = out_frames;
  nlohmann::ordered_json summary;
  const char* keys[6] = {"rot_axis_mean_deg", "rot_geodesic_deg", "trans_axis_mean_m", "trans_norm_m", "f_err_px", "xi_err"};
  for (int i = 0; i < 6; ++i) summary[keys[i]] = n_truth ? nlohmann::ordered_json(sums[i] / n_truth) : nlohmann::ordered_json(nullptr);
  summary["frames"] = static_cast<int>(frames.size());
  summary["frames_with_truth"] = n_truth;
  summary["ms_per_frame"] = net_ms / frames.size();
  summary["prep_ms_per_frame"] = prep_ms / frames.size();
  summary["threads"] = o.threads;
  if (o.inject_seed >= 0) {
    summary["inject_seed"] = o.inject_seed;
    summary["inject_into"] = o.inject_into;
  }
  result["summary"] = summary;
  WriteFileAtomically(o.out_path, result.dump(2) + "\n");
  std::fprintf(stderr, "calica calibrate: %zu frames, %.1f ms/frame (net), result %s\n", frames.size(), net_ms / frames.size(),
               o.out_path.c_str());
  return 0;
}

}  // namespace calica
