#include "export/gltf_preview.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "export/emitter_fit.h"
#include "io/atomic_file.h"
#include "io/gltf_write.h"
#include "io/image_bytes.h"

namespace pf {
namespace {

constexpr double kPi = 3.14159265358979323846;

// glTF is Y-up: glTF (x, y, z) = world (x, z, -y) x scale (a rotation: windings are kept).
std::vector<float> to_gltf(const Vec3& w, double s) {
  return {float(w.x * s), float(w.z * s), float(-w.y * s)};
}

int add_primitive_mesh(tinygltf::Model* m, const std::string& name, const std::vector<float>& pos,
                       const std::vector<float>& uv, int material) {
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.material = material;
  prim.attributes["POSITION"] = add_positions(m, pos);
  if (!uv.empty())
    prim.attributes["TEXCOORD_0"] =
        add_array(m, uv, 2, TINYGLTF_TYPE_VEC2, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TARGET_ARRAY_BUFFER);
  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(prim);
  m->meshes.push_back(mesh);
  tinygltf::Node node;
  node.name = name;
  node.mesh = static_cast<int>(m->meshes.size()) - 1;
  m->nodes.push_back(node);
  m->scenes[0].nodes.push_back(static_cast<int>(m->nodes.size()) - 1);
  return node.mesh;
}

void add_light(tinygltf::Model* m, const RigEmitter& e, const RigOptions& o) {
  const double gain = std::exp2(o.exposure_stops);
  const double peak = std::max({e.radiance.r, e.radiance.g, e.radiance.b}) * gain;
  if (!(peak > 0)) return;
  tinygltf::Material mat;
  mat.name = e.name;
  mat.pbrMetallicRoughness.baseColorFactor = {0, 0, 0, 1};
  mat.emissiveFactor = {e.radiance.r * gain / peak, e.radiance.g * gain / peak, e.radiance.b * gain / peak};
  mat.extensions["KHR_materials_emissive_strength"] =
      tinygltf::Value(tinygltf::Value::Object{{"emissiveStrength", tinygltf::Value(peak)}});
  m->materials.push_back(mat);
  std::vector<float> pos;
  for (size_t i = 1; i + 1 < e.polygon.size(); ++i)
    for (const Vec3& p : {e.polygon[0], e.polygon[i], e.polygon[i + 1]}) {
      auto g = to_gltf(p, o.scale);
      pos.insert(pos.end(), g.begin(), g.end());
    }
  add_primitive_mesh(m, e.name, pos, {}, static_cast<int>(m->materials.size()) - 1);
}

// Equirect texture coordinates of the direction from the centre (u = 0.5 looks along +X, as the
// probes); a triangle whose corners straddle the seam gets 1 added to its small u.
std::array<std::array<float, 2>, 3> corner_uvs(const IndirectLight& room, const std::array<Vec3, 3>& p) {
  std::array<std::array<float, 2>, 3> uv;
  for (int k = 0; k < 3; ++k) {
    Vec3 d = normalize(p[k] - room.centre());
    double theta = std::acos(std::clamp(d.z, -1.0, 1.0)), phi = std::atan2(d.y, d.x);
    uv[k] = {float(0.5 * (1 - phi / kPi)), float(theta / kPi)};
  }
  float lo = std::min({uv[0][0], uv[1][0], uv[2][0]}), hi = std::max({uv[0][0], uv[1][0], uv[2][0]});
  if (hi - lo > 0.5f)
    for (auto& c : uv)
      if (c[0] < 0.5f) c[0] += 1.0f;
  return uv;
}

int add_room_texture(tinygltf::Model* m, const IndirectLight& room, const RigOptions& o) {
  std::vector<float> lum;
  for (const Rgb& p : room.texture().pixels) lum.push_back(luminance(p));
  std::nth_element(lum.begin(), lum.begin() + lum.size() * 99 / 100, lum.end());
  const float white = std::max(lum[lum.size() * 99 / 100], 1e-6f);
  const double stops = o.exposure_stops - std::log2(white);
  std::vector<uint8_t> png = png_bytes(room.texture(), stops);
  tinygltf::Image img;
  img.name = "room_tonemapped";
  img.mimeType = "image/png";
  img.bufferView = add_buffer_view(m, png.data(), png.size(), 0);
  m->images.push_back(img);
  tinygltf::Sampler s;
  s.wrapS = TINYGLTF_TEXTURE_WRAP_REPEAT;
  s.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  m->samplers.push_back(s);
  tinygltf::Texture t;
  t.source = static_cast<int>(m->images.size()) - 1;
  t.sampler = static_cast<int>(m->samplers.size()) - 1;
  m->textures.push_back(t);
  return static_cast<int>(m->textures.size()) - 1;
}

void add_room(tinygltf::Model* m, const IndirectLight& room, const RigOptions& o) {
  tinygltf::Material mat;
  mat.name = "room";
  mat.pbrMetallicRoughness.baseColorTexture.index = add_room_texture(m, room, o);
  mat.extensions["KHR_materials_unlit"] = tinygltf::Value(tinygltf::Value::Object{});
  m->materials.push_back(mat);
  std::vector<float> pos, uv;
  const auto& v = room.mesh().vertices;
  for (const auto& t : room.mesh().triangles) {
    const std::array<Vec3, 3> p = {v[t[0]], v[t[2]], v[t[1]]};  // inward
    auto c = corner_uvs(room, p);
    for (int k = 0; k < 3; ++k) {
      auto g = to_gltf(p[k], o.scale);
      pos.insert(pos.end(), g.begin(), g.end());
      uv.insert(uv.end(), c[k].begin(), c[k].end());
    }
  }
  add_primitive_mesh(m, "room", pos, uv, static_cast<int>(m->materials.size()) - 1);
}

}  // namespace

void write_gltf_preview(const std::filesystem::path& path, const DirectLight& direct, const IndirectLight* indirect,
                        const RigOptions& o) {
  const std::string ext = path.extension().string();
  if (ext != ".gltf" && ext != ".glb") throw Error(path.string() + ": --gltf expects a .gltf or .glb file name");
  tinygltf::Model m = new_gltf_model("probefield export --gltf (preview: tone-mapped, not HDR)");
  m.extensionsUsed = {"KHR_materials_emissive_strength"};
  for (const RigEmitter& e : fit_emitters(direct)) add_light(&m, e, o);
  if (indirect && o.indirect) {
    add_room(&m, *indirect, o);
    m.extensionsUsed.push_back("KHR_materials_unlit");
  }
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToFile(&m, tmp.string(), true, true, true, ext == ".glb"))
      throw Error(path.string() + ": could not write the glTF file");
  });
}

}  // namespace pf
