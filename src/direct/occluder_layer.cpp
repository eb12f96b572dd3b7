#include "direct/occluder_layer.h"

#include <cmath>

#include "io/pfield.h"

namespace pf {

float OccluderLayer::at(Vec2 q) const {
  // Cell centres carry the values: continuous coordinates relative to the centre of cell (0, 0).
  const double fx = (q.x - origin.x) / cell - 0.5, fy = (q.y - origin.y) / cell - 0.5;
  if (!(fx > -1 && fy > -1 && fx < nx && fy < ny)) return 1.0f;
  const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
  const float ax = static_cast<float>(fx - ix), ay = static_cast<float>(fy - iy);
  // Outside the grid counts as clear, so the border fades to 1 over half a cell.
  auto v = [&](int i, int j) {
    return (i < 0 || j < 0 || i >= nx || j >= ny) ? 1.0f : transmittance[static_cast<size_t>(j) * nx + i] * (1.0f / 255);
  };
  return (v(ix, iy) * (1 - ax) + v(ix + 1, iy) * ax) * (1 - ay) + (v(ix, iy + 1) * (1 - ax) + v(ix + 1, iy + 1) * ax) * ay;
}

const OccluderLayer* OccluderSet::of_cluster(int c) const {
  for (const auto& l : layers)
    if (l.cluster == c) return &l;
  return nullptr;
}

void OccluderSet::serialize(ByteWriter& w) const {
  w.u64(layers.size());
  for (const auto& l : layers) {
    w.u32(static_cast<uint32_t>(l.cluster));
    w.f64(l.height), w.f64(l.origin.x), w.f64(l.origin.y), w.f64(l.cell), w.f64(l.consensus);
    w.u32(static_cast<uint32_t>(l.nx)), w.u32(static_cast<uint32_t>(l.ny));
    w.bytes(l.transmittance);
  }
}

OccluderSet OccluderSet::deserialize(ByteReader& r, size_t clusters) {
  OccluderSet s;
  uint64_t n = r.count(4 + 5 * 8 + 8);
  s.layers.resize(n);
  for (auto& l : s.layers) {
    uint32_t c = r.u32();
    if (c >= clusters) r.fail("occluder layer of cluster " + std::to_string(c) + ", the field has " +
                              std::to_string(clusters) + " (corrupt)");
    for (const auto& o : s.layers) {
      if (&o == &l) break;
      if (o.cluster == static_cast<int>(c)) r.fail("two occluder layers for one cluster (corrupt)");
    }
    l.cluster = static_cast<int>(c);
    l.height = r.f64(), l.origin.x = r.f64(), l.origin.y = r.f64(), l.cell = r.f64(), l.consensus = r.f64();
    if (!std::isfinite(l.height) || !std::isfinite(l.origin.x) || !std::isfinite(l.origin.y) || !(l.height > 0) ||
        !(l.cell > 0) || !std::isfinite(l.cell) || !std::isfinite(l.consensus))
      r.fail("bad occluder layer geometry (corrupt)");
    uint32_t nx = r.u32(), ny = r.u32();
    if (nx == 0 || ny == 0 || nx > 4096 || ny > 4096) r.fail("bad occluder grid size (corrupt)");
    const uint64_t cells = static_cast<uint64_t>(nx) * ny;
    if (cells > r.remaining()) r.fail("occluder grid does not fit in the chunk (corrupt)");
    l.nx = static_cast<int>(nx), l.ny = static_cast<int>(ny);
    l.transmittance.resize(cells);
    for (auto& t : l.transmittance) t = r.u8();
  }
  if (r.remaining() != 0) r.fail("trailing bytes (corrupt)");
  return s;
}

bool OccluderSet::holds(const CapturePlane& plane, const Vec3& p) const {
  const Vec2 q = plane.to_plane(p);
  const double h = dot(p - plane.origin, plane.normal);
  for (const OccluderLayer& l : layers) {
    if (!(std::abs(h - l.height) <= 0.25 * l.height) || l.nx <= 0 || l.ny <= 0) continue;
    const int ci = static_cast<int>(std::floor((q.x - l.origin.x) / l.cell));
    const int cj = static_cast<int>(std::floor((q.y - l.origin.y) / l.cell));
    for (int j = std::max(0, cj - 2); j <= std::min(l.ny - 1, cj + 2); ++j)
      for (int i = std::max(0, ci - 2); i <= std::min(l.nx - 1, ci + 2); ++i)
        if (l.transmittance[static_cast<size_t>(j) * l.nx + i] < 128) return true;
  }
  return false;
}

}  // namespace pf
