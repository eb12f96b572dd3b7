#pragma once
// The classical baselines the paper compares against, all reading probe pixels directly:
//  - SingleProbeField: one probe as distant lighting (image based lighting).
//  - NearestProbeField: the probe nearest to where the ray's line crosses the capture plane.
//  - UniformLightField: Unger et al. 2003's incident light field: the line x + t w crosses the
//    capture plane at q; the radiance in direction w is interpolated piecewise-linearly over the
//    Delaunay triangulation of the probe positions around q.
#include <memory>
#include <string>
#include <vector>

#include "capture/capture.h"
#include "core/delaunay.h"
#include "core/nearest_probe_index.h"
#include "field/environment_sampler.h"
#include "field/illumination_field.h"

namespace pf {

// Shared by the fields that read a capture: owns it (shared, so several fields reuse one load).
class CaptureField : public IlluminationField {
 public:
  explicit CaptureField(std::shared_ptr<const Capture> capture) : capture_(std::move(capture)) {}
  const Capture& capture() const { return *capture_; }
  std::optional<LightSample> Sample(const Vec3& x, const Vec3& n, Vec2 u) const override;
  double Pdf(const Vec3& x, const Vec3& n, const Vec3& w) const override;

 protected:
  // The importance distribution, a mixture that depends on x only through weights, so that Pdf
  // stays exact: with probability kLocalFraction the distribution of one probe around x's
  // projection on the capture plane (chosen by its barycentric weight), else the global table of
  // the largest luminance any probe sees in each direction. Near lights sweep across the global
  // table as the viewpoint moves; the local part keeps samples on where the light is from here.
  void build_sampler(const std::vector<const Probe*>& probes);
  struct LocalWeights {
    int probe[3] = {-1, -1, -1};
    double weight[3] = {0, 0, 0};
  };
  LocalWeights local_weights(const Vec3& x) const;
  static constexpr double kLocalFraction = 0.6;
  std::shared_ptr<const Capture> capture_;
  EnvironmentSampler sampler_;
  std::vector<EnvironmentSampler> local_;
  TriangleLocator local_tris_;
  NearestProbeIndex local_index_;
};

class SingleProbeField final : public CaptureField {
 public:
  // probe_id empty: the probe nearest the capture centroid.
  SingleProbeField(std::shared_ptr<const Capture> capture, const std::string& probe_id = "");
  Rgb Li(const Vec3& x, const Vec3& w) const override;
  using IlluminationField::Li;
  std::string name() const override { return "single"; }
  const Probe& probe() const { return *probe_; }

 private:
  const Probe* probe_;
};

class NearestProbeField final : public CaptureField {
 public:
  explicit NearestProbeField(std::shared_ptr<const Capture> capture);
  Rgb Li(const Vec3& x, const Vec3& w) const override;
  using IlluminationField::Li;
  std::string name() const override { return "nearest"; }
  // Index of the probe the field reads for the line x + t w.
  int probe_for(const Vec3& x, const Vec3& w) const;

 private:
  NearestProbeIndex index_;
};

class UniformLightField final : public CaptureField {
 public:
  explicit UniformLightField(std::shared_ptr<const Capture> capture);
  Rgb Li(const Vec3& x, const Vec3& w) const override;
  using IlluminationField::Li;
  std::string name() const override { return "uniform"; }
  const TriangleLocator& triangulation() const { return locator_; }

  // Radiance interpolated from an arbitrary per-probe image set of the same layout (used to build
  // the uniform field over another set of images, e.g. the probes' indirect parts).
  static Rgb interpolate(const Capture& cap, const TriangleLocator& loc, const NearestProbeIndex& idx,
                         const std::vector<const ProbeImage*>& images, const Vec3& x, const Vec3& w);

 private:
  TriangleLocator locator_;
  NearestProbeIndex index_;
  std::vector<const ProbeImage*> images_;
};

// The index of the probe nearest to the capture centroid.
int centre_probe_index(const Capture& cap);
// Triangulation of the probes' plane coordinates (empty when fewer than 3 non-collinear probes).
TriangleLocator triangulate_probes(const Capture& cap);
NearestProbeIndex index_probes(const Capture& cap);

}  // namespace pf
