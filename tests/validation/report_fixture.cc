#include "tests/validation/report_fixture.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include "core/units.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/image_io.h"
#include "core/random.h"
#include "validation/overlay.h"

namespace calica::report_fixture {

namespace {

using Json = nlohmann::ordered_json;

Calibration NominalTheta() {
  Calibration c;
  c.f = 1067.9;  // f / (1 + xi) = 721.6, KITTI's central magnification
  c.xi = 0.48;
  c.cx = 609.6;
  c.cy = 172.9;
  Eigen::Matrix3d camera_axes_in_lidar;  // camera x = -lidar y, y = -lidar z, z = lidar x
  camera_axes_in_lidar << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  c.cam_from_lidar = Rigid3d(Eigen::Quaterniond(camera_axes_in_lidar), Eigen::Vector3d(0.06, -0.08, -0.27));
  return c;
}

Correction MakeCorrection(const Eigen::Vector3d& euler_deg, const Eigen::Vector3d& t_m, double df, double dxi) {
  Correction c;
  c.df = df;
  c.dxi = dxi;
  c.delta = Rigid3d(QuaternionFromEulerXYZ(euler_deg * kRadPerDeg), t_m);
  return c;
}

// `gain` of a correction (rotation vector and translation scaled), the step
// of the fixture's exponential tracker.
Correction Scaled(const Correction& c, double gain) {
  Correction out;
  out.df = gain * c.df;
  out.dxi = gain * c.dxi;
  out.delta = Rigid3d(QuaternionFromRotationVector(gain * RotationVectorFromQuaternion(c.delta.rotation)),
                      gain * c.delta.translation);
  return out;
}

// --- Truth over frames -------------------------------------------------------

std::vector<Calibration> ThermalPlusShock(const Calibration& nominal, int frames) {
  std::vector<Calibration> truth;
  for (int i = 0; i < frames; ++i) {
    const double s = frames > 1 ? static_cast<double>(i) / (frames - 1) : 0.0;
    Eigen::Vector3d euler = Eigen::Vector3d(0.05, 0.10, 0.15) * s;
    Eigen::Vector3d t = Eigen::Vector3d(0.004, 0.002, 0.006) * s;
    if (i >= frames / 2) {  // a 1.5 deg knock, mostly yaw
      euler += Eigen::Vector3d(0.0, 0.5, 1.4);
      t += Eigen::Vector3d(0.03, 0.0, 0.0);
    }
    truth.push_back(ApplyCorrection(nominal, MakeCorrection(euler, t, 2.0 * s, 0.003 * s)));
  }
  return truth;
}

std::vector<Calibration> RandomWalk(const Calibration& nominal, int frames, uint64_t seed) {
  RandomStream rng(seed, 0, 0, "fixture_walk");
  std::vector<Calibration> truth = {nominal};
  Eigen::Vector3d euler = Eigen::Vector3d::Zero(), t = Eigen::Vector3d::Zero();
  double df = 0, dxi = 0;
  for (int i = 1; i < frames; ++i) {
    euler += 0.03 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    t += 0.003 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    df += 0.3 * rng.Normal();
    dxi += 0.0005 * rng.Normal();
    truth.push_back(ApplyCorrection(nominal, MakeCorrection(euler, t, df, std::max(-nominal.xi, dxi))));
  }
  return truth;
}

// --- The system under test, simulated ---------------------------------------

// What the single pass and the gates do on frame i.
struct PassModel {
  double noise = 1.0;                                    // x the paper-sized noise
  std::function<bool(int)> net_runs = [](int) { return true; };  // false: rejected before the pass
  std::function<Correction(int)> bias = [](int) { return Correction(); };  // scene-induced error
  std::function<bool(int)> gate_accepts = [](int) { return true; };
  enum class Confidence { kNone, kNumber, kObject } confidence = Confidence::kObject;
};

struct ScenarioSpec {
  std::string name, scene, drift;
  uint64_t seed = 0;
  Calibration nominal;
  std::vector<Calibration> truth;
  PassModel pass;
  bool has_tracking_block = true;
  std::optional<std::pair<int, int>> wall_frames;  // tunnel-wall: [begin, end) with the wall in view
};

struct SimulatedFrame {
  Calibration truth, believed;
  std::optional<Calibration> predicted;
  bool accepted = false, miscalibrated = false;
  Json confidence;
};

bool OverFlagThreshold(const Calibration& nominal, const Calibration& believed) {
  const CalibrationErrors e = ComputeErrors(believed, nominal);
  return e.rot_geodesic_deg > 0.25 || e.trans_norm_m > 0.10;  // the literature defaults
}

std::vector<SimulatedFrame> Simulate(const ScenarioSpec& spec) {
  constexpr double kGain = 0.25;
  constexpr int kPersistence = 3;
  std::vector<SimulatedFrame> out;
  Calibration believed = spec.nominal;
  int over = 0;
  for (int i = 0; i < static_cast<int>(spec.truth.size()); ++i) {
    SimulatedFrame f;
    f.truth = spec.truth[i];
    f.believed = believed;
    RandomStream rng(spec.seed, i, 0, "fixture_pass");
    const double n = spec.pass.noise;
    if (spec.pass.net_runs(i)) {
      // About the paper's single-pass errors: 0.15 deg, 0.06 m per axis.
      const Correction noise = MakeCorrection(0.12 * n * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()),
                                              0.04 * n * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()),
                                              4.0 * n * rng.Normal(), 0.01 * n * rng.Normal());
      Calibration p = ApplyCorrection(ApplyCorrection(f.truth, spec.pass.bias(i)), noise);
      p.xi = std::max(0.0, p.xi);
      f.predicted = p;
      f.accepted = spec.pass.gate_accepts(i);
      const double sigma = 0.12 * n * (1.0 + 0.3 * rng.Uniform());
      if (spec.pass.confidence == PassModel::Confidence::kNumber)
        f.confidence = std::exp(-sigma);
      else if (spec.pass.confidence == PassModel::Confidence::kObject)
        f.confidence = {{"rot_sigma_deg", sigma}, {"trans_sigma_m", sigma / 3.0}};
    }
    if (f.accepted) believed = ApplyCorrection(believed, Scaled(CorrectionBetween(believed, *f.predicted), kGain));
    over = OverFlagThreshold(spec.nominal, f.believed) ? over + 1 : 0;
    f.miscalibrated = over >= kPersistence;
    out.push_back(std::move(f));
  }
  return out;
}

// --- Metrics ------------------------------------------------------------------

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / v.size());
}

Json SinglePass(const std::vector<SimulatedFrame>& frames) {
  std::vector<double> rot_axis, rot_geo, trans_axis, trans_norm, f_err, xi_err;
  for (const SimulatedFrame& f : frames) {
    if (!f.predicted) continue;
    const CalibrationErrors e = ComputeErrors(*f.predicted, f.truth);
    rot_axis.push_back(e.rot_axis_mean_deg);
    rot_geo.push_back(e.rot_geodesic_deg);
    trans_axis.push_back(e.trans_axis_mean_m);
    trans_norm.push_back(e.trans_norm_m);
    f_err.push_back(e.f_err_px);
    xi_err.push_back(e.xi_err);
  }
  return {{"rot_axis_mean_deg", Mean(rot_axis)}, {"rot_geodesic_deg", Mean(rot_geo)},
          {"trans_axis_mean_m", Mean(trans_axis)}, {"trans_norm_m", Mean(trans_norm)},
          {"f_err_px", Mean(f_err)}, {"xi_err", Mean(xi_err)},
          {"reproj_rmse_px", nullptr}, {"reproj_rmse_baseline_px", nullptr}};
}

Json Tracking(const ScenarioSpec& spec, const std::vector<SimulatedFrame>& frames) {
  std::vector<double> rot, trans, f_err, xi_err;
  for (const SimulatedFrame& f : frames) {
    const CalibrationErrors e = ComputeErrors(f.believed, f.truth);
    rot.push_back(e.rot_geodesic_deg);
    trans.push_back(e.trans_norm_m);
    f_err.push_back(e.f_err_px);
    xi_err.push_back(e.xi_err);
  }
  // The largest jump of the truth between frames is the shock (if any).
  int shock = -1;
  double largest = 0.5;  // deg: anything smaller is drift, not a shock
  for (size_t i = 1; i < frames.size(); ++i) {
    const double jump = ComputeErrors(frames[i].truth, frames[i - 1].truth).rot_geodesic_deg;
    if (jump > largest) largest = jump, shock = static_cast<int>(i);
  }
  Json settle = nullptr, delay = nullptr;
  if (shock >= 0) {
    for (size_t i = shock; i < frames.size(); ++i)
      if (rot[i] < 0.3) { settle = static_cast<int>(i) - shock; break; }
    for (size_t i = shock; i < frames.size(); ++i)
      if (frames[i].miscalibrated) { delay = static_cast<int>(i) - shock; break; }
  }
  int false_alarms = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const bool rising = frames[i].miscalibrated && (i == 0 || !frames[i - 1].miscalibrated);
    if (rising && !OverFlagThreshold(spec.nominal, frames[i].truth)) ++false_alarms;
  }
  Json t = {{"rot_rmse_deg", Rms(rot)}, {"trans_rmse_m", Rms(trans)}, {"f_rmse_px", Rms(f_err)},
            {"xi_rmse", Rms(xi_err)}, {"final_rot_err_deg", rot.back()}, {"final_trans_err_m", trans.back()},
            {"settle_frames", settle}, {"detect_delay_frames", delay}, {"false_alarms", false_alarms}};
  if (spec.wall_frames) {
    const auto [begin, end] = *spec.wall_frames;
    const int last = std::min(end, static_cast<int>(frames.size()) - 1);
    t["wall_belief_change_deg"] = ComputeErrors(frames[last].believed, frames[begin].believed).rot_geodesic_deg;
  }
  return t;
}

// Thresholds of the fixture's suite; a failure line as report.h phrases it.
void Judge(const std::string& name, Json* scenario) {
  Json failures = Json::array();
  const auto limit = [&](const char* section, const char* key, double max) {
    if (!scenario->contains(section) || !(*scenario)[section].contains(key)) return;
    const double v = (*scenario)[section][key].get<double>();
    if (v > max) {
      char line[200];
      std::snprintf(line, sizeof(line), "%s: %s.%s = %.3g > %.3g (threshold)", name.c_str(), section, key, v, max);
      failures.push_back(line);
    }
  };
  limit("tracking", "rot_rmse_deg", 0.6);
  limit("tracking", "trans_rmse_m", 0.1);
  limit("tracking", "wall_belief_change_deg", 0.2);
  (*scenario)["pass"] = failures.empty();
  (*scenario)["failures"] = failures;
}

Json ScenarioJson(const ScenarioSpec& spec) {
  const std::vector<SimulatedFrame> frames = Simulate(spec);
  Json s;
  s["name"] = spec.name;
  s["scene"] = spec.scene;
  s["drift"] = spec.drift;
  s["frames"] = static_cast<int>(frames.size());
  s["seed"] = spec.seed;
  s["nominal"] = CalibrationToJson(spec.nominal);
  s["single_pass"] = SinglePass(frames);
  if (spec.has_tracking_block) s["tracking"] = Tracking(spec, frames);
  Json per_frame = Json::array();
  for (size_t i = 0; i < frames.size(); ++i) {
    const SimulatedFrame& f = frames[i];
    Json j;
    j["frame"] = static_cast<int>(i);
    j["true"] = CalibrationToJson(f.truth);
    j["believed"] = CalibrationToJson(f.believed);
    j["predicted"] = f.predicted ? CalibrationToJson(*f.predicted) : Json(nullptr);
    j["accepted"] = f.accepted;
    j["miscalibrated"] = f.miscalibrated;
    if (!f.confidence.is_null()) j["confidence"] = f.confidence;
    per_frame.push_back(std::move(j));
  }
  s["per_frame"] = std::move(per_frame);
  Judge(spec.name, &s);
  return s;
}

// --- A small analytic scene for the synthetic overlay frame --------------------

struct Box {
  Eigen::Vector3d lo, hi;  // Lidar frame [m]
  cv::Vec3b color;
};

const std::vector<Box>& SceneBoxes() {
  static const std::vector<Box> boxes = {
      {{6, 7, -1.73}, {60, 9, 5}, {120, 140, 170}},        // building on the left
      {{8, -10, -1.73}, {40, -8, 4}, {90, 110, 150}},      // building on the right
      {{12, 1.5, -1.73}, {16.5, 3.3, -0.3}, {40, 40, 200}},  // parked car
      {{20, -3.3, -1.73}, {20.3, -3.0, 3}, {60, 60, 60}},  // pole
      {{28, -1, -1.73}, {32, 1.2, 0.5}, {30, 150, 30}},    // van ahead
  };
  return boxes;
}

constexpr double kGroundZ = -1.73;  // KITTI's Lidar height

// Nearest hit of a ray (Lidar frame) with the ground or a box: distance along
// the unit direction and the surface colour.
std::optional<std::pair<double, cv::Vec3b>> Trace(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) {
  std::optional<std::pair<double, cv::Vec3b>> best;
  if (dir.z() < -1e-6) {
    const double s = (kGroundZ - origin.z()) / dir.z();
    const Eigen::Vector3d p = origin + s * dir;
    const bool dark = (static_cast<int>(std::floor(p.x() / 2)) + static_cast<int>(std::floor(p.y() / 2))) % 2 == 0;
    if (s > 0) best = {s, dark ? cv::Vec3b(85, 85, 85) : cv::Vec3b(125, 125, 125)};
  }
  for (const Box& b : SceneBoxes()) {  // slab test
    double t0 = 0, t1 = 1e9;
    int face = 0;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(dir[a]) < 1e-12) {
        if (origin[a] < b.lo[a] || origin[a] > b.hi[a]) t0 = 2e9;
        continue;
      }
      double near = (b.lo[a] - origin[a]) / dir[a], far = (b.hi[a] - origin[a]) / dir[a];
      if (near > far) std::swap(near, far);
      if (near > t0) t0 = near, face = a;
      t1 = std::min(t1, far);
    }
    if (t0 <= t1 && t0 > 0 && (!best || t0 < best->first)) {
      const double shade = face == 0 ? 1.0 : face == 1 ? 0.75 : 0.9;
      best = {t0, cv::Vec3b(b.color[0] * shade, b.color[1] * shade, b.color[2] * shade)};
    }
  }
  return best;
}

cv::Mat RenderImage(const Calibration& theta) {
  cv::Mat image(theta.height, theta.width, CV_8UC3);
  const auto params = theta.UsmParams();
  const Rigid3d lidar_from_cam = theta.cam_from_lidar.Inverse();
  for (int v = 0; v < image.rows; ++v)
    for (int u = 0; u < image.cols; ++u) {
      const auto ray = CamFromImg(CameraModelId::kUsm, params.data(), Eigen::Vector2d(u, v));
      cv::Vec3b color(235, 200, 160);  // sky (BGR)
      if (ray) {
        const auto hit = Trace(lidar_from_cam.translation, lidar_from_cam.rotation * *ray);
        if (hit) color = hit->second;
      }
      image.at<cv::Vec3b>(v, u) = color;
    }
  return image;
}

LidarCloud ScanCloud() {
  LidarCloud cloud;
  for (int beam = 0; beam < 32; ++beam) {  // HDL-32E-like: -30.7 .. +10.7 deg
    const double elevation = (-30.67 + beam * 1.33) * kRadPerDeg;
    for (double az = -70; az <= 70; az += 0.4) {
      const double a = az * kRadPerDeg;
      const Eigen::Vector3d dir(std::cos(elevation) * std::cos(a), std::cos(elevation) * std::sin(a), std::sin(elevation));
      const auto hit = Trace(Eigen::Vector3d::Zero(), dir);
      if (!hit || hit->first > 80) continue;
      const Eigen::Vector3d p = hit->first * dir;
      cloud.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), 0.5f});
    }
  }
  return cloud;
}

}  // namespace

FixtureSource SyntheticSource(int frames) {
  FixtureSource s;
  s.nominal = NominalTheta();
  s.truth = ThermalPlusShock(s.nominal, frames);
  s.image = RenderImage(s.truth.back());
  s.cloud = ScanCloud();
  return s;
}

FixtureSource SequenceSource(const std::string& sequence_dir) {
  const Dataset ds = OpenDataset(sequence_dir);
  FixtureSource s;
  s.nominal = ds.frames.at(0).nominal;
  for (const DatasetFrame& f : ds.frames) s.truth.push_back(f.truth.value_or(f.nominal));
  s.image = ReadImage(ds.frames.back().image_path);
  s.cloud = ReadVelodyneBin(ds.frames.back().cloud_path);
  return s;
}

Json MakeFixtureReport(const FixtureSource& city, uint64_t seed) {
  const int frames = static_cast<int>(city.truth.size());
  std::vector<ScenarioSpec> specs;

  ScenarioSpec c{"city-shock", "city", "thermal+shock", seed, city.nominal, city.truth, {}, true, std::nullopt};
  specs.push_back(c);

  ScenarioSpec r{"residential-walk", "residential", "random_walk+thermal", seed + 1, city.nominal,
                 RandomWalk(city.nominal, frames, seed + 1), {}, true, std::nullopt};
  r.pass.confidence = PassModel::Confidence::kNumber;
  specs.push_back(r);

  // Feature-poor: the net often does not run, is noisier, and some of its
  // answers are gated away; this scenario also omits optional keys.
  ScenarioSpec h{"highway", "highway", "none", seed + 2, city.nominal,
                 std::vector<Calibration>(frames, city.nominal), {}, false, std::nullopt};
  h.pass.noise = 2.5;
  h.pass.net_runs = [](int i) { return i % 3 != 0; };
  h.pass.gate_accepts = [](int i) { return i % 4 != 1; };
  h.pass.confidence = PassModel::Confidence::kNone;
  specs.push_back(h);

  // The painted wall drags the single pass by 1 deg pitch and 0.3 m; the
  // gates reject most of those frames but not all, so the belief moves.
  const int wall_begin = frames / 3, wall_end = 2 * frames / 3;
  ScenarioSpec t{"tunnel-wall", "tunnel-wall", "none", seed + 3, city.nominal,
                 std::vector<Calibration>(frames, city.nominal), {}, true, std::make_pair(wall_begin, wall_end)};
  const auto in_wall = [=](int i) { return i >= wall_begin && i < wall_end; };
  t.pass.bias = [=](int i) {
    return in_wall(i) ? MakeCorrection({0, 1.0, 0}, {0, 0, 0.3}, 0, 0) : Correction();
  };
  t.pass.gate_accepts = [=](int i) { return !in_wall(i) || i % 4 == 0; };
  specs.push_back(t);

  Json report;
  report["calica_version"] = "0.1.0";
  report["model"] = {{"path", "assets/models/calica-s.safetensors"}, {"sha256", "fixture-model-no-file"}};
  report["suite"] = {{"path", "assets/suites/default.yaml"}, {"sha256", "fixture-suite-no-file"}};
  report["scenarios"] = Json::array();
  Json gate_failures = Json::array();
  for (const ScenarioSpec& spec : specs) {
    Json s = ScenarioJson(spec);
    for (const Json& f : s["failures"]) gate_failures.push_back(f);
    report["scenarios"].push_back(std::move(s));
  }
  report["gate"] = {{"pass", gate_failures.empty()}, {"failures", gate_failures}};
  report["timing"] = {{"sim_ms_per_frame", 850.0}, {"net_ms_per_frame", 120.0}, {"total_s", 4.0 * frames * 0.97}};
  return report;
}

std::vector<ReportImage> MakeFixtureImages(const Json& report, const FixtureSource& city) {
  const Json& last = report["scenarios"][0]["per_frame"].back();
  const Calibration tracked = CalibrationFromJson(last["believed"], "fixture", "believed");
  const std::string frame = std::to_string(last["frame"].get<int>());
  return {
      {"city-shock", "frame " + frame + ", nominal theta0 (what an uncorrected system believes)",
       EncodeJpeg(DrawLidarOverlay(city.image, city.cloud, city.nominal), 85)},
      {"city-shock", "frame " + frame + ", tracked (believed) theta",
       EncodeJpeg(DrawLidarOverlay(city.image, city.cloud, tracked), 85)},
  };
}

}  // namespace calica::report_fixture
