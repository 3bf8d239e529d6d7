#pragma once

#include <opencv2/core.hpp>

namespace calica {

// The exact Euclidean distance transform with the nearest site of every pixel
// (Felzenszwalb and Huttenlocher, "Distance transforms of sampled functions",
// Theory of Computing 8, 2012: one 1-D pass down the columns, then the lower
// envelope of parabolas along each row).
//
// sites: CV_8U, a pixel is a site where it is non-zero.
// distance (out, may be null): CV_32F, the distance [px] from each pixel centre to the
//   nearest site's centre; +inf where it exceeds `max_distance` or there is no
//   site.
// nearest (out): CV_32S, the nearest site's linear index (v * cols + u); -1
//   where `distance` is +inf. Among equidistant sites the choice is
//   deterministic (the same input gives the same output).
//
// Hand-written because cv::distanceTransform gives the nearest site (labels)
// only with its approximate 3x3 / 5x5 masks (DIST_MASK_PRECISE has no
// labels), and the labelled variant was 60 % of a refinement frame's
// preparation time. Cost: O(rows * cols), independent of max_distance.
void NearestSiteTransform(const cv::Mat& sites, float max_distance, cv::Mat* distance, cv::Mat* nearest);

}  // namespace calica
