// probefield build MANIFEST.json -o FIELD.pfield [--threads N] [--direct-threshold Y]
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>

#include "capture/capture.h"
#include "cli/command.h"
#include "core/error.h"
#include "field/field_builder.h"

namespace pf::cli {
namespace {
namespace fs = std::filesystem;

struct BuildArgs {
  std::string manifest, out;
  int threads = 0;
  double threshold = 0;
  double radius = 0.5, tolerance = 0.02;
  bool no_indirect = false, point_samples = false, no_occluders = false, cross_validate_all = false;
  int texture_width = 0;
  int feature_probes = -1;  // -1: the library's default
  double resident_mb = 1024;
  std::string scratch;
};

// Every stage in the order it runs (issue 10, #14), the rest being the .pfield's writing and the
// summary's own work, then the process's peak resident memory.
void print_stages(const FieldBuildResult& res, double t_load, double t_build, bool occluders) {
  std::string stages = fmt::format("load {:.2f} s, split+direct {:.2f} s", t_load, res.seconds_direct);
  double staged = res.seconds_direct + res.seconds_occluders + res.seconds_fill;
  if (occluders) stages += fmt::format(", occluders {:.2f} s", res.seconds_occluders);
  if (res.indirect) {
    const auto& r = res.indirect->report;
    stages += fmt::format(", features {:.2f} s, stereo {:.2f} s, mesh {:.2f} s, texture {:.2f} s", r.seconds_features,
                          r.seconds_stereo, r.seconds_mesh, r.seconds_texture);
    staged += r.seconds_features + r.seconds_stereo + r.seconds_mesh + r.seconds_texture;
  } else {
    stages += fmt::format(", indirect fill {:.2f} s", res.seconds_fill);
  }
  const double rest = t_build - staged;  // also the indirect part's mask growing and serialising
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  fmt::print("stages      {}, writing and the rest {:.2f} s; total {:.2f} s; peak RSS {:.0f} MB\n", stages,
             std::max(0.0, rest), t_load + t_build, ru.ru_maxrss / 1024.0);
}

// The occluder stage's lines of the summary: a line per swept cluster, and cue (a)'s statistics.
void print_occluders(const FieldBuildResult& res, const Capture& cap) {
  const auto& layers = res.occluder_report.value("layers", nlohmann::json::array());
  int kept = 0;
  for (const auto& l : layers) kept += l.value("layer", false);
  fmt::print("occluders   {} layer(s) over {} cluster(s) swept, {} bytes = {:.3f}% of the raw probe bytes, {:.3f} s\n",
             kept, layers.size(), res.occluder_bytes, 100.0 * res.occluder_bytes / std::max<size_t>(1, cap.raw_bytes()),
             res.seconds_occluders);
  for (const auto& l : layers)
    if (!l.contains("nx") && l.contains("cross_validation"))
      fmt::print("            cluster {}: height {:.4g}, no layer (the cross-validation did not accept one)\n",
                 l.value("cluster", -1), l.value("height", 0.0));
    else
      fmt::print("            cluster {}: height {:.4g}, consensus {:.3f}, {}x{} cells of {:.3g}, {} opaque{}\n",
                 l.value("cluster", -1), l.value("height", 0.0), l.value("consensus", 0.0), l.value("nx", 0),
                 l.value("ny", 0), l.value("cell", 0.0), l.value("opaque_cells", 0),
                 l.value("layer", false) ? "" : l.value("opaque_cells", 0) >= 4 ? " (no layer)" : " (no layer: nothing opaque)");
  for (const auto& l : layers)
    if (l.contains("cross_validation")) {
      const auto& cv = l["cross_validation"];
      fmt::print("            cluster {}: cue (a) alone, cross-validated height: error {:.4g} against {:.4g} without a "
                 "layer ({:.3f}x), paired t {:.3g} (at least {:.3g}){}\n",
                 l.value("cluster", -1), cv.value("error", 0.0), cv.value("no_layer_error", 0.0), cv.value("ratio", 0.0),
                 cv.value("paired_t", 0.0), cv.value("min_paired_t", 0.0),
                 cv.value("accepted", false) ? "" : " (not accepted)");
    }
  for (const auto& l : layers)
    if (l.contains("cross_validation_any")) {
      const auto& cv = l["cross_validation_any"];
      fmt::print("            cluster {}: --occluder-null-stats: cue (a) alone would give height {:.4g}, error {:.4g} "
                 "against {:.4g} without a layer ({:.3f}x), paired t {:.3g}\n",
                 l.value("cluster", -1), cv.value("height", 0.0), cv.value("error", 0.0), cv.value("no_layer_error", 0.0),
                 cv.value("ratio", 0.0), cv.value("paired_t", 0.0));
    }
}

// The capture, in memory or decoded into a scratch file (--resident-probes, --scratch); *raw is its
// size as halves.
Capture load_for_build(const BuildArgs& a, CaptureLoadOptions* lo, size_t* raw) {
  const Manifest manifest = load_manifest(a.manifest, ManifestKind::Capture);
  *raw = estimate_raw_bytes(manifest);
  lo->spill = static_cast<double>(*raw) > a.resident_mb * (1 << 20);
  lo->spill_dir = !a.scratch.empty() ? fs::path(a.scratch) : fs::absolute(fs::path(a.out)).parent_path();
  return load_capture(manifest, *lo);
}

int run_build(const BuildArgs& a) {
  if (a.out.empty()) throw Error("build: give -o FIELD.pfield");
  if (fs::path(a.out).extension() != ".pfield") throw Error("build: the output must end in .pfield: " + a.out);
  std::unique_ptr<tbb::global_control> gc;
  if (a.threads > 0) gc = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, a.threads);
  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  CaptureLoadOptions lo;
  size_t raw = 0;
  Capture cap = load_for_build(a, &lo, &raw);
  double t_load = std::chrono::duration<double>(Clock::now() - t0).count();
  FieldBuildOptions opt;
  if (a.threshold > 0) opt.direct.split.threshold = a.threshold;
  opt.direct.structure.radius_pixels = a.radius;
  opt.direct.structure.decimation_tolerance = a.tolerance;
  if (a.point_samples) opt.direct.sample_projection = 0;
  opt.indirect = !a.no_indirect;
  opt.occluders = !a.no_occluders;
  opt.occluder_options.cross_validate_every_cluster = a.cross_validate_all;
  if (a.texture_width > 0)
    opt.indirect_options.texture.width = a.texture_width, opt.indirect_options.texture.height = a.texture_width / 2;
  if (a.feature_probes >= 0) opt.indirect_options.max_feature_probes = a.feature_probes;
  auto t1 = Clock::now();
  FieldBuildResult res = build_field(cap, a.out, opt);
  const double t_build = std::chrono::duration<double>(Clock::now() - t1).count();
  const DirectBuildResult& b = res.direct;
  const std::optional<IndirectLight>& ind = res.indirect;
  const double t_direct = res.seconds_direct, t_fill = res.seconds_fill, t_indirect = res.seconds_indirect;
  const size_t bytes = res.file_bytes, dbytes = res.direct_bytes, ibytes = res.indirect_bytes;
  const auto& h = b.split.histogram;
  if (b.split.threshold_overridden)
    spdlog::info("direct threshold: luminance {:.4g} (--direct-threshold)", b.split.threshold);
  else if (h.trough >= 0)
    spdlog::info("direct threshold: luminance {:.4g} (histogram crest at {:.4g}, trough at {:.4g}, direct crest at {:.4g})",
                 b.split.threshold, std::pow(10.0, h.bin_centre(h.crest)), std::pow(10.0, h.bin_centre(h.trough)),
                 std::pow(10.0, h.bin_centre(h.second_crest)));
  if (!b.split.has_direct || b.direct.empty())
    spdlog::warn("{}: no direct light found (the histogram has no second crest{}): wrote the indirect part only",
                 a.manifest, b.split.threshold_overridden ? " above the given threshold" : "");
  fmt::print(stderr, "timing      load+decode {:.3f} s", t_load);
  for (const auto& t : b.times) fmt::print(stderr, ", {} {:.3f} s", t.name, t.seconds);
  fmt::print(stderr, ", indirect fill {:.3f} s\n", t_fill);
  fmt::print("field       {}\n", a.out);
  fmt::print("capture     {} ({} probes {}x{})\n", a.manifest, cap.probes.size(), cap.width(), cap.height());
  if (probes_spilled(cap))
    fmt::print("probes      {} MB as halves, over --resident-probes {:.0f} MB: decoded once into an unlinked scratch "
               "file in {}, read from there\n",
               raw >> 20, a.resident_mb, lo.spill_dir.string());
  fmt::print("threshold   luminance {:.4g}{}\n", b.split.threshold, b.split.threshold_overridden ? " (given)" : "");
  fmt::print("direct      {} rays in {} blobs, {} placed on virtual planes\n", b.direct_rays, b.blobs, b.rays_used);
  fmt::print("dropped     {} blobs, {} rays, {:.2f}% of the direct power back to the indirect part (too few probes, "
             "near the horizon, or explained by no cluster)\n",
             b.dropped_blobs.size(), b.dropped_rays, 100.0 * dropped_share(b));
  fmt::print("clusters    {}\n", b.direct.clusters().size());
  fmt::print("points      {} (before decimation {})\n", b.direct.point_count(), b.points_before_decimation);
  fmt::print("bytes       {} file, {} direct part = {:.3f}% of the raw probe bytes ({})\n", bytes, dbytes,
             100.0 * dbytes / std::max<size_t>(1, cap.raw_bytes()), cap.raw_bytes());
  if (a.no_occluders) fmt::print("occluders   none (--no-occluders)\n");
  else print_occluders(res, cap);
  if (ind) {
    const auto& r = ind->report;
    fmt::print("indirect    {} mesh: {}; {} vertices, {} triangles, texture {}x{}\n", mesh_kind_name(ind->kind()),
               ind->mesh_report(), ind->mesh().vertices.size(), ind->mesh().triangles.size(), ind->texture().width,
               ind->texture().height);
    fmt::print("stereo      {} features, {} probe pairs, {} pair matches, {} tracks, {} points{}\n", r.stereo.features,
               r.stereo.pairs, r.stereo.pair_matches, r.stereo.tracks, r.stereo.points,
               r.excluded_points ? fmt::format(" ({} on the occluders left out of the mesh)", r.excluded_points) : "");
    if (ind->is_fallback()) spdlog::warn("indirect part: {}", ind->mesh_report());
    fmt::print("bytes       indirect part {} = {:.3f}% of the raw probe bytes; whole file {:.3f}%\n", ibytes,
               100.0 * ibytes / std::max<size_t>(1, cap.raw_bytes()), 100.0 * bytes / std::max<size_t>(1, cap.raw_bytes()));
    fmt::print("time        indirect part {:.3f} s (features {:.3f}, stereo {:.3f}, mesh {:.3f}, texture {:.3f})\n",
               t_indirect, r.seconds_features, r.seconds_stereo, r.seconds_mesh, r.seconds_texture);
  } else {
    fmt::print("indirect    none (--no-indirect): the field's indirect part is the uniform field over the capture\n");
  }
  fmt::print("time        direct part {:.3f} s, probe decode {:.3f} s (ratio {:.2f})\n", t_direct, t_load,
             t_direct / std::max(1e-9, t_load));
  print_stages(res, t_load, t_build, !a.no_occluders);
  return 0;
}

Registrar register_build("build", "build a non-uniform field (.pfield) from a capture: direct light clustered on virtual planes",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<BuildArgs>();
                sub.add_option("manifest", a->manifest, "capture manifest (.json)")->required();
                sub.add_option("-o,--output", a->out, "output field (.pfield)")->required();
                sub.add_option("--threads", a->threads, "worker threads (default: all cores)")->check(CLI::PositiveNumber);
                sub.add_option("--direct-threshold", a->threshold,
                               "luminance above which a pixel is direct light (default: from the energy histogram)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--point-radius", a->radius,
                               "representative-point neighbourhood radius, in probe-pixel footprints (default 0.5)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--decimation-tolerance", a->tolerance,
                               "drop a point when resampling without it changes radiance by less than this fraction "
                               "of the cluster's brightest (default 0.02; 0 keeps every point)")
                    ->check(CLI::NonNegativeNumber);
                sub.add_flag("--point-samples", a->point_samples,
                             "the paper's directional samples (the pixel that looks at each point) instead of the "
                             "power-keeping projection of every probe's pixels");
                sub.add_flag("--no-indirect", a->no_indirect,
                             "skip the bounding mesh (the indirect part is then the uniform field over the capture)");
                sub.add_flag("--no-occluders", a->no_occluders,
                             "no occluder layers (issue 12): shadows interpolated between probes, as before");
                sub.add_flag("--occluder-null-stats", a->cross_validate_all,
                             "also run cue (a)'s cross-validated sweep on every swept cluster, whatever its cues, and "
                             "print its paired t (its null distribution on scenes without occluders; the field is the "
                             "same)");
                sub.add_option("--texture-width", a->texture_width,
                               "width of the indirect part's HDR texture (height = width / 2; default: the probes')")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--feature-probes", a->feature_probes,
                               "probes whose features the indirect part's stereo matches, spread over the capture "
                               "(0: every probe)")
                    ->check(CLI::NonNegativeNumber);
                sub.add_option("--resident-probes", a->resident_mb,
                               "MB of probes (their size as half-float RGB) held in memory; a larger capture is "
                               "decoded once into an unlinked scratch file and each stage reads its probes from "
                               "there (default 1024; 0: always)")
                    ->check(CLI::NonNegativeNumber);
                sub.add_option("--scratch", a->scratch,
                               "directory of that scratch file, on a disk (default: the output's directory)");
                return [a] { return run_build(*a); };
              });

}  // namespace
}  // namespace pf::cli
