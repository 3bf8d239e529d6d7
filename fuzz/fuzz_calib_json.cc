// calib_usm.json / --believed theta files: ReadCalibUsmJson (which parses the
// JSON and calls CalibrationFromJson). A theta that CalibrationToJson accepts
// must read back (the writers' round trip).
#include <cmath>

#include "core/calib_json.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "calib_usm.json");
  Calibration theta;
  if (!fuzz::Expect([&] { theta = ReadCalibUsmJson(path); })) return 0;
  CALICA_CHECK(std::abs(theta.cam_from_lidar.rotation.norm() - 1.0) < 1e-9);
  nlohmann::ordered_json j;
  if (!fuzz::Expect([&] { j = CalibrationToJson(theta); })) return 0;  // ConfigError: invalid theta
  CalibrationFromJson(nlohmann::json::parse(j.dump()), path, "roundtrip");  // must not throw
  return 0;
}
