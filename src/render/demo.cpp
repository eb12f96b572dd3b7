#include "render/demo.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <opencv2/imgproc.hpp>

#include "capture/capture.h"
#include "core/error.h"
#include "core/progress.h"
#include "field/field_factory.h"
#include "io/image_io.h"
#include "render/camera.h"
#include "render/integrator.h"
#include "render/preview.h"
#include "render/scenes.h"
#include "render/simulate.h"

namespace pf::render {

namespace fs = std::filesystem;

Mesh twisted_prism(const Vec3& base, double side, double height, double twist, int slices) {
  Mesh m;
  const double h = side / 2;
  const Vec2 corners[4] = {{-h, -h}, {h, -h}, {h, h}, {-h, h}};  // counter-clockwise from above
  for (int s = 0; s <= slices; ++s) {
    double f = double(s) / slices, a = twist * f, ca = std::cos(a), sa = std::sin(a);
    for (const auto& c : corners)
      m.positions.push_back(base + Vec3(c.x * ca - c.y * sa, c.x * sa + c.y * ca, f * height));
  }
  for (int s = 0; s < slices; ++s)
    for (int k = 0; k < 4; ++k) {
      int a = s * 4 + k, b = s * 4 + (k + 1) % 4, c = a + 4, d = b + 4;
      m.triangles.push_back({a, b, d});  // outward: side edges counter-clockwise seen from outside
      m.triangles.push_back({a, d, c});
    }
  int top = slices * 4;
  m.triangles.push_back({0, 2, 1});  // bottom faces -Z
  m.triangles.push_back({0, 3, 2});
  m.triangles.push_back({top, top + 1, top + 2});  // top faces +Z
  m.triangles.push_back({top, top + 2, top + 3});
  return m;
}

void add_demo_objects(Scene* s, bool with_ground) {
  const double table = -100;
  s->add_sphere(Vec3(-110, -20, table + 40), 40, Material::lambertian(Rgb(0.8f)), "virtual_diffuse_sphere", 64);
  s->add_sphere(Vec3(100, -20, table + 40), 40, Material::mirror(), "virtual_mirror_sphere", 64);
  Mesh prism = twisted_prism(Vec3(0, 110, table), 55, 110, kPi / 2, 24);
  prism.material = s->add_material(Material::lambertian(Rgb(0.75f, 0.45f, 0.25f)));
  s->add_mesh(std::move(prism));
  if (with_ground)
    // Slightly above the table so the two never fight in the ground truth; only virtual here.
    s->add_rect(Vec3(0, 0, table), Vec3(1000, 0, 0), Vec3(0, 1000, 0), Material::lambertian(Rgb(0.5f)),
                "virtual_ground");
}

namespace {
PerspectiveCamera demo_camera(int w, int h) {
  return PerspectiveCamera::look_at(Vec3(0, -620, 160), Vec3(0, 20, -60), Vec3(0, 0, 1), 40 * kPi / 180, w, h);
}

// Side by side at one exposure (the truth's), each panel labelled.
void write_side_by_side(const fs::path& path, const std::vector<std::pair<std::string, const Image*>>& panels,
                        double exposure) {
  const int w = panels[0].second->width, h = panels[0].second->height, gap = 4;
  Image out(static_cast<int>(panels.size()) * (w + gap) - gap, h);
  const float scale = float(std::exp2(exposure));
  for (size_t i = 0; i < panels.size(); ++i)
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) out.at(static_cast<int>(i) * (w + gap) + c, r) = panels[i].second->at(c, r) * scale;
  cv::Mat mat(out.height, out.width, CV_32FC3, out.pixels.data());
  for (size_t i = 0; i < panels.size(); ++i)
    cv::putText(mat, panels[i].first, cv::Point(static_cast<int>(i) * (w + gap) + 4, 14), cv::FONT_HERSHEY_SIMPLEX,
                0.4, cv::Scalar(1, 1, 1), 1, cv::LINE_AA);
  write_png(path, out, 0.0);
}
}  // namespace

DemoResult run_demo(const DemoOptions& o) {
  auto t0 = std::chrono::steady_clock::now();
  DemoResult res;
  fs::create_directories(o.out_dir / "renders");

  // 1. The real scene and its capture.
  Scene real;
  build_demo_scene(&real);
  real.commit();
  SimulateOptions so;
  so.out_dir = o.out_dir / "capture";
  so.grid_nx = so.grid_ny = o.grid;
  so.width = o.probe_width;
  so.height_px = o.probe_width / 2;
  so.spp = o.probe_spp;
  so.seed = o.seed;
  so.notes = "probefield demo: built-in real scene";
  res.capture = simulate_capture(real, so).manifest;

  // 2. Ground truth: the real scene with the virtual objects inserted (the table is the ground).
  RenderOptions ro;
  ro.no_caustics = true;
  ro.seed = o.seed;
  const PerspectiveCamera cam = demo_camera(o.width, o.height);
  Image truth;
  {
    Scene ts;
    build_demo_scene(&ts);
    add_demo_objects(&ts, false);
    ts.commit();
    RenderOptions tro = ro;
    tro.spp = o.truth_spp;
    Progress progress("demo truth", static_cast<int64_t>(o.width) * o.height);
    truth = PathTracer(ts, nullptr, tro).render(cam, 0, &progress);
  }
  res.truth = o.out_dir / "renders" / "truth.exr";
  write_exr(res.truth, truth);

  // 3. The virtual scene lit by each field.
  auto capture = std::make_shared<const Capture>(load_capture(res.capture));
  Scene virt;
  add_demo_objects(&virt, true);
  virt.commit();
  std::vector<Image> images;
  images.reserve(4);
  for (std::string name : {"single", "nearest", "uniform", "nonuniform"}) {
    DemoField f;
    f.name = name;
    std::unique_ptr<IlluminationField> field;
    try {
      field = make_capture_field(capture, FieldRequest{name, ""});
    } catch (const Error& e) {
      f.note = e.what();
      res.fields.push_back(f);
      continue;
    }
    auto t1 = std::chrono::steady_clock::now();
    RenderOptions fro = ro;
    fro.spp = o.spp;
    Progress progress("demo " + name, static_cast<int64_t>(o.width) * o.height);
    images.push_back(PathTracer(virt, field.get(), fro).render(cam, 0, &progress));
    progress.done();
    f.available = true;
    f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    f.rel_rmse = relative_rmse(images.back(), truth);
    f.mean_ratio = mean_luminance(images.back()) / mean_luminance(truth);
    f.image = o.out_dir / "renders" / (name + ".exr");
    write_exr(f.image, images.back());
    res.fields.push_back(f);
  }
  std::vector<std::pair<std::string, const Image*>> panels{{"truth", &truth}};
  size_t k = 0;
  for (const auto& f : res.fields)
    if (f.available) panels.push_back({f.name, &images[k++]});
  res.side_by_side = o.out_dir / "side_by_side.png";
  write_side_by_side(res.side_by_side, panels, auto_exposure(truth));
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace pf::render
