#include "render/relight_layout.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cstring>

#include "core/error.h"
#include "core/progress.h"
#include "io/atomic_file.h"
#include "io/gltf_write.h"
#include "io/image_io.h"
#include "render/integrator.h"

namespace pf::render {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr int kSphereSegments = 64;

// glTF is metres and Y-up: glTF (x, y, z) = world (x, z, -y) / 1000 (the inverse of gltf_scene's map).
Vec3 to_gltf(const Vec3& w, double scale = 1e-3) { return Vec3(w.x, w.z, -w.y) * scale; }

// The sphere mesh add_sphere makes, centred at the origin (the glTF node carries the centre).
Mesh sphere_mesh(double radius) {
  Scene tmp;
  tmp.add_sphere(Vec3(0, 0, 0), radius, Material::lambertian(Rgb(1.f)), "", kSphereSegments);
  return tmp.meshes()[0];
}

// A mesh in glTF space (positions already converted), with its material; returns the mesh index.
int add_gltf_mesh(tinygltf::Model* m, const std::string& name, const std::vector<Vec3>& pos,
                  const std::vector<Vec3>& nrm, const std::vector<std::array<int, 3>>& tris, int material) {
  std::vector<float> P, N;
  std::vector<uint32_t> I;
  for (const auto& p : pos) P.insert(P.end(), {float(p.x), float(p.y), float(p.z)});
  for (const auto& n : nrm) N.insert(N.end(), {float(n.x), float(n.y), float(n.z)});
  for (const auto& t : tris) I.insert(I.end(), {uint32_t(t[0]), uint32_t(t[1]), uint32_t(t[2])});
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.material = material;
  prim.attributes["POSITION"] = add_positions(m, P);
  prim.attributes["NORMAL"] = add_array(m, N, 3, TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.indices = add_array(m, I, 1, TINYGLTF_TYPE_SCALAR, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                           TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(prim);
  m->meshes.push_back(mesh);
  return static_cast<int>(m->meshes.size()) - 1;
}

int add_material(tinygltf::Model* m, const std::string& name, double base, double metallic, double roughness) {
  tinygltf::Material mat;
  mat.name = name;
  mat.doubleSided = true;
  mat.pbrMetallicRoughness.baseColorFactor = {base, base, base, 1.0};
  mat.pbrMetallicRoughness.metallicFactor = metallic;
  mat.pbrMetallicRoughness.roughnessFactor = roughness;
  m->materials.push_back(mat);
  return static_cast<int>(m->materials.size()) - 1;
}

void add_node(tinygltf::Model* m, const std::string& name, int mesh, const Vec3& translation_gltf) {
  tinygltf::Node n;
  n.name = name;
  n.mesh = mesh;
  n.translation = {translation_gltf.x, translation_gltf.y, translation_gltf.z};
  m->nodes.push_back(n);
  m->scenes[0].nodes.push_back(static_cast<int>(m->nodes.size()) - 1);
}

// The camera node: glTF cameras look along local -Z with +Y up, so the node's rotation has columns
// (right, up, -forward) in glTF space.
void add_camera(tinygltf::Model* m, const RelightLayout& l, double aspect) {
  const Vec3 f = normalize(to_gltf(l.camera_target - l.camera_position, 1.0));
  const Vec3 r = normalize(cross(f, to_gltf(l.camera_up, 1.0)));
  const Vec3 u = cross(r, f);
  Eigen::Matrix3d R;
  R << r.x, u.x, -f.x, r.y, u.y, -f.y, r.z, u.z, -f.z;
  Eigen::Quaterniond q(R);
  q.normalize();
  tinygltf::Camera cam;
  cam.name = "RelightCam";
  cam.type = "perspective";
  cam.perspective.yfov = l.fov_y_deg * kPi / 180;
  cam.perspective.aspectRatio = aspect;
  cam.perspective.znear = 0.001;
  cam.perspective.zfar = 100;
  m->cameras.push_back(cam);
  tinygltf::Node n;
  n.name = "RelightCam";
  n.camera = 0;
  const Vec3 t = to_gltf(l.camera_position);
  n.translation = {t.x, t.y, t.z};
  n.rotation = {q.x(), q.y(), q.z(), q.w()};
  m->nodes.push_back(n);
  m->scenes[0].nodes.push_back(static_cast<int>(m->nodes.size()) - 1);
}

}  // namespace

RelightLayout RelightLayout::around(double cx, double cy, double z) {
  RelightLayout l;
  l.diffuse_centre = Vec3(cx - 80, cy, z - 60);
  l.mirror_centre = Vec3(cx + 80, cy, z - 60);
  l.ground_centre = Vec3(cx, cy, z - 100);
  l.camera_position = Vec3(cx, cy - 600, z + 150);
  l.camera_target = Vec3(cx, cy, z - 70);
  return l;
}

PerspectiveCamera RelightLayout::camera(int width, int height) const {
  return PerspectiveCamera::look_at(camera_position, camera_target, camera_up, fov_y_deg * kPi / 180, width, height);
}

void add_relight_objects(Scene* s, const RelightLayout& l, bool with_ground) {
  s->add_sphere(l.diffuse_centre, l.radius, Material::lambertian(Rgb(float(l.diffuse_albedo))), "virtual_diffuse_sphere",
                kSphereSegments);
  s->add_sphere(l.mirror_centre, l.radius, Material::mirror(), "virtual_mirror_sphere", kSphereSegments);
  if (with_ground)
    s->add_rect(l.ground_centre, Vec3(l.ground_size, 0, 0), Vec3(0, l.ground_size, 0),
                Material::lambertian(Rgb(float(l.ground_albedo))), "virtual_ground");
}

void write_relight_gltf(const fs::path& path, const RelightLayout& l, double aspect) {
  tinygltf::Model m = new_gltf_model("probefield simulate --relight");
  const int diffuse = add_material(&m, "diffuse_albedo08", l.diffuse_albedo, 0, 1);
  const int mirror = add_material(&m, "mirror", 1, 1, 0);
  const int ground = add_material(&m, "ground_diffuse05", l.ground_albedo, 0, 1);
  const Mesh sph = sphere_mesh(l.radius);
  std::vector<Vec3> pos, nrm;
  for (const auto& p : sph.positions) pos.push_back(to_gltf(p));
  for (const auto& n : sph.normals) nrm.push_back(to_gltf(n, 1.0));
  add_node(&m, "virtual_diffuse_sphere", add_gltf_mesh(&m, "virtual_diffuse_sphere", pos, nrm, sph.triangles, diffuse),
           to_gltf(l.diffuse_centre));
  add_node(&m, "virtual_mirror_sphere", add_gltf_mesh(&m, "virtual_mirror_sphere", pos, nrm, sph.triangles, mirror),
           to_gltf(l.mirror_centre));
  // The ground in place (no node transform), facing up: world +Z is glTF +Y.
  const double h = l.ground_size / 2;
  std::vector<Vec3> gp;
  for (const Vec3& d : {Vec3(-h, -h, 0), Vec3(h, -h, 0), Vec3(h, h, 0), Vec3(-h, h, 0)}) gp.push_back(to_gltf(l.ground_centre + d));
  const std::vector<Vec3> gn(4, Vec3(0, 1, 0));
  add_node(&m, "virtual_ground", add_gltf_mesh(&m, "virtual_ground", gp, gn, {{0, 1, 2}, {0, 2, 3}}, ground), Vec3());
  m.nodes.back().translation.clear();
  add_camera(&m, l, aspect);
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&m, path.string(), false, false, true, false))
    throw Error(path.string() + ": could not write the glTF file");
}

namespace {
json camera_json(const RelightLayout& l, int w, int h) {
  return {{"units", "mm"},
          {"projection", "perspective"},
          {"position", vec_json(l.camera_position)},
          {"look_at", vec_json(l.camera_target)},
          {"up", vec_json(l.camera_up)},
          {"fov_y_deg", l.fov_y_deg},
          {"width", w},
          {"height", h},
          {"image", "truth.exr"},
          {"notes", "pinhole camera, square pixels, image row 0 at the top"}};
}

json relight_truth(const RelightLayout& l, bool floor_plays_ground, const RelightFolderOptions& o) {
  return {{"image", "relight/truth.exr"},
          {"camera", "relight/camera.json"},
          {"gltf", "relight/scene.gltf"},
          {"gltf_units", "metres (glTF 2.0), Y-up: glTF (x,y,z) = world (x, z, -y) / 1000"},
          {"diffuse_sphere", {{"center", vec_json(l.diffuse_centre)}, {"radius", l.radius}, {"albedo", l.diffuse_albedo}}},
          {"mirror_sphere", {{"center", vec_json(l.mirror_centre)}, {"radius", l.radius}, {"reflectance", 1.0}, {"note", "perfect mirror"}}},
          {"ground",
           {{"center", vec_json(l.ground_centre)},
            {"size", json::array({l.ground_size, l.ground_size})},
            {"albedo", l.ground_albedo},
            {"note", floor_plays_ground ? "coincides with the real table (same Lambertian 0.5); in the truth render "
                                          "the table itself plays the ground"
                                        : "inserted into the real scene for the truth render"}}},
          {"caustics", "disabled in the truth render (paths diffuse->mirror->light are not traced)"},
          {"renderer", "probefield path tracer"},
          {"samples", o.spp},
          {"max_depth", o.max_depth},
          {"seed", o.seed},
          {"size", json::array({o.width, o.height})}};
}
}  // namespace

json write_relight_folder(const BuiltinScene& b, const RelightLayout& l, const RelightFolderOptions& o) {
  if (o.dir.empty()) throw Error("relight: no output folder");
  if (o.width < 1 || o.height < 1 || o.spp < 1) throw Error("relight: size and spp must be positive");
  const bool floor_plays_ground = std::abs(b.floor_z - l.ground_centre.z) < 1e-9 && b.floor_albedo == float(l.ground_albedo);
  Scene real;
  b.build(&real);
  add_relight_objects(&real, l, !floor_plays_ground);
  real.commit();
  RenderOptions ro;
  ro.spp = o.spp;
  ro.max_depth = o.max_depth;
  ro.no_caustics = true;
  ro.seed = o.seed;
  Image truth;
  {
    Progress progress("relight truth", static_cast<int64_t>(o.width) * o.height);
    truth = PathTracer(real, nullptr, ro).render(l.camera(o.width, o.height), 0, &progress);
    progress.done();
  }
  // Everything into a sibling folder first, renamed when complete: no half-written relight/.
  const fs::path tmp = o.dir.parent_path() / (o.dir.filename().string() + ".partial");
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  try {
    write_relight_gltf(tmp / "scene.gltf", l, double(o.width) / o.height);
    write_text_atomically(tmp / "camera.json", camera_json(l, o.width, o.height).dump(1) + "\n");
    write_exr(tmp / "truth.exr", truth,
              {{"probefield:spp", o.spp}, {"probefield:scene", "builtin:" + b.name}, {"probefield:no_caustics", 1}});
    fs::remove_all(o.dir);
    fs::rename(tmp, o.dir);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  spdlog::info("relight: {}x{} truth at {} spp -> {}", o.width, o.height, o.spp, o.dir.string());
  return relight_truth(l, floor_plays_ground, o);
}

}  // namespace pf::render
