#pragma once
// The path tracer. Light reaches a path two ways: emissive triangles of the scene (the scene's light
// list, sampled by power) and, for rays that leave the scene, the illumination field (Li(x, w), sampled
// with its Sample/Pdf). Each is importance-sampled by next-event estimation and combined with BSDF
// sampling by multiple importance sampling (power heuristic), pbrt-v4 style. Every pixel draws its
// random numbers from its own PCG32 stream (seed, image id, pixel), so the image does not depend on
// the thread count or the tile order.
#include <cstdint>
#include <string>
#include "core/image.h"
#include "core/rng.h"
#include "field/illumination_field.h"
#include "render/camera.h"
#include "render/scene.h"

namespace pf {
class Progress;
}

namespace pf::render {

struct RenderOptions {
  int spp = 16;
  // Scattering events after the first hit, as Cycles' max_bounces: 0 is direct light only.
  int max_depth = 4;
  // Drop paths that reach a light through a perfect mirror (or smooth glass) after a diffuse bounce,
  // as renders with caustics disabled do.
  bool no_caustics = false;
  uint64_t seed = 0;
};

class PathTracer {
 public:
  // field may be null: rays that leave the scene then carry nothing.
  PathTracer(const Scene& scene, const IlluminationField* field, RenderOptions opts);

  // Radiance arriving at ray.o from direction -ray.d (i.e. seen along ray.d).
  Rgb Li(const Ray& ray, Rng& rng) const;
  // Radiance leaving a surface point p (normal n, material m) towards wo: what a camera would see on
  // a surface that is not in the scene (the white board of a capture).
  Rgb Lo(const Vec3& p, const Vec3& n, const Material& m, const Vec3& wo, Rng& rng) const;

  // Renders a camera: each pixel the mean of spp samples jittered over the pixel's area (stratified
  // when spp is a square). image_id separates the random streams of several images with one seed.
  Image render(const Camera& camera, uint64_t image_id = 0, Progress* progress = nullptr) const;

  const RenderOptions& options() const { return opts_; }

 private:
  Rgb trace(Ray ray, const Hit* first, Rng& rng) const;
  Vec3 offset(const Vec3& p, const Vec3& ng, const Vec3& dir) const;

  const Scene& scene_;
  const IlluminationField* field_;
  RenderOptions opts_;
};

// The jittered position of sample i of n within a unit pixel (stratified on a k x k grid for the
// first k^2 samples, uniform for the rest).
Vec2 pixel_sample(int i, int n, Rng& rng);

}  // namespace pf::render
