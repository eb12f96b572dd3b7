#pragma once
// The paper's non-uniform illumination field: L(x, w) = L_direct(x, w) + L_indirect(x, w).
//  - direct: the clustered sample-ray structure of direct/direct_light.h (virtual planes,
//    representative points with per-probe directional samples, Delaunay resampling);
//  - indirect: any IlluminationField over the probes' indirect pixels (direct pixels filled from
//    their surroundings so no light is counted twice). Until the mesh-based indirect part lands it is
//    the uniform field (Unger 2003) over the filled probes.
// Sample picks the direct part with probability direct_probability (its share of the power, clamped)
// and the indirect part otherwise; Pdf is the matching mixture, exact.
#include <memory>

#include "direct/direct_light.h"
#include "field/illumination_field.h"

namespace pf {

class NonUniformField final : public IlluminationField {
 public:
  NonUniformField(std::shared_ptr<const DirectLight> direct, std::shared_ptr<const IlluminationField> indirect,
                  double direct_probability);
  Rgb Li(const Vec3& x, const Vec3& w) const override;
  void Li(std::span<const Vec3> x, std::span<const Vec3> w, std::span<Rgb> out) const override;
  std::optional<LightSample> Sample(const Vec3& x, const Vec3& n, Vec2 u) const override;
  double Pdf(const Vec3& x, const Vec3& n, const Vec3& w) const override;
  std::string name() const override { return "nonuniform"; }
  // Lights smaller than a pixel are common: average 16 stratified samples per output pixel.
  int default_probe_spp() const override { return 16; }

  const DirectLight& direct() const { return *direct_; }
  const IlluminationField& indirect() const { return *indirect_; }
  double direct_probability() const { return p_direct_; }

 private:
  std::shared_ptr<const DirectLight> direct_;
  std::shared_ptr<const IlluminationField> indirect_;
  double p_direct_;
};

}  // namespace pf
