// probefield probe SOURCE --field F (--at X,Y,Z -o OUT.exr | --positions FILE --out-dir DIR)
#include <spdlog/spdlog.h>

#include <filesystem>

#include "cli/command.h"
#include "core/error.h"
#include "core/progress.h"
#include "eval/probe_prediction.h"
#include "field/field_factory.h"
#include "io/image_io.h"
#include "io/manifest.h"

namespace pf::cli {
namespace {
namespace fs = std::filesystem;

struct ProbeArgs {
  std::string source, field, probe_id, at, size, positions, out, out_dir, png;
  int spp = 0;
  uint64_t seed = 0;
  double exposure = 0;
};

Attributes probe_attributes(const std::string& id, const Vec3& p, const std::string& field,
                            const std::string& units, Projection proj) {
  return {{"probefield:id", id},
          {"probefield:position", std::vector<float>{float(p.x), float(p.y), float(p.z)}},
          {"probefield:field", field},
          {"probefield:units", units},
          {"probefield:projection", std::string(projection_name(proj))}};
}

int run_probe(const ProbeArgs& a) {
  if (a.at.empty() == a.positions.empty()) throw Error("probe: give exactly one of --at and --positions");
  if (!a.at.empty() && a.out.empty()) throw Error("probe: --at needs -o OUT.exr");
  if (!a.positions.empty() && a.out_dir.empty()) throw Error("probe: --positions needs --out-dir DIR");
  if (!a.png.empty() && a.at.empty()) throw Error("probe: --png goes with --at");
  Vec3 at;
  if (!a.at.empty()) at = parse_vec3(a.at, "--at");
  Manifest positions;
  if (!a.positions.empty()) positions = load_manifest(a.positions, ManifestKind::Positions);
  int w = 0, h = 0;
  if (!a.size.empty()) parse_size(a.size, "--size", &w, &h);

  FieldRequest req{a.field.empty() ? default_field_for(a.source) : a.field, a.probe_id};
  req.probe_images = false;  // the field reads the .pfield alone
  OpenedField of = open_field(a.source, req);
  Projection proj = of.capture ? of.capture->map.projection() : Projection::Equirect;
  if (w == 0) {
    if (of.capture) w = of.capture->width(), h = of.capture->height();
    else w = 256, h = 128;
  }
  SphereMap map(proj, w, h);
  PredictOptions opts;
  opts.spp = a.spp;
  opts.seed = a.seed;
  auto write = [&](const fs::path& path, const std::string& id, const Vec3& p, const Mat3& R) {
    Image img = predict_probe(*of.field, p, map, R, opts);
    write_exr(path, img, probe_attributes(id, p, req.field, of.units, proj));
    if (!a.png.empty()) write_png(a.png, img, a.exposure);
    spdlog::debug("wrote {}", path.string());
  };
  if (!a.at.empty()) {
    write(a.out, "probe", at, Mat3::identity());
    return 0;
  }
  Progress progress("probe", static_cast<int64_t>(positions.probes.size()));
  for (const auto& e : positions.probes) {
    write(fs::path(a.out_dir) / (e.id + ".exr"), e.id, e.position, e.world_from_camera);
    progress.advance();
  }
  return 0;
}

Registrar register_probe("probe", "predict the probe image a field gives at a position (or at every position of a file)",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<ProbeArgs>();
                sub.add_option("source", a->source, "capture manifest (.json) or field (.pfield)")->required();
                sub.add_option("--field", a->field, "single | nearest | uniform | nonuniform")
                    ->check(CLI::IsMember({"single", "nearest", "uniform", "nonuniform"}));
                sub.add_option("--probe", a->probe_id, "probe id for --field single (default: nearest the centroid)");
                sub.add_option("--at", a->at, "X,Y,Z position in the capture's units");
                sub.add_option("--positions", a->positions, "positions file (manifest JSON) for the batch form");
                sub.add_option("-o,--output", a->out, "output EXR for --at");
                sub.add_option("--png", a->png, "with --at: also an 8-bit sRGB preview PNG (value x 2^exposure)");
                sub.add_option("--exposure", a->exposure, "exposure of --png in stops (default 0)");
                sub.add_option("--out-dir", a->out_dir, "output folder for --positions (DIR/<id>.exr)");
                sub.add_option("--size", a->size, "output WxH (default: the probes')");
                sub.add_option("--spp", a->spp, "stratified samples per pixel (default: the field's)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--seed", a->seed, "random seed for --spp > 1");
                return [a] { return run_probe(*a); };
              });

}  // namespace
}  // namespace pf::cli
