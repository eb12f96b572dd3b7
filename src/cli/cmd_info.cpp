// probefield info SOURCE: what a capture holds.
#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "capture/capture.h"
#include "cli/command.h"
#include "core/error.h"
#include "field/field_factory.h"
#include "field/nonuniform_field.h"
#include "io/pfield.h"

namespace pf::cli {
namespace {

// A .pfield: what the file holds (chunks, the direct part's clusters) and the capture it records.
int run_pfield_info(const std::string& source) {
  PfieldReader rd(source);
  PfieldMeta meta = read_pfield_meta(rd);
  DirectLight d = read_pfield_direct(rd, meta.probes);
  fmt::print("field       {} (.pfield version {}, {} bytes)\n", source, rd.version(), rd.file_bytes());
  for (const auto& [id, n] : rd.chunk_sizes()) fmt::print("chunk       {} {} bytes\n", id, n);
  fmt::print("capture     {} ({} probes {}x{}, {}){}\n", meta.manifest.string(), meta.probes, meta.width, meta.height,
             meta.units, std::filesystem::exists(meta.manifest) ? "" : " -- missing: baselines and the indirect part need it");
  fmt::print("threshold   luminance {:.4g}\n", meta.threshold);
  fmt::print("direct      {} clusters, {} points, power {:.4g} (indirect {:.4g})\n", d.clusters().size(),
             d.point_count(), meta.direct_power, meta.indirect_power);
  fmt::print("indirect    uniform field over the capture's filled indirect pixels\n");
  return 0;
}

int run_info(const std::string& source) {
  namespace fs = std::filesystem;
  if (is_pfield_path(source)) return run_pfield_info(source);
  Capture cap = load_capture(source);
  const auto& m = cap.manifest;
  size_t file_bytes = 0;
  for (const auto& e : m.probes) {
    if (!e.image.empty()) file_bytes += fs::file_size(e.image);
    for (const auto& b : e.brackets) file_bytes += fs::file_size(b.image);  // bracketed: merged on load
  }
  Vec3 lo = cap.probes[0].position, hi = lo;
  for (const auto& p : cap.probes) lo = min(lo, p.position), hi = max(hi, p.position);
  // Spacing: the median distance from a probe to its nearest neighbour.
  std::vector<double> nn;
  for (size_t i = 0; i < cap.probes.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < cap.probes.size(); ++j)
      if (i != j) best = std::min(best, length(cap.probes[i].position - cap.probes[j].position));
    if (std::isfinite(best)) nn.push_back(best);
  }
  std::sort(nn.begin(), nn.end());
  // Dynamic range: brightest pixel over the dimmest non-zero one (luminance), over all probes.
  std::vector<double> ymax(cap.probes.size(), 0), ymin(cap.probes.size(), std::numeric_limits<double>::infinity());
  std::vector<double> ysum(cap.probes.size(), 0);
  tbb::parallel_for(size_t(0), cap.probes.size(), [&](size_t i) {
    const ProbeImage& img = cap.probes[i].image;
    for (size_t k = 0; k < img.size(); ++k) {
      double y = luminance(img[k]);
      ymax[i] = std::max(ymax[i], y);
      if (y > 0) ymin[i] = std::min(ymin[i], y);
      ysum[i] += y;
    }
  });
  double gmax = *std::max_element(ymax.begin(), ymax.end());
  double gmin = *std::min_element(ymin.begin(), ymin.end());
  const std::string& u = m.units;
  fmt::print("capture     {}\n", m.path.string());
  fmt::print("probes      {}\n", cap.probes.size());
  fmt::print("images      {} {}x{} RGB\n", projection_name(cap.map.projection()), cap.width(), cap.height());
  fmt::print("units       {} ({} mm per unit)\n", u, m.mm_per_unit);
  fmt::print("footprint   x [{:.4g}, {:.4g}]  y [{:.4g}, {:.4g}]  z [{:.4g}, {:.4g}] {}\n", lo.x, hi.x, lo.y, hi.y,
             lo.z, hi.z, u);
  fmt::print("plane       origin ({:.4g}, {:.4g}, {:.4g}) normal ({:.4f}, {:.4f}, {:.4f}){}\n", cap.plane.origin.x,
             cap.plane.origin.y, cap.plane.origin.z, cap.plane.normal.x, cap.plane.normal.y, cap.plane.normal.z,
             cap.plane.degenerate ? " (fewer than 3 non-collinear probes: +Z assumed)" : "");
  if (!nn.empty())
    fmt::print("spacing     nearest neighbour min {:.4g}, median {:.4g}, max {:.4g} {}\n", nn.front(),
               nn[nn.size() / 2], nn.back(), u);
  if (gmax > 0 && std::isfinite(gmin))
    fmt::print("range       luminance {:.4g} .. {:.4g} ({:.1f} stops)\n", gmin, gmax, std::log2(gmax / gmin));
  else
    fmt::print("range       all pixels black\n");
  fmt::print("bytes       {} on disk, {} decoded as half RGB\n", file_bytes, cap.raw_bytes());
  return 0;
}

Registrar register_info("info", "describe a capture: probes, resolution, footprint, spacing, dynamic range, bytes",
              [](CLI::App& sub) -> Runner {
                auto source = std::make_shared<std::string>();
                sub.add_option("source", *source, "capture manifest (.json) or field (.pfield)")->required();
                return [source] { return run_info(*source); };
              });

}  // namespace
}  // namespace pf::cli
