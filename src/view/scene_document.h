#pragma once
// What the 3-D viewer shows, as one JSON document the page reads: the capture plane and stage, the
// probe positions (held-out ones too), the direct light clusters, the indirect part's bounding mesh
// with its HDR texture, and the occluders. Every number is in the capture's units and world frame.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "capture/capture.h"
#include "io/manifest.h"

namespace pf {

// The stage: the probes' bounding rectangle in capture-plane coordinates (e1, e2 about the origin).
// Not named Stage: capture/plan.h has a pf::Stage of its own (x0, x1, y0, y1 with other defaults),
// and two classes of one name in one program break the one-definition rule (their inline members
// and constructors share symbols; the linker keeps one). Found by the unity build of sanitize.sh.
struct CapturePlaneStage {
  double u0 = 0, u1 = 0, v0 = 0, v1 = 0;
  double width() const { return u1 - u0; }
  double depth() const { return v1 - v0; }
};
CapturePlaneStage stage_of(const Capture& capture);

// Images travel as base64 of little-endian shared-exponent RGB9E5 words, 4 bytes a pixel, row 0
// first: HDR at a quarter of float RGB's size, decoded in a few lines of JavaScript.
// rgb9e5_bytes writes img.size() * 4 bytes at out.
void rgb9e5_bytes(const Image& img, unsigned char* out);
std::string rgb9e5_base64(const Image& img);

// source: a .pfield (lights and mesh from its chunks) or a capture manifest (positions only).
// "lights" is `probefield lights --json`'s list (so fields added there, like a light's "normal" and
// "extent", reach the page unchanged) with, per light, "height" above the capture plane, "probes"
// seeing it and its representative "samples" in world coordinates.
nlohmann::json scene_document(const std::filesystem::path& source, const Capture& capture,
                              const Manifest* heldout);

}  // namespace pf
