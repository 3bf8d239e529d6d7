#include "calica/net/distributed.h"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "core/error.h"

namespace calica::net {
namespace {

using Millis = std::chrono::milliseconds;

// An integer environment variable, or `fallback` when unset or empty.
int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return fallback;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (*end != '\0' || x < 0 || x > 1000000) throw ConfigError(std::string("$") + name + ": expected an integer >= 0, got '" + v + "'");
  return static_cast<int>(x);
}

std::string Seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%g s", s);
  return b;
}

// The first line of a c10d / Gloo error (they carry a C++ backtrace below).
std::string FirstLine(const std::string& what) {
  const size_t nl = what.find('\n');
  return nl == std::string::npos ? what : what.substr(0, nl);
}

// The network device the group's pairs use: $GLOO_SOCKET_IFNAME's interface
// when set (as in PyTorch), loopback when the master is on this machine's
// loopback, else the address this machine's hostname resolves to.
std::shared_ptr<::gloo::transport::Device> GlooDevice(const std::string& master_addr) {
  const char* ifname = std::getenv("GLOO_SOCKET_IFNAME");
  if (ifname && *ifname) return c10d::ProcessGroupGloo::createDeviceForInterface(ifname);
  if (master_addr == "localhost" || master_addr.rfind("127.", 0) == 0)
    return c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1");
  return c10d::ProcessGroupGloo::createDefaultDevice();
}

}  // namespace

std::string DistributedOptions::Check() const {
  if (world_size < 1) return "--world-size: must be >= 1";
  if (rank < 0 || rank >= world_size)
    return "--rank: must be in [0, world size) (got rank " + std::to_string(rank) + " of " + std::to_string(world_size) + ")";
  if (master_port < 1 || master_port > 65535) return "--master: the port must be in [1, 65535]";
  if (master_addr.empty()) return "--master: the address is empty";
  if (!(timeout_s > 0) || !std::isfinite(timeout_s)) return "--dist-timeout: must be > 0 seconds";
  return "";
}

DistributedOptions ResolveDistributed(int world_size, int rank, const std::string& master_addr, int master_port,
                                      double timeout_s) {
  DistributedOptions o;
  const int env_world = EnvInt("WORLD_SIZE", EnvInt("SLURM_NTASKS", o.world_size));
  const int env_rank = EnvInt("RANK", EnvInt("SLURM_PROCID", o.rank));
  o.world_size = world_size > 0 ? world_size : env_world;
  o.rank = rank >= 0 ? rank : env_rank;
  const char* addr = std::getenv("MASTER_ADDR");
  o.master_addr = !master_addr.empty() ? master_addr : addr && *addr ? addr : o.master_addr;
  o.master_port = master_port > 0 ? master_port : EnvInt("MASTER_PORT", o.master_port);
  o.timeout_s = timeout_s;
  return o;
}

struct ProcessGroup::State {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

ProcessGroup::ProcessGroup(const DistributedOptions& options) : options_(options), state_(new State) {
  if (std::string e = options.Check(); !e.empty()) throw ConfigError(e);
  const Millis timeout(static_cast<int64_t>(options.timeout_s * 1000));
  const std::string where = options.master_addr + ":" + std::to_string(options.master_port);
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(options.master_port);
    so.isServer = options.rank == 0;
    so.numWorkers = options.world_size;
    so.waitWorkers = true;
    so.timeout = timeout;
    state_->store = c10::make_intrusive<c10d::TCPStore>(options.master_addr, so);
    auto go = c10d::ProcessGroupGloo::Options::create(timeout);
    go->devices.push_back(GlooDevice(options.master_addr));
    state_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(state_->store, options.rank, options.world_size, go);
  } catch (const std::exception& e) {
    throw InputError(where, "", "rank " + std::to_string(options.rank) + " of " + std::to_string(options.world_size) +
                                    ": the process group did not form within " + Seconds(options.timeout_s) + " (" +
                                    FirstLine(e.what()) + ")");
  }
}

ProcessGroup::~ProcessGroup() = default;

void ProcessGroup::Fail(const std::string& what, const std::string& cause) {
  // Roll call: every survivor writes its key, then looks for the others'.
  // Ranks that do not answer within the grace are named lost (a rank still
  // blocked on a lost peer answers once its own collective times out).
  const std::string me = "rank " + std::to_string(rank()) + " of " + std::to_string(size());
  std::string lost;
  try {
    state_->store->set("calica/roll-call/" + std::to_string(rank()), std::vector<uint8_t>{1});
    std::vector<bool> seen(size(), false);
    seen[rank()] = true;
    const auto deadline = std::chrono::steady_clock::now() + Millis(static_cast<int64_t>(std::min(10.0, options_.timeout_s) * 1000));
    for (;;) {
      bool all = true;
      for (int r = 0; r < size(); ++r) {
        if (!seen[r]) seen[r] = state_->store->check({"calica/roll-call/" + std::to_string(r)});
        all = all && seen[r];
      }
      if (all || std::chrono::steady_clock::now() > deadline) break;
      std::this_thread::sleep_for(Millis(100));
    }
    for (int r = 0; r < size(); ++r)
      if (!seen[r]) lost += (lost.empty() ? "" : ", ") + std::to_string(r);
    lost = lost.empty() ? "no rank (all answered the roll call)" : "rank " + lost;
  } catch (const std::exception&) {
    lost = "rank 0 (the host of the rendezvous store at " + options_.master_addr + ":" +
           std::to_string(options_.master_port) + ")";
  }
  const std::string at = context_.empty() ? "" : " at " + context_;
  throw InputError("calica train", "", me + ": lost " + lost + at + ", in " + what + " (" + FirstLine(cause) +
                                           "); the group stops");
}

// Each collective waits for its work; a failure (a lost peer, the timeout)
// becomes Fail's one-line error.
void ProcessGroup::AllReduceSum(torch::Tensor& t, const std::string& what) {
  std::vector<torch::Tensor> v{t};
  try {
    state_->group->allreduce(v)->wait();
  } catch (const std::exception& e) {
    Fail(what, e.what());
  }
}

void ProcessGroup::AllReduceMax(torch::Tensor& t, const std::string& what) {
  std::vector<torch::Tensor> v{t};
  c10d::AllreduceOptions o;
  o.reduceOp = c10d::ReduceOp::MAX;
  try {
    state_->group->allreduce(v, o)->wait();
  } catch (const std::exception& e) {
    Fail(what, e.what());
  }
}

void ProcessGroup::Broadcast(torch::Tensor& t, const std::string& what) {
  std::vector<torch::Tensor> v{t};
  try {
    state_->group->broadcast(v)->wait();
  } catch (const std::exception& e) {
    Fail(what, e.what());
  }
}

void ProcessGroup::Barrier(const std::string& what) {
  try {
    state_->group->barrier()->wait();
  } catch (const std::exception& e) {
    Fail(what, e.what());
  }
}

namespace {

class AllReduceFn : public torch::autograd::Function<AllReduceFn> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x, ProcessGroup* group) {
    ctx->saved_data["group"] = reinterpret_cast<int64_t>(group);
    torch::Tensor y = x.detach().clone().contiguous();
    group->AllReduceSum(y, "a synchronised BatchNorm (forward)");
    return y;
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx, torch::autograd::tensor_list grads) {
    auto* group = reinterpret_cast<ProcessGroup*>(ctx->saved_data["group"].toInt());
    torch::Tensor g = grads[0].contiguous().clone();
    group->AllReduceSum(g, "a synchronised BatchNorm (backward)");
    return {g, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor AllReduceSumWithGrad(const torch::Tensor& t, ProcessGroup* group) { return AllReduceFn::apply(t, group); }

void AllReduceGradients(const std::vector<torch::Tensor>& params, ProcessGroup& group, const std::string& what) {
  std::vector<torch::Tensor> flat;
  for (const torch::Tensor& p : params)
    flat.push_back(p.grad().defined() ? p.grad().reshape(-1) : torch::zeros({p.numel()}, p.options()));
  torch::Tensor all = torch::cat(flat);
  group.AllReduceSum(all, what);
  int64_t offset = 0;
  for (const torch::Tensor& p : params) {
    const torch::Tensor g = all.narrow(0, offset, p.numel()).view(p.sizes());
    if (p.grad().defined()) {
      p.mutable_grad().copy_(g);
    } else {
      p.mutable_grad() = g.clone();
    }
    offset += p.numel();
  }
}

torch::Tensor SyncBatchNorm(const torch::Tensor& x, torch::nn::BatchNorm2dImpl& bn, ProcessGroup* group) {
  const int64_t c = x.size(1);
  const std::vector<int64_t> dims{0, 2, 3}, shape{1, c, 1, 1};
  // One all-reduce per pass: each rank's per-channel count n_r, n_r m_r and
  // Q_r = M2_r + n_r m_r^2 (M2_r: squared deviations from its own mean m_r,
  // in float, which keeps them accurate), summed in double; then
  // mean = sum n_r m_r / N and var = sum Q_r / N - mean^2, whose
  // cancellation double precision makes harmless.
  const double n_local = static_cast<double>(x.numel() / c);
  const torch::Tensor m_local = x.mean(dims);
  const torch::Tensor m2_local = (x - m_local.view(shape)).square().sum(dims);
  const torch::Tensor m_d = m_local.to(torch::kDouble);
  const torch::Tensor packed = torch::cat({m_d * n_local, m2_local.to(torch::kDouble) + m_d.square() * n_local,
                                           torch::full({1}, n_local, m_d.options())});
  const torch::Tensor sums = AllReduceSumWithGrad(packed, group);
  const torch::Tensor n = sums.narrow(0, 2 * c, 1).detach();
  const torch::Tensor mean_d = sums.narrow(0, 0, c) / n;
  const torch::Tensor var_d = (sums.narrow(0, c, c) / n - mean_d.square()).clamp_min(0);
  const torch::Tensor mean = mean_d.to(x.scalar_type()), var = var_d.to(x.scalar_type());
  torch::Tensor y = (x - mean.view(shape)) * torch::rsqrt(var + bn.options.eps()).view(shape);
  if (bn.options.affine()) y = y * bn.weight.view(shape) + bn.bias.view(shape);
  if (bn.options.track_running_stats()) {
    torch::NoGradGuard ng;
    bn.num_batches_tracked += 1;
    const double m = bn.options.momentum().has_value() ? *bn.options.momentum()
                                                        : 1.0 / bn.num_batches_tracked.item<double>();
    const double total = n.item<double>();
    bn.running_mean.mul_(1 - m).add_(mean.detach(), m);
    bn.running_var.mul_(1 - m).add_(var.detach() * (total / std::max(1.0, total - 1)), m);
  }
  return y;
}

}  // namespace calica::net
