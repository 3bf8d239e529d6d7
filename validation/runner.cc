#include "validation/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>

#include "calica/net/predictor.h"
#include "calica/refine/refine.h"
#include "calica/tracker/tracker.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/threads.h"
#include "core/point_cloud_io.h"
#include "core/progress.h"
#include "core/random.h"
#include "core/sha256.h"
#include "core/shard.h"
#include "core/units.h"
#include "core/timing.h"
#include "core/version.h"
#include "scenes/generate.h"
#include "sim/camera_renderer.h"
#include "sim/embree_scene.h"
#include "sim/lidar.h"
#include "sim/lidar_model.h"
#include "validation/board_baseline.h"
#include "validation/frame_record.h"
#include "validation/overlay.h"
#include "validation/refine_measurement.h"
#include "validation/scene_probes.h"
#include "validation/scoring.h"

#ifndef CALICA_KITTI_DEFAULT_ROOT
#define CALICA_KITTI_DEFAULT_ROOT "../shared/data/kitti"
#endif

namespace calica {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

// Progress over the whole suite (core/progress.h): one step per frame, the
// scenario's name beside the count.
using Progress = ProgressReporter;

cv::Mat RgbToBgr(const cv::Mat& rgb) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

LidarCloud CloudOf(const LidarSweep& sweep) {
  LidarCloud cloud(sweep.points.size());
  for (size_t i = 0; i < sweep.points.size(); ++i) {
    const auto& p = sweep.points[i];
    cloud[i] = LidarPoint{p[0], p[1], p[2], p[3]};
  }
  return cloud;
}

Json TimingJson(double sim_ms, double prep_ms, double net_ms, int frames, double seconds) {
  const double n = std::max(1, frames);
  return {{"sim_ms_per_frame", sim_ms / n}, {"prep_ms_per_frame", prep_ms / n}, {"net_ms_per_frame", net_ms / n},
          {"total_s", seconds}};
}

struct Totals {
  double sim_ms = 0, prep_ms = 0, net_ms = 0;
  int frames = 0;
};

void CheckTracker(const Suite& suite, const Scenario& s) {
  if (const std::string e = s.tracker.Check(); !e.empty())
    throw ConfigError(suite.path + ":" + std::to_string(s.line) + ": scenario " + s.name + ": " + e);
}

// A net prediction this far from the belief [rad] is a jump: the window is
// also refined from the net's theta.
constexpr double kJumpRad = 0.3 * M_PI / 180.0;

Json RunSimScenario(const Suite& suite, const Scenario& s, const FramePredictor& predictor, const RunnerOptions& o,
                    Progress* progress, Totals* totals, SuiteRun* run) {
  const auto start = Clock::now();
  const SceneDescription& d = s.description;
  const Calibration& nominal = d.rig.theta0;
  const Scene scene = GenerateScene(d, s.seed);
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName(d.rig.lidar));
  const CameraRenderer camera(embree);
  const std::vector<Calibration> thetas = DriftedCalibrations(s.drift, nominal, s.frames, scene.frame_period_s, s.seed);
  const SceneProbes probes(d.kind, scene);
  CameraRenderOptions camera_options;
  camera_options.seed = s.seed;
  camera_options.object_ids = probes.needs_object_ids();
  LidarOptions lidar_options;
  lidar_options.seed = s.seed;
  std::optional<BoardBaseline> board = BoardBaseline::For(d);

  CheckTracker(suite, s);
  // Overlapping windows hand the filter each frame's data `reuse` times
  // (RefineReuse): a reset on agreeing outliers waits for as many windows'
  // worth of frames as without overlap.
  const double reuse = RefineReuse(s.refine);
  TrackerOptions tracker_options = s.tracker;
  tracker_options.outlier_reset_frames *= static_cast<int>(std::ceil(reuse));
  Tracker tracker(nominal, tracker_options);
  std::vector<FrameRecord> records;
  double sim_ms = 0, prep_ms = 0, net_ms = 0;
  cv::Mat last_bgr;
  LidarCloud last_cloud;
  bool predicts_intrinsics = true;
  // Refinement in the loop (suite.h RefineLoop): a local solve from the
  // belief (no global start: the belief is close), and, after a jump the
  // net sees (> 0.3 deg from the belief), two more: from the net's theta and
  // from its rotation alone; AlignsBetter keeps one.
  RefineOptions refine_options;
  refine_options.global_start = false;
  // The intensity stage has no covariance for the tracker's update.
  refine_options.intensity_stage = false;
  refine_options.threads = o.threads;
  // Frames kept: the solve's window and, before it, those that place its
  // across-row points (Refine's `earlier`).
  const int kept_frames = std::max(s.refine.window, refine_options.place_frames + 1);
  std::deque<RefineFrame> window;
  bool refinement_holds = false;  // the last refinement was used
  int refines = 0, refines_used = 0;
  double refine_ms = 0;
  for (int i = 0; i < s.frames; ++i) {
    FrameRecord record;
    record.frame = i;
    record.truth = thetas[static_cast<size_t>(i)];
    const auto t0 = Clock::now();
    const CameraFrame image = camera.Render(i, record.truth, camera_options);
    const LidarCloud cloud = CloudOf(lidar.Simulate(i, lidar_options));
    const cv::Mat bgr = RgbToBgr(image.rgb);
    record.sim_ms = MsSince(t0);
    const Calibration input_belief = tracker.belief();
    Prediction p = predictor.Predict(bgr, cloud, input_belief, record.truth, nullptr, s.seed, i);
    predicts_intrinsics = p.predicts_intrinsics;
    // With refinement in the loop the net's prediction is the measurement
    // only until a refinement is used, and again after one that is not
    // (re-acquisition); between used refinements the filter runs on process
    // noise alone, so the net's scene-correlated errors do not pull it.
    bool measured = true;
    if (s.refine.enabled) {
      const auto tr = Clock::now();
      window.push_back(MakeRefineFrame(bgr, cloud, refine_options));
      window.back().world_from_lidar = scene.trajectory.At(i * scene.frame_period_s);  // as poses.txt
      if (static_cast<int>(window.size()) > kept_frames) window.pop_front();
      if (static_cast<int>(window.size()) >= s.refine.window && (i + 1) % s.refine.every == 0) {
        // The last `window` frames are solved; those before them only help place their points.
        const auto split = window.end() - s.refine.window;
        const std::vector<RefineFrame> frames(split, window.end()), earlier(window.begin(), split);
        RefineResult r = Refine(frames, input_belief, refine_options, &input_belief, &earlier);
        // A jump the net sees, on a frame whose rotation it can read (its
        // sigma within the tracker's gate).
        const bool net_jump = p.sigma_rot_rad <= s.tracker.max_sigma_rot_deg * kRadPerDeg &&
                              RotationAngle(CorrectionBetween(input_belief, p.predicted).delta.rotation) > kJumpRad;
        if (net_jump) {
          const RefineResult from_net = Refine(frames, p.predicted, refine_options, &input_belief, &earlier);
          if (AlignsBetter(from_net, r)) r = from_net;
          // And from the net's rotation with the belief's translation and
          // intrinsics, the net's weakest outputs (as in RefineFromPrediction):
          // with the equalised edges both other starts ended 0.35 deg off
          // after city-shock's step (docs/refine.md, "Equalised edges").
          Calibration turned = input_belief;
          turned.cam_from_lidar.rotation = p.predicted.cam_from_lidar.rotation;
          const RefineResult from_turned = Refine(frames, turned, refine_options, &input_belief, &earlier);
          if (AlignsBetter(from_turned, r)) r = from_turned;
        }
        ++refines;
        refinement_holds = RefineAligned(r);
        if (refinement_holds) {
          Prediction m = MeasurementFromRefine(r, input_belief, reuse);
          m.prep_ms = p.prep_ms, m.net_ms = p.net_ms;
          m.sift_keypoints = p.sift_keypoints, m.iou = p.iou;
          // A jump both estimators see: the net's and the refinement's.
          const double from_belief = RotationAngle(CorrectionBetween(input_belief, r.theta).delta.rotation);
          m.confirmed_step = net_jump && from_belief > kJumpRad &&
                             RotationAngle(CorrectionBetween(p.predicted, r.theta).delta.rotation) < from_belief;
          p = m;
          ++refines_used;
        }
      } else {
        measured = !refinement_holds;
      }
      refine_ms += MsSince(tr);
    }
    record.step = measured ? tracker.Update(p) : tracker.Skip("between refinements");
    record.measured = measured;
    record.has_prediction = true;
    record.prediction = std::move(p);
    probes.Measure(image, &record);
    if (board) board->Detect(bgr);
    sim_ms += record.sim_ms, prep_ms += record.prediction.prep_ms, net_ms += record.prediction.net_ms;
    records.push_back(std::move(record));
    if (i + 1 == s.frames) last_bgr = bgr, last_cloud = cloud;
    progress->Step(s.name);
  }

  const BoardBaseline::Outcome boards = board ? board->Finish(records, nominal) : BoardBaseline::Outcome{};
  const SequenceScore score =
      ScoreSequence(records, nominal, ShockFrames(s.drift, s.frames),
                    FlagThresholds::FromTracker(s.tracker, predicts_intrinsics), s.scoring, boards.reprojection);
  Json j;
  j["name"] = s.name;
  j["kind"] = ScenarioKindName(s.kind);
  j["scene"] = s.scene;
  j["drift"] = s.drift_name;
  j["frames"] = s.frames;
  j["seed"] = s.seed;
  j["nominal"] = CalibrationToJson(nominal);
  j["drift_spec"] = DriftSpecYaml(s.drift);
  j["single_pass"] = score.single_pass;
  j["tracking"] = score.tracking;
  if (s.refine.enabled)
    j["refine"] = {{"window", s.refine.window}, {"every", s.refine.every}, {"solves", refines}, {"used", refines_used},
                   {"ms_per_frame", refine_ms / std::max(1, s.frames)}};
  j["robustness"] = score.robustness;
  if (board) j["checkerboard"] = boards.json;
  Json per_frame = Json::array();
  for (size_t i = 0; i < records.size(); ++i) per_frame.push_back(PerFrameJson(records[i], score.frames[i], nominal));
  j["per_frame"] = std::move(per_frame);
  if (!boards.errors.empty()) j["errors"] = boards.errors;
  j["timing"] = TimingJson(sim_ms, prep_ms, net_ms, s.frames, std::chrono::duration<double>(Clock::now() - start).count());
  if (board) j["timing"]["checkerboard_detect_ms_per_frame"] = board->detect_ms() / s.frames;
  totals->sim_ms += sim_ms, totals->prep_ms += prep_ms, totals->net_ms += net_ms, totals->frames += s.frames;

  if (o.images && !last_bgr.empty()) {
    const FrameRecord& last = records.back();
    const std::string at = "frame " + std::to_string(last.frame) + ": ";
    run->images.push_back({s.name, at + "Lidar through the nominal theta0", EncodeJpeg(DrawLidarOverlay(last_bgr, last_cloud, nominal))});
    run->images.push_back({s.name, at + "Lidar through the tracked theta", EncodeJpeg(DrawLidarOverlay(last_bgr, last_cloud, last.believed()))});
  }
  run->frames.push_back({s.name, /*tracked=*/true, nominal, std::move(records), score.frames});
  return j;
}

// The KITTI frame "FOLDER/ID" under `root`.
DatasetFrame FindKittiFrame(const std::string& root, const std::string& spec, const std::string& camera) {
  const size_t slash = spec.rfind('/');
  const std::string folder = (fs::path(root) / spec.substr(0, slash)).string(), id = spec.substr(slash + 1);
  const Dataset ds = OpenDataset(folder, camera);
  for (const DatasetFrame& f : ds.frames)
    if (f.id == id) return f;
  throw InputError(folder, "", "no frame '" + id + "' (from kitti_frames entry " + spec + ")");
}

// The deviation of sample k of a frame: the suite's list, else drawn within
// the ranges as the label generation does (dxi reflected so xi* >= 0).
Correction KittiDeviation(const Scenario& s, const DeviationRanges& ranges, const Calibration& recorded, int frame_pos,
                          int k) {
  if (!s.deviations.empty()) return s.deviations[static_cast<size_t>(k)].ToCorrection();
  Correction c = SampleDeviation(ranges, HashKey(s.seed, static_cast<uint64_t>(frame_pos), static_cast<uint64_t>(k),
                                                 HashPurpose("validate_kitti_inject")));
  if (recorded.xi + c.dxi < 0) c.dxi = -c.dxi;
  return c;
}

// Samples (kitti) or frames (sim) of a scenario.
int FramesOf(const Scenario& s) {
  if (s.kind == ScenarioKind::kSim) return s.frames;
  const int per_frame = !s.deviations.empty()        ? static_cast<int>(s.deviations.size())
                        : s.deviation_scale == 0 ? 1
                                                     : s.deviations_per_frame;
  return static_cast<int>(s.kitti_frames.size()) * per_frame;
}

// KITTI frames, one sample per (frame, deviation). Protocol "paper": the
// image re-distorted to truth = recorded + deviation, the net believing the
// recorded calibration. Protocol "loop": truth = recorded, believed =
// recorded + deviation, the image as recorded; with refine.enabled the frame
// alone is refined from the net's theta (global start, as `calibrate
// --refine --window 1`), groups it cannot see kept at the believed values.
// `no_correction` holds the believed theta's errors, the start to beat.
Json RunKittiScenario(const Scenario& s, const FramePredictor& predictor, const RunnerOptions& o, Progress* progress,
                      Totals* totals, SuiteRun* run) {
  const auto start = Clock::now();
  const std::string root =
      !s.data.empty() ? s.data : DefaultKittiRoot(o.kitti_root.empty() ? CALICA_KITTI_DEFAULT_ROOT : o.kitti_root);
  if (!fs::is_directory(root))
    throw InputError(root, "", "KITTI root not found (scenario " + s.name + "; set data:, --kitti-root or KITTI_ROOT)");
  DeviationRanges ranges = predictor.label_ranges();
  ranges.f_px *= s.deviation_scale, ranges.xi *= s.deviation_scale;
  ranges.rot_deg *= s.deviation_scale, ranges.trans_m *= s.deviation_scale;
  const bool no_deviation = s.deviations.empty() && s.deviation_scale == 0;
  const int per_frame_count = FramesOf(s) / static_cast<int>(s.kitti_frames.size());
  const bool loop = s.protocol == "loop";
  RefineOptions refine_options;
  refine_options.threads = o.threads;

  double prep_ms = 0, net_ms = 0, refine_ms = 0;
  std::map<std::string, int> refine_status;
  std::vector<FrameRecord> records;
  for (size_t fi = 0; fi < s.kitti_frames.size(); ++fi) {
    const DatasetFrame frame = FindKittiFrame(root, s.kitti_frames[fi], "02");
    const cv::Mat bgr = ReadImageBgr8(frame.image_path);
    const LidarCloud cloud = ReadPointCloud(frame.cloud_path);
    const Calibration recorded = frame.truth ? *frame.truth : frame.nominal;
    std::vector<RefineFrame> refine_frame;
    if (s.refine.enabled) {
      const auto t0 = Clock::now();
      refine_frame.push_back(MakeRefineFrame(bgr, cloud, refine_options));
      refine_ms += MsSince(t0);
    }
    for (int k = 0; k < per_frame_count; ++k) {
      const Correction dev = no_deviation ? Correction{} : KittiDeviation(s, ranges, recorded, static_cast<int>(fi), k);
      const Calibration deviated = ApplyCorrection(recorded, dev);
      FrameRecord record;
      record.frame = static_cast<int>(records.size());
      record.kitti_frame = s.kitti_frames[fi];
      record.deviation = k;
      record.truth = loop ? recorded : deviated;
      record.step.belief = loop ? deviated : recorded;  // untracked: the believed theta
      const Calibration& truth = record.truth;
      const Calibration& believed = record.step.belief;
      record.has_prediction = true;
      record.prediction = loop ? predictor.Predict(bgr, cloud, believed, truth, nullptr, s.seed, fi * 100000 + k)
                               : predictor.Predict(bgr, cloud, recorded, truth, &recorded, s.seed, fi * 100000 + k);
      prep_ms += record.prediction.prep_ms, net_ms += record.prediction.net_ms;
      if (s.refine.enabled) {
        const auto t0 = Clock::now();
        const RefineResult r = RefineFromPrediction(refine_frame, record.prediction.predicted, refine_options, believed);
        refine_ms += MsSince(t0);
        ++refine_status[r.status];
        record.net = record.prediction.predicted;
        record.prediction.predicted = r.theta;  // the final theta
        record.refine = {r.status, r.alignment_ratio, r.nid_start, r.nid_final, r.ms};
      }
      records.push_back(std::move(record));
      progress->Step(s.name);
    }
  }
  const KittiScore score = ScoreKitti(records);
  const int samples = static_cast<int>(records.size());
  Json j;
  j["name"] = s.name;
  j["kind"] = ScenarioKindName(s.kind);
  j["protocol"] = s.protocol;
  j["deviation_scale"] = no_deviation ? 0.0 : s.deviation_scale;
  j["data"] = root;
  j["frames"] = samples;
  j["seed"] = s.seed;
  j["single_pass"] = score.single_pass;
  j["no_correction"] = score.no_correction;
  if (s.refine.enabled) {
    j["net"] = score.net;
    j["refine"] = {{"statuses", refine_status}, {"ms_per_frame", refine_ms / std::max<size_t>(1, s.kitti_frames.size())}};
  }
  j["tracking"] = score.tracking;
  j["paper_table"] = score.paper_table;
  Json per_frame = Json::array();
  for (size_t i = 0; i < records.size(); ++i) per_frame.push_back(KittiPerFrameJson(records[i], score.frames[i]));
  j["per_frame"] = std::move(per_frame);
  j["timing"] = TimingJson(0, prep_ms, net_ms, samples, std::chrono::duration<double>(Clock::now() - start).count());
  if (s.refine.enabled) j["timing"]["refine_ms"] = refine_ms;
  totals->prep_ms += prep_ms, totals->net_ms += net_ms, totals->frames += samples;
  const Calibration reference = records.empty() ? Calibration{} : records.front().believed();
  run->frames.push_back({s.name, /*tracked=*/false, reference, std::move(records), score.frames});
  return j;
}

}  // namespace

std::string RunnerOptions::Check() const {
  if (predictor == PredictorKind::kNet && model_path.empty()) return "--model: required with --predictor net";
  if (std::string e = CheckThreadCount("--threads", threads); !e.empty()) return e;
  if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count) return "--shard: expected 0 <= K < N";
  for (double s : {oracle.f_px, oracle.xi, oracle.rot_deg, oracle.trans_m})
    if (!(s >= 0) || !std::isfinite(s)) return "oracle noise: must be finite and >= 0";
  return "";
}

SuiteRun RunSuite(const Suite& suite, const RunnerOptions& o) {
  if (const std::string e = o.Check(); !e.empty()) throw ConfigError(e);
  const auto start = Clock::now();
  std::vector<const Scenario*> chosen;
  const std::set<std::string> only(o.only.begin(), o.only.end());
  for (const Scenario& s : suite.scenarios)
    if (only.empty() || only.count(s.name)) chosen.push_back(&s);
  for (const std::string& name : only) {
    bool found = false;
    for (const Scenario& s : suite.scenarios) found = found || s.name == name;
    if (!found) throw ConfigError("--scenario: the suite " + suite.path + " has no scenario '" + name + "'");
  }
  for (const Scenario* s : chosen) CheckTracker(suite, *s);  // before the long work
  Json selected = Json::array();
  if (o.sharded()) {
    std::vector<const Scenario*> mine;
    for (size_t i = 0; i < chosen.size(); ++i) {
      selected.push_back(chosen[i]->name);
      if (ShardOwns(static_cast<int>(i), o.shard_index, o.shard_count)) mine.push_back(chosen[i]);
    }
    chosen = std::move(mine);
  }

  const FramePredictor predictor(o.predictor, o.model_path, o.threads, o.oracle);
  int total = 0;
  for (const Scenario* s : chosen) total += FramesOf(*s);
  Progress progress("calica validate", total, "frames", o.progress, 15.0);

  SuiteRun run;
  Json& report = run.report;
  report["calica_version"] = kCalicaVersion;
  report["model"] = predictor.ModelJson();
  report["predictor"] = PredictorKindName(o.predictor);
  report["suite"] = {{"path", suite.path}, {"sha256", Sha256Hex(suite.text)}, {"name", suite.name}};
  if (o.sharded()) report["shard"] = {{"index", o.shard_index}, {"count", o.shard_count}, {"selected", selected}};
  report["scenarios"] = Json::array();
  Totals totals;
  for (const Scenario* s : chosen) {
    report["scenarios"].push_back(s->kind == ScenarioKind::kSim
                                      ? RunSimScenario(suite, *s, predictor, o, &progress, &totals, &run)
                                      : RunKittiScenario(*s, predictor, o, &progress, &totals, &run));
  }
  report["gate"] = nullptr;  // ApplyGate (report.h)
  const int sim_frames = [&] {
    int n = 0;
    for (const Scenario* s : chosen) n += s->kind == ScenarioKind::kSim ? s->frames : 0;
    return std::max(1, n);
  }();
  report["timing"] = {{"sim_ms_per_frame", totals.sim_ms / sim_frames},
                      {"net_ms_per_frame", totals.net_ms / std::max(1, totals.frames)},
                      {"prep_ms_per_frame", totals.prep_ms / std::max(1, totals.frames)},
                      {"frames", totals.frames},
                      {"total_s", std::chrono::duration<double>(Clock::now() - start).count()}};
  return run;
}

}  // namespace calica
