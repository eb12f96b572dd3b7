// The direct part of the non-uniform field (issue [3]):
//   probefield_bench --benchmark_filter='Direct'
//  - DirectBuild: the direct part of `build` (split .. triangulation) on two_lights, beside
//    DecodeProbes (foundation_bench) for the <= 2x target;
//  - DirectLi: single-thread Li of the direct part on rays aimed at the lights (from random stage
//    points toward random points of each truth light's extent); the counter `hit` is the fraction
//    of rays that hit a cluster;
//  - DecodeLargeProbes / DirectBuildLarge: a 100-probe 1024x512 synthetic capture written as half
//    ZIP EXR, decoded as `build` loads captures, then built; `x_decode` = build / decode.
#include <benchmark/benchmark.h>

#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "core/error.h"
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
struct LargeCapture {
  Manifest manifest;
  std::vector<Image> images;
};

const LargeCapture& large_images() {
  static LargeCapture lc = [] {
    struct S {
      Vec3 c;
      double r;
      float L;
    };
    std::vector<S> lights = {{{0, 0, 900}, 200, 50}, {{-300, 200, 300}, 15, 900}, {{250, -150, 500}, 25, 700},
                             {{100, 350, 700}, 30, 600}};
    const int W = 1024, H = 512, n = 10;
    LargeCapture out;
    Manifest& m = out.manifest;
    std::vector<Image>& imgs = out.images;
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
    return out;
  }();
  return lc;
}

const Capture& large_capture() {
  static Capture cap = make_capture(large_images().manifest, large_images().images);
  return cap;
}

// The large capture's probes written once as real captures are stored (half float RGB, ZIP, as
// Blender writes them and as two_lights is), in a temporary folder removed at exit; the manifest
// names the files. io/image_io's write_exr writes 32-bit float only (for the project's own
// outputs), so the half files are written with OIIO directly here: float files would be twice as
// large and slower to decode, flattering the build/decode ratio.
struct LargeExrDir {
  std::filesystem::path dir;
  Manifest manifest;
  size_t bytes_on_disk = 0;
  ~LargeExrDir() {
    std::error_code ec;
    if (!dir.empty()) std::filesystem::remove_all(dir, ec);
  }
};

const LargeExrDir& large_exr_dir() {
  static LargeExrDir d = [] {
    LargeExrDir out;
    const LargeCapture& lc = large_images();
    out.dir = std::filesystem::temp_directory_path() / ("probefield_bench_large_" + std::to_string(::getpid()));
    std::filesystem::create_directories(out.dir);
    out.manifest = lc.manifest;
    for (size_t i = 0; i < lc.images.size(); ++i) {
      const Image& img = lc.images[i];
      auto path = out.dir / (out.manifest.probes[i].id + ".exr");
      OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::HALF);
      spec.channelnames = {"R", "G", "B"};
      spec.attribute("compression", "zip");
      auto o = OIIO::ImageOutput::create(path.string());
      if (!o || !o->open(path.string(), spec) || !o->write_image(OIIO::TypeDesc::FLOAT, img.pixels.data()) ||
          !o->close())
        throw Error(path.string() + ": cannot write the benchmark probe");
      out.manifest.probes[i].image = path;
      out.bytes_on_disk += std::filesystem::file_size(path);
    }
    return out;
  }();
  return d;
}

using BenchClock = std::chrono::steady_clock;
double seconds_since(BenchClock::time_point t) {
  return std::chrono::duration<double>(BenchClock::now() - t).count();
}

// Decoding the large capture's probes from EXR the way `build` loads a capture (load_capture: one
// task per probe over the TBB pool, validation included): the reference of the <= 2x target.
void BM_DecodeLargeProbes(benchmark::State& state) {
  const LargeExrDir& d = large_exr_dir();
  for (auto _ : state) {
    Capture cap = load_capture(d.manifest);
    benchmark::DoNotOptimize(cap.probes.data());
  }
  state.counters["MB_on_disk"] = d.bytes_on_disk / 1e6;
}
BENCHMARK(BM_DecodeLargeProbes)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// The build of the direct part on the large capture decoded from its EXR files, beside the decode
// itself in the same run (both on the TBB pool): `x_decode` = build / decode is the <= 2x target.
// The build runs on the decoded (half-quantised) images, as `build` would.
void BM_DirectBuildLarge(benchmark::State& state) {
  const LargeExrDir& d = large_exr_dir();
  DirectBuildResult b;
  double decode = 0, build = 0;
  for (auto _ : state) {
    auto t0 = BenchClock::now();
    Capture cap = load_capture(d.manifest);
    double dt = seconds_since(t0);
    t0 = BenchClock::now();
    b = build_direct(cap, quiet());
    double bt = seconds_since(t0);
    benchmark::DoNotOptimize(b.direct.point_count());
    state.SetIterationTime(bt);
    decode += dt, build += bt;
  }
  const Capture& cap = large_capture();
  state.counters["s_decode"] = decode / state.iterations();
  state.counters["s_build"] = build / state.iterations();
  state.counters["x_decode"] = build / decode;
  state.counters["direct_rays"] = static_cast<double>(b.direct_rays);
  state.counters["blobs"] = static_cast<double>(b.blobs);
  state.counters["clusters"] = static_cast<double>(b.direct.clusters().size());
  state.counters["points"] = static_cast<double>(b.direct.point_count());
  state.counters["points_before_decimation"] = static_cast<double>(b.points_before_decimation);
  for (const auto& t : b.times) state.counters["s_" + t.name] = t.seconds;
  ByteWriter w;
  b.direct.serialize(w);
  state.counters["direct_bytes_pct_of_raw"] = 100.0 * w.data().size() / cap.raw_bytes();
  // PF_BENCH_DUMP=FILE writes the serialised direct part, to compare builds (cmp) across changes.
  if (const char* dump = std::getenv("PF_BENCH_DUMP"); dump && *dump) {
    std::ofstream f(dump, std::ios::binary);
    f.write(reinterpret_cast<const char*>(w.data().data()), static_cast<std::streamsize>(w.data().size()));
  }
}
BENCHMARK(BM_DirectBuildLarge)->Unit(benchmark::kMillisecond)->Iterations(3)->UseManualTime();

}  // namespace
}  // namespace pf
