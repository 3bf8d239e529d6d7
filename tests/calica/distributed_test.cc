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

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>

#include "calica/net/distributed.h"
#include "calica/net/net.h"

namespace calica::net {
namespace {

int FreePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &n);
  close(s);
  return ntohs(a.sin_port);
}

struct Pass {
  torch::Tensor out;                  // the intrinsics head's outputs [B, 2] (f_n, xi_n) and rotation [B, 4]
  std::vector<torch::Tensor> grads;   // per parameter
  std::vector<torch::Tensor> buffers; // BatchNorm running statistics after the pass
};

// One training-mode forward and backward of `rows` of the batch, the loss
// scaled by `share`; with a group, BatchNorm is synchronised and the
// gradients are all-reduced.
Pass RunPass(CalicaNet& model, const torch::Tensor& rgb, const torch::Tensor& depth, const Targets& t,
             const NetConfig& config, int64_t begin, int64_t n, double share, ProcessGroup* group) {
  model->train();
  model->SynchroniseBatchNorm(group);
  const Outputs o = model->forward(rgb.narrow(0, begin, n), depth.narrow(0, begin, n));
  const Targets mine{t.f_n.narrow(0, begin, n), t.xi_n.narrow(0, begin, n), t.q.narrow(0, begin, n),
                     t.t_n.narrow(0, begin, n)};
  const LossTerms l = ComputeLoss(o, mine, config);
  for (auto& p : model->parameters()) p.mutable_grad() = torch::Tensor();
  (l.total * share).backward();
  std::vector<torch::Tensor> params = model->parameters();
  if (group) AllReduceGradients(params, *group, "the test's gradient all-reduce");
  Pass pass;
  pass.out = torch::cat({o.f_n.unsqueeze(1), o.xi_n.unsqueeze(1), o.q}, 1).detach();
  for (const auto& p : params) pass.grads.push_back(p.grad().defined() ? p.grad().clone() : torch::zeros_like(p));
  for (const auto& b : model->buffers()) pass.buffers.push_back(b.clone());
  return pass;
}

// All gradients as one vector (what the optimiser steps along).
torch::Tensor Flat(const std::vector<torch::Tensor>& grads) {
  std::vector<torch::Tensor> v;
  for (const auto& g : grads) v.push_back(g.reshape(-1).to(torch::kDouble));
  return torch::cat(v);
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
  const torch::Tensor rgb = torch::randn({batch, 3, 48, 96}), depth = torch::rand({batch, 1, 48, 96});
  Targets t;
  t.f_n = torch::randn({batch}) * 0.3;
  t.xi_n = torch::randn({batch}) * 0.3;
  t.q = torch::nn::functional::normalize(torch::randn({batch, 4}) * 0.05 + torch::tensor({1.0f, 0.f, 0.f, 0.f}),
                                         torch::nn::functional::NormalizeFuncOptions().dim(1));
  t.t_n = torch::randn({batch, 3}) * 0.3;
  std::vector<CalicaNet> models;
  for (int i = 0; i < 3; ++i) {
    torch::manual_seed(9);  // the same initial weights for the reference and both ranks
    models.emplace_back(config);
  }
  const Pass reference = RunPass(models[0], rgb, depth, t, config, 0, batch, 1.0, nullptr);
  // The rounding yardstick: one process on the same batch in reverse order
  // (the same mathematics, other float sums).
  const torch::Tensor order = torch::arange(batch - 1, -1, -1);
  const Targets reversed{t.f_n.index_select(0, order), t.xi_n.index_select(0, order), t.q.index_select(0, order),
                         t.t_n.index_select(0, order)};
  torch::manual_seed(9);
  CalicaNet again(config);
  const Pass yardstick =
      RunPass(again, rgb.index_select(0, order), depth.index_select(0, order), reversed, config, 0, batch, 1.0, nullptr);
  const torch::Tensor g_ref = Flat(reference.grads);
  const double rounding = RelativeNorm(g_ref, Flat(yardstick.grads));
  const double rounding_max = Relative(g_ref, Flat(yardstick.grads));
  std::printf("one process, batch reversed: gradient vector %.1e (norm), %.1e (largest element)\n", rounding, rounding_max);

  for (const int64_t first : {3, 2}) {  // even (3 + 3) and uneven (2 + 4) splits
    for (int i = 1; i < 3; ++i) {
      torch::manual_seed(9);
      models[i] = CalicaNet(config);
    }
    DistributedOptions o;
    o.world_size = 2;
    o.master_port = FreePort();
    o.timeout_s = 60;
    Pass ranks[2];
    std::string errors[2];
    std::vector<std::thread> threads;
    for (int r = 0; r < 2; ++r)
      threads.emplace_back([&, r] {
        try {
          DistributedOptions mine = o;
          mine.rank = r;
          ProcessGroup group(mine);
          const int64_t begin = r == 0 ? 0 : first, n = r == 0 ? first : batch - first;
          ranks[r] = RunPass(models[r + 1], rgb, depth, t, config, begin, n, static_cast<double>(n) / batch, &group);
          group.Barrier("the test's end");
        } catch (const std::exception& e) {
          errors[r] = e.what();
        }
      });
    for (auto& th : threads) th.join();
    ASSERT_EQ(errors[0], "");
    ASSERT_EQ(errors[1], "");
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

}  // namespace
}  // namespace calica::net
