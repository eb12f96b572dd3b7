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
#include "io/pfield.h"

#include <tbb/parallel_for.h>
#include <cmath>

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

namespace pf {
namespace {

// A larger synthetic capture, made in memory: 10 x 10 probes at 1024 x 512 over a 1 m stage, one
// big light (a sphere of radius 200 at 900: ~4000 direct pixels per probe) and three small ones at
// 300..700. Reports the direct rays, clusters and the build time (single run per iteration).
const Capture& large_capture() {
  static Capture cap = [] {
    struct S {
      Vec3 c;
      double r;
      float L;
    };
    std::vector<S> lights = {{{0, 0, 900}, 200, 50}, {{-300, 200, 300}, 15, 900}, {{250, -150, 500}, 25, 700},
                             {{100, 350, 700}, 30, 600}};
    const int W = 1024, H = 512, n = 10;
    Manifest m;
    std::vector<Image> imgs;
    SphereMap map(Projection::Equirect, W, H);
    for (int iy = 0; iy < n; ++iy)
      for (int ix = 0; ix < n; ++ix) {
        ProbeEntry e;
        e.id = std::string(1, 'p').append(std::to_string(iy * n + ix));
        e.position = Vec3(-500 + 1000.0 * ix / (n - 1), -500 + 1000.0 * iy / (n - 1), 0);
        m.probes.push_back(e);
      }
    imgs.resize(m.probes.size());
    tbb::parallel_for(size_t(0), m.probes.size(), [&](size_t i) {
      Image img(W, H);
      const Vec3 o = m.probes[i].position;
      for (int r = 0; r < H; ++r)
        for (int c = 0; c < W; ++c) {
          Vec3 d = map.pixel_direction(c, r);
          float v = static_cast<float>(0.2 + 0.15 * d.z + 0.05 * d.x);
          Rgb L(v, 0.9f * v, 0.8f * v);
          double best = INFINITY;
          for (const auto& s : lights) {
            Vec3 oc = o - s.c;
            double b = dot(oc, d), cc = dot(oc, oc) - s.r * s.r, disc = b * b - cc;
            if (disc < 0) continue;
            double t = -b - std::sqrt(disc);
            if (t > 0 && t < best) best = t, L = Rgb(s.L);
          }
          img.at(c, r) = L;
        }
      imgs[i] = std::move(img);
    });
    return make_capture(m, std::move(imgs));
  }();
  return cap;
}

void BM_DirectBuildLarge(benchmark::State& state) {
  const Capture& cap = large_capture();
  DirectBuildResult b;
  for (auto _ : state) {
    b = build_direct(cap, quiet());
    benchmark::DoNotOptimize(b.direct.point_count());
  }
  state.counters["direct_rays"] = static_cast<double>(b.direct_rays);
  state.counters["blobs"] = static_cast<double>(b.blobs);
  state.counters["clusters"] = static_cast<double>(b.direct.clusters().size());
  state.counters["points"] = static_cast<double>(b.direct.point_count());
  state.counters["points_before_decimation"] = static_cast<double>(b.points_before_decimation);
  for (const auto& t : b.times) state.counters["s_" + t.name] = t.seconds;
  ByteWriter w;
  b.direct.serialize(w);
  state.counters["direct_bytes_pct_of_raw"] = 100.0 * w.data().size() / cap.raw_bytes();
}
BENCHMARK(BM_DirectBuildLarge)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

}  // namespace
}  // namespace pf
