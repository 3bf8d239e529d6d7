// calica-edge-scan RESULT.json SEQ: for the frames of a `calica calibrate`
// result on a calica sim sequence, the edge-alignment intrinsics scan
// (edge_alignment.h) over growing windows of frames. The scan is centred on
// the first frame's predicted f and xi; each frame keeps its own predicted
// extrinsics (the net's), or the true ones with --true-extrinsics. Prints the
// found g, xi and f errors against the frames' truth (the last frame's) and
// those of the centre, one line per window length. An experiment behind
// MODEL_CARD.md's "Edge alignment", not a calibration command.
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calica/tracker/edge_alignment.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/error.h"
#include "core/point_cloud_io.h"

using namespace calica;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: calica-edge-scan RESULT.json SEQ [--true-extrinsics]\n");
    return 2;
  }
  const bool true_extrinsics = argc > 3 && std::strcmp(argv[3], "--true-extrinsics") == 0;
  try {
    std::ifstream in(argv[1]);
    if (!in) throw InputError(argv[1], "", "cannot open");
    const nlohmann::json result = nlohmann::json::parse(in, nullptr, false);
    if (result.is_discarded() || !result.contains("frames")) throw InputError(argv[1], "", "not a calibrate result");
    const Dataset ds = OpenDataset(argv[2]);
    std::vector<EdgeFrame> frames;
    std::vector<Calibration> thetas;
    double centre_f = 0, centre_xi = 0;
    for (const auto& fj : result["frames"]) {
      const int index = fj.at("frame").get<int>();
      if (index < 0 || index >= static_cast<int>(ds.frames.size())) throw InputError(argv[1], "", "frame index not in SEQ");
      const DatasetFrame& f = ds.frames[index];
      const Calibration pred = CalibrationFromJson(fj.at("predicted"), argv[1]);
      const Calibration truth = CalibrationFromJson(fj.at("truth"), argv[1]);
      if (frames.empty()) {
        centre_f = pred.f;
        centre_xi = pred.xi;
      }
      const cv::Mat image = cv::imread(f.image_path, cv::IMREAD_COLOR);
      if (image.empty()) throw InputError(f.image_path, "", "cannot read the image");
      frames.push_back(MakeEdgeFrame(image, ReadVelodyneBin(f.cloud_path), EdgeAlignmentOptions()));
      thetas.push_back(true_extrinsics ? truth : pred);
      const size_t n = frames.size();
      if (n != 1 && n != 5 && n != 10 && n != 20 && n != result["frames"].size()) continue;
      const IntrinsicsScan s = ScanIntrinsics(frames, thetas, centre_f, centre_xi, IntrinsicsScanOptions());
      const double g_true = truth.f / (1 + truth.xi);
      std::printf("%2zu frames  edge points %5zu  found: g %+6.3f  xi %+6.3f  f %+7.1f px   centre: g %+6.3f  xi %+6.3f  f %+7.1f px\n", n,
                  frames.back().edge_points_in_lidar.size(), s.f / (1 + s.xi) / g_true - 1, s.xi - truth.xi, s.f - truth.f,
                  centre_f / (1 + centre_xi) / g_true - 1, centre_xi - truth.xi, centre_f - truth.f);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calica-edge-scan: %s\n", e.what());
    return 2;
  }
  return 0;
}
