// CaLiCaNet model and loss (see net.h).
#include <cmath>

#include "calica/net/distributed.h"
#include "calica/net/net.h"
#include "core/error.h"

namespace calica::net {
namespace nn = torch::nn;
namespace {

int Channels(double width, int base) { return std::max(8, static_cast<int>(std::lround(base * width))); }

// Conv, BatchNorm, PReLU. With two_bn (model.modality_bn) the block keeps a
// second BatchNorm, "bn_depth", for the depth branch of the shared trunk:
// the convolution weights are shared, the normalisation statistics are not.
class ConvBnActImpl : public nn::Module {
 public:
  ConvBnActImpl(int in, int out, int k, int stride, bool act = true, bool two_bn = false) {
    conv_ = register_module("conv", nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride).padding(k / 2).bias(false)));
    bn_ = register_module(kBatchNormName, nn::BatchNorm2d(out));
    if (act) act_ = register_module("act", nn::PReLU(nn::PReLUOptions().num_parameters(out)));
    if (two_bn) bn_depth_ = register_module(kDepthBatchNormName, nn::BatchNorm2d(out));
  }
  torch::Tensor forward(const torch::Tensor& x, bool depth = false) {
    nn::BatchNorm2d& bn = depth && bn_depth_ ? bn_depth_ : bn_;
    const torch::Tensor z = conv_->forward(x);
    torch::Tensor y = sync_ && bn->is_training() ? SyncBatchNorm(z, *bn, sync_) : bn->forward(z);
    return act_ ? act_->forward(y) : y;
  }
  void set_sync(ProcessGroup* group) { sync_ = group; }

 protected:
  FORWARD_HAS_DEFAULT_ARGS({1, nn::AnyValue(false)})  // called with one argument inside nn::Sequential

 private:
  nn::Conv2d conv_{nullptr};
  nn::BatchNorm2d bn_{nullptr}, bn_depth_{nullptr};
  nn::PReLU act_{nullptr};
  ProcessGroup* sync_ = nullptr;
};
TORCH_MODULE(ConvBnAct);

// ResNet basic (18/34) or bottleneck (50) block with PReLU activations.
// forward(x, depth) picks the depth branch's BatchNorms (see ConvBnAct).
class BlockImpl : public nn::Module {
 public:
  BlockImpl(int in, int mid, int stride, bool bottleneck, bool two_bn) {
    const int out = bottleneck ? mid * 4 : mid;
    if (bottleneck) {
      body_ = nn::ModuleList(ConvBnAct(in, mid, 1, 1, true, two_bn), ConvBnAct(mid, mid, 3, stride, true, two_bn),
                             ConvBnAct(mid, out, 1, 1, false, two_bn));
    } else {
      body_ = nn::ModuleList(ConvBnAct(in, mid, 3, stride, true, two_bn), ConvBnAct(mid, out, 3, 1, false, two_bn));
    }
    register_module("body", body_);
    if (stride != 1 || in != out) {
      down_ = ConvBnAct(in, out, 1, stride, false, two_bn);
      register_module("down", down_);
    }
    act_ = register_module("act", nn::PReLU(nn::PReLUOptions().num_parameters(out)));
  }
  torch::Tensor forward(const torch::Tensor& x, bool depth = false) {
    torch::Tensor skip = down_ ? down_->forward(x, depth) : x;
    torch::Tensor y = x;
    for (const auto& layer : *body_) y = layer->as<ConvBnActImpl>()->forward(y, depth);
    return act_->forward(y + skip);
  }

 private:
  nn::ModuleList body_{nullptr};
  ConvBnAct down_{nullptr};
  nn::PReLU act_{nullptr};
};
TORCH_MODULE(Block);

nn::Sequential Stem(int in, int c0) {
  nn::Sequential s(ConvBnAct(in, c0, 7, 2));
  s->push_back(nn::MaxPool2d(nn::MaxPool2dOptions(3).stride(2).padding(1)));
  return s;
}

// The trunk's blocks, its output channels and, for model.corr_fine, the
// number of blocks before the last stage (whose input has twice the output
// resolution).
struct TrunkLayout {
  nn::ModuleList blocks;
  int channels = 0;
  int fine_blocks = 0;
};

// two_bn: a second set of BatchNorms for the depth branch (model.modality_bn
// with share_weights).
TrunkLayout Trunk(const NetModelConfig& m, bool two_bn) {
  const bool bottleneck = m.resnet_depth == 50;
  const std::vector<int> blocks = m.resnet_depth == 18 ? std::vector<int>{2, 2, 2, 2} : std::vector<int>{3, 4, 6, 3};
  TrunkLayout t;
  int in = Channels(m.width, 64);
  for (int stage = 0; stage < m.trunk_stages; ++stage) {
    if (stage == m.trunk_stages - 1) t.fine_blocks = static_cast<int>(t.blocks->size());
    const int mid = Channels(m.width, 64 << stage);
    for (int b = 0; b < blocks[stage]; ++b) {
      t.blocks->push_back(Block(in, mid, (b == 0 && stage > 0) ? 2 : 1, bottleneck, two_bn));
      in = bottleneck ? mid * 4 : mid;
    }
  }
  t.channels = in;
  return t;
}

// Runs the trunk; also returns the features after the first fine_blocks
// blocks (model.corr_fine), an undefined tensor when fine_blocks is -1.
std::pair<torch::Tensor, torch::Tensor> RunTrunk(const nn::ModuleList& trunk, torch::Tensor x, bool depth,
                                                 int fine_blocks) {
  torch::Tensor fine;
  for (size_t i = 0; i < trunk->size(); ++i) {
    if (static_cast<int>(i) == fine_blocks) fine = x;
    x = (*trunk)[i]->as<BlockImpl>()->forward(x, depth);
  }
  return {x, fine};
}

}  // namespace

torch::Tensor Correlation(const torch::Tensor& a, const torch::Tensor& b, int max_disp) {
  const int64_t h = a.size(2), w = a.size(3);
  const torch::Tensor bp = torch::constant_pad_nd(b, {max_disp, max_disp, max_disp, max_disp}, 0.0);
  std::vector<torch::Tensor> out;
  out.reserve((2 * max_disp + 1) * (2 * max_disp + 1));
  for (int dy = -max_disp; dy <= max_disp; ++dy)
    for (int dx = -max_disp; dx <= max_disp; ++dx)
      out.push_back((a * bp.narrow(2, max_disp + dy, h).narrow(3, max_disp + dx, w)).mean(1));
  return torch::stack(out, 1);
}

CalicaNetImpl::CalicaNetImpl(const NetConfig& config) : config_(config) {
  const auto& m = config.model;
  const int c0 = Channels(m.width, 64);
  rgb_stem_ = register_module("rgb_stem", Stem(3, c0));
  depth_stem_ = register_module("depth_stem", Stem(1, c0));
  const TrunkLayout layout = Trunk(m, m.share_weights && m.modality_bn);
  const int c = layout.channels;
  trunk_ = register_module("trunk", layout.blocks);
  if (!m.share_weights) depth_trunk_ = register_module("depth_trunk", Trunk(m, false).blocks);
  const int hc = m.head_channels;
  const int red = std::max(8, hc / 2);
  rgb_reduce_ = register_module("rgb_reduce", nn::Sequential(ConvBnAct(c, red, 1, 1)));
  depth_reduce_ = register_module("depth_reduce", nn::Sequential(ConvBnAct(c, red, 1, 1)));
  const int nd = (2 * m.corr_max_disp + 1) * (2 * m.corr_max_disp + 1);
  corr_act_ = register_module("corr_act", nn::PReLU(nn::PReLUOptions().num_parameters(nd)));
  int head_in = nd + 2 * red;
  if (m.corr_fine) {
    // The fine cost volume, brought to the coarse one's resolution by a
    // stride-2 convolution of the same geometry as the trunk's own
    // down-sampling (3x3, padding 1), so the two grids always agree.
    fine_blocks_ = layout.fine_blocks;
    corr_fine_act_ = register_module("corr_fine_act", nn::PReLU(nn::PReLUOptions().num_parameters(nd)));
    corr_fine_reduce_ = register_module("corr_fine_reduce", nn::Sequential(ConvBnAct(nd, red, 3, 2)));
    head_in += red;
  }
  head_ = nn::Sequential(ConvBnAct(head_in, hc, 3, 1), ConvBnAct(hc, hc, 3, 2),
                         nn::AdaptiveAvgPool2d(nn::AdaptiveAvgPool2dOptions({m.pool_h, m.pool_w})), nn::Flatten(),
                         nn::Linear(hc * m.pool_h * m.pool_w, m.fc_width), nn::PReLU());
  register_module("head", head_);
  out_intr_ = register_module("out_intr", nn::Linear(m.fc_width, 2));
  out_rot_ = register_module("out_rot", nn::Linear(m.fc_width, 4));
  out_trans_ = register_module("out_trans", nn::Linear(m.fc_width, 3));
  out_logvar_ = register_module("out_logvar", nn::Linear(m.fc_width, 4));
  // Start at "no correction" with unit variance: zero the output layers.
  torch::NoGradGuard ng;
  for (auto* l : {&out_intr_, &out_rot_, &out_trans_, &out_logvar_}) {
    (*l)->weight.mul_(0.1);
    (*l)->bias.zero_();
  }
  ApplyFreezing();
}

void CalicaNetImpl::SynchroniseBatchNorm(ProcessGroup* group) {
  for (const auto& m : modules(/*include_self=*/false))
    if (auto* block = m->as<ConvBnActImpl>()) block->set_sync(group);
}

void CalicaNetImpl::ApplyFreezing() {
  const auto& m = config_.model;
  auto freeze = [](nn::Module& mod) {
    for (auto& p : mod.parameters()) p.set_requires_grad(false);
  };
  // The shared trunk's convolutions are still trained through the other
  // branch; with modality_bn its BatchNorms of the frozen branch are frozen.
  auto freeze_trunk_bn = [&](const char* bn) {
    const std::string part = NamePart(bn);
    for (auto& p : trunk_->named_parameters())
      if (p.key().find(part) != std::string::npos) p.value().set_requires_grad(false);
  };
  if (m.freeze_rgb) {
    freeze(*rgb_stem_);
    if (!m.share_weights) freeze(*trunk_);
    else if (m.modality_bn) freeze_trunk_bn(kBatchNormName);
  }
  if (m.freeze_depth) {
    freeze(*depth_stem_);
    if (!m.share_weights) freeze(*depth_trunk_);
    else if (m.modality_bn) freeze_trunk_bn(kDepthBatchNormName);
  }
}

Outputs CalicaNetImpl::forward(const torch::Tensor& rgb, const torch::Tensor& depth) {
  const auto& m = config_.model;
  auto [fr, fr_fine] = RunTrunk(trunk_, rgb_stem_->forward(rgb), false, fine_blocks_);
  auto [fd, fd_fine] = m.share_weights ? RunTrunk(trunk_, depth_stem_->forward(depth), true, fine_blocks_)
                                       : RunTrunk(depth_trunk_, depth_stem_->forward(depth), false, fine_blocks_);
  std::vector<torch::Tensor> head_in = {corr_act_->forward(Correlation(fr, fd, m.corr_max_disp)),
                                        rgb_reduce_->forward(fr), depth_reduce_->forward(fd)};
  if (m.corr_fine)
    head_in.push_back(corr_fine_reduce_->forward(corr_fine_act_->forward(Correlation(fr_fine, fd_fine, m.corr_max_disp))));
  torch::Tensor x = head_->forward(torch::cat(head_in, 1));
  Outputs o;
  const int64_t batch = rgb.size(0);
  torch::Tensor intr = out_intr_->forward(x);
  o.f_n = intr.select(1, 0);
  o.xi_n = intr.select(1, 1);
  // Quaternion about the identity; one unit of the vector part is one label
  // range per axis (sin of half the range).
  const double s = std::sin(0.5 * config_.labels.ranges.rot_deg * M_PI / 180.0);
  torch::Tensor raw = out_rot_->forward(x) * s;
  torch::Tensor one = torch::zeros({batch, 4}, raw.options());
  one.select(1, 0).fill_(1.0);
  o.q = torch::nn::functional::normalize(one + raw, torch::nn::functional::NormalizeFuncOptions().dim(1));
  o.t_n = out_trans_->forward(x);
  o.log_var = out_logvar_->forward(x).clamp(-12.0, 6.0);
  if (!m.predicts_intrinsics()) {
    o.f_n = torch::zeros_like(o.f_n);
    o.xi_n = torch::zeros_like(o.xi_n);
  }
  if (!m.predicts_extrinsics()) {
    o.q = one;
    o.t_n = torch::zeros_like(o.t_n);
  }
  return o;
}

// ---------------------------------------------------------------------------

torch::Tensor QuaternionDistance(const torch::Tensor& a, const torch::Tensor& b) {
  // a * conj(b): w = a.b (dot), v = wb*va - wa*vb - va x vb.
  const torch::Tensor wa = a.select(1, 0).unsqueeze(1), wb = b.select(1, 0).unsqueeze(1);
  const torch::Tensor va = a.narrow(1, 1, 3), vb = b.narrow(1, 1, 3);
  const torch::Tensor w = (a * b).sum(1);
  const torch::Tensor v = wb * va - wa * vb - torch::cross(va, vb, 1);
  const torch::Tensor vn = torch::sqrt((v * v).sum(1) + 1e-12);
  return 2.0 * torch::atan2(vn, w.abs());
}

torch::Tensor GaussianNll(const torch::Tensor& e2, const torch::Tensor& log_var) {
  return 0.5 * (torch::exp(-log_var) * e2 + log_var);
}

LossTerms ComputeLoss(const Outputs& out, const Targets& target, const NetConfig& config) {
  namespace F = torch::nn::functional;
  const auto opt = F::SmoothL1LossFuncOptions().beta(config.loss.smooth_l1_beta);
  const auto& m = config.model;
  const double rot_rad = config.labels.ranges.rot_deg * M_PI / 180.0;
  LossTerms l;
  l.lf = F::smooth_l1_loss(out.f_n, target.f_n, opt);
  l.lxi = F::smooth_l1_loss(out.xi_n, target.xi_n, opt);
  const torch::Tensor angle_n = QuaternionDistance(out.q, target.q) / rot_rad;
  l.lq = angle_n.mean();
  l.lt = F::smooth_l1_loss(out.t_n, target.t_n, opt);
  // Squared errors per parameter group, detached: the NLL trains the
  // log-variance head only, the regressors follow the paper's loss.
  const torch::Tensor e2 = torch::stack({(out.f_n - target.f_n).square(), (out.xi_n - target.xi_n).square(),
                                         angle_n.square(), (out.t_n - target.t_n).square().mean(1)},
                                        1)
                               .detach();
  const torch::Tensor active = torch::tensor({m.predicts_intrinsics() ? 1.0f : 0.0f, m.predicts_intrinsics() ? 1.0f : 0.0f,
                                              m.predicts_extrinsics() ? 1.0f : 0.0f, m.predicts_extrinsics() ? 1.0f : 0.0f},
                                             out.log_var.options());
  l.nll = (GaussianNll(e2, out.log_var) * active).sum(1).mean();
  const double wi = m.predicts_intrinsics() ? 1.0 : 0.0, we = m.predicts_extrinsics() ? 1.0 : 0.0;
  l.total = wi * (config.loss.lf * l.lf + config.loss.lxi * l.lxi) + we * (config.loss.lq * l.lq + config.loss.lt * l.lt) +
            config.loss.nll * l.nll;
  return l;
}

}  // namespace calica::net
