// Internal to sim/*.cc (includes Embree; never include it from a public
// header). Helpers for 16-wide coherent ray packets: every RTCRayHit16 /
// RTCRay16 field is initialised before rtcIntersect16 / rtcOccluded16, and
// inactive lanes are marked in the `valid` mask (-1 active, 0 inactive).
#pragma once

#include <embree3/rtcore.h>

#include <limits>

namespace calica::internal {

constexpr int kPacketSize = 16;

// A coherent intersect context: the rays of one packet share an origin (a
// Lidar column) or come from a 4x4 pixel block, so Embree's coherent
// (packet-traversal) mode applies.
inline RTCIntersectContext CoherentContext() {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  return context;
}

// Sets every field of lane i of a ray: origin, direction, [t_near, t_far],
// time 0, mask all, id = lane, flags 0.
inline void SetRay16(RTCRay16& ray, int i, float ox, float oy, float oz, float dx, float dy, float dz, float t_near,
                     float t_far) {
  ray.org_x[i] = ox;
  ray.org_y[i] = oy;
  ray.org_z[i] = oz;
  ray.tnear[i] = t_near;
  ray.dir_x[i] = dx;
  ray.dir_y[i] = dy;
  ray.dir_z[i] = dz;
  ray.time[i] = 0.0f;
  ray.tfar[i] = t_far;
  ray.mask[i] = 0xFFFFFFFFu;
  ray.id[i] = static_cast<unsigned>(i);
  ray.flags[i] = 0u;
}

// A harmless inactive lane (also fully initialised).
inline void SetInactive16(RTCRay16& ray, int i) { SetRay16(ray, i, 0, 0, 0, 0, 0, 1, 0, 0); }

// Resets the hit record of every lane to "no hit".
inline void ClearHit16(RTCHit16& hit) {
  for (int i = 0; i < kPacketSize; ++i) {
    hit.Ng_x[i] = hit.Ng_y[i] = hit.Ng_z[i] = 0.0f;
    hit.u[i] = hit.v[i] = 0.0f;
    hit.primID[i] = RTC_INVALID_GEOMETRY_ID;
    hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    for (int l = 0; l < RTC_MAX_INSTANCE_LEVEL_COUNT; ++l) hit.instID[l][i] = RTC_INVALID_GEOMETRY_ID;
  }
}

inline RTCScene ToRtc(RTCSceneTy* scene) { return scene; }

}  // namespace calica::internal
