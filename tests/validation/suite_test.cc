// Validation suites: the shipped suites load; defaults reach every scenario
// and can be overridden or dropped; bad files name file, line and key.
#include <gtest/gtest.h>

#include <string>

#include "core/error.h"
#include "validation/suite.h"

namespace calica {
namespace {

const std::string kAssets = CALICA_ASSETS_DIR;

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseSuite(yaml, "s.yaml", "");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const Scenario& Named(const Suite& s, const std::string& name) {
  for (const Scenario& sc : s.scenarios)
    if (sc.name == name) return sc;
  ADD_FAILURE() << "no scenario " << name;
  return s.scenarios.front();
}

TEST(Suite, DefaultSuiteHasTheScenariosOfIssue6) {
  const Suite s = LoadSuite(kAssets + "/suites/default.yaml");
  EXPECT_EQ(s.name, "default");
  // city with a shock, residential with random walk + thermal, highway,
  // tunnel-wall, checkerboard, and 200 frames without drift.
  const Scenario& shock = Named(s, "city-shock");
  EXPECT_EQ(shock.description.kind, SceneKind::kCity);
  ASSERT_EQ(shock.drift.components.size(), 1u);
  EXPECT_EQ(shock.drift.components[0].kind, DriftKind::kShock);
  EXPECT_DOUBLE_EQ(shock.drift.components[0].magnitude.rot_deg, 1.5);
  const Scenario& res = Named(s, "residential-drift");
  ASSERT_EQ(res.drift.components.size(), 2u);
  EXPECT_EQ(res.drift.components[0].kind, DriftKind::kRandomWalk);
  EXPECT_EQ(res.drift.components[1].kind, DriftKind::kThermal);
  EXPECT_EQ(Named(s, "highway").description.kind, SceneKind::kHighway);
  EXPECT_EQ(Named(s, "tunnel-wall").description.kind, SceneKind::kTunnelWall);
  EXPECT_EQ(Named(s, "checkerboard").description.kind, SceneKind::kCheckerboard);
  const Scenario& stat = Named(s, "city-static");
  EXPECT_EQ(stat.frames, 200);
  EXPECT_TRUE(stat.drift.components.empty());
  // The suite-wide defaults reach every scenario, refinement in the loop among them.
  for (const Scenario& sc : s.scenarios) {
    EXPECT_EQ(sc.thresholds.count("tracking.false_alarms"), 1u) << sc.name;
    EXPECT_TRUE(sc.refine.enabled) << sc.name;
  }
  // Issue 19's numbers gate the two drifting city and residential scenarios.
  for (const char* name : {"city-shock", "residential-drift"}) {
    const Scenario& sc = Named(s, name);
    EXPECT_DOUBLE_EQ(sc.thresholds.at("tracking.rot_rmse_deg"), 0.05) << name;
    EXPECT_DOUBLE_EQ(sc.thresholds.at("tracking.trans_rmse_m"), 0.02) << name;
    EXPECT_DOUBLE_EQ(sc.thresholds.at("tracking.field_rms_px"), 1.0) << name;
  }
  // The 10-minute budget: about 1000 full frames at ~0.2 s (suite header).
  int frames = 0;
  for (const Scenario& sc : s.scenarios) frames += sc.frames;
  EXPECT_LE(frames, 1200);
  // The ablation: the same scenarios with the net alone in the loop.
  const Suite net = LoadSuite(kAssets + "/suites/net-loop.yaml");
  ASSERT_EQ(net.scenarios.size(), s.scenarios.size());
  for (size_t i = 0; i < s.scenarios.size(); ++i) {
    EXPECT_EQ(net.scenarios[i].name, s.scenarios[i].name);
    EXPECT_EQ(net.scenarios[i].seed, s.scenarios[i].seed);
    EXPECT_EQ(net.scenarios[i].frames, s.scenarios[i].frames);
    EXPECT_FALSE(net.scenarios[i].refine.enabled) << net.scenarios[i].name;
  }
}

TEST(Suite, KittiSuiteListsOnlyEvaluationFrames) {
  const Suite s = LoadSuite(kAssets + "/suites/kitti.yaml");
  // The paper protocol, and the loop protocol from a quarter of the ranges
  // and from KITTI's calibration itself, both refined.
  ASSERT_EQ(s.scenarios.size(), 3u);
  EXPECT_EQ(s.scenarios[0].protocol, "paper");
  EXPECT_EQ(s.scenarios[0].deviations_per_frame, 20);
  EXPECT_FALSE(s.scenarios[0].refine.enabled);
  EXPECT_EQ(s.scenarios[1].protocol, "loop");
  EXPECT_DOUBLE_EQ(s.scenarios[1].deviation_scale, 0.25);
  EXPECT_TRUE(s.scenarios[1].refine.enabled);
  EXPECT_EQ(s.scenarios[2].protocol, "loop");
  EXPECT_DOUBLE_EQ(s.scenarios[2].deviation_scale, 0.0);
  EXPECT_TRUE(s.scenarios[2].refine.enabled);
  for (const Scenario& k : s.scenarios) {
    EXPECT_EQ(k.kind, ScenarioKind::kKitti);
    // SPLITS.md: the evaluation-only frames; none of the 2011_09_26 object/training ones.
    for (const std::string& f : k.kitti_frames) {
      const bool eval = f == "object/training/000000" || f == "object/training/000006" ||
                        f.rfind("object/testing/", 0) == 0 || f.find("drive_UNKNOWN_sync") != std::string::npos;
      EXPECT_TRUE(eval) << k.name << ": " << f;
    }
    EXPECT_EQ(k.kitti_frames.size(), 7u) << k.name;
  }
}

TEST(Suite, ScenarioOverridesAndDropsDefaults) {
  const Suite s = ParseSuite(
      "seed: 5\n"
      "defaults:\n"
      "  frames: 30\n"
      "  camera_scale: 0.5\n"
      "  tracker: {process_rot_deg: 0.03}\n"
      "  thresholds: {tracking: {rot_rmse_deg: 0.3, false_alarms: 0}}\n"
      "tolerances: {relative: 0.2, absolute: {tracking: {rot_rmse_deg: 0.05}}}\n"
      "scenarios:\n"
      "  - {name: a, scene: city}\n"
      "  - name: b\n"
      "    scene: highway\n"
      "    seed: 9\n"
      "    frames: 12\n"
      "    lidar: vlp16\n"
      "    drift: thermal+shock\n"
      "    tracker: {flag_rot_deg: 0.5, outlier_test: false}\n"
      "    thresholds: {tracking: {false_alarms: ~, settle_frames: 20}}\n",
      "s.yaml", "");
  ASSERT_EQ(s.scenarios.size(), 2u);
  const Scenario& a = s.scenarios[0];
  const Scenario& b = s.scenarios[1];
  EXPECT_EQ(a.seed, 5u);  // the suite's seed
  EXPECT_EQ(b.seed, 9u);
  EXPECT_EQ(a.frames, 30);
  EXPECT_EQ(b.frames, 12);
  EXPECT_DOUBLE_EQ(a.tracker.process_rot_deg, 0.03);
  EXPECT_DOUBLE_EQ(b.tracker.process_rot_deg, 0.03);  // inherited
  EXPECT_DOUBLE_EQ(b.tracker.flag_rot_deg, 0.5);
  EXPECT_FALSE(b.tracker.outlier_test);
  EXPECT_TRUE(a.tracker.outlier_test);
  EXPECT_DOUBLE_EQ(a.tracker.flag_rot_deg, TrackerOptions{}.flag_rot_deg);
  EXPECT_EQ(a.thresholds.size(), 2u);
  EXPECT_EQ(b.thresholds.count("tracking.false_alarms"), 0u);  // dropped with ~
  EXPECT_DOUBLE_EQ(b.thresholds.at("tracking.settle_frames"), 20.0);
  EXPECT_DOUBLE_EQ(b.thresholds.at("tracking.rot_rmse_deg"), 0.3);
  EXPECT_EQ(b.description.rig.lidar, "vlp16");
  ASSERT_EQ(b.drift.components.size(), 2u);
  // camera_scale halves the scene's camera, keeping the field of view.
  const Calibration full = LoadSceneDescription("city").rig.theta0;
  const Calibration& half = a.description.rig.theta0;
  EXPECT_EQ(half.width, 621);
  EXPECT_NEAR(half.f, full.f * 0.5, 1e-9);
  EXPECT_NEAR((half.cx + 0.5) / half.width, (full.cx + 0.5) / full.width, 1e-12);
  // Baseline tolerances: the suite's relative one, absolute per metric or the default.
  EXPECT_DOUBLE_EQ(s.tolerances.Allowed("tracking.rot_rmse_deg", 0.1), 0.05);   // absolute wins
  EXPECT_DOUBLE_EQ(s.tolerances.Allowed("tracking.rot_rmse_deg", 1.0), 0.2);    // relative wins
}

TEST(Suite, InlineDriftAndExplicitKittiDeviations) {
  const Suite s = ParseSuite(
      "scenarios:\n"
      "  - name: shock\n"
      "    scene: city\n"
      "    drift: {components: [{profile: shock, frame: 7, rot_deg: 1.0}]}\n"
      "  - name: k\n"
      "    kind: kitti\n"
      "    kitti_frames: [object/testing/000000]\n"
      "    deviations: [{f_px: 10, xi: 0.1, rot_deg: [1, 0, 0], trans_m: [0, 0.1, 0]}]\n",
      "s.yaml", "");
  ASSERT_EQ(s.scenarios[0].drift.components.size(), 1u);
  EXPECT_EQ(s.scenarios[0].drift.components[0].frame, 7);
  EXPECT_EQ(s.scenarios[0].drift_name, "inline");
  ASSERT_EQ(s.scenarios[1].deviations.size(), 1u);
  const Correction c = s.scenarios[1].deviations[0].ToCorrection();
  EXPECT_DOUBLE_EQ(c.df, 10.0);
  EXPECT_NEAR(RotationAngle(c.delta.rotation), M_PI / 180.0, 1e-12);
  EXPECT_DOUBLE_EQ(c.delta.translation.y(), 0.1);
}

// Each bad input names the file, the line and the key.
struct BadCase {
  const char* yaml;
  const char* where;  // "s.yaml:LINE:"
  const char* key;
  const char* reason;
};

class SuiteBadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(SuiteBadInput, NamesFileLineAndKey) {
  const BadCase& c = GetParam();
  const std::string e = ErrorOf(c.yaml);
  EXPECT_NE(e.find(c.where), std::string::npos) << e;
  EXPECT_NE(e.find(c.key), std::string::npos) << e;
  EXPECT_NE(e.find(c.reason), std::string::npos) << e;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, SuiteBadInput,
    ::testing::Values(
        BadCase{"scenarios:\n  - {name: a, scene: city}\ncolour: red\n", "s.yaml:3:", "colour", "unknown key"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    frames: 0\n", "s.yaml:4:", "scenarios[0].frames", "outside"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    framez: 3\n", "s.yaml:4:", "scenarios[0].framez", "unknown key"},
        BadCase{"scenarios:\n  - name: a\n    scene: town\n", "s.yaml:3:", "scenarios[0].scene", "unknown scene"},
        BadCase{"scenarios:\n  - {name: a, scene: city}\n  - {name: a, scene: city}\n", "s.yaml:3:", "scenarios[1].name", "duplicate"},
        BadCase{"scenarios:\n  - {name: 'a b', scene: city}\n", "s.yaml:2:", "scenarios[0].name", "A-Za-z0-9"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    thresholds:\n      tracking: {rot_rsme_deg: 1}\n",
                "s.yaml:5:", "thresholds.tracking.rot_rsme_deg", "unknown metric"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    thresholds:\n      tracking: {rot_rmse_deg: -1}\n",
                "s.yaml:5:", "thresholds.tracking.rot_rmse_deg", ">= 0"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    thresholds: {speed: {x: 1}}\n", "s.yaml:4:",
                "thresholds.speed", "unknown section"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    drift: wobble\n", "s.yaml:4:", "scenarios[0].drift",
                "unknown profile"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    drift:\n      components: [{profile: shock, rot_deg: 9}]\n",
                "s.yaml:5:", "scenarios[0].drift", "rot_deg"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    tracker: {process_rot_dg: 1}\n", "s.yaml:4:",
                "scenarios[0].tracker.process_rot_dg", "unknown key"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    tracker: {outlier_probability: 1.0}\n", "s.yaml:4:",
                "tracker.outlier_probability", "(0, 1)"},
        // The tracker's own domain (calica/tracker/tracker.h's field list), at the key.
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    tracker:\n      flag_rot_deg: 60\n", "s.yaml:5:",
                "scenarios[0].tracker.flag_rot_deg", "<= 45 (degrees)"},
        BadCase{"scenarios:\n  - name: a\n    scene: city\n    tracker:\n      starved_frames: 0\n", "s.yaml:5:",
                "scenarios[0].tracker.starved_frames", ">= 1"},
        BadCase{"scenarios:\n  - name: a\n    kind: kitti\n    kitti_frames: [object]\n", "s.yaml:4:",
                "scenarios[0].kitti_frames[0]", "FOLDER/FRAME_ID"},
        BadCase{"scenarios:\n  - name: a\n    kind: kitti\n    kitti_frames: [o/1]\n    deviations: [{f_px: 1, q: 2}]\n",
                "s.yaml:5:", "scenarios[0].deviations[0].q", "unknown key"},
        BadCase{"scenarios:\n  - name: a\n    kind: kitti\n    kitti_frames: [o/1]\n    protocol: car\n", "s.yaml:5:",
                "scenarios[0].protocol", "not one of"},
        BadCase{"scenarios:\n  - name: a\n    kind: kitti\n    kitti_frames: [o/1]\n    deviation_scale: 2\n", "s.yaml:5:",
                "scenarios[0].deviation_scale", "[0, 1]"},
        BadCase{"scenarios:\n  - name: a\n    kind: kitti\n    kitti_frames: [o/1]\n    refine: {enabled: true}\n",
                "s.yaml:5:", "scenarios[0].refine", "protocol: loop"},
        BadCase{"scenarios:\n  - name: a\n    kind: lab\n", "s.yaml:3:", "scenarios[0].kind", "not one of"},
        BadCase{"scenarios: []\n", "s.yaml:1:", "scenarios", "non-empty"},
        BadCase{"tolerances: {relative: 0.1, absolute: {tracking: {rot_rmse_deg: ~}}}\nscenarios: [{name: a, scene: city}]\n",
                "s.yaml:1:", "tolerances.absolute.tracking.rot_rmse_deg", "expected a number"},
        BadCase{"scenarios:\n  - name: a\n   scene: city\n", "s.yaml:3:", "", "YAML syntax"}));

TEST(SuiteBadInputFiles, MissingSuiteFileNamesIt) {
  try {
    LoadSuite("/nonexistent/suite.yaml");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "/nonexistent/suite.yaml");
  }
}

}  // namespace
}  // namespace calica
