#pragma once
// Importance sampling of directions from a tabulated luminance over the sphere (world-frame equirect
// grid, piecewise constant per cell, like pbrt-v4's ImageInfiniteLight), mixed with a small uniform
// part so that every direction with radiance has a non-zero density (bilinear lookups spill light into
// neighbouring cells; probes disagree about where a near light is).
#include <functional>

#include "core/sampling.h"
#include "core/sphere_map.h"

namespace pf {

class EnvironmentSampler {
 public:
  EnvironmentSampler() = default;
  // weight(w) is evaluated at every cell centre of a W x H world-frame equirect grid.
  EnvironmentSampler(int width, int height, const std::function<double(const Vec3&)>& weight,
                     double uniform_fraction = 0.05);
  bool empty() const { return dist_.empty(); }
  Vec3 sample(Vec2 u, double* pdf) const;
  double pdf(const Vec3& w) const;

 private:
  SphereMap grid_;
  Distribution2D dist_;
  double uniform_ = 1.0;
};

}  // namespace pf
