// report.html in a real browser: headless Chromium (Debian's `chromium`,
// scripts/deps.txt) loads the fixture report, which must finish with
// data-state="ready", no caught script error and one uPlot per placeholder;
// a screenshot (1280x2000) is saved beside the page and must show plot lines.
//
// Outputs: <build>/test-output/report/{report.json, report.html, dom.html,
// report.png, overlay_N.png, chromium.log}. Without Chromium the test fails, unless
// CALICA_ALLOW_NO_CHROMIUM=1 allows a skip. CALICA_CHROMIUM overrides the
// browser; CALICA_REPORT_FIXTURE_SEQ=SEQ takes the city scenario's truth and
// overlay frame from a `calica sim` sequence (how docs/images/report.png is
// made).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "core/atomic_file.h"
#include "tests/validation/report_fixture.h"
#include "validation/report_html.h"

namespace calica {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

std::string EnvOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v ? v : fallback;
}

// The browser to run, or "" when there is none.
std::string FindChromium() {
  const std::string forced = EnvOr("CALICA_CHROMIUM", "");
  if (!forced.empty()) return forced;
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(candidate)) return candidate;
  return "";
}

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Runs headless Chromium on `url` with `args`; stdout to `stdout_path`,
// stderr appended to `log_path`. A 120 s cap keeps a hung browser from
// hanging ctest (a normal run takes a few seconds).
int RunChromium(const std::string& chromium, const std::string& profile, const std::string& args, const std::string& url,
                const std::string& stdout_path, const std::string& log_path) {
  const std::string command = "timeout 120 " + Quote(chromium) +
                              " --headless --no-sandbox --disable-gpu --no-first-run --hide-scrollbars"
                              " --user-data-dir=" + Quote(profile) + " " + args + " " + Quote(url) + " > " +
                              Quote(stdout_path) + " 2>> " + Quote(log_path);
  return std::system(command.c_str());
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

TEST(ReportChromium, RendersEveryPlotWithoutScriptErrors) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) {
    if (EnvOr("CALICA_ALLOW_NO_CHROMIUM", "") == "1") GTEST_SKIP() << "chromium not installed (CALICA_ALLOW_NO_CHROMIUM=1)";
    FAIL() << "chromium not found at /usr/bin/chromium: install the Debian package 'chromium' "
              "(scripts/deps.txt, scripts/setup.sh), point CALICA_CHROMIUM at a browser, or set "
              "CALICA_ALLOW_NO_CHROMIUM=1 to skip this test";
  }
  const fs::path out = fs::path(CALICA_BINARY_DIR) / "test-output" / "report";
  fs::remove_all(out);
  fs::create_directories(out);

  const std::string sequence = EnvOr("CALICA_REPORT_FIXTURE_SEQ", "");
  const report_fixture::FixtureSource source =
      sequence.empty() ? report_fixture::SyntheticSource(60) : report_fixture::SequenceSource(sequence);
  const report_fixture::FixtureRun run = report_fixture::MakeFixtureRun(source, 7);
  const Json& report = run.report;
  const std::string html_path = (out / "report.html").string();
  WriteFileAtomically((out / "report.json").string(), report.dump(2) + "\n");
  const std::vector<ReportImage> images = report_fixture::MakeFixtureImages(run, source);
  WriteReportHtml(html_path, report, run.frames, images);
  for (size_t i = 0; i < images.size(); ++i)  // the overlays at full size, to look at
    cv::imwrite((out / ("overlay_" + std::to_string(i) + ".png")).string(), cv::imdecode(images[i].jpeg, cv::IMREAD_COLOR));

  const std::string html = ReadFileBytes(html_path);
  const int placeholders = Count(html, "<div class=\"plot\" ");
  int planned = 0;
  const Json plot_data = BuildReportPlots(report, run.frames);
  for (const Json& s : plot_data["scenarios"]) planned += static_cast<int>(s["plots"].size());
  ASSERT_EQ(placeholders, planned);
  ASSERT_GT(planned, 40);  // four scenarios of 14-16 plots

  // One browser run both dumps the DOM after the load event (the page script
  // runs synchronously before it) and takes the screenshot: startup is most
  // of a run's cost.
  const std::string url = "file://" + fs::absolute(html_path).string();
  const std::string log = (out / "chromium.log").string();
  const std::string dom_path = (out / "dom.html").string();
  const std::string png = (out / "report.png").string();
  ASSERT_EQ(RunChromium(chromium, (out / "profile").string(),
                        "--dump-dom --screenshot=" + Quote(png) + " --window-size=1280,2000", url, dom_path, log),
            0)
      << "chromium failed; see " << log;
  const std::string dom = ReadFileBytes(dom_path);

  std::smatch m;
  ASSERT_TRUE(std::regex_search(dom, m, std::regex("<div id=\"report-status\" data-state=\"([a-z]+)\" data-plots=\"([0-9]+)\"")))
      << "no status marker in " << dom_path;
  std::smatch errors;
  ASSERT_TRUE(std::regex_search(dom, errors, std::regex("<pre id=\"report-errors\"[^>]*>([^<]*)</pre>")));
  EXPECT_EQ(errors[1].str(), "") << "script errors caught by the page";
  EXPECT_EQ(m[1].str(), "ready");
  EXPECT_EQ(std::stoi(m[2].str()), planned);
  EXPECT_EQ(Count(dom, "<div class=\"uplot"), planned);  // uPlot's root element, one per plot
  EXPECT_NE(dom.find("<title>calica report [ready]</title>"), std::string::npos);

  const cv::Mat shot = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(shot.empty()) << png;
  EXPECT_EQ(shot.cols, 1280);
  EXPECT_EQ(shot.rows, 2000);
  // The believed series' blue (#1f77b4, BGR 180 119 31) drawn on the canvases:
  // antialiasing blends line edges, so count pixels within 40 levels of it.
  cv::Mat blue;
  cv::inRange(shot, cv::Scalar(140, 79, 0), cv::Scalar(220, 159, 71), blue);
  EXPECT_GT(cv::countNonZero(blue), 200) << "no plot lines visible in " << png;
  fs::remove_all(out / "profile");
}

}  // namespace
}  // namespace calica
