#pragma once
// Renders what a probe at a given position would see, from any illumination field: each output
// pixel is the solid-angle mean of Li over the pixel, from N stratified samples (N = 1: the centre).
#include <cstdint>

#include "core/image.h"
#include "core/sphere_map.h"
#include "field/illumination_field.h"

namespace pf {

struct PredictOptions {
  int spp = 0;           // 0: the field's default_probe_spp()
  uint64_t seed = 0;
  bool progress = false;
};

Image predict_probe(const IlluminationField& field, const Vec3& position, const SphereMap& map,
                    const Mat3& world_from_camera = Mat3::identity(), const PredictOptions& opts = {});

}  // namespace pf
