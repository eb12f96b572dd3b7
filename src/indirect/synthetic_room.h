#pragma once
// An analytic test room for the indirect part (tests and benchmarks): an L-shaped room (two boxes)
// whose every surface carries a tile texture of hashed grey levels (distinct corners for the feature
// detectors), plus small bright emitters on the ceiling. The room is star-shaped around the origin,
// so the radial depth from there is the ground truth a bounding mesh is compared with.
#include <functional>
#include <vector>

#include "core/vec.h"

namespace pf {

struct SyntheticRoom {
  // Box A holds the stage, box B is the wing reached through A's +Y wall where x < b_hi.x.
  Vec3 a_lo{-1000, -800, -300}, a_hi{1000, 600, 1500};
  Vec3 b_lo{-1000, 600, -300}, b_hi{200, 1400, 1500};
  double tile = 150;       // texture tile size
  bool textured = true;    // false: every surface a uniform grey (no features at all)
  struct Light {
    Vec3 centre;
    double half_size;
    Rgb radiance;
  };
  std::vector<Light> lights{{{-150, 100, 1499}, 40, {500, 480, 450}}, {{300, -250, 1499}, 40, {450, 470, 500}}};

  // Distance along unit d from p (inside the room) to the first surface, and the surface's radiance.
  double trace(const Vec3& p, const Vec3& d, Rgb* L = nullptr) const;
  Rgb radiance(const Vec3& p, const Vec3& d) const {
    Rgb L;
    trace(p, d, &L);
    return L;
  }
};

}  // namespace pf
