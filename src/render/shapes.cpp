#include "render/shapes.h"

#include <cmath>

namespace pf::render {

Mesh ellipse_mesh(const Vec3& c, const Vec3& a, const Vec3& b, int segments) {
  Mesh m;
  segments = std::max(3, segments);
  m.positions.push_back(c);
  for (int i = 0; i < segments; ++i) {
    double t = 2 * kPi * i / segments;
    m.positions.push_back(c + a * std::cos(t) + b * std::sin(t));
  }
  // Counter-clockwise from the a x b side.
  for (int i = 0; i < segments; ++i) m.triangles.push_back({0, 1 + i, 1 + (i + 1) % segments});
  return m;
}

Mesh cylinder_mesh(const Vec3& p0, const Vec3& p1, double r, int sides) {
  Mesh m;
  sides = std::max(3, sides);
  const Vec3 axis = normalize(p1 - p0);
  Vec3 t, b;
  coordinate_system(axis, &t, &b);
  for (int end = 0; end < 2; ++end)
    for (int i = 0; i < sides; ++i) {
      double a = 2 * kPi * i / sides;
      m.positions.push_back((end ? p1 : p0) + (t * std::cos(a) + b * std::sin(a)) * r);
    }
  m.positions.push_back(p0);  // cap centres
  m.positions.push_back(p1);
  const int c0 = 2 * sides, c1 = 2 * sides + 1;
  for (int i = 0; i < sides; ++i) {
    int j = (i + 1) % sides;
    // (t, b, axis) is right-handed: i -> j turns counter-clockwise seen from +axis.
    m.triangles.push_back({i, j, sides + j});
    m.triangles.push_back({i, sides + j, sides + i});
    m.triangles.push_back({c0, j, i});                  // bottom cap faces -axis
    m.triangles.push_back({c1, sides + i, sides + j});  // top cap faces +axis
  }
  return m;
}

Mesh oriented_box_mesh(const Vec3& c, const Vec3& ex, const Vec3& ey, const Vec3& ez, const Vec3& h) {
  Mesh m;
  const Vec3 axes[3] = {ex * h.x, ey * h.y, ez * h.z};
  // One quad per face: normal k * axes[a], spanned by the other two axes in right-handed order.
  for (int a = 0; a < 3; ++a)
    for (int s = -1; s <= 1; s += 2) {
      const Vec3 n = axes[a] * double(s), u = axes[(a + 1) % 3], v = axes[(a + 2) % 3] * double(s);
      const int base = static_cast<int>(m.positions.size());
      m.positions.push_back(c + n - u - v);
      m.positions.push_back(c + n + u - v);
      m.positions.push_back(c + n + u + v);
      m.positions.push_back(c + n - u + v);
      m.triangles.push_back({base, base + 1, base + 2});
      m.triangles.push_back({base, base + 2, base + 3});
    }
  return m;
}

int add_mesh_object(Scene* scene, Mesh mesh, const Material& mat, const std::string& name, bool occluder) {
  mesh.material = scene->add_material(mat);
  ObjectInfo info = ObjectInfo::of_mesh(name, mesh, mat);
  info.occluder = occluder;
  int id = scene->add_mesh(std::move(mesh));
  scene->add_object_info(info);
  return id;
}

Vec3 tilted(const Vec3& n, double tilt, double azimuth) {
  Vec3 t, b;
  const Vec3 nn = normalize(n);
  coordinate_system(nn, &t, &b);
  return normalize(nn * std::cos(tilt) + (t * std::cos(azimuth) + b * std::sin(azimuth)) * std::sin(tilt));
}

}  // namespace pf::render
