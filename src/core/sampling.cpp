#include "core/sampling.h"

#include <algorithm>
#include <cmath>

namespace pf {

Distribution1D::Distribution1D(std::span<const double> weights)
    : func_(weights.begin(), weights.end()), cdf_(weights.size() + 1, 0.0) {
  const size_t n = func_.size();
  for (auto& f : func_) f = std::isfinite(f) ? std::max(f, 0.0) : 0.0;
  for (size_t i = 0; i < n; ++i) cdf_[i + 1] = cdf_[i] + func_[i] / n;
  integral_ = cdf_[n];
  if (integral_ == 0) {
    for (size_t i = 0; i <= n; ++i) cdf_[i] = static_cast<double>(i) / n;
  } else {
    for (size_t i = 1; i <= n; ++i) cdf_[i] /= integral_;
  }
}

double Distribution1D::sample_continuous(double u, double* pdf, size_t* index) const {
  const size_t n = func_.size();
  size_t i = std::upper_bound(cdf_.begin(), cdf_.end(), u) - cdf_.begin();
  i = std::clamp<size_t>(i == 0 ? 0 : i - 1, 0, n - 1);
  while (i + 1 < n && cdf_[i + 1] <= u) ++i;  // skip zero-width buckets
  if (index) *index = i;
  // Density with respect to the continuous value on [0, n).
  double f = integral_ > 0 ? func_[i] / (integral_ * n) : 1.0 / n;
  if (pdf) *pdf = f;
  double du = u - cdf_[i];
  double width = cdf_[i + 1] - cdf_[i];
  if (width > 0) du /= width;
  return i + std::clamp(du, 0.0, std::nextafter(1.0, 0.0));
}

size_t Distribution1D::sample_discrete(double u, double* pmf_out) const {
  size_t i;
  sample_continuous(u, nullptr, &i);
  if (pmf_out) *pmf_out = pmf(i);
  return i;
}

Distribution2D::Distribution2D(std::span<const double> weights, int width, int height)
    : width_(width), height_(height) {
  std::vector<double> marginal(height);
  conditional_.reserve(height);
  for (int r = 0; r < height; ++r) {
    conditional_.emplace_back(weights.subspan(static_cast<size_t>(r) * width, width));
    marginal[r] = conditional_.back().integral();
  }
  marginal_ = Distribution1D(marginal);
}

Vec2 Distribution2D::sample(Vec2 u, double* pdf) const {
  double pdf_r, pdf_c;
  size_t r;
  double y = marginal_.sample_continuous(u.y, &pdf_r, &r);
  double x = conditional_[r].sample_continuous(u.x, &pdf_c, nullptr);
  if (pdf) *pdf = pdf_r * pdf_c;
  return {x, y};
}

double Distribution2D::pdf(double x, double y) const {
  int c = std::clamp(static_cast<int>(x), 0, width_ - 1);
  int r = std::clamp(static_cast<int>(y), 0, height_ - 1);
  double mi = marginal_.integral();
  double cells = static_cast<double>(width_) * height_;
  if (mi == 0) return 1.0 / cells;
  return conditional_[r].func(c) / (mi * cells);
}

Vec3 sample_uniform_sphere(Vec2 u) {
  double z = 1 - 2 * u.x;
  double r = std::sqrt(std::max(0.0, 1 - z * z));
  double phi = 2 * kPi * u.y;
  return {r * std::cos(phi), r * std::sin(phi), z};
}

Vec2 sample_uniform_disk_concentric(Vec2 u) {
  Vec2 o(2 * u.x - 1, 2 * u.y - 1);
  if (o.x == 0 && o.y == 0) return {0, 0};
  double r, theta;
  if (std::abs(o.x) > std::abs(o.y)) {
    r = o.x;
    theta = kPi / 4 * (o.y / o.x);
  } else {
    r = o.y;
    theta = kPi / 2 - kPi / 4 * (o.x / o.y);
  }
  return {r * std::cos(theta), r * std::sin(theta)};
}

Vec3 sample_cosine_hemisphere(Vec2 u) {
  Vec2 d = sample_uniform_disk_concentric(u);
  double z = std::sqrt(std::max(0.0, 1 - d.x * d.x - d.y * d.y));
  return {d.x, d.y, z};
}

Vec2 sample_uniform_triangle(Vec2 u) {
  double b0, b1;
  if (u.x < u.y) {
    b0 = u.x / 2;
    b1 = u.y - b0;
  } else {
    b1 = u.y / 2;
    b0 = u.x - b1;
  }
  return {b0, b1};
}

}  // namespace pf
