// The whole build at capture sizes (issue [10]): an analytic textured L-shaped room with four ceiling
// lights (indirect/synthetic_room, no path tracing, so it is quick to make), N x N probes written as
// half-float ZIP EXR with 2% per-pixel noise (so the files compress like renders, not like flat
// tiles), then in every iteration, in this order:
//   yardstick: one plain single-threaded OpenImageIO read of the probe files into a reused float
//              buffer (ImageInput, one pass), with OpenEXR's worker pool off (see yardstick_read);
//              the same read with the pool on (OIIO's default) is timed too, as s_read_exr_pool;
//   load:      load_capture (decoding, validation, clamping; one task per probe on every core);
//   build:     build_field (split .. direct .. indirect .. .pfield), each stage's time.
// Counters: each stage in seconds and as a multiple of the yardstick (x_...), peak RSS of the process
// (ru_maxrss). The files are removed at exit.
//   PF_BENCH_CAPTURE=NxWxH probefield_bench --benchmark_filter=BuildAtSize --benchmark_counters_tabular=true
// (default 9x512x256: 81 probes; 9x2048x1024 is the paper camera's size; NXxNYxWxH for a grid of
// NX x NY, e.g. the issue's 200 probes, 20x10x2048x1024). Probes over PF_BENCH_RESIDENT_MB (default
// 1024, as `build --resident-probes`) go to a scratch file (core/probe_spill.h). PF_BENCH_KEEP_DIR=DIR
// keeps the capture (with its manifest.json) in DIR, to time `probefield build` on the same files.
// PF_BENCH_MANIFEST=FILE times an existing capture instead (the issue's 9x9 window room:
// `probefield simulate builtin:window_room --grid 9x9 --size 512x256 -o DIR`).
#include <benchmark/benchmark.h>

#include <OpenImageIO/imageio.h>
#include <sys/resource.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "core/error.h"
#include "core/rng.h"
#include "direct/direct_builder.h"
#include "field/field_builder.h"
#include "indirect/synthetic_room.h"
#include "io/image_io.h"
#include "occluders/occluder_builder.h"

namespace pf {
namespace {

struct SizeSpec {
  int nx = 9, ny = 9, width = 512, height = 256;
};

// NxWxH (an N x N grid) or NXxNYxWxH (the issue's 200 probes: 20x10x2048x1024).
SizeSpec size_from_env() {
  SizeSpec s;
  if (const char* e = std::getenv("PF_BENCH_CAPTURE"); e && *e) {
    const int got = std::sscanf(e, "%dx%dx%dx%d", &s.nx, &s.ny, &s.width, &s.height);
    if (got == 3) s.height = s.width, s.width = s.ny, s.ny = s.nx;
    if ((got != 3 && got != 4) || s.nx < 2 || s.ny < 2 || s.width < 16 || s.height < 8)
      throw Error(std::string("PF_BENCH_CAPTURE: expected NxWxH or NXxNYxWxH, got ") + e);
  }
  return s;
}

struct BenchCapture {
  std::filesystem::path dir;
  Manifest manifest;
  size_t bytes_on_disk = 0;
  bool keep = false;
  ~BenchCapture() {
    std::error_code ec;
    if (!dir.empty() && !keep) std::filesystem::remove_all(dir, ec);
  }
};

// manifest.json beside the probes, so `probefield build` (any version) can be timed on the same files.
void write_manifest(const BenchCapture& bc) {
  nlohmann::json j = {{"units", "mm"}, {"projection", "equirect"}, {"probes", nlohmann::json::array()}};
  for (const auto& e : bc.manifest.probes)
    j["probes"].push_back({{"id", e.id}, {"position", {e.position.x, e.position.y, e.position.z}},
                           {"image", e.image.filename().string()}});
  std::ofstream(bc.dir / "manifest.json") << j.dump(1);
}

const BenchCapture& bench_capture() {
  static BenchCapture bc = [] {
    // PF_BENCH_MANIFEST=FILE: an existing capture (e.g. `probefield simulate builtin:window_room
    // --grid 9x9 --size 512x256`), read where it is and left alone.
    if (const char* m = std::getenv("PF_BENCH_MANIFEST"); m && *m) {
      BenchCapture given;
      given.manifest = load_manifest(m);
      given.keep = true;
      for (const auto& e : given.manifest.probes) given.bytes_on_disk += std::filesystem::file_size(e.image);
      return given;
    }
    const SizeSpec sz = size_from_env();
    const SyntheticRoom room = bench::bench_room();
    BenchCapture out;
    // PF_BENCH_KEEP_DIR=DIR: write the capture there and leave it (remove it yourself).
    if (const char* k = std::getenv("PF_BENCH_KEEP_DIR"); k && *k) out.dir = k, out.keep = true;
    else out.dir = std::filesystem::temp_directory_path() / ("probefield_bench_size_" + std::to_string(::getpid()));
    std::filesystem::create_directories(out.dir);
    const double half = 400;
    for (int iy = 0; iy < sz.ny; ++iy)
      for (int ix = 0; ix < sz.nx; ++ix) {
        ProbeEntry e;
        e.id = "p" + std::to_string(iy * sz.nx + ix);
        e.position = Vec3(-half + 2 * half * ix / (sz.nx - 1), -half + 2 * half * iy / (sz.ny - 1), 0);
        e.image = out.dir / (e.id + ".exr");
        out.manifest.probes.push_back(e);
      }
    out.manifest.path = out.dir / "manifest.json";
    const SphereMap map(Projection::Equirect, sz.width, sz.height);
    tbb::parallel_for(size_t(0), out.manifest.probes.size(), [&](size_t i) {
      const ProbeEntry& e = out.manifest.probes[i];
      std::vector<float> px(size_t(sz.width) * sz.height * 3);
      for (int r = 0; r < sz.height; ++r)
        for (int c = 0; c < sz.width; ++c) {
          Rgb L = room.radiance(e.position, map.pixel_direction(c, r));
          size_t k = size_t(r) * sz.width + c;
          float noise = 1.0f + 0.02f * static_cast<float>((hash_ids(i, k, 77) >> 11) * 0x1p-53 * 2 - 1);
          for (int ch = 0; ch < 3; ++ch) px[3 * k + ch] = L[ch] * noise;
        }
      OIIO::ImageSpec spec(sz.width, sz.height, 3, OIIO::TypeDesc::HALF);
      spec.channelnames = {"R", "G", "B"};
      spec.attribute("compression", "zip");
      auto o = OIIO::ImageOutput::create(e.image.string());
      if (!o || !o->open(e.image.string(), spec) || !o->write_image(OIIO::TypeDesc::FLOAT, px.data()) || !o->close())
        throw Error(e.image.string() + ": cannot write the benchmark probe");
    });
    for (const auto& e : out.manifest.probes) out.bytes_on_disk += std::filesystem::file_size(e.image);
    write_manifest(out);
    return out;
  }();
  return bc;
}

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Every probe file read once on this thread into one reused float buffer.
double plain_read(const Manifest& m) {
  std::vector<float> buf;
  auto t0 = Clock::now();
  for (const auto& e : m.probes) {
    auto in = OIIO::ImageInput::open(e.image.string());
    if (!in) throw Error(e.image.string() + ": cannot open: " + OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    buf.resize(size_t(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, buf.data()))
      throw Error(e.image.string() + ": cannot decode");
    in->close();
  }
  benchmark::DoNotOptimize(buf.data());
  return since(t0);
}

// The yardstick: the plain read on one thread. The issue defines it single-threaded, and by default
// OpenEXR decompresses every file on a pool of a worker a core; -1 is OpenImageIO's
// "single-threaded" (no OpenEXR workers).
double yardstick_read(const Manifest& m) {
  const ScopedExrThreads single(-1);
  return plain_read(m);
}

// The plain read as OpenImageIO does it by default (OpenEXR's pool on every core): the yardstick
// before 2026-12-21, kept beside it so the two can be compared.
double pooled_read(const Manifest& m) {
  const ScopedExrThreads pool(0);
  return plain_read(m);
}

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

// As `probefield build` decides: probes over PF_BENCH_RESIDENT_MB (default 1024, the CLI's
// --resident-probes) as halves go to a scratch file in the output's directory.
CaptureLoadOptions load_options(const Manifest& m, const std::filesystem::path& out) {
  CaptureLoadOptions lo;
  double limit_mb = 1024;
  if (const char* e = std::getenv("PF_BENCH_RESIDENT_MB"); e && *e) limit_mb = std::atof(e);
  lo.spill = static_cast<double>(estimate_raw_bytes(m)) > limit_mb * (1 << 20);
  lo.spill_dir = out.parent_path();
  return lo;
}

void BM_BuildAtSize(benchmark::State& state) {
  const BenchCapture& bc = bench_capture();
  const auto out = (bc.dir.empty() ? std::filesystem::temp_directory_path() : bc.dir) /
                   ("probefield_bench_" + std::to_string(::getpid()) + ".pfield");
  const CaptureLoadOptions lo = load_options(bc.manifest, out);
  for (auto _ : state) {
    const double yard = yardstick_read(bc.manifest);
    const double pooled = pooled_read(bc.manifest);
    auto t0 = Clock::now();
    Capture cap = load_capture(bc.manifest, lo);
    const double load = since(t0);
    FieldBuildOptions opt;
    opt.direct.progress = false;
    opt.indirect_options.progress = false;
    t0 = Clock::now();
    FieldBuildResult r = build_field(cap, out, opt);
    const double build = since(t0);
    state.SetIterationTime(load + build);
    auto put = [&](const std::string& name, double s) {
      state.counters["s_" + name] = s;
      state.counters["x_" + name] = s / yard;
    };
    state.counters["s_yardstick"] = yard;
    state.counters["s_read_exr_pool"] = pooled;
    put("load", load);
    put("direct", r.seconds_direct);
    put("occluders", r.seconds_occluders);
    if (r.indirect) {
      const IndirectReport& ir = r.indirect->report;
      put("features", ir.seconds_features);
      put("stereo", ir.seconds_stereo);
      put("mesh", ir.seconds_mesh);
      put("texture", ir.seconds_texture);
      state.counters["points"] = static_cast<double>(ir.stereo.points);
      state.counters["fallback"] = r.indirect->is_fallback() ? 1 : 0;
    }
    put("indirect", r.seconds_indirect);
    put("rest", build - r.seconds_direct - r.seconds_occluders - r.seconds_indirect - r.seconds_fill);
    put("total", load + build);
    state.counters["x_total_vs_pool"] = (load + build) / pooled;
  }
  state.counters["probes"] = static_cast<double>(bc.manifest.probes.size());
  state.counters["MB_on_disk"] = bc.bytes_on_disk / 1e6;
  state.counters["spilled"] = lo.spill ? 1 : 0;
  state.counters["peak_rss_MB"] = peak_rss_mb();
  std::error_code ec;
  std::filesystem::remove(out, ec);
}
// The yardstick alone (to set beside a `probefield build` of the same files, e.g. another
// version's, run in the same minutes): PF_BENCH_MANIFEST=FILE probefield_bench --benchmark_filter=Yardstick
void BM_Yardstick(benchmark::State& state) {
  const BenchCapture& bc = bench_capture();
  for (auto _ : state) state.SetIterationTime(yardstick_read(bc.manifest));
  state.counters["probes"] = static_cast<double>(bc.manifest.probes.size());
  state.counters["MB_on_disk"] = bc.bytes_on_disk / 1e6;
}
// Issue [10]'s loader budget (<= 0.6x the yardstick): load_capture (decode, validation, clamping,
// on every core) beside the yardstick in the same iteration:
//   PF_BENCH_MANIFEST=wr9/manifest.json probefield_bench --benchmark_filter=LoadAtSize
//     --benchmark_repetitions=5 --benchmark_counters_tabular=true
void BM_LoadAtSize(benchmark::State& state) {
  const BenchCapture& bc = bench_capture();
  for (auto _ : state) {
    const double yard = yardstick_read(bc.manifest);
    const double pooled = pooled_read(bc.manifest);
    const auto t0 = Clock::now();
    const Capture cap = load_capture(bc.manifest);
    const double s = since(t0);
    benchmark::DoNotOptimize(cap.probes.data());
    state.SetIterationTime(s);
    state.counters["s_yardstick"] = yard;
    state.counters["s_read_exr_pool"] = pooled;
    state.counters["x_load_vs_pool"] = s / pooled;
    state.counters["x_load"] = s / yard;
  }
  state.counters["probes"] = static_cast<double>(bc.manifest.probes.size());
}
BENCHMARK(BM_LoadAtSize)->Name("LoadAtSize")->Unit(benchmark::kSecond)->Iterations(3)->UseManualTime();

// Issue [8]'s occluder budget (<= 0.5x the yardstick): build_occluders alone, on the capture's
// direct part (built once), beside the yardstick in the same iteration. On a shared VM the
// repetitions' minima are the steadier reading:
//   PF_BENCH_MANIFEST=fp/manifest.json probefield_bench --benchmark_filter=OccluderBuild
//     --benchmark_repetitions=5 --benchmark_counters_tabular=true
// (fp: `probefield simulate builtin:foliage_point --spp 16 -o fp`).
void BM_OccluderBuild(benchmark::State& state) {
  const BenchCapture& bc = bench_capture();
  static const Capture cap = load_capture(bc.manifest);
  static const DirectBuildResult direct = [] {
    DirectBuildOptions o;
    o.progress = false;
    return build_direct(cap, o);
  }();
  OccluderOptions o;
  o.progress = false;
  for (auto _ : state) {
    const double yard = yardstick_read(bc.manifest);
    const double pooled = pooled_read(bc.manifest);
    const auto t0 = Clock::now();
    const OccluderBuildResult r = build_occluders(cap, direct.direct, direct.split.threshold, o);
    const double s = since(t0);
    state.SetIterationTime(s);
    state.counters["s_yardstick"] = yard;
    state.counters["x_occluders"] = s / yard;
    state.counters["x_occluders_vs_pool"] = s / pooled;
    state.counters["layers"] = static_cast<double>(r.occluders.layers.size());
  }
  state.counters["probes"] = static_cast<double>(bc.manifest.probes.size());
}
BENCHMARK(BM_OccluderBuild)->Name("OccluderBuild")->Unit(benchmark::kSecond)->Iterations(3)->UseManualTime();

BENCHMARK(BM_Yardstick)->Name("Yardstick")->Unit(benchmark::kSecond)->Iterations(3)->UseManualTime();

BENCHMARK(BM_BuildAtSize)->Name("BuildAtSize")->Unit(benchmark::kSecond)->Iterations(1)->UseManualTime();

}  // namespace
}  // namespace pf
