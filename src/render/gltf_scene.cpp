#include "render/gltf_scene.h"

#include <spdlog/spdlog.h>
#include <tiny_gltf.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstring>
#include <functional>
#include <limits>

#include "core/error.h"
#include "io/image_io.h"

namespace pf::render {

namespace {
using Mat4 = Eigen::Matrix4d;

Mat4 node_local(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) {
    Mat4 m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = n.matrix[c * 4 + r];  // column-major
    return m;
  }
  Mat4 T = Mat4::Identity(), R = Mat4::Identity(), S = Mat4::Identity();
  if (n.translation.size() == 3) T.block<3, 1>(0, 3) = Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]);
  if (n.rotation.size() == 4) {
    Eigen::Quaterniond q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);  // (w, x, y, z)
    R.block<3, 3>(0, 0) = q.normalized().toRotationMatrix();
  }
  if (n.scale.size() == 3) S.diagonal() << n.scale[0], n.scale[1], n.scale[2], 1;
  return T * R * S;
}

// Reads an accessor as doubles, `comps` per element, honouring byteStride and normalisation-free
// float/integer component types.
std::vector<double> read_accessor(const tinygltf::Model& model, int index, int comps, const std::string& file) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size()))
    throw Error(file + ": accessor " + std::to_string(index) + " does not exist");
  const auto& acc = model.accessors[index];
  const std::string what = file + ": accessor " + std::to_string(index);
  if (acc.bufferView < 0 || acc.bufferView >= static_cast<int>(model.bufferViews.size()))
    throw Error(what + " has no buffer view");
  const auto& view = model.bufferViews[acc.bufferView];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()))
    throw Error(what + ": its buffer view refers to a missing buffer");
  const auto& buf = model.buffers[view.buffer];
  int csize = tinygltf::GetComponentSizeInBytes(acc.componentType);
  int ncomp = tinygltf::GetNumComponentsInType(acc.type);
  if (csize <= 0 || ncomp != comps) throw Error(what + " has an unexpected type");
  const size_t elem = static_cast<size_t>(csize) * ncomp, size = buf.data.size();
  const size_t stride = view.byteStride ? view.byteStride : elem;
  // Each term is checked against the buffer's size first, so the sum below cannot overflow.
  if (view.byteOffset > size || acc.byteOffset > size || acc.count > size / std::max<size_t>(stride, 1) + 1 ||
      (acc.count > 0 && view.byteOffset + acc.byteOffset + stride * (acc.count - 1) + elem > size))
    throw Error(what + " runs past its buffer");
  const size_t start = view.byteOffset + acc.byteOffset;
  std::vector<double> out(acc.count * comps);
  for (size_t i = 0; i < acc.count; ++i) {
    const unsigned char* p = buf.data.data() + start + i * stride;
    for (int c = 0; c < comps; ++c) {
      const unsigned char* q = p + c * csize;
      double v = 0;
      switch (acc.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, q, 4); v = f; break; }
        case TINYGLTF_COMPONENT_TYPE_DOUBLE: { std::memcpy(&v, q, 8); break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = *q; break;
        case TINYGLTF_COMPONENT_TYPE_BYTE: v = static_cast<int8_t>(*q); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t s; std::memcpy(&s, q, 2); v = s; break; }
        case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t s; std::memcpy(&s, q, 2); v = s; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t s; std::memcpy(&s, q, 4); v = s; break; }
        case TINYGLTF_COMPONENT_TYPE_INT: { int32_t s; std::memcpy(&s, q, 4); v = s; break; }
        default: throw Error(file + ": accessor " + std::to_string(index) + " has an unknown component type");
      }
      out[i * comps + c] = v;
    }
  }
  return out;
}

double ext_number(const tinygltf::ExtensionMap& ext, const char* name, const char* key, double fallback) {
  auto it = ext.find(name);
  if (it == ext.end() || !it->second.Has(key)) return fallback;
  const auto& v = it->second.Get(key);
  return v.IsNumber() ? v.GetNumberAsDouble() : fallback;
}

// sRGB transfer function to linear (glTF base-colour textures are sRGB-encoded).
float srgb_to_linear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

std::shared_ptr<const ImageTexture> base_colour_texture(const tinygltf::Model& model, int tex_index,
                                                        const std::string& file, const std::string& material) {
  if (tex_index < 0 || tex_index >= static_cast<int>(model.textures.size())) return nullptr;
  int src = model.textures[tex_index].source;
  if (src < 0 || src >= static_cast<int>(model.images.size())) return nullptr;
  const auto& im = model.images[src];
  if (im.width <= 0 || im.height <= 0 || im.image.empty() || im.component < 3 || im.bits != 8 ||
      im.image.size() < static_cast<size_t>(im.width) * im.height * im.component) {
    spdlog::warn("{}: material '{}': base-colour texture not decoded (8-bit RGB/RGBA only), using the factor",
                 file, material);
    return nullptr;
  }
  auto tex = std::make_shared<ImageTexture>();
  tex->width = im.width;
  tex->height = im.height;
  tex->texels.resize(static_cast<size_t>(im.width) * im.height);
  for (size_t i = 0; i < tex->texels.size(); ++i) {
    const unsigned char* px = im.image.data() + i * im.component;
    tex->texels[i] = Rgb(srgb_to_linear(px[0] / 255.f), srgb_to_linear(px[1] / 255.f), srgb_to_linear(px[2] / 255.f));
  }
  return tex;
}

Material convert_material(const tinygltf::Material& gm) {
  Material m;
  const auto& pbr = gm.pbrMetallicRoughness;
  if (pbr.baseColorFactor.size() >= 3)
    m.base_colour = Rgb(float(pbr.baseColorFactor[0]), float(pbr.baseColorFactor[1]), float(pbr.baseColorFactor[2]));
  m.metallic = pbr.metallicFactor;
  m.roughness = pbr.roughnessFactor;
  double strength = ext_number(gm.extensions, "KHR_materials_emissive_strength", "emissiveStrength", 1.0);
  if (gm.emissiveFactor.size() >= 3)
    m.emission = Rgb(float(gm.emissiveFactor[0] * strength), float(gm.emissiveFactor[1] * strength),
                     float(gm.emissiveFactor[2] * strength));
  m.two_sided_emission = gm.doubleSided;
  m.transmission = ext_number(gm.extensions, "KHR_materials_transmission", "transmissionFactor", 0.0);
  m.ior = ext_number(gm.extensions, "KHR_materials_ior", "ior", 1.5);
  if (pbr.metallicRoughnessTexture.index >= 0 || gm.emissiveTexture.index >= 0 || gm.normalTexture.index >= 0)
    spdlog::warn("glTF material '{}': only the base-colour texture is read; other textures use the factors", gm.name);
  return m;
}
}  // namespace

namespace {
// glTF images decoded by OpenImageIO (io/image_io) instead of tinygltf's stb_image, so that a small
// compressed texture cannot decode to gigabytes: the header is checked against --max-pixels first.
bool load_image_data(tinygltf::Image* image, const int index, std::string* err, std::string*, int, int,
                     const unsigned char* bytes, int size, void*) {
  try {
    Image8 img = decode_image_8bit(bytes, size > 0 ? static_cast<size_t>(size) : 0, "image " + std::to_string(index));
    // RGBA, as tinygltf's own loader gives: grey is replicated, a missing alpha is opaque.
    const size_t n = static_cast<size_t>(img.width) * img.height;
    const int c = img.channels;
    image->image.resize(n * 4);
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* p = &img.pixels[i * c];
      uint8_t* q = &image->image[i * 4];
      q[0] = p[0], q[1] = p[c >= 3 ? 1 : 0], q[2] = p[c >= 3 ? 2 : 0];
      q[3] = c == 4 ? p[3] : c == 2 ? p[1] : 255;
    }
    image->width = img.width;
    image->height = img.height;
    image->component = 4;
    image->bits = 8;
    image->pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
    return true;
  } catch (const Error& e) {
    if (err) *err += std::string(e.what()) + "\n";
    return false;
  }
}

void check_loaded(bool ok, const std::string& err, const std::string& warn, const std::string& file) {
  if (!warn.empty()) spdlog::warn("{}: {}", file, warn);
  if (!ok) {
    auto nl = err.find('\n');
    throw Error(file + ": not a readable glTF 2.0 file (" + (nl == std::string::npos ? err : err.substr(0, nl)) + ")");
  }
}

GltfScene convert_model(const tinygltf::Model& model, const std::string& file, Scene* scene, double mm_per_unit);
}  // namespace

GltfScene load_gltf(const std::filesystem::path& path, Scene* scene, double mm_per_unit) {
  const std::string file = path.string();
  if (!std::filesystem::exists(path)) throw Error(file + ": file not found");
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(load_image_data, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok = path.extension() == ".glb" ? loader.LoadBinaryFromFile(&model, &err, &warn, file)
                                       : loader.LoadASCIIFromFile(&model, &err, &warn, file);
  check_loaded(ok, err, warn, file);
  return convert_model(model, file, scene, mm_per_unit);
}

GltfScene load_gltf_memory(const std::string& bytes, bool binary, const std::string& name,
                           const std::map<std::string, std::string>& files, Scene* scene, double mm_per_unit) {
  using Files = std::map<std::string, std::string>;
  tinygltf::FsCallbacks fs;
  fs.user_data = const_cast<Files*>(&files);
  fs.FileExists = [](const std::string& f, void* u) { return static_cast<Files*>(u)->count(f) > 0; };
  fs.ExpandFilePath = [](const std::string& f, void*) { return f; };
  fs.ReadWholeFile = [](std::vector<unsigned char>* out, std::string* err, const std::string& f, void* u) {
    auto* m = static_cast<Files*>(u);
    auto it = m->find(f);
    if (it == m->end()) {
      if (err) *err += "file not found: " + f + "\n";
      return false;
    }
    out->assign(it->second.begin(), it->second.end());
    return true;
  };
  fs.WriteWholeFile = [](std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
    if (err) *err += "writing is off\n";
    return false;
  };
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks(fs);
  loader.SetImageLoader(load_image_data, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) throw Error(name + ": file too large");
  const auto n = static_cast<unsigned int>(bytes.size());
  bool ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()), n, "")
                   : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(), n, "");
  check_loaded(ok, err, warn, name);
  return convert_model(model, name, scene, mm_per_unit);
}

namespace {
GltfScene convert_model(const tinygltf::Model& model, const std::string& file, Scene* scene, double mm_per_unit) {
  const double s = 1000.0 / mm_per_unit;
  // world = s * A * gltf, with A mapping (x, y, z) -> (x, -z, y).
  Mat4 A = Mat4::Zero();
  A(0, 0) = s;
  A(1, 2) = -s;
  A(2, 1) = s;
  A(3, 3) = 1;

  std::vector<int> material_ids(model.materials.size(), -1);
  int default_material = -1;
  auto material_for = [&](int index) {
    if (index < 0 || index >= static_cast<int>(model.materials.size())) {
      if (default_material < 0) {
        Material m;  // glTF's default material: white, metallic 1, roughness 1
        m.base_colour = Rgb(1.f);
        m.metallic = 1;
        m.roughness = 1;
        default_material = scene->add_material(m);
      }
      return default_material;
    }
    if (material_ids[index] < 0) {
      const auto& gm = model.materials[index];
      Material m = convert_material(gm);
      if (gm.pbrMetallicRoughness.baseColorTexture.index >= 0) {
        if (gm.pbrMetallicRoughness.baseColorTexture.texCoord != 0)
          spdlog::warn("{}: material '{}': only TEXCOORD_0 is read", file, gm.name);
        m.texture = base_colour_texture(model, gm.pbrMetallicRoughness.baseColorTexture.index, file, gm.name);
      }
      material_ids[index] = scene->add_material(m);
    }
    return material_ids[index];
  };

  GltfScene out;
  std::function<void(int, const Mat4&, int)> visit = [&](int ni, const Mat4& parent, int depth) {
    if (ni < 0 || ni >= static_cast<int>(model.nodes.size()) || depth > 64)
      throw Error(file + ": node " + std::to_string(ni) + " does not exist or the node graph has a cycle");
    const auto& node = model.nodes[ni];
    Mat4 M = parent * node_local(node);
    Mat4 W = A * M;
    Eigen::Matrix3d N = W.block<3, 3>(0, 0).inverse().transpose();
    if (node.camera >= 0 && node.camera < static_cast<int>(model.cameras.size()) && !out.camera &&
        model.cameras[node.camera].type == "perspective") {
      const auto& pc = model.cameras[node.camera].perspective;
      GltfCamera cam;
      Eigen::Vector4d o = W * Eigen::Vector4d(0, 0, 0, 1);
      Eigen::Vector3d f = W.block<3, 3>(0, 0) * Eigen::Vector3d(0, 0, -1);
      Eigen::Vector3d u = W.block<3, 3>(0, 0) * Eigen::Vector3d(0, 1, 0);
      cam.position = Vec3(o.x(), o.y(), o.z());
      cam.forward = normalize(Vec3(f.x(), f.y(), f.z()));
      cam.up = normalize(Vec3(u.x(), u.y(), u.z()));
      cam.yfov = pc.yfov;
      cam.aspect = pc.aspectRatio;
      out.camera = cam;
    }
    if (node.mesh >= 0) {
      if (node.mesh >= static_cast<int>(model.meshes.size()))
        throw Error(file + ": node '" + node.name + "' refers to a missing mesh");
      for (const auto& prim : model.meshes[node.mesh].primitives) {
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) {
          spdlog::warn("{}: mesh '{}': skipping a non-triangle primitive", file, model.meshes[node.mesh].name);
          continue;
        }
        auto pos_it = prim.attributes.find("POSITION");
        if (pos_it == prim.attributes.end()) throw Error(file + ": a primitive of mesh '" + model.meshes[node.mesh].name + "' has no POSITION");
        std::vector<double> P = read_accessor(model, pos_it->second, 3, file);
        std::vector<double> Nrm;
        if (auto it = prim.attributes.find("NORMAL"); it != prim.attributes.end()) Nrm = read_accessor(model, it->second, 3, file);
        Mesh mesh;
        const size_t nv = P.size() / 3;
        for (size_t i = 0; i < nv; ++i) {
          Eigen::Vector4d p = W * Eigen::Vector4d(P[3 * i], P[3 * i + 1], P[3 * i + 2], 1);
          mesh.positions.emplace_back(p.x(), p.y(), p.z());
          if (Nrm.size() == P.size()) {
            Eigen::Vector3d n = N * Eigen::Vector3d(Nrm[3 * i], Nrm[3 * i + 1], Nrm[3 * i + 2]);
            mesh.normals.push_back(normalize(Vec3(n.x(), n.y(), n.z())));
          }
        }
        if (auto it = prim.attributes.find("TEXCOORD_0"); it != prim.attributes.end()) {
          const bool valid = it->second >= 0 && it->second < static_cast<int>(model.accessors.size());
          if (!valid) throw Error(file + ": TEXCOORD_0 refers to a missing accessor");
          if (model.accessors[it->second].componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
            std::vector<double> T = read_accessor(model, it->second, 2, file);
            if (T.size() == 2 * nv)
              for (size_t i = 0; i < nv; ++i) mesh.uvs.emplace_back(T[2 * i], T[2 * i + 1]);
          } else {
            spdlog::warn("{}: mesh '{}': normalised integer TEXCOORD_0 is not read", file, model.meshes[node.mesh].name);
          }
        }
        std::vector<double> I;
        if (prim.indices >= 0) I = read_accessor(model, prim.indices, 1, file);
        else for (size_t i = 0; i < nv; ++i) I.push_back(double(i));
        bool flip = W.block<3, 3>(0, 0).determinant() < 0;  // mirrored transforms reverse the winding
        for (size_t t = 0; t + 2 < I.size(); t += 3) {
          for (size_t k = t; k < t + 3; ++k)  // checked as doubles: a u32 index need not fit an int
            if (!(I[k] >= 0 && I[k] < static_cast<double>(nv)))
              throw Error(file + ": mesh '" + model.meshes[node.mesh].name + "' has an index out of range");
          std::array<int, 3> tri{int(I[t]), int(I[t + 1]), int(I[t + 2])};
          if (flip) std::swap(tri[1], tri[2]);
          mesh.triangles.push_back(tri);
        }
        if (mesh.triangles.empty()) continue;
        mesh.material = material_for(prim.material);
        const Material& mat = scene->materials()[mesh.material];
        ObjectInfo info =
            ObjectInfo::of_mesh(node.name.empty() ? model.meshes[node.mesh].name : node.name, mesh, mat);
        info.occluder = !info.emissive && info.name.rfind("occluder", 0) == 0;
        out.triangles += static_cast<int>(mesh.triangles.size());
        ++out.meshes;
        scene->add_mesh(std::move(mesh));
        if (info.emissive || info.occluder) scene->add_object_info(info);
      }
    }
    for (int c : node.children) visit(c, M, depth + 1);
  };
  int si = model.defaultScene >= 0 ? model.defaultScene : 0;
  if (model.scenes.empty()) {
    for (size_t i = 0; i < model.nodes.size(); ++i) visit(static_cast<int>(i), Mat4::Identity(), 0);
  } else {
    if (si >= static_cast<int>(model.scenes.size())) throw Error(file + ": default scene does not exist");
    for (int n : model.scenes[si].nodes) visit(n, Mat4::Identity(), 0);
  }
  if (out.meshes == 0) spdlog::warn("{}: no triangle meshes", file);
  return out;
}
}  // namespace

}  // namespace pf::render
