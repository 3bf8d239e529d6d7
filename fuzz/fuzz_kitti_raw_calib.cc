// KITTI raw calib_cam_to_cam.txt / calib_velo_to_cam.txt: the input is read
// in both roles, beside a well-formed file for the other one (as `calica
// info` pairs a cam_to_cam file with an identity velo_to_cam).
#include "core/kitti_io.h"
#include "fuzz/fuzz_input.h"

namespace {

const char kCamToCam[] =
    "calib_time: 09-Jan-2012 13:57:47\n"
    "S_rect_02: 1.242000e+03 3.750000e+02\n"
    "R_rect_00: 1 0 0 0 1 0 0 0 1\n"
    "P_rect_02: 7.215377e+02 0 6.095593e+02 4.485728e+01 0 7.215377e+02 1.728540e+02 2.163791e-01 0 0 1 2.745884e-03\n"
    "S_rect_03: 1.242000e+03 3.750000e+02\n"
    "P_rect_03: 7.215377e+02 0 6.095593e+02 -3.395242e+02 0 7.215377e+02 1.728540e+02 2.199936e+00 0 0 1 2.729905e-03\n";
const char kIdentityVeloToCam[] = "R: 1 0 0 0 1 0 0 0 1\nT: 0 0 0\n";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  static const KittiCalibFile cam_to_cam = KittiCalibFile::Parse(kCamToCam, "(cam_to_cam)");
  static const KittiCalibFile identity = KittiCalibFile::Parse(kIdentityVeloToCam, "(identity)");
  const std::string path = fuzz::WriteInput(data, size, "calib_cam_to_cam.txt");
  fuzz::Expect([&] {
    const KittiCalibFile file = KittiCalibFile::Read(path);
    if (file.Has("calib_time")) file.Text("calib_time");
    for (const char* camera : {"02", "03"})
      fuzz::Expect([&] { ThetaFromKittiRaw(file, identity, camera).Validate(); });
    fuzz::Expect([&] { ThetaFromKittiRaw(cam_to_cam, file, "02").Validate(); });
  });
  return 0;
}
