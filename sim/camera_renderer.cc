#include "sim/camera_renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include "core/error.h"
#include "core/random.h"
#include "sim/embree_packet.h"
#include "sim/shading.h"

namespace calica {

namespace {

constexpr int kLanes = internal::kPacketSize;  // 16 = a 4 x 4 pixel block
constexpr int kBlock = 4;
constexpr uint64_t kAaPurpose = HashPurpose("camera_aa");
constexpr uint64_t kNoisePurpose = HashPurpose("camera_noise");

Rigid3d PoseAt(const Scene& scene, double t) {
  return scene.trajectory.times_s.empty() ? Rigid3d() : scene.trajectory.At(t);
}

// Per-frame constants shared by all tiles.
struct FrameContext {
  const EmbreeScene* scene;
  const Calibration* theta;
  const CameraRenderOptions* options;
  int frame;
  Eigen::Matrix3d world_from_cam_rot;
  Eigen::Matrix3f cam_from_world_rot;
  Eigen::Vector3d origin_in_world;
  Eigen::Vector3f to_sun;  // unit, world frame
  std::array<double, UsmModel::kNumParams> params;
  int tiles_x;
};

// The shaded outcome of one packet of primary rays.
struct PacketResult {
  bool hit[kLanes];
  SurfaceHit surface[kLanes];
  Eigen::Vector3f radiance[kLanes];
};

// Traces a packet of primary rays (world directions; `active` lanes only)
// and decodes the hits; with `shade`, also casts the sun's shadow rays and
// shades (else `radiance` is left unset).
void TraceAndShade(const FrameContext& ctx, const Eigen::Vector3d* dir_in_world, const bool* active, bool shade,
                   PacketResult* out) {
  const Scene& scene = ctx.scene->scene();
  RTCScene rtc = internal::ToRtc(ctx.scene->rtc_scene());
  RTCIntersectContext context = internal::CoherentContext();
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[kLanes];
  const Eigen::Vector3f o = ctx.origin_in_world.cast<float>();
  for (int i = 0; i < kLanes; ++i) {
    if (active[i]) {
      internal::SetRay16(rh.ray, i, o.x(), o.y(), o.z(), static_cast<float>(dir_in_world[i].x()),
                         static_cast<float>(dir_in_world[i].y()), static_cast<float>(dir_in_world[i].z()), 0.0f,
                         std::numeric_limits<float>::infinity());
    } else {
      internal::SetInactive16(rh.ray, i);
    }
    valid[i] = active[i] ? -1 : 0;
  }
  internal::ClearHit16(rh.hit);
  rtcIntersect16(valid, rtc, &context, &rh);

  alignas(64) RTCRay16 shadow;
  alignas(64) int shadow_valid[kLanes];
  Eigen::Vector3f albedo[kLanes];
  float n_dot_sun[kLanes];
  bool any_shadow = false;
  for (int i = 0; i < kLanes; ++i) {
    out->hit[i] = active[i] && rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
    shadow_valid[i] = 0;
    n_dot_sun[i] = 0.0f;
    if (out->hit[i]) {
      const float ng[3] = {rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]};
      const unsigned geom = rh.hit.geomID[i];
      const Mesh* mesh = geom == ctx.scene->sphere_geom_id() ? nullptr : &scene.meshes[geom];
      const TextureKind tex = mesh ? scene.materials[mesh->material].texture : TextureKind::kFlat;
      const float n_len2 = ng[0] * ng[0] + ng[1] * ng[1] + ng[2] * ng[2];
      if (mesh && n_len2 > 0.0f && std::isfinite(n_len2) &&
          (tex == TextureKind::kFlat || tex == TextureKind::kCarPaint || tex == TextureKind::kLanePaint)) {
        // Light decode (as the Lidar's): untextured triangles need no uv, so
        // the double re-read of the triangle's vertices in DecodeHit (cache
        // misses: most of the primary-ray cost beyond the Embree ceiling) is
        // skipped. Distance = Embree's float tfar (~1e-7 relative) plus the
        // first-order correction for the float rounding of the origin, normal
        // = normalised Ng facing the ray. The choice depends on the material
        // only, never on `shade`, so that the geometry buffers of a
        // supersampled frame equal those of its 1 spp pass bit for bit.
        SurfaceHit& h = out->surface[i];
        const Eigen::Vector3d& d = dir_in_world[i];
        const double nx = ng[0], ny = ng[1], nz = ng[2];
        const double n_dot_d = nx * d.x() + ny * d.y() + nz * d.z();
        const double n_len = std::sqrt(nx * nx + ny * ny + nz * nz);
        double t = rh.ray.tfar[i];
        const Eigen::Vector3d origin_error = o.cast<double>() - ctx.origin_in_world;
        if (std::abs(n_dot_d) > 1e-3 * n_len)
          t += (nx * origin_error.x() + ny * origin_error.y() + nz * origin_error.z()) / n_dot_d;
        h.distance_m = t;
        h.point_in_world = ctx.origin_in_world + t * d;
        Eigen::Vector3f n = Eigen::Vector3d(nx / n_len, ny / n_len, nz / n_len).cast<float>();
        if (n_dot_d > 0.0) n = -n;
        h.normal_in_world = n;
        h.material = mesh->material;
        h.object_id = mesh->object_id;
        h.uv.setZero();
      } else {
        out->surface[i] = ctx.scene->DecodeHit(ctx.origin_in_world, dir_in_world[i], geom, rh.hit.primID[i],
                                               rh.hit.u[i], rh.hit.v[i], ng, rh.ray.tfar[i], shade);
      }
      if (!shade) continue;
      const SurfaceHit& s = out->surface[i];
      albedo[i] = scene.materials[s.material].Albedo(s.uv);
      n_dot_sun[i] = s.normal_in_world.dot(ctx.to_sun);
      if (ctx.options->shadows && n_dot_sun[i] > 0.0f) {
        // Offset along the normal, relative to the hit distance (float
        // precision of the BVH traversal grows with distance).
        const Eigen::Vector3f p =
            (s.point_in_world + (1e-3 + 1e-4 * s.distance_m) * s.normal_in_world.cast<double>()).cast<float>();
        internal::SetRay16(shadow, i, p.x(), p.y(), p.z(), ctx.to_sun.x(), ctx.to_sun.y(), ctx.to_sun.z(), 0.0f,
                           std::numeric_limits<float>::infinity());
        shadow_valid[i] = -1;
        any_shadow = true;
        continue;
      }
    }
    internal::SetInactive16(shadow, i);
  }
  if (!shade) return;
  if (any_shadow) rtcOccluded16(shadow_valid, rtc, &context, &shadow);
  for (int i = 0; i < kLanes; ++i) {
    if (out->hit[i]) {
      const bool lit = !ctx.options->shadows || (shadow_valid[i] && shadow.tfar[i] >= 0.0f);
      out->radiance[i] = SurfaceRadiance(albedo[i], scene.sun, n_dot_sun[i], lit);
    } else if (active[i]) {
      out->radiance[i] = SkyRadiance(scene.sky, dir_in_world[i].cast<float>());
    } else {
      out->radiance[i].setZero();
    }
  }
}

}  // namespace

struct CameraRenderer::RayTable {
  int width = 0, height = 0;
  std::array<double, UsmModel::kNumParams> params{};
  std::vector<float> dir;      // 3 per pixel, unit, camera frame
  std::vector<uint8_t> valid;  // 1 per pixel
  // Rays through the pixel corners (x - 0.5, y - 0.5), (width + 1) x (height + 1),
  // for supersampling (empty unless spp > 1 was asked for).
  std::vector<double> corner_dir;
  std::vector<uint8_t> corner_valid;

  // The ray through (x + ox, y + oy), ox, oy in [-0.5, 0.5): bilinear in the
  // four corner rays, renormalised. The unprojection is smooth on the scale
  // of a pixel, so this differs from CamFromImg by ~|d^2 ray / du^2| / 8
  // ~ 1 / (8 f^2) rad (< 1e-3 px); near the valid rim (a corner without a
  // ray) the exact CamFromImg is used.
  std::optional<Eigen::Vector3d> Sample(int x, int y, double ox, double oy) const {
    const size_t stride = static_cast<size_t>(width) + 1;
    const size_t c00 = static_cast<size_t>(y) * stride + x, c10 = c00 + 1, c01 = c00 + stride, c11 = c01 + 1;
    if (!(corner_valid[c00] && corner_valid[c10] && corner_valid[c01] && corner_valid[c11]))
      return CamFromImg(CameraModelId::kUsm, params.data(), Eigen::Vector2d(x + ox, y + oy));
    const double ax = ox + 0.5, ay = oy + 0.5;
    auto corner = [&](size_t c) { return Eigen::Map<const Eigen::Vector3d>(&corner_dir[3 * c]); };
    const Eigen::Vector3d d =
        (1 - ay) * ((1 - ax) * corner(c00) + ax * corner(c10)) + ay * ((1 - ax) * corner(c01) + ax * corner(c11));
    return d.normalized();
  }
};

std::string CameraRenderOptions::Check() const {
  if (samples_per_pixel < 1 || samples_per_pixel > 1024) return "camera option samples_per_pixel must be in [1, 1024]";
  if (!(exposure > 0.0) || !std::isfinite(exposure)) return "camera option exposure must be finite and > 0";
  if (!(read_noise >= 0.0) || !std::isfinite(read_noise)) return "camera option read_noise must be finite and >= 0";
  if (!(shot_noise >= 0.0) || !std::isfinite(shot_noise)) return "camera option shot_noise must be finite and >= 0";
  return "";
}

CameraRenderer::CameraRenderer(const EmbreeScene& scene) : scene_(&scene) {}

std::shared_ptr<const CameraRenderer::RayTable> CameraRenderer::Rays(const Calibration& theta, bool corners) const {
  const auto params = theta.UsmParams();
  {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    if (cache_ && cache_->width == theta.width && cache_->height == theta.height && cache_->params == params &&
        (!corners || !cache_->corner_dir.empty()))
      return cache_;
  }
  // Intrinsics changed (drift changes f and xi every frame in `calica sim`):
  // rebuild the cached table in place when no render still holds it. Fresh
  // pages cost ~35 us each to fault in on the 2-core VM (a new 6 MB table
  // per frame was ~50 ms of page faults); reused storage costs nothing.
  std::shared_ptr<RayTable> table;
  {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    if (cache_ && cache_.use_count() == 1) table = std::move(cache_);
  }
  if (!table) table = std::make_shared<RayTable>();
  table->width = theta.width;
  table->height = theta.height;
  table->params = params;
  table->dir.assign(3 * static_cast<size_t>(theta.width) * theta.height, 0.0f);
  table->valid.assign(static_cast<size_t>(theta.width) * theta.height, 0);
  tbb::parallel_for(0, theta.height, [&](int y) {
    for (int x = 0; x < theta.width; ++x) {
      const auto ray = CamFromImg(CameraModelId::kUsm, params.data(), Eigen::Vector2d(x, y));
      if (!ray) continue;
      const size_t p = static_cast<size_t>(y) * theta.width + x;
      for (int k = 0; k < 3; ++k) table->dir[3 * p + k] = static_cast<float>((*ray)[k]);
      table->valid[p] = 1;
    }
  });
  if (!corners) {
    table->corner_dir.clear();  // keeps the capacity; empty = "no corner rays"
    table->corner_valid.clear();
  } else {
    const size_t stride = static_cast<size_t>(theta.width) + 1;
    table->corner_dir.assign(3 * stride * (theta.height + 1), 0.0);
    table->corner_valid.assign(stride * (theta.height + 1), 0);
    tbb::parallel_for(0, theta.height + 1, [&](int y) {
      for (int x = 0; x <= theta.width; ++x) {
        const auto ray = CamFromImg(CameraModelId::kUsm, params.data(), Eigen::Vector2d(x - 0.5, y - 0.5));
        if (!ray) continue;
        const size_t c = static_cast<size_t>(y) * stride + x;
        for (int k = 0; k < 3; ++k) table->corner_dir[3 * c + k] = (*ray)[k];
        table->corner_valid[c] = 1;
      }
    });
  }
  std::lock_guard<std::mutex> lock(cache_mutex_);
  cache_ = table;
  return table;
}

int CameraRenderer::NumTiles(const Calibration& theta) {
  return ((theta.width + kTileSize - 1) / kTileSize) * ((theta.height + kTileSize - 1) / kTileSize);
}

CameraFrame CameraRenderer::Allocate(const Calibration& theta, const CameraRenderOptions& options) {
  CameraFrame f;
  f.rgb = cv::Mat(theta.height, theta.width, CV_8UC3, cv::Scalar::all(0));
  f.valid = cv::Mat(theta.height, theta.width, CV_8UC1, cv::Scalar::all(0));
  f.depth = cv::Mat(theta.height, theta.width, CV_32FC1, cv::Scalar::all(0));
  if (options.normals) f.normal = cv::Mat(theta.height, theta.width, CV_32FC3, cv::Scalar::all(0));
  if (options.object_ids) f.object_id = cv::Mat(theta.height, theta.width, CV_32SC1, cv::Scalar::all(-1));
  return f;
}

CameraFrame CameraRenderer::Render(int frame, const Calibration& theta, const CameraRenderOptions& options) const {
  return RenderAt(frame * scene_->scene().frame_period_s, frame, theta, options);
}

CameraFrame CameraRenderer::RenderAt(double time_s, int frame, const Calibration& theta,
                                     const CameraRenderOptions& options) const {
  CameraFrame out = Allocate(theta, options);
  std::vector<int> tiles(NumTiles(theta));
  for (size_t i = 0; i < tiles.size(); ++i) tiles[i] = static_cast<int>(i);
  RenderTiles(time_s, frame, theta, options, tiles, &out);
  return out;
}

void CameraRenderer::RenderTiles(double time_s, int frame, const Calibration& theta,
                                 const CameraRenderOptions& options, const std::vector<int>& tiles,
                                 CameraFrame* out) const {
  if (const std::string p = options.Check(); !p.empty()) throw ConfigError(p);
  if (const std::string p = theta.Validate(); !p.empty()) throw ConfigError("camera theta: " + p);
  CALICA_CHECK(out->rgb.rows == theta.height && out->rgb.cols == theta.width && out->rgb.type() == CV_8UC3);
  CALICA_CHECK(!options.normals || (out->normal.rows == theta.height && out->normal.type() == CV_32FC3));
  CALICA_CHECK(!options.object_ids || (out->object_id.rows == theta.height && out->object_id.type() == CV_32SC1));
  const Scene& scene = scene_->scene();
  const std::shared_ptr<const RayTable> rays = Rays(theta, options.samples_per_pixel > 1);

  FrameContext ctx;
  ctx.scene = scene_;
  ctx.theta = &theta;
  ctx.options = &options;
  ctx.frame = frame;
  const Rigid3d world_from_cam = PoseAt(scene, time_s) * theta.cam_from_lidar.Inverse();
  ctx.world_from_cam_rot = world_from_cam.rotation.toRotationMatrix();
  ctx.cam_from_world_rot = ctx.world_from_cam_rot.transpose().cast<float>();
  ctx.origin_in_world = world_from_cam.translation;
  ctx.to_sun = scene.sun.direction_to_sun.normalized();
  ctx.params = theta.UsmParams();
  ctx.tiles_x = (theta.width + kTileSize - 1) / kTileSize;
  const int spp = options.samples_per_pixel;
  const int strata_x = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(spp))));
  const int strata_y = (spp + strata_x - 1) / strata_x;
  const float read_var = static_cast<float>(options.read_noise * options.read_noise);
  const float shot_var = static_cast<float>(options.shot_noise * options.shot_noise);

  // HashKey(seed, frame, pixel, "camera_noise") with its (seed, frame) half
  // hoisted out of the pixel loop: the same keys (same bytes), two of the
  // seven hashes a pixel fewer.
  const uint64_t noise_key_prefix = SplitMix64(SplitMix64(options.seed) ^ static_cast<uint64_t>(frame));

  auto render_tile = [&](int tile) {
    const int x0 = (tile % ctx.tiles_x) * kTileSize, y0 = (tile / ctx.tiles_x) * kTileSize;
    PacketResult result;
    for (int by = y0; by < std::min(y0 + kTileSize, theta.height); by += kBlock) {
      for (int bx = x0; bx < std::min(x0 + kTileSize, theta.width); bx += kBlock) {
        // Lane i = pixel (bx + i % 4, by + i / 4).
        bool in_image[kLanes], active[kLanes];
        long pixel[kLanes];
        Eigen::Vector3d dir_in_world[kLanes];
        for (int i = 0; i < kLanes; ++i) {
          const int x = bx + i % kBlock, y = by + i / kBlock;
          in_image[i] = x < theta.width && y < theta.height;
          pixel[i] = in_image[i] ? static_cast<long>(y) * theta.width + x : 0;
          active[i] = in_image[i] && rays->valid[pixel[i]];
          if (active[i])
            dir_in_world[i] = ctx.world_from_cam_rot *
                              Eigen::Map<const Eigen::Vector3f>(&rays->dir[3 * pixel[i]]).cast<double>();
        }
        // 1) Pixel-centre rays: geometry buffers (and the colour when spp = 1).
        TraceAndShade(ctx, dir_in_world, active, /*shade=*/spp == 1, &result);
        Eigen::Vector3f sum[kLanes];
        for (int i = 0; i < kLanes; ++i) {
          sum[i] = spp == 1 ? result.radiance[i] : Eigen::Vector3f::Zero();
          if (!active[i]) continue;
          const int x = bx + i % kBlock, y = by + i / kBlock;
          out->valid.ptr<uint8_t>(y)[x] = 255;
          const Eigen::Vector3f dir_cam(rays->dir[3 * pixel[i]], rays->dir[3 * pixel[i] + 1], rays->dir[3 * pixel[i] + 2]);
          if (result.hit[i]) {
            const SurfaceHit& s = result.surface[i];
            out->depth.ptr<float>(y)[x] = static_cast<float>(s.distance_m * dir_cam.z());
            if (options.normals) {
              const Eigen::Vector3f n = ctx.cam_from_world_rot * s.normal_in_world;
              for (int k = 0; k < 3; ++k) out->normal.ptr<float>(y)[3 * x + k] = n[k];
            }
            if (options.object_ids) out->object_id.ptr<int32_t>(y)[x] = s.object_id;
          }
        }
        // 2) Stratified, jittered samples for the colour when spp > 1.
        if (spp > 1) {
          for (int s = 0; s < spp; ++s) {
            bool sample_active[kLanes];
            for (int i = 0; i < kLanes; ++i) {
              sample_active[i] = false;
              if (!active[i]) continue;
              // Stream per (pixel, sample): spp <= 1024 keeps the index unique.
              RandomStream aa(HashKey(options.seed, static_cast<uint64_t>(frame),
                                      static_cast<uint64_t>(pixel[i]) * 1024 + s, kAaPurpose));
              const double jx = aa.Uniform(), jy = aa.Uniform();
              const double ox = ((s % strata_x) + jx) / strata_x - 0.5, oy = ((s / strata_x) + jy) / strata_y - 0.5;
              const auto ray = rays->Sample(bx + i % kBlock, by + i / kBlock, ox, oy);
              if (!ray) continue;  // a sample beyond the valid rim counts as black
              dir_in_world[i] = ctx.world_from_cam_rot * (*ray);
              sample_active[i] = true;
            }
            TraceAndShade(ctx, dir_in_world, sample_active, /*shade=*/true, &result);
            for (int i = 0; i < kLanes; ++i) sum[i] += result.radiance[i];
          }
        }
        // 3) Sensor: exposure, noise, sRGB, 8 bits.
        for (int i = 0; i < kLanes; ++i) {
          if (!active[i]) continue;
          const int x = bx + i % kBlock, y = by + i / kBlock;
          const Eigen::Vector3f signal = sum[i] * static_cast<float>(options.exposure / spp);
          const uint64_t key = SplitMix64(SplitMix64(noise_key_prefix ^ static_cast<uint64_t>(pixel[i])) ^ kNoisePurpose);
          uint8_t* rgb = out->rgb.ptr<uint8_t>(y) + 3 * x;
          for (int c = 0; c < 3; ++c) {
            float v = signal[c];
            if (options.noise) {
              const float sigma = std::sqrt(read_var + shot_var * std::max(v, 0.0f));
              v += sigma * ApproxNormalFromBits(SplitMix64(key + static_cast<uint64_t>(c)));
            }
            rgb[c] = LinearToSrgb8(v);
          }
        }
      }
    }
  };
  // Tiles write disjoint pixels, so any split of the list gives the same bytes.
  tbb::parallel_for(tbb::blocked_range<size_t>(0, tiles.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      CALICA_CHECK(tiles[i] >= 0 && tiles[i] < NumTiles(theta));
      render_tile(tiles[i]);
    }
  });
}

RayPackets CameraRenderer::CentrePackets(double time_s, const Calibration& theta) const {
  const std::shared_ptr<const RayTable> rays = Rays(theta, false);
  const Rigid3d world_from_cam = PoseAt(scene_->scene(), time_s) * theta.cam_from_lidar.Inverse();
  const Eigen::Matrix3d rot = world_from_cam.rotation.toRotationMatrix();
  const Eigen::Vector3f origin = world_from_cam.translation.cast<float>();
  const int tiles_x = (theta.width + kTileSize - 1) / kTileSize;
  RayPackets packets;
  for (int tile = 0; tile < NumTiles(theta); ++tile) {
    const int x0 = (tile % tiles_x) * kTileSize, y0 = (tile / tiles_x) * kTileSize;
    for (int by = y0; by < std::min(y0 + kTileSize, theta.height); by += kBlock)
      for (int bx = x0; bx < std::min(x0 + kTileSize, theta.width); bx += kBlock) {
        for (int i = 0; i < kLanes; ++i) {
          const int x = bx + i % kBlock, y = by + i / kBlock;
          if (x >= theta.width || y >= theta.height) continue;
          const size_t p = static_cast<size_t>(y) * theta.width + x;
          if (!rays->valid[p]) continue;
          const Eigen::Vector3d d = rot * Eigen::Map<const Eigen::Vector3f>(&rays->dir[3 * p]).cast<double>();
          packets.Push(origin, d.cast<float>(), std::numeric_limits<float>::infinity());
        }
        packets.ClosePacket();
      }
  }
  return packets;
}

}  // namespace calica
