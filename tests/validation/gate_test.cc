// The release gate on hand-made reports: thresholds, the baseline comparison
// with the suite's tolerances, and failure lines that name scenario, metric,
// value and limit.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "validation/report.h"
#include "validation/suite.h"
#include "tests/core/temp_dir.h"

namespace calica {
namespace {

using Json = nlohmann::ordered_json;

Suite TwoScenarioSuite() {
  return ParseSuite(
      "tolerances: {relative: 0.1, absolute: {tracking: {settle_frames: 2}}}\n"
      "scenarios:\n"
      "  - name: shock\n"
      "    scene: city\n"
      "    thresholds: {tracking: {rot_rmse_deg: 0.3, settle_frames: 20, false_alarms: 0}}\n"
      "  - name: static\n"
      "    scene: city\n"
      "    thresholds: {tracking: {false_alarms: 0}, single_pass: {reproj_rmse_px: 1.0}}\n",
      "gate.yaml", "");
}

Json Scenario(const std::string& name, double rot_rmse, int settle, int false_alarms) {
  Json s;
  s["name"] = name;
  s["single_pass"] = {{"rot_geodesic_deg", 0.5}, {"reproj_rmse_px", nullptr}};
  s["tracking"] = {{"rot_rmse_deg", rot_rmse}, {"settle_frames", settle}, {"false_alarms", false_alarms}};
  return s;
}

Json Report(const Json& a, const Json& b) { return {{"scenarios", Json::array({a, b})}}; }

bool Contains(const std::vector<std::string>& lines, const std::string& text) {
  for (const std::string& l : lines)
    if (l == text) return true;
  return false;
}

TEST(Gate, PassesWithinThresholds) {
  Json r = Report(Scenario("shock", 0.2, 12, 0), Scenario("static", 0.1, 0, 0));
  // static's reproj_rmse_px is thresholded but null: that alone fails.
  r["scenarios"][1]["single_pass"]["reproj_rmse_px"] = 0.4;
  const GateResult g = ApplyGate(&r, TwoScenarioSuite(), nullptr);
  EXPECT_TRUE(g.pass);
  EXPECT_TRUE(g.failures.empty());
  EXPECT_TRUE(r["gate"]["pass"].get<bool>());
  EXPECT_TRUE(r["scenarios"][0]["pass"].get<bool>());
  EXPECT_TRUE(r["gate"]["baseline"].is_null());
}

TEST(Gate, EachFailureNamesScenarioMetricValueAndLimit) {
  Json r = Report(Scenario("shock", 0.45, 31, 0), Scenario("static", 0.1, 0, 2));
  const GateResult g = ApplyGate(&r, TwoScenarioSuite(), nullptr);
  EXPECT_FALSE(g.pass);
  EXPECT_TRUE(Contains(g.failures, "shock: tracking.rot_rmse_deg = 0.45 > 0.3 (threshold)")) << g.failures.size();
  EXPECT_TRUE(Contains(g.failures, "shock: tracking.settle_frames = 31 > 20 (threshold)"));
  EXPECT_TRUE(Contains(g.failures, "static: tracking.false_alarms = 2 > 0 (threshold)"));
  EXPECT_TRUE(Contains(g.failures, "static: single_pass.reproj_rmse_px not measured (threshold 1)"));
  EXPECT_EQ(g.failures.size(), 4u);
  // Per scenario too, and in the report.
  EXPECT_FALSE(r["scenarios"][0]["pass"].get<bool>());
  EXPECT_EQ(r["scenarios"][0]["failures"].size(), 2u);
  EXPECT_EQ(r["gate"]["failures"].size(), 4u);
}

TEST(Gate, ThresholdIsInclusive) {
  Json r = Report(Scenario("shock", 0.3, 20, 0), Scenario("static", 0.1, 0, 0));
  r["scenarios"][1]["single_pass"]["reproj_rmse_px"] = 1.0;
  EXPECT_TRUE(ApplyGate(&r, TwoScenarioSuite(), nullptr).pass);
}

TEST(Gate, BaselineRegressionBeyondToleranceFails) {
  // No thresholds: only the baseline judges.
  const Suite suite = ParseSuite("tolerances: {relative: 0.1}\nscenarios: [{name: shock, scene: city}, {name: static, scene: city}]\n",
                                 "b.yaml", "");
  const Json old_json = Report(Scenario("shock", 0.20, 10, 0), Scenario("static", 0.10, 0, 0));
  const nlohmann::json old = nlohmann::json::parse(old_json.dump());
  // rot_rmse_deg: allowed = max(0.1 * 0.20, default 0.02) = 0.02 -> limit 0.22.
  Json ok = Report(Scenario("shock", 0.2199, 13, 0), Scenario("static", 0.119, 0, 0));
  EXPECT_TRUE(ApplyGate(&ok, suite, &old, "old.json").pass) << ok["gate"].dump();
  EXPECT_EQ(ok["gate"]["baseline"], "old.json");
  Json bad = Report(Scenario("shock", 0.25, 14, 0), Scenario("static", 0.10, 0, 1));
  const GateResult g = ApplyGate(&bad, suite, &old, "old.json");
  EXPECT_FALSE(g.pass);
  EXPECT_TRUE(Contains(g.failures, "shock: tracking.rot_rmse_deg = 0.25 > 0.22 (baseline 0.2 + tolerance 0.02)"));
  // settle_frames: default absolute tolerance 3 frames -> limit 13.
  EXPECT_TRUE(Contains(g.failures, "shock: tracking.settle_frames = 14 > 13 (baseline 10 + tolerance 3)"));
  // false_alarms: no tolerance at all.
  EXPECT_TRUE(Contains(g.failures, "static: tracking.false_alarms = 1 > 0 (baseline 0 + tolerance 0)"));
  EXPECT_EQ(g.failures.size(), 3u);
}

TEST(Gate, BaselineMetricLostFailsAndNewScenarioIsSkipped) {
  const Suite suite = ParseSuite("scenarios: [{name: shock, scene: city}]\n", "b.yaml", "");
  const nlohmann::json old = nlohmann::json::parse(Report(Scenario("shock", 0.2, 10, 0), Scenario("gone", 0.1, 0, 0)).dump());
  Json now = Report(Scenario("shock", 0.2, 10, 0), Scenario("new", 9.0, 99, 9));
  now["scenarios"][0]["tracking"]["settle_frames"] = nullptr;
  const GateResult g = ApplyGate(&now, suite, &old);
  ASSERT_EQ(g.failures.size(), 1u);
  EXPECT_EQ(g.failures[0], "shock: tracking.settle_frames not measured (baseline 10)");
}

TEST(Gate, RunnerErrorsFailTheScenario) {
  const Suite suite = ParseSuite("scenarios: [{name: cb, scene: checkerboard}]\n", "b.yaml", "");
  Json s = Scenario("cb", 0.1, 0, 0);
  s["errors"] = {"checkerboard baseline: 0 board views detected, need >= 3"};
  Json r = {{"scenarios", Json::array({s})}};
  const GateResult g = ApplyGate(&r, suite, nullptr);
  ASSERT_EQ(g.failures.size(), 1u);
  EXPECT_EQ(g.failures[0], "cb: checkerboard baseline: 0 board views detected, need >= 3");
}

TEST(Gate, EveryThresholdKeyIsAGateMetric) {
  for (const ReportMetric* m : GateMetrics()) {
    EXPECT_EQ(FindGateMetric(m->key), m);
    ASSERT_TRUE(m->gated()) << m->key;
    EXPECT_GE(*m->default_tolerance, 0.0) << m->key;
  }
  EXPECT_EQ(FindGateMetric("tracking.speed"), nullptr);
  // Reported keys are no gate metrics (a suite cannot threshold a count of frames).
  EXPECT_EQ(FindGateMetric("tracking.frames_scored"), nullptr);
  EXPECT_EQ(FindGateMetric("tracking.settled"), nullptr);
  // MetricValue reads section.name, null and absent alike are "not measured".
  const Json s = Scenario("x", 0.25, 3, 0);
  EXPECT_DOUBLE_EQ(*MetricValue(s, "tracking.rot_rmse_deg"), 0.25);
  EXPECT_FALSE(MetricValue(s, "single_pass.reproj_rmse_px"));
  EXPECT_FALSE(MetricValue(s, "robustness.max_rot_err_deg"));
}

TEST(GateBadInput, BaselineFileErrorsNameTheFile) {
  const testing_util::TempDir tmp("calica_gate_test_");
  const std::string dir = tmp.path().string();
  const std::string bad = dir + "/bad.json", other = dir + "/other.json";
  std::ofstream(bad) << "{\"scenarios\": [";
  std::ofstream(other) << "{\"frames\": []}";
  for (const std::string& path : {bad, other, dir + "/missing.json"}) {
    try {
      ReadReportJson(path);
      ADD_FAILURE() << "no error for " << path;
    } catch (const InputError& e) {
      EXPECT_EQ(e.path(), path);
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(Report, WrittenAtomicallyAndReadBack) {
  const testing_util::TempDir tmp("calica_report_test_");
  const std::string dir = (tmp.path() / "out").string();
  Json r = Report(Scenario("shock", 0.2, 1, 0), Scenario("static", 0.1, 0, 0));
  const std::string path = WriteReportJson(dir, r);
  EXPECT_EQ(ReadReportJson(path).dump(), nlohmann::json::parse(r.dump()).dump());
  for (const auto& e : std::filesystem::directory_iterator(dir)) EXPECT_EQ(e.path().filename(), "report.json");
}

TEST(Report, PaperTableShowsKittiBesideThePaper) {
  Json k;
  k["name"] = "kitti-eval";
  k["kind"] = "kitti";
  k["paper_table"] = {{"samples", 140}, {"rot_axis_mean_deg", 0.321}, {"trans_axis_mean_m", 0.045}};
  const Json r = {{"scenarios", Json::array({Scenario("shock", 0.2, 1, 0), k})}};
  const std::string t = PaperTable(r);
  EXPECT_NE(t.find("kitti-eval"), std::string::npos) << t;
  EXPECT_NE(t.find("0.321"), std::string::npos) << t;
  EXPECT_NE(t.find("0.154"), std::string::npos) << t;  // paper rotation
  EXPECT_NE(t.find("0.059"), std::string::npos) << t;  // paper translation
  EXPECT_EQ(PaperTable({{"scenarios", Json::array({Scenario("shock", 0.2, 1, 0)})}}), "");
}

TEST(Report, Sha256OfKnownVector) {
  // FIPS 180-2 example: SHA-256("abc").
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

}  // namespace
}  // namespace calica
