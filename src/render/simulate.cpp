#include "render/simulate.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>

#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "io/atomic_file.h"
#include "io/image_io.h"
#include "render/camera.h"
#include "render/integrator.h"

namespace pf::render {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
std::string probe_id(const std::string& prefix, size_t i, size_t count) {
  int digits = std::max<int>(3, static_cast<int>(std::to_string(std::max<size_t>(count, 1) - 1).size()));
  return fmt::format("{}{:0{}d}", prefix, i, digits);
}

json manifest_json(const std::vector<ProbeEntry>& probes, const std::string& folder, const std::string& units) {
  json j;
  j["units"] = units;
  j["projection"] = "equirect";
  j["probes"] = json::array();
  for (const auto& p : probes) {
    json e{{"id", p.id}, {"position", vec_json(p.position)}, {"image", folder + "/" + p.id + ".exr"}};
    if (!p.world_from_camera.is_identity(1e-12)) {
      const auto& m = p.world_from_camera.m;
      e["world_from_camera"] = json::array({json::array({m[0], m[1], m[2]}), json::array({m[3], m[4], m[5]}),
                                            json::array({m[6], m[7], m[8]})});
    }
    j["probes"].push_back(e);
  }
  return j;
}

void check_options(const SimulateOptions& o) {
  if (o.out_dir.empty()) throw Error("simulate: no output folder");
  if (!(o.x1 > o.x0) || !(o.y1 > o.y0)) throw Error("simulate: the stage needs X0 < X1 and Y0 < Y1");
  if (o.width < 2 || o.height_px < 1) throw Error("simulate: probe size must be at least 2x1");
  if (o.positions.empty() && (o.grid_nx < 1 || o.grid_ny < 1)) throw Error("simulate: the grid needs N, M >= 1");
  if (o.spp < 1 || o.whiteboard_spp < 1) throw Error("simulate: spp must be positive");
  if (o.heldout < 0) throw Error("simulate: --heldout must be >= 0");
}
}  // namespace

std::vector<ProbeEntry> grid_positions(const SimulateOptions& o) {
  std::vector<ProbeEntry> out;
  const size_t n = static_cast<size_t>(o.grid_nx) * o.grid_ny;
  for (int iy = 0; iy < o.grid_ny; ++iy)
    for (int ix = 0; ix < o.grid_nx; ++ix) {
      ProbeEntry e;
      double fx = o.grid_nx > 1 ? double(ix) / (o.grid_nx - 1) : 0.5;
      double fy = o.grid_ny > 1 ? double(iy) / (o.grid_ny - 1) : 0.5;
      e.position = Vec3(o.x0 + fx * (o.x1 - o.x0), o.y0 + fy * (o.y1 - o.y0), o.height);
      e.id = probe_id("p", static_cast<size_t>(iy) * o.grid_nx + ix, n);
      out.push_back(e);
    }
  return out;
}

std::vector<ProbeEntry> heldout_positions(const SimulateOptions& o, const std::vector<ProbeEntry>& train) {
  std::vector<ProbeEntry> out;
  if (o.heldout <= 0) return out;
  // A quarter of the typical spacing: the area per training probe, square-rooted.
  double area = (o.x1 - o.x0) * (o.y1 - o.y0);
  double spacing = std::sqrt(area / std::max<size_t>(1, train.size()));
  double min_d = 0.25 * spacing;
  Rng rng(hash_ids(0x4845, o.heldout), o.seed);
  for (int k = 0; k < o.heldout; ++k) {
    Vec3 best;
    double best_d = -1;
    for (int attempt = 0; attempt < 1000; ++attempt) {
      const Vec2 u = uniform2(rng);
      Vec3 p(o.x0 + u.x * (o.x1 - o.x0), o.y0 + u.y * (o.y1 - o.y0), o.height);
      double d = 1e300;
      for (const auto& t : train) d = std::min(d, length(Vec2(p.x - t.position.x, p.y - t.position.y)));
      if (d > best_d) best = p, best_d = d;
      if (d >= min_d) break;
    }
    ProbeEntry e;
    e.id = probe_id("h", k, o.heldout);
    e.position = best;
    out.push_back(e);
  }
  return out;
}

SimulateResult simulate_capture(const Scene& scene, const SimulateOptions& o) {
  check_options(o);
  if (!scene.committed()) throw Error("simulate: scene not committed");
  auto t0 = std::chrono::steady_clock::now();
  std::vector<ProbeEntry> train = o.positions.empty() ? grid_positions(o) : o.positions;
  std::vector<ProbeEntry> held = heldout_positions(o, train);
  fs::create_directories(o.out_dir / "probes");
  if (!held.empty()) fs::create_directories(o.out_dir / "heldout");

  RenderOptions ro;
  ro.spp = o.spp;
  ro.max_depth = o.direct_only ? 0 : o.max_depth;
  ro.seed = o.seed;
  PathTracer tracer(scene, nullptr, ro);
  const SphereMap map(Projection::Equirect, o.width, o.height_px);
  const int wb_w = o.whiteboard_size;
  const int wb_h = std::max(1, static_cast<int>(std::lround(wb_w * (o.y1 - o.y0) / (o.x1 - o.x0))));
  int64_t total = static_cast<int64_t>(train.size() + held.size()) * o.width * o.height_px;
  if (o.whiteboard) total += static_cast<int64_t>(wb_w) * wb_h;
  Progress progress("simulate", total);

  auto render_set = [&](const std::vector<ProbeEntry>& set, const std::string& folder, uint64_t set_id) {
    for (size_t i = 0; i < set.size(); ++i) {
      const auto& e = set[i];
      ProbeCamera cam(e.position, map, e.world_from_camera);
      Image img = tracer.render(cam, o.shared_noise ? 0 : hash_ids(set_id, i), &progress);
      write_exr(o.out_dir / folder / (e.id + ".exr"), img,
                {{"probefield:id", e.id},
                 {"probefield:position",
                  std::vector<float>{float(e.position.x), float(e.position.y), float(e.position.z)}},
                 {"probefield:units", o.units},
                 {"probefield:projection", std::string("equirect")},
                 {"probefield:spp", o.spp}});
    }
  };
  render_set(train, "probes", 1);
  render_set(held, "heldout", 2);

  SimulateResult res;
  if (o.whiteboard) {
    // A Lambertian white board (albedo 0.8) on the probe plane: its radiance is 0.8/pi x irradiance.
    // It is evaluated without adding it to the scene (like the data sets, where it exists only in
    // its own render; its own inter-reflection with the scene is second order).
    const Material board = Material::lambertian(Rgb(0.8f));
    Image img(wb_w, wb_h);
    const double dx = (o.x1 - o.x0) / wb_w, dy = (o.y1 - o.y0) / wb_h;
    tbb::parallel_for(tbb::blocked_range<int>(0, wb_h, 1), [&](const tbb::blocked_range<int>& rows) {
      for (int r = rows.begin(); r < rows.end(); ++r) {
        for (int c = 0; c < wb_w; ++c) {
          Rng rng(hash_ids(3, static_cast<uint64_t>(r) * wb_w + c), o.seed);
          double acc[3] = {0, 0, 0};
          for (int s = 0; s < o.whiteboard_spp; ++s) {
            Vec2 j = pixel_sample(s, o.whiteboard_spp, rng);
            Vec3 p(o.x0 + (c + j.x) * dx, o.y1 - (r + j.y) * dy, o.height);
            Rgb v = tracer.Lo(p, Vec3(0, 0, 1), board, Vec3(0, 0, 1), rng);
            acc[0] += v.r, acc[1] += v.g, acc[2] += v.b;
          }
          float inv = 1.f / o.whiteboard_spp;
          img.at(c, r) = Rgb(float(acc[0]) * inv, float(acc[1]) * inv, float(acc[2]) * inv);
        }
        progress.advance(wb_w);
      }
    });
    res.whiteboard = o.out_dir / "whiteboard.exr";
    write_exr(res.whiteboard, img, {{"probefield:units", o.units}});
  }
  progress.done();

  // truth.json: what the scene builder knows about its emitters and occluders.
  json truth;
  truth["units"] = o.units;
  truth["capture_plane_z"] = o.height;
  truth["stage"] = json::array({o.x0, o.x1, o.y0, o.y1});
  if (!std::isnan(o.floor_z)) truth["floor_z"] = o.floor_z;
  truth["lights"] = json::array();
  truth["occluders"] = json::array();
  for (const auto& obj : scene.objects()) {
    if (obj.emissive) truth["lights"].push_back(obj.to_json());
    else if (obj.occluder) truth["occluders"].push_back(obj.to_json());
  }
  if (!o.room.empty()) truth["room"] = o.room;
  if (!o.notes.empty()) truth["notes"] = o.notes;
  truth["conventions"] = {
      {"world", "right-handed, +Z up, " + o.units},
      {"probe_images",
       "equirect W=2H, scene-linear radiance; pixel (c,r): t=pi*(r+0.5)/H (polar from +Z), "
       "p=pi*(1-2*(c+0.5)/W), d=(sin t cos p, sin t sin p, cos t); pixel values are pixel-area means"},
      {"radiance", "an emitter of radiance 1 reads 1.0"},
      {"lights_one_sided", "one-sided lights emit only on the side of 'normal'"}};
  if (o.positions.empty()) {
    truth["grid"] = {{"n", o.grid_nx},
                     {"m", o.grid_ny},
                     {"spacing_mm", o.grid_nx > 1 ? (o.x1 - o.x0) / (o.grid_nx - 1) : 0.0},
                     {"spacing_y_mm", o.grid_ny > 1 ? (o.y1 - o.y0) / (o.grid_ny - 1) : 0.0},
                     {"order", fmt::format("id = iy*n + ix, x fastest, from ({},{})", o.x0, o.y0)}};
  }
  if (o.whiteboard) {
    truth["whiteboard"] = {
        {"image", "whiteboard.exr"},
        {"albedo", 0.8},
        {"plane_z", o.height},
        {"extent", json::array({o.x0, o.x1, o.y0, o.y1})},
        {"size_px", json::array({wb_w, wb_h})},
        {"orientation", "row 0 = +Y edge, column 0 = -X edge"},
        {"value", "radiance of a Lambertian 0.8 board = 0.8/pi * irradiance"}};
  }
  truth["render"] = {{"renderer", "probefield simulate"},
                     {"spp", o.spp},
                     {"whiteboard_spp", o.whiteboard_spp},
                     {"max_depth", ro.max_depth},
                     {"seed", o.seed},
                     {"shared_noise", o.shared_noise},
                     {"size", json::array({o.width, o.height_px})}};
  truth["heldout_seed"] = o.seed;
  for (const auto& [key, value] : o.truth_extra.items()) truth[key] = value;

  res.truth = o.out_dir / "truth.json";
  write_text_atomically(res.truth, truth.dump(1) + "\n");
  if (!held.empty()) {
    res.heldout = o.out_dir / "heldout.json";
    write_text_atomically(res.heldout, manifest_json(held, "heldout", o.units).dump(1) + "\n");
  }
  // The manifest last: a folder without it is visibly incomplete.
  res.manifest = o.out_dir / "manifest.json";
  write_text_atomically(res.manifest, manifest_json(train, "probes", o.units).dump(1) + "\n");
  res.probes = static_cast<int>(train.size());
  res.heldout_probes = static_cast<int>(held.size());
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("simulate: {} probes + {} held-out at {}x{}, {} spp in {:.1f} s -> {}", res.probes,
               res.heldout_probes, o.width, o.height_px, o.spp, res.seconds, o.out_dir.string());
  return res;
}

}  // namespace pf::render
