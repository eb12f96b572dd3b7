#include "direct/direct_builder.h"

#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "core/progress.h"
#include "direct/sample_projection.h"

namespace pf {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
}  // namespace

double dropped_share(const DirectBuildResult& r) {
  const double all = luminance(r.direct_power);
  return all > 0 ? luminance(r.dropped_power) / all : 0.0;
}

DirectBuildResult build_direct(const Capture& cap, const DirectBuildOptions& opt) {
  DirectBuildResult res;
  auto t0 = Clock::now();
  SplitOptions split = opt.split;
  split.progress = opt.progress;
  res.split = split_direct_indirect(cap, split);
  res.times.push_back({"split", since(t0)});
  res.direct_rays = res.split.direct_pixels;
  std::vector<Vec2> probe_xy;
  for (const auto& p : cap.probes) probe_xy.push_back(cap.plane.to_plane(p.position));
  res.used_masks.assign(cap.probes.size(), {});
  if (!res.split.has_direct) {
    res.direct = DirectLight(cap.plane, probe_xy, {});
    return res;
  }
  t0 = Clock::now();
  DirectRays rays = extract_direct_rays(cap, res.split);
  // The rays are all the direct part reads of the masks: one byte a probe pixel, released here.
  PixelMasks().swap(res.split.masks);
  res.blobs = rays.blobs.size();
  res.times.push_back({"rays+blobs", since(t0)});
  t0 = Clock::now();
  ClusteringResult cl = cluster_direct_rays(cap, rays, opt.cluster, opt.progress);
  res.times.push_back({"clustering+heights", since(t0)});
  for (const auto& blob : rays.blobs) res.direct_power += blob.power;
  for (int b : cl.rejected_blobs) {
    res.dropped_blobs.push_back({rays.blobs[b].probe, rays.blobs[b].seed_pixel});
    res.dropped_rays += static_cast<int64_t>(rays.blobs[b].count);
    res.dropped_power += rays.blobs[b].power;
  }
  std::sort(res.dropped_blobs.begin(), res.dropped_blobs.end());
  t0 = Clock::now();
  PixelLabels labels = label_pixels(cap, rays, cl.clusters);
  std::vector<DirectCluster> clusters(cl.clusters.size());
  std::vector<StructureStats> stats(cl.clusters.size());
  {
    Progress bar("structure", static_cast<int64_t>(cl.clusters.size()), opt.progress);
    tbb::parallel_for(size_t(0), cl.clusters.size(), [&](size_t c) {
      clusters[c] = build_cluster_structure(cap, rays, cl.clusters[c], static_cast<int>(c), labels, opt.structure, &stats[c]);
      if (opt.sample_projection > 0)
        project_samples(cap, labels, static_cast<int>(c), clusters[c].frame, clusters[c].points, &clusters[c].samples,
                        opt.sample_projection);
      bar.advance();
    });
    bar.done();
  }
  for (const auto& s : stats) res.points_before_decimation += s.points_before_decimation, res.points += s.points_after;
  for (const auto& c : cl.clusters) res.rays_used += c.rays;
  res.times.push_back({"points+samples+decimation", since(t0)});
  t0 = Clock::now();
  res.direct = DirectLight(cap.plane, probe_xy, std::move(clusters));
  for (size_t i = 0; i < cap.probes.size(); ++i) {
    if (labels.per_probe[i].empty()) continue;
    auto& m = res.used_masks[i];
    m.assign(cap.probes[i].image.size(), false);
    for (auto [pix, c] : labels.per_probe[i]) m[pix] = true;
  }
  res.times.push_back({"triangulation", since(t0)});
  if (!cl.rejected_blobs.empty())
    spdlog::info("{} direct blobs ({} of {} direct rays, {:.2f}% of the direct power) were not placed on a virtual "
                 "plane (seen by too few probes, near the horizon, or explained by no cluster): kept in the "
                 "indirect part",
                 cl.rejected_blobs.size(), res.dropped_rays, res.direct_rays, 100.0 * dropped_share(res));
  return res;
}

PixelMasks used_direct_masks(const Capture& cap, double threshold,
                             const std::vector<std::pair<int, int>>& dropped) {
  SplitOptions so;
  so.threshold = threshold;
  so.progress = true;
  SplitResult s = split_direct_indirect(cap, so);
  std::set<std::pair<int, int>> drop(dropped.begin(), dropped.end());
  const bool wrap = cap.map.projection() == Projection::Equirect;
  tbb::parallel_for(size_t(0), cap.probes.size(), [&](size_t i) {
    auto& m = s.masks[i];
    if (std::find(m.begin(), m.end(), true) == m.end()) return;
    std::vector<int> labels;
    int n = label_components(to_byte_mask(m), cap.width(), cap.height(), wrap, &labels);
    std::vector<int> seed(n, -1);
    for (int k = 0; k < static_cast<int>(labels.size()); ++k)
      if (labels[k] >= 0 && seed[labels[k]] < 0) seed[labels[k]] = k;
    std::vector<char> dropped_c(n, 0);
    for (int c = 0; c < n; ++c) dropped_c[c] = drop.count({static_cast<int>(i), seed[c]}) ? 1 : 0;
    for (size_t k = 0; k < m.size(); ++k)
      if (labels[k] >= 0 && dropped_c[labels[k]]) m[k] = false;
  });
  return std::move(s.masks);
}

}  // namespace pf
