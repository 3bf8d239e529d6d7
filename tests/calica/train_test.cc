// Training: a small model overfits 32 KITTI samples; the paper config runs
// one step; --resume continues a run exactly.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "calica/net/data.h"
#include "calica/net/predictor.h"
#include "calica/net/train.h"
#include "calica/net/weights.h"
#include "core/error.h"
#include "core/random.h"
#include "tests/core/temp_dir.h"

namespace calica::net {
namespace {
namespace fs = std::filesystem;

std::string KittiObjectTraining() { return std::string(CALICA_KITTI_ROOT) + "/object/training"; }

// A KITTI-like pinhole believed theta (the scale target needs f and xi).
Calibration KittiLikeTheta() {
  Calibration t;
  t.width = 1242;
  t.height = 375;
  t.f = 721.5377;
  t.cx = 609.5593;
  t.cy = 172.854;
  return t;
}

// 32 labels from the 11 KITTI training frames of SPLITS.md (the
// evaluation-only frames are excluded by BuildTrainData). The loss must fall
// 10x within 150 full-batch Adam steps (measured: 20 steps, 2.37 -> 0.22; the
// bound leaves room for other seeds and thread counts, not for a broken
// gradient path, which stays near the initial loss).
TEST(Train, SmallModelOverfits32Samples) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  torch::set_num_threads(2);
  torch::manual_seed(3);
  NetConfig config = ParseNetConfig(
      "model: {width: 0.25, input_width: 160, input_height: 64}\n"
      "loss: {nll: 0.0}\n",
      "overfit");
  config.train.sources = {{KittiObjectTraining(), ""}};
  config.train.val_fraction = 0.0;
  const TrainData data = BuildTrainData(config, ".", false);
  ASSERT_GE(data.train.size(), 8u);
  std::vector<torch::Tensor> rgb, depth;
  std::vector<Correction> labels;
  std::vector<Calibration> believed;
  for (int i = 0; i < 32; ++i) {
    const BaseFrame& b = data.train[i % data.train.size()];
    const Sample s = MakeSample(b, DrawDeviation(config, b.theta0, HashKey(1, i, 0, 0)), config);
    rgb.push_back(s.rgb);
    depth.push_back(s.depth);
    labels.push_back(s.label);
    believed.push_back(s.believed);
  }
  const torch::Tensor x = torch::stack(rgb), d = torch::stack(depth);
  const Targets t = TargetsFromLabels(labels, believed, config);
  CalicaNet model(config);
  model->train();
  torch::optim::Adam opt(model->parameters(), torch::optim::AdamOptions(1e-3));
  double first = 0, last = 0;
  int steps = 0;
  for (; steps < 150; ++steps) {
    LossTerms l = ComputeLoss(model->forward(x, d), t, config);
    last = l.total.item<double>();
    if (steps == 0) first = last;
    if (last <= first / 10) break;
    opt.zero_grad();
    l.total.backward();
    opt.step();
  }
  std::printf("overfit: loss %.4f -> %.4f (ratio %.1f) after %d steps\n", first, last, first / last, steps);
  EXPECT_LE(last, first / 10) << "after " << steps << " steps";
}

TEST(Train, PaperConfigRunsOneStep) {
  NetConfig config = LoadNetConfig(std::string(CALICA_ASSETS_DIR) + "/models/calica-paper.yaml");
  EXPECT_EQ(config.model.resnet_depth, 50);
  EXPECT_EQ(config.train.batch_size, 60);
  EXPECT_DOUBLE_EQ(config.train.lr, 3e-3);
  // Tiny input and batch: the architecture is the paper's, the cost is not.
  config.model.input_width = 128;
  config.model.input_height = 64;
  torch::manual_seed(2);
  CalicaNet model(config);
  model->train();
  const torch::Tensor x = torch::randn({2, 3, 64, 128}), d = torch::rand({2, 1, 64, 128});
  std::vector<Correction> labels(2);
  labels[0].df = 30;
  labels[1].delta = Rigid3d(QuaternionFromEulerXYZ(Eigen::Vector3d(0.01, 0, 0)), Eigen::Vector3d(0.1, 0, 0));
  torch::optim::Adam opt(model->parameters(), torch::optim::AdamOptions(config.train.lr));
  const torch::Tensor before = model->parameters()[0].detach().clone();
  const std::vector<Calibration> believed(2, KittiLikeTheta());
  LossTerms l = ComputeLoss(model->forward(x, d), TargetsFromLabels(labels, believed, config), config);
  ASSERT_TRUE(std::isfinite(l.total.item<double>()));
  opt.zero_grad();
  l.total.backward();
  opt.step();
  EXPECT_FALSE(torch::equal(before, model->parameters()[0]));
}

// Writes DIR/c.yaml: a 96x48 calica-s on the KITTI object training frames
// with `labels_per_frame` and the extra `train` keys; returns its path.
std::string WriteKittiConfig(const fs::path& dir, int labels_per_frame, const std::string& train_keys) {
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "model: {width: 0.25, input_width: 96, input_height: 48}\n"
                        "labels: {labels_per_frame: " << labels_per_frame << "}\n"
                        "train: {sources: ['" << KittiObjectTraining() << "'], val_fraction: 0.2, " << train_keys << "}\n";
  return cfg;
}

// Resume: 4 steps straight vs 2 steps + --resume to 4 give identical weights
// (data order and labels depend only on (seed, step); Adam state and
// BatchNorm statistics are in the checkpoint).
TEST(Train, ResumeContinuesExactly) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  const testing_util::TempDir tmp("calica_resume_test_");
  const fs::path dir = tmp.path();
  const std::string cfg = WriteKittiConfig(
      dir, 2, "val_labels: 4, batch_size: 4, epochs: 1, schedule: constant, warmup_steps: 0, checkpoint_every: 1000");
  TrainOptions a;
  a.config_path = cfg;
  a.out_path = (dir / "a.safetensors").string();
  a.max_steps = 4;
  ASSERT_EQ(RunTrain(a), 0);
  TrainOptions b = a;
  b.out_path = (dir / "b.safetensors").string();
  b.max_steps = 2;
  ASSERT_EQ(RunTrain(b), 0);
  b.max_steps = 4;
  b.resume = true;
  ASSERT_EQ(RunTrain(b), 0);
  const SafeTensorsFile fa = ReadSafeTensors(a.out_path), fb = ReadSafeTensors(b.out_path);
  ASSERT_EQ(fa.tensors.size(), fb.tensors.size());
  for (const auto& [name, t] : fa.tensors) EXPECT_EQ(t.bytes, fb.tensors.at(name).bytes) << name;
  std::ifstream csv(dir / "b.safetensors.run" / "metrics.csv");
  std::string line, header;
  int rows = 0;
  std::getline(csv, header);
  // The validation loss's terms (the paper ablation's terminal losses) close each row.
  EXPECT_NE(header.find(",val_lf,val_lxi,val_lq,val_lt"), std::string::npos) << header;
  const auto columns = std::count(header.begin(), header.end(), ',');
  while (std::getline(csv, line)) {
    ++rows;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), columns) << line;
    const std::string last = line.substr(line.rfind(',') + 1);
    EXPECT_TRUE(std::isfinite(std::stod(last)) && std::stod(last) >= 0) << line;
  }
  EXPECT_GE(rows, 1);  // at least one epoch row
}

// Crash safety: `calica train` killed (SIGKILL, no chance to clean up) at
// several points of a run that checkpoints every step, then resumed, ends
// with the same weights as the run that was never killed. The kill lands
// while a step computes or while the checkpoint or the model is written: both
// are written to a temporary and renamed, so a kill leaves the previous ones.
TEST(Train, KilledAtAnyPointAndResumedGivesTheSameWeights) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  const testing_util::TempDir tmp("calica_kill_test_");
  const fs::path dir = tmp.path();
  const std::string cfg = WriteKittiConfig(
      dir, 2, "val_labels: 4, batch_size: 4, epochs: 1, schedule: constant, warmup_steps: 0, checkpoint_every: 1");
  const std::string exe = CALICA_EXE;
  const auto run = [&](const std::string& out, const std::string& extra) {
    return std::system((exe + " train --config " + cfg + " --out " + out + " --max-steps 10 " + extra + " 2>/dev/null").c_str());
  };
  ASSERT_EQ(run((dir / "straight.safetensors").string(), ""), 0);
  const SafeTensorsFile straight = ReadSafeTensors((dir / "straight.safetensors").string());
  for (const int delay_ms : {0, 50, 150}) {
    const std::string out = (dir / ("k" + std::to_string(delay_ms) + ".safetensors")).string();
    const fs::path ckpt = out + ".run/checkpoint.pt";
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      execl(exe.c_str(), exe.c_str(), "train", "--config", cfg.c_str(), "--out", out.c_str(), "--max-steps", "10",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    // Kill once the first checkpoint exists (plus the delay), or at once if
    // the run has already finished.
    int status = 0;
    bool done = false;
    for (int i = 0; i < 6000 && !fs::exists(ckpt); ++i) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        done = true;
        break;
      }
      usleep(10000);
    }
    if (!done) {
      usleep(delay_ms * 1000);
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
    ASSERT_EQ(run(out, "--resume"), 0) << "delay " << delay_ms;
    const SafeTensorsFile resumed = ReadSafeTensors(out);
    ASSERT_EQ(resumed.tensors.size(), straight.tensors.size());
    for (const auto& [name, t] : straight.tensors)
      EXPECT_EQ(t.bytes, resumed.tensors.at(name).bytes) << name << " after a kill at +" << delay_ms << " ms";
  }
}

// --init starts a run from given weights: with a learning rate of 1e-9 one
// step moves no parameter by more than ~1e-9 (Adam's step is about lr), so the
// result equals the init model's parameters to 1e-6, while a run without
// --init starts from the seeded random init, 0.5 away from them.
TEST(Train, InitStartsFromTheGivenWeights) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  const testing_util::TempDir tmp("calica_init_test_");
  const fs::path dir = tmp.path();
  const std::string cfg = WriteKittiConfig(
      dir, 1, "val_labels: 2, batch_size: 2, epochs: 1, lr: 1.0e-9, schedule: constant, warmup_steps: 0, checkpoint_every: 1000");
  CalicaNet init(LoadNetConfig(cfg));
  {
    torch::NoGradGuard no_grad;
    for (auto& p : init->parameters()) p.add_(0.5);
  }
  const std::string init_path = (dir / "init.safetensors").string();
  SaveModel(init_path, init);
  auto max_param_diff = [&](const std::string& path) {
    CalicaNet m = LoadModel(path);
    const auto a = init->named_parameters(), b = m->named_parameters();
    double d = 0;
    for (const auto& kv : a) d = std::max(d, (kv.value() - b[kv.key()]).abs().max().item<double>());
    return d;
  };
  TrainOptions o;
  o.config_path = cfg;
  o.out_path = (dir / "with-init.safetensors").string();
  o.max_steps = 1;
  o.init_path = init_path;
  ASSERT_EQ(RunTrain(o), 0);
  EXPECT_LT(max_param_diff(o.out_path), 1e-6);
  o.out_path = (dir / "without-init.safetensors").string();
  o.init_path.clear();
  ASSERT_EQ(RunTrain(o), 0);
  EXPECT_GT(max_param_diff(o.out_path), 0.4);
}

// --recalibrate-bn: a model written before model.modality_bn becomes one with
// per-modality statistics, estimated as plain averages over N batches; no
// weight moves. The depth statistics come from the depth branch alone, so
// they differ from the RGB ones the file started both with.
TEST(Train, RecalibrateBnReestimatesStatisticsOnly) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  const testing_util::TempDir tmp("calica_recal_test_");
  const fs::path dir = tmp.path();
  const std::string cfg = WriteKittiConfig(dir, 2, "val_labels: 2, batch_size: 4");
  torch::manual_seed(4);
  CalicaNet old_model(ParseNetConfig("model: {width: 0.25, input_width: 96, input_height: 48, modality_bn: false}\n", "t"));
  const std::string init_path = (dir / "old.safetensors").string();
  SaveModel(init_path, old_model);
  TrainOptions o;
  o.config_path = cfg;
  o.out_path = (dir / "recal.safetensors").string();
  o.init_path = init_path;
  o.recalibrate_bn = 3;
  ASSERT_EQ(RunTrain(o), 0);
  const SafeTensorsFile before = ReadSafeTensors(init_path), after = ReadSafeTensors(o.out_path);
  int depth_bn = 0;
  for (const auto& [name, t] : after.tensors) {
    if (name.find(".bn_depth.") != std::string::npos) {
      ++depth_bn;
      continue;
    }
    const bool statistic = name.find("running_") != std::string::npos || name.find("num_batches") != std::string::npos;
    if (!statistic) {
      EXPECT_EQ(t.bytes, before.tensors.at(name).bytes) << name;
    }
  }
  EXPECT_GT(depth_bn, 0);
  CalicaNet m = LoadModel(o.out_path);
  const auto buffers = m->named_buffers();
  EXPECT_EQ(buffers["trunk.0.body.0.bn.num_batches_tracked"].item<int64_t>(), 3);
  EXPECT_EQ(buffers["trunk.0.body.0.bn_depth.num_batches_tracked"].item<int64_t>(), 3);
  EXPECT_FALSE(torch::allclose(buffers["trunk.0.body.0.bn.running_mean"], buffers["trunk.0.body.0.bn_depth.running_mean"]));
  o.init_path.clear();
  EXPECT_THROW(RunTrain(o), ConfigError);  // needs --init
}

// --fit-sigma: no weight changes; the predicted sigmas become the head's
// times the fitted factors (the Predictor's rotation and translation sigmas
// on a KITTI frame, init model against fitted model); and the fit is
// idempotent (it fits the head's own sigmas, so a refit of the fitted model
// gives the same factors).
TEST(Train, FitSigmaScalesThePredictedSigmasOnly) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  const testing_util::TempDir tmp("calica_fit_sigma_test_");
  const fs::path dir = tmp.path();
  const std::string cfg = WriteKittiConfig(dir, 2, "batch_size: 4");
  torch::manual_seed(5);
  CalicaNet init_model(ParseNetConfig("model: {width: 0.25, input_width: 96, input_height: 48}\n", "t"));
  const std::string init_path = (dir / "init.safetensors").string();
  SaveModel(init_path, init_model);
  TrainOptions o;
  o.config_path = cfg;
  o.out_path = (dir / "fitted.safetensors").string();
  o.init_path = init_path;
  o.fit_sigma = 24;
  ASSERT_EQ(RunTrain(o), 0);
  const SafeTensorsFile before = ReadSafeTensors(init_path), after = ReadSafeTensors(o.out_path);
  ASSERT_EQ(before.tensors.size(), after.tensors.size());
  for (const auto& [name, t] : after.tensors) EXPECT_EQ(t.bytes, before.tensors.at(name).bytes) << name;
  const NetUncertaintyConfig u = LoadModel(o.out_path)->config().uncertainty;
  for (double f : {u.scale, u.xi, u.rot, u.trans}) {
    EXPECT_GT(f, 0.0);
    EXPECT_NE(f, 1.0);  // an untrained head's sigmas are not calibrated
  }

  const Dataset ds = OpenDataset(KittiObjectTraining());
  const DatasetFrame& frame = ds.frames.at(1);
  const cv::Mat image = ReadFrameImage(frame, *frame.truth);
  const LidarCloud cloud = ReadVelodyneBin(frame.cloud_path);
  const Prediction a = Predictor(init_path, 1).Predict(image, cloud, *frame.truth);
  const Prediction b = Predictor(o.out_path, 1).Predict(image, cloud, *frame.truth);
  EXPECT_NEAR(b.sigma_rot_rad / a.sigma_rot_rad, u.rot, 1e-9 * u.rot);
  EXPECT_NEAR(b.sigma_trans_m / a.sigma_trans_m, u.trans, 1e-9 * u.trans);
  EXPECT_NEAR(b.sigma_xi / a.sigma_xi, u.xi, 1e-9 * u.xi);
  EXPECT_NEAR(b.sigma_ln_g / a.sigma_ln_g, u.scale, 1e-9 * u.scale);
  EXPECT_EQ(b.predicted.UsmParams(), a.predicted.UsmParams());

  TrainOptions again = o;
  again.init_path = o.out_path;
  again.out_path = (dir / "refitted.safetensors").string();
  ASSERT_EQ(RunTrain(again), 0);
  const NetUncertaintyConfig v = LoadModel(again.out_path)->config().uncertainty;
  EXPECT_NEAR(v.scale, u.scale, 1e-5 * u.scale);  // the YAML keeps 6 digits
  EXPECT_NEAR(v.rot, u.rot, 1e-5 * u.rot);
  EXPECT_NEAR(v.trans, u.trans, 1e-5 * u.trans);
}

}  // namespace
}  // namespace calica::net
