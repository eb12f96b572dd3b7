#include "field/probe_fields.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace pf {
int centre_probe_index(const Capture& cap) {
  int best = 0;
  double bd = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < cap.probes.size(); ++i) {
    double d = length_squared(cap.probes[i].position - cap.plane.origin);
    if (d < bd - 1e-12) bd = d, best = static_cast<int>(i);
  }
  return best;
}

TriangleLocator triangulate_probes(const Capture& cap) {
  std::vector<Vec2> pts;
  for (const auto& p : cap.probes) pts.push_back(cap.plane.to_plane(p.position));
  if (cap.plane.degenerate) return {};
  auto tris = delaunay_triangulate(pts);
  return TriangleLocator(std::move(pts), std::move(tris));
}

NearestProbeIndex index_probes(const Capture& cap) {
  std::vector<Vec2> pts;
  for (const auto& p : cap.probes) pts.push_back(cap.plane.to_plane(p.position));
  return NearestProbeIndex(std::move(pts));
}

void CaptureField::build_sampler(const std::vector<const Probe*>& probes) {
  const Capture& cap = *capture_;
  // The sampling grid matches the probes' angular resolution (equirect 2H x H), capped for memory.
  int h = cap.map.projection() == Projection::Equirect ? cap.height() : cap.width() / 2;
  h = std::clamp(h, 16, 1024);
  sampler_ = EnvironmentSampler(2 * h, h, [&](const Vec3& w) {
    double m = 0;
    for (const Probe* p : probes) m = std::max(m, static_cast<double>(luminance(p->lookup(cap.map, w))));
    return m;
  });
  local_.clear();
  if (probes.size() < 2) return;
  // Per-probe tables at a coarser resolution: memory grows with the probe count.
  const int hl = std::min(h, 128);
  local_.resize(cap.probes.size());
  for (size_t i = 0; i < cap.probes.size(); ++i) {
    const Probe& p = cap.probes[i];
    local_[i] = EnvironmentSampler(2 * hl, hl, [&](const Vec3& w) { return static_cast<double>(luminance(p.lookup(cap.map, w))); });
  }
  local_tris_ = triangulate_probes(cap);
  local_index_ = index_probes(cap);
}

CaptureField::LocalWeights CaptureField::local_weights(const Vec3& x) const {
  LocalWeights lw;
  Vec2 q = capture_->plane.to_plane(x);
  if (auto hit = local_tris_.locate(q)) {
    const Triangle& t = local_tris_.triangles()[hit->triangle];
    double b[3] = {hit->b0, hit->b1, hit->b2};
    for (int k = 0; k < 3; ++k) lw.probe[k] = t[k], lw.weight[k] = std::clamp(b[k], 0.0, 1.0);
    double sum = lw.weight[0] + lw.weight[1] + lw.weight[2];
    for (double& w : lw.weight) w /= sum;
  } else {
    lw.probe[0] = local_index_.nearest(q);
    lw.weight[0] = 1;
  }
  return lw;
}

std::optional<LightSample> CaptureField::Sample(const Vec3& x, const Vec3& n, Vec2 u) const {
  Vec3 w;
  if (!local_.empty() && u.x < kLocalFraction) {
    // Reuse u.x: first to pick the component, then the vertex, then as the sample itself.
    double v = u.x / kLocalFraction;
    LocalWeights lw = local_weights(x);
    int k = 0;
    double acc = lw.weight[0];
    while (k < 2 && v >= acc && lw.probe[k + 1] >= 0) acc += lw.weight[++k];
    double lo = acc - lw.weight[k];
    v = lw.weight[k] > 0 ? std::clamp((v - lo) / lw.weight[k], 0.0, std::nextafter(1.0, 0.0)) : 0.0;
    w = local_[lw.probe[k]].sample(Vec2(v, u.y), nullptr);
  } else {
    double v = local_.empty() ? u.x : (u.x - kLocalFraction) / (1 - kLocalFraction);
    w = sampler_.sample(Vec2(std::min(v, std::nextafter(1.0, 0.0)), u.y), nullptr);
  }
  double pdf = Pdf(x, n, w);
  if (!(pdf > 0)) return std::nullopt;
  return LightSample{w, Li(x, w), pdf};
}

double CaptureField::Pdf(const Vec3& x, const Vec3&, const Vec3& w) const {
  if (local_.empty()) return sampler_.pdf(w);
  LocalWeights lw = local_weights(x);
  double local = 0;
  for (int k = 0; k < 3; ++k)
    if (lw.probe[k] >= 0 && lw.weight[k] > 0) local += lw.weight[k] * local_[lw.probe[k]].pdf(w);
  return kLocalFraction * local + (1 - kLocalFraction) * sampler_.pdf(w);
}

SingleProbeField::SingleProbeField(std::shared_ptr<const Capture> capture, const std::string& probe_id)
    : CaptureField(std::move(capture)) {
  const Capture& cap = *capture_;
  if (probe_id.empty()) {
    probe_ = &cap.probes[centre_probe_index(cap)];
  } else {
    probe_ = cap.find(probe_id);
    if (!probe_) throw Error(cap.manifest.path.string() + ": no probe with id \"" + probe_id + "\"");
  }
  build_sampler({probe_});
}

Rgb SingleProbeField::Li(const Vec3&, const Vec3& w) const { return probe_->lookup(capture_->map, w); }

NearestProbeField::NearestProbeField(std::shared_ptr<const Capture> capture)
    : CaptureField(std::move(capture)), index_(index_probes(*capture_)) {
  std::vector<const Probe*> all;
  for (const auto& p : capture_->probes) all.push_back(&p);
  build_sampler(all);
}

int NearestProbeField::probe_for(const Vec3& x, const Vec3& w) const {
  Vec2 q;
  if (!capture_->plane.intersect_line(x, w, &q)) q = capture_->plane.to_plane(x);
  return index_.nearest(q);
}

Rgb NearestProbeField::Li(const Vec3& x, const Vec3& w) const {
  return capture_->probes[probe_for(x, w)].lookup(capture_->map, w);
}

UniformLightField::UniformLightField(std::shared_ptr<const Capture> capture)
    : CaptureField(std::move(capture)), locator_(triangulate_probes(*capture_)),
      index_(index_probes(*capture_)) {
  std::vector<const Probe*> all;
  for (const auto& p : capture_->probes) {
    all.push_back(&p);
    images_.push_back(&p.image);
  }
  build_sampler(all);
}

Rgb UniformLightField::interpolate(const Capture& cap, const TriangleLocator& loc,
                                   const NearestProbeIndex& idx, const std::vector<const ProbeImage*>& images,
                                   const Vec3& x, const Vec3& w) {
  auto read = [&](int i) {
    const Probe& p = cap.probes[i];
    return cap.map.lookup(*images[i], p.rotated ? p.world_from_camera.transposed() * w : w);
  };
  Vec2 q;
  if (!cap.plane.intersect_line(x, w, &q)) return read(idx.nearest(cap.plane.to_plane(x)));
  if (auto hit = loc.locate(q)) {
    const Triangle& t = loc.triangles()[hit->triangle];
    return read(t[0]) * static_cast<float>(hit->b0) + read(t[1]) * static_cast<float>(hit->b1) +
           read(t[2]) * static_cast<float>(hit->b2);
  }
  return read(idx.nearest(q));
}

Rgb UniformLightField::Li(const Vec3& x, const Vec3& w) const {
  return interpolate(*capture_, locator_, index_, images_, x, w);
}

}  // namespace pf
