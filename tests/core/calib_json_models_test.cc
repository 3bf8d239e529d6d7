// theta files for every camera model: a USM file keeps today's layout byte
// for byte (no "model" key), the others carry "model" and no "xi"; the
// truth table takes the model from the nominal theta; Validate and
// ApplyCorrection keep xi to the USM.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/error.h"
#include "tests/core/error_of.h"
#include "tests/core/temp_dir.h"

namespace calica {
namespace {

using testing_util::ErrorOf;
using testing_util::TempDir;

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

Calibration Theta(CameraModelId model) {
  Calibration t;
  t.model = model;
  t.width = 1242;
  t.height = 375;
  t.f = 700.5;
  t.xi = model == CameraModelId::kUsm ? 0.25 : 0.0;
  t.cx = 620;
  t.cy = 187.5;
  t.k = {0.01, -0.002, 0.0001, -0.0002};
  t.cam_from_lidar = Rigid3d(Eigen::Quaterniond(1, 0, 0, 0), Eigen::Vector3d(0.1, -0.2, 0.3));
  return t;
}

TEST(CalibJsonModels, EveryModelRoundTrips) {
  TempDir dir("calib_models_");
  for (CameraModelId id : AllCameraModels()) {
    const Calibration t = Theta(id);
    ASSERT_EQ(t.Validate(), "");
    WriteCalibUsmJson(dir / "c.json", t);
    const Calibration back = ReadCalibUsmJson(dir / "c.json");
    EXPECT_EQ(back.model, id);
    EXPECT_EQ(back.Params(), t.Params()) << CameraModelName(id);
    EXPECT_EQ(back.cam_from_lidar.translation, t.cam_from_lidar.translation);
    const auto j = nlohmann::json::parse(ReadFileBytes(dir / "c.json"));
    EXPECT_EQ(j.contains("model"), id != CameraModelId::kUsm);
    EXPECT_EQ(j.contains("xi"), id == CameraModelId::kUsm);
    if (id != CameraModelId::kUsm) {
      EXPECT_EQ(j["model"], CameraModelName(id));
    }
  }
}

// The USM file as the writer has always written it (DESIGN.md layout,
// dump(2), round-trip doubles): a calib_usm.json of a USM camera is
// unchanged by the camera-model table.
TEST(CalibJsonModels, UsmFileIsByteIdenticalToTheDesignLayout) {
  TempDir dir("calib_models_");
  WriteCalibUsmJson(dir / "usm.json", Theta(CameraModelId::kUsm));
  EXPECT_EQ(ReadFileBytes(dir / "usm.json"), R"({
  "camera": "02",
  "width": 1242,
  "height": 375,
  "f": 700.5,
  "xi": 0.25,
  "cx": 620.0,
  "cy": 187.5,
  "k": [
    0.01,
    -0.002,
    0.0001,
    -0.0002
  ],
  "cam_from_lidar": {
    "q": [
      1.0,
      0.0,
      0.0,
      0.0
    ],
    "t": [
      0.1,
      -0.2,
      0.3
    ]
  }
}
)");
  // An explicit "model": "USM" reads as the same theta.
  nlohmann::json j = nlohmann::json::parse(ReadFileBytes(dir / "usm.json"));
  j["model"] = "USM";
  WriteText(dir / "usm2.json", j.dump());
  EXPECT_EQ(ReadCalibUsmJson(dir / "usm2.json").Params(), Theta(CameraModelId::kUsm).Params());
}

TEST(CalibJsonModels, ModelErrorsNameFileAndKey) {
  TempDir dir("calib_models_");
  const std::string rest = R"("camera": "02", "width": 10, "height": 10, "f": 1, "cx": 1, "cy": 1,
                               "cam_from_lidar": {"q": [1, 0, 0, 0], "t": [0, 0, 0]})";
  WriteText(dir / "unknown.json", "{" + rest + R"(, "model": "FISHEYE"})");
  EXPECT_EQ(ErrorOf([&] { ReadCalibUsmJson(dir / "unknown.json"); }),
            dir / "unknown.json" + ":key model: model must be one of: USM, PINHOLE_RADTAN, KANNALA_BRANDT");
  WriteText(dir / "xi.json", "{" + rest + R"(, "model": "KANNALA_BRANDT", "xi": 0})");
  EXPECT_EQ(ErrorOf([&] { ReadCalibUsmJson(dir / "xi.json"); }),
            dir / "xi.json" + ":key xi: camera model KANNALA_BRANDT has no xi (only USM has)");
  WriteText(dir / "noxi.json", "{" + rest + "}");  // USM needs xi
  EXPECT_EQ(ErrorOf([&] { ReadCalibUsmJson(dir / "noxi.json"); }), dir / "noxi.json" + ":key xi: missing key xi");
  WriteText(dir / "kb.json", "{" + rest + R"(, "model": "KANNALA_BRANDT"})");
  EXPECT_EQ(ReadCalibUsmJson(dir / "kb.json").model, CameraModelId::kKannalaBrandt);
}

TEST(CalibJsonModels, TruthCsvTakesTheModelFromTheNominal) {
  TempDir dir("calib_models_");
  const Calibration nominal = Theta(CameraModelId::kKannalaBrandt);
  std::vector<TruthRow> rows = {{0, 0.0, nominal}, {1, 0.1, nominal}};
  rows[1].theta.f = 710;
  WriteCalibrationTruthCsv(dir / "t.csv", rows);
  const auto back = ReadCalibrationTruthCsv(dir / "t.csv", nominal);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].theta.model, CameraModelId::kKannalaBrandt);
  EXPECT_EQ(back[1].theta.f, 710);
  EXPECT_EQ(back[1].theta.k, nominal.k);
}

TEST(CalibrationModels, XiBelongsToTheUsm) {
  Calibration kb = Theta(CameraModelId::kKannalaBrandt);
  kb.xi = 0.1;
  EXPECT_EQ(kb.Validate(), "xi must be 0 for camera model KANNALA_BRANDT (only USM has xi)");
  kb.xi = 0;
  Correction c;
  c.dxi = 0.2;
  c.df = 5;
  const Calibration moved = ApplyCorrection(kb, c);
  EXPECT_EQ(moved.xi, 0.0);  // dxi applies to models with xi only
  EXPECT_EQ(moved.f, kb.f + 5);
  EXPECT_EQ(ApplyCorrection(Theta(CameraModelId::kUsm), c).xi, 0.25 + 0.2);
  Calibration bad = kb;
  bad.model = static_cast<CameraModelId>(42);
  EXPECT_EQ(bad.Validate(), "unknown camera model");
  // Params / SetParams are each other's inverse for every model.
  for (CameraModelId id : AllCameraModels()) {
    const Calibration t = Theta(id);
    Calibration u;
    u.model = id;
    u.SetParams(t.Params().data());
    EXPECT_EQ(u.Params(), t.Params());
    EXPECT_EQ(u.xi, t.xi);
  }
  // The parameter vectors are the table's layouts.
  EXPECT_EQ(Theta(CameraModelId::kUsm).Params(), (CameraParams{700.5, 620, 187.5, 0.25, 0.01, -0.002, 0.0001, -0.0002}));
  EXPECT_EQ(Theta(CameraModelId::kKannalaBrandt).Params(), (CameraParams{700.5, 620, 187.5, 0.01, -0.002, 0.0001, -0.0002, 0}));
}

}  // namespace
}  // namespace calica
