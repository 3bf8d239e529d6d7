// Lidar overlay: every drawn pixel is where cv::omnidir::projectPoints (an
// independent USM implementation) puts a point, with the colour of the
// nearest point there; nothing else changes.
#include "validation/overlay.h"

#include <gtest/gtest.h>

#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/random.h"

namespace calica {
namespace {

Calibration WideCamera() {
  Calibration c;
  c.width = 640;
  c.height = 240;
  c.f = 500;
  c.xi = 0.6;
  c.cx = 318.2;
  c.cy = 121.7;
  c.k = {-0.04, 0.008, 3e-4, -2e-4};
  Eigen::Matrix3d axes;  // camera x = -lidar y, y = -lidar z, z = lidar x, then a small tilt
  axes << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  const Eigen::Quaterniond tilt(Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1, 0.2).normalized()));
  c.cam_from_lidar = Rigid3d(tilt * Eigen::Quaterniond(axes), Eigen::Vector3d(0.05, -0.1, -0.3));
  return c;
}

struct Expected {
  cv::Point pixel;
  double range_m;
};

// Pixels by cv::omnidir::projectPoints; points the USM cannot project
// (z <= -xi d for xi <= 1, DESIGN.md) and those outside the image are dropped.
// Points within 1e-6 px of a pixel boundary are removed from `cloud` so that
// rounding cannot differ between the two implementations.
std::vector<Expected> OmnidirPixels(const Calibration& c, LidarCloud* cloud) {
  const Eigen::Matrix3d r = c.cam_from_lidar.rotation.toRotationMatrix();
  const cv::Matx33d rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2));
  cv::Vec3d rvec;
  cv::Rodrigues(rotation, rvec);
  const cv::Vec3d tvec(c.cam_from_lidar.translation.x(), c.cam_from_lidar.translation.y(), c.cam_from_lidar.translation.z());
  const cv::Matx33d K(c.f, 0, c.cx, 0, c.f, c.cy, 0, 0, 1);
  const cv::Vec4d D(c.k[0], c.k[1], c.k[2], c.k[3]);
  std::vector<cv::Vec3d> points;
  for (const LidarPoint& p : *cloud) points.emplace_back(p.x, p.y, p.z);
  std::vector<cv::Vec2d> uv;
  cv::omnidir::projectPoints(points, uv, rvec, tvec, K, c.xi, D);

  std::vector<Expected> out;
  LidarCloud kept;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d in_cam = c.cam_from_lidar * Eigen::Vector3d(points[i][0], points[i][1], points[i][2]);
    const bool projectable = in_cam.z() > -c.xi * in_cam.norm();
    const double fu = uv[i][0] + 0.5 - std::floor(uv[i][0] + 0.5), fv = uv[i][1] + 0.5 - std::floor(uv[i][1] + 0.5);
    if (std::min({fu, 1 - fu, fv, 1 - fv}) < 1e-6) continue;
    kept.push_back((*cloud)[i]);
    const cv::Point pixel(static_cast<int>(std::floor(uv[i][0] + 0.5)), static_cast<int>(std::floor(uv[i][1] + 0.5)));
    if (projectable && pixel.x >= 0 && pixel.y >= 0 && pixel.x < c.width && pixel.y < c.height)
      out.push_back({pixel, in_cam.norm()});
  }
  *cloud = kept;
  return out;
}

TEST(Overlay, PaintsExactlyTheProjectedPixelsWithTheNearestColour) {
  const Calibration c = WideCamera();
  RandomStream rng(11, 0, 0, "overlay_test");
  LidarCloud cloud;
  for (int i = 0; i < 3000; ++i) {  // a sphere shell of points around the Lidar, 2-70 m
    const Eigen::Vector3d dir = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    const Eigen::Vector3d p = rng.Uniform(2, 70) * dir;
    cloud.push_back({float(p.x()), float(p.y()), float(p.z()), 0.f});
  }
  // Two points on one camera ray: the near one must win though it comes last.
  for (double scale : {4.0, 1.0}) {
    const Eigen::Vector3d p = c.cam_from_lidar.Inverse() * (scale * Eigen::Vector3d(1.03, 0.51, 10.0));
    cloud.push_back({float(p.x()), float(p.y()), float(p.z()), 0.f});
  }
  const std::vector<Expected> expected = OmnidirPixels(c, &cloud);

  std::map<std::pair<int, int>, double> nearest;  // pixel -> smallest range there
  for (const Expected& e : expected) {
    auto [it, fresh] = nearest.emplace(std::make_pair(e.pixel.x, e.pixel.y), e.range_m);
    if (!fresh) it->second = std::min(it->second, e.range_m);
  }
  ASSERT_GT(nearest.size(), 300u);  // enough of the shell lies in the field of view
  ASSERT_LT(nearest.size(), expected.size());  // and some pixels are shared (incl. the ray pair)

  OverlayOptions options;
  options.radius_px = 0;
  const cv::Mat black(c.height, c.width, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat overlay = DrawLidarOverlay(black, cloud, c, options);
  int painted = 0;
  for (int v = 0; v < overlay.rows; ++v)
    for (int u = 0; u < overlay.cols; ++u) {
      const cv::Vec3b got = overlay.at<cv::Vec3b>(v, u);
      const auto it = nearest.find({u, v});
      if (it == nearest.end()) {
        EXPECT_EQ(got, cv::Vec3b(0, 0, 0)) << "painted pixel " << u << "," << v << " has no point";
        continue;
      }
      ++painted;
      EXPECT_EQ(got, OverlayColor(it->second, options)) << u << "," << v;
    }
  EXPECT_EQ(painted, static_cast<int>(nearest.size()));
  EXPECT_EQ(black.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));  // the input is not modified
}

TEST(Overlay, ColourScaleRunsFromTheTopOfTheColormapNearToTheBottomFar) {
  OverlayOptions o;
  cv::Mat ends(2, 1, CV_8UC1);
  ends.at<unsigned char>(0) = 255;
  ends.at<unsigned char>(1) = 0;
  cv::Mat colors;
  cv::applyColorMap(ends, colors, o.colormap);
  EXPECT_EQ(OverlayColor(o.near_m, o), colors.at<cv::Vec3b>(0));
  EXPECT_EQ(OverlayColor(0.0, o), colors.at<cv::Vec3b>(0));  // nearer than near_m: clamped
  EXPECT_EQ(OverlayColor(o.far_m, o), colors.at<cv::Vec3b>(1));
  EXPECT_EQ(OverlayColor(1000.0, o), colors.at<cv::Vec3b>(1));
  EXPECT_NE(OverlayColor(20.0, o), OverlayColor(30.0, o));
}

TEST(Overlay, DotsStayWithinTheirRadius) {
  Calibration c = WideCamera();
  c.k = {0, 0, 0, 0};
  // A point straight ahead of the camera projects to (cx, cy).
  const Eigen::Vector3d ahead = c.cam_from_lidar.Inverse() * Eigen::Vector3d(0, 0, 15);
  const LidarCloud cloud = {{float(ahead.x()), float(ahead.y()), float(ahead.z()), 0.f}};
  OverlayOptions options;
  options.radius_px = 2;
  const cv::Mat overlay = DrawLidarOverlay(cv::Mat(c.height, c.width, CV_8UC3, cv::Scalar(0, 0, 0)), cloud, c, options);
  const cv::Point centre(318, 122);  // round(318.2), round(121.7); float storage moves it < 1e-5 px
  for (int v = 0; v < overlay.rows; ++v)
    for (int u = 0; u < overlay.cols; ++u) {
      const bool painted = overlay.at<cv::Vec3b>(v, u) != cv::Vec3b(0, 0, 0);
      const int du = u - centre.x, dv = v - centre.y;
      if (du * du + dv * dv > 2 * 2 + 1) {  // LINE_8 may round the rim out by 1
        EXPECT_FALSE(painted) << u << "," << v;
      }
      if (std::abs(du) + std::abs(dv) <= 1) {
        EXPECT_TRUE(painted) << u << "," << v;
      }
    }
}

TEST(Overlay, JpegDecodesToTheImage) {
  cv::Mat image(120, 200, CV_8UC3);
  for (int v = 0; v < image.rows; ++v)
    for (int u = 0; u < image.cols; ++u) image.at<cv::Vec3b>(v, u) = cv::Vec3b(u, v * 2, (u + v) / 2);
  const std::vector<unsigned char> jpeg = EncodeJpeg(image, 95);
  ASSERT_GE(jpeg.size(), 3u);
  EXPECT_EQ(jpeg[0], 0xFF);
  EXPECT_EQ(jpeg[1], 0xD8);
  const cv::Mat decoded = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(decoded.size(), image.size());
  // Quality 95 on a smooth ramp: JPEG's error is well under 2 grey levels on
  // average (chroma subsampling of a gradient costs about 1).
  EXPECT_LT(cv::norm(decoded, image, cv::NORM_L1) / (image.total() * 3), 2.0);
}

TEST(OverlayDeathTest, ImageOfAnotherSizeIsABug) {
  const Calibration c = WideCamera();
  EXPECT_DEATH(DrawLidarOverlay(cv::Mat(10, 10, CV_8UC3), {}, c), "check failed");
}

}  // namespace
}  // namespace calica
