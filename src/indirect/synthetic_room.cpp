#include "indirect/synthetic_room.h"

#include <cmath>
#include <cstdint>
#include <limits>

#include "core/rng.h"

namespace pf {
namespace {

// Exit distance of a ray starting inside an axis-aligned box, and the axis/side it leaves through.
double exit_box(const Vec3& p, const Vec3& d, const Vec3& lo, const Vec3& hi, int* axis) {
  double t = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    double ta = d[a] > 0 ? (hi[a] - p[a]) / d[a] : d[a] < 0 ? (lo[a] - p[a]) / d[a] : t;
    if (ta < t) t = ta, *axis = a;
  }
  return std::max(t, 0.0);
}

}  // namespace

double SyntheticRoom::trace(const Vec3& p, const Vec3& d, Rgb* L) const {
  int axis = 0;
  bool in_b = p.y > a_hi.y;
  double t = in_b ? exit_box(p, d, b_lo, b_hi, &axis) : exit_box(p, d, a_lo, a_hi, &axis);
  Vec3 q = p + d * t;
  if (!in_b && axis == 1 && d.y > 0 && q.x > b_lo.x && q.x < b_hi.x) {
    // Through the opening into the wing.
    double t2 = exit_box(q, d, b_lo, b_hi, &axis);
    t += t2;
    q = p + d * t;
  }
  if (L) {
    // Surface coordinates and a per-surface id for the texture.
    int side = axis * 2 + (d[axis] > 0 ? 1 : 0);
    double a = axis == 0 ? q.y : q.x, b = axis == 2 ? q.y : q.z;
    Rgb tint[6] = {{1.0f, 0.8f, 0.7f}, {0.7f, 0.9f, 1.0f}, {0.9f, 1.0f, 0.7f},
                   {1.0f, 0.7f, 0.9f}, {0.8f, 0.8f, 0.8f}, {1.0f, 1.0f, 0.9f}};
    float v = 0.35f;
    if (textured) {
      auto ia = static_cast<int64_t>(std::floor(a / tile)), ib = static_cast<int64_t>(std::floor(b / tile));
      uint64_t h = hash_ids(static_cast<uint64_t>(side), static_cast<uint64_t>(ia + (1 << 20)),
                            static_cast<uint64_t>(ib + (1 << 20)));
      v = 0.08f + 0.9f * static_cast<float>((h >> 11) * 0x1p-53);
    }
    *L = tint[side] * v;
    for (const auto& l : lights)
      if (axis == 2 && d.z > 0 && std::abs(q.x - l.centre.x) <= l.half_size && std::abs(q.y - l.centre.y) <= l.half_size)
        *L = l.radiance;
  }
  return t;
}

}  // namespace pf
