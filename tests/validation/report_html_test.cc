// report.html building blocks and page structure (the rendering in a browser
// is report_chromium_test.cc): base64 against RFC 4648's vectors, script-safe
// JSON against nlohmann's parser, plot data against values recomputed here
// with Eigen, robustness to missing keys, images in their sections.
#include "validation/report_html.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "tests/core/temp_dir.h"
#include "tests/validation/report_fixture.h"
#include "validation/overlay.h"
#include "validation/report_assets.h"

namespace calica {
namespace {

using Json = nlohmann::ordered_json;

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

// The text of the <script type="application/json" id=ID> element.
std::string ScriptJson(const std::string& html, const std::string& id) {
  const std::string open = "<script type=\"application/json\" id=\"" + id + "\">";
  const size_t begin = html.find(open);
  EXPECT_NE(begin, std::string::npos) << id;
  if (begin == std::string::npos) return "";
  const size_t end = html.find("</script>", begin);
  return html.substr(begin + open.size(), end - begin - open.size());
}

const Json& PlotById(const Json& plots, const std::string& id) {
  for (const Json& p : plots)
    if (p["id"] == id) return p;
  ADD_FAILURE() << "no plot " << id;
  static const Json none;
  return none;
}

const Json& SeriesByLabel(const Json& plot, const std::string& label) {
  for (const Json& s : plot["series"])
    if (s["label"] == label) return s;
  ADD_FAILURE() << "no series " << label << " in " << plot["id"];
  static const Json none;
  return none;
}

TEST(ReportHtml, Base64MatchesRfc4648Vectors) {
  // RFC 4648 section 10, plus bytes that use the last two alphabet letters.
  const std::pair<std::string, std::string> vectors[] = {
      {"", ""},          {"f", "Zg=="},         {"fo", "Zm8="},        {"foo", "Zm9v"},
      {"foob", "Zm9vYg=="}, {"fooba", "Zm9vYmE="}, {"foobar", "Zm9vYmFy"}, {"\xFF\xFE\xFD", "//79"},
  };
  for (const auto& [plain, encoded] : vectors)
    EXPECT_EQ(Base64Encode(std::vector<unsigned char>(plain.begin(), plain.end())), encoded) << plain;
}

TEST(ReportHtml, ScriptJsonEscapingKeepsTheValueAndClosesNothing) {
  Json j;
  j["name"] = "</script><!-- a & b > c </SCRIPT";
  j["nested"] = {{"k", "<\\/"}};
  const std::string escaped = EscapeJsonForScript(j.dump());
  EXPECT_EQ(escaped.find('<'), std::string::npos);
  EXPECT_EQ(escaped.find('>'), std::string::npos);
  EXPECT_EQ(Json::parse(escaped), j);  // the same value for any JSON parser
}

TEST(ReportHtml, EscapeHtmlEscapesMarkupAndQuotes) {
  EXPECT_EQ(EscapeHtml("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
}

TEST(ReportHtml, HistogramBinsEveryFiniteValueOnce) {
  // Width 0.25 over [0, 1]: 0 -> bin 0, 0.26 -> 1, 0.5 -> 2, the maximum 1.0 -> last bin.
  const Histogram h = MakeHistogram({0.0, 0.5, 1.0, 1.0, 0.26, std::nan("")}, 4);
  EXPECT_EQ(h.counts, (std::vector<int>{1, 1, 1, 2}));
  ASSERT_EQ(h.centres.size(), 4u);
  EXPECT_DOUBLE_EQ(h.centres[0], 0.125);
  EXPECT_DOUBLE_EQ(h.centres[3], 0.875);
  EXPECT_EQ(MakeHistogram({0.0, 0.0}, 3).counts, (std::vector<int>{2, 0, 0}));  // all zero: [0, 1]
}

TEST(ReportHtml, EmbeddedAssetsAreTheVendoredFiles) {
  const std::string dir = std::string(CALICA_ASSETS_DIR) + "/js/uplot/";
  EXPECT_EQ(embedded::View(embedded::kUplotJs, embedded::kUplotJsSize), ReadFileBytes(dir + "uPlot.iife.min.js"));
  EXPECT_EQ(embedded::View(embedded::kUplotCss, embedded::kUplotCssSize), ReadFileBytes(dir + "uPlot.min.css"));
  EXPECT_EQ(embedded::View(embedded::kUplotLicense, embedded::kUplotLicenseSize), ReadFileBytes(dir + "LICENSE"));
}

// A three-frame scenario built here: nominal identity rotation; the truth
// rolls by 0.3 deg about the camera x axis, the prediction of frame 1 by 0.5
// deg; frame 2 has no prediction; frame 1 is rejected, frame 2 flagged.
struct Tiny {
  Json report;
  std::vector<ScenarioFrames> frames;
};

Tiny TinyRun() {
  Calibration nominal;
  nominal.f = 700;
  nominal.xi = 0.2;
  Calibration rolled = nominal;
  rolled.cam_from_lidar.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * M_PI / 180, Eigen::Vector3d::UnitX()));
  Calibration predicted = rolled;
  predicted.cam_from_lidar.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitX()));
  predicted.f = 703;
  ScenarioFrames s{"tiny", true, nominal, {}, {}};
  for (int i = 0; i < 3; ++i) {
    FrameRecord r;
    r.frame = i;
    r.truth = rolled;
    r.step.belief = nominal;
    r.step.accepted = i != 1;
    r.step.miscalibrated = i == 2;
    r.has_prediction = i != 2;
    r.prediction.believed = nominal;
    r.prediction.predicted = i == 0 ? rolled : predicted;
    r.prediction.sigma_rot_rad = (0.9 + i) * M_PI / 180;
    s.records.push_back(r);
    s.errors.push_back(FrameErrorsOf(r));
  }
  Tiny tiny;
  tiny.report["scenarios"] = {{{"name", "tiny"}, {"nominal", CalibrationToJson(nominal)}}};
  tiny.frames = {s};
  return tiny;
}

TEST(ReportHtml, PlotDataFollowsTheRecords) {
  const Tiny tiny = TinyRun();
  const Json plots = BuildReportPlots(tiny.report, tiny.frames)["scenarios"][0]["plots"];

  const Json& f = PlotById(plots, "f");
  EXPECT_EQ(f["x"], Json({0.0, 1.0, 2.0}));
  EXPECT_EQ(SeriesByLabel(f, "predicted (single pass)")["values"], Json({700.0, 703.0, nullptr}));

  // Roll deviation from the nominal (identity): 0.3 deg truth, 0.5 deg
  // prediction, 0 believed; pitch and yaw 0.
  const Json& roll = PlotById(plots, "roll");
  const Json& roll_true = SeriesByLabel(roll, "true")["values"];
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(roll_true[i].get<double>(), 0.3, 1e-12);
  EXPECT_NEAR(SeriesByLabel(roll, "predicted (single pass)")["values"][1].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(SeriesByLabel(roll, "believed (tracked)")["values"][1].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(SeriesByLabel(PlotById(plots, "yaw"), "true")["values"][2].get<double>(), 0.0, 1e-12);

  // Errors against the truth: believed (identity) is 0.3 deg off, the
  // frame-1 prediction 0.2 deg (geodesic, one axis).
  const Json& rot_err = PlotById(plots, "rot_err");
  EXPECT_NEAR(SeriesByLabel(rot_err, "believed (tracked)")["values"][0].get<double>(), 0.3, 1e-9);
  EXPECT_NEAR(SeriesByLabel(rot_err, "predicted (single pass)")["values"][1].get<double>(), 0.2, 1e-9);
  EXPECT_TRUE(SeriesByLabel(rot_err, "predicted (single pass)")["values"][2].is_null());

  // Histograms: the two frames with a prediction.
  int counted = 0;
  for (const Json& c : PlotById(plots, "hist_rot")["series"][0]["values"]) counted += c.get<int>();
  EXPECT_EQ(counted, 2);

  const Json& tracker = PlotById(plots, "tracker");
  EXPECT_EQ(SeriesByLabel(tracker, "accepted")["values"], Json({1.0, 0.0, 1.0}));
  EXPECT_EQ(SeriesByLabel(tracker, "miscalibration flag")["values"], Json({0.0, 0.0, 1.0}));
  const Json& sigma_rot = SeriesByLabel(PlotById(plots, "confidence"), "sigma_rot_deg")["values"];
  EXPECT_NEAR(sigma_rot[0].get<double>(), 0.9, 1e-12);
  EXPECT_NEAR(sigma_rot[1].get<double>(), 1.9, 1e-12);
  EXPECT_TRUE(sigma_rot[2].is_null());  // no prediction, no sigma
}

// The page plots what report.json's per_frame entries say: the same records
// and errors, not a second reading or computation.
TEST(ReportHtml, PlotsAgreeWithThePerFrameEntries) {
  const auto source = report_fixture::SyntheticSource(40);
  const report_fixture::FixtureRun run = report_fixture::MakeFixtureRun(source, 3);
  const Json plots = BuildReportPlots(run.report, run.frames);
  for (size_t k = 0; k < run.frames.size(); ++k) {
    const Json& per_frame = run.report["scenarios"][k]["per_frame"];
    const Json& p = plots["scenarios"][k]["plots"];
    const Json& rot_err_b = SeriesByLabel(PlotById(p, "rot_err"), "believed (tracked)")["values"];
    const Json& rot_err_p = SeriesByLabel(PlotById(p, "rot_err"), "predicted (single pass)")["values"];
    const Json& yaw_true = SeriesByLabel(PlotById(p, "yaw"), "true")["values"];
    const Json& t_x_believed = SeriesByLabel(PlotById(p, "t_x"), "believed (tracked)")["values"];
    ASSERT_EQ(rot_err_b.size(), per_frame.size());
    for (size_t i = 0; i < per_frame.size(); ++i) {
      const Json& j = per_frame[i];
      EXPECT_EQ(rot_err_b[i], j["errors"]["believed"]["rot_deg"]) << k << " " << i;
      EXPECT_EQ(rot_err_p[i].is_null() ? Json(nullptr) : rot_err_p[i],
                j["errors"]["predicted"].is_null() ? Json(nullptr) : j["errors"]["predicted"]["rot_deg"]);
      EXPECT_EQ(yaw_true[i], j["deviation"]["true"]["rot_deg"][2]);
      EXPECT_EQ(t_x_believed[i], j["deviation"]["believed"]["trans_m"][0]);
    }
  }
}

TEST(ReportHtml, FixturePlotsCoverEveryGroup) {
  const auto source = report_fixture::SyntheticSource(40);
  const report_fixture::FixtureRun run = report_fixture::MakeFixtureRun(source, 3);
  const Json plots = BuildReportPlots(run.report, run.frames);
  ASSERT_EQ(plots["scenarios"].size(), run.report["scenarios"].size());
  std::vector<std::string> ids;
  for (const Json& p : plots["scenarios"][0]["plots"]) ids.push_back(p["id"]);
  const std::vector<std::string> expected = {"f", "xi", "roll", "pitch", "yaw", "t_x", "t_y", "t_z", "rot_err",
                                             "trans_err", "hist_rot", "hist_trans", "hist_f", "hist_xi",
                                             "tracker", "confidence"};
  EXPECT_EQ(ids, expected);
  // Every series of a frame plot has one value per frame.
  for (const Json& p : plots["scenarios"][0]["plots"])
    for (const Json& s : p["series"]) EXPECT_EQ(s["values"].size(), p["x"].size()) << p["id"];
  // The fixture's highway skips every third frame: gaps in the predicted series.
  const Json& f_predicted = SeriesByLabel(PlotById(plots["scenarios"][2]["plots"], "f"), "predicted (single pass)");
  EXPECT_TRUE(f_predicted["values"][0].is_null());
  EXPECT_FALSE(f_predicted["values"][1].is_null());
}

TEST(ReportHtml, PageIsSelfContainedAndEmbedsTheReport) {
  const auto source = report_fixture::SyntheticSource(30);
  report_fixture::FixtureRun run = report_fixture::MakeFixtureRun(source, 5);
  Json& report = run.report;
  report["scenarios"][0]["failures"].push_back("odd name </script><b>x</b>");
  const auto images = report_fixture::MakeFixtureImages(run, source);
  const std::string html = RenderReportHtml(report, run.frames, images);

  // Five script elements (error catcher, two JSON blocks, uPlot, the page
  // script), nothing loaded from elsewhere.
  EXPECT_EQ(Count(html, "<script"), 5);
  EXPECT_EQ(Count(html, "</script>"), 5);
  EXPECT_EQ(html.find("<script src"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("url(http"), std::string::npos);
  EXPECT_NE(html.find("odd name &lt;/script&gt;&lt;b&gt;x&lt;/b&gt;"), std::string::npos);

  EXPECT_EQ(Json::parse(ScriptJson(html, "report-data")), report);
  const Json plot_data = Json::parse(ScriptJson(html, "plot-data"));
  EXPECT_EQ(plot_data, BuildReportPlots(report, run.frames));
  size_t plots = 0;
  for (const Json& s : plot_data["scenarios"]) plots += s["plots"].size();
  EXPECT_EQ(static_cast<size_t>(Count(html, "<div class=\"plot\" ")), plots);

  // The gate failed (tunnel-wall, by calica's ApplyGate) and says so; each
  // image is in city's section.
  EXPECT_FALSE(report["gate"]["pass"].get<bool>());
  for (size_t k = 0; k < 3; ++k) EXPECT_TRUE(report["scenarios"][k]["pass"].get<bool>()) << k;
  EXPECT_FALSE(report["scenarios"][3]["pass"].get<bool>());
  EXPECT_NE(html.find("<h1>calica validation report <span class=\"badge fail\">FAIL</span>"), std::string::npos);
  const size_t city = html.find("<section class=\"scenario\" id=\"scenario-0\">");
  const size_t next = html.find("<section class=\"scenario\" id=\"scenario-1\">");
  for (const ReportImage& image : images) {
    const size_t at = html.find("data:image/jpeg;base64," + Base64Encode(image.jpeg));
    EXPECT_GT(at, city);
    EXPECT_LT(at, next);
  }
}

TEST(ReportHtml, MissingKeysLeaveGapsNotErrors) {
  // Nothing at all, and a report whose scenarios lack keys and records.
  const std::string empty = RenderReportHtml(Json::object(), {}, {});
  EXPECT_NE(empty.find("no verdict"), std::string::npos);
  EXPECT_EQ(Count(empty, "<div class=\"plot\" "), 0);

  Json report;
  report["scenarios"] = Json::array();
  report["scenarios"].push_back({{"name", "bare"}, {"seed", 1234567890123}});
  report["scenarios"].push_back({{"per_frame", {7, "not a frame"}}, {"single_pass", "not a block"}});
  const Tiny tiny = TinyRun();  // records of a scenario the report does not have: not drawn
  const std::string html = RenderReportHtml(report, tiny.frames,
                                            {{"elsewhere", "loose image", EncodeJpeg(cv::Mat(4, 4, CV_8UC3, cv::Scalar(1, 2, 3)))}});
  EXPECT_NE(html.find("No per-frame data to plot."), std::string::npos);
  EXPECT_NE(html.find("<td>1234567890123</td>"), std::string::npos);  // integers keep every digit
  EXPECT_NE(html.find("scenario 1"), std::string::npos);  // unnamed: named by index
  EXPECT_NE(html.find("<h2>Other images</h2>"), std::string::npos);
  const Json plots = BuildReportPlots(report, tiny.frames);
  ASSERT_EQ(plots["scenarios"].size(), 2u);
  EXPECT_TRUE(plots["scenarios"][0]["plots"].empty());
  EXPECT_TRUE(plots["scenarios"][1]["plots"].empty());
}

TEST(ReportHtml, WriteReportHtmlWritesTheRenderedPage) {
  testing_util::TempDir dir("report_html");
  const Tiny tiny = TinyRun();
  const std::string path = dir / "report.html";
  WriteReportHtml(path, tiny.report, tiny.frames, {});
  EXPECT_EQ(ReadFileBytes(path), RenderReportHtml(tiny.report, tiny.frames, {}));
}

TEST(ReportHtmlDeathTest, NonJpegImageIsABug) {
  const Tiny tiny = TinyRun();
  EXPECT_DEATH(RenderReportHtml(tiny.report, tiny.frames, {{"tiny", "png", {0x89, 'P', 'N', 'G'}}}), "check failed");
}

TEST(ReportHtmlDeathTest, ErrorsThatDoNotMatchTheRecordsAreABug) {
  Tiny tiny = TinyRun();
  tiny.frames[0].errors.pop_back();
  EXPECT_DEATH(BuildReportPlots(tiny.report, tiny.frames), "check failed");
}

}  // namespace
}  // namespace calica
