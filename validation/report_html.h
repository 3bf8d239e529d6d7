// report.html: one self-contained page rendering a report.json (DESIGN.md
// "report.json") for people: the gate verdict and its failures, a table of
// the scenarios, and per scenario its metrics, overlay images and plots.
//
// Self-contained: the plotting library (uPlot, assets/js/uplot/, embedded
// into the binary at build time), the page's script and style are inlined;
// images are base64 data URIs; the report itself is embedded verbatim as
// JSON in <script type="application/json" id="report-data">, and the plot
// data derived from it (below) in <script ... id="plot-data">. The page needs
// no network and no other file.
//
// Plots per scenario (each only when its data exist; x = frame number):
//   parameters:    f [px], xi, roll / pitch / yaw deviation [deg] of
//                  cam_from_lidar relative to a reference (delta * ref on the
//                  camera side, as DESIGN.md's correction; ref = the
//                  scenario's optional "nominal" theta, else the first
//                  believed, true or predicted theta), t_x / t_y / t_z of
//                  cam_from_lidar [m]; series true, believed (tracked),
//                  predicted (single pass, drawn as points);
//   errors:        rotation geodesic error [deg] and translation error norm
//                  [m] against the truth (core's ComputeErrors), believed and
//                  predicted;
//   distributions: histograms of the single-pass (predicted vs true)
//                  rotation, translation, f and xi errors;
//   tracker:       accepted (0/1) and, when present, the miscalibration flag
//                  (0/1); confidence when present.
// Keys read from scenarios[].per_frame[]: "frame" (number; else the index),
// "true", "believed", "predicted" (theta JSON, each may be missing or null;
// any of f, xi, cam_from_lidar.q / .t may be missing), "accepted" (bool),
// "miscalibrated" or "flag" (bool, optional: the tracker's miscalibration
// flag, TrackerStep::miscalibrated), "confidence"
// (a number, or an object whose numeric members become series). Every other
// key of the report is optional too: a missing one leaves a gap, never an
// error. Scenario images are matched to scenarios by name.
//
// The page sets <div id="report-status" data-state="ready" data-plots="N">
// and appends " [ready]" to the title once every plot is built; script
// errors are caught (window.onerror and per plot) into <pre id="report-errors">
// and set data-state="error". Plot placeholders are <div class="plot"
// data-scenario="i" data-plot="j">; uPlot adds a <div class="uplot"> to each.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace calica {

struct ReportImage {
  std::string scenario;              // scenarios[].name it belongs to; unknown names go to "Other images"
  std::string caption;               // e.g. "frame 99, nominal theta0"
  std::vector<unsigned char> jpeg;   // JPEG file bytes (EncodeJpeg in validation/overlay.h)
};

// The whole page. `report` need not be complete (see above); a JPEG that does
// not start with the JPEG signature is a bug (CALICA_CHECK).
std::string RenderReportHtml(const nlohmann::ordered_json& report, const std::vector<ReportImage>& images);

// RenderReportHtml written atomically to `path`; InputError if unwritable.
void WriteReportHtml(const std::string& path, const nlohmann::ordered_json& report,
                     const std::vector<ReportImage>& images);

// ---------------------------------------------------------------------------
// Building blocks (public for tests).

// The plot data the page draws, derived from `report`:
//   {"scenarios": [{"name": s, "plots": [{"id", "group", "title", "x_label",
//     "y_label", "x": [..], "series": [{"label", "style", "color", "values": [..]}]}]}]}
// and an optional "y_range": [lo, hi]; style is "line", "points", "step" or
// "bars"; a missing value is null.
// Scenarios keep the report's order; a plot with no finite value is left out.
nlohmann::ordered_json BuildReportPlots(const nlohmann::ordered_json& report);

// Equal-width histogram of the finite `values` over [0, max] (max = the
// largest value, or 1 when all are 0): bin centres and counts.
struct Histogram {
  std::vector<double> centres;
  std::vector<int> counts;
};
Histogram MakeHistogram(const std::vector<double>& values, int bins);

// JSON text made safe inside a <script> element: '<', '>' and '&' become
// \u003c, \u003e, \u0026. JSON has those characters only inside strings, where
// the escapes mean the same, so JSON.parse returns the same value, and no
// "</script" or "<!--" can appear in the element.
std::string EscapeJsonForScript(std::string_view json_text);

// Text for HTML element content or a quoted attribute (& < > " ').
std::string EscapeHtml(std::string_view text);

// RFC 4648 base64 (standard alphabet, '=' padding).
std::string Base64Encode(const std::vector<unsigned char>& bytes);

}  // namespace calica
