// probefield merge MANIFEST -o DIR: bracketed LDR exposures -> HDR probes (EXR) + DIR/manifest.json.
#include <algorithm>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <filesystem>

#include "capture/hdr_merge.h"
#include "cli/command.h"
#include "core/error.h"
#include "io/image_io.h"
#include "io/manifest.h"

namespace pf::cli {
namespace {
namespace fs = std::filesystem;

struct MergeArgs {
  std::string manifest, out_dir, response, save_response;
  double smoothness = 50;
  int samples = 2000;
  std::string solver = "debevec-malik";
  std::string weights = "noise";
  double gain = 0, read_noise = -1;
  int robertson = 6;
};

int run_merge(const MergeArgs& a) {
  Manifest m = load_manifest(a.manifest, ManifestKind::Capture);
  MergeOptions mo;
  mo.response_file = a.response;
  mo.response.smoothness = a.smoothness;
  mo.response.samples = a.samples;
  mo.response.gain = a.gain;
  mo.response.read_noise = a.read_noise;
  mo.response.robertson_iterations = a.robertson;
  mo.opencv_solver = a.solver == "opencv";
  mo.weighting = a.weights == "hat" ? MergeWeighting::hat
                 : a.weights == "hat-exposure" ? MergeWeighting::hat_exposure
                                               : MergeWeighting::noise;
  MergeReport rep;
  // Everything is decoded and merged before the first file is written: bad input leaves no output.
  Capture cap = merge_bracketed_capture(m, mo, &rep);

  const fs::path dir(a.out_dir);
  fs::create_directories(dir / "probes");
  Manifest out = m;
  out.path = dir / "manifest.json";
  std::vector<fs::path> files(cap.probes.size());
  for (size_t i = 0; i < cap.probes.size(); ++i) {
    files[i] = dir / "probes" / (cap.probes[i].id + ".exr");
    out.probes[i].image = fs::absolute(files[i]);
    out.probes[i].brackets.clear();
  }
  tbb::parallel_for(size_t(0), cap.probes.size(), [&](size_t i) {
    const Probe& p = cap.probes[i];
    // DateTime from the first bracket (the shot), never the clock: the same brackets and response give
    // the same bytes (merge --response R on R's capture is byte-identical to the merge that made R).
    std::string shot;
    if (!m.probes[i].brackets.empty()) {
      const auto a = read_image_attributes(m.probes[i].brackets.front().image);
      if (auto it = a.find("DateTime"); it != a.end()) shot = it->second;
    }
    write_exr(files[i], p.image.to_image(),
              {{"DateTime", shot},
               {"probefield:id", p.id},
               {"probefield:position", std::vector<float>{float(p.position.x), float(p.position.y), float(p.position.z)}},
               {"probefield:units", m.units},
               {"probefield:projection", std::string(projection_name(m.projection))}});
  });
  save_response(rep.curve, dir / "response.json");
  if (!a.save_response.empty()) save_response(rep.curve, a.save_response);
  // The manifest last: its presence means the folder is complete.
  save_manifest(out, out.path);

  size_t saturated = 0, pixels = 0;
  double sat_power = 0, total_power = 0;
  for (const auto& s : rep.stats)
    saturated += s.saturated, pixels += s.pixels, sat_power += s.saturated_power, total_power += s.total_power;
  fmt::print("merged      {} probes {}x{} -> {}\n", cap.probes.size(), cap.width(), cap.height(), out.path.string());
  fmt::print("response    {} ({}-bit, smoothness {}){}\n", rep.recovered ? "recovered" : "reused", rep.curve.bits,
             rep.curve.smoothness, rep.recovered ? " -> " + (dir / "response.json").string() : "");
  const NoiseModel& nm = rep.curve.noise;
  if (nm.empty()) fmt::print("noise       none in the response: hat x exposure-time weights\n");
  else
    fmt::print("noise       gain {:.4g} e-/code, read noise {:.3g} codes, relative {:.3g}, code noise {:.3g} ({}; linear "
               "codes; the capture's model, the fallback of each probe's own)\n",
               nm.gain, nm.read_noise, nm.relative, nm.code_noise, nm.source);
  double g0 = 1e300, g1 = 0, c0 = 1e300, c1 = 0;
  for (const auto& m : rep.noise)
    if (!m.empty()) g0 = std::min(g0, m.gain), g1 = std::max(g1, m.gain), c0 = std::min(c0, m.code_noise), c1 = std::max(c1, m.code_noise);
  if (g1 > 0)
    fmt::print("probe noise gain {:.4g}..{:.4g} e-/code, code noise {:.3g}..{:.3g} codes (each probe's own fit)\n", g0, g1, c0, c1);
  fmt::print("saturated   {} pixels clipped in every exposure ({:.3f}%), clamped\n", saturated,
             pixels ? 100.0 * saturated / pixels : 0.0);
  if (saturated)
    fmt::print("missing     clipped pixels hold >= {:.4g} ({:.2f}% of all probes' power): a lower bound, their "
               "true power is missing\n",
               sat_power, total_power > 0 ? 100 * sat_power / total_power : 0.0);
  for (size_t i = 0; i < rep.stats.size(); ++i)
    if (rep.stats[i].saturated)
      fmt::print("  {} {}: {} pixels, >= {:.4g} power\n", m.probes[i].id, m.probes[i].brackets.front().image.string(),
                 rep.stats[i].saturated, rep.stats[i].saturated_power);
  return 0;
}

Registrar register_merge("merge", "assemble HDR probes from bracketed exposures (Debevec-Malik) and write an HDR manifest",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<MergeArgs>();
                sub.add_option("manifest", a->manifest, "bracketed capture manifest (.json)")->required();
                sub.add_option("-o,--out-dir", a->out_dir, "output folder: DIR/manifest.json, DIR/probes/<id>.exr")
                    ->required();
                sub.add_option("--response", a->response, "reuse this camera response (JSON) instead of recovering");
                sub.add_option("--save-response", a->save_response, "also write the response here");
                sub.add_option("--smoothness", a->smoothness, "Debevec-Malik smoothness weight lambda")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--samples", a->samples, "pixel locations for response recovery")
                    ->check(CLI::Range(16, 1000000));
                sub.add_option("--gain", a->gain, "sensor gain, electrons per linear code (default: estimated)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--read-noise", a->read_noise, "read noise in linear codes (default: estimated)")
                    ->check(CLI::NonNegativeNumber);
                sub.add_option("--weights", a->weights, "noise (inverse variance, default) | hat | hat-exposure")
                    ->check(CLI::IsMember({"noise", "hat", "hat-exposure"}));
                sub.add_option("--robertson", a->robertson, "Robertson refinement iterations of the response (0: off)")
                    ->check(CLI::Range(0, 100));
                sub.add_option("--solver", a->solver, "debevec-malik (ours, 8/16-bit) | opencv (8-bit)")
                    ->check(CLI::IsMember({"debevec-malik", "opencv"}));
                return [a] { return run_merge(*a); };
              });

}  // namespace
}  // namespace pf::cli
