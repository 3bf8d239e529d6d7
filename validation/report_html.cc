#include "validation/report_html.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/error.h"
#include "core/theta_tangent.h"
#include "core/units.h"
#include "validation/report_assets.h"

namespace calica {

namespace {

using Json = nlohmann::ordered_json;

constexpr int kHistogramBins = 20;

// Series colours: one per role, the same in every plot.
constexpr const char* kColorTrue = "#222222";
constexpr const char* kColorBelieved = "#1f77b4";
constexpr const char* kColorPredicted = "#ff7f0e";
constexpr const char* kColorFlag = "#d62728";

// ---------------------------------------------------------------------------
// Lenient readers of report.json's tables: a report may lack any optional
// key, so every accessor answers "no value" instead of throwing.

const Json* Find(const Json& j, const char* key) {
  if (!j.is_object()) return nullptr;
  const auto it = j.find(key);
  return it == j.end() || it->is_null() ? nullptr : &*it;
}

std::string StringOr(const Json& j, const char* key, const std::string& fallback) {
  const Json* v = Find(j, key);
  return v != nullptr && v->is_string() ? v->get<std::string>() : fallback;
}

// ---------------------------------------------------------------------------
// Plot specs.

Json Values(const std::vector<std::optional<double>>& values) {
  Json out = Json::array();
  for (const auto& v : values) out.push_back(v ? Json(*v) : Json(nullptr));
  return out;
}

bool AnyValue(const std::vector<std::optional<double>>& values) {
  return std::any_of(values.begin(), values.end(), [](const auto& v) { return v.has_value(); });
}

struct Series {
  std::string label, style, color;
  std::vector<std::optional<double>> values;
};

// A plot over `x`; series without any value are dropped, and a plot left with
// none is not added (returns whether it was).
bool AddPlot(Json* plots, const std::string& id, const std::string& group, const std::string& title,
             const std::string& x_label, const std::string& y_label, const std::vector<double>& x,
             const std::vector<Series>& series) {
  Json spec;
  spec["id"] = id;
  spec["group"] = group;
  spec["title"] = title;
  spec["x_label"] = x_label;
  spec["y_label"] = y_label;
  spec["x"] = x;
  spec["series"] = Json::array();
  for (const Series& s : series) {
    if (!AnyValue(s.values)) continue;
    spec["series"].push_back({{"label", s.label}, {"style", s.style}, {"color", s.color}, {"values", Values(s.values)}});
  }
  if (spec["series"].empty()) return false;
  plots->push_back(std::move(spec));
  return true;
}

// One frame as the plots read it: the record, its errors, and its three
// thetas as tangents at the scenario's reference (per_frame "deviation").
struct FrameValues {
  const FrameRecord* record;
  const FrameErrors* errors;
  ThetaTangent truth, believed, predicted;
};

// The believed theta's series label: what "believed" is in this scenario.
const char* BelievedLabel(const ScenarioFrames& s) { return s.tracked ? "believed (tracked)" : "believed (no correction)"; }

// Three series (true, believed, predicted) of one quantity:
// get(theta, tangent at the reference).
template <typename Getter>
std::vector<Series> ThetaSeries(const ScenarioFrames& s, const std::vector<FrameValues>& frames, Getter get) {
  std::vector<Series> out = {{"true", "line", kColorTrue, {}},
                             {BelievedLabel(s), "line", kColorBelieved, {}},
                             {"predicted (single pass)", "points", kColorPredicted, {}}};
  for (const FrameValues& f : frames) {
    out[0].values.push_back(get(f.record->truth, f.truth));
    out[1].values.push_back(get(f.record->believed(), f.believed));
    out[2].values.push_back(f.record->has_prediction ? std::optional<double>(get(f.record->predicted(), f.predicted))
                                                     : std::nullopt);
  }
  return out;
}

void AddParameterPlots(const ScenarioFrames& s, const std::vector<FrameValues>& frames, const std::vector<double>& x,
                       Json* plots) {
  AddPlot(plots, "f", "parameters", "focal length f", "frame", "f [px]", x,
          ThetaSeries(s, frames, [](const Calibration& theta, const ThetaTangent&) { return theta.f; }));
  if (s.reference.model == CameraModelId::kUsm)
    AddPlot(plots, "xi", "parameters", "USM distortion xi", "frame", "xi", x,
            ThetaSeries(s, frames, [](const Calibration& theta, const ThetaTangent&) { return theta.xi; }));
  const char* rotations[] = {"roll", "pitch", "yaw"};
  const char* translations[] = {"t_x", "t_y", "t_z"};
  const char* axes = "xyz";
  for (int axis = 0; axis < 3; ++axis) {
    const std::string about = std::string(" (camera ") + axes[axis] + ")";
    AddPlot(plots, rotations[axis], "parameters", std::string(rotations[axis]) + " deviation from the reference" + about,
            "frame", std::string(rotations[axis]) + " [deg]", x,
            ThetaSeries(s, frames, [&](const Calibration&, const ThetaTangent& d) { return d.rot[axis] * kDegPerRad; }));
  }
  for (int axis = 0; axis < 3; ++axis)
    AddPlot(plots, translations[axis], "parameters", std::string(translations[axis]) + " deviation from the reference",
            "frame", std::string(translations[axis]) + " [m]", x,
            ThetaSeries(s, frames, [&](const Calibration&, const ThetaTangent& d) { return d.trans[axis]; }));
}

void AddErrorPlots(const ScenarioFrames& s, const std::vector<FrameValues>& frames, const std::vector<double>& x,
                   Json* plots) {
  Series rot_b{BelievedLabel(s), "line", kColorBelieved, {}};
  Series rot_p{"predicted (single pass)", "points", kColorPredicted, {}};
  Series tr_b = rot_b, tr_p = rot_p;
  std::vector<double> sp_rot, sp_trans, sp_f, sp_xi;
  for (const FrameValues& f : frames) {
    const CalibrationErrors& b = f.errors->believed;
    const std::optional<CalibrationErrors>& p = f.errors->predicted;
    rot_b.values.push_back(b.rot_geodesic_deg);
    tr_b.values.push_back(b.trans_norm_m);
    rot_p.values.push_back(p ? std::optional<double>(p->rot_geodesic_deg) : std::nullopt);
    tr_p.values.push_back(p ? std::optional<double>(p->trans_norm_m) : std::nullopt);
    if (!p) continue;
    sp_rot.push_back(p->rot_geodesic_deg);
    sp_trans.push_back(p->trans_norm_m);
    sp_f.push_back(p->f_err_px);
    sp_xi.push_back(p->xi_err);
  }
  AddPlot(plots, "rot_err", "errors", "rotation error (geodesic)", "frame", "error [deg]", x, {rot_b, rot_p});
  AddPlot(plots, "trans_err", "errors", "translation error |t_E|", "frame", "error [m]", x, {tr_b, tr_p});

  const auto histogram = [&](const std::string& id, const std::string& title, const std::string& unit,
                             const std::vector<double>& values) {
    if (values.empty()) return;
    const Histogram h = MakeHistogram(values, kHistogramBins);
    Series bars{"frames", "bars", kColorPredicted, {}};
    for (int c : h.counts) bars.values.push_back(static_cast<double>(c));
    AddPlot(plots, id, "distributions", title + ", single pass (" + std::to_string(values.size()) + " frames)",
            unit, "frames", h.centres, {bars});
  };
  histogram("hist_rot", "rotation error", "geodesic error [deg]", sp_rot);
  histogram("hist_trans", "translation error", "|t_E| [m]", sp_trans);
  histogram("hist_f", "focal length error", "|f_pred - f*| [px]", sp_f);
  if (s.reference.model == CameraModelId::kUsm) histogram("hist_xi", "xi error", "|xi_pred - xi*|", sp_xi);
}

void AddTrackerPlots(const std::vector<FrameValues>& frames, const std::vector<double>& x, Json* plots) {
  Series accepted{"accepted", "step", kColorBelieved, {}}, flag{"miscalibration flag", "step", kColorFlag, {}};
  for (const FrameValues& f : frames) {
    accepted.values.push_back(f.record->accepted() ? 1.0 : 0.0);
    flag.values.push_back(f.record->step.miscalibrated ? 1.0 : 0.0);
  }
  if (AddPlot(plots, "tracker", "tracker", "accepted frames and miscalibration flag", "frame", "0 / 1", x,
              {accepted, flag}))
    plots->back()["y_range"] = {-0.1, 1.1};  // both series are 0/1: keep them apart from the frame

  // The predictor's 1-sigma (per_frame "confidence"), each in its own unit.
  std::vector<Series> sigmas = {{"sigma_f_px", "line", "#2ca02c", {}},
                                {"sigma_xi", "line", "#9467bd", {}},
                                {"sigma_rot_deg", "line", "#8c564b", {}},
                                {"sigma_trans_m", "line", "#e377c2", {}}};
  const auto finite = [](double v) { return std::isfinite(v) ? std::optional<double>(v) : std::nullopt; };
  for (const FrameValues& f : frames) {
    const Prediction& p = f.record->prediction;
    const bool has = f.record->has_prediction;
    sigmas[0].values.push_back(has ? finite(p.sigma_f_px) : std::nullopt);
    sigmas[1].values.push_back(has ? finite(p.sigma_xi) : std::nullopt);
    sigmas[2].values.push_back(has ? finite(p.sigma_rot_rad * kDegPerRad) : std::nullopt);
    sigmas[3].values.push_back(has ? finite(p.sigma_trans_m) : std::nullopt);
  }
  AddPlot(plots, "confidence", "tracker", "predicted 1-sigma (confidence)", "frame", "", x, sigmas);
}

Json ScenarioPlots(const ScenarioFrames& s) {
  CALICA_CHECK(s.errors.size() == s.records.size());
  std::vector<FrameValues> frames;
  for (size_t i = 0; i < s.records.size(); ++i) {
    const FrameRecord& r = s.records[i];
    frames.push_back({&r, &s.errors[i], ThetaTangent::Between(s.reference, r.truth),
                      ThetaTangent::Between(s.reference, r.believed()),
                      r.has_prediction ? ThetaTangent::Between(s.reference, r.predicted()) : ThetaTangent{}});
  }
  // uPlot needs ascending x: the runner records frames in order.
  std::vector<double> x;
  for (const FrameValues& f : frames) x.push_back(f.record->frame);
  CALICA_CHECK(std::is_sorted(x.begin(), x.end()));
  Json plots = Json::array();
  AddParameterPlots(s, frames, x, &plots);
  AddErrorPlots(s, frames, x, &plots);
  if (s.tracked) AddTrackerPlots(frames, x, &plots);
  return plots;
}

// ---------------------------------------------------------------------------
// Static HTML.

// Compact JSON text; invalid UTF-8 in a string (a file name, say) becomes
// U+FFFD instead of an exception.
std::string DumpJson(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

std::string FormatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

// A JSON value as table cell text.
std::string CellText(const Json& v) {
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number_integer()) return DumpJson(v);  // frames, seeds: every digit
  if (v.is_number()) return FormatNumber(v.get<double>());
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "-";
  return DumpJson(v);
}

std::string Verdict(const Json& j) {
  const Json* pass = Find(j, "pass");
  if (pass == nullptr || !pass->is_boolean()) return "<span class=\"badge unknown\">no verdict</span>";
  return pass->get<bool>() ? "<span class=\"badge pass\">PASS</span>" : "<span class=\"badge fail\">FAIL</span>";
}

void WriteFailures(const Json& j, std::ostringstream& out) {
  const Json* failures = Find(j, "failures");
  if (failures == nullptr || !failures->is_array() || failures->empty()) return;
  out << "<ul class=\"failures\">\n";
  for (const Json& f : *failures) out << "<li>" << EscapeHtml(CellText(f)) << "</li>\n";
  out << "</ul>\n";
}

// Every member of an object as a two-column table (metrics blocks).
void WriteMetricsTable(const Json& scenario, const char* key, std::ostringstream& out) {
  const Json* block = Find(scenario, key);
  if (block == nullptr || !block->is_object() || block->empty()) return;
  out << "<table class=\"metrics\"><caption>" << EscapeHtml(key) << "</caption>\n";
  for (auto it = block->begin(); it != block->end(); ++it)
    out << "<tr><th>" << EscapeHtml(it.key()) << "</th><td>" << EscapeHtml(CellText(it.value())) << "</td></tr>\n";
  out << "</table>\n";
}

std::string ScenarioName(const Json& scenario, size_t index) {
  return StringOr(scenario, "name", "scenario " + std::to_string(index));
}

void WriteHeader(const Json& report, std::ostringstream& out) {
  const Json gate = Find(report, "gate") ? *Find(report, "gate") : Json::object();
  out << "<header>\n<h1>calica validation report " << Verdict(gate) << "</h1>\n<p class=\"meta\">";
  out << "calica " << EscapeHtml(StringOr(report, "calica_version", "?"));
  for (const char* key : {"model", "suite"}) {
    const Json* block = Find(report, key);
    if (block == nullptr) continue;
    out << " &middot; " << key << " <code>" << EscapeHtml(StringOr(*block, "path", "?")) << "</code>";
    const std::string sha = StringOr(*block, "sha256", "");
    if (!sha.empty()) out << " (sha256 " << EscapeHtml(sha.substr(0, 12)) << ")";
  }
  if (const Json* timing = Find(report, "timing"); timing && timing->is_object())
    for (auto it = timing->begin(); it != timing->end(); ++it)
      out << " &middot; " << EscapeHtml(it.key()) << " " << EscapeHtml(CellText(it.value()));
  out << "</p>\n";
  WriteFailures(gate, out);
  out << "</header>\n";
}

void WriteScenarioTable(const Json& scenarios, std::ostringstream& out) {
  out << "<section id=\"summary\">\n<h2>Scenarios</h2>\n<table class=\"summary\">\n"
      << "<tr><th>scenario</th><th>scene</th><th>drift</th><th>frames</th><th>seed</th>"
      << "<th>single-pass rotation [deg]</th><th>single-pass translation [m]</th>"
      << "<th>tracked rotation RMSE [deg]</th><th>tracked translation RMSE [m]</th><th>verdict</th><th>failures</th></tr>\n";
  for (size_t i = 0; i < scenarios.size(); ++i) {
    const Json& s = scenarios[i];
    const Json single = Find(s, "single_pass") ? *Find(s, "single_pass") : Json::object();
    const Json tracking = Find(s, "tracking") ? *Find(s, "tracking") : Json::object();
    const auto cell = [&](const Json& j, const char* key) {
      const Json* v = Find(j, key);
      return "<td>" + EscapeHtml(v ? CellText(*v) : "-") + "</td>";
    };
    const Json* failures = Find(s, "failures");
    out << "<tr><td><a href=\"#scenario-" << i << "\">" << EscapeHtml(ScenarioName(s, i)) << "</a></td>" << cell(s, "scene")
        << cell(s, "drift") << cell(s, "frames") << cell(s, "seed") << cell(single, "rot_axis_mean_deg")
        << cell(single, "trans_axis_mean_m") << cell(tracking, "rot_rmse_deg") << cell(tracking, "trans_rmse_m")
        << "<td>" << Verdict(s) << "</td><td>" << (failures && failures->is_array() ? failures->size() : 0)
        << "</td></tr>\n";
  }
  out << "</table>\n</section>\n";
}

void CheckJpeg(const ReportImage& image) {
  // JPEG files start with SOI (FF D8) followed by a marker (FF).
  CALICA_CHECK(image.jpeg.size() >= 3 && image.jpeg[0] == 0xFF && image.jpeg[1] == 0xD8 && image.jpeg[2] == 0xFF);
}

void WriteImages(const std::vector<const ReportImage*>& images, std::ostringstream& out) {
  if (images.empty()) return;
  out << "<div class=\"images\">\n";
  for (const ReportImage* image : images) {
    CheckJpeg(*image);
    out << "<figure><img alt=\"" << EscapeHtml(image->caption) << "\" src=\"data:image/jpeg;base64,"
        << Base64Encode(image->jpeg) << "\"><figcaption>" << EscapeHtml(image->caption) << "</figcaption></figure>\n";
  }
  out << "</div>\n";
}

// Placeholders for the scenario's plots, grouped as BuildReportPlots groups them.
void WritePlotPlaceholders(const Json& plots, size_t scenario, std::ostringstream& out) {
  const std::pair<const char*, const char*> groups[] = {
      {"parameters", "Parameters over frames: true, believed (tracked) and predicted (single pass)"},
      {"errors", "Errors against the truth over frames"},
      {"distributions", "Single-pass error distributions"},
      {"tracker", "Tracker"}};
  for (const auto& [group, title] : groups) {
    bool opened = false;
    for (size_t j = 0; j < plots.size(); ++j) {
      if (plots[j]["group"] != group) continue;
      if (!opened) out << "<h3>" << title << "</h3>\n<div class=\"plots\">\n";
      opened = true;
      out << "<div class=\"plot\" data-scenario=\"" << scenario << "\" data-plot=\"" << j << "\"></div>\n";
    }
    if (opened) out << "</div>\n";
  }
}

// The vendored and page assets must not end their element early (checked
// once per render; a failure means an asset update needs escaping).
std::string_view InlineAsset(std::string_view text, const char* closing_tag) {
  std::string lower(text);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  CALICA_CHECK(lower.find(closing_tag) == std::string::npos && lower.find("<!--") == std::string::npos);
  return text;
}

}  // namespace

// ---------------------------------------------------------------------------

Histogram MakeHistogram(const std::vector<double>& values, int bins) {
  CALICA_CHECK(bins > 0);
  double max = 0;
  for (double v : values)
    if (std::isfinite(v)) max = std::max(max, v);
  if (!(max > 0)) max = 1;
  const double width = max / bins;
  Histogram h;
  h.counts.assign(bins, 0);
  for (int i = 0; i < bins; ++i) h.centres.push_back((i + 0.5) * width);
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    // The maximum itself falls in the last bin; negative values (not errors) in the first.
    const int bin = std::clamp(static_cast<int>(std::floor(v / width)), 0, bins - 1);
    ++h.counts[bin];
  }
  return h;
}

Json BuildReportPlots(const Json& report, const std::vector<ScenarioFrames>& frames) {
  Json out;
  out["scenarios"] = Json::array();
  const Json* scenarios = Find(report, "scenarios");
  if (scenarios == nullptr || !scenarios->is_array()) return out;
  for (size_t i = 0; i < scenarios->size(); ++i) {
    const std::string name = ScenarioName((*scenarios)[i], i);
    Json plots = Json::array();
    for (const ScenarioFrames& s : frames)
      if (s.name == name) plots = ScenarioPlots(s);
    out["scenarios"].push_back({{"name", name}, {"plots", std::move(plots)}});
  }
  return out;
}

std::string RenderReportHtml(const Json& report, const std::vector<ScenarioFrames>& frames,
                             const std::vector<ReportImage>& images) {
  return RenderReportHtmlWithPlots(report, BuildReportPlots(report, frames), images);
}

std::string RenderReportHtmlWithPlots(const Json& report, const Json& plot_data, const std::vector<ReportImage>& images) {
  CALICA_CHECK(plot_data.contains("scenarios") && plot_data["scenarios"].is_array());
  const Json* found = Find(report, "scenarios");
  const Json scenarios = found && found->is_array() ? *found : Json::array();
  CALICA_CHECK(plot_data["scenarios"].size() == scenarios.size());

  std::ostringstream out;
  out << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      << "<title>calica report</title>\n"
      << "<style>\n" << InlineAsset(embedded::View(embedded::kUplotCss, embedded::kUplotCssSize), "</style") << "\n</style>\n"
      << "<style>\n" << InlineAsset(embedded::View(embedded::kReportPageCss, embedded::kReportPageCssSize), "</style")
      << "\n</style>\n</head>\n<body>\n"
      // Errors are caught from here on, before any library code runs.
      << "<pre id=\"report-errors\" hidden></pre>\n"
      << "<script>window.onerror=function(m,s,l,c){var e=document.getElementById('report-errors');"
         "e.hidden=false;e.textContent+=m+' ('+s+':'+l+':'+c+')\\n';"
         "var st=document.getElementById('report-status');if(st)st.dataset.state='error';};</script>\n";
  WriteHeader(report, out);
  WriteScenarioTable(scenarios, out);

  std::vector<bool> image_used(images.size(), false);
  for (size_t i = 0; i < scenarios.size(); ++i) {
    const Json& s = scenarios[i];
    const std::string name = ScenarioName(s, i);
    out << "<section class=\"scenario\" id=\"scenario-" << i << "\">\n<h2>" << EscapeHtml(name) << " " << Verdict(s)
        << "</h2>\n<p class=\"meta\">";
    for (const char* key : {"scene", "drift", "frames", "seed"})
      if (const Json* v = Find(s, key)) out << key << " " << EscapeHtml(CellText(*v)) << " &middot; ";
    out << "</p>\n";
    WriteFailures(s, out);
    out << "<div class=\"tables\">\n";
    WriteMetricsTable(s, "single_pass", out);
    WriteMetricsTable(s, "tracking", out);
    out << "</div>\n";
    std::vector<const ReportImage*> mine;
    for (size_t k = 0; k < images.size(); ++k)
      if (images[k].scenario == name) {
        mine.push_back(&images[k]);
        image_used[k] = true;
      }
    WriteImages(mine, out);
    const Json& plots = plot_data["scenarios"][i]["plots"];
    if (plots.empty()) out << "<p class=\"note\">No per-frame data to plot.</p>\n";
    WritePlotPlaceholders(plots, i, out);
    out << "</section>\n";
  }
  std::vector<const ReportImage*> others;
  for (size_t k = 0; k < images.size(); ++k)
    if (!image_used[k]) others.push_back(&images[k]);
  if (!others.empty()) {
    out << "<section class=\"scenario\"><h2>Other images</h2>\n";
    WriteImages(others, out);
    out << "</section>\n";
  }

  out << "<div id=\"report-status\" data-state=\"loading\" data-plots=\"0\"></div>\n"
      << "<script type=\"application/json\" id=\"report-data\">" << EscapeJsonForScript(DumpJson(report)) << "</script>\n"
      << "<script type=\"application/json\" id=\"plot-data\">" << EscapeJsonForScript(DumpJson(plot_data)) << "</script>\n"
      << "<script>\n" << InlineAsset(embedded::View(embedded::kUplotJs, embedded::kUplotJsSize), "</script")
      << "\n</script>\n"
      << "<script>\n" << InlineAsset(embedded::View(embedded::kReportPageJs, embedded::kReportPageJsSize), "</script")
      << "\n</script>\n"
      << "<footer><details><summary>Plots drawn with uPlot 1.6.32 (MIT licence)</summary><pre>"
      << EscapeHtml(embedded::View(embedded::kUplotLicense, embedded::kUplotLicenseSize)) << "</pre></details></footer>\n"
      << "</body>\n</html>\n";
  return out.str();
}

void WriteReportHtml(const std::string& path, const Json& report, const std::vector<ScenarioFrames>& frames,
                     const std::vector<ReportImage>& images) {
  WriteFileAtomically(path, RenderReportHtml(report, frames, images));
}

void WriteReportHtmlWithPlots(const std::string& path, const Json& report, const Json& plot_data,
                              const std::vector<ReportImage>& images) {
  WriteFileAtomically(path, RenderReportHtmlWithPlots(report, plot_data, images));
}

std::string EscapeJsonForScript(std::string_view json_text) {
  std::string out;
  out.reserve(json_text.size());
  for (char c : json_text) {
    switch (c) {
      case '<': out += "\\u003c"; break;
      case '>': out += "\\u003e"; break;
      case '&': out += "\\u0026"; break;
      default: out += c;
    }
  }
  return out;
}

std::string EscapeHtml(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

// Hand-written: neither OpenCV nor the other dependencies expose a base64
// encoder, and it is a dozen lines (tested against RFC 4648's vectors).
std::string Base64Encode(const std::vector<unsigned char>& bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    uint32_t group = static_cast<uint32_t>(bytes[i]) << 16;
    if (n > 1) group |= static_cast<uint32_t>(bytes[i + 1]) << 8;
    if (n > 2) group |= bytes[i + 2];
    out += kAlphabet[(group >> 18) & 63];
    out += kAlphabet[(group >> 12) & 63];
    out += n > 1 ? kAlphabet[(group >> 6) & 63] : '=';
    out += n > 2 ? kAlphabet[group & 63] : '=';
  }
  return out;
}

}  // namespace calica
