// HDR merge throughput (issue 6 target: >= 50 Mpixel/s of output per core, decoding excluded).
//   probefield_bench --benchmark_filter='Merge'
// Brackets are synthesised in memory (8 exposures 1/256..1 s through the film response of
// capture/bracket_synth.h); items = output pixels; merge_rows runs on the calling thread only, so the
// rate is per core. OpenCV's MergeDebevec (8-bit only) is measured through its wrapper, which adds the
// conversion to and from cv::Mat, with whatever threads OpenCV uses.
#include <benchmark/benchmark.h>

#include "capture/bracket_synth.h"
#include "capture/hdr_merge.h"
#include "capture/hdr_realistic.h"
#include "capture/noise_model.h"
#include "core/rng.h"
#include "io/image_io.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>

#include "bench_util.h"

namespace pf {
namespace {

BracketImages bench_brackets(int bits, int w, int h) {
  Image img(w, h);
  Rng rng(1, 2);
  for (auto& p : img.pixels) {
    // Log-uniform radiance over ~16 stops, so every exposure has clipped, black and valid votes.
    double e = std::exp2(-12 + 16 * rng.uniform());
    p = Rgb(float(e), float(e * (0.8 + 0.4 * rng.uniform())), float(e * (0.8 + 0.4 * rng.uniform())));
  }
  SyntheticCamera cam{film_response, 1.0, bits, 0.5, 3};
  return synthesize_brackets(img, geometric_exposures(1.0 / 256, 1.0, 8), cam);
}

// Args: bits, weighting (0: hat, the merge before issue 13; 1: noise-aware, today's default).
void BM_MergeOneCore(benchmark::State& state) {
  const int bits = static_cast<int>(state.range(0));
  const bool noise = state.range(1) != 0;
  const BracketImages set = bench_brackets(bits, 1024, 512);
  SyntheticCamera cam{film_response, 1.0, bits, 0, 1};
  ResponseCurve curve = true_response(cam);
  curve.noise = NoiseModel{20.0, 1.0, 0.0, 0, "given"};
  HdrMerger merger(curve, noise ? MergeWeighting::noise : MergeWeighting::hat);
  Image out(set.width, set.height);
  for (auto _ : state) {
    MergeStats st;
    merger.merge_rows(set, 0, set.height, out, &st);
    benchmark::DoNotOptimize(out.pixels.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(out.size()));
  state.SetLabel(std::to_string(bits) + "-bit, 8 exposures, 1024x512, " + (noise ? "noise" : "hat") + " weights");
}
BENCHMARK(BM_MergeOneCore)->Args({8, 0})->Args({8, 1})->Args({16, 0})->Args({16, 1})->Unit(benchmark::kMillisecond);

void BM_MergeAllThreads(benchmark::State& state) {
  const BracketImages set = bench_brackets(8, 1024, 512);
  HdrMerger merger(true_response(SyntheticCamera{film_response, 1.0, 8, 0, 1}));
  for (auto _ : state) {
    Image out = merger.merge(set);
    benchmark::DoNotOptimize(out.pixels.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(set.width) * set.height);
}
BENCHMARK(BM_MergeAllThreads)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_MergeOpenCVDebevec(benchmark::State& state) {
  const BracketImages set = bench_brackets(8, 1024, 512);
  ResponseCurve curve = true_response(SyntheticCamera{film_response, 1.0, 8, 0, 1});
  for (auto _ : state) {
    Image out = merge_opencv_debevec(set, curve);
    benchmark::DoNotOptimize(out.pixels.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(set.width) * set.height);
}
BENCHMARK(BM_MergeOpenCVDebevec)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RecoverResponse(benchmark::State& state) {
  std::vector<BracketImages> sets;
  for (int k = 0; k < 8; ++k) {
    BracketImages b = bench_brackets(static_cast<int>(state.range(0)), 256, 128);
    sets.push_back(response_candidates(b, 1000, k));
  }
  for (auto _ : state) {
    ResponseCurve c = recover_response(sets);
    benchmark::DoNotOptimize(c.log[0].data());
  }
}
BENCHMARK(BM_RecoverResponse)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);

// Issue 13's table at the issue's size: four two_lights probes upsampled to 512x256, two as PNG, two
// as JPEG (capture/hdr_realistic.h). One iteration; the rows are printed and kept as counters
// (percent). The HdrRealistic tests run the same measurement on fewer, smaller probes.
void BM_HdrIssueTable(benchmark::State& state) {
  const auto data = bench::data_dir() / "two_lights";
  if (!std::filesystem::exists(data / "probes" / "p000.exr")) {
    state.SkipWithError("two_lights not found (set PROBEFIELD_DATA)");
    return;
  }
  const auto dir = std::filesystem::temp_directory_path() / ("pf_hdr_table_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::vector<Image> radiance;
  for (const char* id : {"p000", "p016", "p024", "p040"})
    radiance.push_back(upsample2(read_image(data / "probes" / (std::string(id) + ".exr"))));
  std::vector<HdrTableRow> rows;
  ResponseCurve ours;
  for (auto _ : state) {
    const RealisticSet s = make_realistic_set(radiance, {2, 3}, dir);
    rows = hdr_issue_table(s, &ours);
  }
  std::filesystem::remove_all(dir);
  const auto figures = hdr_issue_figures();
  std::printf("| merge of the same brackets | median | p90 | issue's table | seconds |\n|---|---|---|---|---|\n");
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    std::printf("| %s | %.2f%% | %.2f%% | ", r.name.c_str(), 100 * r.error.median, 100 * r.error.p90);
    if (figures[i].median > 0) std::printf("%.2f%% / %.2f%%", 100 * figures[i].median, 100 * figures[i].p90);
    std::printf(" | %.1f |\n", r.seconds);
    state.counters["median" + std::to_string(i)] = 100 * r.error.median;
    state.counters["p90_" + std::to_string(i)] = 100 * r.error.p90;
  }
  std::printf("%zu values; noise model of today's curve: gain %.4g e-/code, read %.3g codes, relative %.3g\n",
              rows.back().error.values, ours.noise.gain, ours.noise.read_noise, ours.noise.relative);
}
BENCHMARK(BM_HdrIssueTable)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

// The calibration of the synthetic brackets' difficulty against the issue's table, on real HDR
// panoramas (capture/hdr_realistic.h: studio_light_panorama, calibration_captures): four captures of
// four panoramas at the issue's 512x256 (two PNG, two JPEG; each scene metered on its own), noise
// seeds 1..PF_CALIB_SEEDS (default 2). Prints each capture's rows and the rows pooled over all
// captures and seeds, against the issue's figures.
void BM_HdrCalibration(benchmark::State& state) {
  if (studio_light_dir().empty()) {
    state.SkipWithError("studio-light panoramas not found (blender-data; or set PROBEFIELD_PANORAMAS)");
    return;
  }
  const char* env = std::getenv("PF_CALIB_SEEDS");
  const int seeds = env ? std::max(1, std::atoi(env)) : 2;
  const auto dir = std::filesystem::temp_directory_path() / ("pf_hdr_calib_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto figures = hdr_issue_figures();
  std::vector<ErrorPool> pooled(6);
  std::vector<std::string> names;
  for (auto _ : state) {
    for (const auto& cap : calibration_captures()) {
      std::vector<Image> radiance;
      for (const auto& n : cap.panoramas) radiance.push_back(studio_light_panorama(n, 512));
      for (int seed = 1; seed <= seeds; ++seed) {
        SyntheticCamera cam = toe_shoulder_camera();
        cam.seed = static_cast<uint64_t>(seed);
        const RealisticSet s = make_realistic_set(radiance, cap.jpeg, dir, cam, 8, true);
        std::vector<ErrorPool> pools;
        const auto rows = hdr_issue_table(s, nullptr, &pools);
        std::printf("%s,%s png, %s,%s jpeg, seed %d:", cap.panoramas[0].c_str(), cap.panoramas[1].c_str(),
                    cap.panoramas[2].c_str(), cap.panoramas[3].c_str(), seed);
        for (const auto& r : rows) std::printf(" %.2f/%.2f", 100 * r.error.median, 100 * r.error.p90);
        std::printf("  (ours p90 / OpenCV p90 %.2f)\n", rows[5].error.p90 / rows[0].error.p90);
        if (names.empty())
          for (const auto& r : rows) names.push_back(r.name);
        for (size_t i = 0; i < pools.size(); ++i) pooled[i].merge(pools[i]);  // each with its capture's scale
      }
    }
  }
  std::filesystem::remove_all(dir);
  std::printf("pooled over %zu captures x %d seeds:\n| merge of the same brackets | median | p90 | issue's table | off by |\n|---|---|---|---|---|\n",
              calibration_captures().size(), seeds);
  for (size_t i = 0; i < pooled.size(); ++i) {
    const double m = pooled[i].quantile(0.5), p = pooled[i].quantile(0.9);
    std::printf("| %s | %.2f%% | %.2f%% | ", names[i].c_str(), 100 * m, 100 * p);
    if (figures[i].median > 0)
      std::printf("%.2f%% / %.2f%% | %+.0f%% / %+.0f%%", 100 * figures[i].median, 100 * figures[i].p90,
                  100 * (m / figures[i].median - 1), 100 * (p / figures[i].p90 - 1));
    else
      std::printf(" |");
    std::printf(" |\n");
    state.counters["median" + std::to_string(i)] = 100 * m;
    state.counters["p90_" + std::to_string(i)] = 100 * p;
  }
}
BENCHMARK(BM_HdrCalibration)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

// The JPEG gap's decomposition (issue 13's "JPEG within 1.2x of PNG"): the two probes of the
// HdrRealistic tests (two_lights p000, p024 upsampled to 512x256), all PNG and all JPEG, camera noise
// seeds 1 and 2; `merge` (recovered curve, each probe by its own noise model), the recovered curve with
// red and blue tied to green by the truth (their mean ln offsets over codes 25-225), and the true
// response with noise-aware, hat and hat x dt weights. Prints the rows.
void BM_HdrJpegGap(benchmark::State& state) {
  const auto data = bench::data_dir() / "two_lights";
  if (!std::filesystem::exists(data / "probes" / "p000.exr")) {
    state.SkipWithError("two_lights not found (set PROBEFIELD_DATA)");
    return;
  }
  const auto dir = std::filesystem::temp_directory_path() / ("pf_hdr_jpeg_gap_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::vector<Image> radiance;
  for (const char* id : {"p000", "p024"})
    radiance.push_back(upsample2(read_image(data / "probes" / (std::string(id) + ".exr"))));
  for (auto _ : state) {
    for (uint64_t seed : {1, 2})
      for (bool jpeg : {false, true}) {
        SyntheticCamera cam = toe_shoulder_camera();
        cam.seed = seed;
        const RealisticSet s = make_realistic_set(radiance, jpeg ? std::vector<int>{0, 1} : std::vector<int>{}, dir, cam);
        const ResponseCurve t0 = true_response(s.cam), ours = recover_response(s.sets);
        ResponseCurve truth = t0, tied = ours;
        truth.noise = estimate_noise(s.sets, t0);
        double off[3] = {0, 0, 0};
        for (int ch = 0; ch < 3; ++ch)
          for (int z = 25; z <= 225; ++z) off[ch] += (ours.log_exposure(ch, z) - t0.log_exposure(ch, z)) / 201;
        for (int ch = 0; ch < 3; ++ch)
          for (auto& v : tied.log[ch]) v -= off[ch] - off[1];
        auto err = [&](const ResponseCurve& c, MergeWeighting w) {
          return hdr_error(merge_set(s, c, w), s.truth, s.exposures.front(), s.exposures.back());
        };
        const std::pair<const char*, HdrError> rows[] = {
            {"merge (recovered)", err(ours, MergeWeighting::noise)},
            {"recovered, channels tied by the truth", err(tied, MergeWeighting::noise)},
            {"true response, noise-aware", err(truth, MergeWeighting::noise)},
            {"true response, hat", err(truth, MergeWeighting::hat)},
            {"true response, hat x dt", err(truth, MergeWeighting::hat_exposure)}};
        std::printf("%s, camera seed %d: channels red-green %+.4f, blue-green %+.4f\n", jpeg ? "JPEG" : "PNG",
                    static_cast<int>(seed), off[0] - off[1], off[2] - off[1]);
        for (const auto& [name, e] : rows) std::printf("  | %s | %.2f%% | %.2f%% |\n", name, 100 * e.median, 100 * e.p90);
      }
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_HdrJpegGap)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace pf
