#include "capture/hdr_merge.h"

#include <spdlog/spdlog.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <optional>
#include <set>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define PF_MERGE_AVX2 1
#else
#define PF_MERGE_AVX2 0
#endif

#include "capture/noise_model.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "io/image_io.h"

namespace pf {
namespace fs = std::filesystem;

BracketImages load_brackets(const ProbeEntry& probe, const std::string& manifest_file) {
  const std::string where = manifest_file + ": probe " + probe.id;
  if (probe.brackets.empty()) throw Error(where + ": no brackets");
  BracketImages set;
  for (const auto& b : probe.brackets) {
    ImageInfo info;
    std::vector<uint16_t> codes;
    try {
      codes = read_image_codes(b.image, &info);
    } catch (const Error& e) {
      throw Error(where + ": " + e.what());
    }
    double exposure = b.exposure ? *b.exposure : info.exposure_time;
    if (!(exposure > 0) || !std::isfinite(exposure))
      throw Error(where + ": " + b.image.string() +
                  ": no exposure time (give \"exposure\" in the manifest or store EXIF ExposureTime)");
    if (set.codes.empty()) {
      set.width = info.width;
      set.height = info.height;
      set.bits = info.bits;
    } else if (info.width != set.width || info.height != set.height) {
      throw Error(where + ": " + b.image.string() + ": size " + std::to_string(info.width) + "x" +
                  std::to_string(info.height) + " differs from " + std::to_string(set.width) + "x" +
                  std::to_string(set.height) + " of " + set.files.front().string());
    } else if (info.bits != set.bits) {
      throw Error(where + ": " + b.image.string() + ": " + std::to_string(info.bits) + "-bit codes differ from " +
                  std::to_string(set.bits) + "-bit " + set.files.front().string());
    }
    set.exposures.push_back(exposure);
    set.codes.push_back(std::move(codes));
    set.files.push_back(b.image);
  }
  return set;
}

namespace {

// 16-bit noise weights are kept per 16 codes (4096 steps per channel): the weight is a smooth function
// of the code and any weights give an unbiased mean; the steps holding code 0 and the top code weigh 0
// (black and saturation, as codes 0 and 255 at 8 bits: the darkest and brightest 1/4096 of the range).
constexpr int kWeightShift16 = 4;

double top_taper(int z, int max_code) { return std::min(1.0, (max_code - z) / (0.25 * max_code)); }

// Solid angle of a pixel of row r of a W x H equirect probe.
double pixel_solid_angle(int r, int width, int height) {
  return (2 * M_PI / width) * (M_PI / height) * std::sin(M_PI * (r + 0.5) / height);
}

// 16-bit votes of values [k0, n3) of one row, pixel-major with the sums in registers. A vote of
// code z of channel c has the weight w = weight16(z) and adds (w f^-1(z)) vs_j to the numerator and
// w ws_j to the denominator. The f^-1 table (3 x 256 KB) and, for noise weights, a table of the
// weight per 16 codes (3 x 16 KB) together stay in a core's L2; pre-multiplied value and weight
// tables at every code (1.5 MB) did not and cost 5x (docs/benchmarks.md). Hat weights are computed.
struct Tables16 {
  const float* lin[3];
  const float* wq[3];  // null: hat weights min(z, max - z)
};

inline float weight16(const Tables16& t, int c, int z) {
  return t.wq[0] ? t.wq[c][z >> kWeightShift16] : static_cast<float>(std::min(z, 65535 - z));
}

void accumulate16_scalar(const uint16_t* const* srcs, size_t nexp, size_t base, size_t k0, size_t n3,
                         const float* vs, const float* ws, const Tables16& t, float* num, float* den) {
  size_t k = k0;
  for (; k + 3 <= n3; k += 3) {
    float n[3] = {0, 0, 0}, d[3] = {0, 0, 0};
    const int c0 = static_cast<int>(k % 3);
    for (size_t j = 0; j < nexp; ++j) {
      const uint16_t* src = srcs[j] + base + k;
      for (int i = 0; i < 3; ++i) {
        const int c = (c0 + i) % 3, z = src[i];
        const float w = weight16(t, c, z);
        n[i] += (w * t.lin[c][z]) * vs[j];
        d[i] += w * ws[j];
      }
    }
    for (int i = 0; i < 3; ++i) num[k + i] = n[i], den[k + i] = d[i];
  }
}

#if PF_MERGE_AVX2
bool cpu_has_avx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}

// The same sums, 24 values (8 pixels) per step with AVX2 gathers from the three channel tables laid
// end to end (lin_all_, wq_all_). Runtime-dispatched: the build targets baseline x86-64. Each lane
// does exactly the scalar operations in the same order (multiplies then adds, no FMA: the target does
// not enable it), so the result is bit-identical to accumulate16_scalar. Stores num / den in num.
// Returns where it stopped.
__attribute__((target("avx2"))) inline __m256 weight16_avx2(__m256i z, __m256i woff, const float* wq) {
  if (wq) return _mm256_i32gather_ps(wq, _mm256_add_epi32(_mm256_srli_epi32(z, kWeightShift16), woff), 4);
  return _mm256_cvtepi32_ps(_mm256_min_epi32(z, _mm256_sub_epi32(_mm256_set1_epi32(65535), z)));
}

__attribute__((target("avx2"))) size_t accumulate16_avx2(const uint16_t* const* srcs, size_t nexp, size_t base,
                                                          size_t n3, const float* vs, const float* ws,
                                                          const float* lin, const float* wq, float* num, float* den) {
  // Value k belongs to channel k % 3: table offsets of the three 8-lane groups of a 24-value step.
  const __m256i ch0 = _mm256_setr_epi32(0, 1, 2, 0, 1, 2, 0, 1), ch1 = _mm256_setr_epi32(2, 0, 1, 2, 0, 1, 2, 0),
                ch2 = _mm256_setr_epi32(1, 2, 0, 1, 2, 0, 1, 2);
  const __m256i off0 = _mm256_slli_epi32(ch0, 16), off1 = _mm256_slli_epi32(ch1, 16), off2 = _mm256_slli_epi32(ch2, 16);
  const int wbits = 16 - kWeightShift16;
  const __m256i w0 = _mm256_slli_epi32(ch0, wbits), w1 = _mm256_slli_epi32(ch1, wbits), w2 = _mm256_slli_epi32(ch2, wbits);
  size_t k = 0;
  for (; k + 24 <= n3; k += 24) {
    __m256 n0 = _mm256_setzero_ps(), n1 = n0, n2 = n0, d0 = n0, d1 = n0, d2 = n0;
    for (size_t j = 0; j < nexp; ++j) {
      const uint16_t* src = srcs[j] + base + k;
      const __m256 sv = _mm256_set1_ps(vs[j]), sw = _mm256_set1_ps(ws[j]);
      const __m256i z0 = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src)));
      const __m256i z1 = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src + 8)));
      const __m256i z2 = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src + 16)));
      const __m256 e0 = weight16_avx2(z0, w0, wq), e1 = weight16_avx2(z1, w1, wq), e2 = weight16_avx2(z2, w2, wq);
      const __m256 l0 = _mm256_i32gather_ps(lin, _mm256_add_epi32(z0, off0), 4);
      const __m256 l1 = _mm256_i32gather_ps(lin, _mm256_add_epi32(z1, off1), 4);
      const __m256 l2 = _mm256_i32gather_ps(lin, _mm256_add_epi32(z2, off2), 4);
      n0 = _mm256_add_ps(n0, _mm256_mul_ps(_mm256_mul_ps(e0, l0), sv));
      n1 = _mm256_add_ps(n1, _mm256_mul_ps(_mm256_mul_ps(e1, l1), sv));
      n2 = _mm256_add_ps(n2, _mm256_mul_ps(_mm256_mul_ps(e2, l2), sv));
      d0 = _mm256_add_ps(d0, _mm256_mul_ps(e0, sw));
      d1 = _mm256_add_ps(d1, _mm256_mul_ps(e1, sw));
      d2 = _mm256_add_ps(d2, _mm256_mul_ps(e2, sw));
    }
    // num receives the quotient (the same IEEE division as the scalar path); lanes with no vote
    // (den 0) hold inf/NaN here and are resolved by the caller from the codes.
    _mm256_storeu_ps(num + k, _mm256_div_ps(n0, d0));
    _mm256_storeu_ps(num + k + 8, _mm256_div_ps(n1, d1));
    _mm256_storeu_ps(num + k + 16, _mm256_div_ps(n2, d2));
    _mm256_storeu_ps(den + k, d0);
    _mm256_storeu_ps(den + k + 8, d1);
    _mm256_storeu_ps(den + k + 16, d2);
  }
  return k;
}
#endif

}  // namespace

HdrMerger::HdrMerger(const ResponseCurve& curve, MergeWeighting weighting)
    : curve_(curve), weighting_(weighting), max_code_(curve.max_code()) {
  if (weighting_ == MergeWeighting::noise && curve.noise.empty()) weighting_ = MergeWeighting::hat_exposure;
  CodeNoise cn;
  if (weighting_ == MergeWeighting::noise) cn = code_noise(curve, curve.noise);
  for (int c = 0; c < 3; ++c) {
    // The noise tables hold f^-1 already (the same values): a 16-bit table is 65 536 exponentials.
    linear_[c] = weighting_ == MergeWeighting::noise ? std::vector<float>(cn.x[c].begin(), cn.x[c].end())
                                                     : curve.linear_table(c);
    weight_[c].resize(linear_[c].size());
    value_[c].resize(linear_[c].size());
    for (int z = 0; z <= max_code_; ++z) {
      const float w0 = weighting_ == MergeWeighting::noise
                          ? (std::isfinite(cn.var[c][z]) && cn.var[c][z] > 0 ? static_cast<float>(1 / cn.var[c][z]) : 0.f)
                          : static_cast<float>(hat_weight(z, max_code_));
      // The noise weights fall linearly to 0 over the top quarter of the codes: near saturation a
      // code is corrupted by more than the sensor's noise (JPEG's 4:2:0 chroma and ringing from
      // clipped neighbours; measured on JPEG brackets: p90 15.9% untapered, 9.4% over the top 10%,
      // 8.6% over the top 25%, 8.4% over the top half with a higher median; docs/capture.md).
      const float w = weighting_ == MergeWeighting::noise ? w0 * static_cast<float>(top_taper(z, max_code_)) : w0;
      weight_[c][z] = w;
      value_[c][z] = w * linear_[c][z];
    }
  }
  if (max_code_ > 255) {
    for (int c = 0; c < 3; ++c) lin_all_.insert(lin_all_.end(), linear_[c].begin(), linear_[c].end());
    if (weighting_ == MergeWeighting::noise) {
      // Each 16-code step weighs the mean of its codes' weights (the end steps 0, see kWeightShift16).
      const int steps = (max_code_ + 1) >> kWeightShift16, per = 1 << kWeightShift16;
      wq_all_.assign(3 * static_cast<size_t>(steps), 0.f);
      for (int c = 0; c < 3; ++c)
        for (int q = 1; q + 1 < steps; ++q) {
          double sum = 0;
          for (int z = q * per; z < (q + 1) * per; ++z) sum += weight_[c][z];
          wq_all_[c * steps + q] = static_cast<float>(sum / per);
        }
    }
  }
}

float HdrMerger::value_scale(double dt) const {
  switch (weighting_) {
    case MergeWeighting::noise: return static_cast<float>(dt);  // (dt^2 / Var) x (f^-1 / dt)
    case MergeWeighting::hat: return static_cast<float>(1.0 / dt);
    case MergeWeighting::hat_exposure: return 1.0f;  // (w dt) x (f^-1 / dt)
  }
  return 1.0f;
}

float HdrMerger::weight_scale(double dt) const {
  switch (weighting_) {
    case MergeWeighting::noise: return static_cast<float>(dt * dt);
    case MergeWeighting::hat: return 1.0f;
    case MergeWeighting::hat_exposure: return static_cast<float>(dt);
  }
  return 1.0f;
}

void HdrMerger::merge_rows(const BracketImages& set, int r0, int r1, Image& out, MergeStats* stats) const {
  const size_t nexp = set.codes.size();
  // The largest value a clipped channel can be given: the highest weighted code over the shortest
  // exposure.
  double dt_min = *std::min_element(set.exposures.begin(), set.exposures.end());
  float clamp_value[3];
  for (int c = 0; c < 3; ++c) clamp_value[c] = static_cast<float>(linear_[c][max_code_ - 1] / dt_min);
  const float* val[3] = {value_[0].data(), value_[1].data(), value_[2].data()};
  const float* wt[3] = {weight_[0].data(), weight_[1].data(), weight_[2].data()};
  float vs[64], ws[64];
  for (size_t j = 0; j < nexp; ++j) vs[j] = value_scale(set.exposures[j]), ws[j] = weight_scale(set.exposures[j]);
  const uint16_t half = static_cast<uint16_t>(max_code_ / 2);
  const size_t n3 = static_cast<size_t>(set.width) * 3;
  // Row buffers: each exposure's row is streamed once, sequentially (the table lookups are the only
  // random accesses), then one pass divides and resolves the (rare) channels without a valid vote.
  // 8-bit codes: per-exposure tables of the scaled value and weight (6 KB each, in L1) save the
  // multiplies.
  std::vector<float> num(n3), den(n3);
  struct Vote {
    float value, weight;  // w_j(z) f^-1(z) / dt_j and w_j(z): one 8-byte load per vote
  };
  std::vector<Vote> scaled;
  if (max_code_ <= 255) {
    scaled.resize(nexp * 3 * 256);
    for (size_t j = 0; j < nexp; ++j)
      for (int c = 0; c < 3; ++c)
        for (int z = 0; z <= max_code_; ++z)
          scaled[(j * 3 + c) * 256 + z] = {val[c][z] * vs[j], wt[c][z] * ws[j]};
  }
  Tables16 t16{};
  if (max_code_ > 255) {
    const size_t steps = wq_all_.size() / 3;
    for (int c = 0; c < 3; ++c) {
      t16.lin[c] = lin_all_.data() + 65536 * c;
      t16.wq[c] = wq_all_.empty() ? nullptr : wq_all_.data() + steps * c;
    }
  }
  size_t saturated = 0, black = 0;
  double saturated_power = 0;
  size_t k0 = 0;  // values [0, k0) of the row hold num / den already (16-bit SIMD path)
  const uint16_t* srcs[64];
  for (size_t j = 0; j < nexp; ++j) srcs[j] = set.codes[j].data();
  for (int r = r0; r < r1; ++r) {
    const size_t base = static_cast<size_t>(r) * n3;
    if (!scaled.empty()) {
      // Pixel-major with the sums in registers: the exposures' rows are read as parallel streams.
      for (size_t k = 0; k < n3; k += 3) {
        float n0 = 0, n1 = 0, n2 = 0, d0 = 0, d1 = 0, d2 = 0;
        for (size_t j = 0; j < nexp; ++j) {
          const uint16_t* src = srcs[j] + base + k;
          const Vote* t = &scaled[j * 3 * 256];
          const Vote a = t[src[0]], b = t[256 + src[1]], c = t[512 + src[2]];
          n0 += a.value, d0 += a.weight;
          n1 += b.value, d1 += b.weight;
          n2 += c.value, d2 += c.weight;
        }
        num[k] = n0, num[k + 1] = n1, num[k + 2] = n2;
        den[k] = d0, den[k + 1] = d1, den[k + 2] = d2;
      }
    } else {
      // 16-bit: the tables are too large to pre-scale per exposure; the factors are multiplied.
#if PF_MERGE_AVX2
      if (cpu_has_avx2()) k0 = accumulate16_avx2(srcs, nexp, base, n3, vs, ws, t16.lin[0], t16.wq[0], num.data(), den.data());
#endif
      accumulate16_scalar(srcs, nexp, base, k0, n3, vs, ws, t16, num.data(), den.data());
    }
    Rgb* dst = out.pixels.data() + static_cast<size_t>(r) * set.width;
    const int x0 = static_cast<int>(k0 / 3);
    for (int x = 0; x < set.width; ++x) {
      float v[3];
      bool sat = false, blk = false;
      const bool quotient = x < x0;
      if (quotient && den[x * 3] > 0 && den[x * 3 + 1] > 0 && den[x * 3 + 2] > 0) {  // the common case
        dst[x] = Rgb(num[x * 3], num[x * 3 + 1], num[x * 3 + 2]);
        continue;
      }
      for (int c = 0; c < 3; ++c) {
        const size_t k = static_cast<size_t>(x) * 3 + c;
        if (den[k] > 0) {
          v[c] = quotient ? num[k] : num[k] / den[k];
          continue;
        }
        // No valid vote: clipped (some code above mid-range) or black in every exposure.
        uint16_t zmax = 0;
        for (size_t j = 0; j < nexp; ++j) zmax = std::max(zmax, set.codes[j][base + k]);
        if (zmax > half) {
          v[c] = clamp_value[c];
          sat = true;
        } else {
          v[c] = 0;
          blk = true;
        }
      }
      dst[x] = Rgb(v[0], v[1], v[2]);
      saturated += sat;
      black += blk;
      if (sat) saturated_power += luminance(dst[x]) * pixel_solid_angle(r, set.width, set.height);
    }
  }
  if (stats) {
    stats->pixels += static_cast<size_t>(r1 - r0) * set.width;
    stats->saturated += saturated;
    stats->black += black;
    stats->saturated_power += saturated_power;
  }
}

Image HdrMerger::merge(const BracketImages& set, MergeStats* stats) const {
  if (set.codes.empty()) throw Error("merge: no brackets");
  if (set.codes.size() > 64)
    throw Error(set.files.front().string() + ": more than 64 brackets in one probe");
  if (set.bits != curve_.bits)
    throw Error(set.files.front().string() + ": " + std::to_string(set.bits) + "-bit brackets but the response is for " +
                std::to_string(curve_.bits) + "-bit codes");
  Image out(set.width, set.height);
  // Fixed blocks of 8 rows, their stats summed in order: the same totals whatever the thread count.
  const int nblocks = (set.height + 7) / 8;
  std::vector<MergeStats> local(static_cast<size_t>(nblocks));
  tbb::parallel_for(0, nblocks, [&](int b) {
    merge_rows(set, 8 * b, std::min(set.height, 8 * b + 8), out, &local[b]);
    for (int r = 8 * b; r < std::min(set.height, 8 * b + 8); ++r) {
      double row = 0;
      for (int c = 0; c < set.width; ++c) row += luminance(out.at(c, r));
      local[b].total_power += row * pixel_solid_angle(r, set.width, set.height);
    }
  });
  if (stats) {
    *stats = MergeStats{};
    for (const auto& l : local) {
      stats->pixels += l.pixels, stats->saturated += l.saturated, stats->black += l.black;
      stats->saturated_power += l.saturated_power, stats->total_power += l.total_power;
    }
  }
  return out;
}

namespace {
// One probe merged with the noise model fitted on its own brackets (written to *fitted).
Image merge_with_probe_noise(const BracketImages& b, const ResponseCurve& curve, MergeWeighting w,
                             const NoiseOverrides& over, MergeStats* st, NoiseModel* fitted) {
  ResponseCurve c = curve;
  c.noise = *fitted = probe_noise(b, curve, over);
  return HdrMerger(c, w).merge(b, st);
}
}  // namespace

Capture merge_bracketed_capture(const Manifest& manifest, const MergeOptions& opts, MergeReport* report) {
  const std::string file = manifest.path.empty() ? std::string("<manifest>") : manifest.path.string();
  const size_t n = manifest.probes.size();
  if (n == 0) throw Error(file + ": the manifest has no probes");
  auto run_all = [&](auto&& fn) {
    std::vector<std::exception_ptr> errors(n);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
      try {
        fn(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
    for (size_t i = 0; i < n; ++i)  // first bad probe in manifest order, whatever the thread count
      if (errors[i]) std::rethrow_exception(errors[i]);
  };

  MergeReport rep;
  if (!opts.response_file.empty()) {
    rep.curve = load_response(opts.response_file);
    // --gain / --read-noise on a reused response replace its parameters (the rest are kept).
    if (opts.response.gain > 0 || opts.response.read_noise >= 0) {
      if (rep.curve.noise.empty()) rep.curve.noise = NoiseModel{1e9, 0, 0, 0, ""};
      if (opts.response.gain > 0) rep.curve.noise.gain = opts.response.gain;
      if (opts.response.read_noise >= 0) rep.curve.noise.read_noise = opts.response.read_noise;
      rep.curve.noise.source = "given";
    }
  } else {
    std::vector<BracketImages> cands(n);
    std::vector<char> has(n, 0);
    const int wanted = std::max(opts.response.samples, opts.response.robertson_samples);
    const int per_probe = std::max(256, 2 * wanted / static_cast<int>(n));
    Progress progress("response samples", static_cast<int64_t>(n), isatty(2) != 0);
    run_all([&](size_t i) {
      if (!manifest.probes[i].brackets.empty()) {
        cands[i] = response_candidates(load_brackets(manifest.probes[i], file), per_probe,
                                       hash_ids(opts.response.seed, i));
        has[i] = 1;
      }
      progress.advance();
    });
    progress.done();
    std::vector<BracketImages> sets;
    for (size_t i = 0; i < n; ++i)
      if (has[i]) sets.push_back(std::move(cands[i]));
    rep.curve = opts.opencv_solver ? recover_response_opencv(sets, opts.response)
                                   : recover_response(sets, opts.response);
    rep.recovered = true;
  }
  // Noise-aware weights: each probe by its own noise model (capture/noise_model.h: probe_noise), the
  // response's model its fallback. A response without a model (version 1) keeps hat x dt weights,
  // and one merger serves every probe.
  const bool per_probe = opts.weighting == MergeWeighting::noise && !rep.curve.noise.empty();
  const NoiseOverrides over{opts.response.gain, opts.response.read_noise};
  std::optional<HdrMerger> shared;
  if (!per_probe) shared.emplace(rep.curve, opts.weighting);
  std::vector<ProbeImage> images(n);
  rep.stats.assign(n, MergeStats{});
  rep.noise.assign(n, NoiseModel{});
  Progress progress("merge", static_cast<int64_t>(n), isatty(2) != 0);
  run_all([&](size_t i) {
    const ProbeEntry& e = manifest.probes[i];
    if (e.brackets.empty()) {
      try {
        images[i] = spill_probe(opts.spill, i, read_image(e.image));
      } catch (const Error& err) {
        throw Error(std::string(err.what()) + " (probe " + e.id + ")");
      }
    } else {
      const BracketImages b = load_brackets(e, file);
      images[i] = spill_probe(opts.spill, i,
                              shared ? shared->merge(b, &rep.stats[i])
                                     : merge_with_probe_noise(b, rep.curve, opts.weighting, over, &rep.stats[i], &rep.noise[i]));
    }
    progress.advance();
  });
  progress.done();
  for (size_t i = 0; i < n; ++i) {
    const auto& s = rep.stats[i];
    if (s.saturated)
      spdlog::warn("{}: probe {} ({}): {} pixels saturated in every exposure, clamped to the largest "
                   "recoverable value; they hold {:.4g} ({:.1f}% of the probe's power), a lower bound: their "
                   "true power is missing (shorter exposures or an ND filter would cover them)",
                   file, manifest.probes[i].id, manifest.probes[i].brackets.front().image.string(), s.saturated,
                   s.saturated_power, s.total_power > 0 ? 100 * s.saturated_power / s.total_power : 0.0);
  }
  Manifest hdr = manifest;
  for (auto& e : hdr.probes) {
    // make_capture names the probe's file in messages: the first bracket stands for the set.
    if (e.image.empty() && !e.brackets.empty()) e.image = e.brackets.front().image;
  }
  Capture cap = make_capture(std::move(hdr), std::move(images));
  cap.manifest = manifest;
  // Recorded for what is built from the capture (a field's META names the response it was built with).
  cap.manifest.extra["merged_response"] = rep.curve.to_json();
  if (report) *report = std::move(rep);
  return cap;
}

}  // namespace pf
