#include "calica/net/augment.h"

#include <cmath>

#include "core/random.h"

namespace calica::net {
namespace {

// Separable Gaussian blur of [C, H, W] with replicated borders.
torch::Tensor GaussianBlur(const torch::Tensor& x, double sigma) {
  const int r = std::max(1, static_cast<int>(std::ceil(2.5 * sigma)));
  torch::Tensor k = torch::arange(-r, r + 1, x.options()).square().mul(-0.5 / (sigma * sigma)).exp();
  k = k / k.sum();
  const int64_t c = x.size(0);
  namespace F = torch::nn::functional;
  torch::Tensor y = F::pad(x.unsqueeze(0), F::PadFuncOptions({r, r, r, r}).mode(torch::kReplicate));
  y = F::conv2d(y, k.view({1, 1, 1, -1}).expand({c, 1, 1, 2 * r + 1}).contiguous(), F::Conv2dFuncOptions().groups(c));
  y = F::conv2d(y, k.view({1, 1, -1, 1}).expand({c, 1, 2 * r + 1, 1}).contiguous(), F::Conv2dFuncOptions().groups(c));
  return y.squeeze(0);
}

}  // namespace

torch::Tensor ApplyCameraRealism(const torch::Tensor& rgb, const torch::Tensor& valid, const NetCameraRealismConfig& c,
                                 uint64_t key) {
  if (c.blur_px == 0 && c.vignetting == 0 && c.gamma == 0 && c.colour == 0 && c.noise == 0) return rgb;
  // Its own stream, so that the draws below do not depend on the fraction.
  if (c.fraction < 1 && !(RandomStream(key, 0, 0, "camera-realism-fraction").Uniform(0, 1) < c.fraction)) return rgb;
  RandomStream rs(key, 0, 0, "camera-realism");
  const double blur = rs.Uniform(0, c.blur_px), vig = rs.Uniform(0, c.vignetting);
  const double gamma = std::exp(rs.Uniform(-c.gamma, c.gamma)), noise = rs.Uniform(0, c.noise);
  double gain[3];
  for (double& g : gain) g = rs.Uniform(1 - c.colour, 1 + c.colour);
  const uint64_t noise_seed = rs.NextU64();

  torch::Tensor img = rgb * kRgbStd + kRgbMean;
  if (blur > 0.05) {
    // Blur the valid area only: outside (0 in normalised units) would bleed
    // grey into the border; normalised convolution keeps the border's shape.
    const torch::Tensor w = GaussianBlur(valid, blur);
    img = GaussianBlur(img * valid, blur) / w.clamp_min(1e-6);
  }
  const int64_t h = img.size(1), wd = img.size(2);
  if (vig > 0) {
    const torch::Tensor v = torch::arange(h, img.options()).sub(0.5 * (h - 1)).view({h, 1});
    const torch::Tensor u = torch::arange(wd, img.options()).sub(0.5 * (wd - 1)).view({1, wd});
    const double half_diag2 = 0.25 * (static_cast<double>(h - 1) * (h - 1) + static_cast<double>(wd - 1) * (wd - 1));
    img = img * (1.0 - vig * (u.square() + v.square()) / half_diag2);
  }
  img = img.clamp(0.0, 1.0).pow(gamma);
  img = img * torch::tensor({gain[0], gain[1], gain[2]}, img.options()).view({3, 1, 1});
  if (noise > 0) {
    at::Generator gen = at::detail::createCPUGenerator(noise_seed);
    img = img + noise * torch::randn(img.sizes(), gen, img.options());
  }
  img = img.clamp(0.0, 1.0);
  return (img - kRgbMean) / kRgbStd * valid;
}

}  // namespace calica::net
