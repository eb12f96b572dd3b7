#pragma once
// Small helpers for the glTF files probefield writes (simulate --relight's scene, export --gltf):
// tinygltf models with one buffer that every array and image is appended to.
#include <tiny_gltf.h>

#include <cstdint>
#include <string>
#include <vector>

namespace pf {

// Appends bytes to buffer 0 (4-byte aligned) as one buffer view; returns the view's index.
int add_buffer_view(tinygltf::Model* m, const unsigned char* data, size_t bytes, int target);

// Appends a tightly packed float or uint32 array as one buffer view + accessor; returns the accessor.
template <typename T>
int add_array(tinygltf::Model* m, const std::vector<T>& data, int comps, int type, int component, int target) {
  tinygltf::Accessor acc;
  acc.bufferView = add_buffer_view(m, reinterpret_cast<const unsigned char*>(data.data()), data.size() * sizeof(T), target);
  acc.componentType = component;
  acc.count = data.size() / comps;
  acc.type = type;
  m->accessors.push_back(acc);
  return static_cast<int>(m->accessors.size()) - 1;
}

// glTF 2.0 with one empty buffer and one scene (the default), ready for the helpers above.
tinygltf::Model new_gltf_model(const std::string& generator);

// A POSITION accessor of packed xyz floats (glTF space), with the bounds the spec requires.
int add_positions(tinygltf::Model* m, const std::vector<float>& xyz);

}  // namespace pf
