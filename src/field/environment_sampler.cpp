#include "field/environment_sampler.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace pf {

EnvironmentSampler::EnvironmentSampler(int width, int height,
                                       const std::function<double(const Vec3&)>& weight,
                                       double uniform_fraction)
    : grid_(Projection::Equirect, width, height), uniform_(uniform_fraction) {
  std::vector<double> cell(static_cast<size_t>(width) * height);
  tbb::parallel_for(0, height, [&](int r) {
    for (int c = 0; c < width; ++c)
      cell[static_cast<size_t>(r) * width + c] = weight(grid_.pixel_direction(c, r));
  });
  // A cell's weight is the largest of its 3x3 neighbourhood times its solid angle: bilinear lookups
  // and sub-pixel lights make radiance reach one cell beyond where the samples say it is.
  std::vector<double> w(cell.size());
  tbb::parallel_for(0, height, [&](int r) {
    for (int c = 0; c < width; ++c) {
      double m = 0;
      for (int dr = -1; dr <= 1; ++dr) {
        int rr = std::clamp(r + dr, 0, height - 1);
        for (int dc = -1; dc <= 1; ++dc) {
          int cc = ((c + dc) % width + width) % width;
          m = std::max(m, cell[static_cast<size_t>(rr) * width + cc]);
        }
      }
      w[static_cast<size_t>(r) * width + c] = m * grid_.pixel_solid_angle(c, r);
    }
  });
  dist_ = Distribution2D(w, width, height);
  if (!(dist_.integral() > 0)) uniform_ = 1.0;
}

Vec3 EnvironmentSampler::sample(Vec2 u, double* pdf_out) const {
  Vec3 w;
  if (u.x < uniform_) {
    w = sample_uniform_sphere(Vec2(u.x / uniform_, u.y));
  } else {
    double p;
    Vec2 xy = dist_.sample(Vec2((u.x - uniform_) / (1 - uniform_), u.y), &p);
    w = *grid_.direction(xy.x, xy.y);
  }
  if (pdf_out) *pdf_out = pdf(w);
  return w;
}

double EnvironmentSampler::pdf(const Vec3& w) const {
  double p = uniform_ * kUniformSpherePdf;
  if (uniform_ < 1.0) {
    Vec2 xy = grid_.coordinates(w);
    double jac = grid_.jacobian(xy.x, xy.y);
    if (jac > 0) p += (1 - uniform_) * dist_.pdf(xy.x, xy.y) / jac;
  }
  return p;
}

}  // namespace pf
