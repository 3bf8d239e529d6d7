// Label generation (calica/net/net.h): torch geometry against core's camera
// models, the deviation/inverse round trip on images and depth, the gates
// and the split on real KITTI frames, and (when a calica sequence is given)
// the depth image against the frame's ground-truth EXR depth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <set>
#include <opencv2/imgproc.hpp>

#include "calica/net/data.h"
#include "calica/net/net.h"
#include "core/image_io.h"
#include "core/point_cloud_io.h"
#include "core/random.h"
#include "tests/core/temp_dir.h"

namespace calica::net {
namespace {
namespace fs = std::filesystem;

Calibration Camera(int w, int h, double f, double xi, std::array<double, 4> k = {0, 0, 0, 0}) {
  Calibration t;
  t.width = w;
  t.height = h;
  t.f = f;
  t.xi = xi;
  t.cx = 0.5 * (w - 1) + 3.3;
  t.cy = 0.5 * (h - 1) - 2.1;
  t.k = k;
  return t;
}

torch::Tensor RandomPoints(int n, uint64_t seed) {
  RandomStream rs(seed, 0, 0, "test_points");
  torch::Tensor p = torch::empty({n, 3});
  auto a = p.accessor<float, 2>();
  for (int i = 0; i < n; ++i) {
    a[i][0] = static_cast<float>(rs.Uniform(-20, 20));
    a[i][1] = static_cast<float>(rs.Uniform(-5, 5));
    a[i][2] = static_cast<float>(rs.Uniform(-3, 60));
  }
  return p;
}

// torch ProjectUsm must agree with core's UsmModel (the reference, itself
// tested against cv::omnidir). float32 pixels up to ~2000 px: 1e-3 px is
// ~10 ulp of the coordinate, far below any label effect (labels move pixels
// by tens of px).
TEST(LabelGeometry, ProjectUsmMatchesCore) {
  const torch::Tensor p = RandomPoints(4000, 1);
  for (double xi : {0.0, 0.48, 0.95, 1.3}) {
    for (auto k : {std::array<double, 4>{0, 0, 0, 0}, std::array<double, 4>{-0.05, 0.01, 1e-3, -5e-4}}) {
      const Calibration t = Camera(1242, 375, 721.5, xi, k);
      auto [uv, valid] = ProjectUsm(p, t);
      const auto params = t.UsmParams();
      int checked = 0;
      for (int i = 0; i < p.size(0); ++i) {
        const Eigen::Vector3d x(p[i][0].item<float>(), p[i][1].item<float>(), p[i][2].item<float>());
        const auto ref = ImgFromCam(CameraModelId::kUsm, params.data(), x);
        ASSERT_EQ(ref.has_value(), valid[i].item<bool>()) << "xi " << xi << " point " << x.transpose();
        if (!ref || std::abs(ref->x()) > 1e4 || std::abs(ref->y()) > 1e4) continue;
        EXPECT_NEAR(uv[i][0].item<float>(), ref->x(), 1e-3 + 1e-6 * std::abs(ref->x()));
        EXPECT_NEAR(uv[i][1].item<float>(), ref->y(), 1e-3 + 1e-6 * std::abs(ref->y()));
        ++checked;
      }
      EXPECT_GT(checked, 1000);
    }
  }
}

// PixelRays must be core's CamFromImg (unit rays); 2e-6 is float32 round-off.
TEST(LabelGeometry, PixelRaysMatchCore) {
  for (double xi : {0.0, 0.48, 1.0}) {
    const Calibration t = Camera(160, 48, 100.0, xi, {-0.03, 0.005, 0, 0});
    auto [rays, valid] = PixelRays(t);
    const auto params = t.UsmParams();
    for (int v = 0; v < t.height; v += 5)
      for (int u = 0; u < t.width; u += 7) {
        const auto ref = CamFromImg(CameraModelId::kUsm, params.data(), Eigen::Vector2d(u, v));
        ASSERT_TRUE(ref.has_value());
        ASSERT_TRUE(valid[v][u].item<bool>());
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(rays[v][u][c].item<float>(), (*ref)[c], 2e-6);
      }
  }
}

// ResampleImage through a camera rotation against core's model in double:
// the source image is a smooth function of the source pixel, so the target
// pixel p must read I(ImgFromCam(R^-1 CamFromImg(p))). The bilinear
// interpolation error of I = 128 + 100 sin(u/15) cos(v/11) is at most
// (1/8)(|I_uu| + |I_vv|) <= 0.16 grey levels; 0.3 leaves room for float32.
TEST(LabelGeometry, RotatedResampleMatchesCore) {
  const Calibration src = Camera(320, 120, 190.0, 0.3);
  const Calibration tgt = Camera(320, 120, 200.0, 0.35);
  auto value = [](double u, double v) { return 128.0 + 100.0 * std::sin(u / 15.0) * std::cos(v / 11.0); };
  torch::Tensor img = torch::empty({1, src.height, src.width});
  auto a = img.accessor<float, 3>();
  for (int v = 0; v < src.height; ++v)
    for (int u = 0; u < src.width; ++u) a[0][v][u] = static_cast<float>(value(u, v));
  const Eigen::Quaterniond src_from_tgt = QuaternionFromEulerXYZ(Eigen::Vector3d(1.5, -2.0, 1.0) * (M_PI / 180.0));
  auto [out, valid] = ResampleImage(img, src, tgt, src_from_tgt);
  const auto ps = src.UsmParams(), pt = tgt.UsmParams();
  int checked = 0;
  for (int v = 0; v < tgt.height; v += 3)
    for (int u = 0; u < tgt.width; u += 3) {
      const auto ray = CamFromImg(CameraModelId::kUsm, pt.data(), Eigen::Vector2d(u, v));
      ASSERT_TRUE(ray.has_value());
      const auto uv = ImgFromCam(CameraModelId::kUsm, ps.data(), Eigen::Vector3d(src_from_tgt * *ray));
      const bool inside = uv && uv->x() >= 0 && uv->x() <= src.width - 1 && uv->y() >= 0 && uv->y() <= src.height - 1;
      // Pixels within 1e-3 px of the border may round either way.
      if (uv && (std::abs(uv->x()) < 1e-3 || std::abs(uv->y()) < 1e-3 || std::abs(uv->x() - (src.width - 1)) < 1e-3 ||
                 std::abs(uv->y() - (src.height - 1)) < 1e-3))
        continue;
      ASSERT_EQ(valid[0][v][u].item<float>() > 0.5f, inside) << u << "," << v;
      if (!inside) continue;
      EXPECT_NEAR(out[0][v][u].item<float>(), value(uv->x(), uv->y()), 0.3) << u << "," << v;
      ++checked;
    }
  EXPECT_GT(checked, 2000);
}

// MakeSample with a rig rotation R: with no deviation the label is zero and
// both thetas are R * theta0's extrinsics; the depth image is the recorded
// points turned by R, projected with the believed intrinsics. With a
// deviation, the label is the deviation seen from the turned rig: the same
// f, xi, rotation angle and translation length (conjugation by R keeps
// them), and applying it to the believed theta gives the truth.
TEST(LabelRigRotation, TurnsTheWholeRig) {
  NetConfig config = ParseNetConfig("model: {input_width: 160, input_height: 48}\nlabels: {rig_rot_deg: 2.0}\n", "test");
  Calibration theta0 = Camera(640, 192, 380.0, 0.2);
  // A "Lidar" frame close to the camera's, so the random points are in view.
  theta0.cam_from_lidar = Rigid3d(QuaternionFromEulerXYZ(Eigen::Vector3d(0.5, -1.0, 0.3) * (M_PI / 180.0)),
                                  Eigen::Vector3d(0.0, -0.08, -0.27));
  const torch::Tensor cloud = RandomPoints(30000, 3);
  cv::Mat image(theta0.height, theta0.width, CV_8UC3, cv::Scalar(90, 120, 150));
  config.gates.enabled = false;
  const BaseFrame base = MakeBaseFrame(image, cloud, theta0, config);
  const Eigen::Quaterniond r = DrawRigRotation(config, 4);
  EXPECT_GT(RotationAngle(r), 0.1 * M_PI / 180.0);  // key 4: 0.22 deg, a real turn
  EXPECT_TRUE(DrawRigRotation(config, 4).isApprox(r, 0.0));  // a function of the key

  const Sample z = MakeSample(base, Correction{}, config, r);
  EXPECT_LT(RotationAngle(z.label.delta.rotation), 1e-9);
  EXPECT_LT(z.label.delta.translation.norm(), 1e-9);
  EXPECT_LT(RotationAngle(z.believed.cam_from_lidar.rotation.conjugate() * r * theta0.cam_from_lidar.rotation), 1e-12);
  const Calibration believed_n = ScaleCalibration(z.believed, 160, 48);
  const torch::Tensor expect = (RenderDepth(TransformPoints(base.points_in_cam, Rigid3d(r, Eigen::Vector3d::Zero())),
                                            believed_n) / config.labels.max_depth_m).clamp(0.0, 1.0);
  // float32 round-off of two equivalent transforms: a point within ~1e-5 px
  // of a pixel border may land in the neighbour (<= 0.5 % of the pixels).
  EXPECT_LE((z.depth - expect).abs().gt(1e-5).sum().item<int64_t>(), expect.gt(0).sum().item<int64_t>() / 200);
  EXPECT_GT(expect.gt(0).sum().item<int64_t>(), 1000);

  for (uint64_t key = 0; key < 5; ++key) {
    const Correction c = DrawDeviation(config, theta0, key);
    const Sample s = MakeSample(base, c, config, DrawRigRotation(config, key));
    EXPECT_NEAR(s.label.df, c.df, 1e-9);
    EXPECT_NEAR(s.label.dxi, c.dxi, 1e-12);
    EXPECT_NEAR(RotationAngle(s.label.delta.rotation), RotationAngle(c.delta.rotation), 1e-9);
    EXPECT_NEAR(s.label.delta.translation.norm(), c.delta.translation.norm(), 1e-9);
    const Calibration t = ApplyCorrection(s.believed, s.label);
    EXPECT_LT(RotationAngle(t.cam_from_lidar.rotation.conjugate() * s.truth.cam_from_lidar.rotation), 1e-12);
    EXPECT_LT((t.cam_from_lidar.translation - s.truth.cam_from_lidar.translation).norm(), 1e-12);
  }
}

// labels.loop_fraction: a loop label is the input that inference builds
// (Predictor::Predict: MakeBaseFrame from the believed theta, a zero
// correction) for the recorded image and a believed theta = theta0 + c, the
// reference here. The image is only scaled in both, so the RGB input is
// the same to float rounding (1e-4 in normalised units: ~2e-5 of the [0, 1]
// grey divided by the ~0.23 normalisation std); the depth image is
// the same cloud through the same believed theta, built through a different
// chain of float32 transforms, so a point within ~1e-5 px of a pixel border
// may round to the neighbour (<= 0.5 % of the occupied pixels, as
// LabelRoundTrip). The label leads from believed back to the truth theta0,
// and a paper label of the same key differs (its image is re-sampled).
TEST(LabelLoop, LoopLabelIsWhatInferenceSees) {
  NetConfig config = ParseNetConfig("model: {input_width: 160, input_height: 48}\n", "test");
  config.gates.enabled = false;
  Calibration theta0 = Camera(640, 192, 380.0, 0.2);
  theta0.cam_from_lidar = Rigid3d(QuaternionFromEulerXYZ(Eigen::Vector3d(0.5, -1.0, 0.3) * (M_PI / 180.0)),
                                  Eigen::Vector3d(0.0, -0.08, -0.27));
  // Points within 24 deg (8 deg vertically) of the optical axis: they reach the image under
  // theta0 and every believed theta of the label ranges, so both base frames
  // keep them all.
  RandomStream rs(5, 0, 0, "loop-points");
  torch::Tensor cloud = torch::empty({20000, 3});
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d cam(rs.Uniform(-0.45, 0.45), rs.Uniform(-0.14, 0.14), 1.0);
    const Eigen::Vector3d lidar = theta0.cam_from_lidar.Inverse() * (cam * rs.Uniform(5, 60));
    for (int k = 0; k < 3; ++k) cloud[i][k] = static_cast<float>(lidar[k]);
  }
  cv::Mat image(theta0.height, theta0.width, CV_8UC3);
  for (int v = 0; v < image.rows; ++v)
    for (int u = 0; u < image.cols; ++u)
      image.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uchar>(128 + 100 * std::sin(u / 9.0)),
                                            static_cast<uchar>(128 + 100 * std::cos(v / 7.0)), 90);
  const BaseFrame base = MakeBaseFrame(image, cloud, theta0, config);
  for (uint64_t key = 0; key < 4; ++key) {
    const Correction c = DrawDeviation(config, theta0, key);
    const Sample loop = MakeLoopSample(base, c, config);
    const Calibration believed = ApplyCorrection(theta0, c);
    EXPECT_EQ(loop.believed.UsmParams(), believed.UsmParams());
    EXPECT_EQ(loop.truth.UsmParams(), theta0.UsmParams());
    const Calibration back = ApplyCorrection(loop.believed, loop.label);
    EXPECT_NEAR(back.f, theta0.f, 1e-9);
    EXPECT_NEAR(back.xi, theta0.xi, 1e-12);
    EXPECT_LT(RotationAngle(back.cam_from_lidar.rotation.conjugate() * theta0.cam_from_lidar.rotation), 1e-12);
    EXPECT_LT((back.cam_from_lidar.translation - theta0.cam_from_lidar.translation).norm(), 1e-12);

    const BaseFrame inference_base = MakeBaseFrame(image, cloud, believed, config);
    const Sample inference = MakeSample(inference_base, Correction{}, config);
    EXPECT_LE((loop.rgb - inference.rgb).abs().max().item<float>(), 1e-4f) << "key " << key;
    const int64_t occupied = inference.depth.gt(0).sum().item<int64_t>();
    EXPECT_GT(occupied, 400);  // 571-2000 for these keys
    EXPECT_LE((loop.depth - inference.depth).abs().gt(1e-4).sum().item<int64_t>(), occupied / 200) << "key " << key;
    const Sample paper = MakeSample(base, c, config);
    EXPECT_GT((paper.rgb - inference.rgb).abs().max().item<float>(), 0.1f);
  }
  // The protocol of a label is a function of its key, in the given share.
  config.labels.loop_fraction = 0.3;
  int loops = 0;
  for (uint64_t key = 0; key < 2000; ++key) {
    EXPECT_EQ(DrawLoopLabel(config, key), DrawLoopLabel(config, key));
    loops += DrawLoopLabel(config, key);
  }
  EXPECT_NEAR(loops / 2000.0, 0.3, 0.04);  // binomial sigma 0.010
  config.labels.loop_fraction = 0.0;
  EXPECT_FALSE(DrawLoopLabel(config, 1));
  config.labels.loop_fraction = 1.0;
  EXPECT_TRUE(DrawLoopLabel(config, 1));
}

// The turned image and the believed depth image of a turned rig stay aligned
// (no deviation: believed = truth): an image painted with a bright blob at
// every point's theta0 projection must be bright under >= 90 % of the depth
// image's points; set against the unturned image the same depth image is
// not (a 3 deg turn moves it by ~5 net pixels, more than the ~2 px blobs),
// which shows the check would see a turn the wrong way.
TEST(LabelRigRotation, ImageAndDepthTurnTogether) {
  NetConfig config = ParseNetConfig("model: {input_width: 160, input_height: 48}\nlabels: {rig_rot_deg: 3.0}\n", "test");
  config.gates.enabled = false;
  Calibration theta0 = Camera(640, 192, 380.0, 0.2);
  RandomStream rs(9, 0, 0, "blobs");
  torch::Tensor cloud = torch::empty({300, 3});
  cv::Mat image(theta0.height, theta0.width, CV_8UC3, cv::Scalar(0, 0, 0));
  const auto params = theta0.UsmParams();
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d x(rs.Uniform(-15, 15), rs.Uniform(-4, 4), rs.Uniform(10, 50));
    for (int k = 0; k < 3; ++k) cloud[i][k] = static_cast<float>(x[k]);
    if (const auto uv = ImgFromCam(CameraModelId::kUsm, params.data(), x))
      cv::circle(image, cv::Point(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y()))), 5,
                 cv::Scalar(255, 255, 255), cv::FILLED);
  }
  const BaseFrame base = MakeBaseFrame(image, cloud, theta0, config);
  const Eigen::Quaterniond r = QuaternionFromEulerXYZ(Eigen::Vector3d(3.0, -3.0, 0.0) * (M_PI / 180.0));
  const Sample turned = MakeSample(base, Correction{}, config, r), plain = MakeSample(base, Correction{}, config);
  auto bright_fraction = [](const Sample& img, const Sample& dep) {
    const torch::Tensor occupied = dep.depth[0] > 0;
    const torch::Tensor bright = img.rgb.mean(0) > 0;  // normalised: black is < 0
    return (occupied & bright).sum().item<double>() / occupied.sum().item<double>();
  };
  EXPECT_GT(turned.depth.gt(0).sum().item<int64_t>(), 150);
  EXPECT_GE(bright_fraction(turned, turned), 0.9);
  EXPECT_GE(bright_fraction(plain, plain), 0.9);
  EXPECT_LE(bright_fraction(plain, turned), 0.5);
}

// labels.mirror_probability: with the principal point on the centre column
// (2 cx = W - 1) the mirror about cx is torch's flip, an independent
// reference. A sample drawn from the mirrored frame with the mirrored
// deviation (M R M, M v; M = diag(-1, 1, 1)) is the flip of the sample from
// the frame itself: image, depth and the label's meaning all mirror
// together. Tolerances: the depth image's scatter rounds the projected
// column, which a float ulp can move across a pixel edge for a few points
// (<= 1 % of pixels); the bilinear resampling of mirrored coordinates
// differs from the flipped one by float rounding (1e-4 in normalised units).
TEST(LabelMirror, MirroredFrameIsTheFlipWithTheMirroredLabel) {
  NetConfig config = ParseNetConfig("model: {input_width: 160, input_height: 48}\n", "test");
  config.gates.enabled = false;
  Calibration theta0 = Camera(640, 192, 380.0, 0.2);
  theta0.cx = 0.5 * (theta0.width - 1);
  RandomStream rs(5, 0, 0, "mirror_image");
  cv::Mat image(theta0.height, theta0.width, CV_8UC3);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(image, image, cv::Size(0, 0), 3.0);
  const BaseFrame base = MakeBaseFrame(image, RandomPoints(20000, 6), theta0, config);
  const BaseFrame mirrored = MirrorBaseFrame(base);
  EXPECT_TRUE(torch::equal(mirrored.image, base.image.flip({2})));
  EXPECT_TRUE(torch::allclose(mirrored.points_in_cam.select(1, 0), -base.points_in_cam.select(1, 0)));

  Correction c;
  c.df = 25.0;
  c.dxi = 0.1;
  const Eigen::Vector3d w = Eigen::Vector3d(0.8, -1.1, 0.6) * (M_PI / 180.0), v(0.12, -0.05, 0.08);
  c.delta = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized())), v);
  Correction c_mirrored = c;
  const Eigen::Vector3d w_m(w.x(), -w.y(), -w.z()), v_m(-v.x(), v.y(), v.z());
  c_mirrored.delta = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(w_m.norm(), w_m.normalized())), v_m);
  for (const Correction& label : {Correction{}, c}) {
    const Correction& label_m = label.df == 0 ? label : c_mirrored;
    const Sample plain = MakeSample(base, label, config), flipped = MakeSample(mirrored, label_m, config);
    const torch::Tensor ref_depth = plain.depth.flip({2}), occupied = (ref_depth > 0) | (flipped.depth > 0);
    const double n_occupied = occupied.sum().item<double>();
    ASSERT_GT(n_occupied, 1000);
    const double depth_agree =
        ((ref_depth - flipped.depth).abs() < 1e-4).logical_and(occupied).sum().item<double>() / n_occupied;
    EXPECT_GE(depth_agree, 0.99) << "label df " << label.df;
    const double rgb_agree = ((plain.rgb.flip({2}) - flipped.rgb).abs() < 1e-4).to(torch::kDouble).mean().item<double>();
    EXPECT_GE(rgb_agree, 0.99) << "label df " << label.df;
  }
}

// labels.image_margin_px blanks exactly that border of the image (valid 0,
// rgb 0) and leaves the inside as without it; the depth image is untouched.
TEST(LabelRigRotation, MarginHidesTheBorders) {
  NetConfig plain_cfg = ParseNetConfig("model: {input_width: 160, input_height: 48}\nlabels: {rig_rot_deg: 2.0}\n", "test");
  NetConfig margin_cfg =
      ParseNetConfig("model: {input_width: 160, input_height: 48}\nlabels: {rig_rot_deg: 2.0, image_margin_px: 5}\n", "test");
  plain_cfg.gates.enabled = margin_cfg.gates.enabled = false;
  const Calibration theta0 = Camera(640, 192, 380.0, 0.2);
  cv::Mat image(theta0.height, theta0.width, CV_8UC3, cv::Scalar(200, 180, 160));
  const BaseFrame base = MakeBaseFrame(image, RandomPoints(20000, 4), theta0, plain_cfg);
  const Correction c = DrawDeviation(plain_cfg, theta0, 3);
  const Eigen::Quaterniond r = DrawRigRotation(plain_cfg, 3);
  const Sample a = MakeSample(base, c, plain_cfg, r), b = MakeSample(base, c, margin_cfg, r);
  using torch::indexing::Slice;
  EXPECT_TRUE(torch::equal(b.valid.index({Slice(), Slice(5, 43), Slice(5, 155)}),
                           a.valid.index({Slice(), Slice(5, 43), Slice(5, 155)})));
  EXPECT_TRUE(torch::equal(b.rgb.index({Slice(), Slice(5, 43), Slice(5, 155)}),
                           a.rgb.index({Slice(), Slice(5, 43), Slice(5, 155)})));
  EXPECT_EQ(b.valid.sum().item<double>(), b.valid.index({Slice(), Slice(5, 43), Slice(5, 155)}).sum().item<double>());
  EXPECT_EQ(b.rgb.index({Slice(), Slice(0, 5), Slice()}).abs().sum().item<double>(), 0.0);
  EXPECT_EQ(b.rgb.index({Slice(), Slice(), Slice(155, 160)}).abs().sum().item<double>(), 0.0);
  EXPECT_TRUE(torch::equal(a.depth, b.depth));
}

// labels.fov_mask: every sample of a base frame, whatever its label, has the
// same valid area (the believed camera's CommonFovMask), and no pixel of it
// is one the re-sampling left black for that label. Without the mask the
// valid area differs between labels (the shortcut it removes).
TEST(LabelFovMask, TheValidAreaDoesNotDependOnTheLabel) {
  NetConfig raw_cfg = ParseNetConfig("model: {input_width: 160, input_height: 48}\nlabels: {rig_rot_deg: 2.0}\n", "test");
  NetConfig cfg = ParseNetConfig("model: {input_width: 160, input_height: 48}\nlabels: {rig_rot_deg: 2.0, fov_mask: true}\n", "test");
  raw_cfg.gates.enabled = cfg.gates.enabled = false;
  const Calibration theta0 = Camera(640, 192, 380.0, 0.2);
  cv::Mat image(theta0.height, theta0.width, CV_8UC3, cv::Scalar(200, 180, 160));
  const BaseFrame base = MakeBaseFrame(image, RandomPoints(20000, 4), theta0, cfg);
  ASSERT_TRUE(base.fov_mask.defined());
  const double kept = base.fov_mask.mean().item<double>();
  // f -100 px and xi +0.48 at once widen the true view the most: 18% of this
  // 380 px camera is kept (at 320 x 96: 22% of a KITTI camera, 33% of the
  // f 1068 px, xi 0.48 one).
  EXPECT_GT(kept, 0.1);
  EXPECT_LT(kept, 0.9);
  int raw_areas_differ = 0;
  torch::Tensor first_raw;
  for (uint64_t key = 0; key < 40; ++key) {
    const Correction c = DrawDeviation(cfg, theta0, key);
    const Eigen::Quaterniond r = DrawRigRotation(cfg, key);
    const Sample s = MakeSample(base, c, cfg, r), raw = MakeSample(base, c, raw_cfg, r);
    EXPECT_TRUE(torch::equal(s.valid, base.fov_mask)) << key;
    EXPECT_TRUE((raw.valid >= base.fov_mask).all().item<bool>()) << key;  // nothing black inside the mask
    if (!first_raw.defined()) first_raw = raw.valid;
    raw_areas_differ += !torch::equal(raw.valid, first_raw);
  }
  EXPECT_GT(raw_areas_differ, 30);
  // Inference: zero deviation from the believed camera, same mask.
  EXPECT_TRUE(torch::equal(MakeSample(base, Correction{}, cfg).valid, base.fov_mask));
  // A believed camera other than the recorded one gets its own mask, again
  // the same for any truth.
  Calibration believed = theta0;
  believed.f += 30.0;
  believed.xi += 0.1;
  Calibration truth_a = believed, truth_b = believed;
  truth_a.f -= 80.0;
  truth_b.xi += 0.4;
  const torch::Tensor own = CommonFovMask(base, believed, cfg);
  EXPECT_FALSE(torch::equal(own, base.fov_mask));
  EXPECT_TRUE(torch::equal(MakeSampleBetween(base, truth_a, believed, cfg).valid, own));
  EXPECT_TRUE(torch::equal(MakeSampleBetween(base, truth_b, believed, cfg).valid, own));
}

// train.believed_lens_offset: a frame rendered wider than the believed lens
// (f - 175 px, xi + 0.60, as make-train-data.sh WIDE=1 does) re-samples every
// label within the paper's ranges, a 2 deg rig turn and the believed-lens
// jitter (f +-50 px, xi +-0.12) from inside the rendered view, so no sample
// has a black border beyond the blanked margin; the same labels from a frame
// rendered with the believed lens have borders (the cue the shipped calica-s
// learnt, MODEL_CARD.md "Known flaw").
TEST(LabelWideSource, NoLabelResamplesFromOutsideTheImage) {
  NetConfig cfg = ParseNetConfig(
      "model: {input_width: 320, input_height: 96}\n"
      "labels: {rig_rot_deg: 2.0, image_margin_px: 6, believed_jitter: {f_px: 50, xi: 0.12}}\n"
      "train: {believed_lens_offset: {f_px: 175, xi: -0.60}}\n",
      "test");
  cfg.gates.enabled = false;
  NetConfig plain_cfg = cfg;
  plain_cfg.labels.believed_jitter_f_px = plain_cfg.labels.believed_jitter_xi = 0;
  const int w = cfg.model.input_width, h = cfg.model.input_height, m = cfg.labels.image_margin_px;
  const double inner = static_cast<double>((w - 2 * m) * (h - 2 * m));
  // The KITTI camera, the xi 0.48 rig and the widest of the training rigs.
  for (const auto& [f, xi] : {std::pair{721.5377, 0.0}, std::pair{1067.9, 0.48}, std::pair{1558.4, 1.0}}) {
    const Calibration nominal = Camera(1242, 375, f, xi);
    Calibration recorded = nominal;
    recorded.f = f - 175.0;
    recorded.xi = xi + 0.60;
    const Calibration back = BelievedLens(recorded, cfg.train);
    EXPECT_NEAR(back.f, nominal.f, 1e-9);
    EXPECT_NEAR(back.xi, nominal.xi, 1e-9);
    cv::Mat image(nominal.height, nominal.width, CV_8UC3, cv::Scalar(200, 180, 160));
    const torch::Tensor cloud = RandomPoints(2000, 5);
    const BaseFrame wide = MakeBaseFrame(image, cloud, nominal, recorded, cfg);
    const BaseFrame plain = MakeBaseFrame(image, cloud, nominal, plain_cfg);
    // The stored image keeps the net's resolution at the believed lens's centre.
    const double g_stored = wide.image_theta.f / (1.0 + wide.image_theta.xi);
    const double g_net = nominal.f / (1.0 + nominal.xi) * w / nominal.width;
    EXPECT_GE(g_stored, g_net * 0.999) << f;
    double worst_wide = 1.0, f_lo = 1e9, f_hi = 0;
    int plain_with_border = 0;
    for (uint64_t key = 0; key < 60; ++key) {
      const BaseFrame jittered = WithBelievedLens(wide, DrawBelievedLens(cfg, wide.theta0, key));  // as calica/net/train.cc MakeBatch
      f_lo = std::min(f_lo, jittered.theta0.f);
      f_hi = std::max(f_hi, jittered.theta0.f);
      EXPECT_LE(std::abs(jittered.theta0.f - f), 50.0);
      const Correction c = DrawDeviation(cfg, jittered.theta0, key);
      const Eigen::Quaterniond r = DrawRigRotation(cfg, key);
      const Sample sw = MakeSample(jittered, c, cfg, r);
      EXPECT_DOUBLE_EQ(sw.believed.f, jittered.theta0.f);
      worst_wide = std::min(worst_wide, sw.valid.sum().item<double>() / inner);
      const Sample sp = MakeSample(plain, DrawDeviation(plain_cfg, nominal, key), plain_cfg, r);
      plain_with_border += sp.valid.sum().item<double>() < inner - 0.5;
    }
    // Measured: every pixel inside the margin is valid for all 60 labels.
    EXPECT_EQ(worst_wide, 1.0) << "f " << f << " xi " << xi;
    EXPECT_GT(plain_with_border, 15) << "f " << f << " xi " << xi;
    EXPECT_GT(f_hi - f_lo, 80.0);  // the jitter spreads the believed lens
  }
}

// Deviation then inverse on the image: re-sample to the deviated intrinsics
// and back. A smooth test image I = 128 + 100 sin(u/15) cos(v/11) has
// |I_uu| + |I_vv| <= 100 (1/225 + 1/121) = 1.27 grey levels / px^2, so one
// bilinear re-sampling errs by at most h^2/8 * 1.27 = 0.16 (h = 1 px), and
// by ~2.3x that where the deviated lens compresses the image (xi 0.48 at the
// border: local scale <= 1.5); two re-samplings: <= ~0.6. Tolerance 1.0 grey
// level (of 255) maximum in the valid region, 0.2 mean.
TEST(LabelRoundTrip, ImageReturnsToOriginal) {
  const Calibration base = Camera(640, 193, 372.0, 0.0);
  torch::Tensor img = torch::empty({1, base.height, base.width});
  auto a = img.accessor<float, 3>();
  for (int v = 0; v < base.height; ++v)
    for (int u = 0; u < base.width; ++u) a[0][v][u] = 128.0f + 100.0f * std::sin(u / 15.0f) * std::cos(v / 11.0f);
  NetConfig config;
  for (uint64_t key = 0; key < 6; ++key) {
    Correction c = DrawDeviation(config, base, key);
    Calibration dev = base;
    dev.f = base.f + c.df * (372.0 / 721.5);
    dev.xi = base.xi + c.dxi;
    auto [fwd, valid1] = ResampleImage(img, base, dev);
    auto [back, valid2] = ResampleImage(fwd, dev, base);
    // Valid: the back-sample lands where all 4 neighbours of the forward image were valid.
    const torch::Tensor neigh = ResampleImage(valid1, dev, base).first;
    const torch::Tensor region = (valid2 > 0.5) & (neigh > 0.9999);
    const int64_t n = region.sum().item<int64_t>();
    ASSERT_GT(n, base.width * base.height / 4) << "key " << key;
    const torch::Tensor err = (back - img).abs().masked_select(region);
    EXPECT_LE(err.max().item<float>(), 1.0f) << "df " << c.df << " dxi " << c.dxi;
    EXPECT_LE(err.mean().item<float>(), 0.2f);
  }
}

// Deviation then inverse on the cloud: moving by delta^-1 then delta gives the
// same depth image. Points within 60 m in float32: two rigid transforms err by
// <~ 60 m * 4 ulp = 3e-5 m; 2e-4 m is the bound. A point within 1e-5 px of a
// pixel border may round to the neighbour: at most 0.5 % of the occupied
// pixels may differ in occupancy.
TEST(LabelRoundTrip, DepthReturnsToOriginal) {
  const torch::Tensor p = RandomPoints(50000, 2);
  const Calibration theta = Camera(320, 96, 186.0, 0.3);
  const torch::Tensor d0 = RenderDepth(p, theta);
  NetConfig config;
  for (uint64_t key = 0; key < 4; ++key) {
    const Correction c = DrawDeviation(config, theta, key);
    const torch::Tensor moved = TransformPoints(p, c.delta.Inverse());
    const torch::Tensor d_dev = RenderDepth(moved, theta);
    EXPECT_GT((d_dev != d0).sum().item<int64_t>(), 100) << "the deviation must change the depth image";
    const torch::Tensor d1 = RenderDepth(TransformPoints(moved, c.delta), theta);
    const torch::Tensor both = (d0 > 0) & (d1 > 0);
    const int64_t occupied = (d0 > 0).sum().item<int64_t>();
    ASSERT_GT(occupied, 5000);
    EXPECT_LE(((d0 > 0) != (d1 > 0)).sum().item<int64_t>(), occupied / 200);
    EXPECT_LE((d1 - d0).abs().masked_select(both).max().item<float>(), 2e-4f);
  }
}

// The label convention (DESIGN.md): the depth image of a sample is the cloud
// moved by delta^-1 projected with the believed theta0. Equivalently the
// deviated Lidar cloud p' = c0^-1 delta^-1 c0 p projected with the TRUE theta
// (core, double) lands where the original point does under theta0.
TEST(LabelConvention, DeviatedCloudAlignsUnderTruth) {
  Calibration theta0 = Camera(1242, 375, 721.5, 0.0);
  Eigen::Matrix3d r;
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  theta0.cam_from_lidar = Rigid3d(Eigen::Quaterniond(r), Eigen::Vector3d(0.06, -0.08, -0.27));
  NetConfig config;
  RandomStream rs(3, 0, 0, "pts");
  for (uint64_t key = 0; key < 5; ++key) {
    const Correction c = DrawDeviation(config, theta0, key);
    Calibration truth = ApplyCorrection(theta0, c);
    truth.f = theta0.f;  // compare extrinsics only (the image carries the intrinsics)
    truth.xi = theta0.xi;
    const Rigid3d lidar_dev_from_lidar = theta0.cam_from_lidar.Inverse() * c.delta.Inverse() * theta0.cam_from_lidar;
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d p(rs.Uniform(5, 50), rs.Uniform(-10, 10), rs.Uniform(-2, 2));
      const auto a = theta0.ProjectLidarPoint(p);
      const auto b = truth.ProjectLidarPoint(lidar_dev_from_lidar * p);
      ASSERT_EQ(a.has_value(), b.has_value());
      if (a) {
        EXPECT_LT((*a - *b).norm(), 1e-6);
      }
    }
  }
}

TEST(LabelGeneration, DeviationKeepsXiValidAndWithinRanges) {
  NetConfig config;
  const Calibration kitti = Camera(1242, 375, 721.5, 0.0);
  for (uint64_t key = 0; key < 500; ++key) {
    const Correction c = DrawDeviation(config, kitti, key);
    EXPECT_GE(c.dxi, 0.0);
    EXPECT_LE(c.dxi, config.labels.ranges.xi);
    EXPECT_LE(std::abs(c.df), config.labels.ranges.f_px);
  }
}

// The intrinsics targets (scale s, dxi) and CorrectionFromOutputs are exact
// inverses: net outputs equal to the targets give back the label's df and
// dxi (to float rounding of the [B] tensors: 1e-4 px on f ~ 1e3 px).
TEST(LabelTargets, ScaleTargetRoundTrips) {
  NetConfig config;
  for (const Calibration& b : {Camera(1242, 375, 721.5, 0.0), Camera(1242, 375, 1443.0, 1.0)}) {
    std::vector<Correction> labels;
    for (uint64_t key = 0; key < 50; ++key) labels.push_back(DrawDeviation(config, b, key));
    const Targets t = TargetsFromLabels(labels, std::vector<Calibration>(labels.size(), b), config);
    Outputs o;
    o.f_n = t.f_n;
    o.xi_n = t.xi_n;
    o.q = t.q;
    o.t_n = t.t_n;
    for (size_t i = 0; i < labels.size(); ++i) {
      const Correction c = CorrectionFromOutputs(o, static_cast<int64_t>(i), b, config);
      EXPECT_NEAR(c.df, labels[i].df, 2e-3) << i;
      EXPECT_NEAR(c.dxi, labels[i].dxi, 1e-6) << i;
      // The scale stays within a few units for the label ranges.
      EXPECT_LE(std::abs(t.f_n[static_cast<int64_t>(i)].item<double>()), 2.5);
    }
  }
}

// A predicted xi below 0 is projected onto xi = 0 at the predicted centre
// magnification: f / (1 + xi) of the prediction is the believed lens's
// g = f_b / (1 + xi_b) times exp(s * scale_range) (the scale head's
// definition, net.h), with or without the projection. Outputs in double:
// exact to 1e-9 px.
TEST(LabelTargets, NegativeXiIsProjectedAtThePredictedMagnification) {
  NetConfig config;
  const Calibration b = Camera(1242, 375, 800.0, 0.1);
  const double s = 0.3, g = b.f / (1.0 + b.xi) * std::exp(s * config.labels.scale_range);
  for (const double xi_n : {-0.5, 0.2}) {  // dxi = -0.24 (xi would be -0.14) and +0.096
    Outputs o;
    o.f_n = torch::full({1}, s, torch::kDouble);
    o.xi_n = torch::full({1}, xi_n, torch::kDouble);
    o.q = torch::tensor({1.0, 0.0, 0.0, 0.0}, torch::kDouble).unsqueeze(0);
    o.t_n = torch::zeros({1, 3}, torch::kDouble);
    const Calibration raw = ApplyCorrection(b, CorrectionFromOutputs(o, 0, b, config, /*project_xi=*/false));
    const Calibration p = ApplyCorrection(b, CorrectionFromOutputs(o, 0, b, config));
    EXPECT_NEAR(raw.xi, b.xi + xi_n * config.labels.ranges.xi, 1e-12);
    EXPECT_NEAR(raw.f / (1.0 + raw.xi), g, 1e-9);
    EXPECT_NEAR(p.xi, std::max(0.0, raw.xi), 1e-12);
    EXPECT_NEAR(p.f / (1.0 + p.xi), g, 1e-9);
  }
}

std::string KittiObjectTraining() { return std::string(CALICA_KITTI_ROOT) + "/object/training"; }

// train.sources[].weight: frame i gets max(1, round(w_i * labels_per_frame))
// labels per epoch, each key once, fresh keys every epoch; with equal
// weights the order is the one runs before the weights had (pair p: frame
// p % n, label epoch * labels_per_frame + p / n, written out here), so
// their weights and --resume stay reproducible.
TEST(LabelSchedule, WeightsSetTheLabelsPerEpoch) {
  NetConfig config;
  config.labels.labels_per_frame = 2;
  config.train.batch_size = 4;
  std::vector<BaseFrame> frames(3);
  frames[2].label_weight = 3.0;
  frames[1].label_weight = 0.1;  // still one label per epoch
  LabelSchedule schedule(config, frames);
  EXPECT_EQ(schedule.labels_per_epoch(), 2 + 1 + 6);
  EXPECT_EQ(schedule.steps_per_epoch(), 3);
  std::set<uint64_t> keys;
  for (int epoch = 0; epoch < 2; ++epoch) {
    std::vector<int> count(3, 0);
    for (int64_t step = epoch * 3; step < (epoch + 1) * 3; ++step)
      for (const auto& [frame, key] : schedule.Items(step)) {
        ++count[frame];
        EXPECT_TRUE(keys.insert(key).second) << "a key seen twice";
      }
    EXPECT_EQ(count, (std::vector<int>{2, 1, 6})) << "epoch " << epoch;
  }

  std::vector<BaseFrame> equal(5);
  config.labels.labels_per_frame = 3;
  LabelSchedule uniform(config, equal);
  const int n = 5, per_epoch = n * 3, steps = (per_epoch + 3) / 4;
  for (int64_t step = 0; step < 2 * steps; ++step) {
    const int64_t epoch = step / steps;
    std::vector<std::pair<uint64_t, int64_t>> keyed(per_epoch);
    for (int64_t i = 0; i < per_epoch; ++i) keyed[i] = {HashKey(config.train.seed, epoch, i, HashPurpose("order")), i};
    std::sort(keyed.begin(), keyed.end());
    std::vector<std::pair<int, uint64_t>> legacy;
    for (int64_t j = (step % steps) * 4; j < std::min<int64_t>(per_epoch, (step % steps) * 4 + 4); ++j) {
      const int64_t pair = keyed[j].second;
      const int frame = static_cast<int>(pair % n);
      legacy.emplace_back(frame, HashKey(config.train.seed, frame, epoch * 3 + pair / n, HashPurpose("label")));
    }
    EXPECT_EQ(uniform.Items(step), legacy) << "step " << step;
  }
}

TEST(LabelData, KittiGatesAndSplit) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  NetConfig config;
  config.train.sources = {{KittiObjectTraining(), ""}};
  config.train.val_fraction = 0.2;
  const TrainData data = BuildTrainData(config, ".", false);
  const DataReport& r = data.report;
  std::printf("%s\n", r.Brief().c_str());
  EXPECT_EQ(r.listed, 13);
  EXPECT_EQ(r.evaluation_only, 2);  // 000000 and 000006 (SPLITS.md)
  EXPECT_EQ(r.train_frames + r.val_frames + r.sift_dropped + r.iou_dropped, 11);
  EXPECT_GE(r.val_frames, 1);
  for (const auto& b : data.train) {
    EXPECT_NE(b.id, "000000");
    EXPECT_NE(b.id, "000006");
    EXPECT_GE(b.sift_keypoints, config.gates.sift_min_keypoints);
    EXPECT_GE(b.iou, 0.5);
    for (const auto& v : data.val) EXPECT_NE(b.group, v.group);
  }
  // One sample: shapes, value ranges, and that the depth channel has points.
  ASSERT_FALSE(data.train.empty());
  const Sample s = MakeSample(data.train[0], DrawDeviation(config, data.train[0].theta0, 1), config);
  EXPECT_EQ(s.rgb.sizes(), (std::vector<int64_t>{3, 96, 320}));
  EXPECT_EQ(s.depth.sizes(), (std::vector<int64_t>{1, 96, 320}));
  EXPECT_GT((s.depth > 0).sum().item<int64_t>(), 2000);
  EXPECT_LE(s.depth.max().item<float>(), 1.0f);
  EXPECT_TRUE(torch::isfinite(s.rgb).all().item<bool>());
}

// Synthetic frame: the depth image built with the TRUE theta must match the
// frame's ground-truth EXR z-depth at the projected points. Uses
// CALICA_TEST_SEQUENCE if set, else renders one city frame with the calica
// binary (skipped when this build has no `calica sim`).
TEST(LabelData, SyntheticDepthMatchesExr) {
  std::string seq_path;
  std::unique_ptr<testing_util::TempDir> tmp;  // only when this test renders its own sequence
  if (const char* env = std::getenv("CALICA_TEST_SEQUENCE")) {
    seq_path = env;
  } else {
    const std::string calica = std::string(CALICA_BINARY_DIR) + "/app/calica";
    tmp = std::make_unique<testing_util::TempDir>("calica_labels_exr_seq_");
    seq_path = (tmp->path() / "seq").string();
    const std::string cmd = calica + " sim --scene city --frames 1 --seed 5 --quiet --out " + seq_path + " > /dev/null 2>&1";
    if (!fs::exists(calica) || std::system(cmd.c_str()) != 0)
      GTEST_SKIP() << "no `calica sim` in this build (and CALICA_TEST_SEQUENCE unset)";
  }
  const char* seq = seq_path.c_str();
  const Dataset ds = OpenDataset(seq);
  ASSERT_FALSE(ds.frames.empty());
  const DatasetFrame& f = ds.frames[0];
  ASSERT_TRUE(f.truth.has_value());
  const Calibration& t = *f.truth;
  const LidarCloud cloud = ReadVelodyneBin(f.cloud_path);
  torch::Tensor p = torch::empty({static_cast<int64_t>(cloud.size()), 3});
  for (size_t i = 0; i < cloud.size(); ++i) {
    p[i][0] = cloud[i].x;
    p[i][1] = cloud[i].y;
    p[i][2] = cloud[i].z;
  }
  const torch::Tensor depth = RenderDepth(TransformPoints(p, t.cam_from_lidar), t, /*z_depth=*/true)[0];
  const std::string exr = (fs::path(f.image_path).parent_path().parent_path().parent_path() / "depth_02" / "data" /
                           (f.id + ".exr")).string();
  const cv::Mat z = ReadDepthExr(exr);
  std::vector<double> rel;
  for (int v = 0; v < t.height; ++v)
    for (int u = 0; u < t.width; ++u) {
      const float d = depth[v][u].item<float>();
      const float g = z.at<float>(v, u);
      if (d > 0 && g > 0 && std::isfinite(g)) rel.push_back(std::abs(d - g) / g);
    }
  ASSERT_GT(rel.size(), 1000u);
  std::sort(rel.begin(), rel.end());
  // A Lidar return and the pixel-centre ray differ by up to half a pixel:
  // on surfaces that is < 1 % in depth, at silhouettes it can be anything,
  // so bound the median and the 80th percentile.
  EXPECT_LT(rel[rel.size() / 2], 0.01);
  EXPECT_LT(rel[rel.size() * 8 / 10], 0.05);
}

}  // namespace
}  // namespace calica::net
