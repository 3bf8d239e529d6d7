// The USM's own validity rules and robustness, the table's names, and
// Kannala-Brandt's fold. Every model's projection, round trip, Jacobians and
// boundary: camera_model_harness_test.cc.
#include "core/camera_models.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/random.h"
#include "core/units.h"

namespace calica {
namespace {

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

// PINHOLE_RADTAN without distortion is the USM with xi = 0 (both the
// plain pinhole u = f x / z + cx): the same formula, so equal to rounding.
TEST(PinholeRadtanModel, WithoutDistortionIsUsmWithZeroXi) {
  RandomStream rng(4, 0, 0, "pinhole");
  for (int i = 0; i < 1000; ++i) {
    const std::array<double, 7> pin = {rng.Uniform(200, 1500), rng.Uniform(400, 800), rng.Uniform(100, 300), 0, 0, 0, 0};
    const std::array<double, 8> usm = {pin[0], pin[1], pin[2], 0, 0, 0, 0, 0};
    const Eigen::Vector3d x = RandomPoint(rng, 0.0);
    const auto a = ImgFromCam(CameraModelId::kPinholeRadtan, pin.data(), x);
    const auto b = ImgFromCam(CameraModelId::kUsm, usm.data(), x);
    ASSERT_TRUE(a && b);
    EXPECT_LT((*a - *b).norm(), 1e-9);
    EXPECT_NEAR(a->x(), pin[0] * x.x() / x.z() + pin[1], 1e-9);
  }
}

TEST(CameraModelTable, NamesRoundTrip) {
  const std::vector<CameraModelId> all = AllCameraModels();
  ASSERT_EQ(all.size(), 3u);
  for (auto id : all) {
    EXPECT_TRUE(IsKnownCameraModel(id));
    EXPECT_EQ(CameraModelFromName(CameraModelName(id)), id);
  }
  EXPECT_FALSE(CameraModelFromName("FISHEYE").has_value());
  EXPECT_FALSE(IsKnownCameraModel(static_cast<CameraModelId>(99)));
  EXPECT_EQ(CameraModelNumParams(static_cast<CameraModelId>(99)), 0);
  EXPECT_EQ(CameraModelNumParams(CameraModelId::kUsm), 8);
  EXPECT_EQ(CameraModelNames(), "USM, PINHOLE_RADTAN, KANNALA_BRANDT");
}

// Kannala-Brandt's theta_max is the first zero of d theta_d / d theta in
// (0, pi]: closed forms for one- and two-term lenses.
TEST(KannalaBrandtModel, MaxThetaIsTheFirstFold) {
  const double none[4] = {0.01, 0.001, 0, 0};
  EXPECT_EQ(KannalaBrandtMaxTheta(none), kPi);
  const double k1[4] = {-0.05, 0, 0, 0};  // 1 - 0.15 t^2
  EXPECT_NEAR(KannalaBrandtMaxTheta(k1), std::sqrt(1 / 0.15), 1e-12);
  const double k12[4] = {0.01, -0.01, 0, 0};  // 1 + 0.03 s - 0.05 s^2, s = t^2
  EXPECT_NEAR(KannalaBrandtMaxTheta(k12), std::sqrt((0.03 + std::sqrt(0.0009 + 0.2)) / 0.1), 1e-12);
  const double late[4] = {-0.001, 0, 0, 0};  // fold at 18 rad: none within pi
  EXPECT_EQ(KannalaBrandtMaxTheta(late), kPi);
  // p(s) = 1 + 3 k1 s + 5 k2 s^2 = (1 - s / 2)(1 - s / 3) (k1 = -5/18,
  // k2 = 1/30) dips below 0 on (2, 3) only: the first root counts.
  const double dip[4] = {-5.0 / 18, 1.0 / 30, 0, 0};
  EXPECT_NEAR(KannalaBrandtMaxTheta(dip), std::sqrt(2.0), 1e-12);
}

}  // namespace
}  // namespace calica
