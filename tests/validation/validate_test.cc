// `calica validate` end to end on a tiny suite (2 scenarios, 20 small
// frames): a no-correction predictor fails the gate with exit 1 and names the
// failing metrics, an exact-plus-noise predictor passes it (so the failure is
// the predictor's), a second run gives the same report apart from timings,
// and bad input is exit 2 with one line.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace calica {
namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string output;  // stdout + stderr
};

Result RunCalica(const std::string& args) {
  const std::string cmd = std::string(CALICA_EXE) + " " + args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) r.output.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The text of the page's <script ... id="ID"> element.
std::string ScriptElement(const std::string& html, const std::string& id) {
  const std::string open = "id=\"" + id + "\">";
  const size_t a = html.find(open);
  if (a == std::string::npos) return "";
  const size_t b = html.find("</script>", a);
  return html.substr(a + open.size(), b - a - open.size());
}

// The page's images (data URIs), in page order.
std::vector<std::string> PageImages(const std::string& html) {
  std::vector<std::string> out;
  for (size_t a = html.find("data:image/jpeg;base64,"); a != std::string::npos;
       a = html.find("data:image/jpeg;base64,", a + 1))
    out.push_back(html.substr(a, html.find('"', a) - a));
  return out;
}

// The shock scenario: a 1.5 deg step at frame 4 of 14. A belief that never
// moves ends 1.5 deg off and never settles; a tracker fed the exact
// correction plus 0.15 deg/axis noise (oracle) is within a few tenths of a
// degree a few frames after its outlier reset. Limits between the two:
// final error 0.5 deg, settling within 8 of the 10 frames after the shock.
const char* kTinySuite = R"(name: tiny
seed: 3
defaults:
  camera_scale: 0.25
  lidar: vlp16
  scoring: {warmup_frames: 2, shock_settle_frames: 6, settle_hold_frames: 2, starved_window: 4}
  thresholds: {tracking: {false_alarms: 0}}
scenarios:
  - name: shock
    scene: city
    frames: 14
    drift: {components: [{profile: shock, frame: 4, rot_deg: 1.5, trans_m: 0.0, f_px: 0.0}]}
    thresholds: {tracking: {final_rot_err_deg: 0.5, settle_frames: 8}}
  - name: static
    scene: residential
    frames: 6
    drift: none
    thresholds: {tracking: {rot_rmse_deg: 0.3}}
)";

class Validate : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("calica_validate_test_" + std::to_string(getpid()));
    fs::create_directories(dir_);
    suite_ = (dir_ / "tiny.yaml").string();
    std::ofstream(suite_) << kTinySuite;
  }
  void TearDown() override { fs::remove_all(dir_); }

  static nlohmann::json ReadReport(const fs::path& out) {
    std::ifstream in(out / "report.json");
    std::stringstream s;
    s << in.rdbuf();
    return nlohmann::json::parse(s.str());
  }
  // `yaml` written to NAME.yaml and validated with the oracle predictor
  // (exact plus noise) into NAME-out.
  Result RunOracleSuite(const std::string& name, const std::string& yaml) const {
    const fs::path suite = dir_ / (name + ".yaml");
    std::ofstream(suite) << yaml;
    return RunCalica("validate --suite " + suite.string() + " --predictor oracle --out " +
                     (dir_ / (name + "-out")).string());
  }
  // The report without its timings (the only part allowed to differ).
  static nlohmann::json WithoutTimings(nlohmann::json j) {
    j.erase("timing");
    for (auto& s : j["scenarios"]) s.erase("timing");
    return j;
  }

  fs::path dir_;
  std::string suite_;
};

TEST_F(Validate, NoCorrectionPredictorFailsNamingMetrics) {
  const fs::path out = dir_ / "none";
  const Result r = RunCalica("validate --suite " + suite_ + " --predictor none --out " + out.string());
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("shock: tracking.final_rot_err_deg = 1.5 > 0.5 (threshold)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("shock: tracking.settle_frames = 10 > 8 (threshold)"), std::string::npos) << r.output;
  const nlohmann::json j = ReadReport(out);
  EXPECT_FALSE(j["gate"]["pass"].get<bool>());
  EXPECT_FALSE(j["scenarios"][0]["pass"].get<bool>());
  EXPECT_TRUE(j["scenarios"][1]["pass"].get<bool>());  // nothing drifts there: standing still is right
  EXPECT_TRUE(fs::exists(out / "report.html"));
}

TEST_F(Validate, OraclePassesAndSecondRunIsIdentical) {
  const fs::path a = dir_ / "a", b = dir_ / "b";
  const Result ra = RunCalica("validate --suite " + suite_ + " --predictor oracle --out " + a.string());
  ASSERT_EQ(ra.code, 0) << ra.output;
  EXPECT_NE(ra.output.find("gate: pass"), std::string::npos) << ra.output;
  const Result rb = RunCalica("validate --suite " + suite_ + " --predictor oracle --no-images --out " + b.string());
  ASSERT_EQ(rb.code, 0) << rb.output;
  const nlohmann::json ja = ReadReport(a), jb = ReadReport(b);
  EXPECT_EQ(WithoutTimings(ja).dump(), WithoutTimings(jb).dump());
  // The contract keys of DESIGN.md's report.json.
  for (const char* k : {"calica_version", "model", "suite", "scenarios", "gate", "timing"}) EXPECT_TRUE(ja.contains(k)) << k;
  for (const char* k : {"sim_ms_per_frame", "net_ms_per_frame", "total_s"}) EXPECT_TRUE(ja["timing"].contains(k)) << k;
  const auto& s = ja["scenarios"][0];
  for (const char* k : {"name", "scene", "drift", "frames", "seed", "single_pass", "tracking", "per_frame", "pass", "failures"})
    EXPECT_TRUE(s.contains(k)) << k;
  for (const char* k : {"rot_axis_mean_deg", "rot_geodesic_deg", "trans_axis_mean_m", "trans_norm_m", "f_err_px", "xi_err",
                        "field_rms_px", "overlay_rms_px", "reproj_rmse_px", "reproj_rmse_baseline_px"})
    EXPECT_TRUE(s["single_pass"].contains(k)) << k;
  for (const char* k : {"rot_rmse_deg", "trans_rmse_m", "f_rmse_px", "xi_rmse", "field_rms_px", "overlay_rms_px",
                        "final_rot_err_deg", "final_trans_err_m", "settle_frames", "detect_delay_frames", "false_alarms"})
    EXPECT_TRUE(s["tracking"].contains(k)) << k;
  ASSERT_EQ(s["per_frame"].size(), 14u);
  for (const char* k : {"frame", "true", "believed", "predicted", "accepted", "confidence"})
    EXPECT_TRUE(s["per_frame"][0].contains(k)) << k;
  // The oracle's single passes scatter around the truth; tracking averages them.
  EXPECT_LT(s["tracking"]["rot_rmse_deg"].get<double>(), s["single_pass"]["rot_geodesic_deg"].get<double>());
}

// DESIGN.md "Errors": a validate killed at any moment leaves no half-written
// report.json / report.html (each is absent, or whole); a run to the end
// prints nothing on stderr (stderr is not a terminal: no progress lines).
TEST_F(Validate, KilledLeavesNoHalfReportAndSuccessIsQuietOnStderr) {
  const fs::path out = dir_ / "killed";
  const std::string args = " validate --suite " + suite_ + " --predictor oracle --out " + out.string();
  for (const char* delay : {"0.3", "1", "2", "3", "4", "6"}) {
    const std::string cmd = "(exec " + std::string(CALICA_EXE) + args + " >/dev/null 2>&1) & pid=$!; sleep " + delay +
                            "; kill -9 $pid 2>/dev/null; wait $pid";
    std::system(cmd.c_str());
    if (fs::exists(out / "report.json")) {
      const nlohmann::json j = nlohmann::json::parse(Slurp(out / "report.json"), nullptr, /*allow_exceptions=*/false);
      EXPECT_FALSE(j.is_discarded()) << "report.json not whole after " << delay << " s";
      EXPECT_TRUE(j.contains("gate")) << delay;
    }
    if (fs::exists(out / "report.html")) {
      const std::string html = Slurp(out / "report.html");
      EXPECT_GE(html.size(), 8u);
      EXPECT_EQ(html.substr(html.size() - 8), "</html>\n") << "report.html not whole after " << delay << " s";
    }
  }
  const std::string cmd = std::string(CALICA_EXE) + args + " >/dev/null 2>" + (dir_ / "stderr").string();
  const int status = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(Slurp(dir_ / "stderr"), "");
}

// With a model (the shipped one or $CALICA_TEST_MODEL): the network path is
// deterministic too.
TEST_F(Validate, NetSecondRunIsIdentical) {
  const char* env = std::getenv("CALICA_TEST_MODEL");
  const std::string model = env && *env ? env : std::string(CALICA_ASSETS_DIR) + "/models/calica-s.safetensors";
  if (!fs::exists(model)) GTEST_SKIP() << "no model at " << model << " (set CALICA_TEST_MODEL)";
  const fs::path a = dir_ / "na", b = dir_ / "nb";
  const std::string args = "validate --suite " + suite_ + " --model " + model + " --scenario static --no-images --out ";
  const Result ra = RunCalica(args + a.string()), rb = RunCalica(args + b.string());
  ASSERT_TRUE(ra.code == 0 || ra.code == 1) << ra.output;
  ASSERT_EQ(ra.code, rb.code) << rb.output;
  EXPECT_EQ(WithoutTimings(ReadReport(a)).dump(), WithoutTimings(ReadReport(b)).dump());
}

// The KITTI protocol's plumbing: with the no-correction predictor the error
// of each sample is the injected deviation itself. A rotation about the
// camera x axis only and a translation along x keep E = delta^-1 exact per
// axis: rot_axis_mean = 0.8 / 3 deg, trans_axis_mean = 0.09 / 3 m.
TEST_F(Validate, KittiScenarioScoresTheInjectedDeviation) {
  const std::string kitti = CALICA_KITTI_ROOT;
  if (!fs::exists(fs::path(kitti) / "object" / "testing")) GTEST_SKIP() << "KITTI samples not at " << kitti;
  const std::string suite = (dir_ / "kitti.yaml").string();
  std::ofstream(suite) << "scenarios:\n  - name: k\n    kind: kitti\n    data: " << kitti
                       << "\n    kitti_frames: [object/testing/000000]\n"
                          "    deviations: [{f_px: 0, xi: 0, rot_deg: [0.8, 0, 0], trans_m: [0.09, 0, 0]}]\n"
                          "    thresholds: {single_pass: {rot_axis_mean_deg: 0.2}}\n";
  const fs::path out = dir_ / "kitti";
  const Result r = RunCalica("validate --suite " + suite + " --predictor none --out " + out.string());
  EXPECT_EQ(r.code, 1) << r.output;  // 0.267 > 0.2
  EXPECT_NE(r.output.find("k: single_pass.rot_axis_mean_deg = 0.2667 > 0.2 (threshold)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("CaLiCaNet (paper)"), std::string::npos) << r.output;
  const nlohmann::json j = ReadReport(out);
  const auto& t = j["scenarios"][0]["paper_table"];
  EXPECT_EQ(t["samples"].get<int>(), 1);
  EXPECT_NEAR(t["rot_axis_mean_deg"].get<double>(), 0.8 / 3, 1e-9);
  EXPECT_NEAR(t["roll_deg"].get<double>(), 0.8, 1e-9);
  EXPECT_NEAR(t["trans_axis_mean_m"].get<double>(), 0.03, 1e-12);
}

// The loop protocol's plumbing: truth = KITTI's calibration, believed = it
// plus the deviation; with the no-correction predictor and no refinement the
// final errors are the believed theta's (ratio 1). With refinement every
// sample gets a status; with deviation_scale 0 one sample per frame, at no
// error before correction.
TEST_F(Validate, KittiLoopProtocolScoresAgainstTheBelievedTheta) {
  const std::string kitti = CALICA_KITTI_ROOT;
  if (!fs::exists(fs::path(kitti) / "object" / "testing")) GTEST_SKIP() << "KITTI samples not at " << kitti;
  const std::string suite = (dir_ / "kitti-loop.yaml").string();
  std::ofstream(suite) << "scenarios:\n"
                          "  - name: plain\n    kind: kitti\n    protocol: loop\n    data: "
                       << kitti
                       << "\n    kitti_frames: [object/testing/000000]\n"
                          "    deviations: [{f_px: 0, xi: 0, rot_deg: [0.8, 0, 0], trans_m: [0.09, 0, 0]}]\n"
                          "  - name: refined\n    kind: kitti\n    protocol: loop\n    refine: {enabled: true}\n    data: "
                       << kitti
                       << "\n    kitti_frames: [object/testing/000000]\n    deviation_scale: 0\n";
  const fs::path out = dir_ / "kitti-loop";
  const Result r = RunCalica("validate --suite " + suite + " --predictor none --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("KITTI, loop protocol"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("CaLiCaNet (paper)"), std::string::npos) << r.output;  // no paper-protocol scenario
  const nlohmann::json j = ReadReport(out);
  const auto& plain = j["scenarios"][0];
  EXPECT_EQ(plain["protocol"], "loop");
  EXPECT_NEAR(plain["no_correction"]["rot_axis_mean_deg"].get<double>(), 0.8 / 3, 1e-9);
  EXPECT_NEAR(plain["no_correction"]["trans_axis_mean_m"].get<double>(), 0.03, 1e-12);
  EXPECT_NEAR(plain["single_pass"]["rot_axis_mean_deg"].get<double>(), 0.8 / 3, 1e-9);
  EXPECT_NEAR(plain["single_pass"]["rot_over_no_correction"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(plain["single_pass"]["trans_over_no_correction"].get<double>(), 1.0, 1e-12);
  EXPECT_GT(plain["single_pass"]["overlay_rms_px"].get<double>(), 1.0);  // 0.8 deg at f ~ 720 px: ~10 px
  const auto& refined = j["scenarios"][1];
  EXPECT_EQ(refined["frames"].get<int>(), 1);
  EXPECT_DOUBLE_EQ(refined["no_correction"]["rot_axis_mean_deg"].get<double>(), 0.0);
  EXPECT_TRUE(refined["single_pass"]["rot_over_no_correction"].is_null());  // nothing to improve on
  int statuses = 0;
  for (const auto& [k, n] : refined["refine"]["statuses"].items()) statuses += n.get<int>();
  EXPECT_EQ(statuses, 1);
  EXPECT_TRUE(refined["per_frame"][0].contains("refine"));
}

// validation/shard.h: three shards of the two-scenario suite (the third runs
// nothing), merged, give the unsharded report.json apart from timings, the
// same plot data and images on the page, and the same gate verdict; the
// shards' folders given in any order.
// Refinement in the loop (suite.h RefineLoop), oracle net (exact plus
// 0.15 deg/axis noise), windows of 4 frames refined every 4th frame:
//  - static: once the refinement of frames 0-3 is used, the net's
//    predictions of frames 4-6 are not measurements ("between
//    refinements"), so the belief stays exactly where frame 3 left it;
//  - a 1.5 deg shock at frame 4: frames 4-6 are skipped too, and the
//    refinement of frames 4-7 (started from the net's theta, which sees the
//    jump) confirms it, so the tracker resets at frame 7 itself: the belief
//    is within 0.3 deg of the truth there. Without the confirmation frame 7
//    is the first outlier of the three a reset waits for, and the belief
//    would still be 1.5 deg off.
TEST_F(Validate, RefineLoopMeasuresWithTheRefinementAndConfirmsAJump) {
  const Result r = RunOracleSuite("refine", R"(name: refine-loop
seed: 3
defaults:
  camera_scale: 0.5
  refine: {enabled: true, window: 4, every: 4}
  scoring: {warmup_frames: 2, shock_settle_frames: 4, settle_hold_frames: 2, starved_window: 4}
scenarios:
  - name: static
    scene: city
    frames: 8
    drift: none
  - name: shock
    scene: city
    frames: 8
    drift: {components: [{profile: shock, frame: 4, rot_deg: 1.5, trans_m: 0.0, f_px: 0.0}]}
)");
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json report = ReadReport(dir_ / "refine-out");
  const nlohmann::json& still = report["scenarios"][0];
  ASSERT_EQ(still["refine"]["used"], 2) << still["refine"];
  const nlohmann::json& frames = still["per_frame"];
  for (int i = 4; i <= 6; ++i) {
    EXPECT_EQ(frames[i]["rejected_by"], "between refinements") << i;
    EXPECT_EQ(frames[i]["believed"], frames[3]["believed"]) << i;
  }
  const nlohmann::json& shock = report["scenarios"][1]["per_frame"];
  for (int i = 4; i <= 6; ++i) {
    EXPECT_EQ(shock[i]["rejected_by"], "between refinements") << i;
    EXPECT_GT(shock[i]["errors"]["believed"]["rot_deg"].get<double>(), 1.4) << i;
  }
  EXPECT_LT(shock[7]["errors"]["believed"]["rot_deg"].get<double>(), 0.3);
}

// Short and overlapping windows (suite.h RefineLoop): the loop keeps the
// frames that place a window's points beyond the window itself, so a window
// of 1 refined every frame solves on every frame from the first, and a window
// of 3 every frame from the third; every solve on a static scene from the
// oracle's start is used, so no frame waits "between refinements".
TEST_F(Validate, RefineLoopSolvesShortAndOverlappingWindows) {
  const Result r = RunOracleSuite("cadence", R"(name: refine-cadence
seed: 3
defaults:
  camera_scale: 0.5
  frames: 6
  scoring: {warmup_frames: 2, shock_settle_frames: 4, settle_hold_frames: 2, starved_window: 4}
scenarios:
  - name: single
    scene: city
    drift: none
    refine: {enabled: true, window: 1, every: 1}
  - name: overlap
    scene: city
    drift: none
    refine: {enabled: true, window: 3, every: 1}
)");
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json report = ReadReport(dir_ / "cadence-out");
  const nlohmann::json& single = report["scenarios"][0];
  const nlohmann::json& overlap = report["scenarios"][1];
  EXPECT_EQ(single["refine"]["solves"], 6) << single["refine"];
  EXPECT_EQ(overlap["refine"]["solves"], 4) << overlap["refine"];
  EXPECT_EQ(single["refine"]["used"], single["refine"]["solves"]);
  EXPECT_EQ(overlap["refine"]["used"], overlap["refine"]["solves"]);
  for (const nlohmann::json* s : {&single, &overlap})
    for (const auto& f : (*s)["per_frame"]) EXPECT_NE(f["rejected_by"], "between refinements") << f["frame"];
}

TEST_F(Validate, ShardsMergeToTheUnshardedReport) {
  const fs::path whole = dir_ / "whole", merged = dir_ / "merged";
  const std::string args = "validate --suite " + suite_ + " --predictor none ";
  const Result rw = RunCalica(args + "--out " + whole.string());
  ASSERT_EQ(rw.code, 1) << rw.output;  // the no-correction predictor fails the shock scenario
  std::string dirs;
  for (int k = 2; k >= 0; --k) {
    const fs::path part = dir_ / ("part" + std::to_string(k));
    const Result r = RunCalica(args + "--shard " + std::to_string(k) + "/3 --out " + part.string());
    ASSERT_EQ(r.code, k == 0 ? 1 : 0) << r.output;  // shard 0 holds "shock", 1 "static", 2 nothing
    const nlohmann::json j = ReadReport(part);
    EXPECT_EQ(j["scenarios"].size(), k == 2 ? 0u : 1u);
    EXPECT_EQ(j["shard"]["count"], 3);
    EXPECT_TRUE(fs::exists(part / "shard.json"));
    dirs += " " + part.string();
  }
  const Result rm = RunCalica("validate --merge" + dirs + " --out " + merged.string());
  ASSERT_EQ(rm.code, 1) << rm.output;
  EXPECT_NE(rm.output.find("shock: tracking.final_rot_err_deg = 1.5 > 0.5 (threshold)"), std::string::npos) << rm.output;
  const nlohmann::json jw = ReadReport(whole), jm = ReadReport(merged);
  EXPECT_EQ(WithoutTimings(jw).dump(), WithoutTimings(jm).dump());
  EXPECT_EQ(jm["timing"]["frames"], jw["timing"]["frames"]);
  EXPECT_EQ(jm["timing"]["shards"], 3);
  const std::string hw = Slurp(whole / "report.html"), hm = Slurp(merged / "report.html");
  EXPECT_FALSE(ScriptElement(hw, "plot-data").empty());
  EXPECT_EQ(ScriptElement(hw, "plot-data"), ScriptElement(hm, "plot-data"));
  EXPECT_FALSE(PageImages(hw).empty());
  EXPECT_EQ(PageImages(hw), PageImages(hm));

  // Shards that do not make one run: exit 2, one line naming the folder.
  const fs::path part0 = dir_ / "part0", part1 = dir_ / "part1", out = dir_ / "bad-merge";
  for (const std::string& bad : {" " + part0.string() + " " + part1.string(),  // shard 2 missing
                                 " " + part0.string() + " " + part0.string() + " " + part1.string(),
                                 " " + whole.string(),  // not a shard
                                 " " + (dir_ / "nothing").string()}) {
    const Result r = RunCalica("validate --merge" + bad + " --out " + out.string());
    EXPECT_EQ(r.code, 2) << bad << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_FALSE(fs::exists(out / "report.json")) << bad;
  }
  const Result r = RunCalica(args + "--shard 3/3 --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
}

TEST_F(Validate, BadInputIsExitTwoWithOneLine) {
  const fs::path out = dir_ / "bad";
  for (const std::string& args : {std::string("validate --suite ") + (dir_ / "missing.yaml").string(),
                                  "validate --suite " + suite_ + " --predictor magic",
                                  "validate --suite " + suite_ + " --predictor none --scenario nosuch",
                                  "validate --suite " + suite_ + " --baseline " + (dir_ / "nope.json").string()}) {
    const Result r = RunCalica(args + " --out " + out.string());
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_FALSE(fs::exists(out / "report.json")) << args;
  }
  std::ofstream(dir_ / "bad.yaml") << "scenarios:\n  - name: a\n    scene: city\n    framez: 3\n";
  const Result r = RunCalica("validate --suite " + (dir_ / "bad.yaml").string() + " --predictor none --out " + out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("bad.yaml:4: key 'scenarios[0].framez': unknown key"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace calica
