// Probe decoding throughput and Li query rates of the baseline fields (issue [1]).
//   probefield_bench --benchmark_filter='Decode|BaselineLi'
#include <benchmark/benchmark.h>

#include "core/allocator.h"

#include <filesystem>
#include <memory>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "field/probe_fields.h"
#include "io/image_io.h"

namespace pf {
namespace {

// Decodes every probe of two_lights on one thread; bytes are the decoded float RGB bytes, the same
// measure scripts/bench_decode.sh gives oiiotool.
void BM_DecodeProbes(benchmark::State& state) {
  Manifest m = load_manifest(bench::data_dir() / "two_lights" / "manifest.json");
  size_t bytes = 0;
  for (auto _ : state) {
    for (const auto& p : m.probes) {
      Image img = read_image(p.image);
      bytes += img.size() * sizeof(Rgb);
      benchmark::DoNotOptimize(img.pixels.data());
    }
  }
  state.SetBytesProcessed(static_cast<int64_t>(bytes));
  state.counters["probes/s"] = benchmark::Counter(static_cast<double>(m.probes.size()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_DecodeProbes)->Unit(benchmark::kMillisecond);

std::shared_ptr<const Capture> two_lights() {
  static auto cap = std::make_shared<const Capture>(load_capture(bench::data_dir() / "two_lights" / "manifest.json"));
  return cap;
}

template <class Field>
void BM_BaselineLi(benchmark::State& state) {
  auto cap = two_lights();
  Field field(cap);
  // Random points over the stage (some above and below the capture plane) and random directions.
  const int n = 4096;
  std::vector<Vec3> xs, ws;
  bench::random_stage_rays(n, &xs, &ws);
  float acc = 0;
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) acc += field.Li(xs[i], ws[i]).g;
  }
  benchmark::DoNotOptimize(acc);
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_BaselineLi<SingleProbeField>)->Name("BaselineLi/single");
BENCHMARK(BM_BaselineLi<NearestProbeField>)->Name("BaselineLi/nearest");
BENCHMARK(BM_BaselineLi<UniformLightField>)->Name("BaselineLi/uniform");

}  // namespace
}  // namespace pf

// BENCHMARK_MAIN with the CLI's allocator tuning, so the benchmarks time what `probefield` does.
int main(int argc, char** argv) {
  pf::keep_freed_memory();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
