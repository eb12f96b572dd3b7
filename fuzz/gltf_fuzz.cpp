// glTF scenes (render/gltf_scene): our conversion on top of tinygltf (accessors, strides, indices,
// node graph, materials and textures, camera), then the Embree scene build a render does. Input: a
// .gltf (JSON) or, when it starts with "glTF", a .glb; an input holding the line "--bin--" splits
// there, and the bytes after it are every external file the glTF names (buffers, images), from
// memory through tinygltf's file-system callbacks.
#include <cstdint>
#include <map>
#include <string>

#include "fuzz_common.h"
#include "render/gltf_scene.h"
#include "render/scene.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pf::fuzz::init();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size), external;
  if (auto cut = text.find("\n--bin--\n"); cut != std::string::npos) {
    external = text.substr(cut + 9);
    text.resize(cut);
  }
  const bool binary = text.rfind("glTF", 0) == 0;
  std::map<std::string, std::string> files;
  for (const char* uri : {"scene.bin", "b.bin", "t.png"}) files[uri] = external;
  pf::fuzz::refused_or_read([&] {
    pf::render::Scene scene;
    pf::render::load_gltf_memory(text, binary, binary ? "/fuzz/scene.glb" : "/fuzz/scene.gltf", files, &scene, 1.0);
    scene.commit();
  });
  return 0;
}
