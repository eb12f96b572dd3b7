#include "render/preview.h"

#include <cmath>

#include "core/error.h"

namespace pf::render {

double mean_luminance(const Image& img) {
  double s = 0;
  for (const auto& p : img.pixels) s += luminance(p);
  return img.empty() ? 0.0 : s / img.size();
}

double auto_exposure(const Image& img) {
  double m = mean_luminance(img);
  return m > 0 ? std::log2(0.18 / m) : 0.0;
}

std::filesystem::path preview_path(const std::filesystem::path& exr) {
  auto p = exr;
  p.replace_extension(".png");
  return p;
}

double relative_rmse(const Image& p, const Image& t) {
  if (p.width != t.width || p.height != t.height) throw Error("relative_rmse: images differ in size");
  double num = 0, den = 0;
  for (size_t i = 0; i < p.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      double d = double(p.pixels[i][c]) - t.pixels[i][c];
      num += d * d;
      den += double(t.pixels[i][c]) * t.pixels[i][c];
    }
  return den > 0 ? std::sqrt(num / den) : 0.0;
}

}  // namespace pf::render
