#pragma once
// Cameras map continuous image coordinates (x, y) in pixels, pixel (c, r) covering [c, c+1) x [r, r+1),
// row 0 at the top, to primary rays.
#include "core/sphere_map.h"
#include "core/vec.h"
#include "render/scene.h"

namespace pf::render {

class Camera {
 public:
  virtual ~Camera() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual Ray generate(double x, double y) const = 0;
};

// A light probe: exactly the SphereMap projection of the captures (equirect or angular), optionally
// rotated by world_from_camera like a probe of a manifest.
class ProbeCamera final : public Camera {
 public:
  ProbeCamera(const Vec3& position, SphereMap map, Mat3 world_from_camera = Mat3::identity())
      : pos_(position), map_(map), R_(world_from_camera) {}
  int width() const override { return map_.width(); }
  int height() const override { return map_.height(); }
  Ray generate(double x, double y) const override {
    auto d = map_.direction(x, y);
    Ray r;
    r.o = pos_;
    r.d = d ? R_ * *d : Vec3(0, 0, 1);
    if (!d) r.tmax = -1;  // outside an angular disc: no ray
    return r;
  }

 private:
  Vec3 pos_;
  SphereMap map_;
  Mat3 R_;
};

// A pinhole camera with square pixels; fov_y is the full vertical field of view in radians.
class PerspectiveCamera final : public Camera {
 public:
  PerspectiveCamera(const Vec3& position, const Vec3& forward, const Vec3& up, double fov_y, int width,
                    int height)
      : pos_(position), w_(width), h_(height) {
    f_ = normalize(forward);
    r_ = normalize(cross(f_, up));
    u_ = cross(r_, f_);
    tan_half_ = std::tan(fov_y / 2);
  }
  static PerspectiveCamera look_at(const Vec3& position, const Vec3& target, const Vec3& up, double fov_y,
                                   int width, int height) {
    return PerspectiveCamera(position, target - position, up, fov_y, width, height);
  }
  int width() const override { return w_; }
  int height() const override { return h_; }
  Ray generate(double x, double y) const override {
    double aspect = double(w_) / h_;
    double sx = (2 * x / w_ - 1) * tan_half_ * aspect;
    double sy = (1 - 2 * y / h_) * tan_half_;
    Ray r;
    r.o = pos_;
    r.d = normalize(f_ + r_ * sx + u_ * sy);
    return r;
  }
  const Vec3& position() const { return pos_; }
  const Vec3& forward() const { return f_; }
  const Vec3& up() const { return u_; }
  double fov_y() const { return 2 * std::atan(tan_half_); }

 private:
  Vec3 pos_, f_, r_, u_;
  double tan_half_ = 1;
  int w_, h_;
};

}  // namespace pf::render
