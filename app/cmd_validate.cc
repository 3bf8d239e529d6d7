// calica validate [--suite FILE.yaml] [--model MODEL] [--baseline REPORT.json] [--out DIR]
// Runs a validation suite (simulation in the loop), writes DIR/report.json and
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
#include "validation/runner.h"
#include "validation/suite.h"
#endif

namespace calica::app {

#ifdef CALICA_HAVE_NET
namespace {

struct ValidateArgs {
  std::string suite, model, baseline, out = "calica-report", predictor = "net", kitti_root;
  std::vector<std::string> scenarios;
  int threads = 2;
  bool no_images = false;
};

int RunValidate(const ValidateArgs& a) {
  const std::string assets = SceneAssetsDir();
  const std::string suite_path = a.suite.empty() ? assets + "/suites/default.yaml" : a.suite;
  RunnerOptions o;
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

  for (const auto& s : run.report["scenarios"])
    std::printf("%-24s %s\n", s["name"].get<std::string>().c_str(), s["pass"].get<bool>() ? "pass" : "FAIL");
  const std::string table = PaperTable(run.report);
  if (!table.empty()) std::printf("\n%s", table.c_str());
  std::printf("\nwrote %s and %s (%.0f s)\n", json_path.c_str(), html_path.c_str(),
              run.report["timing"]["total_s"].get<double>());
  if (gate.pass) {
    std::printf("gate: pass\n");
    return 0;
  }
  std::printf("gate: FAILED (%zu)\n", gate.failures.size());
  for (const std::string& f : gate.failures) std::printf("  %s\n", f.c_str());
  return 1;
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
