#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/convex_hull_3.h>

#include <algorithm>
#include <map>
#include <tuple>

#include "indirect/sphere_hull.h"

namespace pf {
namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<K::Point_3>;
}  // namespace

std::vector<std::array<int, 3>> sphere_delaunay(std::span<const Vec3> dirs) {
  std::vector<std::array<int, 3>> out;
  if (dirs.size() < 4) return out;
  std::vector<K::Point_3> pts;
  pts.reserve(dirs.size());
  std::map<std::tuple<double, double, double>, int> index;
  for (size_t i = 0; i < dirs.size(); ++i) {
    pts.emplace_back(dirs[i].x, dirs[i].y, dirs[i].z);
    index.emplace(std::make_tuple(dirs[i].x, dirs[i].y, dirs[i].z), static_cast<int>(i));  // first wins
  }
  Mesh mesh;
  CGAL::convex_hull_3(pts.begin(), pts.end(), mesh);
  if (mesh.number_of_faces() == 0) return out;
  for (auto f : mesh.faces()) {
    std::array<int, 3> t{};
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k >= 3) break;
      const auto& p = mesh.point(v);
      t[k++] = index.at(std::make_tuple(p.x(), p.y(), p.z()));
    }
    if (k != 3) continue;
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    out.push_back(t);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace pf
