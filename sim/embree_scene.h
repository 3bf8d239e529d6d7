// A move-only RAII wrapper over an Embree device and a committed Embree scene
// built from a calica::Scene (scenes/scene.h), in the manner of Embree's
// tutorials/minimal. Build it once per scene and reuse it for every frame and
// sensor: traversal is const and thread-safe.
//
// Geometry mapping (what DecodeHit relies on):
//   - Scene::meshes[i]  -> triangle geometry with geomID i (empty meshes skipped);
//   - Scene::spheres    -> one sphere-point geometry, geomID = meshes.size(),
//                          primID = sphere index. Embree finds the sphere, the
//                          hit distance and normal are then recomputed in double
//                          from the analytic ray-sphere equation ("exact").
//
// Units and frames: world frame of the scene, metres. Ray directions passed in
// are unit vectors, so hit distances are metres along the ray.
//
// Embree is a PRIVATE dependency of calica_sim: this header only forward
// declares Embree's opaque handle types.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "scenes/scene.h"

struct RTCDeviceTy;
struct RTCSceneTy;

namespace calica {

// What a ray hit, in the world frame.
struct SurfaceHit {
  double distance_m = 0.0;                                   // along the unit ray direction
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();  // origin + distance * direction
  // Unit geometric normal, flipped to face the ray origin (surfaces are
  // two-sided); cos_incidence = dot(normal, -direction) in [0, 1].
  Eigen::Vector3f normal_in_world = Eigen::Vector3f::UnitZ();
  float cos_incidence = 1.0f;
  int material = 0;   // index into Scene::materials
  int object_id = 0;  // Mesh::object_id or Sphere::object_id
  // Surface coordinates for Material::Albedo: interpolated Mesh::uvs when the
  // mesh has them, else the world position on the dominant plane of the
  // triangle (metres); spheres: (r * longitude, r * latitude) in metres.
  Eigen::Vector2f uv = Eigen::Vector2f::Zero();
};

// SurfaceHit::uv of a triangle without per-vertex uvs: the hit point on the
// dominant plane of its normal n (the axis of the largest |n| component
// dropped), metres, as the procedural textures expect.
inline Eigen::Vector2f DominantPlaneUv(const Eigen::Vector3d& p, const Eigen::Vector3f& n) {
  const Eigen::Vector3f a = n.cwiseAbs();
  if (a.z() >= a.x() && a.z() >= a.y()) return Eigen::Vector2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
  if (a.x() >= a.y()) return Eigen::Vector2f(static_cast<float>(p.y()), static_cast<float>(p.z()));
  return Eigen::Vector2f(static_cast<float>(p.x()), static_cast<float>(p.z()));
}

// Rays packed as Embree consumes them, 16 lanes per packet (structure of
// arrays), for throughput measurements (bench.h): per packet, 16 floats each
// of org_x, org_y, org_z, dir_x, dir_y, dir_z, t_far; `valid` -1 / 0 per lane.
struct RayPackets {
  static constexpr int kLanes = 16;
  static constexpr int kFloatsPerPacket = 7 * kLanes;
  std::vector<float> data;
  std::vector<int> valid;
  int next_lane = kLanes;  // lane the next Push() fills; kLanes: start a new packet

  size_t NumPackets() const { return valid.size() / kLanes; }
  long NumRays() const;  // active lanes
  // Appends one ray (unit direction) to the current packet, opening a new
  // packet when it is full or closed.
  void Push(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction, float t_far);
  // The next Push() starts a new packet (the rest of this one stays inactive).
  void ClosePacket() { next_lane = kLanes; }
};

class EmbreeScene {
 public:
  // Builds and commits the Embree scene. `scene` must outlive this object
  // (materials, uvs and object ids are read from it when decoding hits).
  // Throws std::runtime_error if Embree reports an error (the message of the
  // error callback is also printed to stderr), ConfigError for a mesh whose
  // triangle indexes a missing vertex or whose material does not exist.
  explicit EmbreeScene(const Scene& scene);
  ~EmbreeScene();
  EmbreeScene(EmbreeScene&& other) noexcept;
  EmbreeScene& operator=(EmbreeScene&& other) noexcept;
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  const Scene& scene() const { return *scene_; }

  // Single-ray queries (tests, a few rays; sensors use 16-wide packets).
  // `direction` must be unit length. Hits are accepted in [t_near, t_far].
  std::optional<SurfaceHit> Intersect(const Eigen::Vector3d& origin_in_world, const Eigen::Vector3d& direction,
                                      double t_near, double t_far) const;
  bool Occluded(const Eigen::Vector3d& origin_in_world, const Eigen::Vector3d& direction, double t_near,
                double t_far) const;

  // Turns Embree's raw hit record (geomID, primID, barycentric u/v, the
  // geometric normal Ng and the float distance t) into a SurfaceHit.
  // `with_uv = false` skips the surface coordinates (the Lidar needs none).
  SurfaceHit DecodeHit(const Eigen::Vector3d& origin_in_world, const Eigen::Vector3d& direction, unsigned geom_id,
                       unsigned prim_id, float bary_u, float bary_v, const float* ng, float t, bool with_uv) const;

  // The Embree reference ceiling: intersects every packet (16-wide, coherent
  // context, TBB over packets), no shading, no decoding. Returns the number of hits.
  long IntersectOnly(const RayPackets& packets) const;

  // The committed scene handle, for the packet loops inside sim/ (see
  // embree_packet.h). Never null on a live (not moved-from) object.
  RTCSceneTy* rtc_scene() const { return rtc_scene_; }
  // The Embree geometry ID of the spheres (~0u when the scene has none); the
  // Lidar decodes triangle hits itself and hands only sphere hits to DecodeHit.
  unsigned sphere_geom_id() const { return sphere_geom_id_; }

 private:
  void Release() noexcept;

  const Scene* scene_ = nullptr;
  RTCDeviceTy* device_ = nullptr;
  RTCSceneTy* rtc_scene_ = nullptr;
  unsigned sphere_geom_id_ = ~0u;
};

}  // namespace calica
