// The C++ side of the Python Li target (docs/benchmarks.md, "Python and report"): the same parallel
// batch kernel the binding calls (src/python/parallel_li.h), on 10^6 rays from the same distribution
// as bench/python_bench.py: points uniform over the capture's bounding box lifted 0..100 units above
// it, directions uniform on the sphere. Needs the two_lights data set (PROBEFIELD_DATA, default
// ../shared/data beside the source tree).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <random>

#include <unistd.h>

#include "bench/bench_util.h"
#include "direct/direct_builder.h"
#include "field/field_factory.h"
#include "field/nonuniform_field.h"
#include "segment/fill.h"
#include "python/parallel_li.h"

namespace {
namespace fs = std::filesystem;


struct Setup {
  std::shared_ptr<const pf::Capture> capture;
  std::map<std::string, std::unique_ptr<pf::IlluminationField>> fields;
  std::vector<pf::Vec3> x, w;
  std::vector<pf::Rgb> out;
};

Setup* setup() {
  static std::unique_ptr<Setup> s;
  if (s) return s.get();
  fs::path manifest = pf::bench::data_dir() / "two_lights" / "manifest.json";
  if (!fs::exists(manifest)) return nullptr;
  s = std::make_unique<Setup>();
  s->capture = std::make_shared<pf::Capture>(pf::load_capture(manifest));
  for (const char* f : {"uniform", "nearest", "single"})
    s->fields[f] = pf::make_capture_field(s->capture, pf::FieldRequest{f, ""});
  // The non-uniform field as `probefield build` writes it (default options), opened from the file.
  {
    pf::DirectBuildOptions opt;
    opt.progress = false;
    pf::DirectBuildResult b = pf::build_direct(*s->capture, opt);
    pf::Capture icap = pf::indirect_capture(*s->capture, b.used_masks);
    fs::path tmp = fs::temp_directory_path() / ("probefield_bench_" + std::to_string(::getpid()) + ".pfield");
    pf::write_pfield(tmp, *s->capture, b, pf::capture_power(icap));
    s->fields["nonuniform"] = pf::open_field(tmp, pf::FieldRequest{"nonuniform", ""}).field;
    fs::remove(tmp);
  }
  pf::Vec3 lo(1e300, 1e300, 1e300), hi(-1e300, -1e300, -1e300);
  for (const auto& p : s->capture->probes) lo = pf::min(lo, p.position), hi = pf::max(hi, p.position);
  const size_t n = 1'000'000;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g;
  s->x.resize(n), s->w.resize(n), s->out.resize(n);
  for (size_t i = 0; i < n; ++i) {
    s->x[i] = {lo.x + (hi.x - lo.x) * u(rng), lo.y + (hi.y - lo.y) * u(rng), lo.z + 100.0 * u(rng)};
    pf::Vec3 d;
    do d = {g(rng), g(rng), g(rng)};
    while (pf::length(d) < 1e-6);
    s->w[i] = pf::normalize(d);
  }
  return s.get();
}

// Wall-clock rate (items_per_second) and, through MeasureProcessCPUTime, the CPU time of all threads
// (cpu_time), which bench/python_bench.py uses for a comparison that other load on the machine
// disturbs less.
void BM_ParallelLi(benchmark::State& state, const char* field) {
  Setup* s = setup();
  if (!s) {
    state.SkipWithError("two_lights not found (set PROBEFIELD_DATA)");
    return;
  }
  const auto& f = *s->fields.at(field);
  for (auto _ : state) {
    pf::parallel_li(f, s->x.data(), 1, s->w.data(), s->out.data(), s->x.size());
    benchmark::DoNotOptimize(s->out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * int64_t(s->x.size()));
}

BENCHMARK_CAPTURE(BM_ParallelLi, nonuniform, "nonuniform")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK_CAPTURE(BM_ParallelLi, uniform, "uniform")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK_CAPTURE(BM_ParallelLi, nearest, "nearest")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK_CAPTURE(BM_ParallelLi, single, "single")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

}  // namespace
