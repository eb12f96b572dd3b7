#include "io/gltf_write.h"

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

}  // namespace pf
