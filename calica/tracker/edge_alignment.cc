#include "calica/tracker/edge_alignment.h"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <unordered_map>

#include "core/error.h"

namespace calica {

std::string EdgeAlignmentOptions::Check() const {
  if (!(canny_low > 0 && canny_high >= canny_low)) return "edge alignment: need 0 < canny_low <= canny_high";
  if (!(truncate_px > 0)) return "edge alignment: truncate_px must be > 0";
  if (!(min_jump_m > 0 && rel_jump >= 0)) return "edge alignment: need min_jump_m > 0, rel_jump >= 0";
  if (!(azimuth_bin_deg > 0 && elevation_bin_deg > 0)) return "edge alignment: bin sizes must be > 0";
  if (max_gap_bins < 1) return "edge alignment: max_gap_bins must be >= 1";
  return "";
}

std::string IntrinsicsScanOptions::Check() const {
  if (!(g_range >= 0 && g_step > 0 && xi_range >= 0 && xi_step > 0)) return "intrinsics scan: ranges >= 0, steps > 0";
  return "";
}

namespace {

// Near points of depth discontinuities along the azimuth (see the header).
std::vector<Eigen::Vector3d> LidarEdgePoints(const LidarCloud& cloud, const EdgeAlignmentOptions& o) {
  const int n_az = static_cast<int>(std::ceil(360.0 / o.azimuth_bin_deg));
  // (elevation row, azimuth column) -> the nearest return there.
  struct Cell {
    int row, col, index;
  };
  std::unordered_map<int64_t, Cell> cell;
  std::vector<double> range(cloud.size());
  auto key = [n_az](int row, int col) { return static_cast<int64_t>(row) * n_az + col; };
  for (size_t i = 0; i < cloud.size(); ++i) {
    const LidarPoint& p = cloud[i];
    range[i] = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    if (!(range[i] > 0)) continue;
    const double az = std::atan2(p.y, p.x) * 180.0 / M_PI + 180.0;  // [0, 360]
    const double el = std::atan2(p.z, std::hypot(p.x, p.y)) * 180.0 / M_PI;
    const int col = std::min(n_az - 1, static_cast<int>(az / o.azimuth_bin_deg));
    const int row = static_cast<int>(std::floor(el / o.elevation_bin_deg));
    auto [it, inserted] = cell.emplace(key(row, col), Cell{row, col, static_cast<int>(i)});
    if (!inserted && range[i] < range[it->second.index]) it->second.index = static_cast<int>(i);
  }
  std::vector<Eigen::Vector3d> out;
  for (const auto& [k, c] : cell) {
    const int i = c.index;
    const double jump = std::max(o.min_jump_m, o.rel_jump * range[i]);
    bool edge = false;
    for (int side : {-1, 1}) {
      for (int g = 1; g <= o.max_gap_bins && !edge; ++g) {
        const auto it = cell.find(key(c.row, ((c.col + side * g) % n_az + n_az) % n_az));
        if (it == cell.end()) continue;
        edge = range[it->second.index] - range[i] > jump;
        break;  // the nearest neighbouring return decides
      }
    }
    if (edge) out.push_back(cloud[i].position());
  }
  return out;
}

}  // namespace

EdgeFrame MakeEdgeFrame(const cv::Mat& image, const LidarCloud& cloud_in_lidar, const EdgeAlignmentOptions& options) {
  if (std::string e = options.Check(); !e.empty()) throw ConfigError(e);
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("MakeEdgeFrame: need a non-empty 8-bit 1- or 3-channel image");
  cv::Mat grey, edges;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else grey = image.clone();
  cv::GaussianBlur(grey, grey, cv::Size(3, 3), 0);
  cv::Canny(grey, edges, options.canny_low, options.canny_high);
  EdgeFrame frame;
  // distanceTransform measures the distance to the nearest zero pixel.
  cv::distanceTransform(255 - edges, frame.distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::min(frame.distance, options.truncate_px, frame.distance);
  frame.truncate_px = options.truncate_px;
  frame.edge_points_in_lidar = LidarEdgePoints(cloud_in_lidar, options);
  return frame;
}

double EdgeAlignmentCost(const EdgeFrame& frame, const Calibration& theta) {
  if (frame.edge_points_in_lidar.empty()) return std::numeric_limits<double>::infinity();
  if (theta.width != frame.distance.cols || theta.height != frame.distance.rows)
    throw std::invalid_argument("EdgeAlignmentCost: theta's image size is not the frame's");
  double sum = 0;
  for (const Eigen::Vector3d& p : frame.edge_points_in_lidar) {
    const std::optional<Eigen::Vector2d> uv = theta.ProjectLidarPoint(p);
    if (!uv || !theta.InImage(*uv)) {
      sum += frame.truncate_px;
      continue;
    }
    const int u = std::clamp(static_cast<int>(std::lround(uv->x())), 0, frame.distance.cols - 1);
    const int v = std::clamp(static_cast<int>(std::lround(uv->y())), 0, frame.distance.rows - 1);
    sum += frame.distance.at<float>(v, u);
  }
  return sum / frame.edge_points_in_lidar.size();
}

IntrinsicsScan ScanIntrinsics(const std::vector<EdgeFrame>& frames, const std::vector<Calibration>& thetas,
                              double centre_f, double centre_xi, const IntrinsicsScanOptions& o) {
  if (std::string e = o.Check(); !e.empty()) throw ConfigError(e);
  if (frames.size() != thetas.size() || frames.empty())
    throw std::invalid_argument("ScanIntrinsics: need one theta per frame and at least one frame");
  const double g_c = centre_f / (1.0 + centre_xi);
  auto cost = [&](double g, double xi) {
    double sum = 0;
    for (size_t i = 0; i < frames.size(); ++i) {
      Calibration t = thetas[i];
      t.xi = xi;
      t.f = g * (1.0 + xi);
      sum += EdgeAlignmentCost(frames[i], t);
    }
    return sum;
  };
  IntrinsicsScan best;
  best.cost = std::numeric_limits<double>::infinity();
  best.cost_at_centre = cost(g_c, centre_xi);
  const int na = static_cast<int>(std::floor(o.g_range / o.g_step + 1e-9));
  const int nb = static_cast<int>(std::floor(o.xi_range / o.xi_step + 1e-9));
  for (int ia = -na; ia <= na; ++ia) {
    for (int ib = -nb; ib <= nb; ++ib) {
      const double xi = centre_xi + ib * o.xi_step;
      if (xi < 0) continue;
      const double g = g_c * (1.0 + ia * o.g_step);
      const double c = cost(g, xi);
      if (c < best.cost) best = {g * (1.0 + xi), xi, c, best.cost_at_centre};
    }
  }
  return best;
}

}  // namespace calica
