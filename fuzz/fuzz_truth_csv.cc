// calibration_truth.csv: ReadCalibrationTruthCsv with the nominal theta of a
// sequence (KITTI's default rig).
#include "core/calib_json.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  static const Calibration nominal;
  const std::string path = fuzz::WriteInput(data, size, "calibration_truth.csv");
  fuzz::Expect([&] {
    for (const TruthRow& row : ReadCalibrationTruthCsv(path, nominal))
      CALICA_CHECK(row.theta.Validate().empty());  // documented: rows are validated
  });
  return 0;
}
