// calica::Predictor (calica/net/predictor.h) against the per-frame path it
// replaces, spelled out here with the internal net.h functions (LoadBaseFrame
// -> MakeSample -> forward -> CorrectionFromOutputs -> ApplyCorrection, xi
// clamped), on a real KITTI frame with a random-init model saved to disk.
// The sigmas are checked against a numerical Jacobian of
// CorrectionFromOutputs rather than the closed form predictor.cc uses.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "calica/calibrate.h"
#include "calica/net/data.h"
#include "calica/net/predictor.h"
#include "calica/net/weights.h"
#include "core/calib_json.h"
#include "core/units.h"
#include "core/image_io.h"
#include "core/point_cloud_io.h"
#include "core/random.h"
#include "tests/core/temp_dir.h"

namespace calica::net {
namespace {
namespace fs = std::filesystem;

constexpr double kDeg = kRadPerDeg;

std::string KittiObjectTraining() { return std::string(CALICA_KITTI_ROOT) + "/object/training"; }

// A random-init model whose output layers are scaled up (initialisation
// shrinks them by 10, model.cc) so its corrections are far from zero and a
// wrong input would show; saved like a trained one.
std::string SaveTestModel(const fs::path& dir) {
  CalicaNet model(ParseNetConfig("model: {input_width: 96, input_height: 32}\n", "test"));
  {
    torch::NoGradGuard ng;
    for (auto& p : model->named_parameters())
      if (p.key().rfind("out_", 0) == 0) p.value().mul_(30.0);
  }
  fs::create_directories(dir);
  const std::string path = (dir / "model.safetensors").string();
  SaveModel(path, model);
  return path;
}

struct Reference {
  Calibration predicted;
  Outputs out;
  BaseFrame base;
};

// The per-frame code of `calica calibrate` before the Predictor existed.
Reference RunReference(CalicaNet& model, const BaseFrame& base, const Sample& s, const Calibration& believed) {
  torch::NoGradGuard ng;
  Reference r;
  r.base = base;
  r.out = model->forward(s.rgb.unsqueeze(0), s.depth.unsqueeze(0));
  r.predicted = ApplyCorrection(believed, CorrectionFromOutputs(r.out, 0, s.believed, model->config()));
  r.predicted.xi = std::max(0.0, r.predicted.xi);
  return r;
}

// Same ops in the same order with the same thread count: CPU libtorch is
// deterministic there, so only double round-off separates the two (1e-9 is
// far below any effect of a different input, which moves these by >1e-4).
void ExpectSameTheta(const Calibration& a, const Calibration& b) {
  EXPECT_NEAR(a.f, b.f, 1e-9);
  EXPECT_NEAR(a.xi, b.xi, 1e-12);
  EXPECT_LT(RotationAngle(a.cam_from_lidar.rotation.conjugate() * b.cam_from_lidar.rotation), 1e-12);
  EXPECT_LT((a.cam_from_lidar.translation - b.cam_from_lidar.translation).norm(), 1e-12);
}

class PredictorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
    tmp_ = std::make_unique<testing_util::TempDir>("calica_predictor_test_");
    dir_ = tmp_->path();
    model_path_ = SaveTestModel(dir_);
    const Dataset ds = OpenDataset(KittiObjectTraining());
    for (const DatasetFrame& f : ds.frames)
      if (f.id == "000001") frame_ = f;
    ASSERT_EQ(frame_.id, "000001");
    ASSERT_TRUE(frame_.truth.has_value());
    image_ = ReadImage(frame_.image_path);
    cloud_ = ReadVelodyneBin(frame_.cloud_path);
  }
  // `calica calibrate --inject-seed 7 --inject-into believed` on training frame 1 (000001).
  CalibrateOptions InjectIntoBelieved(const std::string& result_name) const {
    CalibrateOptions o;
    o.model_path = model_path_;
    o.data_path = KittiObjectTraining();
    o.frames = "1:2";
    o.inject_seed = 7;
    o.inject_into = "believed";
    o.threads = 2;
    o.out_path = (dir_ / result_name).string();
    return o;
  }
  std::unique_ptr<testing_util::TempDir> tmp_;  // per process and test: ctest runs tests in parallel
  fs::path dir_;
  std::string model_path_;
  DatasetFrame frame_;
  cv::Mat image_;
  LidarCloud cloud_;
};

TEST_F(PredictorTest, MatchesTheInlinePath) {
  const Predictor predictor(model_path_, 2);
  CalicaNet model = LoadModel(model_path_);
  const NetConfig& config = model->config();
  // A believed theta off the frame's own, so the correction is not trivial.
  Calibration believed = frame_.nominal;
  believed.f += 15;
  believed.cam_from_lidar = Rigid3d(QuaternionFromRotationVector(Eigen::Vector3d(0.3, -0.2, 0.4) * kDeg),
                                    Eigen::Vector3d(0.02, 0, -0.03)) *
                            believed.cam_from_lidar;
  const BaseFrame base = LoadBaseFrame(frame_, believed, config);
  const Reference ref = RunReference(model, base, MakeSample(base, Correction{}, config), believed);

  const Prediction p = predictor.Predict(image_, cloud_, believed);
  ExpectSameTheta(p.predicted, ref.predicted);
  // The correction takes believed exactly to predicted.
  ExpectSameTheta(ApplyCorrection(p.believed, p.correction), p.predicted);
  EXPECT_GT(RotationAngle(p.correction.delta.rotation), 0.01 * kDeg) << "a non-trivial prediction";
  EXPECT_EQ(p.sift_keypoints, ref.base.sift_keypoints);
  EXPECT_DOUBLE_EQ(p.iou, ref.base.iou);
  EXPECT_EQ(p.passed_sift, ref.base.sift_keypoints >= config.gates.sift_min_keypoints);
  EXPECT_EQ(p.passed_iou, ref.base.iou >= config.gates.iou_min);
  EXPECT_GT(p.net_ms, 0);

  // Sigmas: exp(lv / 2) in range units, propagated to f by the numerical
  // Jacobian of CorrectionFromOutputs in (s, dxi / range), along the net's
  // output (without the projection onto xi >= 0); the step 1e-4 of
  // a range unit keeps the central difference's error ~1e-8 relative, and
  // the predictor takes exp in float32 (1e-7 relative): tolerances 1e-6.
  const torch::Tensor lv = ref.out.log_var[0].to(torch::kDouble);
  const auto sig = [&](int k) { return std::exp(0.5 * lv[k].item<double>()); };
  const auto near = [](double a, double b) { return std::abs(a - b) <= 1e-6 * std::abs(b); };
  const auto& r = config.labels.ranges;
  const double h = 1e-4;
  const auto f_at = [&](double ds, double dx) {
    Outputs o = ref.out;
    o.f_n = ref.out.f_n.to(torch::kDouble) + ds;
    o.xi_n = ref.out.xi_n.to(torch::kDouble) + dx;
    return CorrectionFromOutputs(o, 0, believed, config, /*project_xi=*/false).df;
  };
  const double j_s = (f_at(h, 0) - f_at(-h, 0)) / (2 * h), j_x = (f_at(0, h) - f_at(0, -h)) / (2 * h);
  const double sigma_f = std::hypot(j_s * sig(0), j_x * sig(1));
  EXPECT_PRED2(near, p.sigma_f_px, sigma_f);
  EXPECT_PRED2(near, p.sigma_xi, sig(1) * r.xi);
  // cov(f, xi) = df/d(dxi) * var(dxi), with df/d(dxi) = j_x / r.xi.
  EXPECT_PRED2(near, p.corr_f_xi * p.sigma_f_px * p.sigma_xi, j_x * sig(1) * sig(1) * r.xi);
  EXPECT_PRED2(near, p.sigma_rot_rad, sig(2) * r.rot_deg * kDeg);
  EXPECT_PRED2(near, p.sigma_trans_m, sig(3) * r.trans_m);
  EXPECT_PRED2(near, p.sigma_ln_g, sig(0) * config.labels.scale_range);
}

// The KITTI protocol of `calica calibrate --inject-seed`: the frame's own
// theta believed, a drawn deviation true.
TEST_F(PredictorTest, SimulatedMatchesInjectedLabel) {
  const Predictor predictor(model_path_, 2);
  CalicaNet model = LoadModel(model_path_);
  const NetConfig& config = model->config();
  const Calibration& recorded = *frame_.truth;
  const Correction dev = DrawDeviation(config, recorded, 7);
  const BaseFrame base = LoadBaseFrame(frame_, recorded, config);
  const Sample s = MakeSample(base, dev, config);
  const Reference ref = RunReference(model, base, s, recorded);
  const Prediction p = predictor.PredictSimulated(image_, cloud_, recorded, s.truth, recorded);
  ExpectSameTheta(p.predicted, ref.predicted);
  ExpectSameTheta(p.believed, recorded);
}

// `calica calibrate --inject-seed S --inject-into believed`: the deviation
// goes into the believed theta, the image and cloud stay as recorded, so each
// frame's prediction is Predict(image, cloud, truth + deviation) and its
// truth is the frame's own.
TEST_F(PredictorTest, InjectIntoBelievedKeepsTheRecordedFrame) {
  const Predictor predictor(model_path_, 2);
  const CalibrateOptions o = InjectIntoBelieved("result.json");
  ASSERT_EQ(RunCalibrate(o), 0);
  std::ifstream in(o.out_path);
  const nlohmann::json r = nlohmann::json::parse(in);
  ASSERT_EQ(r["frames"].size(), 1u);
  const nlohmann::json& fr = r["frames"][0];
  ASSERT_EQ(fr["id"], frame_.id);
  const Calibration& truth = *frame_.truth;
  const Correction dev = DrawDeviation(predictor.config(), truth, HashKey(7, 1, 0, HashPurpose("inject")));
  const Calibration believed = ApplyCorrection(truth, dev);
  EXPECT_NEAR(fr["believed"]["f"].get<double>(), believed.f, 1e-6);
  EXPECT_NEAR(fr["believed"]["xi"].get<double>(), believed.xi, 1e-9);
  EXPECT_NEAR(fr["truth"]["f"].get<double>(), truth.f, 1e-6);
  EXPECT_NEAR(fr["truth"]["xi"].get<double>(), truth.xi, 1e-9);
  EXPECT_GT(std::abs(believed.f - truth.f) + std::abs(believed.xi - truth.xi), 1e-3);
  const Prediction p = predictor.Predict(image_, cloud_, believed);
  EXPECT_NEAR(fr["predicted"]["f"].get<double>(), p.predicted.f, 1e-6);
  EXPECT_NEAR(fr["predicted"]["xi"].get<double>(), p.predicted.xi, 1e-9);
  EXPECT_EQ(r["summary"]["inject_into"], "believed");
}


// `calica calibrate --passes K`: pass 1 is the single pass bit for bit (the
// K = 1 result has no passes keys), and pass k + 1 is Predict with pass k's
// prediction as the believed theta (same frame, same cloud; 1e-6 px / 1e-9 as
// in the test above, the JSON round trip of 17 digits adding nothing).
TEST_F(PredictorTest, PassesChainThePredictions) {
  const Predictor predictor(model_path_, 2);
  auto run = [&](int passes, const std::string& name) {
    CalibrateOptions o = InjectIntoBelieved(name);
    o.passes = passes;
    EXPECT_EQ(RunCalibrate(o), 0);
    std::ifstream in(o.out_path);
    return nlohmann::json::parse(in);
  };
  const nlohmann::json one = run(1, "one.json"), three = run(3, "three.json");
  const nlohmann::json &f1 = one["frames"][0], &f3 = three["frames"][0];
  EXPECT_FALSE(f1["stages"].contains("passes"));
  EXPECT_FALSE(one["summary"].contains("passes"));
  ASSERT_EQ(f3["stages"]["passes"].size(), 3u);
  EXPECT_EQ(f3["stages"]["passes"][0], f1["predicted"]) << "pass 1 is the single pass";
  EXPECT_EQ(f3["believed"], f1["believed"]);
  EXPECT_EQ(f3["predicted"], f3["stages"]["passes"][2]);
  EXPECT_EQ(f3["stage_errors"]["passes"].size(), 3u);
  EXPECT_EQ(three["summary"]["passes"], 3);
  EXPECT_EQ(three["summary"]["pass_means"].size(), 3u);
  for (int k = 0; k < 2; ++k) {
    const Calibration into = CalibrationFromJson(f3["stages"]["passes"][k], "pass");
    const Prediction next = predictor.Predict(image_, cloud_, into);
    EXPECT_NEAR(f3["stages"]["passes"][k + 1]["f"].get<double>(), next.predicted.f, 1e-6) << "pass " << k + 2;
    EXPECT_NEAR(f3["stages"]["passes"][k + 1]["xi"].get<double>(), next.predicted.xi, 1e-9) << "pass " << k + 2;
    EXPECT_NEAR(f3["stages"]["passes"][k + 1]["cam_from_lidar"]["t"][0].get<double>(),
                next.predicted.cam_from_lidar.translation.x(), 1e-9);
  }
  // A second pass sees another depth image, so it moves the prediction.
  EXPECT_NE(f3["stages"]["passes"][1]["f"], f3["stages"]["passes"][0]["f"]);
}

// --then-model: the second net runs on the depth image of the first one's
// prediction. The second model here is an extrinsics-only net (variant
// extrinsic, random init): the chain's f and xi must be pass 1's exactly (the
// variant predicts no intrinsic change), its R and t that net's Predict from
// pass 1; and the same model chained to itself is --passes 2 bit for bit.
TEST_F(PredictorTest, ThenModelChainsTwoNets) {
  CalicaNet extrinsic(ParseNetConfig("model: {input_width: 96, input_height: 32, variant: extrinsic, share_weights: false}\n", "test"));
  {
    torch::NoGradGuard ng;
    for (auto& p : extrinsic->named_parameters())
      if (p.key().rfind("out_", 0) == 0) p.value().mul_(30.0);
  }
  const std::string extrinsic_path = (dir_ / "extrinsic.safetensors").string();
  SaveModel(extrinsic_path, extrinsic);
  auto run = [&](const std::string& then, int passes, const std::string& name) {
    CalibrateOptions o = InjectIntoBelieved(name);
    o.then_model_path = then;
    o.passes = passes;
    EXPECT_EQ(RunCalibrate(o), 0);
    std::ifstream in(o.out_path);
    return nlohmann::json::parse(in);
  };
  const nlohmann::json chain = run(extrinsic_path, 1, "chain.json"), one = run("", 1, "one.json");
  const nlohmann::json& fc = chain["frames"][0];
  ASSERT_EQ(fc["stages"]["passes"].size(), 2u);
  EXPECT_EQ(fc["stages"]["passes"][0], one["frames"][0]["predicted"]) << "pass 1 is the first model's single pass";
  EXPECT_EQ(fc["predicted"], fc["stages"]["passes"][1]);
  EXPECT_EQ(fc["predicted"]["f"], fc["stages"]["passes"][0]["f"]);
  EXPECT_EQ(fc["predicted"]["xi"], fc["stages"]["passes"][0]["xi"]);
  EXPECT_EQ(chain["model"]["then"]["path"], extrinsic_path);
  EXPECT_EQ(chain["summary"]["passes"], 2);
  const Predictor second(extrinsic_path, 2);
  const Prediction next = second.Predict(image_, cloud_, CalibrationFromJson(fc["stages"]["passes"][0], "pass 1"));
  ExpectSameTheta(CalibrationFromJson(fc["predicted"], "chain"), next.predicted);
  EXPECT_GT(RotationAngle(next.correction.delta.rotation), 0.01 * kDeg) << "the second net moves R";
  const nlohmann::json self = run(model_path_, 1, "self.json"), two = run("", 2, "two.json");
  EXPECT_EQ(self["frames"][0]["stages"], two["frames"][0]["stages"]);
  EXPECT_EQ(self["frames"][0]["stage_errors"], two["frames"][0]["stage_errors"]);
  CalibrateOptions both = InjectIntoBelieved("both.json");
  both.then_model_path = extrinsic_path;
  both.passes = 2;
  EXPECT_NE(both.Check(), "");
}

// depth image equals the cloud moved by the single transform
// believed.cam_from_lidar * truth^-1 * recorded (composed in double here)
// and projected with believed. The two float32 paths differ by ~1e-6 m per
// point, so a few pixels may round to a neighbour: >= 99 % of the occupied
// pixels agree, values to 1e-4 relative.
TEST_F(PredictorTest, SampleBetweenMovesTheCloudOnce) {
  CalicaNet model = LoadModel(model_path_);
  const NetConfig& config = model->config();
  const Calibration& recorded = *frame_.truth;
  const Calibration truth = ApplyCorrection(recorded, DrawDeviation(config, recorded, 8));
  const Calibration believed = ApplyCorrection(recorded, DrawDeviation(config, recorded, 9));
  BaseFrame base = LoadBaseFrame(frame_, recorded, config);
  base.points_in_cam = TransformPoints(CloudTensor(cloud_), recorded.cam_from_lidar);  // the whole cloud, as PredictSimulated
  const Sample s = MakeSampleBetween(base, truth, believed, config);
  const Correction label = CorrectionBetween(believed, truth);
  EXPECT_DOUBLE_EQ(s.label.df, label.df);
  const Rigid3d cam_from_lidar = believed.cam_from_lidar * truth.cam_from_lidar.Inverse() * recorded.cam_from_lidar;
  const torch::Tensor ref =
      (RenderDepth(TransformPoints(CloudTensor(cloud_), cam_from_lidar),
                   ScaleCalibration(believed, config.model.input_width, config.model.input_height)) /
       config.labels.max_depth_m)
          .clamp(0.0, 1.0);
  const torch::Tensor occupied = (ref > 0) | (s.depth > 0);
  const torch::Tensor agree = occupied & ((ref - s.depth).abs() <= 1e-4 * ref.abs());
  const double n = occupied.sum().item<double>();
  ASSERT_GT(n, 200);
  EXPECT_GE(agree.sum().item<double>(), 0.99 * n);
}

}  // namespace
}  // namespace calica::net
