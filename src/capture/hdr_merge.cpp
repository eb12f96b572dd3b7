#include "capture/hdr_merge.h"

#include <spdlog/spdlog.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <set>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define PF_MERGE_AVX2 1
#else
#define PF_MERGE_AVX2 0
#endif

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

// 16-bit votes of values [k0, n3) of one row, pixel-major with the sums in registers. The hat weights
// are integers summed exactly (in int, then one conversion: the same value as a float sum of them).
void accumulate16_scalar(const uint16_t* const* srcs, size_t nexp, size_t base, size_t k0, size_t n3,
                         const float* inv_dt, const float* const* wl, int mc, float* num, float* den) {
  size_t k = k0;
  for (; k + 3 <= n3; k += 3) {
    float n0 = 0, n1 = 0, n2 = 0;
    int d0 = 0, d1 = 0, d2 = 0;
    for (size_t j = 0; j < nexp; ++j) {
      const uint16_t* src = srcs[j] + base + k;
      const int z0 = src[0], z1 = src[1], z2 = src[2];
      n0 += wl[k % 3][z0] * inv_dt[j], d0 += std::min(z0, mc - z0);
      n1 += wl[(k + 1) % 3][z1] * inv_dt[j], d1 += std::min(z1, mc - z1);
      n2 += wl[(k + 2) % 3][z2] * inv_dt[j], d2 += std::min(z2, mc - z2);
    }
    num[k] = n0, num[k + 1] = n1, num[k + 2] = n2;
    den[k] = static_cast<float>(d0), den[k + 1] = static_cast<float>(d1), den[k + 2] = static_cast<float>(d2);
  }
}

#if PF_MERGE_AVX2
bool cpu_has_avx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}

// The same sums, 24 values (8 pixels) per step with AVX2 gathers from the three channel tables laid
// end to end (weighted_all_). Runtime-dispatched: the build targets baseline x86-64. Each lane does
// exactly the scalar operations in the same order (a multiply then an add, no FMA: the target does
// not enable it), so the result is bit-identical to accumulate16_scalar. Stores num / den in num.
// Returns where it stopped.
__attribute__((target("avx2"))) size_t accumulate16_avx2(const uint16_t* const* srcs, size_t nexp, size_t base,
                                                          size_t n3, const float* inv_dt, const float* table, int mc,
                                                          float* num, float* den) {
  // Value k belongs to channel k % 3: table offsets of the three 8-lane groups of a 24-value step.
  const __m256i off0 = _mm256_setr_epi32(0, 65536, 131072, 0, 65536, 131072, 0, 65536);
  const __m256i off1 = _mm256_setr_epi32(131072, 0, 65536, 131072, 0, 65536, 131072, 0);
  const __m256i off2 = _mm256_setr_epi32(65536, 131072, 0, 65536, 131072, 0, 65536, 131072);
  const __m256i vmc = _mm256_set1_epi32(mc);
  size_t k = 0;
  for (; k + 24 <= n3; k += 24) {
    __m256 n0 = _mm256_setzero_ps(), n1 = n0, n2 = n0;
    __m256i d0 = _mm256_setzero_si256(), d1 = d0, d2 = d0;
    for (size_t j = 0; j < nexp; ++j) {
      const uint16_t* src = srcs[j] + base + k;
      const __m256 s = _mm256_set1_ps(inv_dt[j]);
      const __m256i z0 = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src)));
      const __m256i z1 = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src + 8)));
      const __m256i z2 = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src + 16)));
      const __m256 t0 = _mm256_i32gather_ps(table, _mm256_add_epi32(z0, off0), 4);
      const __m256 t1 = _mm256_i32gather_ps(table, _mm256_add_epi32(z1, off1), 4);
      const __m256 t2 = _mm256_i32gather_ps(table, _mm256_add_epi32(z2, off2), 4);
      n0 = _mm256_add_ps(n0, _mm256_mul_ps(t0, s));
      n1 = _mm256_add_ps(n1, _mm256_mul_ps(t1, s));
      n2 = _mm256_add_ps(n2, _mm256_mul_ps(t2, s));
      d0 = _mm256_add_epi32(d0, _mm256_min_epi32(z0, _mm256_sub_epi32(vmc, z0)));
      d1 = _mm256_add_epi32(d1, _mm256_min_epi32(z1, _mm256_sub_epi32(vmc, z1)));
      d2 = _mm256_add_epi32(d2, _mm256_min_epi32(z2, _mm256_sub_epi32(vmc, z2)));
    }
    // num receives the quotient (the same IEEE division as the scalar path); lanes with no vote
    // (den 0) hold inf/NaN here and are resolved by the caller from the codes.
    const __m256 e0 = _mm256_cvtepi32_ps(d0), e1 = _mm256_cvtepi32_ps(d1), e2 = _mm256_cvtepi32_ps(d2);
    _mm256_storeu_ps(num + k, _mm256_div_ps(n0, e0));
    _mm256_storeu_ps(num + k + 8, _mm256_div_ps(n1, e1));
    _mm256_storeu_ps(num + k + 16, _mm256_div_ps(n2, e2));
    _mm256_storeu_ps(den + k, e0);
    _mm256_storeu_ps(den + k + 8, e1);
    _mm256_storeu_ps(den + k + 16, e2);
  }
  return k;
}
#endif

}  // namespace

HdrMerger::HdrMerger(const ResponseCurve& curve) : curve_(curve), max_code_(curve.max_code()) {
  weight_.resize(static_cast<size_t>(max_code_) + 1);
  for (int z = 0; z <= max_code_; ++z) weight_[z] = static_cast<float>(hat_weight(z, max_code_));
  for (int c = 0; c < 3; ++c) {
    linear_[c] = curve.linear_table(c);
    weighted_[c].resize(linear_[c].size());
    for (size_t z = 0; z < linear_[c].size(); ++z) weighted_[c][z] = weight_[z] * linear_[c][z];
  }
#if PF_MERGE_AVX2
  if (max_code_ == 65535)
    for (int c = 0; c < 3; ++c) weighted_all_.insert(weighted_all_.end(), weighted_[c].begin(), weighted_[c].end());
#endif
}

void HdrMerger::merge_rows(const BracketImages& set, int r0, int r1, Image& out, MergeStats* stats) const {
  const size_t nexp = set.codes.size();
  // The largest value a clipped channel can be given: the highest weighted code over the shortest
  // exposure.
  double dt_min = *std::min_element(set.exposures.begin(), set.exposures.end());
  float clamp_value[3];
  for (int c = 0; c < 3; ++c) clamp_value[c] = static_cast<float>(linear_[c][max_code_ - 1] / dt_min);
  const float* w = weight_.data();
  const float* wl[3] = {weighted_[0].data(), weighted_[1].data(), weighted_[2].data()};
  const uint16_t half = static_cast<uint16_t>(max_code_ / 2);
  const size_t n3 = static_cast<size_t>(set.width) * 3;
  // Row buffers: each exposure's row is streamed once, sequentially (the table lookups are the only
  // random accesses), then one pass divides and resolves the (rare) channels without a valid vote.
  // 8-bit codes: per-exposure tables w(z) f^-1(z) / dt (3 KB each, in L1) save the multiply.
  std::vector<float> num(n3), den(n3);
  struct Vote {
    float value, weight;  // w(z) f^-1(z) / dt and w(z): one 8-byte load per vote
  };
  std::vector<Vote> scaled;
  if (max_code_ <= 255) {
    scaled.resize(nexp * 3 * 256);
    for (size_t j = 0; j < nexp; ++j)
      for (int c = 0; c < 3; ++c)
        for (int z = 0; z <= max_code_; ++z)
          scaled[(j * 3 + c) * 256 + z] = {static_cast<float>(wl[c][z] / set.exposures[j]), w[z]};
  }
  size_t saturated = 0, black = 0;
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
      // 16-bit: the tables are too large to pre-scale per exposure; the weight is computed.
      float inv_dt[64];
      for (size_t j = 0; j < nexp; ++j) inv_dt[j] = static_cast<float>(1.0 / set.exposures[j]);
#if PF_MERGE_AVX2
      if (cpu_has_avx2()) k0 = accumulate16_avx2(srcs, nexp, base, n3, inv_dt, weighted_all_.data(), max_code_,
                                                  num.data(), den.data());
#endif
      accumulate16_scalar(srcs, nexp, base, k0, n3, inv_dt, wl, max_code_, num.data(), den.data());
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
    }
  }
  if (stats) {
    stats->pixels += static_cast<size_t>(r1 - r0) * set.width;
    stats->saturated += saturated;
    stats->black += black;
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
  std::atomic<size_t> sat{0}, blk{0};
  tbb::parallel_for(tbb::blocked_range<int>(0, set.height, 8), [&](const tbb::blocked_range<int>& rr) {
    MergeStats local;
    merge_rows(set, rr.begin(), rr.end(), out, &local);
    sat += local.saturated;
    blk += local.black;
  });
  if (stats) {
    stats->pixels = out.size();
    stats->saturated = sat;
    stats->black = blk;
  }
  return out;
}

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
  } else {
    std::vector<BracketImages> cands(n);
    std::vector<char> has(n, 0);
    const int per_probe = std::max(256, 4 * opts.response.samples / static_cast<int>(n));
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
  const HdrMerger merger(rep.curve);
  std::vector<Image> images(n);
  rep.stats.assign(n, MergeStats{});
  Progress progress("merge", static_cast<int64_t>(n), isatty(2) != 0);
  run_all([&](size_t i) {
    const ProbeEntry& e = manifest.probes[i];
    if (e.brackets.empty()) {
      try {
        images[i] = read_image(e.image);
      } catch (const Error& err) {
        throw Error(std::string(err.what()) + " (probe " + e.id + ")");
      }
    } else {
      images[i] = merger.merge(load_brackets(e, file), &rep.stats[i]);
    }
    progress.advance();
  });
  progress.done();
  for (size_t i = 0; i < n; ++i) {
    const auto& s = rep.stats[i];
    if (s.saturated)
      spdlog::warn("{}: probe {} ({}): {} pixels saturated in every exposure, clamped to the largest "
                   "recoverable value",
                   file, manifest.probes[i].id, manifest.probes[i].brackets.front().image.string(), s.saturated);
  }
  Manifest hdr = manifest;
  for (auto& e : hdr.probes) {
    // make_capture names the probe's file in messages: the first bracket stands for the set.
    if (e.image.empty() && !e.brackets.empty()) e.image = e.brackets.front().image;
  }
  Capture cap = make_capture(std::move(hdr), std::move(images));
  cap.manifest = manifest;
  if (report) *report = std::move(rep);
  return cap;
}

}  // namespace pf
