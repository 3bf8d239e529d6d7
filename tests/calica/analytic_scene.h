// An analytic test scene for the alignment estimators: axis-aligned boxes
// (Lidar frame: x forward, y left, z up), an optional far wall x = wall_x and
// an optional ground plane z = ground_z, rendered by exact ray casting
// through a USM camera (core/camera_models.h's unprojection, itself tested
// against cv::omnidir) and scanned by the same caster from a spinning-Lidar
// grid. The slab-test caster, rather than sim/'s Embree renderer, keeps the
// truth independent of the renderer (its textures, noise, sampling) and the
// tests within the torch-free libraries' dependencies.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "core/calibration.h"
#include "core/point_cloud_io.h"

namespace calica::test_scene {

struct Box {
  Eigen::Vector3d lo, hi;
};

struct AnalyticScene {
  std::vector<Box> boxes;
  double wall_x = 30.0;     // <= 0: no wall
  double ground_z = 0.0;    // >= 0: no ground
  // Grey levels of what a ray hits; 0 where it hits nothing.
  uint8_t box_grey = 220, wall_grey = 60, ground_grey = 130;
};

// A USM rig at a test-sized resolution (640 x 240, xi 0.5, centre
// magnification g = 400 px) looking along the Lidar's x axis, the camera
// `translation` [m] from the Lidar in the camera frame.
inline Calibration TestRig(const Eigen::Vector3d& translation) {
  Calibration t;
  t.width = 640;
  t.height = 240;
  t.xi = 0.5;
  t.f = 400.0 * (1.0 + t.xi);
  t.cx = 319.5;
  t.cy = 119.5;
  Eigen::Matrix3d r;  // camera x right, y down, z forward from the Lidar axes
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  t.cam_from_lidar = Rigid3d(Eigen::Quaterniond(r), translation);
  return t;
}

enum Hit { kNothing = -1, kBox = 0, kWall = 1, kGround = 2 };

// First hit along the unit ray d from `origin`; distance in *t_hit.
inline Hit Cast(const AnalyticScene& s, const Eigen::Vector3d& origin, const Eigen::Vector3d& d, double* t_hit) {
  double best = 1e30;
  Hit what = kNothing;
  for (const Box& b : s.boxes) {  // slab test
    double t0 = 0, t1 = 1e30;
    bool hit = true;
    for (int a = 0; a < 3 && hit; ++a) {
      const double lo = b.lo[a] - origin[a], hi = b.hi[a] - origin[a];
      if (std::abs(d[a]) < 1e-12) {
        hit = lo <= 0 && 0 <= hi;
        continue;
      }
      double ta = lo / d[a], tb = hi / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      hit = t0 <= t1;
    }
    if (hit && t0 < best) best = t0, what = kBox;
  }
  if (s.wall_x > 0 && d.x() > 0) {
    const double t = (s.wall_x - origin.x()) / d.x();
    if (t > 0 && t < best) best = t, what = kWall;
  }
  if (s.ground_z < 0 && d.z() < 0) {
    const double t = (s.ground_z - origin.z()) / d.z();
    if (t > 0 && t < best) best = t, what = kGround;
  }
  *t_hit = best;
  return what;
}

inline cv::Mat Render(const Calibration& theta, const AnalyticScene& s) {
  cv::Mat img(theta.height, theta.width, CV_8UC1, cv::Scalar(0));
  const auto params = theta.UsmParams();
  const Rigid3d lidar_from_cam = theta.cam_from_lidar.Inverse();
  const uint8_t grey[3] = {s.box_grey, s.wall_grey, s.ground_grey};
  for (int v = 0; v < img.rows; ++v) {
    for (int u = 0; u < img.cols; ++u) {
      const auto ray = CamFromImg(CameraModelId::kUsm, params.data(), Eigen::Vector2d(u, v));
      if (!ray) continue;
      double t;
      const Hit what = Cast(s, lidar_from_cam.translation, lidar_from_cam.rotation * *ray, &t);
      if (what != kNothing) img.at<uint8_t>(v, u) = grey[what];
    }
  }
  return img;
}

// A spinning Lidar at the origin: elevations el_lo..el_hi by el_step,
// azimuths -70..70 deg by 0.17 deg. Reflectance: the hit surface's grey
// level / 255 (the same albedo the camera sees).
inline LidarCloud Scan(const AnalyticScene& s, double el_lo = -10.0, double el_hi = 10.0, double el_step = 0.4) {
  LidarCloud cloud;
  for (double el = el_lo; el <= el_hi + 1e-9; el += el_step) {
    for (double az = -70.0; az <= 70.0; az += 0.17) {
      const double a = az * M_PI / 180, e = el * M_PI / 180;
      const Eigen::Vector3d d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
      double t;
      const Hit what = Cast(s, Eigen::Vector3d::Zero(), d, &t);
      if (what == kNothing) continue;
      const Eigen::Vector3d p = t * d;
      const uint8_t grey[3] = {s.box_grey, s.wall_grey, s.ground_grey};
      cloud.push_back({float(p.x()), float(p.y()), float(p.z()), grey[what] / 255.0f});
    }
  }
  return cloud;
}

}  // namespace calica::test_scene
