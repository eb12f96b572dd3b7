#include "indirect/mesh_tracer.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>

#include "core/embree_float.h"
#include "core/error.h"

namespace pf {

struct MeshTracer::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

MeshTracer::MeshTracer(const TriMesh& mesh) {
  if (mesh.triangles.empty()) return;
  auto impl = std::make_shared<Impl>();
  impl->device = rtcNewDevice("verbose=0");
  if (!impl->device) throw Error("embree: cannot create a device");
  impl->scene = rtcNewScene(impl->device);
  // Embree's default (non-robust) traversal is watertight for the closed meshes built here up to
  // rays that graze a shared edge exactly; the callers treat a miss as distant light, so the fast
  // mode is used (RTC_SCENE_FLAG_ROBUST costs about a fifth of the query rate).
  rtcSetSceneBuildQuality(impl->scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geom = rtcNewGeometry(impl->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                        3 * sizeof(float), mesh.vertices.size()));
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    v[3 * i] = embree_float(mesh.vertices[i].x);
    v[3 * i + 1] = embree_float(mesh.vertices[i].y);
    v[3 * i + 2] = embree_float(mesh.vertices[i].z);
  }
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(unsigned), mesh.triangles.size()));
  for (size_t i = 0; i < mesh.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) idx[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl->scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(impl->scene);
  impl_ = std::move(impl);
}

namespace {
// Embree asserts (aborts the process) on a ray it calls invalid: an origin or direction that is not
// finite or beyond ~1.8e18 as a float. Such a ray (a query at a non-finite point) hits nothing here.
bool embree_accepts(const Vec3& o, const Vec3& d) {
  constexpr double kLarge = 1e18;
  return std::abs(o.x) < kLarge && std::abs(o.y) < kLarge && std::abs(o.z) < kLarge && std::abs(d.x) < kLarge &&
         std::abs(d.y) < kLarge && std::abs(d.z) < kLarge;
}
}  // namespace

bool MeshTracer::intersect(const Vec3& o, const Vec3& d, double tnear, double tfar, MeshHit* hit) const {
  if (!impl_ || !embree_accepts(o, d) || !(tnear >= 0)) return false;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(o.x), rh.ray.org_y = static_cast<float>(o.y), rh.ray.org_z = static_cast<float>(o.z);
  rh.ray.dir_x = static_cast<float>(d.x), rh.ray.dir_y = static_cast<float>(d.y), rh.ray.dir_z = static_cast<float>(d.z);
  rh.ray.tnear = static_cast<float>(tnear);
  rh.ray.tfar = tfar < std::numeric_limits<float>::max() ? static_cast<float>(tfar) : std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.time = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  hit->t = rh.ray.tfar;
  hit->triangle = static_cast<int>(rh.hit.primID);
  return true;
}

namespace {
// A packet of up to 16 rays over (0, tfar[i]) (tfar null: unbounded); lanes past n, and rays
// Embree would refuse, are left invalid.
void fill_packet(RTCRay16& r, int* valid, const Vec3* o, const Vec3* d, const double* tfar, int n) {
  for (int i = 0; i < 16; ++i) {
    const int k = i < n ? i : 0;
    valid[i] = i < n && embree_accepts(o[k], d[k]) ? -1 : 0;
    r.org_x[i] = static_cast<float>(o[k].x), r.org_y[i] = static_cast<float>(o[k].y);
    r.org_z[i] = static_cast<float>(o[k].z);
    r.dir_x[i] = static_cast<float>(d[k].x), r.dir_y[i] = static_cast<float>(d[k].y);
    r.dir_z[i] = static_cast<float>(d[k].z);
    r.tnear[i] = 0;
    r.tfar[i] = tfar ? static_cast<float>(tfar[k]) : std::numeric_limits<float>::infinity();
    r.mask[i] = 0xFFFFFFFFu;
    r.time[i] = 0;
    r.flags[i] = 0;
  }
}
}  // namespace

void MeshTracer::intersect16(const Vec3* o, const Vec3* d, int n, double* t, int* tri) const {
  if (!impl_) {
    for (int i = 0; i < n; ++i) t[i] = -1;
    return;
  }
  alignas(64) int valid[16];
  alignas(64) RTCRayHit16 rh;
  fill_packet(rh.ray, valid, o, d, nullptr, n);
  for (int i = 0; i < 16; ++i) rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID, rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcIntersect16(valid, impl_->scene, &ctx, &rh);
  for (int i = 0; i < n; ++i) {
    bool hit = rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
    t[i] = hit ? rh.ray.tfar[i] : -1.0;
    tri[i] = hit ? static_cast<int>(rh.hit.primID[i]) : -1;
  }
}

void MeshTracer::occluded16(const Vec3* o, const Vec3* d, const double* tfar, int n, bool* out) const {
  if (!impl_) {
    for (int i = 0; i < n; ++i) out[i] = false;
    return;
  }
  alignas(64) int valid[16];
  alignas(64) RTCRay16 r;
  fill_packet(r, valid, o, d, tfar, n);
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcOccluded16(valid, impl_->scene, &ctx, &r);
  for (int i = 0; i < n; ++i) out[i] = valid[i] != 0 && r.tfar[i] < 0;
}

bool MeshTracer::occluded(const Vec3& o, const Vec3& d, double tnear, double tfar) const {
  if (!impl_ || !embree_accepts(o, d) || !(tnear >= 0)) return false;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  r.org_x = static_cast<float>(o.x), r.org_y = static_cast<float>(o.y), r.org_z = static_cast<float>(o.z);
  r.dir_x = static_cast<float>(d.x), r.dir_y = static_cast<float>(d.y), r.dir_z = static_cast<float>(d.z);
  r.tnear = static_cast<float>(tnear);
  r.tfar = static_cast<float>(tfar);
  r.mask = 0xFFFFFFFFu;
  r.time = 0;
  r.flags = 0;
  rtcOccluded1(impl_->scene, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar to -inf on a hit
}

}  // namespace pf
