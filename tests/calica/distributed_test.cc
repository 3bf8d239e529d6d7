// The data-parallel step's math (calica/net/distributed.h) against one
// process: two ranks (two threads of this process, a Gloo group over
// loopback) each run half of a batch through CaLiCaNet with synchronised
// BatchNorm, scale their loss by their share and all-reduce the gradients;
// the outputs, the BatchNorm running statistics and every gradient must equal
// the one-process full-batch values to float rounding. Gradients are what
// Adam turns into steps; comparing them (not weights after Adam) keeps the
// test about the reduction: Adam's per-element normalisation turns rounding
// differences in near-zero gradients into full-size steps.
#include <gtest/gtest.h>

#include <functional>
#include <thread>

#include "calica/net/distributed.h"
#include "calica/net/net.h"
#include "tests/free_port.h"

namespace calica::net {
namespace {

struct Pass {
  torch::Tensor out;                  // the intrinsics head's outputs [B, 2] (f_n, xi_n) and rotation [B, 4]
  std::vector<torch::Tensor> grads;   // per parameter
  std::vector<torch::Tensor> buffers; // BatchNorm running statistics after the pass
};

// A random batch: images, depth and targets (in this order from torch's
// generator, so a seed gives the same batch to every test).
struct Batch {
  torch::Tensor rgb, depth;
  Targets targets;
};
Batch RandomBatch(int64_t batch) {
  Batch b;
  b.rgb = torch::randn({batch, 3, 48, 96});
  b.depth = torch::rand({batch, 1, 48, 96});
  b.targets.f_n = torch::randn({batch}) * 0.3;
  b.targets.xi_n = torch::randn({batch}) * 0.3;
  b.targets.q = torch::nn::functional::normalize(torch::randn({batch, 4}) * 0.05 + torch::tensor({1.0f, 0.f, 0.f, 0.f}),
                                                 torch::nn::functional::NormalizeFuncOptions().dim(1));
  b.targets.t_n = torch::randn({batch, 3}) * 0.3;
  return b;
}

// The batch with its samples in `order`.
Batch Reordered(const Batch& b, const torch::Tensor& order) {
  const Targets& t = b.targets;
  return {b.rgb.index_select(0, order), b.depth.index_select(0, order),
          {t.f_n.index_select(0, order), t.xi_n.index_select(0, order), t.q.index_select(0, order),
           t.t_n.index_select(0, order)}};
}

// Negative controls: the two wrong reductions a data-parallel step can make.
enum class Reduction { kRight, kPerRankBatchNorm, kNoGradientSum };

// One training-mode forward and backward of rows [begin, begin + n) of the
// batch, the loss scaled by `share`; with a group, BatchNorm is synchronised
// and the gradients are all-reduced (unless `reduction` is a control).
Pass RunPass(CalicaNet& model, const Batch& b, const NetConfig& config, int64_t begin, int64_t n, double share,
             ProcessGroup* group, Reduction reduction = Reduction::kRight) {
  model->train();
  model->SynchroniseBatchNorm(reduction == Reduction::kPerRankBatchNorm ? nullptr : group);
  const Targets& t = b.targets;
  const Outputs o = model->forward(b.rgb.narrow(0, begin, n), b.depth.narrow(0, begin, n));
  const Targets mine{t.f_n.narrow(0, begin, n), t.xi_n.narrow(0, begin, n), t.q.narrow(0, begin, n),
                     t.t_n.narrow(0, begin, n)};
  const LossTerms l = ComputeLoss(o, mine, config);
  for (auto& p : model->parameters()) p.mutable_grad() = torch::Tensor();
  (l.total * share).backward();
  std::vector<torch::Tensor> params = model->parameters();
  if (group && reduction != Reduction::kNoGradientSum) AllReduceGradients(params, *group, "the test's gradient all-reduce");
  Pass pass;
  pass.out = torch::cat({o.f_n.unsqueeze(1), o.xi_n.unsqueeze(1), o.q}, 1).detach();
  for (const auto& p : params) pass.grads.push_back(p.grad().defined() ? p.grad().clone() : torch::zeros_like(p));
  for (const auto& b : model->buffers()) pass.buffers.push_back(b.clone());
  return pass;
}

// Tensors (gradients, parameters) as one double vector.
torch::Tensor Flat(const std::vector<torch::Tensor>& tensors) {
  std::vector<torch::Tensor> v;
  for (const auto& g : tensors) v.push_back(g.detach().reshape(-1).to(torch::kDouble));
  return torch::cat(v);
}

// Runs body(rank, group) for ranks 0 and 1 of a Gloo group on loopback, one
// thread each; returns what they threw ("" when nothing).
std::string RunTwoRanks(double timeout_s, const std::function<void(int, ProcessGroup&)>& body) {
  DistributedOptions o;
  o.world_size = 2;
  o.master_port = testing_util::FreePort();
  o.timeout_s = timeout_s;
  std::string errors[2];
  std::vector<std::thread> threads;
  for (int r = 0; r < 2; ++r)
    threads.emplace_back([&, r] {
      try {
        DistributedOptions mine = o;
        mine.rank = r;
        ProcessGroup group(mine);
        body(r, group);
        group.Barrier("the test's end");
      } catch (const std::exception& e) {
        errors[r] = e.what();
      }
    });
  for (auto& th : threads) th.join();
  return errors[0] + errors[1];
}

// ||a - b|| / ||a|| of the whole gradient vector.
double RelativeNorm(const torch::Tensor& a, const torch::Tensor& b) { return ((a - b).norm() / a.norm()).item<double>(); }

// max |a - b| / max(|a|) over a tensor (0 for two zero tensors).
double Relative(const torch::Tensor& a, const torch::Tensor& b) {
  const double scale = a.abs().max().item<double>();
  const double diff = (a.to(torch::kDouble) - b.to(torch::kDouble)).abs().max().item<double>();
  return scale > 0 ? diff / scale : diff;
}

TEST(Distributed, TwoRanksGiveTheOneProcessGradients) {
  torch::set_num_threads(1);
  NetConfig config = ParseNetConfig("model: {width: 0.25, input_width: 96, input_height: 48}\n", "ddp");
  const int64_t batch = 6;  // uneven split over 2 ranks is tested below
  torch::manual_seed(5);
  const Batch data = RandomBatch(batch);
  std::vector<CalicaNet> models;
  for (int i = 0; i < 3; ++i) {
    torch::manual_seed(9);  // the same initial weights for the reference and both ranks
    models.emplace_back(config);
  }
  const Pass reference = RunPass(models[0], data, config, 0, batch, 1.0, nullptr);
  // The rounding yardstick: one process on the same batch in reverse order
  // (the same mathematics, other float sums).
  torch::manual_seed(9);
  CalicaNet again(config);
  const Pass yardstick =
      RunPass(again, Reordered(data, torch::arange(batch - 1, -1, -1)), config, 0, batch, 1.0, nullptr);
  const torch::Tensor g_ref = Flat(reference.grads);
  const double rounding = RelativeNorm(g_ref, Flat(yardstick.grads));
  const double rounding_max = Relative(g_ref, Flat(yardstick.grads));
  std::printf("one process, batch reversed: gradient vector %.1e (norm), %.1e (largest element)\n", rounding, rounding_max);

  for (const int64_t first : {3, 2}) {  // even (3 + 3) and uneven (2 + 4) splits
    for (int i = 1; i < 3; ++i) {
      torch::manual_seed(9);
      models[i] = CalicaNet(config);
    }
    Pass ranks[2];
    ASSERT_EQ(RunTwoRanks(60,
                          [&](int r, ProcessGroup& group) {
                            const int64_t begin = r == 0 ? 0 : first, n = r == 0 ? first : batch - first;
                            ranks[r] = RunPass(models[r + 1], data, config, begin, n, static_cast<double>(n) / batch, &group);
                          }),
              "");
    // Float rounding: the reference and the ranks sum the same terms in a
    // different order (per rank, then across ranks), as the reversed batch
    // does. Bounds: outputs and statistics 1e-5 (float32 sums of a few
    // thousand terms; measured 8e-8 and 6e-7); the gradient vector within 10x
    // of the reversed batch's difference (measured: ranks 1.0e-6 in norm,
    // 9.9e-7 largest element; reversed batch 3.6e-7, 2.2e-7) and below 1e-4.
    // A wrong reduction is off by far more (measured, same metric):
    // per-rank BatchNorm statistics 0.27-0.31, no gradient all-reduce 0.67-0.82.
    const torch::Tensor out = torch::cat({ranks[0].out, ranks[1].out}, 0);
    EXPECT_LT(Relative(reference.out, out), 1e-5) << "split " << first;
    double worst = 0, worst_max = 0;
    for (int r = 0; r < 2; ++r) {
      worst = std::max(worst, RelativeNorm(g_ref, Flat(ranks[r].grads)));
      worst_max = std::max(worst_max, Relative(g_ref, Flat(ranks[r].grads)));
    }
    EXPECT_LT(worst, std::max(10 * rounding, 1e-7)) << "split " << first;
    EXPECT_LT(worst_max, std::max(10 * rounding_max, 1e-7)) << "split " << first;
    EXPECT_LT(worst, 1e-4) << "split " << first;
    double worst_buffer = 0;
    for (size_t k = 0; k < reference.buffers.size(); ++k)
      for (int r = 0; r < 2; ++r)
        worst_buffer = std::max(worst_buffer, Relative(reference.buffers[k].to(torch::kDouble), ranks[r].buffers[k].to(torch::kDouble)));
    EXPECT_LT(worst_buffer, 1e-5) << "split " << first;
    std::printf("split %lld + %lld: outputs %.1e, gradient vector %.1e (norm), %.1e (largest element), BatchNorm "
                "statistics %.1e (relative)\n",
                static_cast<long long>(first), static_cast<long long>(batch - first), Relative(reference.out, out), worst,
                worst_max, worst_buffer);
  }
}

// 50 Adam steps (lr 1e-4) on fixed random batches of 4, in one process and as
// two ranks of 2, compared with the rounding yardstick: one process on the
// same batches with their samples in another order (the same mathematics,
// other float sums). Training amplifies rounding (measured: the reversed
// order alone ends 2.7e-3 of the distance trained away at lr 1e-4, 8e-2 at
// 1e-3, 0.33 at 3e-3, where two ranks end 1.9e-2, 0.12, 0.32), so "the same
// weights within float tolerance" means: no farther than a reordering
// takes one process, within a factor. The negative controls run in the same
// test: per-rank BatchNorm statistics and a missing gradient all-reduce must
// end far outside that bound.
TEST(Distributed, FiftyStepsStayWithinTheRoundingYardstick) {
  torch::set_num_threads(1);
  const NetConfig config = ParseNetConfig("model: {width: 0.25, input_width: 96, input_height: 48}\n", "ddp");
  const int64_t batch = 4;
  const int steps = 50;
  torch::manual_seed(5);
  std::vector<Batch> batches;
  for (int s = 0; s < steps; ++s) batches.push_back(RandomBatch(batch));
  const auto fresh = [&] {
    torch::manual_seed(9);
    return CalicaNet(config);
  };
  const auto flat = [](CalicaNet& m) { return Flat(m->parameters()); };
  // Trains `model` on rows [begin, begin + n) of each batch, its samples in `order`.
  const auto train = [&](CalicaNet& model, const torch::Tensor& order, int64_t begin, int64_t n, ProcessGroup* group,
                         Reduction reduction) {
    std::vector<torch::Tensor> params = model->parameters();
    torch::optim::Adam opt(params, torch::optim::AdamOptions(1e-4));
    for (int s = 0; s < steps; ++s) {
      opt.zero_grad();
      RunPass(model, Reordered(batches[s], order), config, begin, n, static_cast<double>(n) / batch, group, reduction);
      opt.step();
    }
  };
  const torch::Tensor identity = torch::arange(0, batch);
  CalicaNet init = fresh(), one = fresh();
  train(one, identity, 0, batch, nullptr, Reduction::kRight);
  const torch::Tensor w0 = flat(init), w1 = flat(one);
  const double trained = (w1 - w0).norm().item<double>();
  const auto apart = [&](CalicaNet& m) { return (flat(m) - w1).norm().item<double>() / trained; };

  // The yardstick: the largest of three reorderings.
  double yardstick = 0;
  for (const std::vector<int64_t>& perm : {std::vector<int64_t>{3, 2, 1, 0}, {1, 2, 3, 0}, {2, 3, 0, 1}}) {
    CalicaNet m = fresh();
    train(m, torch::tensor(perm), 0, batch, nullptr, Reduction::kRight);
    yardstick = std::max(yardstick, apart(m));
  }
  const auto two_ranks = [&](Reduction reduction) {
    CalicaNet ranks[2] = {fresh(), fresh()};
    EXPECT_EQ(RunTwoRanks(120, [&](int r, ProcessGroup& group) { train(ranks[r], identity, 2 * r, 2, &group, reduction); }),
              "");
    return apart(ranks[0]);
  };
  const double right = two_ranks(Reduction::kRight);
  const double per_rank_bn = two_ranks(Reduction::kPerRankBatchNorm);
  const double no_sum = two_ranks(Reduction::kNoGradientSum);
  std::printf("50 steps, |w - w_one| / |w_one - w_0| (|w_one - w_0| = %.3f): reordered batches up to %.2e; two ranks "
              "%.2e; per-rank BatchNorm %.2e; no gradient sum %.2e\n",
              trained, yardstick, right, per_rank_bn, no_sum);
  // Bound: 10x the yardstick (measured: two ranks 7x the reversed order
  // alone), and at most 0.1; the controls must end beyond both.
  const double bound = std::min(0.1, 10 * yardstick);
  EXPECT_LT(right, bound);
  EXPECT_GT(per_rank_bn, bound);
  EXPECT_GT(no_sum, bound);
}

}  // namespace
}  // namespace calica::net
