#include "capture/bracket_synth.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/rng.h"

namespace pf {

double film_response(double x) {
  x = std::clamp(x, 0.0, 1.0);
  double u = std::pow(x, 0.45);
  return 1.6 * u / (u + 0.6);
}

std::vector<double> geometric_exposures(double shortest, double longest, int count) {
  std::vector<double> out;
  for (int j = 0; j < count; ++j)
    out.push_back(count == 1 ? shortest : shortest * std::pow(longest / shortest, double(j) / (count - 1)));
  return out;
}

BracketImages synthesize_brackets(const Image& radiance, const std::vector<double>& exposures,
                                  const SyntheticCamera& cam) {
  BracketImages b;
  b.width = radiance.width;
  b.height = radiance.height;
  b.bits = cam.bits;
  b.exposures = exposures;
  const int max_code = (1 << cam.bits) - 1;
  // Noise in units of 8-bit codes, scaled to the code depth.
  const double sigma = cam.noise * max_code / 255.0;
  for (size_t j = 0; j < exposures.size(); ++j) {
    std::vector<uint16_t> codes(radiance.size() * 3);
    tbb::parallel_for(0, radiance.height, [&](int r) {
      for (int c = 0; c < radiance.width; ++c) {
        const size_t i = static_cast<size_t>(r) * radiance.width + c;
        Rng rng(hash_ids(cam.seed, i, j), 0x0b5e);
        for (int ch = 0; ch < 3; ++ch) {
          double x = cam.scale * radiance.pixels[i][ch] * exposures[j];
          double v = cam.response(x) * max_code;
          // Box-Muller
          double u1 = std::max(rng.uniform(), 1e-12), u2 = rng.uniform();
          v += sigma * std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
          codes[i * 3 + ch] = static_cast<uint16_t>(std::clamp<long>(std::lround(v), 0, max_code));
        }
      }
    });
    b.codes.push_back(std::move(codes));
    b.files.emplace_back("<synthetic exposure " + std::to_string(j) + ">");
  }
  return b;
}

ResponseCurve true_response(const SyntheticCamera& cam) {
  ResponseCurve c;
  c.bits = cam.bits;
  c.solver = "truth";
  const int max_code = (1 << cam.bits) - 1;
  const int K = cam.bits == 8 ? 256 : 1024;
  for (int k = 0; k < K; ++k) c.knots.push_back(double(k) * max_code / (K - 1));
  for (int ch = 0; ch < 3; ++ch) {
    c.log[ch].resize(K);
    for (int k = 0; k < K; ++k) {
      // Invert the monotone response by bisection on [0, 1].
      double target = c.knots[k] / max_code, lo = 0, hi = 1;
      for (int it = 0; it < 80; ++it) {
        double mid = 0.5 * (lo + hi);
        (cam.response(mid) < target ? lo : hi) = mid;
      }
      c.log[ch][k] = std::log(std::max(0.5 * (lo + hi), 1e-12));
    }
    double off = c.log[ch][K / 2];
    for (auto& v : c.log[ch]) v -= off;
  }
  return c;
}

}  // namespace pf
