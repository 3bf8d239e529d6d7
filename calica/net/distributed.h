// Data-parallel training over libtorch's c10d: a Gloo process group whose
// ranks meet through a TCPStore hosted by rank 0 (the setup torchrun, Slurm
// and Kubernetes launches give: WORLD_SIZE, RANK, MASTER_ADDR, MASTER_PORT).
//
// What `calica train` does with it (calica/net/train.cc): every rank builds
// the same global batch schedule and takes its contiguous part of each batch
// (core/shard.h ShardRange); the loss of rank r is scaled by n_r / n (its
// share of the global batch) before backward, the gradients are summed over
// the ranks in one all-reduce, and every rank takes the same Adam step, so
// the weights stay identical on all ranks. BatchNorm is synchronised
// (SyncBatchNorm below): batch statistics over the global batch, as one
// process computes them, so N ranks train what one process trains with the
// same global batch (to float rounding); DDP's default (per-rank statistics)
// would not. Rank 0 alone writes checkpoints, the model and metrics.csv.
//
// Failures: every collective runs under the group's timeout. A collective
// that fails (a peer closed its connection, or the timeout passed) throws
// InputError naming the step's operation and the ranks that did not answer
// a roll call through the store within a short grace (LostPeers); when the
// store itself is gone, rank 0 (its host) is named.
#pragma once

#include <torch/torch.h>

#include <chrono>
#include <memory>
#include <string>

namespace calica::net {

struct DistributedOptions {
  int world_size = 1;
  int rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  double timeout_s = 300;  // rendezvous and each collective
  bool enabled() const { return world_size > 1; }
  std::string Check() const;  // empty when valid
};

// Fills the fields the flags left unset (world_size 0, rank -1, addr "",
// port 0) from the environment: WORLD_SIZE / RANK / MASTER_ADDR /
// MASTER_PORT (torchrun, Kubernetes), else SLURM_NTASKS / SLURM_PROCID
// (srun); what is set nowhere keeps DistributedOptions' default.
// ConfigError for a variable that is not an integer.
DistributedOptions ResolveDistributed(int world_size, int rank, const std::string& master_addr, int master_port,
                                      double timeout_s);

class ProcessGroup {
 public:
  // Joins the group: rank 0 hosts the store at MASTER_ADDR:PORT; everyone
  // waits up to the timeout for all ranks. InputError naming the address when
  // the group does not form in time.
  explicit ProcessGroup(const DistributedOptions& options);
  ~ProcessGroup();
  int rank() const { return options_.rank; }
  int size() const { return options_.world_size; }

  // In-place sum over the ranks; `what` names the operation in errors
  // ("the gradient all-reduce at step 12").
  void AllReduceSum(torch::Tensor& t, const std::string& what);
  void AllReduceMax(torch::Tensor& t, const std::string& what);
  // In-place broadcast of rank 0's tensor.
  void Broadcast(torch::Tensor& t, const std::string& what);
  void Barrier(const std::string& what);
  // Named in failures beside the operation ("step 12"); empty: none.
  void set_context(std::string context) { context_ = std::move(context); }

 private:
  [[noreturn]] void Fail(const std::string& what, const std::string& cause);
  DistributedOptions options_;
  std::string context_;
  struct State;
  std::unique_ptr<State> state_;
};

// Sums the gradients of `params` over the group in one all-reduce of their
// concatenation, in place (a missing gradient counts as zero).
void AllReduceGradients(const std::vector<torch::Tensor>& params, ProcessGroup& group, const std::string& what);

// Sum over the ranks that autograd differentiates: the backward pass sums
// the incoming gradients over the ranks (d sum_r x_r / d x_r = I, and every
// rank's loss depends on the sum). Every rank must call it in the same order.
torch::Tensor AllReduceSumWithGrad(const torch::Tensor& t, ProcessGroup* group);

// BatchNorm2d in training mode with statistics over the whole group's batch:
// mean = sum x / N, var = sum (x - mean)^2 / N over all ranks' N = sum B H W
// elements per channel (one all-reduce forward, one backward, as PyTorch's
// SyncBatchNorm), y = (x - mean) / sqrt(var + eps) * weight + bias; the
// running statistics updated as BatchNorm2d does (momentum, or the
// cumulative average when momentum is unset; running var with the unbiased
// N / (N - 1)).
torch::Tensor SyncBatchNorm(const torch::Tensor& x, torch::nn::BatchNorm2dImpl& bn, ProcessGroup* group);

}  // namespace calica::net
