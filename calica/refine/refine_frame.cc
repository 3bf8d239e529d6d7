// RefineFrame construction (calica/refine/refine.h): the Lidar side (edge
// points of the sweep's depth discontinuities) and the image side (sub-pixel
// Canny edges and their oriented, normalised distance maps).
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "calica/refine/nearest_site.h"
#include "calica/refine/refine.h"
#include "calica/refine/refine_internal.h"
#include "core/error.h"

namespace calica {

using refine_internal::AngleToBin;
using refine_internal::NearestBin;

// ---------------------------------------------------------------------------
// Lidar edge points.

std::vector<LidarEdgePoint> LidarEdgePoints(const LidarCloud& cloud, const RefineOptions& o) {
  // A dense (elevation row, azimuth column) grid of the nearest return per
  // cell (-1: empty); rows span the sweep's elevations.
  const int n_az = static_cast<int>(std::ceil(360.0 / o.azimuth_bin_deg));
  std::vector<double> range(cloud.size()), elevation(cloud.size());
  std::vector<int> row_of(cloud.size(), 0), col_of(cloud.size(), -1);
  int row_min = std::numeric_limits<int>::max(), row_max = std::numeric_limits<int>::min();
  for (size_t i = 0; i < cloud.size(); ++i) {
    const LidarPoint& p = cloud[i];
    range[i] = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    if (!(range[i] > 0.5)) continue;  // self-returns and empty points
    const double az = std::atan2(double(p.y), double(p.x)) * 180.0 / M_PI + 180.0;  // [0, 360]
    elevation[i] = std::asin(std::clamp(double(p.z) / range[i], -1.0, 1.0)) * 180.0 / M_PI;
    col_of[i] = std::min(n_az - 1, static_cast<int>(az / o.azimuth_bin_deg));
    row_of[i] = static_cast<int>(std::floor(elevation[i] / o.elevation_bin_deg));
    row_min = std::min(row_min, row_of[i]);
    row_max = std::max(row_max, row_of[i]);
  }
  std::vector<LidarEdgePoint> out;
  if (row_min > row_max) return out;
  const int n_rows = row_max - row_min + 1;
  std::vector<int> grid(static_cast<size_t>(n_rows) * n_az, -1);
  auto cell = [&](int row, int col) -> int& { return grid[static_cast<size_t>(row - row_min) * n_az + col]; };
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (col_of[i] < 0) continue;
    int& c = cell(row_of[i], col_of[i]);
    if (c < 0 || range[i] < range[c]) c = static_cast<int>(i);
  }
  auto unit = [&](int i) -> Eigen::Vector3d { return cloud[i].position() / range[i]; };
  auto jump_of = [&](int near) { return std::max(o.min_jump_m, o.rel_jump * range[near]); };
  auto emit = [&](int near, int far, bool across_rows) {
    out.push_back({range[near] * (unit(near) + unit(far)).normalized(), range[near] * unit(far), across_rows, range[far]});
  };
  // Along rows: the nearest neighbouring return on each side decides.
  for (int row = row_min; row <= row_max; ++row) {
    for (int col = 0; col < n_az; ++col) {
      const int i = cell(row, col);
      if (i < 0) continue;
      for (int side : {-1, 1}) {
        for (int g = 1; g <= o.max_gap_bins; ++g) {
          const int k = cell(row, ((col + side * g) % n_az + n_az) % n_az);
          if (k < 0) continue;
          if (range[k] - range[i] > jump_of(i)) emit(i, k, false);
          break;
        }
      }
    }
  }
  // Across rows: per column, the occupied cells in rising elevation.
  // Position in the column's vertical plane: (horizontal distance, height).
  auto planar = [&](int i) { return Eigen::Vector2d(std::hypot(double(cloud[i].x), double(cloud[i].y)), double(cloud[i].z)); };
  std::vector<int> idx;
  for (int col = 0; col < n_az; ++col) {
    idx.clear();
    for (int row = row_min; row <= row_max; ++row)
      if (const int i = cell(row, col); i >= 0) idx.push_back(i);
    for (size_t k = 0; k + 1 < idx.size(); ++k) {
      const int a = idx[k], b = idx[k + 1];
      if (elevation[b] - elevation[a] > o.max_row_gap_deg) continue;
      const bool a_near = range[a] < range[b];
      const int near = a_near ? a : b, far = a_near ? b : a;
      if (range[far] - range[near] <= jump_of(near)) continue;
      // The next return beyond the near one, on the near side.
      const long beyond_k = a_near ? long(k) - 1 : long(k) + 2;
      if (beyond_k < 0 || beyond_k >= long(idx.size())) continue;
      const int beyond = idx[beyond_k];
      if (std::abs(elevation[beyond] - elevation[near]) > o.max_row_gap_deg) continue;
      // Distance of the far return from the line through near and beyond.
      const Eigen::Vector2d pn = planar(near), pb = planar(beyond), pf = planar(far);
      const Eigen::Vector2d dir = pn - pb;
      if (dir.norm() < 1e-6) continue;
      const Eigen::Vector2d d = dir.normalized();
      const Eigen::Vector2d w = pf - pn;
      if (std::abs(w.x() * d.y() - w.y() * d.x()) > jump_of(near)) emit(near, far, true);
    }
  }
  return out;
}

namespace {

// atan2 to within 1.7e-6 rad (a minimax polynomial of atan on [0, 1] and the
// octant symmetries): only the column of a candidate return, whose gap test
// is exact, so that the window's returns cost no libm atan2 each.
double FastAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  if (ax == 0 && ay == 0) return 0;
  const bool steep = ay > ax;
  const double z = steep ? ax / ay : ay / ax, z2 = z * z;
  double a = z * (0.99997726 + z2 * (-0.33262347 + z2 * (0.19354346 + z2 * (-0.11643287 + z2 * (0.05265332 + z2 * -0.01172120)))));
  if (steep) a = M_PI / 2 - a;
  if (x < 0) a = M_PI - a;
  return y < 0 ? -a : a;
}

// fn(0) .. fn(n - 1) on up to `workers` threads, each index once; the first
// exception in index order is rethrown after all have run. fn(i) must touch
// only what index i owns.
void ForEachIndex(size_t n, int workers, const std::function<void(size_t)>& fn) {
  if (workers <= 1 || n <= 1) {
    for (size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::vector<std::thread> pool;
  std::atomic<size_t> next{0};
  std::vector<std::exception_ptr> failure(n);
  for (int w = 0; w < std::min<int>(workers, static_cast<int>(n)); ++w)
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < n;) {
        try {
          fn(i);
        } catch (...) {
          failure[i] = std::current_exception();
        }
      }
    });
  for (auto& t : pool) t.join();
  for (const auto& f : failure)
    if (f) std::rethrow_exception(f);
}

}  // namespace

void PlaceEdgePointsWithWindow(std::vector<RefineFrame>* frames, const RefineOptions& o, size_t first_placed) {
  if (frames->size() < 2 || o.place_frames <= 0 || first_placed >= frames->size()) return;
  for (const RefineFrame& f : *frames)
    if (!f.world_from_lidar || !f.returns) return;
  const int n_az = static_cast<int>(std::ceil(360.0 / o.azimuth_bin_deg));
  auto column_of = [&](double y, double x) {
    const double az = FastAtan2(y, x) * 180.0 / M_PI + 180.0;
    return std::clamp(static_cast<int>(az / o.azimuth_bin_deg), 0, n_az - 1);
  };
  auto column = [&](const Eigen::Vector3d& d) { return column_of(d.y(), d.x()); };
  auto wrap = [&](int c) { return (c % n_az + n_az) % n_az; };
  // A return beside the gap by up to half an azimuth cell samples the same edge.
  const double half_width = 0.5 * o.azimuth_bin_deg * M_PI / 180.0;
  // Frame k reads the other frames' returns and poses and writes only its own
  // edge points, so frames are placed in parallel.
  auto place = [&](size_t k) {
    RefineFrame& fk = (*frames)[k];
    // The columns that hold an across-row gap, and the other frames' returns
    // in them, in frame k's Lidar frame.
    std::vector<uint8_t> wanted(n_az, 0);
    bool any = false;
    for (const LidarEdgePoint& e : fk.edge_points) {
      if (!e.across_rows) continue;
      any = true;
      for (const Eigen::Vector3d& d : {e.point, e.across})
        for (int dc = -1; dc <= 1; ++dc) wanted[wrap(column(d) + dc)] = 1;
    }
    if (!any) return;
    std::vector<std::vector<Eigen::Vector3f>> by_column(n_az);
    // The place_frames frames nearest to k in window order (the window's ends
    // take theirs from one side).
    const int n_frames = static_cast<int>(frames->size()), others = std::min(o.place_frames, n_frames - 1);
    const int first = std::clamp(static_cast<int>(k) - others / 2, 0, n_frames - 1 - others);
    for (int j = first; j <= first + others; ++j) {
      if (j == static_cast<int>(k)) continue;
      const Rigid3d k_from_j = fk.world_from_lidar->Inverse() * *(*frames)[j].world_from_lidar;
      const Eigen::Matrix3f r = k_from_j.rotation.toRotationMatrix().cast<float>();
      const Eigen::Vector3f t = k_from_j.translation.cast<float>();
      for (const Eigen::Vector3f& p : *(*frames)[j].returns) {
        const Eigen::Vector3f q = r * p + t;
        if (!(q.x() > 0.5f)) continue;
        const int c = column_of(q.y(), q.x());
        if (wanted[c]) by_column[c].push_back(q);
      }
    }
    for (LidarEdgePoint& e : fk.edge_points) {
      if (!e.across_rows) continue;
      const double r_near = e.point.norm();
      if (!(r_near > 0) || !(e.far_range_m > r_near)) continue;
      // The near beam is the mirror image of the far one about the midway direction.
      const Eigen::Vector3d m = e.point / r_near, u_far = e.across.normalized();
      const Eigen::Vector3d u_near = (2 * m.dot(u_far) * m - u_far).normalized();
      const Eigen::Vector3d axis = u_near.cross(u_far);
      const double gap = std::atan2(axis.norm(), u_near.dot(u_far));
      if (!(gap > 1e-9)) continue;
      const Eigen::Vector3d w = axis.normalized();  // normal of the gap's great circle
      const Eigen::Vector3d v = w.cross(u_near);    // along the gap, unit
      const double r_mid = 0.5 * (r_near + e.far_range_m);
      double s_max = 0;
      int n = 0;
      const int c0 = column(u_near), c1 = column(u_far);
      const int lo = std::min(c0, c1), hi = std::max(c0, c1);
      auto scan = [&](int c) {
        for (const Eigen::Vector3f& qf : by_column[wrap(c)]) {
          const Eigen::Vector3d q = qf.cast<double>();
          const double r = q.norm();
          const Eigen::Vector3d d = q / r;
          if (std::abs(d.dot(w)) > half_width) continue;
          const double s = std::atan2(d.dot(v), d.dot(u_near)) / gap;
          if (!(s > 0 && s < 1)) continue;
          ++n;
          if (r < r_mid) s_max = std::max(s_max, s);
        }
      };
      if (hi - lo > n_az / 2) {  // the gap straddles the column seam
        for (int c : {hi - 1, hi, hi + 1, lo - 1, lo, lo + 1}) scan(c);
      } else {
        for (int c = lo - 1; c <= hi + 1; ++c) scan(c);
      }
      if (n == 0) continue;
      const double rest = 1 - s_max, rate_rest = n * rest;
      // (the mean of the truncated exponential; rest / 2 in the limit of a short rest)
      const double mean_beyond = rate_rest < 1e-6 ? 0.5 * rest : 1.0 / n - rest / std::expm1(rate_rest);
      const double a = std::clamp(s_max + mean_beyond, 0.0, 1.0) * gap;
      e.point = r_near * (std::cos(a) * u_near + std::sin(a) * v);
    }
  };
  ForEachIndex(frames->size() - first_placed, o.threads, [&](size_t i) { place(first_placed + i); });
}

// ---------------------------------------------------------------------------
// Image side.

namespace refine_internal {

double AngleToBin(double angle, int bin) {
  double d = std::fmod(std::abs(angle - bin * M_PI / kRefineOrientationBins), M_PI);
  return std::min(d, M_PI - d);
}

int NearestBin(double dx, double dy) {
  // The line's angle in bin widths, t in [-K, K]; its nearest centre is
  // round(t) modulo K (K = kRefineOrientationBins: -K, 0 and K are bin 0).
  const double t = std::atan2(dy, dx) * (kRefineOrientationBins / M_PI);
  const int b = static_cast<int>(std::lround(t)) % kRefineOrientationBins;
  return b < 0 ? b + kRefineOrientationBins : b;
}

}  // namespace refine_internal

namespace {

float Bilinear(const cv::Mat& m, double u, double v) {
  const int u0 = std::clamp(static_cast<int>(std::floor(u)), 0, m.cols - 2);
  const int v0 = std::clamp(static_cast<int>(std::floor(v)), 0, m.rows - 2);
  const double a = std::clamp(u - u0, 0.0, 1.0), b = std::clamp(v - v0, 0.0, 1.0);
  return static_cast<float>((1 - a) * (1 - b) * m.at<float>(v0, u0) + a * (1 - b) * m.at<float>(v0, u0 + 1) +
                            (1 - a) * b * m.at<float>(v0 + 1, u0) + a * b * m.at<float>(v0 + 1, u0 + 1));
}

// Orientation bin centres k * 45 deg (mod 180); a direction belongs to every
// bin within 33.75 deg of its centre (so 1 or 2 bins).
constexpr double kBinHalfWidth = 33.75 * M_PI / 180.0;

// A Canny pixel moved to its sub-pixel place: the edge passes through
// `point` [px] across the unit gradient direction `normal`.
// Canny marks the pixel on one side of a step, so its pixel centres sit
// half a pixel off the true edge, always on the same side for a given
// orientation: a rotation bias of 0.5 px / g (0.07 deg at g = 400 px). Each
// edge pixel is moved along its gradient direction n to the vertex of the
// parabola through the gradient magnitude at -n, 0, +n (|offset| <= 0.5 px).
struct EdgeLine {
  int u, v;  // the Canny pixel
  Eigen::Vector2d point, normal;
  unsigned bins = 0;  // bit b set: the edge belongs to orientation bin b
};

std::vector<EdgeLine> SubPixelEdges(const cv::Mat& grey, const cv::Mat& edges) {
  std::vector<EdgeLine> lines;
  if (grey.cols < 2 || grey.rows < 2) return lines;
  cv::Mat gx, gy, mag;
  cv::Sobel(grey, gx, CV_32F, 1, 0, 3);
  cv::Sobel(grey, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, mag);
  for (int v = 0; v < edges.rows; ++v) {
    for (int u = 0; u < edges.cols; ++u) {
      if (!edges.at<uint8_t>(v, u)) continue;
      Eigen::Vector2d n(gx.at<float>(v, u), gy.at<float>(v, u));
      if (n.norm() < 1e-6) continue;
      n.normalize();
      EdgeLine e{u, v, Eigen::Vector2d(u, v), n};
      const double angle = std::atan2(n.y(), n.x());
      for (int b = 0; b < kRefineOrientationBins; ++b)
        if (AngleToBin(angle, b) <= kBinHalfWidth) e.bins |= 1u << b;
      const double m0 = mag.at<float>(v, u);
      const double mm = Bilinear(mag, u - n.x(), v - n.y()), mp = Bilinear(mag, u + n.x(), v + n.y());
      const double den = mm - 2 * m0 + mp;
      if (den < -1e-9) e.point += std::clamp(0.5 * (mm - mp) / den, -0.5, 0.5) * n;
      lines.push_back(e);
    }
  }
  return lines;
}

// CV_32S: at each edge line's pixel its index into `lines`, -1 elsewhere.
cv::Mat LineIndexImage(const std::vector<EdgeLine>& lines, cv::Size size) {
  cv::Mat line_at(size, CV_32S, cv::Scalar(-1));
  for (size_t k = 0; k < lines.size(); ++k) line_at.at<int>(lines[k].v, lines[k].u) = static_cast<int>(k);
  return line_at;
}

// The distance [px] of every pixel to the nearest sub-pixel edge of
// orientation bin `bin`, CV_32F, <= cap: the distance to a unit segment
// through the edge's point along the edge (perpendicular distance near the
// edge, smooth across it). The nearest edge pixel of each pixel is the exact
// Euclidean one (NearestSiteTransform).
// line_at: LineIndexImage(lines, size).
cv::Mat OrientedEdgeDistance(const std::vector<EdgeLine>& lines, const cv::Mat& line_at, cv::Size size, int bin, double cap) {
  cv::Mat d_out(size, CV_32F, cv::Scalar(cap));
  cv::Mat sites(size, CV_8U, cv::Scalar(0));  // the bin's edge pixels
  bool any = false;
  for (const EdgeLine& e : lines) {
    if (!(e.bins & (1u << bin))) continue;
    sites.at<uint8_t>(e.v, e.u) = 1;
    any = true;
  }
  if (!any) return d_out;
  // Each unit segment lies within sqrt(2) px of its pixel (its point <= 0.5 px
  // across, its ends 0.5 px along), so every pixel within cap of a segment is
  // within cap + 2 px of an edge pixel.
  cv::Mat nearest;
  NearestSiteTransform(sites, static_cast<float>(cap + 2), /*distance=*/nullptr, &nearest);
  const int* line_of = line_at.ptr<int>();
  for (int v = 0; v < d_out.rows; ++v) {
    const int* nv = nearest.ptr<int>(v);
    float* dv = d_out.ptr<float>(v);
    for (int u = 0; u < d_out.cols; ++u) {
      if (nv[u] < 0) continue;
      const EdgeLine& e = lines[line_of[nv[u]]];
      const double du = u - e.point.x(), dvv = v - e.point.y();
      const double dn = du * e.normal.x() + dvv * e.normal.y();
      const double dt = std::max(0.0, std::abs(du * e.normal.y() - dvv * e.normal.x()) - 0.5);
      dv[u] = static_cast<float>(std::min(cap, std::sqrt(dn * dn + dt * dt)));
    }
  }
  return d_out;
}

// The residual map of one bin and cap from the bin's distance map D (any
// cap >= `cap`): min(D, cap) normalised by its local level, D * (global RMS /
// local RMS), the local RMS over a (4 cap + 1)^2 box, the factor at most 5;
// CV_16U in steps of RefineDistanceStep(cap). *global_rms: the truncated
// map's RMS over all pixels.
cv::Mat NormalisedMap(const cv::Mat& distance, double cap, double* global_rms) {
  cv::Mat d, local;
  cv::min(distance, cap, d);
  cv::multiply(d, d, local);
  const double rms = std::sqrt(cv::mean(local)[0]);
  *global_rms = rms;
  const float per_step = static_cast<float>(1.0 / RefineDistanceStep(cap));
  cv::Mat out(d.size(), CV_16U);
  if (!(rms > 0)) {  // an edge at every pixel: nothing to normalise
    d.convertTo(out, CV_16U, per_step);
    return out;
  }
  const int k = 2 * static_cast<int>(std::lround(2 * cap)) + 1;
  cv::boxFilter(local, local, CV_32F, cv::Size(k, k), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::max(local, rms * rms / 25.0, local);
  cv::sqrt(local, local);
  const float r = static_cast<float>(rms) * per_step;
  for (int v = 0; v < d.rows; ++v) {
    const float* dv = d.ptr<float>(v);
    const float* lv = local.ptr<float>(v);
    uint16_t* ov = out.ptr<uint16_t>(v);
    for (int u = 0; u < d.cols; ++u) ov[u] = cv::saturate_cast<uint16_t>(dv[u] * (r / lv[u]));
  }
  return out;
}

// The frame's Lidar side: edge points (strided to max_points_per_frame) and
// intensity points (strided to max_intensity_points), both in front of the
// Lidar. It reads nothing of the image.
void LidarSide(const LidarCloud& cloud_in_lidar, const RefineOptions& options, RefineFrame* frame) {
  const std::vector<LidarEdgePoint> points = LidarEdgePoints(cloud_in_lidar, options);
  // Only points in the Lidar's forward half-space can reach a forward
  // camera; the stride keeps the cost bounded.
  std::vector<LidarEdgePoint> front;
  for (const auto& p : points)
    if (p.point.x() > 0) front.push_back(p);
  const size_t stride = std::max<size_t>(1, (front.size() + options.max_points_per_frame - 1) / options.max_points_per_frame);
  for (size_t i = 0; i < front.size(); i += stride) frame->edge_points.push_back(front[i]);
  size_t n_front = 0;
  for (const LidarPoint& p : cloud_in_lidar) n_front += p.x > 0.5;
  auto returns = std::make_shared<std::vector<Eigen::Vector3f>>();
  returns->reserve(n_front);
  for (const LidarPoint& p : cloud_in_lidar)
    if (p.x > 0.5) returns->emplace_back(p.x, p.y, p.z);
  frame->returns = std::move(returns);
  const size_t istride = std::max<size_t>(1, (n_front + options.max_intensity_points - 1) / options.max_intensity_points);
  size_t k = 0;
  for (const LidarPoint& p : cloud_in_lidar)
    if (p.x > 0.5 && k++ % istride == 0 && std::isfinite(p.reflectance))
      frame->intensity_points.emplace_back(p.x, p.y, p.z, p.reflectance);
}
}  // namespace

double RefineDistanceStep(double cap_px) { return 5.0 * cap_px / 65535.0; }

RefineFrame MakeRefineFrame(const cv::Mat& image, const LidarCloud& cloud_in_lidar, const RefineOptions& options) {
  if (std::string e = options.Check(); !e.empty()) throw ConfigError(e);
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("MakeRefineFrame: need a non-empty 8-bit 1- or 3-channel image");
  RefineFrame frame;
  // With a second thread, the Lidar side runs beside the image side (they
  // write disjoint fields of `frame`).
  std::future<void> lidar_side;
  if (options.threads > 1)
    lidar_side = std::async(std::launch::async, [&] { LidarSide(cloud_in_lidar, options, &frame); });
  if (image.channels() == 3) cv::cvtColor(image, frame.grey, cv::COLOR_BGR2GRAY);
  else frame.grey = image;  // shared, read only
  cv::Mat grey, edges;  // grey: blurred, for the edges
  if (options.clahe_clip_limit > 0) {
    cv::Mat equalised;
    cv::createCLAHE(options.clahe_clip_limit, cv::Size(options.clahe_tiles, options.clahe_tiles))->apply(frame.grey, equalised);
    cv::GaussianBlur(equalised, grey, cv::Size(3, 3), 0);
  } else {
    cv::GaussianBlur(frame.grey, grey, cv::Size(3, 3), 0);
  }
  cv::Canny(grey, edges, options.canny_low, options.canny_high);
  frame.width = image.cols;
  frame.height = image.rows;
  frame.caps_px = options.caps_px;
  frame.image_edge_pixels = cv::countNonZero(edges);
  {
    std::vector<cv::Point> pixels;
    if (frame.image_edge_pixels > 0) cv::findNonZero(edges, pixels);
    const size_t stride = std::max<size_t>(1, (pixels.size() + 3999) / 4000);
    for (size_t i = 0; i < pixels.size(); i += stride) frame.image_edge_samples.emplace_back(pixels[i].x, pixels[i].y);
  }
  const std::vector<EdgeLine> lines = SubPixelEdges(grey, edges);
  const cv::Mat line_at = LineIndexImage(lines, image.size());
  const size_t n_levels = options.caps_px.size();
  frame.distance.resize(n_levels);
  frame.outside_px.resize(n_levels);
  const double max_cap = *std::max_element(options.caps_px.begin(), options.caps_px.end());
  // The bins are independent: up to `threads` of them at once (each thread
  // writes only its bin's maps).
  ForEachIndex(kRefineOrientationBins, options.threads, [&](size_t b) {
    const cv::Mat distance = OrientedEdgeDistance(lines, line_at, image.size(), static_cast<int>(b), max_cap);
    for (size_t l = 0; l < n_levels; ++l)
      frame.distance[l][b] = NormalisedMap(distance, options.caps_px[l], &frame.outside_px[l][b]);
  });
  if (lidar_side.valid()) lidar_side.get();
  else LidarSide(cloud_in_lidar, options, &frame);
  return frame;
}

}  // namespace calica
