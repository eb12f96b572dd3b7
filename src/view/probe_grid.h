#pragma once
// The static viewer's "what a probe would see": predictions precomputed on a regular grid over the
// stage (capture-plane coordinates u, v) and heights above the capture plane, which the page
// interpolates trilinearly (in linear radiance, before tone mapping) between the eight nearest nodes.
// Each node is what `probefield probe --at P --size WxH --spp N` writes there, stored as RGB9E5.
#include <nlohmann/json.hpp>

#include "capture/capture.h"
#include "field/illumination_field.h"
#include "view/scene_document.h"

namespace pf {

struct ProbeGridOptions {
  int nu = 9, nv = 9, nh = 3;  // nodes along e1, e2 and the normal
  int width = 128, height = 64;
  // Samples per pixel of each node (`probefield probe --spp`): 4 (2x2 strata) keeps the page's
  // 243 default nodes within a few seconds; 0 would be the field's default (16 for nonuniform).
  int spp = 4;
  bool progress = false;
};

struct ProbeGridSpec {
  int nu = 0, nv = 0, nh = 0, width = 0, height = 0;
  double u0 = 0, u1 = 0, v0 = 0, v1 = 0, h0 = 0, h1 = 0;
  Vec3 position(const CapturePlane& plane, int iu, int iv, int ih) const;
};

// The grid over the stage; heights from the capture plane up to half the lowest light's height
// (`light_heights` empty: half the stage's larger side), where a probe could stand below the lights.
ProbeGridSpec probe_grid_spec(const CapturePlaneStage& stage, const std::vector<double>& light_heights,
                              const ProbeGridOptions& opts);

// {"width","height","nu","nv","nh","u":[u0,u1],"v":[v0,v1],"h":[h0,h1],"rgb9e5": base64 of every node's
// image, u fastest, then v, then h}. Throws pf::Error on a grid or size out of range.
nlohmann::json probe_grid_json(const IlluminationField& field, const CapturePlane& plane, const ProbeGridSpec& spec,
                               const ProbeGridOptions& opts);

}  // namespace pf
