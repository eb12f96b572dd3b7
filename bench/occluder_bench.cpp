// Issue 12's Li target: the direct part's Li with an occluder layer per cluster against without,
// on the same rays (from random stage points toward random points of each truth light, two_lights):
//   probefield_bench --benchmark_filter='DirectLiOccluders'
// two_lights has no occluders, so each cluster gets a synthetic layer (a random 256x256 grid at
// half its height over the 1 m square around the stage): the cost measured is the query's (one
// plane crossing and one bilinear lookup), which does not depend on what the layer holds.
#include <benchmark/benchmark.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "core/rng.h"
#include "direct/direct_builder.h"

namespace pf {
namespace {

void BM_DirectLiOccluders(benchmark::State& state) {
  static const Capture cap = load_capture(bench::data_dir() / "two_lights" / "manifest.json");
  static const DirectLight plain = [] {
    DirectBuildOptions o;
    o.progress = false;
    return build_direct(cap, o).direct;
  }();
  DirectLight d = plain;
  if (state.range(0)) {
    auto set = std::make_shared<OccluderSet>();
    Rng rng(12, 1);
    for (int c = 0; c < static_cast<int>(d.clusters().size()); ++c) {
      OccluderLayer l;
      l.cluster = c, l.height = 0.5 * d.clusters()[c].height, l.nx = l.ny = 256, l.cell = 1000.0 / 256;
      l.origin = Vec2(-500, -500);
      for (int k = 0; k < 256 * 256; ++k) l.transmittance.push_back(static_cast<uint8_t>(255 * rng.uniform()));
      set->layers.push_back(std::move(l));
    }
    d.set_occluders(set);
  }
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
    ws[i] = normalize(c + Vec3(rng.uniform() - 0.5, rng.uniform() - 0.5, 0) * ext - xs[i]);
  }
  float acc = 0;
  for (auto _ : state)
    for (int i = 0; i < n; ++i) acc += d.Li(xs[i], ws[i]).g;
  benchmark::DoNotOptimize(acc);
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_DirectLiOccluders)->Name("DirectLiOccluders")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pf
