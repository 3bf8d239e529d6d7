// The model's BatchNorm statistics: inference (eval mode) must normalise each
// branch of the shared trunk as training (train mode) did.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "calica/net/net.h"
#include "core/error.h"

namespace calica::net {
namespace {

NetConfig SmallConfig(bool modality_bn) {
  return ParseNetConfig(std::string("model: {width: 0.25, input_width: 128, input_height: 64, modality_bn: ") +
                            (modality_bn ? "true" : "false") + "}\n",
                        "test");
}

// Largest |train-mode output - eval-mode output| over the regressors after
// one train-mode pass that sets every running statistic to that batch's own
// (momentum 1). RGB and depth inputs have very different statistics, as they
// do in the net (normalised image vs sparse range / 80 m).
double TrainEvalGap(bool modality_bn) {
  torch::manual_seed(2);
  CalicaNet model(SmallConfig(modality_bn));
  {
    torch::NoGradGuard ng;
    // Outputs far from their "no correction" start, so a gap shows.
    for (auto& p : model->named_parameters())
      if (p.key().rfind("out_", 0) == 0) p.value().normal_(0.0, 0.2);
  }
  for (const auto& m : model->modules(false))
    if (auto* bn = m->as<torch::nn::BatchNorm2dImpl>()) bn->options.momentum(1.0);
  const torch::Tensor rgb = torch::randn({32, 3, 64, 128});
  const torch::Tensor depth = torch::rand({32, 1, 64, 128}) * 0.3 * (torch::rand({32, 1, 64, 128}) < 0.1);
  torch::NoGradGuard ng;
  model->train();
  const Outputs a = model->forward(rgb, depth);
  model->eval();
  const Outputs b = model->forward(rgb, depth);
  double gap = 0;
  for (auto [x, y] : {std::pair{a.f_n, b.f_n}, {a.xi_n, b.xi_n}, {a.q, b.q}, {a.t_n, b.t_n}})
    gap = std::max(gap, (x - y).abs().max().item<double>());
  return gap;
}

// With per-modality statistics, eval mode reproduces the training pass up to
// the unbiased (eval) vs biased (train) variance: the head's last BatchNorm
// sees 4 x 2 x 32 = 256 values per channel, a 0.2 % change of scale there
// and less before; measured gap 0.011 on outputs up to 2.3. A shared trunk
// with one set of statistics normalises the RGB features with the depth
// branch's (its last call) in eval mode: measured gap 0.49.
TEST(Model, EvalModeNormalisesLikeTraining) {
  const double per_modality = TrainEvalGap(true), shared = TrainEvalGap(false);
  EXPECT_LT(per_modality, 0.03);
  EXPECT_GT(shared, 10 * per_modality);
}

// The depth BatchNorms exist only for a shared trunk with modality_bn; the
// switch leaves every other tensor name as it was (old files still load).
TEST(Model, ModalityBnAddsDepthStatisticsOnly) {
  CalicaNet plain(SmallConfig(false)), dual(SmallConfig(true));
  std::set<std::string> a, b;
  for (const auto& kv : plain->named_buffers()) a.insert(kv.key());
  for (const auto& kv : plain->named_parameters()) a.insert(kv.key());
  for (const auto& kv : dual->named_buffers()) b.insert(kv.key());
  for (const auto& kv : dual->named_parameters()) b.insert(kv.key());
  int extra = 0;
  for (const auto& name : b) {
    if (a.count(name)) continue;
    EXPECT_NE(name.find(".bn_depth."), std::string::npos) << name;
    EXPECT_EQ(name.rfind("trunk.", 0), 0u) << name;
    ++extra;
  }
  for (const auto& name : a) EXPECT_TRUE(b.count(name)) << name;
  EXPECT_GT(extra, 0);
}

// The ablation switches freeze a branch's own BatchNorms in the shared trunk
// and leave the shared convolutions to the other branch.
TEST(Model, FreezingABranchFreezesItsTrunkStatisticsOnly) {
  for (const bool depth : {false, true}) {
    NetConfig c = SmallConfig(true);
    (depth ? c.model.freeze_depth : c.model.freeze_rgb) = true;
    CalicaNet model(c);
    int frozen = 0;
    for (const auto& p : model->named_parameters()) {
      const std::string& n = p.key();
      if (n.rfind("trunk.", 0) != 0) continue;
      const bool own = n.find(depth ? ".bn_depth." : ".bn.") != std::string::npos;
      EXPECT_EQ(p.value().requires_grad(), !own) << n;
      frozen += own;
    }
    EXPECT_GT(frozen, 0);
  }
}

// model.corr_fine: the second cost volume (1/8 of the input) reaches the
// outputs, at an input whose 1/8 and 1/16 grids are odd (136 x 72: 17 x 9 and
// 9 x 5, where a mismatch of the two grids would fail the concatenation), and
// adds only its own modules and the head's wider first convolution.
TEST(Model, FineCorrelationFeedsTheHead) {
  const std::string yaml = "model: {width: 0.25, input_width: 136, input_height: 72, corr_fine: ";
  CalicaNet plain(ParseNetConfig(yaml + "false}\n", "test")), fine(ParseNetConfig(yaml + "true}\n", "test"));
  std::set<std::string> a;
  for (const auto& kv : plain->named_parameters()) a.insert(kv.key());
  int extra = 0;
  for (const auto& kv : fine->named_parameters()) {
    if (a.count(kv.key())) continue;
    EXPECT_EQ(kv.key().rfind("corr_fine_", 0), 0u) << kv.key();
    ++extra;
  }
  EXPECT_GT(extra, 0);
  torch::manual_seed(3);
  fine->train();
  const Outputs o = fine->forward(torch::randn({2, 3, 72, 136}), torch::rand({2, 1, 72, 136}) * 0.3);
  ASSERT_EQ(o.t_n.sizes(), (std::vector<int64_t>{2, 3}));
  (o.f_n.sum() + o.xi_n.sum() + o.t_n.sum()).backward();
  double grad = 0;
  for (const auto& kv : fine->named_parameters())
    if (kv.key().rfind("corr_fine_reduce.", 0) == 0 && kv.value().grad().defined())
      grad += kv.value().grad().abs().sum().item<double>();
  EXPECT_GT(grad, 0.0);
  EXPECT_THROW(ParseNetConfig("model: {trunk_stages: 1, corr_fine: true}\n", "test"), ConfigError);
}

}  // namespace
}  // namespace calica::net
