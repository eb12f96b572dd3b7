#pragma once
// Spherical projections of probe images (DEVELOPERS.md conventions). Continuous image coordinates
// (x, y) are in pixels with pixel (c, r) covering [c, c+1) x [r, r+1), so its centre is (c+0.5, r+0.5).
//  - equirect: theta = pi*y/H from +Z, phi = pi*(1 - 2x/W); centre column looks along +X.
//  - angular (Debevec light probe): disc centre looks along +X, image up = +Z, image right = -Y, and
//    the distance from the centre (1 at the rim) is the angle from +X over pi.
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "core/image.h"
#include "core/probe_image.h"
#include "core/vec.h"

namespace pf {

enum class Projection { Equirect, Angular };

std::optional<Projection> parse_projection(const std::string& name);
const char* projection_name(Projection p);

class SphereMap {
 public:
  SphereMap() = default;
  SphereMap(Projection p, int width, int height) : proj_(p), w_(width), h_(height) {}

  Projection projection() const { return proj_; }
  int width() const { return w_; }
  int height() const { return h_; }

  // Direction seen at continuous image coordinates; nullopt outside the angular map's disc.
  std::optional<Vec3> direction(double x, double y) const;
  Vec3 pixel_direction(int c, int r) const { return *direction(c + 0.5, r + 0.5); }
  bool pixel_valid(int c, int r) const;
  // Continuous image coordinates of a (unit) direction.
  Vec2 coordinates(const Vec3& w) const;
  // d(solid angle)/d(x)d(y) at continuous image coordinates: turns a density over the image into one
  // over the sphere. Zero outside the angular disc.
  double jacobian(double x, double y) const;
  // Both at once, equal to the two calls bit for bit: per-sample loops (probe prediction) spend a
  // fifth of their time in the sines the two calls would each take. False outside the angular disc.
  bool direction_jacobian(double x, double y, Vec3* d, double* j) const;
  // Solid angle of pixel (c, r), exact for equirect (band between two polar angles), the centre
  // Jacobian times the pixel's area inside the disc for angular maps.
  double pixel_solid_angle(int c, int r) const;

  // Bilinear lookup of an image in this projection: equirect wraps across the +-pi seam and clamps
  // at the poles; the angular map clamps at the image border.
  Rgb lookup(const Image& img, const Vec3& w) const;
  Rgb lookup_xy(const Image& img, double x, double y) const;
  Rgb lookup(const ProbeImage& img, const Vec3& w) const;
  Rgb lookup_xy(const ProbeImage& img, double x, double y) const;
  // The four pixels and the weights of lookup_xy's bilinear interpolation at (x, y) of an image of
  // this map's size: value = (p(x0,y0) (1-tx) + p(x1,y0) tx) (1-ty) + (p(x0,y1) (1-tx) + p(x1,y1) tx) ty.
  struct Taps {
    int x0, x1, y0, y1;
    float tx, ty;
  };
  Taps taps(double x, double y) const;
  // Nearest-pixel index (row-major) of a direction.
  size_t pixel_index(const Vec3& w) const;

 private:
  Projection proj_ = Projection::Equirect;
  int w_ = 0, h_ = 0;
};

// Inline: on the hot path of every bilinear lookup (the occluder sweeps, the texture, the fields).
inline SphereMap::Taps SphereMap::taps(double x, double y) const {
  double fx = x - 0.5, fy = y - 0.5;
  double x0f = std::floor(fx), y0f = std::floor(fy);
  Taps t;
  t.tx = static_cast<float>(fx - x0f), t.ty = static_cast<float>(fy - y0f);
  int x0 = static_cast<int>(x0f), y0 = static_cast<int>(y0f);
  int x1 = x0 + 1, y1 = y0 + 1;
  const int W = w_, H = h_;
  if (proj_ == Projection::Equirect) {
    // Coordinates come within [0, W) (so x0 in [-1, W - 1]): a compare instead of the modulo's
    // division, which was most of a lookup's cost in the occluder sweeps.
    x0 = x0 >= 0 && x0 < W ? x0 : x0 == -1 ? W - 1 : ((x0 % W) + W) % W;
    x1 = x1 >= 0 && x1 < W ? x1 : x1 == W ? 0 : ((x1 % W) + W) % W;
  } else {
    x0 = std::clamp(x0, 0, W - 1);
    x1 = std::clamp(x1, 0, W - 1);
  }
  t.x0 = x0, t.x1 = x1;
  t.y0 = std::clamp(y0, 0, H - 1);
  t.y1 = std::clamp(y1, 0, H - 1);
  return t;
}

}  // namespace pf
