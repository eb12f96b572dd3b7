#pragma once
// A renderable scene: triangle meshes with materials, built in code (the helpers below) or loaded
// from glTF (gltf_scene.h), intersected through an Embree 3 BVH. The emissive triangles form the
// scene's own light list, sampled by power for next-event estimation.
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include "core/sampling.h"
#include "core/vec.h"
#include "render/material.h"

namespace pf::render {

struct Mesh {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;  // per vertex (smooth shading) or empty (flat)
  std::vector<Vec2> uvs;      // per vertex texture coordinates or empty
  std::vector<std::array<int, 3>> triangles;
  int material = 0;
};

// [x, y, z] as a JSON array (truth.json, the relight layout, simulate's files).
nlohmann::json vec_json(const Vec3& v);

// What truth.json says about an object the builder added.
struct ObjectInfo {
  std::string name;
  std::string type;  // rect | sphere | box | mesh | room
  Vec3 center;
  Vec3 size;         // rect: (extent u, extent v, 0); box: extents; mesh: bounding box
  Vec3 normal;       // rect only
  double radius = 0; // sphere only
  bool emissive = false, one_sided = false, occluder = false;
  Rgb radiance;
  Vec3 u_axis;       // rect only: unit direction of size.x (written when the rect is not square)
  nlohmann::json to_json() const;
  // A "mesh" entry: its bounding box and what its material emits (built-in and glTF scenes alike).
  static ObjectInfo of_mesh(const std::string& name, const Mesh& mesh, const Material& mat);
};

struct Ray {
  Vec3 o, d;
  double tmax = 1e30;
};

struct Hit {
  double t = 0;
  Vec3 p;
  Vec3 ng;       // geometric normal (unit, from the triangle's winding)
  Vec3 ns;       // shading normal, on the same side as ng
  Vec2 uv;       // texture coordinates (zero when the mesh has none)
  int mesh = -1, tri = -1;
  const Material* material = nullptr;
};

// One emissive triangle of the light list.
struct Emitter {
  Vec3 p0, e1, e2;  // p0 + b1 e1 + b2 e2
  Vec3 n;           // unit geometric normal
  double area = 0;
  Rgb L;
  bool two_sided = false;
};

struct EmitterSample {
  Vec3 p, n;
  Rgb L;        // radiance leaving p towards the shading point (0 from the back of one-sided)
  double pdf;   // solid-angle density at the shading point
};

class Scene {
 public:
  Scene();
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;

  int add_material(const Material& m);
  int add_mesh(Mesh mesh);
  // Builder helpers; each returns the mesh index and records an ObjectInfo.
  int add_sphere(const Vec3& center, double radius, const Material& m, const std::string& name = "",
                 int segments = 48);
  // A rectangle centre +- u/2 +- v/2 (u, v are full edge vectors); normal = u x v (the emitting side).
  int add_rect(const Vec3& center, const Vec3& u, const Vec3& v, const Material& m,
               const std::string& name = "");
  int add_box(const Vec3& lo, const Vec3& hi, const Material& m, const std::string& name = "");
  // A closed room [x0,x1]x[y0,y1]x[z0,z1] with inward-facing walls: floor, ceiling, four walls.
  void add_room(const Vec3& lo, const Vec3& hi, const Material& floor, const Material& ceiling,
                const Material& walls);
  // The same with one material per wall, in the order -X, +X, -Y, +Y.
  void add_room(const Vec3& lo, const Vec3& hi, const Material& floor, const Material& ceiling,
                const std::array<Material, 4>& walls);
  // Marks the object added last as an occluder (listed in truth.json).
  void mark_occluder();
  void add_object_info(ObjectInfo info) { objects_.push_back(std::move(info)); }

  // Builds the BVH and the light list; call after the last add and before any query.
  void commit();
  bool committed() const { return committed_; }

  std::optional<Hit> intersect(const Ray& ray) const;
  bool occluded(const Vec3& a, const Vec3& b) const;  // segment a-b blocked (endpoints excluded)

  // Light list (emissive triangles) sampled by power.
  bool has_emitters() const { return !emitters_.empty(); }
  std::optional<EmitterSample> sample_emitter(const Vec3& x, double u_select, Vec2 u) const;
  // Solid-angle density of sample_emitter choosing the hit emissive point (mesh, tri) seen from x.
  double emitter_pdf(const Vec3& x, const Hit& hit) const;
  // Radiance a hit emissive surface sends along -d.
  static Rgb emitted(const Hit& hit, const Vec3& d);

  const std::vector<Mesh>& meshes() const { return meshes_; }
  const std::vector<Material>& materials() const { return materials_; }
  const std::vector<ObjectInfo>& objects() const { return objects_; }
  // Bounding box of every vertex.
  void bounds(Vec3* lo, Vec3* hi) const;
  // A scale for ray offsets (relative to the scene's extent).
  double epsilon() const { return eps_; }

 private:
  std::vector<Material> materials_;
  std::vector<Mesh> meshes_;
  std::vector<ObjectInfo> objects_;
  std::vector<Emitter> emitters_;
  std::vector<int> emitter_offset_;  // per mesh: index of its first triangle in emitters_, or -1
  Distribution1D emitter_power_;
  struct Embree;
  std::unique_ptr<Embree> rtc_;
  bool committed_ = false;
  double eps_ = 1e-4;
};

}  // namespace pf::render
