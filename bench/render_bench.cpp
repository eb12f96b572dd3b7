// Renderer throughput: camera paths per second for a synthetic probe (builtin two_lights scene, no
// field) and for the two_lights relight scene lit by each baseline field.
#include <benchmark/benchmark.h>

#include <memory>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "field/field_factory.h"
#include "render/camera.h"
#include "render/gltf_scene.h"
#include "render/integrator.h"
#include "render/scenes.h"

namespace {
using namespace pf;
using namespace pf::render;

void BM_SimulateProbe(benchmark::State& state) {
  Scene s;
  build_two_lights_scene(&s);
  s.commit();
  RenderOptions ro;
  ro.spp = 4;
  PathTracer pt(s, nullptr, ro);
  ProbeCamera cam(Vec3(0, 0, 0), SphereMap(Projection::Equirect, 256, 128));
  for (auto _ : state) benchmark::DoNotOptimize(pt.render(cam).pixels.data());
  state.counters["paths/s"] = benchmark::Counter(256.0 * 128 * ro.spp * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimulateProbe)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RelightTwoLights(benchmark::State& state, const char* field_name) {
  auto dir = bench::data_dir() / "two_lights";
  if (!std::filesystem::exists(dir / "relight" / "scene.gltf")) {
    state.SkipWithError("two_lights data set not found");
    return;
  }
  static std::shared_ptr<const Capture> cap = std::make_shared<const Capture>(load_capture(dir / "manifest.json"));
  auto field = make_capture_field(cap, FieldRequest{field_name, ""});
  Scene s;
  auto g = load_gltf(dir / "relight" / "scene.gltf", &s);
  s.commit();
  RenderOptions ro;
  ro.spp = 4;
  ro.no_caustics = true;
  PathTracer pt(s, field.get(), ro);
  auto cam = g.camera->make(160, 120);
  for (auto _ : state) benchmark::DoNotOptimize(pt.render(cam).pixels.data());
  state.counters["paths/s"] = benchmark::Counter(160.0 * 120 * ro.spp * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_RelightTwoLights, single, "single")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_RelightTwoLights, uniform, "uniform")->Unit(benchmark::kMillisecond)->UseRealTime();
}  // namespace
