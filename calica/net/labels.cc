// Label generation in libtorch (see net.h): re-distortion by grid sampling,
// depth images by scatter-min. Everything here is float32 and device-agnostic.
#include <vector>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "calica/net/net.h"
#include "core/error.h"
#include "core/calibration.h"
#include "core/random.h"

namespace calica::net {
namespace {

bool HasDistortion(const Calibration& t) { return t.k[0] != 0 || t.k[1] != 0 || t.k[2] != 0 || t.k[3] != 0; }

// The torch geometry below is CaLiCaNet's, and CaLiCaNet is a USM net: every
// theta here has model USM (MakeBaseFrame refuses others), and ProjectUsm /
// Distort / PixelRays must equal core's UsmModel::Project / RadtanDistort /
// CamFromImg (tests/calica/labels_test.cc: LabelGeometry.ProjectUsmMatchesCore,
// PixelRaysMatchCore). A change to the USM in core/camera_models.h must be
// made here too.

// Mei radtan on m (tensors of equal shape), as core's RadtanDistort.
void Distort(const Calibration& t, const torch::Tensor& mx, const torch::Tensor& my, torch::Tensor* dx,
             torch::Tensor* dy) {
  const torch::Tensor r2 = mx * mx + my * my;
  const torch::Tensor radial = 1.0 + t.k[0] * r2 + t.k[1] * r2 * r2;
  *dx = mx * radial + 2.0 * t.k[2] * mx * my + t.k[3] * (r2 + 2.0 * mx * mx);
  *dy = my * radial + t.k[2] * (r2 + 2.0 * my * my) + 2.0 * t.k[3] * mx * my;
}

}  // namespace

Calibration ScaleCalibration(const Calibration& theta, int width, int height) {
  const double s = static_cast<double>(width) / theta.width;
  Calibration out = theta;
  out.width = width;
  out.height = height;
  out.f = theta.f * s;
  out.cx = (theta.cx + 0.5) * s - 0.5;
  out.cy = (theta.cy + 0.5) * s - 0.5 + 0.5 * (height - theta.height * s);
  return out;
}

std::pair<torch::Tensor, torch::Tensor> ProjectUsm(const torch::Tensor& p, const Calibration& theta) {
  const torch::Tensor x = p.select(1, 0), y = p.select(1, 1), z = p.select(1, 2);
  const torch::Tensor d = torch::sqrt(x * x + y * y + z * z);
  const double xi = theta.xi;
  const double w = xi <= 1.0 ? xi : 1.0 / xi;
  const torch::Tensor den = z + xi * d;
  const torch::Tensor valid = (d > 0) & (z > -w * d) & (den > 1e-9);
  const torch::Tensor den_safe = torch::where(valid, den, torch::ones_like(den));
  torch::Tensor mx = x / den_safe, my = y / den_safe;
  if (HasDistortion(theta)) {
    torch::Tensor dx, dy;
    Distort(theta, mx, my, &dx, &dy);
    mx = dx;
    my = dy;
  }
  return {torch::stack({theta.f * mx + theta.cx, theta.f * my + theta.cy}, 1), valid};
}

std::pair<torch::Tensor, torch::Tensor> PixelRays(const Calibration& theta, torch::Device device) {
  const auto opt = torch::TensorOptions().dtype(torch::kFloat).device(device);
  const torch::Tensor u = torch::arange(theta.width, opt), v = torch::arange(theta.height, opt);
  const std::vector<torch::Tensor> g = torch::meshgrid({v, u}, "ij");
  const torch::Tensor mdx = (g[1] - theta.cx) / theta.f, mdy = (g[0] - theta.cy) / theta.f;
  torch::Tensor mx = mdx, my = mdy;
  if (HasDistortion(theta)) {
    // Fixed-point inversion of radtan (converges for the mild lenses used in
    // training; far beyond the fold it does not, and the residual check
    // below marks those pixels invalid).
    for (int it = 0; it < 30; ++it) {
      const torch::Tensor r2 = mx * mx + my * my;
      const torch::Tensor radial = 1.0 + theta.k[0] * r2 + theta.k[1] * r2 * r2;
      const torch::Tensor tx = 2.0 * theta.k[2] * mx * my + theta.k[3] * (r2 + 2.0 * mx * mx);
      const torch::Tensor ty = theta.k[2] * (r2 + 2.0 * my * my) + 2.0 * theta.k[3] * mx * my;
      mx = (mdx - tx) / radial;
      my = (mdy - ty) / radial;
    }
  }
  torch::Tensor valid = torch::ones_like(mx, torch::kBool);
  if (HasDistortion(theta)) {
    torch::Tensor dx, dy;
    Distort(theta, mx, my, &dx, &dy);
    valid = ((dx - mdx).abs() < 1e-4 / theta.f * 10.0) & ((dy - mdy).abs() < 1e-4 / theta.f * 10.0);
  }
  const torch::Tensor r2 = mx * mx + my * my;
  const double xi = theta.xi;
  const torch::Tensor disc = 1.0 + (1.0 - xi * xi) * r2;
  valid = valid & (disc >= 0);
  const torch::Tensor fac = (xi + torch::sqrt(disc.clamp_min(0))) / (r2 + 1.0);
  const torch::Tensor rays = torch::stack({fac * mx, fac * my, fac - xi}, 2);
  return {rays, valid};
}

std::pair<torch::Tensor, torch::Tensor> ResampleImage(const torch::Tensor& image, const Calibration& source,
                                                      const Calibration& target,
                                                      const Eigen::Quaterniond& source_from_target) {
  CALICA_CHECK(image.dim() == 3 && image.size(1) == source.height && image.size(2) == source.width);
  auto [rays, ray_valid] = PixelRays(target, image.device());
  const int64_t h = target.height, w = target.width;
  torch::Tensor source_rays = rays.reshape({h * w, 3});
  if (!source_from_target.isApprox(Eigen::Quaterniond::Identity(), 0.0))
    source_rays = TransformPoints(source_rays, Rigid3d(source_from_target, Eigen::Vector3d::Zero()));
  auto [uv, valid] = ProjectUsm(source_rays, source);
  const torch::Tensor u = uv.select(1, 0), v = uv.select(1, 1);
  valid = valid & ray_valid.reshape({h * w}) & (u >= 0) & (u <= source.width - 1) & (v >= 0) & (v <= source.height - 1);
  const torch::Tensor gx = torch::where(valid, 2.0 * u / (source.width - 1) - 1.0, torch::full_like(u, -2.0));
  const torch::Tensor gy = torch::where(valid, 2.0 * v / (source.height - 1) - 1.0, torch::full_like(v, -2.0));
  const torch::Tensor grid = torch::stack({gx, gy}, 1).reshape({1, h, w, 2});
  namespace F = torch::nn::functional;
  const torch::Tensor out = F::grid_sample(image.unsqueeze(0), grid,
                                           F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kZeros).align_corners(true));
  return {out.squeeze(0), valid.reshape({1, h, w}).to(image.dtype())};
}

torch::Tensor TransformPoints(const torch::Tensor& points, const Rigid3d& b_from_a) {
  const Eigen::Matrix<double, 3, 4> m = b_from_a.ToMatrix();
  torch::Tensor r = torch::empty({3, 3}, torch::kDouble), t = torch::empty({3}, torch::kDouble);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[i][j] = m(i, j);
    t[i] = m(i, 3);
  }
  r = r.to(points.options());
  t = t.to(points.options());
  return torch::addmm(t.unsqueeze(0), points, r.t());
}

torch::Tensor RenderDepth(const torch::Tensor& points, const Calibration& theta, bool z_depth) {
  const int64_t h = theta.height, w = theta.width;
  auto [uv, valid] = ProjectUsm(points, theta);
  const torch::Tensor ui = torch::round(uv.select(1, 0)), vi = torch::round(uv.select(1, 1));
  const torch::Tensor inside = valid & (ui >= 0) & (ui <= w - 1) & (vi >= 0) & (vi <= h - 1);
  const torch::Tensor idx = (vi * w + ui).masked_select(inside).to(torch::kLong);
  const torch::Tensor value = z_depth ? points.select(1, 2).masked_select(inside) : points.norm(2, 1).masked_select(inside);
  torch::Tensor buf = torch::full({h * w}, std::numeric_limits<float>::infinity(), points.options());
  buf = buf.scatter_reduce(0, idx, value, "amin", true);
  buf = torch::where(torch::isinf(buf), torch::zeros_like(buf), buf);
  return buf.reshape({1, h, w});
}

double CoverageIou(const torch::Tensor& depth, const torch::Tensor& valid) {
  const torch::Tensor d = depth.to(torch::kCPU).squeeze(0).contiguous();
  const torch::Tensor m = valid.to(torch::kCPU).squeeze(0).to(torch::kFloat).contiguous();
  const int64_t h = d.size(0), w = d.size(1);
  const auto da = d.accessor<float, 2>();
  const auto ma = m.accessor<float, 2>();
  int64_t inter = 0, uni = 0;
  for (int64_t x = 0; x < w; ++x) {
    int64_t first = -1, last = -2;
    for (int64_t y = 0; y < h; ++y)
      if (da[y][x] > 0) {
        if (first < 0) first = y;
        last = y;
      }
    for (int64_t y = 0; y < h; ++y) {
      const bool cov = y >= first && y <= last;
      const bool val = ma[y][x] > 0.5f;
      inter += cov && val;
      uni += cov || val;
    }
  }
  return uni == 0 ? 0.0 : static_cast<double>(inter) / uni;
}

int CountSiftKeypoints(const cv::Mat& image_bgr) {
  cv::Mat gray;
  if (image_bgr.channels() == 3)
    cv::cvtColor(image_bgr, gray, cv::COLOR_BGR2GRAY);
  else
    gray = image_bgr;
  std::vector<cv::KeyPoint> kps;
  cv::SIFT::create()->detect(gray, kps);
  return static_cast<int>(kps.size());
}

BaseFrame MakeBaseFrame(const cv::Mat& image_bgr, const torch::Tensor& cloud_in_lidar, const Calibration& theta0,
                        const NetConfig& config) {
  return MakeBaseFrame(image_bgr, cloud_in_lidar, theta0, theta0, config);
}

BaseFrame MakeBaseFrame(const cv::Mat& image_bgr, const torch::Tensor& cloud_in_lidar, const Calibration& theta0,
                        const Calibration& recorded, const NetConfig& config) {
  for (const Calibration* t : {&theta0, &recorded})
    if (t->model != CameraModelId::kUsm)
      throw ConfigError("camera model " + CameraModelName(t->model) + ": CaLiCaNet predicts USM theta only");
  CALICA_CHECK(image_bgr.type() == CV_8UC3 && image_bgr.cols == recorded.width && image_bgr.rows == recorded.height);
  CALICA_CHECK(recorded.width == theta0.width && recorded.height == theta0.height);
  BaseFrame b;
  b.theta0 = theta0;
  // Scale of the recorded image that gives the net's resolution at the
  // believed lens's centre (1 when recorded == theta0's lens).
  const double g_ratio = (theta0.f / (1.0 + theta0.xi)) / (recorded.f / (1.0 + recorded.xi));
  const double s = static_cast<double>(config.model.input_width) / recorded.width * std::max(1.0, g_ratio);
  const double s2 = std::min(1.0, 2.0 * s);
  cv::Mat rgb;
  cv::cvtColor(image_bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb, CV_32FC3, 1.0 / 255.0);
  // Band-limit for the network resolution (sigma = 0.5 output pixel), then
  // store at twice that resolution so the per-label bilinear re-sampling
  // neither aliases nor blurs much.
  if (s < 1.0) cv::GaussianBlur(rgb, rgb, cv::Size(0, 0), 0.5 / s);
  const int ws = static_cast<int>(std::lround(recorded.width * s2)), hs = static_cast<int>(std::lround(recorded.height * s2));
  cv::Mat small;
  const cv::Matx23d a(s2, 0, 0.5 * s2 - 0.5, 0, s2, 0.5 * s2 - 0.5);
  cv::warpAffine(rgb, small, a, cv::Size(ws, hs), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  b.image = torch::from_blob(small.data, {hs, ws, 3}, torch::kFloat).permute({2, 0, 1}).clone();
  b.image_theta = recorded;
  b.image_theta.cam_from_lidar = theta0.cam_from_lidar;
  b.image_theta.width = ws;
  b.image_theta.height = hs;
  b.image_theta.f = recorded.f * s2;
  b.image_theta.cx = (recorded.cx + 0.5) * s2 - 0.5;
  b.image_theta.cy = (recorded.cy + 0.5) * s2 - 0.5;

  // Keep the points that can reach the image under any label deviation:
  // projectable with the wider of theta0 and the recorded lens and within a
  // 25 % margin around the image.
  torch::Tensor cam = TransformPoints(cloud_in_lidar.to(torch::kFloat), theta0.cam_from_lidar);
  torch::Tensor keep = torch::zeros({cam.size(0)}, torch::kBool);
  std::vector<const Calibration*> lenses = {&theta0};
  if (!(recorded.UsmParams() == theta0.UsmParams())) lenses.push_back(&recorded);
  for (const Calibration* lens : lenses) {
    auto [uv, valid] = ProjectUsm(cam, *lens);
    const double mu = 0.25 * lens->width, mv = 0.25 * lens->height;
    const torch::Tensor u = uv.select(1, 0), v = uv.select(1, 1);
    keep = keep | (valid & (u > -mu) & (u < lens->width + mu) & (v > -mv) & (v < lens->height + mv));
  }
  b.points_in_cam = cam.index({keep}).contiguous();

  if (config.labels.fov_mask) b.fov_mask = CommonFovMask(b, theta0, config);
  if (config.gates.enabled) {
    b.sift_keypoints = CountSiftKeypoints(image_bgr);
    const Calibration net = ScaleCalibration(theta0, config.model.input_width, config.model.input_height);
    const torch::Tensor depth = RenderDepth(b.points_in_cam, net);
    const torch::Tensor vmask = ResampleImage(b.image, b.image_theta, net).second;
    b.iou = CoverageIou(depth, vmask);
  }
  return b;
}

torch::Tensor CommonFovMask(const BaseFrame& base, const Calibration& believed, const NetConfig& config) {
  const int w = config.model.input_width, h = config.model.input_height;
  const auto& r = config.labels.ranges;
  const double xi_lo = std::max(0.0, believed.xi - r.xi), xi_hi = believed.xi + r.xi;
  std::vector<Eigen::Quaterniond> turns = {Eigen::Quaterniond::Identity()};
  if (const double a = config.labels.rig_rot_deg * (M_PI / 180.0); a > 0)
    for (int k = 0; k < 8; ++k)
      turns.push_back(QuaternionFromEulerXYZ(Eigen::Vector3d(k & 1 ? a : -a, k & 2 ? a : -a, k & 4 ? a : -a)));
  const torch::Tensor ones = torch::ones({1, base.image.size(1), base.image.size(2)}, base.image.options());
  torch::Tensor mask = torch::ones({1, h, w}, base.image.options());
  for (const double df : {-r.f_px, r.f_px})
    for (const double xi : {xi_lo, xi_hi}) {
      Calibration truth = believed;
      truth.f = believed.f + df;
      truth.xi = xi;
      const Calibration truth_n = ScaleCalibration(truth, w, h);
      // MakeSample's re-sampling source_from_target is the turn's inverse.
      for (const Eigen::Quaterniond& turn : turns)
        mask = mask * ResampleImage(ones, base.image_theta, truth_n, turn.conjugate()).second;
    }
  return mask;
}

Correction DrawDeviation(const NetConfig& config, const Calibration& theta0, uint64_t key) {
  return SampleDeviationFrom(config.labels.ranges, theta0.xi, key);
}

namespace {

// s.label, s.believed and s.truth set; believed_cam_from_recorded_cam moves
// base.points_in_cam into the believed camera; the image is seen from the
// recorded camera turned by rig_rotation (turned_from_recorded).
void RenderSample(const BaseFrame& base, const Rigid3d& believed_cam_from_recorded_cam, const NetConfig& config,
                  const Eigen::Quaterniond& rig_rotation, Sample* s) {
  const int w = config.model.input_width, h = config.model.input_height;
  const Calibration truth_n = ScaleCalibration(s->truth, w, h);
  const Calibration believed_n = ScaleCalibration(s->believed, w, h);
  auto [img, valid] = ResampleImage(base.image, base.image_theta, truth_n, rig_rotation.conjugate());
  if (const int m = config.labels.image_margin_px; m > 0) {
    using torch::indexing::Slice;
    torch::Tensor inner = torch::zeros_like(valid);
    inner.index_put_({Slice(), Slice(m, h - m), Slice(m, w - m)}, 1.0);
    valid = valid * inner;
  }
  if (config.labels.fov_mask) {
    // The base frame's mask holds for every believed lens equal to theta0's.
    const bool recorded_intrinsics = base.fov_mask.defined() && s->believed.UsmParams() == base.theta0.UsmParams();
    valid = valid * (recorded_intrinsics ? base.fov_mask : CommonFovMask(base, s->believed, config));
  }
  s->valid = valid;
  s->rgb = (img - kRgbMean) / kRgbStd * valid;
  const torch::Tensor moved = TransformPoints(base.points_in_cam, believed_cam_from_recorded_cam);
  s->depth = (RenderDepth(moved, believed_n) / config.labels.max_depth_m).clamp(0.0, 1.0);
}

// The sample of a rig whose true and believed thetas are `truth` and
// `believed` before the turn R = rig_rotation: both cam_from_lidar get R
// premultiplied, the label is CorrectionBetween of the turned thetas, and the
// image shows the turned true camera, where a recorded-camera point p is
// R * p; believed * truth^-1 then takes it into the believed camera (the
// Lidar re-labelled so that truth's extrinsics hold).
Sample MakeTurnedSample(const BaseFrame& base, const Calibration& truth, const Calibration& believed,
                        const NetConfig& config, const Eigen::Quaterniond& rig_rotation) {
  const Rigid3d turn(rig_rotation, Eigen::Vector3d::Zero());
  Sample s;
  s.truth = truth;
  s.truth.cam_from_lidar = turn * truth.cam_from_lidar;
  s.believed = believed;
  s.believed.cam_from_lidar = turn * believed.cam_from_lidar;
  s.label = CorrectionBetween(s.believed, s.truth);
  RenderSample(base, s.believed.cam_from_lidar * s.truth.cam_from_lidar.Inverse() * turn, config, rig_rotation, &s);
  return s;
}

}  // namespace

Calibration ShiftLens(const Calibration& theta, double df, double dxi) {
  Calibration out = theta;
  out.f = theta.f + df;
  out.xi = std::max(0.0, theta.xi + dxi);
  return out;
}

Calibration DrawBelievedLens(const NetConfig& config, const Calibration& theta0, uint64_t key) {
  const double jf = config.labels.believed_jitter_f_px, jxi = config.labels.believed_jitter_xi;
  if (jf == 0 && jxi == 0) return theta0;
  RandomStream rs(key, 0, 0, "believed-lens");
  const double df = rs.Uniform(-jf, jf);
  return ShiftLens(theta0, df, rs.Uniform(-jxi, jxi));
}

BaseFrame WithBelievedLens(const BaseFrame& base, const Calibration& lens) {
  BaseFrame out = base;
  out.theta0 = lens;
  if (!(lens.UsmParams() == base.theta0.UsmParams())) out.fov_mask = torch::Tensor();
  return out;
}

BaseFrame MirrorBaseFrame(const BaseFrame& base) {
  BaseFrame out = base;
  out.id = base.id + "-mirrored";
  // Column u of the mirror image is column 2 cx - u = k + a - u of the
  // stored image (k integer, 0 <= a < 1): linear between columns k - u and
  // k - u + 1, black where those leave the image.
  const int64_t w = base.image.size(2);
  const double two_cx = 2.0 * base.image_theta.cx;
  const double k = std::floor(two_cx), a = two_cx - k;
  const torch::Tensor u = torch::arange(w, torch::kLong);
  const torch::Tensor i0 = static_cast<int64_t>(k) - u, i1 = i0 + 1;
  auto column = [&](const torch::Tensor& i) {
    const torch::Tensor inside = ((i >= 0) & (i < w)).to(base.image.dtype());
    return base.image.index_select(2, i.clamp(0, w - 1)) * inside.view({1, 1, w});
  };
  out.image = column(i0) * (1.0 - a) + column(i1) * a;
  out.points_in_cam = base.points_in_cam.clone();
  out.points_in_cam.select(1, 0).neg_();
  return out;
}

Eigen::Quaterniond DrawRigRotation(const NetConfig& config, uint64_t key) {
  const double r = config.labels.rig_rot_deg;
  if (r == 0) return Eigen::Quaterniond::Identity();
  RandomStream rs(key, 0, 0, "rig-rotation");
  Eigen::Vector3d euler;
  for (int i = 0; i < 3; ++i) euler[i] = rs.Uniform(-r, r) * (M_PI / 180.0);
  return QuaternionFromEulerXYZ(euler);
}

Sample MakeSample(const BaseFrame& base, const Correction& c, const NetConfig& config,
                  const Eigen::Quaterniond& rig_rotation) {
  Sample s;
  if (rig_rotation.isApprox(Eigen::Quaterniond::Identity(), 0.0)) {
    s.label = c;
    s.believed = base.theta0;
    s.truth = ApplyCorrection(base.theta0, c);
    // c.delta itself rather than the round trip through cam_from_lidar, so
    // training samples stay bit-identical.
    RenderSample(base, c.delta.Inverse(), config, rig_rotation, &s);
    return s;
  }
  return MakeTurnedSample(base, ApplyCorrection(base.theta0, c), base.theta0, config, rig_rotation);
}

Sample MakeLoopSample(const BaseFrame& base, const Correction& c, const NetConfig& config,
                      const Eigen::Quaterniond& rig_rotation) {
  return MakeTurnedSample(base, base.theta0, ApplyCorrection(base.theta0, c), config, rig_rotation);
}

bool DrawLoopLabel(const NetConfig& config, uint64_t key) {
  const double p = config.labels.loop_fraction;
  return p > 0 && (p >= 1 || RandomStream(key, 0, 0, "loop-label").Uniform() < p);
}

Sample MakeSampleBetween(const BaseFrame& base, const Calibration& truth, const Calibration& believed,
                         const NetConfig& config) {
  Sample s;
  s.label = CorrectionBetween(believed, truth);
  s.believed = believed;
  s.truth = truth;
  RenderSample(base, believed.cam_from_lidar * truth.cam_from_lidar.Inverse(), config, Eigen::Quaterniond::Identity(), &s);
  return s;
}

double ScaleTarget(const Correction& c, const Calibration& believed, const NetConfig& config) {
  const double g_ratio = (believed.f + c.df) / believed.f * (1.0 + believed.xi) / (1.0 + believed.xi + c.dxi);
  return std::log(g_ratio) / config.labels.scale_range;
}

Targets TargetsFromLabels(const std::vector<Correction>& labels, const std::vector<Calibration>& believed,
                          const NetConfig& config) {
  const int64_t n = static_cast<int64_t>(labels.size());
  CALICA_CHECK(believed.size() == labels.size());
  torch::Tensor f = torch::empty({n}), xi = torch::empty({n}), q = torch::empty({n, 4}), t = torch::empty({n, 3});
  const auto& r = config.labels.ranges;
  auto fa = f.accessor<float, 1>(), xa = xi.accessor<float, 1>();
  auto qa = q.accessor<float, 2>(), ta = t.accessor<float, 2>();
  for (int64_t i = 0; i < n; ++i) {
    const Correction& c = labels[i];
    fa[i] = static_cast<float>(ScaleTarget(c, believed[i], config));
    xa[i] = static_cast<float>(c.dxi / r.xi);
    Eigen::Quaterniond qq = c.delta.rotation;
    if (qq.w() < 0) qq.coeffs() *= -1.0;
    qa[i][0] = static_cast<float>(qq.w());
    qa[i][1] = static_cast<float>(qq.x());
    qa[i][2] = static_cast<float>(qq.y());
    qa[i][3] = static_cast<float>(qq.z());
    for (int k = 0; k < 3; ++k) ta[i][k] = static_cast<float>(c.delta.translation[k] / r.trans_m);
  }
  return {f, xi, q, t};
}

Correction CorrectionFromOutputs(const Outputs& out, int64_t i, const Calibration& believed, const NetConfig& config,
                                 bool project_xi) {
  const auto& r = config.labels.ranges;
  Correction c;
  c.dxi = out.xi_n[i].item<double>() * r.xi;
  if (project_xi) c.dxi = std::max(c.dxi, -believed.xi);  // true xi >= 0 (net.h)
  const double g_ratio = std::exp(out.f_n[i].item<double>() * config.labels.scale_range);
  c.df = believed.f * g_ratio * (1.0 + believed.xi + c.dxi) / (1.0 + believed.xi) - believed.f;
  const torch::Tensor q = out.q[i].to(torch::kDouble).cpu();
  const torch::Tensor t = out.t_n[i].to(torch::kDouble).cpu();
  c.delta = Rigid3d(Eigen::Quaterniond(q[0].item<double>(), q[1].item<double>(), q[2].item<double>(), q[3].item<double>()),
                    Eigen::Vector3d(t[0].item<double>(), t[1].item<double>(), t[2].item<double>()) * r.trans_m);
  return c;
}

}  // namespace calica::net
