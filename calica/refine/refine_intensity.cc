// The intensity cue of the refinement (calica/refine/refine.h): normalised
// information distance between the sweep's reflectance and the image grey,
// and its coordinate descent over ln g and the rotation.
#include <algorithm>
#include <cmath>
#include <Eigen/Geometry>
#include <vector>

#include "calica/refine/refine.h"
#include "calica/refine/refine_internal.h"

namespace calica {

namespace {

// Bin edges at the 16-quantiles of `v` (15 inner edges).
std::vector<float> QuantileEdges(std::vector<float> v, int bins) {
  std::vector<float> edges;
  if (v.empty()) return edges;
  std::sort(v.begin(), v.end());
  for (int b = 1; b < bins; ++b) edges.push_back(v[std::min(v.size() - 1, v.size() * b / bins)]);
  return edges;
}

int BinOf(const std::vector<float>& edges, float x) {
  return static_cast<int>(std::upper_bound(edges.begin(), edges.end(), x) - edges.begin());
}

double Entropy(const std::vector<double>& h, double n) {
  double e = 0;
  for (double c : h)
    if (c > 0) e -= c / n * std::log(c / n);
  return e;
}

}  // namespace

double IntensityNid(const std::vector<RefineFrame>& frames, const Calibration& theta, int max_points) {
  constexpr int kBins = 16;
  size_t total = 0;
  for (const RefineFrame& f : frames) total += f.grey.empty() ? 0 : f.intensity_points.size();
  const size_t stride = max_points > 0 ? std::max<size_t>(1, (total + max_points - 1) / max_points) : 1;
  std::vector<float> grey, refl;
  for (const RefineFrame& f : frames) {
    if (f.grey.empty()) continue;
    for (size_t i = 0; i < f.intensity_points.size(); i += stride) {
      const Eigen::Vector4f& p = f.intensity_points[i];
      const auto uv = theta.ProjectLidarPoint(p.head<3>().cast<double>());
      if (!uv || !(uv->x() >= 0 && uv->x() <= f.width - 2 && uv->y() >= 0 && uv->y() <= f.height - 2)) continue;
      const int u0 = static_cast<int>(uv->x()), v0 = static_cast<int>(uv->y());
      const float a = static_cast<float>(uv->x() - u0), b = static_cast<float>(uv->y() - v0);
      const uint8_t* r0 = f.grey.ptr<uint8_t>(v0);
      const uint8_t* r1 = f.grey.ptr<uint8_t>(v0 + 1);
      grey.push_back((1 - a) * (1 - b) * r0[u0] + a * (1 - b) * r0[u0 + 1] + (1 - a) * b * r1[u0] + a * b * r1[u0 + 1]);
      refl.push_back(p[3]);
    }
  }
  if (grey.size() < 100) return 1.0;
  const std::vector<float> ge = QuantileEdges(grey, kBins), re = QuantileEdges(refl, kBins);
  std::vector<double> joint(kBins * kBins, 0), hg(kBins, 0), hr(kBins, 0);
  for (size_t i = 0; i < grey.size(); ++i) {
    const int g = BinOf(ge, grey[i]), r = BinOf(re, refl[i]);
    joint[g * kBins + r] += 1, hg[g] += 1, hr[r] += 1;
  }
  const double n = static_cast<double>(grey.size());
  const double h_joint = Entropy(joint, n);
  if (!(h_joint > 0)) return 1.0;
  return 2.0 - (Entropy(hg, n) + Entropy(hr, n)) / h_joint;
}

namespace refine_internal {

// Coordinate descent of IntensityNid over (ln g, pitch, yaw, roll) around
// `from` (xi, t held): per coordinate a line scan of +-range in `steps`
// steps, three rounds at a third of the previous range each.
Calibration NidDescent(const std::vector<RefineFrame>& frames, const Calibration& from, const RefineOptions& o, double* nid) {
  Calibration best = from;
  double best_nid = IntensityNid(frames, best);
  double rot = o.nid_rot_deg, lng = o.nid_g_range;
  for (int round = 0; round < 3; ++round, rot /= 3, lng /= 3) {
    for (int coord = 0; coord < 4; ++coord) {
      const Calibration centre = best;
      constexpr int kSteps = 15;
      for (int i = -kSteps; i <= kSteps; ++i) {
        if (i == 0) continue;
        Calibration t = centre;
        if (coord == 0) {
          const double g = centre.f / (1 + centre.xi) * std::exp(lng * i / kSteps);
          t.f = g * (1 + centre.xi);
        } else {  // camera-side rotation, t held (the solve's parameters: (Exp(omega) R, t))
          const Eigen::Matrix3d r = Eigen::AngleAxisd(rot * i / kSteps * M_PI / 180, Eigen::Vector3d::Unit(coord - 1)).toRotationMatrix();
          t.cam_from_lidar = Rigid3d(Eigen::Quaterniond(r) * centre.cam_from_lidar.rotation, centre.cam_from_lidar.translation);
        }
        const double v = IntensityNid(frames, t);
        if (v < best_nid) best_nid = v, best = t;
      }
    }
  }
  *nid = best_nid;
  return best;
}

}  // namespace refine_internal

}  // namespace calica
