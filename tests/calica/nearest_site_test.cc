// The nearest-site transform (calica/refine/nearest_site.h) against OpenCV's exact
// Euclidean distance transform (cv::distanceTransform, DIST_MASK_PRECISE,
// Felzenszwalb-Huttenlocher as well, but written independently in OpenCV).
#include "calica/refine/nearest_site.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>

namespace calica {
namespace {

cv::Mat RandomSites(int rows, int cols, double density, uint32_t seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution site(density);
  cv::Mat s(rows, cols, CV_8U, cv::Scalar(0));
  for (int v = 0; v < rows; ++v)
    for (int u = 0; u < cols; ++u) s.at<uint8_t>(v, u) = site(rng) ? 255 : 0;
  return s;
}

// OpenCV's exact distance to the nearest non-zero pixel of `sites`.
cv::Mat OpenCvDistance(const cv::Mat& sites) {
  cv::Mat zeros = sites == 0, d;  // distanceTransform measures to zero pixels
  cv::distanceTransform(zeros, d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  return d;
}

TEST(NearestSite, DistanceMatchesOpenCvsExactTransformAndTheSiteIsAtThatDistance) {
  // Densities from a few sites (long distances) to Canny-like clutter; sizes
  // that are not multiples of anything. OpenCV returns float distances
  // computed in float: 1e-3 px covers its rounding at distances up to ~300 px.
  for (const double density : {0.0005, 0.01, 0.2}) {
    for (uint32_t seed = 1; seed <= 3; ++seed) {
      const cv::Mat sites = RandomSites(97 + 13 * seed, 211 - 7 * seed, density, seed);
      if (cv::countNonZero(sites) == 0) continue;
      cv::Mat d, n;
      NearestSiteTransform(sites, 1e6f, &d, &n);
      const cv::Mat ref = OpenCvDistance(sites);
      for (int v = 0; v < sites.rows; ++v)
        for (int u = 0; u < sites.cols; ++u) {
          ASSERT_NEAR(d.at<float>(v, u), ref.at<float>(v, u), 1e-3) << "density " << density << " at " << u << "," << v;
          const int idx = n.at<int>(v, u);
          ASSERT_GE(idx, 0);
          const int su = idx % sites.cols, sv = idx / sites.cols;
          ASSERT_TRUE(sites.at<uint8_t>(sv, su)) << "the nearest site of " << u << "," << v << " is not a site";
          ASSERT_NEAR(std::hypot(su - u, sv - v), d.at<float>(v, u), 1e-3);
        }
    }
  }
}

TEST(NearestSite, BeyondTheMaximumDistanceIsInfiniteWithNoSite) {
  cv::Mat sites(50, 80, CV_8U, cv::Scalar(0));
  sites.at<uint8_t>(10, 20) = 1;
  cv::Mat d, n;
  NearestSiteTransform(sites, 7.5f, &d, &n);
  for (int v = 0; v < sites.rows; ++v)
    for (int u = 0; u < sites.cols; ++u) {
      const double r = std::hypot(u - 20, v - 10);
      if (r <= 7.5) {
        EXPECT_FLOAT_EQ(d.at<float>(v, u), static_cast<float>(r));
        EXPECT_EQ(n.at<int>(v, u), 10 * 80 + 20);
      } else {
        EXPECT_TRUE(std::isinf(d.at<float>(v, u)));
        EXPECT_EQ(n.at<int>(v, u), -1);
      }
    }
  // No site at all.
  NearestSiteTransform(cv::Mat(5, 5, CV_8U, cv::Scalar(0)), 100.f, &d, &n);
  EXPECT_TRUE(std::isinf(d.at<float>(2, 2)));
  EXPECT_EQ(n.at<int>(2, 2), -1);
}

TEST(NearestSite, RejectsAWrongImageType) {
  cv::Mat d, n;
  EXPECT_THROW(NearestSiteTransform(cv::Mat(), 1.f, &d, &n), std::invalid_argument);
  EXPECT_THROW(NearestSiteTransform(cv::Mat(4, 4, CV_32F), 1.f, &d, &n), std::invalid_argument);
  EXPECT_THROW(NearestSiteTransform(cv::Mat(4, 4, CV_8U), -1.f, &d, &n), std::invalid_argument);
}

}  // namespace
}  // namespace calica
