#pragma once
// A loaded capture: every probe's HDR image in memory, its position, its orientation, and the capture
// plane (least-squares plane of the positions) that the light fields parameterise rays on.
#include <filesystem>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/probe_image.h"
#include "core/sphere_map.h"
#include "core/vec.h"
#include "io/manifest.h"

namespace pf {

struct Probe {
  std::string id;
  Vec3 position;
  ProbeImage image;  // half-float RGB when its file is, float RGB otherwise
  Mat3 world_from_camera;
  bool rotated = false;  // world_from_camera is not the identity

  // Bilinear radiance seen by the probe along world direction w.
  Rgb lookup(const SphereMap& map, const Vec3& w) const {
    return map.lookup(image, rotated ? world_from_camera.transposed() * w : w);
  }
  // World direction of pixel (c, r).
  Vec3 pixel_direction(const SphereMap& map, int c, int r) const {
    Vec3 d = map.pixel_direction(c, r);
    return rotated ? world_from_camera * d : d;
  }
};

struct CapturePlane {
  Vec3 origin;            // centroid of the positions
  Vec3 normal{0, 0, 1};   // oriented towards +Z
  Vec3 e1{1, 0, 0}, e2{0, 1, 0};
  bool degenerate = true; // fewer than 3 non-collinear probes: normal defaulted to +Z

  Vec2 to_plane(const Vec3& p) const { return {dot(p - origin, e1), dot(p - origin, e2)}; }
  Vec3 from_plane(const Vec2& q, double height = 0) const {
    return origin + e1 * q.x + e2 * q.y + normal * height;
  }
  // Where the line x + t w (t of either sign) meets the plane lifted by `height` along the normal;
  // false when the line is (nearly) parallel to it.
  bool intersect_line(const Vec3& x, const Vec3& w, Vec2* q, double height = 0) const;
};

CapturePlane fit_capture_plane(const std::vector<Vec3>& positions);

// The bytes of `probes` probes of width x height as half-float RGB (the raw data measure).
inline size_t half_rgb_bytes(size_t probes, int width, int height) {
  return probes * static_cast<size_t>(width) * height * 3 * 2;
}

struct Capture {
  Manifest manifest;
  SphereMap map;  // projection and size shared by all probes
  std::vector<Probe> probes;
  CapturePlane plane;

  int width() const { return map.width(); }
  int height() const { return map.height(); }
  const Probe* find(const std::string& id) const;
  size_t raw_bytes() const;  // bytes of the decoded images as half-float RGB (the raw data measure)
};

struct CaptureLoadOptions {
  bool load_images = true;
  // Bracketed manifests (capture/hdr_merge.h) are merged on load: reuse this camera response (JSON)
  // instead of recovering one, and the Debevec-Malik smoothness weight when recovering.
  std::filesystem::path response;
  double smoothness = 50;
  // Decode each probe once into an unlinked scratch file in spill_dir and read it from there
  // (core/probe_spill.h: memory holds the probes being worked on, not the capture).
  bool spill = false;
  std::filesystem::path spill_dir;
};

// Whether the probes' pixels are in a scratch file (CaptureLoadOptions::spill).
bool probes_spilled(const Capture& cap);
// Every spilled probe gives its pages back (ProbeImage::release_pages); nothing for probes in memory.
void release_probe_pages(const Capture& cap);

// Loads and validates a capture (images decoded in parallel). Throws pf::Error naming the file.
Capture load_capture(const std::filesystem::path& manifest_path, const CaptureLoadOptions& opts = {});
// Builds from an already parsed manifest; bracketed probes are merged to HDR (capture/hdr_merge.h).
Capture load_capture(const Manifest& manifest, const CaptureLoadOptions& opts = {});
// The capture's Capture::raw_bytes() from the manifest and its first probe's header alone.
size_t estimate_raw_bytes(const Manifest& manifest);
// Builds from probes already in memory (synthetic data, tests, HDR merge output).
Capture make_capture(Manifest manifest, std::vector<ProbeImage> images);
Capture make_capture(Manifest manifest, std::vector<Image> images);

}  // namespace pf
