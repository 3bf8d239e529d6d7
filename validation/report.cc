#include "validation/report.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"

namespace calica {

namespace {

using Json = nlohmann::ordered_json;

// Short, stable number text for failure lines (4 significant digits).
std::string Num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", x);
  return b;
}

}  // namespace

GateResult ApplyGate(nlohmann::ordered_json* report, const Suite& suite, const nlohmann::json* baseline,
                     const std::string& baseline_path) {
  std::map<std::string, const Scenario*> by_name;
  for (const Scenario& s : suite.scenarios) by_name[s.name] = &s;
  std::map<std::string, Json> old_by_name;
  if (baseline)
    for (const auto& s : (*baseline)["scenarios"])
      if (s.is_object() && s.contains("name") && s["name"].is_string()) old_by_name[s["name"].get<std::string>()] = Json(s);

  GateResult gate;
  for (Json& scenario : (*report)["scenarios"]) {
    const std::string name = scenario.value("name", std::string("?"));
    std::vector<std::string> failures;
    if (scenario.contains("errors"))
      for (const auto& e : scenario["errors"]) failures.push_back(name + ": " + e.get<std::string>());
    if (auto it = by_name.find(name); it != by_name.end()) {
      for (const auto& [metric, limit] : it->second->thresholds) {
        const std::optional<double> v = MetricValue(scenario, metric);
        if (!v)
          failures.push_back(name + ": " + metric + " not measured (threshold " + Num(limit) + ")");
        else if (*v > limit)
          failures.push_back(name + ": " + metric + " = " + Num(*v) + " > " + Num(limit) + " (threshold)");
      }
    }
    if (auto it = old_by_name.find(name); it != old_by_name.end()) {
      for (const ReportMetric* m : GateMetrics()) {
        const std::optional<double> old = MetricValue(it->second, m->key);
        if (!old) continue;  // not measured then: nothing to regress from
        const std::optional<double> v = MetricValue(scenario, m->key);
        const double allowed = suite.tolerances.Allowed(m->key, *old);
        if (!v)
          failures.push_back(name + ": " + m->key + " not measured (baseline " + Num(*old) + ")");
        else if (*v > *old + allowed)
          failures.push_back(name + ": " + m->key + " = " + Num(*v) + " > " + Num(*old + allowed) + " (baseline " +
                             Num(*old) + " + tolerance " + Num(allowed) + ")");
      }
    }
    scenario["pass"] = failures.empty();
    scenario["failures"] = failures;
    for (std::string& f : failures) gate.failures.push_back(std::move(f));
  }
  gate.pass = gate.failures.empty();
  Json g;
  g["pass"] = gate.pass;
  g["failures"] = gate.failures;
  g["baseline"] = baseline ? Json(baseline_path) : Json(nullptr);
  (*report)["gate"] = g;
  return gate;
}

nlohmann::json ReadReportJson(const std::string& path) {
  const std::string bytes = ReadFileBytes(path);
  const nlohmann::json j = ParseJsonStrict(bytes, path);
  if (!j.is_object() || !j.contains("scenarios") || !j["scenarios"].is_array())
    throw InputError(path, "", "not a calica report (no \"scenarios\" list)");
  return j;
}

std::string WriteReportJson(const std::string& dir, const nlohmann::ordered_json& report) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir, "", "cannot create the report folder: " + ec.message());
  const std::string path = (std::filesystem::path(dir) / "report.json").string();
  WriteFileAtomically(path, report.dump(1) + "\n");
  return path;
}

std::string PaperTable(const nlohmann::ordered_json& report) {
  std::ostringstream out;
  char line[256];
  const char* header = "%-34s %7s | %9s %6s %6s %6s | %9s %6s %6s %6s | %6s %6s\n";
  bool any = false;
  for (const Json& s : report["scenarios"]) {
    if (s.value("kind", std::string()) != "kitti" || s.value("protocol", std::string("paper")) != "paper" ||
        !s.contains("paper_table") || !s["paper_table"].is_object())
      continue;
    if (!any) {
      out << "KITTI, paper protocol (deviation injected within the label ranges, one pass per sample)\n";
      std::snprintf(line, sizeof line, header, "", "samples", "rot [deg]", "roll", "pitch", "yaw", "trans [m]", "x", "y",
                    "z", "f [px]", "xi");
      out << line;
      any = true;
    }
    const Json& t = s["paper_table"];
    auto v = [&](const char* k) { return t.contains(k) && t[k].is_number() ? t[k].get<double>() : 0.0; };
    std::snprintf(line, sizeof line, "%-34s %7d | %9.3f %6.3f %6.3f %6.3f | %9.3f %6.3f %6.3f %6.3f | %6.2f %6.3f\n",
                  s.value("name", std::string("kitti")).c_str(), t.value("samples", 0), v("rot_axis_mean_deg"),
                  v("roll_deg"), v("pitch_deg"), v("yaw_deg"), v("trans_axis_mean_m"), v("x_m"), v("y_m"), v("z_m"),
                  v("f_err_px"), v("xi_err"));
    out << line;
  }
  if (any) {
    // DESIGN.md "The paper in one paragraph": KITTI single pass.
  std::snprintf(line, sizeof line, "%-34s %7s | %9.3f %6s %6s %6s | %9.3f %6s %6s %6s | %6s %6s\n",
                "CaLiCaNet (paper)", "-", 0.154, "-", "-", "-", 0.059, "-", "-", "-", "-", "-");
  out << line;
  std::snprintf(line, sizeof line, "%-34s %7s | %9.3f %6s %6s %6s | %9.3f %6s %6s %6s | %6s %6s\n",
                "LCCNet trained in isolation (paper)", "-", 0.204, "-", "-", "-", 0.082, "-", "-", "-", "-", "-");
    out << line;
  }
  // The loop protocol: the believed theta (no correction), the net, and the
  // final theta (refined where the scenario refines), per scenario.
  bool loop_header = false;
  for (const Json& s : report["scenarios"]) {
    if (s.value("kind", std::string()) != "kitti" || s.value("protocol", std::string()) != "loop") continue;
    if (!loop_header) {
      out << (any ? "\n" : "") << "KITTI, loop protocol (believed theta deviated, image as recorded)\n";
      std::snprintf(line, sizeof line, "%-34s %7s %-14s | %9s %9s %7s %6s | %9s %9s\n", "", "samples", "stage",
                    "rot [deg]", "trans [m]", "f [px]", "xi", "field px", "overlay px");
      out << line;
      loop_header = true;
    }
    const bool refined = s.contains("refine");
    for (const auto& [key, label] : std::vector<std::pair<std::string, std::string>>{
             {"no_correction", "none"}, {"net", "net"}, {"single_pass", refined ? "refined" : "net"}}) {
      if (!s.contains(key) || !s[key].is_object()) continue;
      const Json& t = s[key];
      auto v = [&](const char* k) { return t.contains(k) && t[k].is_number() ? t[k].get<double>() : 0.0; };
      std::snprintf(line, sizeof line, "%-34s %7d %-14s | %9.3f %9.3f %7.2f %6.3f | %9.2f %9.2f\n",
                    s.value("name", std::string("kitti")).c_str(), s.value("frames", 0), label.c_str(),
                    v("rot_axis_mean_deg"), v("trans_axis_mean_m"), v("f_err_px"), v("xi_err"), v("field_rms_px"),
                    v("overlay_rms_px"));
      out << line;
    }
    if (refined && s["refine"].contains("statuses")) {
      std::string st;
      for (const auto& [k, n] : s["refine"]["statuses"].items()) st += (st.empty() ? "" : ", ") + k + " " + n.dump();
      out << "  refine statuses: " << st << "\n";
    }
  }
  any |= loop_header;
  return any ? out.str() : "";
}


}  // namespace calica
