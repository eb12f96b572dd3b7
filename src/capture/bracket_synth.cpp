#include "capture/bracket_synth.h"

#include <OpenImageIO/imageio.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "core/error.h"
#include "core/rng.h"

namespace pf {

double film_response(double x) {
  x = std::clamp(x, 0.0, 1.0);
  double u = std::pow(x, 0.45);
  return 1.6 * u / (u + 0.6);
}

SyntheticCamera toe_shoulder_camera(double full_well, double read_electrons, uint64_t seed) {
  // Per-channel parameters: red a little harder in the shoulder and softer in the toe than blue, as the
  // dye layers of a film stock or a camera's per-channel tone curve differ.
  struct Params {
    double toe, gamma, shoulder;
  };
  static constexpr std::array<Params, 3> p = {{{0.030, 0.505, 0.32}, {0.025, 0.45, 0.40}, {0.035, 0.40, 0.50}}};
  SyntheticCamera cam;
  cam.channel_response = [](int c, double x) {
    x = std::clamp(x, 0.0, 1.0);
    const Params& q = p[c];
    const double v = x * x / (x + q.toe) * (1 + q.toe);
    const double u = std::pow(v, q.gamma);
    return (1 + q.shoulder) * u / (u + q.shoulder);
  };
  cam.response = [f = cam.channel_response](double x) { return f(1, x); };
  cam.bits = 8;
  cam.noise = 0;
  cam.full_well = full_well;
  cam.read_electrons = read_electrons;
  cam.seed = seed;
  return cam;
}

std::vector<double> geometric_exposures(double shortest, double longest, int count) {
  std::vector<double> out;
  for (int j = 0; j < count; ++j)
    out.push_back(count == 1 ? shortest : shortest * std::pow(longest / shortest, double(j) / (count - 1)));
  return out;
}

namespace {

double gaussian(Rng& rng) {  // Box-Muller
  double u1 = std::max(rng.uniform(), 1e-12), u2 = rng.uniform();
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

}  // namespace

BracketImages synthesize_brackets(const Image& radiance, const std::vector<double>& exposures,
                                  const SyntheticCamera& cam) {
  BracketImages b;
  b.width = radiance.width;
  b.height = radiance.height;
  b.bits = cam.bits;
  b.exposures = exposures;
  const int max_code = (1 << cam.bits) - 1;
  // Code noise in units of 8-bit codes, scaled to the code depth.
  const double sigma = cam.noise * max_code / 255.0;
  const bool sensor_noise = cam.full_well > 0;
  for (size_t j = 0; j < exposures.size(); ++j) {
    std::vector<uint16_t> codes(radiance.size() * 3);
    tbb::parallel_for(0, radiance.height, [&](int r) {
      for (int c = 0; c < radiance.width; ++c) {
        const size_t i = static_cast<size_t>(r) * radiance.width + c;
        Rng rng(hash_ids(cam.seed, i, j), 0x0b5e);
        for (int ch = 0; ch < 3; ++ch) {
          double x = cam.scale * radiance.pixels[i][ch] * exposures[j];
          if (sensor_noise) {
            // Shot noise (Poisson, as a Gaussian of variance = electrons) and read noise, in electrons.
            const double e = std::min(x, 2.0) * cam.full_well;
            const double var = std::max(e, 0.0) + cam.read_electrons * cam.read_electrons;
            x = (e + std::sqrt(var) * gaussian(rng)) / cam.full_well;
          }
          double v = cam.respond(ch, x) * max_code;
          if (sigma > 0) v += sigma * gaussian(rng);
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
        (cam.respond(ch, mid) < target ? lo : hi) = mid;
      }
      c.log[ch][k] = std::log(std::max(0.5 * (lo + hi), 1e-12));
    }
  }
  const double off = c.log[1][K / 2];
  for (auto& g : c.log)
    for (auto& v : g) v -= off;
  return c;
}

void write_bracket(const std::filesystem::path& path, const BracketImages& b, size_t j, double exif_exposure,
                   int jpeg_quality) {
  const auto type = b.bits == 8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::UINT16;
  OIIO::ImageSpec spec(b.width, b.height, 3, type);
  // OpenImageIO 2.4's EXIF writer turns an exactly binary fraction (0.5, 1/256) into the rational
  // n/0 (read back as inf): one ulp off it is written as the nearest proper rational.
  const float t = static_cast<float>(exif_exposure);
  if (exif_exposure > 0) spec.attribute("ExposureTime", t == 1.0f ? t : std::nextafter(t, 0.0f));
  const std::string ext = path.extension().string();
  if (ext == ".jpg" || ext == ".jpeg") {
    spec.attribute("Compression", "jpeg:" + std::to_string(jpeg_quality));
    spec.attribute("jpeg:subsampling", "4:2:0");
  }
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out || !out->open(path.string(), spec)) throw Error(path.string() + ": cannot write: " + OIIO::geterror());
  bool ok;
  if (b.bits == 8) {
    std::vector<uint8_t> px(b.codes[j].begin(), b.codes[j].end());
    ok = out->write_image(type, px.data());
  } else {
    ok = out->write_image(type, b.codes[j].data());
  }
  if (!ok || !out->close()) throw Error(path.string() + ": cannot write: " + out->geterror());
}

}  // namespace pf
