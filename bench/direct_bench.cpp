// The direct part of the non-uniform field (issue [3]):
//   probefield_bench --benchmark_filter='Direct'
//  - DirectBuild: the direct part of `build` (split .. triangulation) on two_lights, beside
//    DecodeProbes (foundation_bench) for the <= 2x target;
//  - DirectLi: single-thread Li of the direct part on rays aimed at the lights (from random stage
//    points toward random points of each truth light's extent); the counter `hit` is the fraction
//    of rays that hit a cluster.
#include <benchmark/benchmark.h>

#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "core/rng.h"
#include "direct/direct_builder.h"

namespace pf {
namespace {

const Capture& capture() {
  static Capture cap = load_capture(bench::data_dir() / "two_lights" / "manifest.json");
  return cap;
}

DirectBuildOptions quiet() {
  DirectBuildOptions o;
  o.progress = false;
  return o;
}

void BM_DirectBuild(benchmark::State& state) {
  const Capture& cap = capture();
  for (auto _ : state) {
    auto b = build_direct(cap, quiet());
    benchmark::DoNotOptimize(b.direct.point_count());
  }
}
BENCHMARK(BM_DirectBuild)->Unit(benchmark::kMillisecond);

void BM_DirectLi(benchmark::State& state) {
  static DirectLight d = build_direct(capture(), quiet()).direct;
  auto truth = nlohmann::json::parse(std::ifstream(bench::data_dir() / "two_lights" / "truth.json"));
  std::vector<std::pair<Vec3, double>> lights;
  for (const auto& l : truth["lights"]) {
    double ext = l.contains("size") ? double(l["size"][0]) : 2.0 * double(l.value("radius", 5.0));
    lights.push_back({{l["center"][0], l["center"][1], l["center"][2]}, ext});
  }
  const int n = 1 << 16;
  std::vector<Vec3> xs(n), ws(n);
  Rng rng(5, 9);
  for (int i = 0; i < n; ++i) {
    const auto& [c, ext] = lights[i % lights.size()];
    xs[i] = Vec3(-250 + 500 * rng.uniform(), -250 + 500 * rng.uniform(), -80 + 80 * rng.uniform());
    Vec3 y = c + Vec3(rng.uniform() - 0.5, rng.uniform() - 0.5, 0) * ext;
    ws[i] = normalize(y - xs[i]);
  }
  int64_t hits = 0, total = 0;
  float acc = 0;
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) {
      Rgb L = d.Li(xs[i], ws[i]);
      acc += L.g;
      hits += L.is_black() ? 0 : 1;
    }
    total += n;
  }
  benchmark::DoNotOptimize(acc);
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["hit"] = total ? double(hits) / total : 0;
}
BENCHMARK(BM_DirectLi)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pf
