#pragma once
// The one interface every light model implements (pbrt-v4's light interface, reduced to what image
// based lighting needs). Positions are in the capture's units, directions are unit vectors in the
// world frame pointing *from* x towards where the light comes from.
#include <optional>
#include <span>
#include <string>

#include "core/vec.h"

namespace pf {

struct LightSample {
  Vec3 w;       // direction towards the light
  Rgb L;        // Li(x, w)
  double pdf;   // solid-angle density of w
};

class IlluminationField {
 public:
  virtual ~IlluminationField() = default;
  // Radiance arriving at x from direction w.
  virtual Rgb Li(const Vec3& x, const Vec3& w) const = 0;
  // Draws a direction for next-event estimation at x (surface normal n, or zero for a free point).
  virtual std::optional<LightSample> Sample(const Vec3& x, const Vec3& n, Vec2 u) const = 0;
  // The exact solid-angle density with which Sample(x, n, .) returns w.
  virtual double Pdf(const Vec3& x, const Vec3& n, const Vec3& w) const = 0;
  virtual std::string name() const = 0;
  // Samples per output pixel that `probe` uses by default: 1 (the pixel centre) for fields that read
  // probe pixels; fields with sub-pixel structure average more.
  virtual int default_probe_spp() const { return 1; }
  // Batch query; implementations override it where batching is faster.
  virtual void Li(std::span<const Vec3> x, std::span<const Vec3> w, std::span<Rgb> out) const {
    for (size_t i = 0; i < out.size(); ++i) out[i] = Li(x[i], w[i]);
  }
};

}  // namespace pf
