// A realistic validation run for the report.html tests, generated rather
// than written by hand: four scenarios (city with thermal drift and a 1.5 deg
// shock, residential random walk, highway with skipped and gated frames,
// tunnel-wall with a dragged single pass and a failed gate). Truth follows
// DESIGN.md's correction convention (ApplyCorrection on the nominal theta0);
// the single pass is truth plus noise of about the paper's size, with sigmas
// that say so; calica's own Tracker, ScoreSequence, PerFrameJson and
// ApplyGate do the rest, so the report is one the validator could have
// written and the page gets the records it would get.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/point_cloud_io.h"
#include "validation/report_html.h"

namespace calica::report_fixture {

// Where the city scenario's truth and its overlay frame come from.
struct FixtureSource {
  Calibration nominal;             // theta0
  std::vector<Calibration> truth;  // true theta per frame
  cv::Mat image;                   // the last frame, rendered with truth.back()
  LidarCloud cloud;                // the last frame's sweep, Lidar frame
};

// Synthetic: a drift of `frames` frames and a small analytic scene (ground
// plane and boxes) whose image is painted with the last truth.
FixtureSource SyntheticSource(int frames);

// A `calica sim` sequence folder: its nominal theta, calibration_truth.csv
// and last frame (for the README screenshot; the tests use SyntheticSource).
FixtureSource SequenceSource(const std::string& sequence_dir);

// report.json (gate applied) and the scenarios' records and errors, as
// RunSuite and ApplyGate return them.
struct FixtureRun {
  nlohmann::ordered_json report;
  std::vector<ScenarioFrames> frames;
};
FixtureRun MakeFixtureRun(const FixtureSource& city, uint64_t seed);

// Nominal vs tracked overlays of the city scenario's last frame.
std::vector<ReportImage> MakeFixtureImages(const FixtureRun& run, const FixtureSource& city);

}  // namespace calica::report_fixture
