#include "calica/refine/nearest_site.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace calica {

void NearestSiteTransform(const cv::Mat& sites, float max_distance, cv::Mat* distance, cv::Mat* nearest) {
  if (sites.empty() || sites.type() != CV_8UC1) throw std::invalid_argument("NearestSiteTransform: need a CV_8UC1 image");
  if (!(max_distance >= 0)) throw std::invalid_argument("NearestSiteTransform: max_distance must be >= 0");
  const int rows = sites.rows, cols = sites.cols;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Column pass: the row of the nearest site in the same column, or -1 when
  // none is within max_distance (it cannot win the row pass then either).
  const int reach = static_cast<int>(std::min<float>(std::ceil(max_distance), 1e9f));
  cv::Mat site_row(rows, cols, CV_32S, cv::Scalar(-1));
  {
    std::vector<int> last(cols, -1);
    for (int v = 0; v < rows; ++v) {  // nearest site at or above v
      const uint8_t* s = sites.ptr<uint8_t>(v);
      int* r = site_row.ptr<int>(v);
      for (int u = 0; u < cols; ++u) {
        if (s[u]) last[u] = v;
        if (last[u] >= 0 && v - last[u] <= reach) r[u] = last[u];
      }
    }
    std::fill(last.begin(), last.end(), -1);
    for (int v = rows - 1; v >= 0; --v) {  // nearest site below v, where closer
      const uint8_t* s = sites.ptr<uint8_t>(v);
      int* r = site_row.ptr<int>(v);
      for (int u = 0; u < cols; ++u) {
        if (s[u]) last[u] = v;
        if (last[u] >= 0 && last[u] - v <= reach && (r[u] < 0 || last[u] - v < v - r[u])) r[u] = last[u];
      }
    }
  }
  // Row pass: for pixel q, min over columns x of (q - x)^2 + g(x)^2, g(x) the
  // column distance: the lower envelope of these parabolas. hull[] holds
  // their columns, z[k] the left boundary of hull[k]'s interval.
  if (distance) distance->create(rows, cols, CV_32F);
  nearest->create(rows, cols, CV_32S);
  std::vector<int> hull(cols);
  std::vector<double> z(cols + 1), f(cols);  // f(x) = g(x)^2 + x^2
  const double max2 = static_cast<double>(max_distance) * max_distance;
  for (int v = 0; v < rows; ++v) {
    const int* r = site_row.ptr<int>(v);
    float* d = distance ? distance->ptr<float>(v) : nullptr;
    int* n = nearest->ptr<int>(v);
    int k = -1;
    for (int x = 0; x < cols; ++x) {
      if (r[x] < 0) continue;
      f[x] = double(r[x] - v) * (r[x] - v) + double(x) * x;
      double s = -std::numeric_limits<double>::infinity();
      while (k >= 0) {
        s = (f[x] - f[hull[k]]) / (2.0 * (x - hull[k]));  // where x's parabola crosses hull[k]'s
        if (s > z[k]) break;
        --k;
      }
      if (k < 0) s = -std::numeric_limits<double>::infinity();
      hull[++k] = x;
      z[k] = s;
    }
    if (k < 0) {
      std::fill(n, n + cols, -1);
      if (d) std::fill(d, d + cols, kInf);
      continue;
    }
    z[k + 1] = std::numeric_limits<double>::infinity();
    for (int q = 0, j = 0; q < cols; ++q) {
      while (z[j + 1] < q) ++j;
      const int x = hull[j];
      const double d2 = double(q - x) * (q - x) + f[x] - double(x) * x;
      const bool within = d2 <= max2;
      n[q] = within ? r[x] * cols + x : -1;
      if (d) d[q] = within ? static_cast<float>(std::sqrt(d2)) : kInf;
    }
  }
}

}  // namespace calica
