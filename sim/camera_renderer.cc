#include "sim/camera_renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

// What the camera's hit decode needs of one Embree triangle geometry (=
// mesh index), in one compact record: Mesh and Material span several cache
// lines each and sit far apart.
struct GeomInfo {
  int material = 0;
  int object_id = 0;
  bool needs_uv = false;                       // the material's albedo depends on uv
  const Eigen::Vector3i* triangles = nullptr;  // for the per-vertex uvs
  const Eigen::Vector2f* uvs = nullptr;        // null: dominant-plane uv
};

bool TextureUsesUv(TextureKind kind) {
  return !(kind == TextureKind::kFlat || kind == TextureKind::kCarPaint || kind == TextureKind::kLanePaint);
}

std::vector<GeomInfo> BuildGeomTable(const Scene& scene) {
  std::vector<GeomInfo> table(scene.meshes.size());
  for (size_t g = 0; g < scene.meshes.size(); ++g) {
    const Mesh& mesh = scene.meshes[g];
    GeomInfo& info = table[g];
    info.material = mesh.material;
    info.object_id = mesh.object_id;
    info.needs_uv = TextureUsesUv(scene.materials[mesh.material].texture);
    info.triangles = mesh.triangles.data();
    info.uvs = mesh.uvs.empty() ? nullptr : mesh.uvs.data();
  }
  return table;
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
  Eigen::Vector3f origin_f;        // the float origin the rays start from
  Eigen::Vector3d origin_error;    // origin_f - origin_in_world
  Eigen::Vector3f to_sun;  // unit, world frame
  int tiles_x;
  std::vector<GeomInfo> geoms;  // by Embree geometry ID (triangle meshes)
};

// The shaded outcome of one packet of primary rays.
struct PacketResult {
  bool hit[kLanes];
  SurfaceHit surface[kLanes];
  Eigen::Vector3f radiance[kLanes];
};

// Light decode of a triangle hit (as the Lidar's): no re-read of the
// triangle's vertices, whose cache misses were most of the primary-ray cost
// beyond the Embree ceiling. Distance = Embree's float tfar (~1e-7
// relative) plus the first-order correction for the float rounding of the
// origin; normal = normalised Ng facing the ray; uv (with `with_uv` and a
// textured material only) from Embree's barycentrics over the mesh's
// per-vertex uvs, else the dominant plane of the hit point, as DecodeHit.
// The path depends on the geometry only, never on `with_uv`, so that the
// geometry buffers of a supersampled frame equal those of its 1 spp pass
// bit for bit. Returns false (DecodeHit must do it) for a degenerate Ng.
bool LightDecode(const FrameContext& ctx, const GeomInfo& g, const Eigen::Vector3d& d, const float* ng, float tfar,
                 unsigned prim, float bary_u, float bary_v, bool with_uv, SurfaceHit* h) {
  // The unit normal in float (the precision it is stored in): one square
  // root and one division; only the distance needs double.
  Eigen::Vector3f n(ng[0], ng[1], ng[2]);
  const float n_len2 = n.squaredNorm();
  if (!(n_len2 > 0.0f) || !std::isfinite(n_len2)) return false;
  n *= 1.0f / std::sqrt(n_len2);
  const Eigen::Vector3d nd = n.cast<double>();
  const double n_dot_d = nd.dot(d);
  double t = tfar;
  if (std::abs(n_dot_d) > 1e-3) t += ctx.origin_error.dot(nd) / n_dot_d;
  h->distance_m = t;
  h->point_in_world = ctx.origin_in_world + t * d;
  if (n_dot_d > 0.0) n = -n;
  h->normal_in_world = n;
  h->material = g.material;
  h->object_id = g.object_id;
  if (with_uv && g.needs_uv) {
    if (g.uvs) {
      const Eigen::Vector3i& tri = g.triangles[prim];
      h->uv = (1.0f - bary_u - bary_v) * g.uvs[tri[0]] + bary_u * g.uvs[tri[1]] + bary_v * g.uvs[tri[2]];
    } else {
      h->uv = DominantPlaneUv(h->point_in_world, n);
    }
  } else {
    h->uv.setZero();
  }
  return true;
}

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
  const Eigen::Vector3f& o = ctx.origin_f;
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
      // Spheres keep DecodeHit's exact re-solve in double.
      if (geom == ctx.scene->sphere_geom_id() ||
          !LightDecode(ctx, ctx.geoms[geom], dir_in_world[i], ng, rh.ray.tfar[i], rh.hit.primID[i], rh.hit.u[i],
                       rh.hit.v[i], shade, &out->surface[i]))
        out->surface[i] = ctx.scene->DecodeHit(ctx.origin_in_world, dir_in_world[i], geom, rh.hit.primID[i],
                                               rh.hit.u[i], rh.hit.v[i], ng, rh.ray.tfar[i], shade);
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

// Row pointers of the output buffers for the four pixel rows of a block
// (null past the image's last row or for a buffer not asked for): one
// cv::Mat::ptr per row and block instead of one per pixel and buffer.
struct BlockRows {
  uint8_t* rgb[kBlock] = {};
  uint8_t* valid[kBlock] = {};
  float* depth[kBlock] = {};
  float* normal[kBlock] = {};
  int32_t* object_id[kBlock] = {};
  BlockRows(CameraFrame* f, int by, int height, const CameraRenderOptions& options) {
    for (int r = 0; r < kBlock && by + r < height; ++r) {
      rgb[r] = f->rgb.ptr<uint8_t>(by + r);
      valid[r] = f->valid.ptr<uint8_t>(by + r);
      depth[r] = f->depth.ptr<float>(by + r);
      if (options.normals) normal[r] = f->normal.ptr<float>(by + r);
      if (options.object_ids) object_id[r] = f->object_id.ptr<int32_t>(by + r);
    }
  }
};

// Per-frame constants of the sensor model (shading.h).
struct SensorModel {
  float gain = 1.0f;  // exposure / spp
  bool noise = false;
  float read_var = 0.0f, shot_var = 0.0f;
  // The noise of a pixel is one hash, SplitMix64(noise_key_prefix ^ pixel),
  // whose 64 bits feed the three channels (ApproxNormal3FromBits).
  uint64_t noise_key_prefix = 0;
};

// The sensor stage of one packet: exposure, noise, sRGB, 8 bits, into
// codes[lane][channel]; channel-major lane arrays, so that the 48 square
// roots, clamps and conversions go four at a time. Hand-written SSE2
// rather than Eigen arrays: Eigen's SSE square root is the rsqrtps
// approximation, whose bits differ between CPU vendors; sqrtps is exactly
// rounded, as is the scalar fallback, so both give the same bytes.
void SensorCodes(const SensorModel& m, const Eigen::Vector3f* radiance_sum, const long* pixel,
                 uint8_t codes[kLanes][3]) {
  alignas(16) float v[3][kLanes];
  alignas(16) float normal[3][kLanes];
  for (int i = 0; i < kLanes; ++i)
    for (int c = 0; c < 3; ++c) v[c][i] = radiance_sum[i][c] * m.gain;
  if (m.noise) {
    for (int i = 0; i < kLanes; ++i) {
      float draw[3];
      ApproxNormal3FromBits(SplitMix64(m.noise_key_prefix ^ static_cast<uint64_t>(pixel[i])), draw);
      for (int c = 0; c < 3; ++c) normal[c][i] = draw[c];
    }
  }
  // v += sqrt(read_var + shot_var * max(v, 0)) * normal, then the grid step
  // of LinearToSrgb8 (clamp to [0, 1], NaN to 0).
  alignas(16) int32_t step[3][kLanes];
#if defined(__SSE2__)
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), half = _mm_set1_ps(0.5f);
  const __m128 steps = _mm_set1_ps(65535.0f), read = _mm_set1_ps(m.read_var), shot = _mm_set1_ps(m.shot_var);
  for (int c = 0; c < 3; ++c) {
    for (int i = 0; i < kLanes; i += 4) {
      __m128 x = _mm_load_ps(&v[c][i]);
      if (m.noise) {
        const __m128 sigma = _mm_sqrt_ps(_mm_add_ps(read, _mm_mul_ps(shot, _mm_max_ps(x, zero))));
        x = _mm_add_ps(x, _mm_mul_ps(sigma, _mm_load_ps(&normal[c][i])));
      }
      x = _mm_min_ps(_mm_max_ps(x, zero), one);  // maxps returns its second operand (0) for NaN
      _mm_store_si128(reinterpret_cast<__m128i*>(&step[c][i]), _mm_cvttps_epi32(_mm_add_ps(_mm_mul_ps(x, steps), half)));
    }
  }
#else
  for (int c = 0; c < 3; ++c) {
    for (int i = 0; i < kLanes; ++i) {
      float x = v[c][i];
      if (m.noise) x += std::sqrt(m.read_var + m.shot_var * (x > 0.0f ? x : 0.0f)) * normal[c][i];
      x = x > 0.0f ? x : 0.0f;
      x = x < 1.0f ? x : 1.0f;
      step[c][i] = static_cast<int32_t>(x * 65535.0f + 0.5f);
    }
  }
#endif
  for (int i = 0; i < kLanes; ++i)
    for (int c = 0; c < 3; ++c) codes[i][c] = SrgbCodeOfStep(step[c][i]);
}

}  // namespace

struct CameraRenderer::RayTable {
  int width = 0, height = 0;
  CameraModelId model = CameraModelId::kUsm;
  CameraParams params{};
  // Pixel-centre rays (unit, camera frame) in render order, so that a frame
  // streams through them: per 4 x 4 block, tiles row-major and the blocks
  // of a tile row-major, 16 x, then 16 y, then 16 z (lane i = pixel
  // (i % 4, i / 4) of the block) in `dir` and 16 flags in `valid` (0 also
  // for a block's lanes beyond the image).
  int tiles_x = 0;
  std::vector<float> dir;
  std::vector<uint8_t> valid;
  static constexpr int kBlocksPerTileRow = CameraRenderer::kTileSize / kBlock;

  // The block whose top-left pixel is (bx, by) (multiples of 4).
  size_t Block(int bx, int by) const {
    const int tile = (by / CameraRenderer::kTileSize) * tiles_x + bx / CameraRenderer::kTileSize;
    const int in_tile = ((by % CameraRenderer::kTileSize) / kBlock) * kBlocksPerTileRow +
                        (bx % CameraRenderer::kTileSize) / kBlock;
    return static_cast<size_t>(tile) * kBlocksPerTileRow * kBlocksPerTileRow + in_tile;
  }
  const float* BlockDir(size_t block) const { return &dir[3 * kLanes * block]; }
  const uint8_t* BlockValid(size_t block) const { return &valid[kLanes * block]; }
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
      return CamFromImg(model, params.data(), Eigen::Vector2d(x + ox, y + oy));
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
  const CameraParams params = theta.Params();
  {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    if (cache_ && cache_->width == theta.width && cache_->height == theta.height && cache_->model == theta.model &&
        cache_->params == params &&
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
  table->model = theta.model;
  table->params = params;
  table->tiles_x = (theta.width + kTileSize - 1) / kTileSize;
  const size_t blocks = static_cast<size_t>(NumTiles(theta)) * kTileSize * kTileSize / (kBlock * kBlock);
  table->dir.assign(3 * kLanes * blocks, 0.0f);
  table->valid.assign(kLanes * blocks, 0);
  tbb::parallel_for(0, theta.height, [&](int y) {
    for (int x = 0; x < theta.width; ++x) {
      const auto ray = CamFromImg(theta.model, params.data(), Eigen::Vector2d(x, y));
      if (!ray) continue;
      const size_t block = table->Block(x - x % kBlock, y - y % kBlock);
      const int lane = (y % kBlock) * kBlock + x % kBlock;
      for (int k = 0; k < 3; ++k) table->dir[3 * kLanes * block + k * kLanes + lane] = static_cast<float>((*ray)[k]);
      table->valid[kLanes * block + lane] = 1;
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
        const auto ray = CamFromImg(theta.model, params.data(), Eigen::Vector2d(x - 0.5, y - 0.5));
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
  const Rigid3d world_from_cam = scene.trajectory.At(time_s) * theta.cam_from_lidar.Inverse();
  ctx.world_from_cam_rot = world_from_cam.rotation.toRotationMatrix();
  ctx.cam_from_world_rot = ctx.world_from_cam_rot.transpose().cast<float>();
  ctx.origin_in_world = world_from_cam.translation;
  ctx.origin_f = ctx.origin_in_world.cast<float>();
  ctx.origin_error = ctx.origin_f.cast<double>() - ctx.origin_in_world;
  ctx.geoms = BuildGeomTable(scene);
  ctx.to_sun = scene.sun.direction_to_sun.normalized();
  ctx.tiles_x = (theta.width + kTileSize - 1) / kTileSize;
  const int spp = options.samples_per_pixel;
  const int strata_x = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(spp))));
  const int strata_y = (spp + strata_x - 1) / strata_x;
  SensorModel sensor;
  sensor.gain = static_cast<float>(options.exposure / spp);
  sensor.noise = options.noise;
  sensor.read_var = static_cast<float>(options.read_noise * options.read_noise);
  sensor.shot_var = static_cast<float>(options.shot_noise * options.shot_noise);
  // The (seed, frame, "camera_noise") part of HashKey, hoisted out of the
  // pixel loop; one hash a pixel remains (it was five).
  sensor.noise_key_prefix =
      SplitMix64(SplitMix64(SplitMix64(options.seed) ^ static_cast<uint64_t>(frame)) ^ kNoisePurpose);

  auto render_tile = [&](int tile) {
    const int x0 = (tile % ctx.tiles_x) * kTileSize, y0 = (tile / ctx.tiles_x) * kTileSize;
    PacketResult result;
    for (int by = y0; by < std::min(y0 + kTileSize, theta.height); by += kBlock) {
      for (int bx = x0; bx < std::min(x0 + kTileSize, theta.width); bx += kBlock) {
        // Lane i = pixel (bx + i % 4, by + i / 4).
        const size_t block = rays->Block(bx, by);
        const float* dir_cam = rays->BlockDir(block);  // x lanes, y lanes, z lanes
        const uint8_t* block_valid = rays->BlockValid(block);
        bool active[kLanes];
        long pixel[kLanes];
        Eigen::Vector3d dir_in_world[kLanes];
        for (int i = 0; i < kLanes; ++i) {
          const int x = bx + i % kBlock, y = by + i / kBlock;
          active[i] = block_valid[i] != 0;  // 0 beyond the image
          pixel[i] = active[i] ? static_cast<long>(y) * theta.width + x : 0;
          if (active[i])
            dir_in_world[i] =
                ctx.world_from_cam_rot *
                Eigen::Vector3d(dir_cam[i], dir_cam[kLanes + i], dir_cam[2 * kLanes + i]);
        }
        // 1) Pixel-centre rays: geometry buffers (and the colour when spp = 1).
        TraceAndShade(ctx, dir_in_world, active, /*shade=*/spp == 1, &result);
        const BlockRows rows(out, by, theta.height, options);
        Eigen::Vector3f sum[kLanes];
        for (int i = 0; i < kLanes; ++i) {
          sum[i] = spp == 1 ? result.radiance[i] : Eigen::Vector3f::Zero();
          if (!active[i]) continue;
          const int r = i / kBlock, x = bx + i % kBlock;
          rows.valid[r][x] = 255;
          if (result.hit[i]) {
            const SurfaceHit& s = result.surface[i];
            rows.depth[r][x] = static_cast<float>(s.distance_m * dir_cam[2 * kLanes + i]);
            if (rows.normal[r]) {
              const Eigen::Vector3f n = ctx.cam_from_world_rot * s.normal_in_world;
              for (int k = 0; k < 3; ++k) rows.normal[r][3 * x + k] = n[k];
            }
            if (rows.object_id[r]) rows.object_id[r][x] = s.object_id;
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
        uint8_t codes[kLanes][3];
        SensorCodes(sensor, sum, pixel, codes);
        for (int i = 0; i < kLanes; ++i) {
          if (!active[i]) continue;
          uint8_t* rgb = rows.rgb[i / kBlock] + 3 * (bx + i % kBlock);
          for (int c = 0; c < 3; ++c) rgb[c] = codes[i][c];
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
  const Rigid3d world_from_cam = scene_->scene().trajectory.At(time_s) * theta.cam_from_lidar.Inverse();
  const Eigen::Matrix3d rot = world_from_cam.rotation.toRotationMatrix();
  const Eigen::Vector3f origin = world_from_cam.translation.cast<float>();
  const int tiles_x = (theta.width + kTileSize - 1) / kTileSize;
  RayPackets packets;
  for (int tile = 0; tile < NumTiles(theta); ++tile) {
    const int x0 = (tile % tiles_x) * kTileSize, y0 = (tile / tiles_x) * kTileSize;
    for (int by = y0; by < std::min(y0 + kTileSize, theta.height); by += kBlock)
      for (int bx = x0; bx < std::min(x0 + kTileSize, theta.width); bx += kBlock) {
        const size_t block = rays->Block(bx, by);
        const float* dir_cam = rays->BlockDir(block);
        for (int i = 0; i < kLanes; ++i) {
          if (!rays->BlockValid(block)[i]) continue;
          const Eigen::Vector3d d =
              rot * Eigen::Vector3d(dir_cam[i], dir_cam[kLanes + i], dir_cam[2 * kLanes + i]);
          packets.Push(origin, d.cast<float>(), std::numeric_limits<float>::infinity());
        }
        packets.ClosePacket();
      }
  }
  return packets;
}

}  // namespace calica
