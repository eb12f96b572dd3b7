#include "capture/hdr_realistic.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>

#include "capture/hdr_merge.h"
#include "capture/noise_model.h"
#include "core/error.h"
#include "io/image_io.h"

namespace pf {
namespace fs = std::filesystem;

namespace {

BracketImages read_back(const BracketImages& b, const fs::path& dir, const std::string& stem, bool jpeg) {
  BracketImages out;
  out.bits = b.bits;
  for (size_t j = 0; j < b.codes.size(); ++j) {
    const fs::path f = dir / (stem + "_" + std::to_string(j) + (jpeg ? ".jpg" : ".png"));
    write_bracket(f, b, j, jpeg ? b.exposures[j] : 0);
    ImageInfo info;
    out.codes.push_back(read_image_codes(f, &info));
    out.width = info.width, out.height = info.height;
    // The JPEGs carry their exposure only in EXIF: read it as the merge does.
    out.exposures.push_back(jpeg ? info.exposure_time : b.exposures[j]);
    out.files.push_back(f);
  }
  return out;
}

// The response as `merge` recovered it before issue 13: Debevec-Malik alone, each channel's middle
// code at 0.
ResponseCurve debevec_only(std::span<const BracketImages> sets) {
  ResponseOptions ro;
  ro.robertson_iterations = 0;
  ResponseCurve c = recover_response(sets, ro);
  for (int ch = 0; ch < 3; ++ch) {
    const double off = c.log_exposure(ch, 127.5);
    for (auto& v : c.log[ch]) v -= off;
  }
  return c;
}

}  // namespace

std::vector<Image> merge_set(const RealisticSet& s, const ResponseCurve& curve, MergeWeighting w) {
  std::vector<Image> out;
  if (w != MergeWeighting::noise) {
    HdrMerger m(curve, w);
    for (const auto& b : s.sets) out.push_back(m.merge(b));
    return out;
  }
  for (const auto& b : s.sets) {
    ResponseCurve c = curve;
    c.noise = probe_noise(b, curve);
    out.push_back(HdrMerger(c, MergeWeighting::noise).merge(b));
  }
  return out;
}

Image upsample2(const Image& a) {
  Image b(a.width * 2, a.height * 2);
  auto at = [&](int c, int r) { return a.at((c % a.width + a.width) % a.width, std::clamp(r, 0, a.height - 1)); };
  for (int r = 0; r < b.height; ++r)
    for (int c = 0; c < b.width; ++c) {
      const double x = (c + 0.5) / 2 - 0.5, y = (r + 0.5) / 2 - 0.5;
      const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
      const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
      b.at(c, r) = at(x0, y0) * ((1 - fx) * (1 - fy)) + at(x0 + 1, y0) * (fx * (1 - fy)) +
                   at(x0, y0 + 1) * ((1 - fx) * fy) + at(x0 + 1, y0 + 1) * (fx * fy);
    }
  return b;
}

RealisticSet make_realistic_set(const std::vector<Image>& radiance, const std::vector<int>& jpeg, const fs::path& dir,
                                SyntheticCamera cam, int exposures, bool meter_each) {
  RealisticSet s;
  s.cam = cam;
  s.exposures = geometric_exposures(1.0 / 256, 1.0, exposures);
  for (auto& e : s.exposures) e = static_cast<float>(e);  // as EXIF stores them, so PNG and JPEG agree
  auto scale_of = [&](size_t k0, size_t k1) {  // median luminance of images [k0, k1) at 18%
    std::vector<float> y;
    for (size_t k = k0; k < k1; ++k)
      for (const auto& p : radiance[k].pixels) y.push_back(luminance(p));
    std::nth_element(y.begin(), y.begin() + y.size() / 2, y.end());
    return 0.18 / (y[y.size() / 2] * std::sqrt(s.exposures.front() * s.exposures.back()));
  };
  s.cam.scale = scale_of(0, radiance.size());
  for (size_t k = 0; k < radiance.size(); ++k) {
    SyntheticCamera c = s.cam;
    if (meter_each) c.scale = scale_of(k, k + 1);
    Image t = radiance[k];
    for (auto& p : t.pixels) p = p * static_cast<float>(c.scale);
    s.truth.push_back(std::move(t));
    c.seed = 500 + k + 1000 * (cam.seed - 1);  // cam.seed 1 (the default): 500 + k
    const bool is_jpeg = std::find(jpeg.begin(), jpeg.end(), static_cast<int>(k)) != jpeg.end();
    s.sets.push_back(read_back(synthesize_brackets(radiance[k], s.exposures, c), dir, "probe" + std::to_string(k),
                               is_jpeg));
    if (is_jpeg) s.jpeg.push_back(static_cast<int>(k));
  }
  return s;
}

fs::path studio_light_dir() {
  const char* env = std::getenv("PROBEFIELD_PANORAMAS");
  const fs::path dir = env && *env ? fs::path(env) : fs::path("/usr/share/blender/datafiles/studiolights/world");
  for (const char* n : {"city", "courtyard", "forest", "interior", "night", "studio", "sunrise", "sunset"})
    if (!fs::exists(dir / (std::string(n) + ".exr"))) return {};
  return dir;
}

Image studio_light_panorama(const std::string& name, int width) {
  const fs::path dir = studio_light_dir();
  if (dir.empty()) throw Error("the studio-light panoramas are not installed (Debian's blender-data)");
  Image a = read_image(dir / (name + ".exr"));
  for (auto& p : a.pixels)
    for (int c = 0; c < 3; ++c) p[c] = std::max(p[c], 0.0f);
  while (a.width > width && a.width % 2 == 0 && a.height % 2 == 0) {
    Image b(a.width / 2, a.height / 2);
    for (int r = 0; r < b.height; ++r)
      for (int c = 0; c < b.width; ++c)
        b.at(c, r) = (a.at(2 * c, 2 * r) + a.at(2 * c + 1, 2 * r) + a.at(2 * c, 2 * r + 1) + a.at(2 * c + 1, 2 * r + 1)) * 0.25f;
    a = std::move(b);
  }
  if (a.width != width) throw Error(name + ": cannot box-filter " + std::to_string(a.width) + " columns to " + std::to_string(width));
  return a;
}

std::vector<CalibrationCapture> calibration_captures() {
  return {{{"city", "courtyard", "forest", "interior"}, {2, 3}},
          {{"forest", "interior", "city", "courtyard"}, {2, 3}},
          {{"night", "studio", "sunrise", "sunset"}, {2, 3}},
          {{"sunrise", "sunset", "night", "studio"}, {2, 3}}};
}

std::vector<HdrTableRow> hdr_issue_table(const RealisticSet& s, ResponseCurve* ours_out, std::vector<ErrorPool>* pools) {
  std::vector<HdrTableRow> rows;
  if (pools) pools->resize(6);
  auto row = [&](const char* name, auto&& merge) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<Image> merged = merge();
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ErrorPool* pool = pools ? &(*pools)[rows.size()] : nullptr;
    rows.push_back({name, hdr_error(merged, s.truth, s.exposures.front(), s.exposures.back(), pool), sec});
  };
  row("OpenCV CalibrateDebevec + MergeDebevec", [&] {
    const ResponseCurve c = recover_response_opencv(s.sets, {.smoothness = 10, .samples = 70});
    std::vector<Image> out;
    for (const auto& b : s.sets) out.push_back(merge_opencv_debevec(b, c));
    return out;
  });
  row("Debevec-Malik + hat weights (before issue 13)",
      [&] { return merge_set(s, debevec_only(s.sets), MergeWeighting::hat); });
  const ResponseCurve truth = true_response(s.cam);
  row("true response, hat weights", [&] { return merge_set(s, truth, MergeWeighting::hat); });
  row("true response, hat x exposure-time weights", [&] { return merge_set(s, truth, MergeWeighting::hat_exposure); });
  row("true response, noise-aware weights (fitted per probe)", [&] {
    ResponseCurve t = truth;
    t.noise = estimate_noise(s.sets, truth);
    return merge_set(s, t, MergeWeighting::noise);
  });
  row("probefield merge (Robertson + noise weights per probe)", [&] {
    const ResponseCurve ours = recover_response(s.sets);
    if (ours_out) *ours_out = ours;
    return merge_set(s, ours, MergeWeighting::noise);
  });
  return rows;
}

std::vector<IssueFigure> hdr_issue_figures() {
  return {{0.0653, 0.1366}, {0.0497, 0.1302}, {0.0236, 0.0852}, {0.0147, 0.0532}, {0, 0}, {0, 0}};
}

}  // namespace pf
