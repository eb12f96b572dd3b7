#pragma once
// Sampling building blocks (pbrt-v4 chapter 2/A): piecewise-constant 1D and 2D distributions and the
// standard warps. Densities are exact so that MIS weights and chi-square tests hold.
#include <cstddef>
#include <span>
#include <vector>

#include "core/vec.h"

namespace pf {

class Distribution1D {
 public:
  Distribution1D() = default;
  explicit Distribution1D(std::span<const double> weights);
  size_t size() const { return func_.size(); }
  double integral() const { return integral_; }
  // Returns a continuous value in [0, size) and the density with respect to it; *index = bucket.
  double sample_continuous(double u, double* pdf, size_t* index) const;
  size_t sample_discrete(double u, double* pmf) const;
  double pmf(size_t i) const { return integral_ > 0 ? func_[i] / (integral_ * size()) : 0.0; }
  double func(size_t i) const { return func_[i]; }

 private:
  std::vector<double> func_, cdf_;
  double integral_ = 0;  // mean of func_
};

// Over a W x H grid of cells covering [0,W) x [0,H). pdf is with respect to image area (per cell = 1).
class Distribution2D {
 public:
  Distribution2D() = default;
  Distribution2D(std::span<const double> weights, int width, int height);
  bool empty() const { return width_ == 0; }
  Vec2 sample(Vec2 u, double* pdf) const;
  double pdf(double x, double y) const;
  double integral() const { return marginal_.integral(); }

 private:
  int width_ = 0, height_ = 0;
  std::vector<Distribution1D> conditional_;
  Distribution1D marginal_;
};

Vec3 sample_uniform_sphere(Vec2 u);
inline constexpr double kUniformSpherePdf = 1.0 / (4.0 * kPi);
Vec3 sample_cosine_hemisphere(Vec2 u);  // local frame, z up
Vec2 sample_uniform_disk_concentric(Vec2 u);
// Uniform barycentrics on a triangle (Heitz 2019 low-distortion map); returns (b0, b1).
Vec2 sample_uniform_triangle(Vec2 u);

}  // namespace pf
