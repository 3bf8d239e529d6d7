// USM camera model against an independent implementation (cv::omnidir) and
// against automatic differentiation (ceres::Jet).
#include "core/camera_models.h"

#include <ceres/jet.h>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/core.hpp>

#include "core/random.h"

namespace calica {
namespace {

struct Sample {
  std::array<double, 8> params;  // f cx cy xi k1 k2 p1 p2
  Eigen::Vector3d point;
};

// Random parameters: f in [200, 1500] px, principal point anywhere in a
// 1242x375-ish frame, xi in [0, 1.5], radtan as in real lenses (|k1| <= 0.3).
std::array<double, 8> RandomParams(RandomStream& rng, bool with_distortion) {
  std::array<double, 8> p{};
  p[0] = rng.Uniform(200, 1500);
  p[1] = rng.Uniform(400, 800);
  p[2] = rng.Uniform(100, 300);
  p[3] = rng.Uniform(0, 1.5);
  if (with_distortion) {
    p[4] = rng.Uniform(-0.3, 0.3);
    p[5] = rng.Uniform(-0.1, 0.1);
    p[6] = rng.Uniform(-0.01, 0.01);
    p[7] = rng.Uniform(-0.01, 0.01);
  }
  return p;
}

// A random point in the projectable region whose undistorted normalised
// coordinate satisfies |m| <= 2 (a ~126 deg field of view for a pinhole, far
// wider with xi > 0). Beyond that the radtan polynomial is outside any real
// lens' calibrated range and pixel values grow like r^5.
Eigen::Vector3d RandomPoint(RandomStream& rng, double xi) {
  for (;;) {
    Eigen::Vector3d dir(rng.Normal(), rng.Normal(), rng.Normal());
    dir.normalize();
    if (!UsmModel::IsProjectable(xi, dir.data())) continue;
    const double den = dir.z() + xi;
    if (den < 1e-3 || std::hypot(dir.x(), dir.y()) / den > 2.0) continue;
    return dir * rng.Uniform(0.5, 80.0);
  }
}

std::vector<Sample> MakeSamples(int n, bool with_distortion, uint64_t seed) {
  RandomStream rng(seed, 0, 0, "camera_test");
  std::vector<Sample> out;
  for (int i = 0; i < n; ++i) {
    Sample s;
    s.params = RandomParams(rng, with_distortion);
    s.point = RandomPoint(rng, s.params[3]);
    out.push_back(s);
  }
  return out;
}

cv::Vec2d OmnidirProject(const std::array<double, 8>& p, const Eigen::Vector3d& x) {
  cv::Mat object(1, 1, CV_64FC3);
  object.at<cv::Vec3d>(0, 0) = cv::Vec3d(x.x(), x.y(), x.z());
  const cv::Matx33d K(p[0], 0, p[1], 0, p[0], p[2], 0, 0, 1);
  const cv::Matx14d D(p[4], p[5], p[6], p[7]);
  cv::Mat image;
  cv::omnidir::projectPoints(object, image, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, p[3], D);
  return image.at<cv::Vec2d>(0, 0);
}

class UsmVsOmnidir : public ::testing::TestWithParam<bool> {};

TEST_P(UsmVsOmnidir, ProjectMatchesOpenCV) {
  const auto samples = MakeSamples(10000, GetParam(), 1);
  double max_err = 0;
  for (const auto& s : samples) {
    const auto uv = ImgFromCam(CameraModelId::kUsm, s.params.data(), s.point);
    ASSERT_TRUE(uv.has_value());
    const cv::Vec2d ref = OmnidirProject(s.params, s.point);
    max_err = std::max(max_err, std::hypot(uv->x() - ref[0], uv->y() - ref[1]));
  }
  // Two double-precision evaluations of the same formula in a different
  // order: pixel values up to ~1e4 leave ~1e-12 px of rounding; 1e-6 px is the
  // issue's bound.
  EXPECT_LT(max_err, 1e-6);
}

TEST_P(UsmVsOmnidir, RoundTripRecoversRay) {
  const auto samples = MakeSamples(10000, GetParam(), 2);
  int valid = 0, considered = 0;
  double max_angle = 0, max_px = 0;
  for (const auto& s : samples) {
    const auto uv = ImgFromCam(CameraModelId::kUsm, s.params.data(), s.point);
    ASSERT_TRUE(uv.has_value());
    // Near and beyond the radtan fold the map is not injective and pixel ->
    // ray is ill-conditioned (angle error ~ pixel error / slope): skip points
    // whose radial slope 1 + 3 k1 r^2 + 5 k2 r^4 is below 0.2, i.e. outside
    // the region a real lens calibration covers.
    const double den = s.point.z() + s.params[3] * s.point.norm();
    const double r2 = (s.point.x() * s.point.x() + s.point.y() * s.point.y()) / (den * den);
    if (1 + 3 * s.params[4] * r2 + 5 * s.params[5] * r2 * r2 < 0.2) continue;
    ++considered;
    const auto ray = CamFromImg(CameraModelId::kUsm, s.params.data(), *uv);
    ASSERT_TRUE(ray.has_value()) << "r2=" << r2;
    ++valid;
    const Eigen::Vector3d dir = s.point.normalized();
    max_angle = std::max(max_angle, std::atan2(dir.cross(*ray).norm(), dir.dot(*ray)));
    const auto uv2 = ImgFromCam(CameraModelId::kUsm, s.params.data(), *ray);
    ASSERT_TRUE(uv2.has_value());
    max_px = std::max(max_px, (*uv2 - *uv).norm());
  }
  // Without distortion every sample is well-conditioned; with it most are.
  EXPECT_EQ(valid, considered);
  if (!GetParam()) {
    EXPECT_EQ(valid, 10000);
  }
  EXPECT_GT(valid, 8500);  // measured: 8955 of 10000 with radtan (seed 2)
  EXPECT_LT(max_angle, 1e-9);
  EXPECT_LT(max_px, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Core, UsmVsOmnidir, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "WithRadtan" : "NoDistortion"; });

TEST(UsmModel, RejectsPointsOutsideValidRegion) {
  RandomStream rng(3, 0, 0, "invalid");
  int rejected = 0;
  for (int i = 0; i < 10000; ++i) {
    auto p = RandomParams(rng, i % 2 == 0);
    const double xi = p[3];
    const double w = xi <= 1 ? xi : 1 / xi;
    // Points strictly behind the valid cone z > -w d.
    Eigen::Vector3d dir(rng.Normal(), rng.Normal(), rng.Normal());
    dir.normalize();
    if (dir.z() > -w - 1e-9) {
      // Push the direction behind the boundary.
      const double rho = std::sqrt(std::max(0.0, 1 - std::pow(w + 0.01, 2)));
      const double az = std::atan2(dir.y(), dir.x());
      dir = Eigen::Vector3d(rho * std::cos(az), rho * std::sin(az), -(w + 0.01));
      if (w + 0.01 > 1) continue;
    }
    EXPECT_FALSE(ImgFromCam(CameraModelId::kUsm, p.data(), dir * 10.0).has_value()) << "xi=" << xi;
    ++rejected;
  }
  EXPECT_GT(rejected, 9000);
}

TEST(UsmModel, RejectsPixelsOutsideUnprojectableDisc) {
  // For xi > 1, pixels with r^2 > 1 / (xi^2 - 1) have no pre-image.
  const std::array<double, 8> p = {500, 600, 200, 1.4, 0, 0, 0, 0};
  const double rmax = std::sqrt(1.0 / (1.4 * 1.4 - 1.0));
  EXPECT_TRUE(CamFromImg(CameraModelId::kUsm, p.data(), Eigen::Vector2d(600 + 500 * rmax * 0.99, 200)).has_value());
  EXPECT_FALSE(CamFromImg(CameraModelId::kUsm, p.data(), Eigen::Vector2d(600 + 500 * rmax * 1.01, 200)).has_value());
}

TEST(UsmModel, NeverReturnsNaN) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::array<double, 8> good = {700, 600, 180, 0.8, 0.1, 0.01, 0.001, 0.001};
  const Eigen::Vector3d points[] = {{0, 0, 0}, {nan, 0, 1}, {inf, 0, 1}, {0, 0, -1}, {1e300, 1e300, 1e300}, {1e-300, 0, 0}};
  for (const auto& x : points) {
    const auto uv = ImgFromCam(CameraModelId::kUsm, good.data(), x);
    if (uv) {
      EXPECT_TRUE(uv->allFinite());
    }
    const auto jac = ImgFromCamWithJacobians(CameraModelId::kUsm, good.data(), x);
    if (jac) {
      EXPECT_TRUE(jac->d_point.allFinite() && jac->d_params.allFinite());
    }
  }
  const Eigen::Vector2d pixels[] = {{nan, 0}, {inf, 1}, {1e300, -1e300}, {600, 180}};
  for (const auto& uv : pixels) {
    const auto ray = CamFromImg(CameraModelId::kUsm, good.data(), uv);
    if (ray) {
      EXPECT_TRUE(ray->allFinite());
    }
  }
  std::array<double, 8> bad = good;
  bad[0] = nan;
  EXPECT_FALSE(ImgFromCam(CameraModelId::kUsm, bad.data(), Eigen::Vector3d(0, 0, 1)).has_value());
  bad[0] = 0;
  EXPECT_FALSE(CamFromImg(CameraModelId::kUsm, bad.data(), Eigen::Vector2d(1, 1)).has_value());
}

TEST(PinholeModel, IsUsmWithZeroXi) {
  RandomStream rng(4, 0, 0, "pinhole");
  for (int i = 0; i < 1000; ++i) {
    const std::array<double, 3> pin = {rng.Uniform(200, 1500), rng.Uniform(400, 800), rng.Uniform(100, 300)};
    const std::array<double, 8> usm = {pin[0], pin[1], pin[2], 0, 0, 0, 0, 0};
    const Eigen::Vector3d x = RandomPoint(rng, 0.0);
    const auto a = ImgFromCam(CameraModelId::kPinhole, pin.data(), x);
    const auto b = ImgFromCam(CameraModelId::kUsm, usm.data(), x);
    ASSERT_TRUE(a && b);
    EXPECT_LT((*a - *b).norm(), 1e-9);
  }
}

// Analytic Jacobians against forward-mode autodiff of the templated Project.
TEST(UsmModel, JacobiansMatchJetAutodiff) {
  using Jet = ceres::Jet<double, 11>;  // 3 point + 8 params
  const auto samples = MakeSamples(2000, true, 5);
  double max_rel = 0;
  for (const auto& s : samples) {
    const auto jac = ImgFromCamWithJacobians(CameraModelId::kUsm, s.params.data(), s.point);
    ASSERT_TRUE(jac.has_value());
    Jet point[3], params[8], uv[2];
    for (int i = 0; i < 3; ++i) point[i] = Jet(s.point[i], i);
    for (int i = 0; i < 8; ++i) params[i] = Jet(s.params[i], 3 + i);
    ASSERT_TRUE(UsmModel::Project(params, point, uv));
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c) {
        const double ref = uv[r].v[c];
        max_rel = std::max(max_rel, std::abs(jac->d_point(r, c) - ref) / std::max(1.0, std::abs(ref)));
      }
      for (int c = 0; c < 8; ++c) {
        const double ref = uv[r].v[3 + c];
        max_rel = std::max(max_rel, std::abs(jac->d_params(r, c) - ref) / std::max(1.0, std::abs(ref)));
      }
    }
  }
  // Both are exact derivatives evaluated in double; they differ only by
  // rounding (entries up to ~1e5 px per unit), so 1e-9 relative is ample.
  EXPECT_LT(max_rel, 1e-9);
}

TEST(PinholeModel, JacobiansMatchJetAutodiff) {
  using Jet = ceres::Jet<double, 6>;
  RandomStream rng(6, 0, 0, "pinhole_jac");
  for (int i = 0; i < 1000; ++i) {
    const std::array<double, 3> p = {rng.Uniform(200, 1500), rng.Uniform(400, 800), rng.Uniform(100, 300)};
    const Eigen::Vector3d x = RandomPoint(rng, 0.0);
    const auto jac = ImgFromCamWithJacobians(CameraModelId::kPinhole, p.data(), x);
    ASSERT_TRUE(jac.has_value());
    Jet point[3], params[3], uv[2];
    for (int k = 0; k < 3; ++k) point[k] = Jet(x[k], k);
    for (int k = 0; k < 3; ++k) params[k] = Jet(p[k], 3 + k);
    ASSERT_TRUE(PinholeModel::Project(params, point, uv));
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(jac->d_point(r, c), uv[r].v[c], 1e-9 * std::max(1.0, std::abs(uv[r].v[c])));
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(jac->d_params(r, c), uv[r].v[3 + c], 1e-9 * std::max(1.0, std::abs(uv[r].v[3 + c])));
    }
  }
}

TEST(CameraModelTable, NamesRoundTrip) {
  for (auto id : {CameraModelId::kPinhole, CameraModelId::kUsm}) {
    EXPECT_EQ(CameraModelFromName(CameraModelName(id)), id);
  }
  EXPECT_FALSE(CameraModelFromName("FISHEYE").has_value());
  EXPECT_EQ(CameraModelNumParams(CameraModelId::kUsm), 8);
}

}  // namespace
}  // namespace calica
