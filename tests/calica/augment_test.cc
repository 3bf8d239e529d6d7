// Camera realism (calica/net/augment.h) against independent references:
// OpenCV's Gaussian blur, the analytic gamma and vignetting gains, the
// configured noise level; identity when off; a function of the label key.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "calica/net/augment.h"
#include "core/random.h"

namespace calica::net {
namespace {

torch::Tensor Normalise(const torch::Tensor& grey01) { return (grey01 - kRgbMean) / kRgbStd; }
torch::Tensor Grey01(const torch::Tensor& rgb) { return rgb * kRgbStd + kRgbMean; }

torch::Tensor RandomImage(int h, int w, uint64_t seed) {
  RandomStream rs(seed, 0, 0, "augment-test");
  torch::Tensor x = torch::empty({3, h, w});
  auto a = x.accessor<float, 3>();
  for (int c = 0; c < 3; ++c)
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) a[c][v][u] = static_cast<float>(rs.Uniform(0.1, 0.9));
  return x;
}

TEST(CameraRealism, OffIsTheIdentityAndDrawsFollowTheKey) {
  const torch::Tensor img = Normalise(RandomImage(24, 40, 1)), valid = torch::ones({1, 24, 40});
  EXPECT_TRUE(torch::equal(ApplyCameraRealism(img, valid, NetCameraRealismConfig{}, 3), img));
  NetCameraRealismConfig c;
  c.blur_px = 1.0;
  c.noise = 0.05;
  c.gamma = 0.3;
  EXPECT_TRUE(torch::equal(ApplyCameraRealism(img, valid, c, 3), ApplyCameraRealism(img, valid, c, 3)));
  EXPECT_FALSE(torch::equal(ApplyCameraRealism(img, valid, c, 3), ApplyCameraRealism(img, valid, c, 4)));
}

// fraction: that share of the keys is augmented, the rest is the render as
// is; an augmented key gets the same image as with fraction 1 (the draws
// do not depend on it). 400 keys at 0.5: 200 +- 10 (binomial sigma) within
// 4 sigma.
TEST(CameraRealism, FractionPicksTheAugmentedLabels) {
  const torch::Tensor img = Normalise(RandomImage(12, 20, 2)), valid = torch::ones({1, 12, 20});
  NetCameraRealismConfig all;
  all.gamma = 0.5;
  all.colour = 0.2;
  NetCameraRealismConfig half = all, none = all;
  half.fraction = 0.5;
  none.fraction = 0.0;
  int augmented = 0;
  for (uint64_t key = 0; key < 400; ++key) {
    const torch::Tensor h = ApplyCameraRealism(img, valid, half, key);
    EXPECT_TRUE(torch::equal(ApplyCameraRealism(img, valid, none, key), img));
    if (torch::equal(h, img)) continue;
    ++augmented;
    EXPECT_TRUE(torch::equal(h, ApplyCameraRealism(img, valid, all, key))) << key;
  }
  EXPECT_GE(augmented, 160);
  EXPECT_LE(augmented, 240);
}

// The blur is OpenCV's GaussianBlur with the same sigma (its kernel radius
// ceil(2.5 sigma), replicated borders) to float rounding (1e-5 of grey).
TEST(CameraRealism, BlurIsOpenCvsGaussian) {
  const int h = 30, w = 50;
  const torch::Tensor grey = RandomImage(h, w, 2), valid = torch::ones({1, h, w});
  NetCameraRealismConfig c;
  c.blur_px = 2.0;
  int checked = 0;
  for (uint64_t key = 0; key < 3; ++key) {
    // The key's draw: the first uniform of the stream scaled to [0, blur_px].
    const double sigma = RandomStream(key, 0, 0, "camera-realism").Uniform(0, c.blur_px);
    if (sigma <= 0.05) continue;
    ++checked;
    const torch::Tensor out = Grey01(ApplyCameraRealism(Normalise(grey), valid, c, key));
    const int r = std::max(1, static_cast<int>(std::ceil(2.5 * sigma)));
    for (int ch = 0; ch < 3; ++ch) {
      cv::Mat src(h, w, CV_32F, grey[ch].contiguous().data_ptr<float>()), ref;
      cv::GaussianBlur(src.clone(), ref, cv::Size(2 * r + 1, 2 * r + 1), sigma, sigma, cv::BORDER_REPLICATE);
      for (int v = 0; v < h; v += 3)
        for (int u = 0; u < w; u += 3) EXPECT_NEAR(out[ch][v][u].item<float>(), ref.at<float>(v, u), 1e-5) << sigma;
    }
  }
  EXPECT_GE(checked, 2);
}

// Gamma and vignetting on a constant image: out = (g (1 - v r^2))^gamma at
// each pixel (r over the half diagonal: 1 at the corners, 0 at the centre),
// with v and gamma the key's draws (recomputed here from the stream).
TEST(CameraRealism, GammaAndVignettingAreTheAnalyticGains) {
  const int h = 21, w = 41;
  const torch::Tensor grey = torch::full({3, h, w}, 0.6f), valid = torch::ones({1, h, w});
  NetCameraRealismConfig c;
  c.vignetting = 0.5;
  c.gamma = 0.4;
  for (uint64_t key = 0; key < 4; ++key) {
    RandomStream rs(key, 0, 0, "camera-realism");
    rs.Uniform();  // blur
    const double v = rs.Uniform(0, c.vignetting), gamma = std::exp(rs.Uniform(-c.gamma, c.gamma));
    const torch::Tensor out = Grey01(ApplyCameraRealism(Normalise(grey), valid, c, key));
    EXPECT_NEAR(out[1][10][20].item<float>(), std::pow(0.6, gamma), 2e-6);
    EXPECT_NEAR(out[1][0][0].item<float>(), std::pow(0.6 * (1 - v), gamma), 2e-6);
    EXPECT_NEAR(out[2][20][40].item<float>(), std::pow(0.6 * (1 - v), gamma), 2e-6);
  }
}

// Noise: the residual's standard deviation is the key's draw (over 3 x 80 x
// 120 samples its estimate is within 1 % at 1 sigma; 5 % allowed); the image
// outside the valid area stays 0.
TEST(CameraRealism, NoiseHasTheDrawnSigmaAndKeepsTheInvalidArea) {
  const int h = 80, w = 120;
  const torch::Tensor grey = torch::full({3, h, w}, 0.5f);
  torch::Tensor valid = torch::ones({1, h, w});
  valid.index_put_({0, torch::indexing::Slice(0, 5)}, 0.0);
  NetCameraRealismConfig c;
  c.noise = 0.05;
  for (uint64_t key = 0; key < 3; ++key) {
    RandomStream rs(key, 0, 0, "camera-realism");
    for (int i = 0; i < 3; ++i) rs.Uniform();  // blur, vignetting, gamma
    const double sigma = rs.Uniform(0, c.noise);
    const torch::Tensor out = ApplyCameraRealism(Normalise(grey) * valid, valid, c, key);
    EXPECT_EQ(out.index({torch::indexing::Slice(), torch::indexing::Slice(0, 5)}).abs().max().item<float>(), 0.0f);
    const torch::Tensor inner = Grey01(out).index({torch::indexing::Slice(), torch::indexing::Slice(5, h)}) - 0.5;
    EXPECT_NEAR(inner.std().item<double>(), sigma, 0.05 * sigma + 1e-4) << "key " << key;
  }
}

}  // namespace
}  // namespace calica::net
