// calica validate [--suite FILE.yaml] [--model MODEL] [--baseline REPORT.json] [--out DIR] [--shard K/N]
// calica validate --merge DIR... [--suite FILE.yaml] [--baseline REPORT.json] [--out DIR]
// Runs a validation suite (simulation in the loop), or part K of N of it, or
// merges the parts (validation/shard.h); writes DIR/report.json and
// DIR/report.html, applies the release gate: exit 0 pass, 1 gate failed, 2 bad input.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "app/command.h"

#ifdef CALICA_HAVE_NET
#include "scenes/description.h"
#include "validation/report.h"
#include "validation/report_html.h"
#include "core/error.h"
#include "core/shard.h"
#include "validation/runner.h"
#include "validation/shard.h"
#include "validation/suite.h"
#endif

namespace calica::app {

#ifdef CALICA_HAVE_NET
namespace {

struct ValidateArgs {
  std::string suite, model, baseline, out = "calica-report", predictor = "net", kitti_root;
  std::vector<std::string> scenarios, merge;
  std::string shard;
  int threads = 2;
  bool no_images = false;
};

// Prints the verdict; the exit code of the gate.
int Finish(const nlohmann::ordered_json& report, const GateResult& gate, const std::string& json_path,
           const std::string& html_path) {
  for (const auto& s : report["scenarios"])
    std::printf("%-24s %s\n", s["name"].get<std::string>().c_str(), s["pass"].get<bool>() ? "pass" : "FAIL");
  const std::string table = PaperTable(report);
  if (!table.empty()) std::printf("\n%s", table.c_str());
  std::printf("\nwrote %s and %s (%.0f s)\n", json_path.c_str(), html_path.c_str(),
              report["timing"]["total_s"].get<double>());
  if (gate.pass) {
    std::printf("gate: pass\n");
    return 0;
  }
  std::printf("gate: FAILED (%zu)\n", gate.failures.size());
  for (const std::string& f : gate.failures) std::printf("  %s\n", f.c_str());
  return 1;
}

// --merge: the shards' parts joined and gated with the suite they ran (the
// recorded path unless --suite is given; its sha256 must match).
int RunMerge(const ValidateArgs& a) {
  MergedRun merged = MergeShards(a.merge);
  const auto& recorded = merged.report["suite"];
  if (!recorded.is_object() || !recorded.value("path", nlohmann::ordered_json()).is_string() ||
      !recorded.value("sha256", nlohmann::ordered_json()).is_string())
    throw InputError(a.merge.front() + "/report.json", "suite", "expected {path, sha256} strings");
  const std::string suite_path = !a.suite.empty() ? a.suite : recorded.value("path", std::string());
  const Suite suite = LoadSuite(suite_path);
  if (Sha256Hex(suite.text) != recorded.value("sha256", std::string()))
    throw InputError(suite_path, "", "is not the suite the shards ran (sha256 differs from their report.json's)");
  std::optional<nlohmann::json> baseline;
  if (!a.baseline.empty()) baseline = ReadReportJson(a.baseline);
  const GateResult gate = ApplyGate(&merged.report, suite, baseline ? &*baseline : nullptr, a.baseline);
  const std::string json_path = WriteReportJson(a.out, merged.report);
  const std::string html_path = (std::filesystem::path(a.out) / "report.html").string();
  WriteReportHtmlWithPlots(html_path, merged.report, merged.plots, merged.images);
  std::printf("merged %zu shards\n", a.merge.size());
  return Finish(merged.report, gate, json_path, html_path);
}

int RunValidate(const ValidateArgs& a) {
  if (!a.merge.empty()) {
    if (!a.shard.empty()) throw ConfigError("--merge: not with --shard (merge the shards' folders after they ran)");
    return RunMerge(a);
  }
  const std::string assets = SceneAssetsDir();
  const std::string suite_path = a.suite.empty() ? assets + "/suites/default.yaml" : a.suite;
  RunnerOptions o;
  if (!a.shard.empty()) ParseShard(a.shard, &o.shard_index, &o.shard_count);
  o.predictor = PredictorKindFromName(a.predictor);
  o.model_path = a.model.empty() ? assets + "/models/calica-s.safetensors" : a.model;
  o.kitti_root = a.kitti_root;
  o.only = a.scenarios;
  o.threads = a.threads;
  o.images = !a.no_images;
  // Inputs first, so a bad file fails before minutes of rendering.
  const Suite suite = LoadSuite(suite_path);
  std::optional<nlohmann::json> baseline;
  if (!a.baseline.empty()) baseline = ReadReportJson(a.baseline);

  SuiteRun run = RunSuite(suite, o);
  const GateResult gate = ApplyGate(&run.report, suite, baseline ? &*baseline : nullptr, a.baseline);
  const std::string json_path = WriteReportJson(a.out, run.report);
  const std::string html_path = (std::filesystem::path(a.out) / "report.html").string();
  WriteReportHtml(html_path, run.report, run.frames, run.images);
  if (o.sharded()) WriteShardParts(a.out, run.report, BuildReportPlots(run.report, run.frames), run.images);
  return Finish(run.report, gate, json_path, html_path);
}

}  // namespace

void RegisterValidate(CLI::App& app, Runner& runner) {
  auto a = std::make_shared<ValidateArgs>();
  CLI::App* sub = app.add_subcommand("validate", "Run a validation suite and the release gate");
  sub->add_option("--suite", a->suite, "Suite (YAML); default: assets/suites/default.yaml");
  sub->add_option("--model", a->model, "CaLiCaNet weights; default: assets/models/calica-s.safetensors");
  sub->add_option("--baseline", a->baseline, "An earlier report.json: fail on regressions beyond the suite's tolerances");
  sub->add_option("--out", a->out, "Report folder (report.json, report.html); default: calica-report");
  sub->add_option("--scenario", a->scenarios, "Run only this scenario (repeatable)");
  sub->add_option("--kitti-root", a->kitti_root, "KITTI root for kitti scenarios without data: (else $KITTI_ROOT)");
  sub->add_option("--threads", a->threads, "Inference threads (default 2)")->check(ThreadCount());
  sub->add_option("--predictor", a->predictor,
                  "Debugging: net (default), none (no correction: a broken model), oracle (truth + noise)");
  sub->add_flag("--no-images", a->no_images, "Leave the overlay images out of report.html");
  sub->add_option("--shard", a->shard,
                  "Run only part K of N (0-based, e.g. 0/4): the selected scenarios i with i mod N = K; "
                  "the folder also gets shard.json and images/ for --merge");
  sub->add_option("--merge", a->merge,
                  "Merge the folders of shard runs 0/N..N-1/N into one report (and gate it) instead of running")
      ->expected(1, -1);
  sub->callback([&runner, a] { runner = [a] { return RunValidate(*a); }; });
}
#else
void RegisterValidate(CLI::App& app, Runner& runner) {
  RegisterUnavailable(app, runner, "validate", "Run a validation suite and the release gate",
                      "calica validate [--suite FILE.yaml] [--model MODEL] [--baseline REPORT.json] [--out DIR]",
                      "built with CALICA_BUILD_NET=OFF");
}
#endif

}  // namespace calica::app
