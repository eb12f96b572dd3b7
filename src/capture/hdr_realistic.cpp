#include "capture/hdr_realistic.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "capture/hdr_merge.h"
#include "capture/noise_model.h"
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

std::vector<Image> merge_all(const RealisticSet& s, const ResponseCurve& curve, MergeWeighting w) {
  HdrMerger m(curve, w);
  std::vector<Image> out;
  for (const auto& b : s.sets) out.push_back(m.merge(b));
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
                                SyntheticCamera cam, int exposures) {
  RealisticSet s;
  s.cam = cam;
  s.exposures = geometric_exposures(1.0 / 256, 1.0, exposures);
  for (auto& e : s.exposures) e = static_cast<float>(e);  // as EXIF stores them, so PNG and JPEG agree
  std::vector<float> y;
  for (const auto& img : radiance)
    for (const auto& p : img.pixels) y.push_back(luminance(p));
  std::nth_element(y.begin(), y.begin() + y.size() / 2, y.end());
  s.cam.scale = 0.18 / (y[y.size() / 2] * std::sqrt(s.exposures.front() * s.exposures.back()));
  for (size_t k = 0; k < radiance.size(); ++k) {
    Image t = radiance[k];
    for (auto& p : t.pixels) p = p * static_cast<float>(s.cam.scale);
    s.truth.push_back(std::move(t));
    SyntheticCamera c = s.cam;
    c.seed = 500 + k;
    const bool is_jpeg = std::find(jpeg.begin(), jpeg.end(), static_cast<int>(k)) != jpeg.end();
    s.sets.push_back(read_back(synthesize_brackets(radiance[k], s.exposures, c), dir, "probe" + std::to_string(k),
                               is_jpeg));
    if (is_jpeg) s.jpeg.push_back(static_cast<int>(k));
  }
  return s;
}

std::vector<HdrTableRow> hdr_issue_table(const RealisticSet& s, ResponseCurve* ours_out) {
  std::vector<HdrTableRow> rows;
  auto row = [&](const char* name, auto&& merge) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<Image> merged = merge();
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rows.push_back({name, hdr_error(merged, s.truth, s.exposures.front(), s.exposures.back()), sec});
  };
  row("OpenCV CalibrateDebevec + MergeDebevec", [&] {
    const ResponseCurve c = recover_response_opencv(s.sets, {.smoothness = 10, .samples = 70});
    std::vector<Image> out;
    for (const auto& b : s.sets) out.push_back(merge_opencv_debevec(b, c));
    return out;
  });
  row("Debevec-Malik + hat weights (before issue 13)",
      [&] { return merge_all(s, debevec_only(s.sets), MergeWeighting::hat); });
  const ResponseCurve truth = true_response(s.cam);
  row("true response, hat weights", [&] { return merge_all(s, truth, MergeWeighting::hat); });
  row("true response, hat x exposure-time weights", [&] { return merge_all(s, truth, MergeWeighting::hat_exposure); });
  row("true response, noise-aware weights (fitted)", [&] {
    ResponseCurve t = truth;
    t.noise = estimate_noise(s.sets, truth);
    return merge_all(s, t, MergeWeighting::noise);
  });
  row("probefield merge (Robertson + noise weights)", [&] {
    const ResponseCurve ours = recover_response(s.sets);
    if (ours_out) *ours_out = ours;
    return merge_all(s, ours, MergeWeighting::noise);
  });
  return rows;
}

std::vector<IssueFigure> hdr_issue_figures() {
  return {{0.0653, 0.1366}, {0.0497, 0.1302}, {0.0236, 0.0852}, {0.0147, 0.0532}, {0, 0}, {0, 0}};
}

}  // namespace pf
