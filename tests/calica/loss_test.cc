// Loss terms (calica/net/net.h): autograd gradients against central finite
// differences in double precision, and values against core's geometry.
#include <gtest/gtest.h>

#include "calica/net/net.h"
#include "core/error.h"
#include "core/random.h"

namespace calica::net {
namespace {

torch::Tensor RandomQuaternions(int n, double max_angle, uint64_t seed) {
  RandomStream rs(seed, 0, 0, "quat");
  torch::Tensor q = torch::empty({n, 4}, torch::kDouble);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d axis(rs.Normal(), rs.Normal(), rs.Normal());
    const Eigen::Quaterniond e = QuaternionFromRotationVector(axis.normalized() * rs.Uniform(0, max_angle));
    q[i][0] = e.w();
    q[i][1] = e.x();
    q[i][2] = e.y();
    q[i][3] = e.z();
  }
  return q;
}

// Central differences with step h on every input element; the truncation
// error is O(h^2 f''') ~ 1e-12 and round-off O(eps f / h) ~ 1e-10 for h = 1e-6,
// so 1e-6 absolute + 1e-5 relative is a bound with a wide margin yet fails
// for any wrong factor or sign.
void ExpectGradMatchesFd(const std::function<torch::Tensor(const torch::Tensor&)>& fn, torch::Tensor x) {
  x = x.clone().set_requires_grad(true);
  const torch::Tensor y = fn(x).sum();
  const torch::Tensor g = torch::autograd::grad({y}, {x})[0];
  const double h = 1e-6;
  torch::NoGradGuard ng;
  auto flat = x.detach().clone().reshape({-1});
  for (int64_t i = 0; i < flat.numel(); ++i) {
    torch::Tensor xp = flat.clone(), xm = flat.clone();
    xp[i] += h;
    xm[i] -= h;
    const double fd = (fn(xp.reshape(x.sizes())).sum().item<double>() - fn(xm.reshape(x.sizes())).sum().item<double>()) / (2 * h);
    const double ad = g.reshape({-1})[i].item<double>();
    EXPECT_NEAR(ad, fd, 1e-6 + 1e-5 * std::abs(fd)) << "element " << i;
  }
}

TEST(Loss, QuaternionDistanceIsGeodesicAngle) {
  const torch::Tensor a = RandomQuaternions(50, 0.2, 1), b = RandomQuaternions(50, 0.2, 2);
  const torch::Tensor d = QuaternionDistance(a, b);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Quaterniond qa(a[i][0].item<double>(), a[i][1].item<double>(), a[i][2].item<double>(), a[i][3].item<double>());
    const Eigen::Quaterniond qb(b[i][0].item<double>(), b[i][1].item<double>(), b[i][2].item<double>(), b[i][3].item<double>());
    EXPECT_NEAR(d[i].item<double>(), RotationAngle(qa * qb.conjugate()), 1e-9);
    // Sign invariance: q and -q are the same rotation.
    EXPECT_NEAR(QuaternionDistance(a.narrow(0, i, 1), -b.narrow(0, i, 1)).item<double>(), d[i].item<double>(), 1e-12);
  }
}

TEST(Loss, QuaternionDistanceGradient) {
  // Label-sized angles (<= 3.5 deg) and tiny ones (drift: 1e-3 rad).
  for (double max_angle : {0.06, 1e-3}) {
    const torch::Tensor b = RandomQuaternions(6, max_angle, 4);
    ExpectGradMatchesFd([&](const torch::Tensor& a) { return QuaternionDistance(a, b); }, RandomQuaternions(6, max_angle, 3));
  }
}

TEST(Loss, GaussianNllGradientAndMinimum) {
  const torch::Tensor e2 = torch::tensor({0.01, 0.3, 2.0, 1e-4}, torch::kDouble);
  const torch::Tensor s = torch::tensor({-1.0, 0.5, 0.0, -6.0}, torch::kDouble);
  ExpectGradMatchesFd([&](const torch::Tensor& x) { return GaussianNll(e2, x); }, s);
  ExpectGradMatchesFd([&](const torch::Tensor& x) { return GaussianNll(x, s); }, e2);
  // d/ds = 0.5 (1 - e2 exp(-s)) vanishes at s = log(e2): the head learns the
  // log of the squared error.
  const torch::Tensor at = torch::log(e2).set_requires_grad(true);
  const torch::Tensor g = torch::autograd::grad({GaussianNll(e2, at).sum()}, {at})[0];
  EXPECT_LT(g.abs().max().item<double>(), 1e-12);
}

TEST(Loss, TotalLossGradient) {
  NetConfig config;
  const int n = 4;
  Targets t;
  t.f_n = torch::tensor({0.3, -0.5, 0.9, 0.0}, torch::kDouble);
  t.xi_n = torch::tensor({0.1, 0.7, -0.2, 0.4}, torch::kDouble);
  t.q = RandomQuaternions(n, 0.05, 7);
  t.t_n = torch::linspace(-0.8, 0.8, n * 3, torch::kDouble).reshape({n, 3});
  // Inputs packed in one vector: f, xi (4 + 4), q (16), t (12), log_var (16).
  RandomStream rs(9, 0, 0, "x");
  torch::Tensor x = torch::empty({52}, torch::kDouble);
  for (int i = 0; i < 52; ++i) x[i] = rs.Uniform(-0.9, 0.9);
  for (int i = 0; i < n; ++i) x[8 + 4 * i] = 1.0;  // quaternions near identity
  auto fn = [&](const torch::Tensor& v) {
    Outputs o;
    o.f_n = v.narrow(0, 0, 4);
    o.xi_n = v.narrow(0, 4, 4);
    o.q = torch::nn::functional::normalize(v.narrow(0, 8, 16).reshape({n, 4}), torch::nn::functional::NormalizeFuncOptions().dim(1));
    o.t_n = v.narrow(0, 24, 12).reshape({n, 3});
    o.log_var = v.narrow(0, 36, 16).reshape({n, 4});
    return ComputeLoss(o, t, config).total;
  };
  // The NLL sees the squared errors detached (it trains the log-variance
  // head only), so check the regression part with nll = 0 over every input,
  // then the NLL part over the log-variances.
  config.loss.nll = 0.0;
  ExpectGradMatchesFd(fn, x);
  config.loss.nll = 1.0;
  const torch::Tensor fixed = x.clone();
  ExpectGradMatchesFd([&](const torch::Tensor& lv) { return fn(torch::cat({fixed.narrow(0, 0, 36), lv})); }, x.narrow(0, 36, 16));
}

TEST(Loss, ConfigRejectsLqBelowLt) {
  EXPECT_THROW(ParseNetConfig("loss: {lq: 0.5, lt: 1.0}\n", "test.yaml"), ConfigError);
  EXPECT_THROW(ParseNetConfig("model: {resnet_depth: 19}\n", "test.yaml"), ConfigError);
  EXPECT_THROW(ParseNetConfig("model: {widht: 1}\n", "test.yaml"), ConfigError);  // typo: unknown key
  EXPECT_NO_THROW(ParseNetConfig("loss: {lq: 1.0, lt: 1.0}\n", "test.yaml"));
}

}  // namespace
}  // namespace calica::net
