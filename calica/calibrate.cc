#include "calica/calibrate.h"

#include <openssl/evp.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "calica/data.h"
#include "calica/weights.h"
#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/error.h"
#include "core/random.h"

namespace calica {
using namespace calica::net;

namespace {

std::string Sha256Hex(const std::string& bytes) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(bytes.data(), bytes.size(), md, &n, EVP_sha256(), nullptr);
  std::string hex;
  char b[3];
  for (unsigned int i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02x", md[i]);
    hex += b;
  }
  return hex;
}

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
  return "";
}

int RunCalibrate(const CalibrateOptions& o) {
  if (std::string e = o.Check(); !e.empty()) throw ConfigError(e);
  torch::set_num_threads(o.threads);
  const std::string model_bytes = ReadFileBytes(o.model_path);
  CalicaNet model = LoadModel(o.model_path);
  const NetConfig& config = model->config();
  const Dataset ds = OpenDataset(o.data_path, o.camera);
  const std::vector<DatasetFrame> frames = SelectFrames(ds.frames, o.frames, "--frames");
  if (frames.empty()) throw ConfigError("--frames: selects no frame of " + o.data_path);
  std::optional<Calibration> believed_file;
  if (!o.believed_path.empty() && o.inject_seed < 0) believed_file = ReadCalibUsmJson(o.believed_path);

  nlohmann::ordered_json result;
  result["model"] = {{"path", o.model_path}, {"sha256", Sha256Hex(model_bytes)}};
  result["data"] = o.data_path;
  nlohmann::ordered_json out_frames = nlohmann::ordered_json::array();
  double sums[6] = {0, 0, 0, 0, 0, 0};
  int n_truth = 0;
  double net_ms = 0, prep_ms = 0;
  torch::NoGradGuard ng;
  for (const DatasetFrame& f : frames) {
    const auto t0 = std::chrono::steady_clock::now();
    Calibration believed = believed_file ? *believed_file : f.nominal;
    std::optional<Calibration> truth = f.truth;
    Sample s;
    BaseFrame base;
    if (o.inject_seed >= 0) {
      if (!f.truth) throw InputError(f.image_path, "", "--inject-seed needs the frame's true calibration");
      base = LoadBaseFrame(f, *f.truth, config);
      s = MakeSample(base, DrawDeviation(config, *f.truth, HashKey(o.inject_seed, f.index, 0, HashPurpose("inject"))), config);
      believed = s.believed;
      truth = s.truth;
    } else {
      if (std::string e = believed.Validate(); !e.empty()) throw InputError(o.believed_path, "", "believed theta: " + e);
      if (believed.width != f.nominal.width || believed.height != f.nominal.height)
        throw InputError(o.believed_path, "", "believed theta's image size differs from the frames'");
      base = LoadBaseFrame(f, believed, config);
      s = MakeSample(base, Correction{}, config);
    }
    if (out_frames.empty()) model->forward(s.rgb.unsqueeze(0), s.depth.unsqueeze(0));  // warm-up (kernel selection), untimed
    const auto t1 = std::chrono::steady_clock::now();
    Outputs out = model->forward(s.rgb.unsqueeze(0), s.depth.unsqueeze(0));
    const Correction c = CorrectionFromOutputs(out, 0, s.believed, config);
    const auto t2 = std::chrono::steady_clock::now();
    prep_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    net_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
    Calibration predicted = ApplyCorrection(believed, c);
    // xi < 0 is outside the USM (DESIGN.md); the net can step below it from a
    // pinhole belief, so the prediction is projected back onto xi >= 0.
    predicted.xi = std::max(0.0, predicted.xi);
    nlohmann::ordered_json fj;
    fj["frame"] = f.index;
    fj["id"] = f.id;
    fj["believed"] = CalibrationToJson(believed);
    fj["predicted"] = CalibrationToJson(predicted);
    fj["truth"] = truth ? nlohmann::ordered_json(CalibrationToJson(*truth)) : nlohmann::ordered_json(nullptr);
    if (truth) {
      const CalibrationErrors e = ComputeErrors(predicted, *truth);
      fj["errors"] = ErrorsJson(e);
      const double v[6] = {e.rot_axis_mean_deg, e.rot_geodesic_deg, e.trans_axis_mean_m, e.trans_norm_m, e.f_err_px, e.xi_err};
      for (int i = 0; i < 6; ++i) sums[i] += v[i];
      ++n_truth;
    } else {
      fj["errors"] = nullptr;
    }
    const torch::Tensor sigma = torch::exp(0.5 * out.log_var[0]).to(torch::kDouble);
    const auto& r = config.labels.ranges;
    fj["confidence"] = {{"sigma_f_px", sigma[0].item<double>() * r.f_px},
                        {"sigma_xi", sigma[1].item<double>() * r.xi},
                        {"sigma_rot_deg", sigma[2].item<double>() * r.rot_deg},
                        {"sigma_trans_m", sigma[3].item<double>() * r.trans_m}};
    const bool sift_ok = base.sift_keypoints >= config.gates.sift_min_keypoints;
    const bool iou_ok = base.iou >= config.gates.iou_min;
    fj["gates"] = {{"sift_keypoints", base.sift_keypoints}, {"iou", base.iou}, {"accepted", sift_ok && iou_ok}};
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
  if (o.inject_seed >= 0) summary["inject_seed"] = o.inject_seed;
  result["summary"] = summary;
  WriteFileAtomically(o.out_path, result.dump(2) + "\n");
  std::fprintf(stderr, "calica calibrate: %zu frames, %.1f ms/frame (net), result %s\n", frames.size(), net_ms / frames.size(),
               o.out_path.c_str());
  return 0;
}

}  // namespace calica
