// probefield render SCENE.gltf --light SOURCE [--field F] [--probe ID] --spp N [--size WxH]
//   [--max-depth D] [--no-caustics] -o OUT.exr
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>

#include "cli/command.h"
#include "core/error.h"
#include "core/progress.h"
#include "field/field_factory.h"
#include "io/image_io.h"
#include "io/manifest.h"
#include "render/integrator.h"
#include "render/preview.h"
#include "render/scene_source.h"

namespace pf::cli {
namespace {

struct RenderArgs {
  std::string scene, light, field, probe_id, size, out, compare;
  int spp = 0, max_depth = 4;
  bool no_caustics = false;
  uint64_t seed = 0;
};

int run_render(const RenderArgs& a) {
  if (a.out.empty()) throw Error("render: give -o OUT.exr");
  FieldRequest req{a.field.empty() ? default_field_for(a.light) : a.field, a.probe_id};
  req.probe_images = false;  // the field reads the .pfield alone
  OpenedField of = open_field(a.light, req);
  auto mm = units_to_mm(of.units);
  if (!mm) throw Error(a.light + ": unknown units '" + of.units + "'");
  render::Scene scene;
  auto cam = render::load_scene_source(a.scene, &scene, *mm);
  if (!cam) throw Error(a.scene + ": the scene has no perspective camera");
  scene.commit();
  int w = 320, h = 0;
  if (!a.size.empty()) parse_size(a.size, "--size", &w, &h);
  else h = std::max(1, static_cast<int>(std::lround(w / (cam->aspect > 0 ? cam->aspect : 4.0 / 3.0))));
  render::RenderOptions ro;
  ro.spp = a.spp;
  ro.max_depth = a.max_depth;
  ro.no_caustics = a.no_caustics;
  ro.seed = a.seed;
  render::PathTracer tracer(scene, of.field.get(), ro);
  auto t0 = std::chrono::steady_clock::now();
  Image img;
  {
    Progress progress("render", static_cast<int64_t>(w) * h);
    img = tracer.render(cam->make(w, h), 0, &progress);
    progress.done();
  }
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_exr(a.out, img,
            {{"probefield:field", of.field->name()},
             {"probefield:light", a.light},
             {"probefield:spp", a.spp},
             {"probefield:max_depth", a.max_depth},
             {"probefield:no_caustics", a.no_caustics ? 1 : 0}});
  auto png = render::preview_path(a.out);
  write_png(png, img, render::auto_exposure(img));
  spdlog::info("render: {}x{} at {} spp with field {} in {:.2f} s -> {} (+ {})", w, h, a.spp, of.field->name(), secs,
               a.out, png.string());
  std::string cmp;
  if (!a.compare.empty()) {
    Image ref = read_image(a.compare);
    if (ref.width != w || ref.height != h)
      throw Error(a.compare + ": reference is " + std::to_string(ref.width) + "x" + std::to_string(ref.height) +
                  ", the render " + std::to_string(w) + "x" + std::to_string(h));
    cmp = fmt::format(",\"rel_rmse\":{:.6g},\"mean_ratio\":{:.6g}", render::relative_rmse(img, ref),
                      render::mean_luminance(img) / render::mean_luminance(ref));
  }
  fmt::print("{{\"output\":\"{}\",\"field\":\"{}\",\"width\":{},\"height\":{},\"spp\":{},\"seconds\":{:.3f},"
             "\"mean_luminance\":{:.6g}{}}}\n",
             a.out, of.field->name(), w, h, a.spp, secs, render::mean_luminance(img), cmp);
  return 0;
}

Registrar register_render("render", "path-trace a glTF scene lit by an illumination field (a capture or a .pfield)",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<RenderArgs>();
                sub.add_option("scene", a->scene, "glTF scene (metres, Y-up) with a perspective camera")->required();
                sub.add_option("--light", a->light, "capture manifest (.json) or field (.pfield)")->required();
                sub.add_option("--field", a->field, "nonuniform | uniform | nearest | single (default: the source's)")
                    ->check(CLI::IsMember({"single", "nearest", "uniform", "nonuniform"}));
                sub.add_option("--probe", a->probe_id, "probe id for --field single (default: nearest the centroid)");
                sub.add_option("--spp", a->spp, "samples per pixel")->required()->check(CLI::PositiveNumber);
                sub.add_option("--size", a->size, "WxH (default: 320 wide at the camera's aspect)");
                sub.add_option("--max-depth", a->max_depth, "bounces after the first hit (default 4)")
                    ->check(CLI::NonNegativeNumber);
                sub.add_flag("--no-caustics", a->no_caustics,
                             "drop paths reaching a light through a perfect mirror after a diffuse bounce");
                sub.add_option("--seed", a->seed, "random seed");
                sub.add_option("--compare", a->compare,
                               "reference EXR of the same size: also print rel RMSE and mean-luminance ratio");
                sub.add_option("-o,--output", a->out, "output EXR (a PNG preview is written beside it)")->required();
                return [a] { return run_render(*a); };
              });

}  // namespace
}  // namespace pf::cli
