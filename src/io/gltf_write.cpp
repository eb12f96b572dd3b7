#include "io/gltf_write.h"

#include <algorithm>

namespace pf {

int add_buffer_view(tinygltf::Model* m, const unsigned char* data, size_t bytes, int target) {
  if (m->buffers.empty()) m->buffers.resize(1);
  auto& b = m->buffers[0].data;
  while (b.size() % 4) b.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = b.size();
  view.byteLength = bytes;
  if (target) view.target = target;
  b.insert(b.end(), data, data + bytes);
  m->bufferViews.push_back(view);
  return static_cast<int>(m->bufferViews.size()) - 1;
}

tinygltf::Model new_gltf_model(const std::string& generator) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = generator;
  m.buffers.resize(1);
  m.scenes.resize(1);
  m.defaultScene = 0;
  return m;
}

int add_positions(tinygltf::Model* m, const std::vector<float>& xyz) {
  const int acc = add_array(m, xyz, 3, TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TARGET_ARRAY_BUFFER);
  std::vector<double> lo(3, 1e300), hi(3, -1e300);
  for (size_t i = 0; i < xyz.size(); ++i)
    lo[i % 3] = std::min(lo[i % 3], double(xyz[i])), hi[i % 3] = std::max(hi[i % 3], double(xyz[i]));
  m->accessors[acc].minValues = lo;
  m->accessors[acc].maxValues = hi;
  return acc;
}

}  // namespace pf
