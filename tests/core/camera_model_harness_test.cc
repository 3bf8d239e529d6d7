// One typed harness run for every model of the camera-model table:
// projection against OpenCV's implementation of the same model, the round
// trip CamFromImg(ImgFromCam(X)) over the valid region, the analytic
// Jacobians against ceres::Jet autodiff of the templated Project, and the
// validity region's boundary on both sides (point and pixel).
//
// A new model adds its ModelTraits specialisation and its name to
// AllModels (core/camera_models.h, "Adding a camera model").
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "core/camera_models.h"
#include "core/random.h"
#include "core/units.h"

namespace calica {
namespace {

// Unit direction at polar angle `polar` from +z and azimuth `az`.
Eigen::Vector3d Direction(double polar, double az) {
  return Eigen::Vector3d(std::sin(polar) * std::cos(az), std::sin(polar) * std::sin(az), std::cos(polar));
}

CameraParams Zeros() { return CameraParams{}; }

// Per model: parameter and point samplers, OpenCV's projection of the
// model, and the valid region's boundary.
//   RandomParams: f in [200, 1500] px, the principal point in a 1242 x 375
//     frame, distortion of real lenses (or none).
//   RandomPoint: a point in the valid region where the model is
//     well-conditioned (radial slope d r_d / d r >= 0.2), 0.5-80 m away.
//   OpenCv: nullopt where OpenCV's formula does not apply (e.g. z <= 0).
//   MaxPolar: the polar angle bounding projection (pi: none).
//   MaxImageRadius: the normalised distorted radius |m'| bounding
//     unprojection for radial-only distortion (+inf: none).
//   BoundaryParams: lenses whose boundaries the validity test walks.
template <typename Model>
struct ModelTraits;

double RadtanRadius(double k1, double k2, double r) { return r * (1 + k1 * r * r + k2 * r * r * r * r); }
double RadtanSlope(double k1, double k2, double r) { return 1 + 3 * k1 * r * r + 5 * k2 * r * r * r * r; }

void RandomPrincipal(RandomStream& rng, CameraParams* p) {
  (*p)[0] = rng.Uniform(200, 1500);
  (*p)[1] = rng.Uniform(400, 800);
  (*p)[2] = rng.Uniform(100, 300);
}

template <>
struct ModelTraits<UsmModel> {
  static CameraParams RandomParams(RandomStream& rng, bool distortion) {
    CameraParams p = Zeros();
    RandomPrincipal(rng, &p);
    p[3] = rng.Uniform(0, 1.5);
    if (distortion) p = {p[0], p[1], p[2], p[3], rng.Uniform(-0.3, 0.3), rng.Uniform(-0.1, 0.1), rng.Uniform(-0.01, 0.01), rng.Uniform(-0.01, 0.01)};
    return p;
  }
  static Eigen::Vector3d RandomPoint(RandomStream& rng, const CameraParams& p) {
    for (;;) {
      const Eigen::Vector3d dir = Direction(std::acos(rng.Uniform(-1, 1)), rng.Uniform(-kPi, kPi));
      if (!UsmModel::IsProjectable(p[3], dir.data())) continue;
      const double den = dir.z() + p[3];
      if (den < 1e-3) continue;
      const double r = std::hypot(dir.x(), dir.y()) / den;
      if (r > 2.0 || RadtanSlope(p[4], p[5], r) < 0.2) continue;
      return dir * rng.Uniform(0.5, 80.0);
    }
  }
  static std::optional<Eigen::Vector2d> OpenCv(const CameraParams& p, const Eigen::Vector3d& x) {
    cv::Mat object(1, 1, CV_64FC3), image;
    object.at<cv::Vec3d>(0, 0) = cv::Vec3d(x.x(), x.y(), x.z());
    const cv::Matx33d K(p[0], 0, p[1], 0, p[0], p[2], 0, 0, 1);
    const cv::Matx14d D(p[4], p[5], p[6], p[7]);
    cv::omnidir::projectPoints(object, image, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, p[3], D);
    return Eigen::Vector2d(image.at<cv::Vec2d>(0, 0)[0], image.at<cv::Vec2d>(0, 0)[1]);
  }
  static double MaxPolar(const CameraParams& p) {
    const double w = p[3] <= 1 ? p[3] : 1 / p[3];
    return std::acos(-w);
  }
  static double MaxImageRadius(const CameraParams& p) {
    return p[3] > 1 ? std::sqrt(1 / (p[3] * p[3] - 1)) : std::numeric_limits<double>::infinity();
  }
  static std::vector<CameraParams> BoundaryParams() {
    return {{500, 600, 200, 0.0, 0, 0, 0, 0}, {500, 600, 200, 0.5, 0, 0, 0, 0}, {500, 600, 200, 1.4, 0, 0, 0, 0}};
  }
};

template <>
struct ModelTraits<PinholeRadtanModel> {
  static CameraParams RandomParams(RandomStream& rng, bool distortion) {
    CameraParams p = Zeros();
    RandomPrincipal(rng, &p);
    if (distortion) {
      p[3] = rng.Uniform(-0.3, 0.3);
      p[4] = rng.Uniform(-0.1, 0.1);
      p[5] = rng.Uniform(-0.01, 0.01);
      p[6] = rng.Uniform(-0.01, 0.01);
    }
    return p;
  }
  static Eigen::Vector3d RandomPoint(RandomStream& rng, const CameraParams& p) {
    for (;;) {
      const double r = rng.Uniform(0, 2.0);  // |m| <= 2: a 127 deg field of view
      if (RadtanSlope(p[3], p[4], r) < 0.2 || !(r * r < RadtanFoldRadius2(&p[3]))) continue;
      const double az = rng.Uniform(-kPi, kPi);
      return Eigen::Vector3d(r * std::cos(az), r * std::sin(az), 1.0).normalized() * rng.Uniform(0.5, 80.0);
    }
  }
  static std::optional<Eigen::Vector2d> OpenCv(const CameraParams& p, const Eigen::Vector3d& x) {
    if (!(x.z() > 0)) return std::nullopt;
    std::vector<cv::Point3d> object = {cv::Point3d(x.x(), x.y(), x.z())};
    std::vector<cv::Point2d> image;
    const cv::Matx33d K(p[0], 0, p[1], 0, p[0], p[2], 0, 0, 1);
    const cv::Matx<double, 1, 5> D(p[3], p[4], p[5], p[6], 0.0);  // k1 k2 p1 p2 k3
    cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, image);
    return Eigen::Vector2d(image[0].x, image[0].y);
  }
  static double MaxPolar(const CameraParams& p) {
    const double fold2 = RadtanFoldRadius2(&p[3]);
    return std::isfinite(fold2) ? std::atan(std::sqrt(fold2)) : kPi / 2;
  }
  static double MaxImageRadius(const CameraParams& p) {
    const double fold2 = RadtanFoldRadius2(&p[3]);
    return std::isfinite(fold2) ? RadtanRadius(p[3], p[4], std::sqrt(fold2)) : std::numeric_limits<double>::infinity();
  }
  static std::vector<CameraParams> BoundaryParams() {
    return {{500, 600, 200, 0, 0, 0, 0}, {500, 600, 200, -0.2, 0, 0, 0}, {500, 600, 200, -0.1, -0.02, 0, 0}};
  }
};

template <>
struct ModelTraits<KannalaBrandtModel> {
  static CameraParams RandomParams(RandomStream& rng, bool distortion) {
    CameraParams p = Zeros();
    RandomPrincipal(rng, &p);
    p[0] = rng.Uniform(150, 600);  // fisheye focal lengths
    if (distortion) {  // the range cv::fisheye fits to real lenses
      p[3] = rng.Uniform(-0.1, 0.1);
      p[4] = rng.Uniform(-0.05, 0.05);
      p[5] = rng.Uniform(-0.01, 0.01);
      p[6] = rng.Uniform(-0.005, 0.005);
    }
    return p;
  }
  static Eigen::Vector3d RandomPoint(RandomStream& rng, const CameraParams& p) {
    const double* k = &p[3];
    const double theta_max = KannalaBrandtMaxTheta(k);
    for (;;) {
      const double theta = rng.Uniform(0, std::min(theta_max, kPi - 0.01));
      const double t2 = theta * theta;
      const double slope = 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] + t2 * 9 * k[3])));
      if (slope < 0.2) continue;
      return Direction(theta, rng.Uniform(-kPi, kPi)) * rng.Uniform(0.5, 80.0);
    }
  }
  static std::optional<Eigen::Vector2d> OpenCv(const CameraParams& p, const Eigen::Vector3d& x) {
    if (!(x.z() > 0)) return std::nullopt;  // cv::fisheye takes theta = atan(r / z)
    cv::Mat object(1, 1, CV_64FC3), image;
    object.at<cv::Vec3d>(0, 0) = cv::Vec3d(x.x(), x.y(), x.z());
    const cv::Matx33d K(p[0], 0, p[1], 0, p[0], p[2], 0, 0, 1);
    const cv::Vec4d D(p[3], p[4], p[5], p[6]);
    cv::fisheye::projectPoints(object, image, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
    return Eigen::Vector2d(image.at<cv::Vec2d>(0, 0)[0], image.at<cv::Vec2d>(0, 0)[1]);
  }
  static double MaxPolar(const CameraParams& p) { return KannalaBrandtMaxTheta(&p[3]); }
  static double MaxImageRadius(const CameraParams& p) {
    const double t = MaxPolar(p), t2 = t * t;
    return t * (1 + t2 * (p[3] + t2 * (p[4] + t2 * (p[5] + t2 * p[6]))));
  }
  static std::vector<CameraParams> BoundaryParams() {
    // theta_max = pi (no fold), 2.58 rad (1 - 0.15 t^2 = 0), and a fold
    // from the t^4 term (1 + 0.03 t^2 - 0.05 t^4 = 0 at 2.19 rad).
    return {{300, 600, 200, 0, 0, 0, 0}, {300, 600, 200, -0.05, 0, 0, 0}, {300, 600, 200, 0.01, -0.01, 0, 0}};
  }
};

template <typename Model>
class CameraModelHarness : public ::testing::Test {
 protected:
  using Traits = ModelTraits<Model>;
  static std::optional<Eigen::Vector2d> Project(const CameraParams& p, const Eigen::Vector3d& x) {
    return ImgFromCam(Model::kId, p.data(), x);
  }
};

using AllModels = ::testing::Types<UsmModel, PinholeRadtanModel, KannalaBrandtModel>;
class ModelNames {
 public:
  template <typename T>
  static std::string GetName(int) {
    return T::kName;
  }
};
TYPED_TEST_SUITE(CameraModelHarness, AllModels, ModelNames);

TYPED_TEST(CameraModelHarness, TableRowIsConsistent) {
  using Model = TypeParam;
  EXPECT_EQ(CameraModelFromName(Model::kName), Model::kId);
  EXPECT_EQ(CameraModelNumParams(Model::kId), Model::kNumParams);
  EXPECT_EQ(CameraModelHasXi(Model::kId), Model::kHasXi);
  // AssembleCameraParams lays out [f, cx, cy, (xi), k...].
  const double k[4] = {0.1, 0.2, 0.3, 0.4};
  double params[kMaxCameraParams] = {};
  AssembleCameraParams(Model::kId, 500.0, 600.0, 200.0, 0.7, k, params);
  EXPECT_EQ(params[0], 500.0);
  EXPECT_EQ(params[2], 200.0);
  const int o = Model::kHasXi ? 4 : 3;
  if (Model::kHasXi) {
    EXPECT_EQ(params[3], 0.7);
  }
  for (int i = 0; i < Model::kNumDistortion; ++i) EXPECT_EQ(params[o + i], k[i]);
}

// Same formula, another implementation. Pixels reach ~1e4 px, where a
// double's ulp is 1.8e-12 px; the two evaluate a few dozen operations in a
// different order, so their rounding differs by ~1e-11 px (measured max
// over these samples: USM 4.1e-12, PINHOLE_RADTAN 2.8e-12, KANNALA_BRANDT
// 5.1e-13 px); 1e-9 px leaves two orders of margin and
// still catches any formula difference (a wrong coefficient moves pixels by
// >> 1e-6 px).
TYPED_TEST(CameraModelHarness, ProjectionMatchesOpenCv) {
  RandomStream rng(1, 0, 0, TypeParam::kName);
  double max_err = 0;
  int compared = 0;
  for (int i = 0; i < 8000; ++i) {
    const CameraParams p = TestFixture::Traits::RandomParams(rng, i % 2 == 1);
    const Eigen::Vector3d x = TestFixture::Traits::RandomPoint(rng, p);
    const auto ref = TestFixture::Traits::OpenCv(p, x);
    if (!ref) continue;
    const auto uv = TestFixture::Project(p, x);
    ASSERT_TRUE(uv.has_value()) << x.transpose();
    max_err = std::max(max_err, (*uv - *ref).norm());
    ++compared;
  }
  std::cout << TypeParam::kName << ": " << compared << " points, max |ours - OpenCV| " << max_err << " px\n";
  EXPECT_GT(compared, 3000);
  EXPECT_LT(max_err, 1e-9);
}

// Unprojecting the pixel recovers the ray to 1e-9 rad and reprojects to
// 1e-6 px: the solvers stop at 1e-14-1e-15 normalised units, amplified by
// 1 / slope <= 5 in the well-conditioned region RandomPoint samples.
TYPED_TEST(CameraModelHarness, RoundTripOverTheValidRegion) {
  RandomStream rng(2, 0, 0, TypeParam::kName);
  double max_angle = 0, max_px = 0;
  for (int i = 0; i < 8000; ++i) {
    const CameraParams p = TestFixture::Traits::RandomParams(rng, i % 2 == 1);
    const Eigen::Vector3d x = TestFixture::Traits::RandomPoint(rng, p);
    const auto uv = TestFixture::Project(p, x);
    ASSERT_TRUE(uv.has_value());
    const auto ray = CamFromImg(TypeParam::kId, p.data(), *uv);
    ASSERT_TRUE(ray.has_value()) << "point " << x.transpose() << " pixel " << uv->transpose();
    EXPECT_NEAR(ray->norm(), 1.0, 1e-12);
    const Eigen::Vector3d dir = x.normalized();
    max_angle = std::max(max_angle, std::atan2(dir.cross(*ray).norm(), dir.dot(*ray)));
    const auto uv2 = TestFixture::Project(p, *ray);
    ASSERT_TRUE(uv2.has_value());
    max_px = std::max(max_px, (*uv2 - *uv).norm());
  }
  std::cout << TypeParam::kName << ": round trip max " << max_angle << " rad, " << max_px << " px\n";
  EXPECT_LT(max_angle, 1e-9);
  EXPECT_LT(max_px, 1e-6);
}

// Analytic Jacobians against forward-mode autodiff of the templated
// Project: both exact derivatives in double, differing by rounding only
// (entries up to ~1e5 px per unit), so 1e-9 relative (to max(1, |ref|)).
TYPED_TEST(CameraModelHarness, JacobiansMatchJets) {
  using Model = TypeParam;
  constexpr int kN = Model::kNumParams;
  using Jet = ceres::Jet<double, 3 + kN>;
  RandomStream rng(3, 0, 0, Model::kName);
  double max_rel = 0;
  for (int i = 0; i < 2000; ++i) {
    const CameraParams p = TestFixture::Traits::RandomParams(rng, true);
    // Every 10th point on the optical axis (the near-axis branches).
    const Eigen::Vector3d x = i % 10 == 0 ? Eigen::Vector3d(0, 0, rng.Uniform(0.5, 80))
                                          : TestFixture::Traits::RandomPoint(rng, p);
    const auto jac = ImgFromCamWithJacobians(Model::kId, p.data(), x);
    ASSERT_TRUE(jac.has_value());
    ASSERT_EQ(jac->d_params.cols(), kN);
    Jet point[3], params[kN], uv[2];
    for (int c = 0; c < 3; ++c) point[c] = Jet(x[c], c);
    for (int c = 0; c < kN; ++c) params[c] = Jet(p[c], 3 + c);
    ASSERT_TRUE(Model::Project(params, point, uv));
    EXPECT_LT((Eigen::Vector2d(uv[0].a, uv[1].a) - jac->uv).norm(), 1e-9);
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c)
        max_rel = std::max(max_rel, std::abs(jac->d_point(r, c) - uv[r].v[c]) / std::max(1.0, std::abs(uv[r].v[c])));
      for (int c = 0; c < kN; ++c)
        max_rel = std::max(max_rel, std::abs(jac->d_params(r, c) - uv[r].v[3 + c]) / std::max(1.0, std::abs(uv[r].v[3 + c])));
    }
  }
  std::cout << TypeParam::kName << ": Jacobians max relative difference " << max_rel << "\n";
  EXPECT_LT(max_rel, 1e-9);
}

// The boundary of the valid region on both sides: a direction 1e-3 rad
// inside MaxPolar projects, 1e-3 rad outside does not; a pixel at
// (1 - 1e-4) MaxImageRadius unprojects, at (1 + 1e-4) does not. The
// margins are far above the solvers' tolerances (1e-14) and small against
// the regions (radians, normalised radii of order 1).
TYPED_TEST(CameraModelHarness, ValidityRegionBoundary) {
  using Traits = typename TestFixture::Traits;
  for (const CameraParams& p : Traits::BoundaryParams()) {
    const double polar = Traits::MaxPolar(p);
    for (double az : {0.0, 1.0, 2.5, -2.0}) {
      EXPECT_TRUE(TestFixture::Project(p, 10.0 * Direction(polar - 1e-3, az)).has_value()) << "polar " << polar;
      if (polar + 1e-3 < kPi) {
        EXPECT_FALSE(TestFixture::Project(p, 10.0 * Direction(polar + 1e-3, az)).has_value()) << "polar " << polar;
      }
      const double radius = Traits::MaxImageRadius(p);
      if (!std::isfinite(radius)) continue;
      const Eigen::Vector2d c(p[1], p[2]), axis(std::cos(az), std::sin(az));
      EXPECT_TRUE(CamFromImg(TypeParam::kId, p.data(), c + p[0] * radius * (1 - 1e-4) * axis).has_value()) << radius;
      EXPECT_FALSE(CamFromImg(TypeParam::kId, p.data(), c + p[0] * radius * (1 + 1e-4) * axis).has_value()) << radius;
    }
  }
  // Never a value at the camera centre or for non-finite input.
  RandomStream rng(4, 0, 0, TypeParam::kName);
  const CameraParams p = Traits::RandomParams(rng, true);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(TestFixture::Project(p, Eigen::Vector3d::Zero()).has_value());
  EXPECT_FALSE(TestFixture::Project(p, Eigen::Vector3d(nan, 0, 1)).has_value());
  EXPECT_FALSE(CamFromImg(TypeParam::kId, p.data(), Eigen::Vector2d(nan, 1)).has_value());
  CameraParams zero_f = p;
  zero_f[0] = 0;
  EXPECT_FALSE(CamFromImg(TypeParam::kId, zero_f.data(), Eigen::Vector2d(1, 1)).has_value());
}

}  // namespace
}  // namespace calica
