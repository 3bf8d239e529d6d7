// Camera renderer: image geometry against cv::omnidir (an independent USM
// implementation), the USM valid region, the depth buffer on a plane and the
// shading formula of shading.h on analytic scenes.
#include "sim/camera_renderer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/core/eigen.hpp>

#include "core/error.h"
#include "core/random.h"
#include "sim/shading.h"
#include "tests/sim/analytic_scenes.h"

namespace calica {
namespace {

using testing::BoxMesh;
using testing::EmptyScene;
using testing::FlatMaterial;
using testing::KittiLikeTheta;
using testing::WallMesh;

CameraRenderOptions Clean() {
  CameraRenderOptions o;
  o.noise = false;
  o.object_ids = true;
  o.normals = true;
  return o;
}

// Projects world (= Lidar, the ego stands at the origin) points with OpenCV.
std::vector<cv::Point2d> OmnidirProject(const std::vector<Eigen::Vector3d>& points, const Calibration& theta) {
  cv::Mat object(1, static_cast<int>(points.size()), CV_64FC3);
  for (size_t i = 0; i < points.size(); ++i)
    object.at<cv::Vec3d>(0, static_cast<int>(i)) = cv::Vec3d(points[i].x(), points[i].y(), points[i].z());
  cv::Mat rot;
  cv::eigen2cv(Eigen::Matrix3d(theta.cam_from_lidar.rotation.toRotationMatrix()), rot);
  cv::Mat rvec;
  cv::Rodrigues(rot, rvec);
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << theta.cam_from_lidar.translation.x(),
                        theta.cam_from_lidar.translation.y(), theta.cam_from_lidar.translation.z());
  const cv::Matx33d K(theta.f, 0, theta.cx, 0, theta.f, theta.cy, 0, 0, 1);
  const cv::Matx14d D(theta.k[0], theta.k[1], theta.k[2], theta.k[3]);
  std::vector<cv::Point2d> image;
  cv::omnidir::projectPoints(object, image, rvec, tvec, K, theta.xi, D);
  return image;
}

void CheckSphereCentres(const Calibration& theta, const char* label) {
  // A 9 x 5 grid of small spheres (image radius ~6 px) at 8-25 m, spread over
  // the whole image, placed through the camera frame.
  Scene scene = EmptyScene();
  std::vector<Eigen::Vector3d> centres;
  const Rigid3d lidar_from_cam = theta.cam_from_lidar.Inverse();
  const auto params = theta.UsmParams();
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 9; ++i) {
      const Eigen::Vector2d uv(60 + i * (theta.width - 120) / 8.0, 40 + j * (theta.height - 80) / 4.0);
      const auto ray = CamFromImg(CameraModelId::kUsm, params.data(), uv);
      ASSERT_TRUE(ray.has_value());
      const double distance = 8.0 + 17.0 * ((i + 2 * j) % 5) / 4.0;
      Sphere s;
      const Eigen::Vector3d c = lidar_from_cam * (distance * *ray);
      s.center = c.cast<float>();
      // Radius for ~6 px in the image: 6 x the local angle per pixel (the
      // USM / radtan magnification varies over the image).
      const auto ray_right = CamFromImg(CameraModelId::kUsm, params.data(), uv + Eigen::Vector2d(1, 0));
      ASSERT_TRUE(ray_right.has_value());
      const double rad_per_px = std::acos(std::min(1.0, ray->dot(*ray_right)));
      s.radius = static_cast<float>(6.0 * distance * rad_per_px);
      s.object_id = 100 + static_cast<int>(centres.size());
      scene.spheres.push_back(s);
      centres.push_back(s.center.cast<double>());
    }
  const EmbreeScene embree(scene);
  const CameraRenderer renderer(embree);
  const CameraFrame frame = renderer.Render(0, theta, Clean());
  std::map<int, Eigen::Vector3d> acc;  // id -> (sum u, sum v, count)
  for (int y = 0; y < theta.height; ++y)
    for (int x = 0; x < theta.width; ++x) {
      const int id = frame.object_id.at<int32_t>(y, x);
      if (id < 100) continue;
      auto it = acc.try_emplace(id, Eigen::Vector3d::Zero()).first;  // Eigen does not zero-initialise
      it->second += Eigen::Vector3d(x, y, 1);
    }
  const std::vector<cv::Point2d> truth = OmnidirProject(centres, theta);
  double worst = 0;
  for (size_t i = 0; i < centres.size(); ++i) {
    const Eigen::Vector3d a = acc[100 + static_cast<int>(i)];
    ASSERT_GT(a.z(), 60) << label << " sphere " << i;  // ~pi 6^2 = 113 px
    const Eigen::Vector2d centroid = a.head<2>() / a.z();
    const double err = (centroid - Eigen::Vector2d(truth[i].x, truth[i].y)).norm();
    worst = std::max(worst, err);
    // 0.5 px (the simulator's accuracy contract). The centroid of a projected sphere is not exactly its
    // centre's projection: the offset is second order in the angular radius,
    // f tan(b) sec^2(b) a^2 ~ 0.08 px in the pinhole corners (b ~ 40 deg,
    // a = 6 px / f); sampling a 6 px disc at pixel centres adds ~0.1 px. The
    // worst case seen is ~0.2 px, so a wrong ray (f, xi, k, pose, or the
    // pixel-centre convention off by half a pixel) is caught.
    EXPECT_LT(err, 0.5) << label << " sphere " << i << " at " << truth[i];
  }
  std::printf("[%s] worst sphere-centre error vs cv::omnidir::projectPoints: %.3f px\n", label, worst);
}

TEST(CameraRenderer, ImagePositionsMatchOmnidirPinhole) { CheckSphereCentres(KittiLikeTheta(0.0), "xi=0"); }

TEST(CameraRenderer, ImagePositionsMatchOmnidirUsm) {
  Calibration theta = KittiLikeTheta(0.8);
  theta.k = {-0.05, 0.01, 0.0005, -0.0008};
  CheckSphereCentres(theta, "xi=0.8, radtan");
}

TEST(CameraRenderer, DepthIsCameraZOnAPlane) {
  // A wall at Lidar x = 20: camera z = 20 - 0.27 (the camera sits 0.27 m
  // ahead) at every pixel, whatever the ray direction.
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(20.0f, 200.0f, 0, 5));
  const EmbreeScene embree(scene);
  const CameraRenderer renderer(embree);
  for (double xi : {0.0, 0.8}) {
    const Calibration theta = KittiLikeTheta(xi);
    const CameraFrame frame = renderer.Render(0, theta, Clean());
    double worst = 0;
    for (int y = 0; y < theta.height; ++y)
      for (int x = 0; x < theta.width; ++x) {
        ASSERT_EQ(frame.valid.at<uint8_t>(y, x), 255);
        worst = std::max(worst, std::abs(frame.depth.at<float>(y, x) - 19.73));
        // Normal faces the camera: camera -z.
        ASSERT_NEAR(frame.normal.at<cv::Vec3f>(y, x)[2], -1.0f, 1e-5f);
        ASSERT_EQ(frame.object_id.at<int32_t>(y, x), 5);
      }
    // 1e-4 m: float storage of ~20 m (1e-6) and the float ray table (1e-7
    // relative) leave far less.
    EXPECT_LT(worst, 1e-4) << "xi " << xi;
  }
}

TEST(CameraRenderer, PixelsOutsideTheUsmRegionAreBlackAndMasked) {
  // xi = 1.5: unprojection is valid iff r^2 <= 1 / (xi^2 - 1), r = |(u - cx, v - cy)| / f
  // (DESIGN.md); with f = 300 the rim (268 px from the centre) cuts the image.
  Calibration theta = KittiLikeTheta(0.0);
  theta.xi = 1.5;
  theta.f = 300.0;
  Scene scene = EmptyScene();
  scene.meshes.push_back(BoxMesh({-50, -50, -50}, {50, 50, 50}, 0, 1));  // every valid ray hits
  const EmbreeScene embree(scene);
  const CameraRenderer renderer(embree);
  const CameraFrame frame = renderer.Render(0, theta, Clean());
  const double bound = 1.0 / (1.5 * 1.5 - 1.0);
  int valid = 0, invalid = 0;
  for (int y = 0; y < theta.height; ++y)
    for (int x = 0; x < theta.width; ++x) {
      const double r2 = (std::pow(x - theta.cx, 2) + std::pow(y - theta.cy, 2)) / (theta.f * theta.f);
      if (std::abs(r2 - bound) < 1e-6) continue;  // on the rim: either answer is right
      const bool expect_valid = r2 < bound;
      ASSERT_EQ(frame.valid.at<uint8_t>(y, x) == 255, expect_valid) << x << "," << y;
      if (expect_valid) {
        ++valid;
        // Camera z of the hit: negative beyond 90 deg off-axis (xi > 1 sees
        // behind the camera plane), never 0 for a hit.
        ASSERT_NE(frame.depth.at<float>(y, x), 0.0f);
      } else {
        ++invalid;
        ASSERT_EQ(frame.rgb.at<cv::Vec3b>(y, x), cv::Vec3b(0, 0, 0));
        ASSERT_EQ(frame.depth.at<float>(y, x), 0.0f);
        ASSERT_EQ(frame.object_id.at<int32_t>(y, x), -1);
      }
    }
  EXPECT_GT(valid, 10000);
  EXPECT_GT(invalid, 10000);
}

TEST(CameraRenderer, ShadingFollowsSunShadowAndSky) {
  // Sun straight overhead; a slab 3 m above the road shadows x in [8, 12].
  // Road pixel values must be exactly the sRGB codes of
  //   albedo * (ambient + irradiance * cos)   lit (cos = 1),
  //   albedo * ambient                        in the shadow,
  // and sky pixels the sky gradient.
  Scene scene = EmptyScene();
  scene.materials = {FlatMaterial(Eigen::Vector3f(0.5f, 0.4f, 0.3f))};
  scene.meshes.push_back(BoxMesh({-100, -100, -1.83f}, {100, 100, -1.73f}, 0, 1));
  scene.meshes.push_back(BoxMesh({8, -20, 3.0f}, {12, 20, 3.2f}, 0, 2));
  scene.sun.direction_to_sun = Eigen::Vector3f(0, 0, 1);
  const EmbreeScene embree(scene);
  const CameraRenderer renderer(embree);
  const Calibration theta = KittiLikeTheta(0.0);
  const CameraFrame frame = renderer.Render(0, theta, Clean());
  const Eigen::Vector3f albedo(0.5f, 0.4f, 0.3f);
  const Eigen::Vector3f lit = albedo.cwiseProduct(scene.sun.ambient + scene.sun.irradiance);
  const Eigen::Vector3f shadow = albedo.cwiseProduct(scene.sun.ambient);
  const Rigid3d lidar_from_cam = theta.cam_from_lidar.Inverse();
  int n_lit = 0, n_shadow = 0, n_sky = 0;
  for (int y = 0; y < theta.height; ++y)
    for (int x = 0; x < theta.width; ++x) {
      const cv::Vec3b px = frame.rgb.at<cv::Vec3b>(y, x);
      const float z = frame.depth.at<float>(y, x);
      const auto ray = CamFromImg(CameraModelId::kUsm, theta.UsmParams().data(), Eigen::Vector2d(x, y));
      const Eigen::Vector3d dir_lidar = lidar_from_cam.rotation * *ray;
      if (z == 0.0f) {
        const Eigen::Vector3f sky = SkyRadiance(scene.sky, dir_lidar.cast<float>());
        for (int c = 0; c < 3; ++c) ASSERT_EQ(px[c], LinearToSrgb8(sky[c]));
        ++n_sky;
        continue;
      }
      if (frame.object_id.at<int32_t>(y, x) != 1) continue;
      const Eigen::Vector3d p = lidar_from_cam * ((z / ray->z()) * *ray);
      if (std::abs(p.x() - 10.0) < 1.9 && std::abs(p.y()) < 19) {
        for (int c = 0; c < 3; ++c) ASSERT_EQ(px[c], LinearToSrgb8(shadow[c]));
        ++n_shadow;
      } else if (std::abs(p.x() - 10.0) > 2.1) {
        for (int c = 0; c < 3; ++c) ASSERT_EQ(px[c], LinearToSrgb8(lit[c]));
        ++n_lit;
      }
    }
  EXPECT_GT(n_lit, 1000);
  EXPECT_GT(n_shadow, 1000);
  EXPECT_GT(n_sky, 1000);
}

TEST(CameraRenderer, SupersamplingAveragesAndKeepsGeometryBuffers) {
  const Scene scene = testing::StreetScene();
  const EmbreeScene embree(scene);
  const CameraRenderer renderer(embree);
  const Calibration theta = KittiLikeTheta(0.0);
  CameraRenderOptions one = Clean(), four = Clean();
  four.samples_per_pixel = 4;
  const CameraFrame a = renderer.Render(0, theta, one), b = renderer.Render(0, theta, four);
  // Geometry buffers come from the pixel-centre ray in both.
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
  // Colour differs (edges are anti-aliased) but only a little on average.
  cv::Mat diff;
  cv::absdiff(a.rgb, b.rgb, diff);
  const double mean_diff = cv::mean(diff)[0];
  EXPECT_GT(cv::countNonZero(diff.reshape(1)), 1000);
  EXPECT_LT(mean_diff, 10.0);
}

TEST(CameraRenderer, NoiseIsZeroMeanWithTheConfiguredSpread) {
  // A flat grey wall: noisy minus clean pixel codes have zero mean and a
  // spread predicted from the linear noise through the sRGB slope.
  Scene scene = EmptyScene();
  scene.materials = {FlatMaterial(Eigen::Vector3f(0.4f, 0.4f, 0.4f))};
  scene.meshes.push_back(WallMesh(20.0f, 200.0f, 0, 1));
  scene.sun.direction_to_sun = Eigen::Vector3f(-1, 0, 0);  // lights the wall face-on
  const EmbreeScene embree(scene);
  const CameraRenderer renderer(embree);
  const Calibration theta = KittiLikeTheta(0.0);
  CameraRenderOptions noisy = Clean();
  noisy.noise = true;
  noisy.seed = 5;
  const CameraFrame clean = renderer.Render(0, theta, Clean()), frame = renderer.Render(0, theta, noisy);
  cv::Mat d;
  cv::subtract(frame.rgb, clean.rgb, d, cv::noArray(), CV_32FC3);
  cv::Scalar mean, sd;
  cv::meanStdDev(d.reshape(1), mean, sd);
  const double v = 0.4 * (scene.sun.ambient.x() + scene.sun.irradiance.x());  // linear signal (red)
  const double sigma_lin = std::sqrt(0.004 * 0.004 + 0.01 * 0.01 * v);
  const double slope = 255.0 * 1.055 / 2.4 * std::pow(v, 1.0 / 2.4 - 1.0);  // d(sRGB code)/d(linear)
  // 0.5 codes of mean: the clean value is itself rounded; spread within 20%
  // (8-bit rounding adds 1/12 code^2 of variance to ~2.5 codes).
  EXPECT_LT(std::abs(mean[0]), 0.5);
  EXPECT_NEAR(sd[0], slope * sigma_lin, 0.2 * slope * sigma_lin);
}

TEST(Shading, Srgb8IsTheRoundedTransferCurveAtEveryGridStep) {
  // The reference is the sRGB formula itself, in double, at the grid step
  // LinearToSrgb8 documents (nearest of 65536 steps over [0, 1]); the
  // function's two small tables must reproduce it exactly, step by step.
  for (int i = 0; i < 65536; ++i) {
    const float v = static_cast<float>(i) / 65535.0f;
    const int step = static_cast<int>(v * 65535.0f + 0.5f);
    const double x = step / 65535.0;
    const double s = x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
    ASSERT_EQ(LinearToSrgb8(v), static_cast<int>(std::lround(255.0 * s))) << "step " << i;
  }
  EXPECT_EQ(LinearToSrgb8(-0.5f), 0);
  EXPECT_EQ(LinearToSrgb8(std::nanf("")), 0);
  EXPECT_EQ(LinearToSrgb8(7.0f), 255);
}

TEST(Shading, ThreeNormalDrawsFromOneHashAreStandardAndUncorrelated) {
  // 2e5 hashes: the sample mean of a unit-variance draw is within
  // 5 / sqrt(n) = 0.011 of 0 and cross-channel correlations within 0.011 of
  // 0 (5 standard errors, so a correct draw fails once in ~1e6 runs); the
  // sample variance of a light-tailed (Irwin-Hall) draw has a standard
  // error below sqrt(2 / n) = 0.0032, so 0.016 is again 5 of them.
  constexpr int kN = 200000;
  double sum[3] = {0, 0, 0}, sq[3] = {0, 0, 0}, cross[3] = {0, 0, 0};
  float worst = 0.0f;
  for (int k = 0; k < kN; ++k) {
    float d[3];
    ApproxNormal3FromBits(SplitMix64(static_cast<uint64_t>(k)), d);
    for (int c = 0; c < 3; ++c) {
      sum[c] += d[c];
      sq[c] += static_cast<double>(d[c]) * d[c];
      cross[c] += static_cast<double>(d[c]) * d[(c + 1) % 3];
      worst = std::max(worst, std::abs(d[c]));
    }
  }
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(sum[c] / kN, 0.0, 0.011) << "channel " << c;
    EXPECT_NEAR(sq[c] / kN, 1.0, 0.016) << "channel " << c;
    EXPECT_NEAR(cross[c] / kN, 0.0, 0.011) << "channels " << c << ", " << (c + 1) % 3;
  }
  // Four 5-bit uniforms: |K - 62| <= 62 codes of sqrt(3 / 1023).
  EXPECT_LE(worst, 62.0f * std::sqrt(3.0f / 1023.0f) + 1e-5f);
}

TEST(CameraRenderer, RejectsBadOptionsAndTheta) {
  const Scene scene = EmptyScene();
  const EmbreeScene embree(scene);
  const CameraRenderer renderer(embree);
  CameraRenderOptions bad;
  bad.samples_per_pixel = 0;
  EXPECT_THROW(renderer.Render(0, KittiLikeTheta(), bad), ConfigError);
  Calibration theta = KittiLikeTheta();
  theta.f = -1;
  EXPECT_THROW(renderer.Render(0, theta, CameraRenderOptions()), ConfigError);
}

}  // namespace
}  // namespace calica
