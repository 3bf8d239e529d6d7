#include "tests/validation/report_fixture.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <optional>

#include "core/units.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/image_io.h"
#include "core/random.h"
#include "calica/tracker/tracker.h"
#include "validation/overlay.h"
#include "validation/report.h"
#include "validation/scoring.h"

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
  std::function<bool(int)> net_runs = [](int) { return true; };  // false: no prediction (Tracker::Skip)
  std::function<Correction(int)> bias = [](int) { return Correction(); };  // scene-induced error
  std::function<bool(int)> gate_accepts = [](int) { return true; };
};

struct ScenarioSpec {
  std::string name, scene, drift;
  uint64_t seed = 0;
  Calibration nominal;
  std::vector<Calibration> truth;
  PassModel pass;
  std::vector<int> shocks;                          // shock frames (scoring's fixed windows)
  std::optional<std::pair<int, int>> wall_frames;   // tunnel-wall: [begin, end) with the wall in view
  std::map<std::string, double> thresholds;         // the suite's, for the gate
};

// The runner's loop with a simulated single pass: truth plus noise of about
// the paper's size (0.15 deg, 0.06 m per axis), with the sigmas that say so,
// into calica's own tracker (default options).
std::vector<FrameRecord> Simulate(const ScenarioSpec& spec) {
  Tracker tracker(spec.nominal);
  std::vector<FrameRecord> records;
  for (int i = 0; i < static_cast<int>(spec.truth.size()); ++i) {
    FrameRecord r;
    r.frame = i;
    r.truth = spec.truth[i];
    RandomStream rng(spec.seed, i, 0, "fixture_pass");
    const double n = spec.pass.noise;
    if (spec.pass.net_runs(i)) {
      Prediction p;
      p.believed = tracker.belief();
      const Correction noise = MakeCorrection(0.12 * n * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()),
                                              0.04 * n * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()),
                                              4.0 * n * rng.Normal(), 0.01 * n * rng.Normal());
      p.predicted = ApplyCorrection(ApplyCorrection(r.truth, spec.pass.bias(i)), noise);
      p.predicted.xi = std::max(0.0, p.predicted.xi);
      p.correction = CorrectionBetween(p.believed, p.predicted);
      const double spread = 1.0 + 0.3 * rng.Uniform();
      p.sigma_f_px = 4.0 * n * spread;
      p.sigma_xi = 0.01 * n * spread;
      p.sigma_rot_rad = 0.12 * std::sqrt(3.0) * n * spread * kRadPerDeg;
      p.sigma_trans_m = 0.04 * n * spread;
      p.passed_iou = spec.pass.gate_accepts(i);
      r.step = tracker.Update(p);
      r.has_prediction = true;
      r.prediction = p;
    } else {
      r.step = tracker.Skip();
      r.prediction.believed = r.step.belief;
    }
    if (spec.wall_frames) r.wall_fraction = i >= spec.wall_frames->first && i < spec.wall_frames->second ? 0.6 : 0.0;
    records.push_back(std::move(r));
  }
  return records;
}

// One scenario as the runner writes it (validation/runner.cc), scored by
// calica's scoring.
Json ScenarioJson(const ScenarioSpec& spec, ScenarioFrames* frames) {
  std::vector<FrameRecord> records = Simulate(spec);
  const SequenceScore score = ScoreSequence(records, spec.nominal, spec.shocks, FlagThresholds{}, ScoringOptions{});
  Json s;
  s["name"] = spec.name;
  s["kind"] = "sim";
  s["scene"] = spec.scene;
  s["drift"] = spec.drift;
  s["frames"] = static_cast<int>(records.size());
  s["seed"] = spec.seed;
  s["nominal"] = CalibrationToJson(spec.nominal);
  s["single_pass"] = score.single_pass;
  s["tracking"] = score.tracking;
  s["robustness"] = score.robustness;
  Json per_frame = Json::array();
  for (size_t i = 0; i < records.size(); ++i) per_frame.push_back(PerFrameJson(records[i], score.frames[i], spec.nominal));
  s["per_frame"] = std::move(per_frame);
  *frames = {spec.name, /*tracked=*/true, spec.nominal, std::move(records), score.frames};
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

FixtureRun MakeFixtureRun(const FixtureSource& city, uint64_t seed) {
  const int frames = static_cast<int>(city.truth.size());
  std::vector<ScenarioSpec> specs;

  ScenarioSpec c{"city-shock", "city", "thermal+shock", seed, city.nominal, city.truth, {}, {frames / 2}, std::nullopt,
                 {{"tracking.rot_rmse_deg", 2.0}, {"tracking.trans_rmse_m", 0.5}}};
  specs.push_back(c);

  ScenarioSpec r{"residential-walk", "residential", "random_walk+thermal", seed + 1, city.nominal,
                 RandomWalk(city.nominal, frames, seed + 1), {}, {}, std::nullopt, {{"tracking.rot_rmse_deg", 2.0}}};
  specs.push_back(r);

  // Feature-poor: the net often does not run, is noisier, and some of its
  // answers are gated away.
  ScenarioSpec h{"highway", "highway", "none", seed + 2, city.nominal,
                 std::vector<Calibration>(frames, city.nominal), {}, {}, std::nullopt, {}};
  h.pass.noise = 2.5;
  h.pass.net_runs = [](int i) { return i % 3 != 0; };
  h.pass.gate_accepts = [](int i) { return i % 4 != 1; };
  specs.push_back(h);

  // The painted wall drags the single pass by 1 deg pitch and 0.3 m; the
  // gates reject most of those frames but not all. Its threshold on the
  // single pass (0.1 deg, below the fixture's noise alone) fails the gate.
  const int wall_begin = frames / 3, wall_end = 2 * frames / 3;
  ScenarioSpec t{"tunnel-wall", "tunnel-wall", "none", seed + 3, city.nominal,
                 std::vector<Calibration>(frames, city.nominal), {}, {}, std::make_pair(wall_begin, wall_end),
                 {{"single_pass.rot_geodesic_deg", 0.1}}};
  const auto in_wall = [=](int i) { return i >= wall_begin && i < wall_end; };
  t.pass.bias = [=](int i) { return in_wall(i) ? MakeCorrection({0, 1.0, 0}, {0, 0, 0.3}, 0, 0) : Correction(); };
  t.pass.gate_accepts = [=](int i) { return !in_wall(i) || i % 4 == 0; };
  specs.push_back(t);

  FixtureRun run;
  Json& report = run.report;
  report["calica_version"] = "0.1.0";
  report["model"] = {{"path", "assets/models/calica-s.safetensors"}, {"sha256", "fixture-model-no-file"}};
  report["suite"] = {{"path", "assets/suites/default.yaml"}, {"sha256", "fixture-suite-no-file"}};
  report["scenarios"] = Json::array();
  Suite suite;
  for (const ScenarioSpec& spec : specs) {
    run.frames.emplace_back();
    report["scenarios"].push_back(ScenarioJson(spec, &run.frames.back()));
    Scenario scenario;
    scenario.name = spec.name;
    scenario.thresholds = spec.thresholds;
    suite.scenarios.push_back(scenario);
  }
  report["gate"] = nullptr;
  report["timing"] = {{"sim_ms_per_frame", 850.0}, {"net_ms_per_frame", 120.0}, {"total_s", 4.0 * frames * 0.97}};
  ApplyGate(&report, suite, nullptr);
  return run;
}

std::vector<ReportImage> MakeFixtureImages(const FixtureRun& run, const FixtureSource& city) {
  const FrameRecord& last = run.frames.at(0).records.back();
  const std::string frame = std::to_string(last.frame);
  return {
      {"city-shock", "frame " + frame + ", nominal theta0 (what an uncorrected system believes)",
       EncodeJpeg(DrawLidarOverlay(city.image, city.cloud, city.nominal), 85)},
      {"city-shock", "frame " + frame + ", tracked (believed) theta",
       EncodeJpeg(DrawLidarOverlay(city.image, city.cloud, last.believed()), 85)},
  };
}

}  // namespace calica::report_fixture
