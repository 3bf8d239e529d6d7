#include "sim/embree_scene.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/error.h"
#include "core/log.h"
#include "sim/embree_packet.h"

namespace calica {

namespace {

// Installed once per device: Embree calls it for every API error. Errors go
// to calica's logger here (shown with --verbose) and become an exception
// after the call that caused them (an exception must not cross Embree's C
// frames), whose one line the app prints.
void EmbreeErrorCallback(void* /*user*/, RTCError code, const char* message) {
  Log(LogLevel::kError, "embree", "error " + std::to_string(static_cast<int>(code)) + ": " + (message ? message : ""));
}

void ThrowIfDeviceError(RTCDevice device, const char* what) {
  const RTCError code = rtcGetDeviceError(device);
  if (code != RTC_ERROR_NONE)
    throw std::runtime_error(std::string("embree error ") + std::to_string(static_cast<int>(code)) + " during " + what);
}

}  // namespace

EmbreeScene::EmbreeScene(const Scene& scene) : scene_(&scene) {
  const int num_materials = static_cast<int>(scene.materials.size());
  // 1) Device, with the error callback installed before anything else.
  device_ = rtcNewDevice(nullptr);
  if (!device_) throw std::runtime_error("embree: rtcNewDevice failed (unsupported CPU?)");
  rtcSetDeviceErrorFunction(device_, EmbreeErrorCallback, nullptr);
  // 2) Scene: built once with high BVH quality, traced many times.
  rtc_scene_ = rtcNewScene(device_);
  rtcSetSceneBuildQuality(rtc_scene_, RTC_BUILD_QUALITY_HIGH);
  rtcSetSceneFlags(rtc_scene_, RTC_SCENE_FLAG_NONE);

  // 3) Geometries: create, fill buffers (copied: Embree-owned, padded as
  //    Embree requires), commit the geometry, attach it to the scene under a
  //    fixed ID, then release our reference (the scene keeps its own).
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    const Mesh& mesh = scene.meshes[m];
    if (mesh.triangles.empty() || mesh.vertices.empty()) continue;
    if (mesh.material < 0 || mesh.material >= num_materials)
      throw ConfigError("scene mesh '" + mesh.name + "': material " + std::to_string(mesh.material) + " does not exist");
    if (!mesh.uvs.empty() && mesh.uvs.size() != mesh.vertices.size())
      throw ConfigError("scene mesh '" + mesh.name + "': uvs must be empty or one per vertex");
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                 3 * sizeof(float), mesh.vertices.size()));
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(unsigned), mesh.triangles.size()));
    ThrowIfDeviceError(device_, "geometry buffer allocation");
    for (size_t v = 0; v < mesh.vertices.size(); ++v)
      for (int c = 0; c < 3; ++c) vertices[3 * v + c] = mesh.vertices[v][c];
    const int nv = static_cast<int>(mesh.vertices.size());
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      for (int c = 0; c < 3; ++c) {
        const int idx = mesh.triangles[t][c];
        if (idx < 0 || idx >= nv) {
          rtcReleaseGeometry(geom);
          throw ConfigError("scene mesh '" + mesh.name + "': triangle " + std::to_string(t) +
                            " indexes missing vertex " + std::to_string(idx));
        }
        indices[3 * t + c] = static_cast<unsigned>(idx);
      }
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(rtc_scene_, geom, static_cast<unsigned>(m));
    rtcReleaseGeometry(geom);
  }
  if (!scene.spheres.empty()) {
    for (const Sphere& s : scene.spheres)
      if (s.material < 0 || s.material >= num_materials || !(s.radius > 0.0f))
        throw ConfigError("scene sphere: material must exist and radius be > 0");
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_SPHERE_POINT);
    auto* xyzr = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4,
                                                             4 * sizeof(float), scene.spheres.size()));
    ThrowIfDeviceError(device_, "sphere buffer allocation");
    for (size_t i = 0; i < scene.spheres.size(); ++i) {
      xyzr[4 * i + 0] = scene.spheres[i].center.x();
      xyzr[4 * i + 1] = scene.spheres[i].center.y();
      xyzr[4 * i + 2] = scene.spheres[i].center.z();
      xyzr[4 * i + 3] = scene.spheres[i].radius;
    }
    rtcCommitGeometry(geom);
    sphere_geom_id_ = static_cast<unsigned>(scene.meshes.size());
    rtcAttachGeometryByID(rtc_scene_, geom, sphere_geom_id_);
    rtcReleaseGeometry(geom);
  }
  // 4) Commit the scene (builds the BVH); it is immutable from here on.
  rtcCommitScene(rtc_scene_);
  ThrowIfDeviceError(device_, "scene build");
}

void EmbreeScene::Release() noexcept {
  // Release in reverse order of creation: scene (drops its geometries), then device.
  if (rtc_scene_) rtcReleaseScene(rtc_scene_);
  if (device_) rtcReleaseDevice(device_);
  rtc_scene_ = nullptr;
  device_ = nullptr;
}

EmbreeScene::~EmbreeScene() { Release(); }

EmbreeScene::EmbreeScene(EmbreeScene&& other) noexcept
    : scene_(other.scene_), device_(other.device_), rtc_scene_(other.rtc_scene_), sphere_geom_id_(other.sphere_geom_id_) {
  other.device_ = nullptr;
  other.rtc_scene_ = nullptr;
}

EmbreeScene& EmbreeScene::operator=(EmbreeScene&& other) noexcept {
  if (this != &other) {
    Release();
    scene_ = other.scene_;
    device_ = std::exchange(other.device_, nullptr);
    rtc_scene_ = std::exchange(other.rtc_scene_, nullptr);
    sphere_geom_id_ = other.sphere_geom_id_;
  }
  return *this;
}

SurfaceHit EmbreeScene::DecodeHit(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, unsigned geom_id,
                                  unsigned prim_id, float bary_u, float bary_v, const float* ng, float t,
                                  bool with_uv) const {
  SurfaceHit hit;
  if (geom_id == sphere_geom_id_) {
    const Sphere& s = scene_->spheres[prim_id];
    const Eigen::Vector3d c = s.center.cast<double>();
    const double r = s.radius;
    // |o + t d - c|^2 = r^2 with |d| = 1: t = -b -+ sqrt(b^2 - q), b = d.(o - c).
    // Take the root nearest Embree's float t (entering or, from inside, leaving).
    const Eigen::Vector3d oc = origin - c;
    const double b = dir.dot(oc);
    const double q = oc.squaredNorm() - r * r;
    const double disc = b * b - q;
    double td = t;
    if (disc >= 0.0) {
      const double sq = std::sqrt(disc);
      const double t0 = -b - sq, t1 = -b + sq;
      td = std::abs(t0 - t) <= std::abs(t1 - t) ? t0 : t1;
    }
    hit.distance_m = td;
    hit.point_in_world = origin + td * dir;
    const Eigen::Vector3d outward = (hit.point_in_world - c) / r;
    Eigen::Vector3d n = outward;
    if (n.dot(dir) > 0.0) n = -n;
    hit.normal_in_world = n.normalized().cast<float>();
    hit.material = s.material;
    hit.object_id = s.object_id;
    if (with_uv) {
      // In float: the textures need ~1e-4 m, and the double atan2 / asin were
      // a third of the cost of a camera's sphere hit (~15% of a city frame's
      // pixels are on spheres).
      const Eigen::Vector3f e = outward.cast<float>();
      const float rf = s.radius;
      hit.uv = Eigen::Vector2f(rf * std::atan2(e.y(), e.x()), rf * std::asin(std::clamp(e.z(), -1.0f, 1.0f)));
    }
  } else {
    const Mesh& mesh = scene_->meshes[geom_id];
    const Eigen::Vector3i& tri = mesh.triangles[prim_id];
    // Re-intersect the triangle's plane in double: Embree's float t carries
    // the float rounding of the origin (large world coordinates); this does not.
    const Eigen::Vector3d v0 = mesh.vertices[tri[0]].cast<double>();
    const Eigen::Vector3d nd = (mesh.vertices[tri[1]].cast<double>() - v0).cross(mesh.vertices[tri[2]].cast<double>() - v0);
    const double den = nd.dot(dir);
    double td = t;
    if (std::abs(den) > 1e-12 * nd.norm()) {
      const double tp = nd.dot(v0 - origin) / den;
      if (std::abs(tp - t) <= 1e-3 * (1.0 + t)) td = tp;  // guard against a degenerate sliver
    }
    hit.distance_m = td;
    hit.point_in_world = origin + td * dir;
    const double len = nd.norm();
    Eigen::Vector3f n = len > 0.0 ? Eigen::Vector3f((nd / len).cast<float>())
                                  : Eigen::Vector3f(ng[0], ng[1], ng[2]).normalized();
    if (!n.allFinite()) n = -dir.cast<float>();
    if (n.cast<double>().dot(dir) > 0.0) n = -n;
    hit.normal_in_world = n;
    hit.material = mesh.material;
    hit.object_id = mesh.object_id;
    if (with_uv) {
      if (!mesh.uvs.empty()) {
        hit.uv = (1.0f - bary_u - bary_v) * mesh.uvs[tri[0]] + bary_u * mesh.uvs[tri[1]] + bary_v * mesh.uvs[tri[2]];
      } else {
        hit.uv = DominantPlaneUv(hit.point_in_world, n);
      }
    }
  }
  hit.cos_incidence = std::clamp(static_cast<float>(-hit.normal_in_world.cast<double>().dot(dir)), 0.0f, 1.0f);
  return hit;
}

std::optional<SurfaceHit> EmbreeScene::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                                 double t_near, double t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(origin.x());
  rh.ray.org_y = static_cast<float>(origin.y());
  rh.ray.org_z = static_cast<float>(origin.z());
  rh.ray.tnear = static_cast<float>(t_near);
  rh.ray.dir_x = static_cast<float>(dir.x());
  rh.ray.dir_y = static_cast<float>(dir.y());
  rh.ray.dir_z = static_cast<float>(dir.z());
  rh.ray.time = 0.0f;
  rh.ray.tfar = static_cast<float>(t_far);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.Ng_x = rh.hit.Ng_y = rh.hit.Ng_z = 0.0f;
  rh.hit.u = rh.hit.v = 0.0f;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  for (int l = 0; l < RTC_MAX_INSTANCE_LEVEL_COUNT; ++l) rh.hit.instID[l] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rtc_scene_, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  const float ng[3] = {rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z};
  return DecodeHit(origin, dir, rh.hit.geomID, rh.hit.primID, rh.hit.u, rh.hit.v, ng, rh.ray.tfar, true);
}

bool EmbreeScene::Occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_near,
                           double t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  ray.org_x = static_cast<float>(origin.x());
  ray.org_y = static_cast<float>(origin.y());
  ray.org_z = static_cast<float>(origin.z());
  ray.tnear = static_cast<float>(t_near);
  ray.dir_x = static_cast<float>(dir.x());
  ray.dir_y = static_cast<float>(dir.y());
  ray.dir_z = static_cast<float>(dir.z());
  ray.time = 0.0f;
  ray.tfar = static_cast<float>(t_far);
  ray.mask = 0xFFFFFFFFu;
  ray.id = 0;
  ray.flags = 0;
  rtcOccluded1(rtc_scene_, &context, &ray);
  // Embree sets tfar to -inf for an occluded ray.
  return ray.tfar < 0.0f;
}

long RayPackets::NumRays() const {
  long n = 0;
  for (int v : valid) n += v != 0;
  return n;
}

void RayPackets::Push(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction, float t_far) {
  if (next_lane >= kLanes) {
    // A fresh packet of inactive lanes: unit direction +z, empty interval.
    data.resize(data.size() + kFloatsPerPacket, 0.0f);
    valid.resize(valid.size() + kLanes, 0);
    float* p = data.data() + data.size() - kFloatsPerPacket;
    for (int i = 0; i < kLanes; ++i) p[5 * kLanes + i] = 1.0f;
    next_lane = 0;
  }
  float* p = data.data() + data.size() - kFloatsPerPacket;
  const float v[7] = {origin.x(), origin.y(), origin.z(), direction.x(), direction.y(), direction.z(), t_far};
  for (int k = 0; k < 7; ++k) p[k * kLanes + next_lane] = v[k];
  valid[valid.size() - kLanes + next_lane] = -1;
  ++next_lane;
}

long EmbreeScene::IntersectOnly(const RayPackets& packets) const {
  RTCScene rtc = rtc_scene_;
  return tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, packets.NumPackets(), 64), 0L,
      [&](const tbb::blocked_range<size_t>& range, long hits) {
        RTCIntersectContext context = internal::CoherentContext();
        alignas(64) RTCRayHit16 rh;
        alignas(64) int valid[internal::kPacketSize];
        for (size_t p = range.begin(); p != range.end(); ++p) {
          const float* d = packets.data.data() + p * RayPackets::kFloatsPerPacket;
          for (int i = 0; i < internal::kPacketSize; ++i) {
            const int k = internal::kPacketSize;
            const bool on = packets.valid[p * k + i] != 0;
            internal::SetRay16(rh.ray, i, d[i], d[k + i], d[2 * k + i], d[3 * k + i], d[4 * k + i], d[5 * k + i],
                               0.0f, on ? d[6 * k + i] : 0.0f);
            valid[i] = on ? -1 : 0;
          }
          internal::ClearHit16(rh.hit);
          rtcIntersect16(valid, rtc, &context, &rh);
          for (int i = 0; i < internal::kPacketSize; ++i) hits += valid[i] && rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
        }
        return hits;
      },
      [](long a, long b) { return a + b; });
}

}  // namespace calica
