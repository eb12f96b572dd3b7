// The indirect part (issue [4]): Li query rate of the bounding mesh field and reconstruction time.
//   probefield_bench --benchmark_filter='Indirect'
#include <benchmark/benchmark.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdio>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <tuple>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "eval/metrics.h"
#include "eval/probe_prediction.h"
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

// noise: the relative amplitude of a uniform per-pixel noise (seeded by the probe's index).
Image room_probe(const SyntheticRoom& room, const Vec3& p, int w, int h, double noise = 0, uint64_t seed = 0) {
  Image img(w, h);
  const SphereMap map(Projection::Equirect, w, h);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const uint64_t k = static_cast<uint64_t>(r) * w + c;
      const double u = (hash_ids(seed, k, 77) >> 11) * 0x1p-53 * 2 - 1;
      img.at(c, r) = room.radiance(p, map.pixel_direction(c, r)) * static_cast<float>(1 + noise * u);
    }
  return img;
}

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
      m.probes.push_back(e);
      imgs.push_back(room_probe(room, e.position, 512, 256));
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
    PixelMasks masks = split_direct_indirect(full).masks;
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

// The features' face size at large probes (issue [10] item 1: choose the face resolution by
// measurement). An analytic L-shaped room on a 5x5 grid (PF_BENCH_FACE_GRID=N: N x N) at PF_BENCH_FACE_CAPTURE=WxH (default
// 2048x1024), 2% per-pixel noise: SyntheticRoom's default over +-250 mm, or with
// PF_BENCH_FACE_ROOM=bench the BuildAtSize room over +-400 mm. The whole indirect build with the face
// size given as the argument (0: the default): the features' seconds, stereo points, the bounding
// mesh's radial error against the room (median, p90 over 4000 directions) and the held-out indirect
// error of five probes off the grid (predicted and rendered noise-free at 512x256).

struct FaceSizeCapture {
  SyntheticRoom room;
  std::shared_ptr<Capture> cap;
  PixelMasks masks;
  std::vector<Vec3> held;
  std::vector<Image> truth;
  SphereMap eval_map{Projection::Equirect, 512, 256};
};
const FaceSizeCapture& face_size_capture() {
  static const FaceSizeCapture fc = [] {
    FaceSizeCapture f;
    int w = 2048, h = 1024;
    if (const char* e = std::getenv("PF_BENCH_FACE_CAPTURE"); e && *e) std::sscanf(e, "%dx%d", &w, &h);
    int n = 5;
    if (const char* g = std::getenv("PF_BENCH_FACE_GRID"); g && *g) n = std::max(2, std::atoi(g));
    double half = 250;
    if (const char* r = std::getenv("PF_BENCH_FACE_ROOM"); r && std::string(r) == "bench")
      f.room = bench::bench_room(), half = 400;
    Manifest m;
    std::vector<Image> imgs(static_cast<size_t>(n) * n);
    for (int k = 0; k < n * n; ++k) {
      ProbeEntry e;
      e.id = "p" + std::to_string(k);
      e.position = Vec3(half * (-1 + 2.0 * (k % n) / (n - 1)), half * (-1 + 2.0 * (k / n) / (n - 1)), 0);
      m.probes.push_back(e);
    }
    tbb::parallel_for(0, n * n, [&](int k) { imgs[k] = room_probe(f.room, m.probes[k].position, w, h, 0.02, k); });
    f.cap = std::make_shared<Capture>(make_capture(std::move(m), std::move(imgs)));
    f.masks = threshold_masks(*f.cap, 50.0);
    for (Vec3 q : {Vec3(-180, 60, 0), Vec3(40, -190, 0), Vec3(150, 170, 0), Vec3(-60, -70, 0), Vec3(210, -20, 0)})
      f.held.push_back(q * (half / 250));
    for (const auto& p : f.held) f.truth.push_back(room_probe(f.room, p, 512, 256));
    return f;
  }();
  return fc;
}

// The indirect build of the face-size capture with `opts`, its cost and accuracy as counters.
void measure_indirect(benchmark::State& state, const IndirectOptions& opts) {
  const FaceSizeCapture& fc = face_size_capture();
  for (auto _ : state) {
    IndirectLight light = build_indirect(*fc.cap, fc.masks, opts);
    std::vector<double> e;
    for (const Vec3& d : fibonacci_directions(4000)) {
      const double truth = fc.room.trace(light.centre(), d);
      e.push_back(std::abs(light.depth(d) - truth) / truth);
    }
    std::sort(e.begin(), e.end());
    std::vector<ProbeErrors> errs;
    for (size_t i = 0; i < fc.held.size(); ++i)
      errs.push_back(probe_errors(predict_probe(light, fc.held[i], fc.eval_map), fc.truth[i], fc.eval_map));
    state.counters["features_s"] = light.report.seconds_features;
    state.counters["stereo_s"] = light.report.seconds_stereo;
    state.counters["features"] = static_cast<double>(light.report.stereo.features);
    state.counters["points"] = static_cast<double>(light.report.stereo.points);
    state.counters["radial_med"] = e[e.size() / 2];
    state.counters["radial_p90"] = e[static_cast<size_t>(0.9 * (e.size() - 1))];
    state.counters["heldout_ind"] = summarise(errs).indirect;
  }
}

void BM_IndirectFaceSize(benchmark::State& state) {
  IndirectOptions opts;
  opts.progress = false;
  opts.features.face_size = static_cast<int>(state.range(0));
  measure_indirect(state, opts);
}
BENCHMARK(BM_IndirectFaceSize)
    ->Name("IndirectFaceSize")
    ->Arg(0)->Arg(512)->Arg(384)->Arg(256)->Arg(192)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

// Which probes the stereo features (issue [10] item 1: choose the pairs by measurement): the
// face-size capture (set PF_BENCH_FACE_GRID, PF_BENCH_FACE_CAPTURE, PF_BENCH_FACE_ROOM) built with
// the features of at most this many probes spread over it (0: every probe); the texture reads all.
void BM_IndirectFeatureProbes(benchmark::State& state) {
  IndirectOptions opts;
  opts.progress = false;
  opts.max_feature_probes = static_cast<int>(state.range(0));
  measure_indirect(state, opts);
}
BENCHMARK(BM_IndirectFeatureProbes)
    ->Name("IndirectFeatureProbes")
    ->Arg(0)->Arg(49)->Arg(36)->Arg(25)->Arg(16)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace
}  // namespace pf
