// The indirect part (issue [4]): Li query rate of the bounding mesh field and reconstruction time.
//   probefield_bench --benchmark_filter='Indirect'
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <tuple>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "indirect/indirect_light.h"
#include "indirect/synthetic_room.h"
#include "segment/split.h"

namespace pf {
namespace {

const IndirectLight& two_lights_indirect() {
  static const IndirectLight light = [] {
    Capture cap = load_capture(bench::data_dir() / "two_lights" / "manifest.json");
    IndirectOptions opts;
    opts.progress = false;
    return build_indirect(cap, split_direct_indirect(cap).masks, opts);
  }();
  return light;
}

// One thread, random points over the stage (some above and below the capture plane) and random
// directions, as the baseline fields' Li benchmark.
void BM_IndirectLi(benchmark::State& state) {
  const IndirectLight& light = two_lights_indirect();
  const int n = 4096;
  std::vector<Vec3> xs, ws;
  bench::random_stage_rays(n, &xs, &ws);
  float acc = 0;
  for (auto _ : state)
    for (int i = 0; i < n; ++i) acc += light.Li(xs[i], ws[i]).g;
  benchmark::DoNotOptimize(acc);
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["triangles"] = static_cast<double>(light.mesh().triangles.size());
}
BENCHMARK(BM_IndirectLi)->Name("IndirectLi/two_lights");

// The same queries through the batch interface (Embree packets of 16).
void BM_IndirectLiBatch(benchmark::State& state) {
  const IndirectLight& light = two_lights_indirect();
  const int n = 4096;
  std::vector<Vec3> xs(n), ws(n);
  std::vector<Rgb> out(n);
  Rng rng(7, 11);
  for (int i = 0; i < n; ++i) {
    xs[i] = Vec3(-250 + 500 * rng.uniform(), -250 + 500 * rng.uniform(), -80 + 160 * rng.uniform());
    ws[i] = sample_uniform_sphere(Vec2(rng.uniform(), rng.uniform()));
  }
  for (auto _ : state) {
    light.Li(xs, ws, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_IndirectLiBatch)->Name("IndirectLi/two_lights_batch16");

// Reconstruction (features, stereo, mesh, texture) of a 7x7 capture at 512x256 of the analytic
// L-shaped textured room, on every core TBB is given.
void BM_IndirectBuildRoom(benchmark::State& state) {
  SyntheticRoom room;
  Manifest m;
  std::vector<Image> imgs;
  for (int iy = 0; iy < 7; ++iy)
    for (int ix = 0; ix < 7; ++ix) {
      ProbeEntry e;
      e.id = "p" + std::to_string(iy * 7 + ix);
      e.position = Vec3(-250 + 500.0 * ix / 6, -250 + 500.0 * iy / 6, 0);
      Image img(512, 256);
      SphereMap map(Projection::Equirect, 512, 256);
      for (int r = 0; r < 256; ++r)
        for (int c = 0; c < 512; ++c) img.at(c, r) = room.radiance(e.position, map.pixel_direction(c, r));
      m.probes.push_back(e);
      imgs.push_back(std::move(img));
    }
  Capture cap = make_capture(std::move(m), std::move(imgs));
  auto masks = threshold_masks(cap, 50.0);
  IndirectOptions opts;
  opts.progress = false;
  for (auto _ : state) {
    IndirectLight light = build_indirect(cap, masks, opts);
    state.counters["points"] = static_cast<double>(light.report.stereo.points);
    state.counters["features_s"] = light.report.seconds_features;
    state.counters["stereo_s"] = light.report.seconds_stereo;
    state.counters["texture_s"] = light.report.seconds_texture;
    state.counters["fallback"] = light.is_fallback() ? 1 : 0;
  }
}
BENCHMARK(BM_IndirectBuildRoom)->Name("IndirectBuild/room_7x7_512x256")->Unit(benchmark::kSecond)->Iterations(1);

// The features stage alone on one thread (issue [10]: what each detector and face size costs), on a
// capture given by PF_BENCH_MANIFEST (default two_lights): the first PF_BENCH_PROBES probes
// (default 6), direct masks from the energy-histogram split; CPU time per probe.
void BM_FeaturesPerProbe(benchmark::State& state) {
  static const auto setup = [] {
    const char* m = std::getenv("PF_BENCH_MANIFEST");
    Capture full = load_capture(m && *m ? std::filesystem::path(m) : bench::data_dir() / "two_lights" / "manifest.json");
    auto masks = split_direct_indirect(full).masks;
    for (auto& mk : masks) mk = dilate_mask(mk, full.width(), full.height(), 1, true);
    ToneCurve tone = fit_tone_curve(full, masks);
    const char* k = std::getenv("PF_BENCH_PROBES");
    const size_t n = std::min(full.probes.size(), static_cast<size_t>(k && *k ? std::atoi(k) : 6));
    return std::make_tuple(std::make_shared<Capture>(std::move(full)), masks, tone, n);
  }();
  const auto& [cap, masks, tone, n] = setup;
  size_t features = 0;
  for (auto _ : state) {
    features = 0;
    for (size_t i = 0; i < n; ++i) features += detect_features(cap->probes[i], cap->map, masks[i], tone, {}).size();
  }
  state.counters["features_per_probe"] = static_cast<double>(features) / n;
  state.counters["probes"] = static_cast<double>(n);
}
BENCHMARK(BM_FeaturesPerProbe)->Name("IndirectFeatures/per_probe")->Unit(benchmark::kMillisecond)->Iterations(1)->MeasureProcessCPUTime();

}  // namespace
}  // namespace pf
