#include "render/scene.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>

#include "core/embree_float.h"
#include "core/error.h"

namespace pf::render {

nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }

namespace {
nlohmann::json rgb_json(const Rgb& c) { return nlohmann::json::array({c.r, c.g, c.b}); }
}  // namespace

ObjectInfo ObjectInfo::of_mesh(const std::string& name, const Mesh& mesh, const Material& mat) {
  ObjectInfo info;
  info.name = name;
  info.type = "mesh";
  Vec3 lo = mesh.positions.at(0), hi = lo;
  for (const auto& p : mesh.positions) lo = min(lo, p), hi = max(hi, p);
  info.center = (lo + hi) * 0.5;
  info.size = hi - lo;
  info.emissive = mat.emissive();
  info.one_sided = !mat.two_sided_emission;
  info.radiance = mat.emission;
  return info;
}

nlohmann::json ObjectInfo::to_json() const {
  nlohmann::json j;
  j["name"] = name;
  j["type"] = type;
  j["center"] = vec_json(center);
  if (type == "sphere") {
    j["radius"] = radius;
  } else if (type == "rect") {
    j["size"] = nlohmann::json::array({size.x, size.y});
    j["normal"] = vec_json(normal);
    if (size.x != size.y) j["u_axis"] = vec_json(u_axis);
  } else {
    j["size"] = vec_json(size);
  }
  if (emissive) {
    j["radiance"] = rgb_json(radiance);
    j["one_sided"] = one_sided;
  }
  return j;
}

struct Scene::Embree {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Embree() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

Scene::Scene() = default;
Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

int Scene::add_material(const Material& m) {
  materials_.push_back(m);
  return static_cast<int>(materials_.size()) - 1;
}

int Scene::add_mesh(Mesh mesh) {
  if (committed_) throw Error("render: scene changed after commit()");
  if (mesh.material < 0 || mesh.material >= static_cast<int>(materials_.size()))
    throw Error("render: mesh refers to a missing material");
  if (!mesh.normals.empty() && mesh.normals.size() != mesh.positions.size())
    throw Error("render: mesh normals and positions differ in count");
  if (!mesh.uvs.empty() && mesh.uvs.size() != mesh.positions.size())
    throw Error("render: mesh texture coordinates and positions differ in count");
  for (const auto& t : mesh.triangles)
    for (int i : t)
      if (i < 0 || i >= static_cast<int>(mesh.positions.size()))
        throw Error("render: mesh triangle index out of range");
  meshes_.push_back(std::move(mesh));
  return static_cast<int>(meshes_.size()) - 1;
}

int Scene::add_sphere(const Vec3& c, double radius, const Material& m, const std::string& name,
                      int segments) {
  Mesh mesh;
  mesh.material = add_material(m);
  const int rings = std::max(4, segments / 2), segs = std::max(8, segments);
  for (int i = 0; i <= rings; ++i) {
    double theta = kPi * i / rings;
    for (int j = 0; j < segs; ++j) {
      double phi = 2 * kPi * j / segs;
      Vec3 n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      mesh.positions.push_back(c + n * radius);
      mesh.normals.push_back(n);
      if (i == 0 || i == rings) break;  // one vertex at each pole
    }
  }
  auto vid = [&](int i, int j) {
    if (i == 0) return 0;
    if (i == rings) return 1 + (rings - 1) * segs;
    return 1 + (i - 1) * segs + (j % segs);
  };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segs; ++j) {
      int a = vid(i, j), b = vid(i + 1, j), cc = vid(i + 1, j + 1), d = vid(i, j + 1);
      // Counter-clockwise seen from outside: outward geometric normals.
      if (i != 0) mesh.triangles.push_back({a, b, d});
      if (i != rings - 1) mesh.triangles.push_back({d, b, cc});
    }
  int id = add_mesh(std::move(mesh));
  ObjectInfo info{name.empty() ? "sphere" + std::to_string(id) : name, "sphere", c, Vec3(), Vec3(),
                  radius, m.emissive(), !m.two_sided_emission, false, m.emission, Vec3()};
  objects_.push_back(info);
  return id;
}

int Scene::add_rect(const Vec3& c, const Vec3& u, const Vec3& v, const Material& m,
                    const std::string& name) {
  Mesh mesh;
  mesh.material = add_material(m);
  Vec3 hu = u * 0.5, hv = v * 0.5;
  mesh.positions = {c - hu - hv, c + hu - hv, c + hu + hv, c - hu + hv};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  int id = add_mesh(std::move(mesh));
  ObjectInfo info{name.empty() ? "rect" + std::to_string(id) : name, "rect", c,
                  Vec3(length(u), length(v), 0), normalize(cross(u, v)), 0, m.emissive(),
                  !m.two_sided_emission, false, m.emission, normalize(u)};
  objects_.push_back(info);
  return id;
}

namespace {
// Six faces of an axis-aligned box as quads; outward when inward == false.
void box_faces(Mesh* mesh, const Vec3& lo, const Vec3& hi, bool inward) {
  Vec3 p[8];
  for (int i = 0; i < 8; ++i)
    p[i] = Vec3((i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z);
  // Each quad listed counter-clockwise seen from outside.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    int base = static_cast<int>(mesh->positions.size());
    for (int k = 0; k < 4; ++k) mesh->positions.push_back(p[q[k]]);
    if (inward) {
      mesh->triangles.push_back({base, base + 2, base + 1});
      mesh->triangles.push_back({base, base + 3, base + 2});
    } else {
      mesh->triangles.push_back({base, base + 1, base + 2});
      mesh->triangles.push_back({base, base + 2, base + 3});
    }
  }
}
}  // namespace

int Scene::add_box(const Vec3& lo, const Vec3& hi, const Material& m, const std::string& name) {
  Mesh mesh;
  mesh.material = add_material(m);
  box_faces(&mesh, lo, hi, false);
  int id = add_mesh(std::move(mesh));
  ObjectInfo info{name.empty() ? "box" + std::to_string(id) : name, "box", (lo + hi) * 0.5, hi - lo,
                  Vec3(), 0, m.emissive(), !m.two_sided_emission, false, m.emission, Vec3()};
  objects_.push_back(info);
  return id;
}

void Scene::add_room(const Vec3& lo, const Vec3& hi, const Material& floor, const Material& ceiling,
                     const Material& walls) {
  add_room(lo, hi, floor, ceiling, std::array<Material, 4>{walls, walls, walls, walls});
}

void Scene::add_room(const Vec3& lo, const Vec3& hi, const Material& floor, const Material& ceiling,
                     const std::array<Material, 4>& walls) {
  Vec3 c = (lo + hi) * 0.5, e = hi - lo;
  // Inward normals: floor faces +Z, ceiling -Z, walls towards the centre.
  add_rect(Vec3(c.x, c.y, lo.z), Vec3(e.x, 0, 0), Vec3(0, e.y, 0), floor, "floor");
  add_rect(Vec3(c.x, c.y, hi.z), Vec3(0, e.y, 0), Vec3(e.x, 0, 0), ceiling, "ceiling");
  add_rect(Vec3(lo.x, c.y, c.z), Vec3(0, e.y, 0), Vec3(0, 0, e.z), walls[0], "wall_-x");
  add_rect(Vec3(hi.x, c.y, c.z), Vec3(0, 0, e.z), Vec3(0, e.y, 0), walls[1], "wall_+x");
  add_rect(Vec3(c.x, lo.y, c.z), Vec3(0, 0, e.z), Vec3(e.x, 0, 0), walls[2], "wall_-y");
  add_rect(Vec3(c.x, hi.y, c.z), Vec3(e.x, 0, 0), Vec3(0, 0, e.z), walls[3], "wall_+y");
  // The room is context, not an object of truth.json.
  objects_.resize(objects_.size() - 6);
}

void Scene::mark_occluder() {
  if (!objects_.empty()) objects_.back().occluder = true;
}

void Scene::bounds(Vec3* lo, Vec3* hi) const {
  const double inf = std::numeric_limits<double>::infinity();
  *lo = Vec3(inf, inf, inf);
  *hi = Vec3(-inf, -inf, -inf);
  for (const auto& m : meshes_)
    for (const auto& p : m.positions) *lo = min(*lo, p), *hi = max(*hi, p);
}

void Scene::commit() {
  if (committed_) return;
  rtc_ = std::make_unique<Embree>();
  rtc_->device = rtcNewDevice(nullptr);
  if (!rtc_->device) throw Error("render: could not create the Embree device");
  rtc_->scene = rtcNewScene(rtc_->device);
  rtcSetSceneBuildQuality(rtc_->scene, RTC_BUILD_QUALITY_HIGH);
  for (size_t i = 0; i < meshes_.size(); ++i) {
    const Mesh& m = meshes_[i];
    RTCGeometry g = rtcNewGeometry(rtc_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                           3 * sizeof(float), m.positions.size()));
    for (size_t k = 0; k < m.positions.size(); ++k) {
      vb[3 * k] = embree_float(m.positions[k].x);
      vb[3 * k + 1] = embree_float(m.positions[k].y);
      vb[3 * k + 2] = embree_float(m.positions[k].z);
    }
    auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                              3 * sizeof(unsigned), m.triangles.size()));
    for (size_t k = 0; k < m.triangles.size(); ++k)
      for (int j = 0; j < 3; ++j) ib[3 * k + j] = static_cast<unsigned>(m.triangles[k][j]);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(rtc_->scene, g, static_cast<unsigned>(i));
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(rtc_->scene);

  // Light list: every triangle of an emissive material, weighted by its emitted power.
  emitters_.clear();
  emitter_offset_.assign(meshes_.size(), -1);
  std::vector<double> power;
  for (size_t i = 0; i < meshes_.size(); ++i) {
    const Mesh& m = meshes_[i];
    const Material& mat = materials_[m.material];
    if (!mat.emissive()) continue;
    emitter_offset_[i] = static_cast<int>(emitters_.size());
    for (const auto& t : m.triangles) {
      Emitter e;
      e.p0 = m.positions[t[0]];
      e.e1 = m.positions[t[1]] - e.p0;
      e.e2 = m.positions[t[2]] - e.p0;
      Vec3 c = cross(e.e1, e.e2);
      e.area = 0.5 * length(c);
      e.n = normalize(c);
      e.L = mat.emission;
      e.two_sided = mat.two_sided_emission;
      emitters_.push_back(e);
      double mean = (e.L.r + e.L.g + e.L.b) / 3.0;
      power.push_back(e.area * mean * (e.two_sided ? 2.0 : 1.0));
    }
  }
  emitter_power_ = Distribution1D(power);
  Vec3 lo, hi;
  bounds(&lo, &hi);
  double extent = meshes_.empty() ? 1.0 : std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-9});
  double mag = meshes_.empty() ? 1.0 : std::max({std::abs(lo.x), std::abs(lo.y), std::abs(lo.z),
                                                 std::abs(hi.x), std::abs(hi.y), std::abs(hi.z)});
  // Offsets must beat float vertex precision (Embree stores float) at the scene's magnitude.
  eps_ = std::max(extent * 1e-6, mag * 4e-6);
  committed_ = true;
}

std::optional<Hit> Scene::intersect(const Ray& ray) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = float(ray.o.x);
  rh.ray.org_y = float(ray.o.y);
  rh.ray.org_z = float(ray.o.z);
  rh.ray.dir_x = float(ray.d.x);
  rh.ray.dir_y = float(ray.d.y);
  rh.ray.dir_z = float(ray.d.z);
  rh.ray.tnear = 0.f;
  rh.ray.tfar = ray.tmax > 3e38 ? std::numeric_limits<float>::infinity() : float(ray.tmax);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.flags = 0;
  rh.ray.time = 0;
  rh.ray.id = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rtc_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  Hit h;
  h.mesh = static_cast<int>(rh.hit.geomID);
  h.tri = static_cast<int>(rh.hit.primID);
  const Mesh& m = meshes_[h.mesh];
  const auto& t = m.triangles[h.tri];
  const double u = rh.hit.u, v = rh.hit.v, w = 1 - u - v;
  const Vec3 &p0 = m.positions[t[0]], &p1 = m.positions[t[1]], &p2 = m.positions[t[2]];
  // The point from barycentrics (double) is more precise than o + t d at large distances.
  h.p = p0 * w + p1 * u + p2 * v;
  h.t = length(h.p - ray.o);
  h.ng = normalize(cross(p1 - p0, p2 - p0));
  if (!m.normals.empty()) {
    Vec3 ns = normalize(m.normals[t[0]] * w + m.normals[t[1]] * u + m.normals[t[2]] * v);
    h.ns = dot(ns, h.ng) < 0 ? -ns : ns;
  } else {
    h.ns = h.ng;
  }
  if (!m.uvs.empty()) h.uv = m.uvs[t[0]] * w + m.uvs[t[1]] * u + m.uvs[t[2]] * v;
  h.material = &materials_[m.material];
  return h;
}

bool Scene::occluded(const Vec3& a, const Vec3& b) const {
  Vec3 d = b - a;
  double dist = length(d);
  if (dist <= 0) return false;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  r.org_x = float(a.x);
  r.org_y = float(a.y);
  r.org_z = float(a.z);
  r.dir_x = float(d.x / dist);
  r.dir_y = float(d.y / dist);
  r.dir_z = float(d.z / dist);
  r.tnear = 0.f;
  r.tfar = float(dist - 2 * eps_);
  r.mask = 0xFFFFFFFFu;
  r.flags = 0;
  r.time = 0;
  r.id = 0;
  if (!(r.tfar > 0)) return false;
  rtcOccluded1(rtc_->scene, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar = -inf on a hit
}

std::optional<EmitterSample> Scene::sample_emitter(const Vec3& x, double u_select, Vec2 u) const {
  if (emitters_.empty()) return std::nullopt;
  double pmf;
  size_t i = emitter_power_.sample_discrete(u_select, &pmf);
  if (pmf <= 0) return std::nullopt;
  const Emitter& e = emitters_[i];
  Vec2 b = sample_uniform_triangle(u);
  // sample_uniform_triangle returns weights of the three vertices (b0, b1, 1 - b0 - b1).
  Vec3 p = e.p0 + e.e1 * b.y + e.e2 * (1 - b.x - b.y);
  Vec3 d = p - x;
  double d2 = length_squared(d);
  if (d2 <= 0) return std::nullopt;
  Vec3 wi = d / std::sqrt(d2);
  double cosl = dot(e.n, -wi);
  if (std::abs(cosl) < 1e-12) return std::nullopt;
  EmitterSample s;
  s.p = p;
  s.n = e.n;
  s.L = (cosl > 0 || e.two_sided) ? e.L : Rgb(0.f);
  s.pdf = pmf / e.area * d2 / std::abs(cosl);
  return s;
}

double Scene::emitter_pdf(const Vec3& x, const Hit& hit) const {
  if (hit.mesh < 0 || emitter_offset_[hit.mesh] < 0) return 0;
  size_t i = static_cast<size_t>(emitter_offset_[hit.mesh] + hit.tri);
  const Emitter& e = emitters_[i];
  Vec3 d = hit.p - x;
  double d2 = length_squared(d);
  double cosl = std::abs(dot(e.n, d)) / std::sqrt(d2);
  if (cosl < 1e-12) return 0;
  return emitter_power_.pmf(i) / e.area * d2 / cosl;
}

Rgb Scene::emitted(const Hit& hit, const Vec3& d) {
  const Material& m = *hit.material;
  if (!m.emissive()) return Rgb(0.f);
  if (m.two_sided_emission || dot(hit.ng, d) < 0) return m.emission;
  return Rgb(0.f);
}

}  // namespace pf::render
